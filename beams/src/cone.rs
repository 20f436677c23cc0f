//! Elliptic cones: an apex, a frame (as for beams) and an elliptic cross-section in the frame.
//!
//! The rays are `apex + t (P(x, y) - apex)` for `(x, y)` in the ellipse, `near <= t <= far`
//! (the same ray parameter as [`crate::beam`]). The affine map [`Ellipse::to_unit_disk`] sends
//! the ellipse onto the unit disk; areas in the frame are `|det|` of the inverse map (`a b`)
//! times areas in the disk's coordinates.

use glam::{DAffine2, DMat2, DVec2, DVec3};

use crate::beam::{Beam, Frame, Projector};
use crate::poly;

/// An ellipse in a 2D frame: centre, semi-axes `(a, b)` along the directions at `angle` and
/// `angle + pi/2` (radians, counter-clockwise from the frame's x axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipse {
    pub center: DVec2,
    pub semi_axes: DVec2,
    pub angle: f64,
}

impl Ellipse {
    /// The circle of radius `r` about `center`.
    pub fn circle(center: DVec2, r: f64) -> Ellipse {
        Ellipse {
            center,
            semi_axes: DVec2::splat(r),
            angle: 0.0,
        }
    }

    /// True when finite with positive semi-axes.
    pub fn is_valid(&self) -> bool {
        self.center.is_finite()
            && self.angle.is_finite()
            && self.semi_axes.is_finite()
            && self.semi_axes.x > 0.0
            && self.semi_axes.y > 0.0
    }

    /// Map from the unit disk onto the ellipse: `p -> center + R(angle) diag(a, b) p`.
    pub fn from_unit_disk(&self) -> DAffine2 {
        let (s, c) = self.angle.sin_cos();
        let m = DMat2::from_cols(
            DVec2::new(c, s) * self.semi_axes.x,
            DVec2::new(-s, c) * self.semi_axes.y,
        );
        DAffine2::from_mat2_translation(m, self.center)
    }

    /// Map from the ellipse onto the unit disk: `p -> diag(1/a, 1/b) R(-angle) (p - center)`.
    pub fn to_unit_disk(&self) -> DAffine2 {
        let (s, c) = self.angle.sin_cos();
        let m = DMat2::from_cols(
            DVec2::new(c / self.semi_axes.x, -s / self.semi_axes.y),
            DVec2::new(s / self.semi_axes.x, c / self.semi_axes.y),
        );
        DAffine2::from_mat2_translation(m, -(m * self.center))
    }

    /// Determinant of [`Ellipse::to_unit_disk`]: `1 / (a b)`.
    pub fn to_unit_disk_det(&self) -> f64 {
        1.0 / (self.semi_axes.x * self.semi_axes.y)
    }

    /// Area `pi a b`.
    pub fn area(&self) -> f64 {
        std::f64::consts::PI * self.semi_axes.x * self.semi_axes.y
    }

    /// True when `p` is in the closed ellipse.
    pub fn contains(&self, p: DVec2) -> bool {
        let q = self.to_unit_disk().transform_point2(p);
        q.length_squared() <= 1.0
    }

    /// A convex counter-clockwise `n`-gon (`n >= 3`) that circumscribes the ellipse
    /// (`circumscribed = true`, every edge tangent to it) or is inscribed in it (vertices on
    /// it). Both are affine images of regular polygons about the unit circle.
    pub fn polygon(&self, n: usize, circumscribed: bool) -> Vec<DVec2> {
        let n = n.max(3);
        let r = if circumscribed {
            1.0 / (std::f64::consts::PI / n as f64).cos()
        } else {
            1.0
        };
        let m = self.from_unit_disk();
        let put = |u: DVec2| m.transform_point2(u * r);
        match unit_polygon(n) {
            Some(unit) => unit.iter().map(|&u| put(u)).collect(),
            None => (0..n).map(|k| put(unit_vertex(k, n))).collect(),
        }
    }
}

/// Vertex `k` of the regular `n`-gon on the unit circle used by [`Ellipse::polygon`].
fn unit_vertex(k: usize, n: usize) -> DVec2 {
    let a = std::f64::consts::TAU * (k as f64 + 0.5) / n as f64;
    DVec2::new(a.cos(), a.sin())
}

