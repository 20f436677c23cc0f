//! The pinhole camera of CONVENTIONS.md and its image-plane frame in pixel units.
//!
//! forward = normalize(target - eye), right = normalize(forward x up), image-up = right x
//! forward; `fov_y` is the full vertical field of view across the image height. Pixel (i, j) is
//! the film square [i, i+1] x [j, j+1], i to the right, j down.
//!
//! The film is the plane at distance 1 along forward. Its frame in pixel units: `origin` is
//! the film point (0, 0) (the top-left image corner), `u` one pixel to the right, `v` one pixel
//! down. A primary ray through film point (x, y) is `eye + t * (origin + x u + y v - eye)`, so
//! its parameter `t` is the depth along forward of the point it reaches. Its direction is
//! computed relative to the eye (`film0 + x u + y v`), so it keeps its precision however far
//! the eye is from the world origin (the absolute film point `eye + forward` does not: at
//! 10^15 one unit is a few ulps of the coordinates).
//!
//! Beams and cones see the film through [`CameraFrame::beam_film`]: the same frame scaled
//! to the plane at `film_distance` (in a render the scene's diagonal, or the eye's distance
//! from the scene's box when that is larger), so that their ray parameter (1 on that plane)
//! is of order 1 on the scene at any scale and distance; at distance 1 a scene of size
//! 10^-15 lay below the clipping's smallest parameter and rendered black, and at the
//! diagonal an eye 10^9 away from a unit scene put the frame's origin (a world point, rounded
//! to ulps of the eye) 80 pixels off.

use crate::error::{Error, Result};
use crate::kdtree::Ray;
use crate::scene::Camera;
use glam::{DVec2, DVec3};

/// The camera's world frame and its film frame in pixel units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraFrame {
    pub eye: DVec3,
    /// Unit view direction.
    pub forward: DVec3,
    /// Unit image-right direction.
    pub right: DVec3,
    /// Unit image-up direction (right x forward).
    pub up: DVec3,
    /// World point of film point (0, 0), on the plane at distance 1 along `forward`.
    pub origin: DVec3,
    /// World step of one pixel to the right on the film (length = pixel size).
    pub u: DVec3,
    /// World step of one pixel down on the film.
    pub v: DVec3,
    /// Film point (0, 0) relative to the eye: `origin - eye`, without the rounding of
    /// `origin`.
    pub film0: DVec3,
    /// Distance of the beams' film plane ([`CameraFrame::beam_film`]): |target - eye|, or
    /// 1 when that is not a positive finite number; a render sets it to the scene's size, or
    /// the eye's distance from the scene's box when larger (`RenderContext::new`), so that a
    /// far look-at point does not matter and a far eye's rounding stays below a pixel.
    pub film_distance: f64,
    pub width: u32,
    pub height: u32,
}

impl CameraFrame {
    /// The frame of `cam` for a `width` x `height` image. Errors on a degenerate camera
    /// (eye = target, up parallel to the view direction, fov outside (0, 180), non-finite).
    pub fn new(cam: &Camera, width: u32, height: u32) -> Result<CameraFrame> {
        if width == 0 || height == 0 {
            return Err(Error::Scene(format!(
                "image size {width}x{height}: width and height must be at least 1"
            )));
        }
        let finite = cam.eye.is_finite() && cam.target.is_finite() && cam.up.is_finite();
        if !finite || !cam.fov_y_deg.is_finite() {
            return Err(Error::Scene("camera has non-finite values".into()));
        }
        if !(cam.fov_y_deg > 0.0 && cam.fov_y_deg < 180.0) {
            return Err(Error::Scene(format!(
                "camera fov_y = {} must be strictly between 0 and 180 degrees",
                cam.fov_y_deg
            )));
        }
        // The view direction and `up` scaled by powers of two (exact, the same unit vectors
        // bit for bit) before their squares are taken: a target 1e160 away overflowed the
        // length and read as "eye and target coincide".
        let forward = pow2_unit_scale(cam.target - cam.eye).normalize_or_zero();
        if forward == DVec3::ZERO {
            return Err(Error::Scene("camera eye and target coincide".into()));
        }
        let right = forward.cross(pow2_unit_scale(cam.up)).normalize_or_zero();
        if right == DVec3::ZERO || !right.is_finite() {
            return Err(Error::Scene(
                "camera up is zero or parallel to the view direction".into(),
            ));
        }
        let up = right.cross(forward);
        // Pixel size on the plane at distance 1: the film height is 2 tan(fov_y / 2).
        let pixel = 2.0 * (0.5 * cam.fov_y_deg.to_radians()).tan() / f64::from(height);
        let u = right * pixel;
        let v = -up * pixel;
        let film0 = forward - u * (0.5 * f64::from(width)) - v * (0.5 * f64::from(height));
        let dist = (cam.target - cam.eye).length();
        let film_distance = if dist > 0.0 && dist.is_finite() {
            dist
        } else {
            1.0
        };
        Ok(CameraFrame {
            origin: cam.eye + film0,
            film0,
            film_distance,
            eye: cam.eye,
            forward,
            right,
            up,
            u,
            v,
            width,
            height,
        })
    }

    /// Pixel size on the film plane (world units at distance 1).
    pub fn pixel_size(&self) -> f64 {
        self.u.length()
    }