/// The [`unit_vertex`]es of the `n`-gon, computed once, for the sides every cone asks for
/// ([`crate::cull::CONE_CULL_SIDES`] twice per cone culler, [`crate::clip::CONE_CLIP_SIDES`]
/// per clip and per conetrace pixel): per shadow cone their sines and cosines were a fifth
/// of a sphere-lit render's time. The same values, so the polygons are those computed vertex
/// by vertex.
fn unit_polygon(n: usize) -> Option<&'static [DVec2]> {
    use std::sync::OnceLock;
    const CULL: usize = crate::cull::CONE_CULL_SIDES;
    const CLIP: usize = crate::clip::CONE_CLIP_SIDES;
    static UNIT_CULL: OnceLock<[DVec2; CULL]> = OnceLock::new();
    static UNIT_CLIP: OnceLock<[DVec2; CLIP]> = OnceLock::new();
    match n {
        CULL => Some(UNIT_CULL.get_or_init(|| std::array::from_fn(|k| unit_vertex(k, CULL)))),
        CLIP => Some(UNIT_CLIP.get_or_init(|| std::array::from_fn(|k| unit_vertex(k, CLIP)))),
        _ => None,
    }
}

/// An elliptic cone. Build it with [`Cone::new`].
#[derive(Clone, Debug, PartialEq)]
pub struct Cone {
    pub apex: DVec3,
    pub frame: Frame,
    pub ellipse: Ellipse,
    /// Ray-parameter bounds as in [`Beam`].
    pub near: f64,
    pub far: f64,
}

impl Cone {
    /// `None` for non-finite input, a degenerate ellipse, an apex on the frame plane or bad
    /// `near`/`far` (`0 <= near < far` required; `far` may be infinite).
    pub fn new(apex: DVec3, frame: Frame, ellipse: Ellipse, near: f64, far: f64) -> Option<Cone> {
        if !apex.is_finite()
            || !ellipse.is_valid()
            || near.is_nan()
            || far.is_nan()
            || !(near >= 0.0 && near < far && near.is_finite())
        {
            return None;
        }
        Projector::new(apex, &frame)?;
        Some(Cone {
            apex,
            frame,
            ellipse,
            near,
            far,
        })
    }

    /// The projector (degenerate, nothing in front, for a hand-built cone with a bad frame).
    pub fn projector(&self) -> Projector {
        Projector::new(self.apex, &self.frame).unwrap_or(Projector::degenerate(self.apex))
    }

    /// True when the 3D point lies in the cone (within `near..=far`).
    pub fn contains_point(&self, p: DVec3) -> bool {
        let h = self.projector().homogeneous(p);
        if !(h.z > 0.0 && h.z >= self.near && h.z <= self.far) {
            return false;
        }
        self.ellipse.contains(DVec2::new(h.x / h.z, h.y / h.z))
    }

    /// The pyramid beam over the circumscribed (`true`) or inscribed (`false`) `n`-gon: it
    /// contains the cone, or is contained in it, respectively. (Built directly, not through
    /// [`Beam::new`]; a hand-built cone with a bad ellipse gives a section the culler and the
    /// clipper treat as degenerate.)
    pub fn polygon_beam(&self, n: usize, circumscribed: bool) -> Beam {
        let sec = self.ellipse.polygon(n, circumscribed);
        let mut b = Beam {
            apex: self.apex,
            frame: self.frame,
            section: sec,
            near: self.near,
            far: self.far,
        };
        poly::make_ccw(&mut b.section);
        b
    }

    /// The ray through frame point `xy` (as [`Beam::ray`]).
    pub fn ray(&self, xy: DVec2) -> (DVec3, DVec3) {
        (self.apex, self.frame.point(xy) - self.apex)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ell() -> Ellipse {
        Ellipse {
            center: DVec2::new(3.0, -1.0),
            semi_axes: DVec2::new(2.0, 0.5),
            angle: 0.7,
        }
    }

    /// The tabled polygons (the cull and clip sides) are those computed vertex by vertex,
    /// bit for bit, circumscribed and inscribed, as is an untabled one; vertices at the
    /// half-step angles, counter-clockwise.
    #[test]
    fn the_tabled_polygons_are_the_computed_ones() {
        let e = ell();
        let m = e.from_unit_disk();
        let sides = [
            crate::cull::CONE_CULL_SIDES,
            crate::clip::CONE_CLIP_SIDES,
            7,
        ];
        for n in sides {
            for circ in [true, false] {
                let r = if circ {
                    1.0 / (std::f64::consts::PI / n as f64).cos()
                } else {
                    1.0
                };
                let direct: Vec<DVec2> = (0..n)
                    .map(|k| {
                        let a = std::f64::consts::TAU * (k as f64 + 0.5) / n as f64;
                        m.transform_point2(DVec2::new(a.cos(), a.sin()) * r)
                    })
                    .collect();
                assert_eq!(e.polygon(n, circ), direct, "n = {n}");
            }
        }
        for n in [8, 16] {
            let u = unit_polygon(n).expect("tabled");
            assert_eq!(u.len(), n);
            let a0 = std::f64::consts::PI / n as f64;
            assert!((u[0].y.atan2(u[0].x) - a0).abs() < 1e-15 && u[1].y > u[0].y);
        }
        assert!(unit_polygon(7).is_none());
    }

    #[test]
    fn unit_disk_maps_are_inverse() {
        let e = ell();
        let f = e.from_unit_disk();
        let g = e.to_unit_disk();
        for k in 0..16 {
            let a = k as f64 * 0.4;
            let p = DVec2::new(a.cos(), a.sin()) * 0.9;
            let back = g.transform_point2(f.transform_point2(p));
            assert!((back - p).length() < 1e-14);
        }
        assert!((g.matrix2.determinant() - e.to_unit_disk_det()).abs() < 1e-14);
        assert!((f.matrix2.determinant() * e.to_unit_disk_det() - 1.0).abs() < 1e-14);
        // The major axis end is at centre + a (cos, sin)(angle).
        let end = e.center + 2.0 * DVec2::new(0.7f64.cos(), 0.7f64.sin());
        assert!((g.transform_point2(end) - DVec2::X).length() < 1e-14);
    }

    #[test]
    fn polygons_bracket_the_ellipse() {
        let e = ell();
        let outer = e.polygon(8, true);
        let inner = e.polygon(8, false);
        assert!(poly::is_convex_ccw(&outer) && poly::is_convex_ccw(&inner));
        let (ao, ai) = (poly::signed_area(&outer), poly::signed_area(&inner));
        assert!(ai < e.area() && e.area() < ao);
        // Closed forms: regular 8-gon areas about the unit circle times a b.
        let ab = 1.0;
        let t = std::f64::consts::PI / 8.0;
        assert!((ao - 8.0 * t.tan() * ab).abs() < 1e-12);
        assert!((ai - 4.0 * (2.0 * t).sin() * ab).abs() < 1e-12);
        for v in &inner {
            assert!(crate::poly::point_in_polygon(
                *v * 0.999 + e.center * 0.001,
                &outer
            ));
        }
    }

    #[test]
    fn cone_point_test() {
        let frame = Frame {
            origin: DVec3::new(0.0, 0.0, 2.0),
            u: DVec3::X,
            v: DVec3::Y,
        };
        let c = Cone::new(
            DVec3::ZERO,
            frame,
            Ellipse::circle(DVec2::ZERO, 1.0),
            0.0,
            3.0,
        )
        .unwrap();
        assert!(c.contains_point(DVec3::new(0.4, 0.0, 1.0)));
        assert!(!c.contains_point(DVec3::new(0.6, 0.0, 1.0)));
        assert!(!c.contains_point(DVec3::new(0.0, 0.0, -1.0)));
        assert!(!c.contains_point(DVec3::new(0.0, 0.0, 6.5)));
        // A hand-built cone with a bad ellipse: culling and clipping do not panic.
        let mut bad = c.clone();
        bad.ellipse.semi_axes = DVec2::new(f64::NAN, 0.0);
        let cc = crate::cull::ConeCuller::new(&bad);
        let bx = crate::Aabb::new(DVec3::new(-1.0, -1.0, -9.0), DVec3::new(1.0, 1.0, -8.0));
        assert_eq!(cc.classify(&bx), crate::cull::Cull::Intersects);
        let tri = [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        ];
        assert!(crate::clip::project_polygon_cone(&bad, &tri, &[], 0).is_none());
        assert!(
            Cone::new(
                DVec3::ZERO,
                frame,
                Ellipse::circle(DVec2::ZERO, 0.0),
                0.0,
                1.0
            )
            .is_none()
        );
        assert!(
            Cone::new(
                DVec3::new(0.0, 0.0, 2.0),
                frame,
                Ellipse::circle(DVec2::ZERO, 1.0),
                0.0,
                1.0
            )
            .is_none()
        );
    }
}