    /// World point of film point (x, y) (pixel units) on the plane at distance 1.
    pub fn film_point(&self, x: f64, y: f64) -> DVec3 {
        self.origin + self.u * x + self.v * y
    }

    /// The primary ray through film point (x, y): origin at the eye, direction to the film
    /// point (not unit: its forward component is 1, so `t` is depth along forward).
    pub fn primary_ray(&self, x: f64, y: f64) -> Ray {
        Ray {
            origin: self.eye,
            dir: self.film0 + self.u * x + self.v * y,
        }
    }

    /// The film frame of beams and cones, `(origin, u, v)` in pixel units as `origin`, `u`,
    /// `v`, on the plane at `film_distance` along forward (the same rays through each film
    /// point).
    pub fn beam_film(&self) -> (DVec3, DVec3, DVec3) {
        let d = self.film_distance;
        (self.eye + self.film0 * d, self.u * d, self.v * d)
    }

    /// Film point (pixel units) of world point `p`, or `None` when `p` is not in front of the
    /// eye (depth along forward <= 0).
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        let d = p - self.eye;
        let depth = d.dot(self.forward);
        if depth.is_nan() || depth <= 0.0 {
            return None;
        }
        // On the film plane: eye + d / depth = origin + x u + y v.
        let q = d / depth - self.film0;
        let s2 = self.u.length_squared();
        Some(DVec2::new(q.dot(self.u) / s2, q.dot(self.v) / s2))
    }
}

/// `v` scaled by the power of two that brings its largest |component| into [1, 2) (exact:
/// directions and ratios keep their bits); `v` itself when it is zero or not finite.
pub(crate) fn pow2_unit_scale(v: DVec3) -> DVec3 {
    let m = v.abs().max_element();
    if m > 0.0 && m.is_finite() {
        beams::poly::scale_pow2(v, -beams::poly::binary_exponent(m))
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera {
            eye: DVec3::new(278.0, 273.0, -800.0),
            target: DVec3::new(278.0, 273.0, 0.0),
            up: DVec3::Y,
            fov_y_deg: 37.0,
        }
    }

    #[test]
    fn centre_ray_is_forward_and_corners_span_fov() {
        let f = CameraFrame::new(&cam(), 64, 32).unwrap();
        let c = f.primary_ray(32.0, 16.0);
        assert!((c.dir - DVec3::Z).length() < 1e-15);
        // Top and bottom edge centres subtend the full fov_y.
        let top = f.primary_ray(32.0, 0.0).dir.normalize();
        let bot = f.primary_ray(32.0, 32.0).dir.normalize();
        let angle = top.dot(bot).acos().to_degrees();
        // acos near a cosine of 0.8 loses a few ulps: 1e-10 degrees is far below any error.
        assert!((angle - 37.0).abs() < 1e-10, "{angle}");
        // Image-up is +y, and j grows downwards.
        assert!(top.y > 0.0 && bot.y < 0.0);
    }

    #[test]
    fn cornell_red_wall_is_on_the_left() {
        // CONVENTIONS.md: seen from z = -800 the wall at x ~ 550 is on the left.
        let f = CameraFrame::new(&cam(), 64, 64).unwrap();
        let p = f.project(DVec3::new(550.0, 273.0, 300.0)).unwrap();
        assert!(p.x < 32.0);
        assert!(f.right.x < 0.0);
    }

    #[test]
    fn project_inverts_film_point() {
        let f = CameraFrame::new(&cam(), 40, 30).unwrap();
        for &(x, y) in &[(0.0, 0.0), (3.25, 17.5), (40.0, 30.0)] {
            let w = f.eye + 7.0 * (f.film_point(x, y) - f.eye);
            let p = f.project(w).unwrap();
            assert!((p - DVec2::new(x, y)).length() < 1e-9, "{p:?}");
        }
        assert!(f.project(f.eye - f.forward).is_none());
        // Far from the origin too: project inverts the primary rays, both relative to the
        // eye (the absolute film point, 1 from an eye at 10^12, is off by 10^-4).
        let far = Camera {
            eye: DVec3::new(1e12, -2e12, 3e12),
            target: DVec3::new(1e12 + 4.0, -2e12 + 1.0, 3e12 + 7.0),
            ..cam()
        };
        let f = CameraFrame::new(&far, 40, 30).unwrap();
        for &(x, y) in &[(0.0, 0.0), (3.25, 17.5), (40.0, 30.0)] {
            let r = f.primary_ray(x, y);
            let p = f.project(r.origin + 1e6 * r.dir).unwrap();
            assert!((p - DVec2::new(x, y)).length() < 1e-6, "{p:?}");
        }
    }

    #[test]
    fn degenerate_cameras_are_errors() {
        let mut c = cam();
        c.up = DVec3::Z;
        assert!(CameraFrame::new(&c, 8, 8).is_err());
        let mut c = cam();
        c.target = c.eye;
        assert!(CameraFrame::new(&c, 8, 8).is_err());
        let mut c = cam();
        c.fov_y_deg = 180.0;
        assert!(CameraFrame::new(&c, 8, 8).is_err());
        c.fov_y_deg = f64::NAN;
        assert!(CameraFrame::new(&c, 8, 8).is_err());
        assert!(CameraFrame::new(&cam(), 0, 8).is_err());
    }
}
