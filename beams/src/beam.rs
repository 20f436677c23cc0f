//! Pyramid beams: an apex, a 2D frame on a projection plane and a convex cross-section.
//!
//! # Parametrisation
//! The frame plane point with coordinates `(x, y)` is `P(x, y) = origin + x u + y v`; `u` and
//! `v` are linearly independent but need not be unit or orthogonal (the camera uses pixel
//! units). The beam's rays are `apex + t (P(x, y) - apex)` for `(x, y)` in the section, so
//! `t = 1` on the frame plane and `t` is affine in the distance from the apex along the frame
//! normal. [`Beam::near`] and [`Beam::far`] bound **that ray parameter `t`** (`far` may be
//! `f64::INFINITY`). The inverse depth of [`crate::Facet`] is `1 / t` of the same rays.
//!
//! For a 3D point `p`, write `p - apex = alpha u + beta v + gamma w` with
//! `w = origin - apex`. Then `t = gamma` and `(x, y) = (alpha, beta) / gamma`; the point is in
//! front of the apex when `gamma > 0`.

use glam::{DVec2, DVec3};

use crate::poly::{self, Plane};
use crate::tol;

/// A 2D frame on a plane in 3D: `(x, y) -> origin + x u + y v`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub origin: DVec3,
    pub u: DVec3,
    pub v: DVec3,
}

impl Frame {
    /// The plane point with frame coordinates `p`.
    #[inline]
    pub fn point(&self, p: DVec2) -> DVec3 {
        self.origin + p.x * self.u + p.y * self.v
    }

    /// `u x v` (not normalised).
    pub fn normal(&self) -> DVec3 {
        self.u.cross(self.v)
    }
}

/// Precomputed inverse of the basis `(u, v, w = origin - apex)`: the rows give `alpha`,
/// `beta`, `gamma` of `p - apex` (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projector {
    pub apex: DVec3,
    pub row_alpha: DVec3,
    pub row_beta: DVec3,
    pub row_gamma: DVec3,
}

impl Projector {
    /// `None` when the apex lies on the frame plane or the frame is degenerate or not finite.
    pub fn new(apex: DVec3, frame: &Frame) -> Option<Projector> {
        let (u, v, w) = (frame.u, frame.v, frame.origin - apex);
        let det = u.cross(v).dot(w);
        let scale = u.length() * v.length() * w.length();
        if !(det.is_finite() && scale.is_finite()) || det.abs() <= tol::EDGE_ON_REL * scale {
            return None;
        }
        let inv = 1.0 / det;
        Some(Projector {
            apex,
            row_alpha: v.cross(w) * inv,
            row_beta: w.cross(u) * inv,
            row_gamma: u.cross(v) * inv,
        })
    }

    /// The projector of a degenerate frame: all rows zero, so every point has `t = 0` (not in
    /// front). Users check [`Projector::is_degenerate`] to skip such beams.
    pub fn degenerate(apex: DVec3) -> Projector {
        Projector {
            apex,
            row_alpha: DVec3::ZERO,
            row_beta: DVec3::ZERO,
            row_gamma: DVec3::ZERO,
        }
    }

    pub fn is_degenerate(&self) -> bool {
        self.row_gamma == DVec3::ZERO || !self.apex.is_finite()
    }

    /// `(alpha, beta, gamma)` of `p - apex`.
    #[inline]
    pub fn homogeneous(&self, p: DVec3) -> DVec3 {
        let d = p - self.apex;
        DVec3::new(
            self.row_alpha.dot(d),
            self.row_beta.dot(d),
            self.row_gamma.dot(d),
        )
    }

    /// Ray parameter `t` of `p` (its `gamma`).
    #[inline]
    pub fn t_of(&self, p: DVec3) -> f64 {
        self.row_gamma.dot(p - self.apex)
    }
}

/// A pyramid beam. Build it with [`Beam::new`] (which checks and orients the section) or
/// [`Beam::towards_polygon`]; the fields are public for reading.
#[derive(Clone, Debug, PartialEq)]
pub struct Beam {
    pub apex: DVec3,
    pub frame: Frame,
    /// Convex, counter-clockwise in the frame, at least 3 vertices.
    pub section: Vec<DVec2>,
    /// Ray-parameter bounds `near <= t <= far` (`t = 1` on the frame plane), `0 <= near < far`.
    pub near: f64,
    pub far: f64,
}

/// Where a 3D point is as seen from the apex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    /// Frame coordinates of the ray through the point (meaningless unless `in_front`).
    pub xy: DVec2,
    /// Ray parameter of the point (`t = 1` on the frame plane, `t > 0` in front of the apex).
    pub t: f64,
    pub in_front: bool,
}

impl Beam {
    /// A beam with the given section (convex; either orientation, made counter-clockwise).
    /// `None` when the input is not finite, the section is not convex with positive area, the
    /// apex lies on the frame plane, or `near`/`far` are not `0 <= near < far`.
    pub fn new(
        apex: DVec3,
        frame: Frame,
        section: Vec<DVec2>,
        near: f64,
        far: f64,
    ) -> Option<Beam> {
        let mut section = section;
        poly::dedup_closed(&mut section);
        poly::make_ccw(&mut section);
        if !apex.is_finite()
            || !poly::is_convex_ccw(&section)
            || near.is_nan()
            || far.is_nan()
            || !(near >= 0.0 && near < far && near.is_finite())
        {
            return None;
        }
        Projector::new(apex, &frame)?;
        Some(Beam {
            apex,
            frame,
            section,
            near,
            far,
        })
    }

    /// A beam from `apex` towards a convex planar 3D polygon (an area light seen from a
    /// shading point): the frame lies in the polygon's plane with `origin` at its first vertex
    /// and `u`, `v` orthonormal, the section is the polygon, `near = 0` and `far = 1` (the
    /// polygon's plane). `None` for a degenerate or non-convex polygon or an apex in its plane.
    pub fn towards_polygon(apex: DVec3, polygon: &[DVec3]) -> Option<Beam> {
        if polygon.len() < 3 || !poly::all_finite3(polygon) || !apex.is_finite() {
            return None;
        }
        let nrm = poly::newell_normal(polygon);
        let ext = polygon_extent(polygon);
        if poly::not_above(nrm.length(), tol::DEGENERATE_AREA_REL * ext * ext) {
            return None;
        }
        let n = nrm.normalize();
        let o = polygon[0];
        // u along the longest edge from the first vertex direction, projected into the plane.
        let mut best = DVec3::ZERO;
        for &p in &polygon[1..] {
            let d = p - o;
            if d.length_squared() > best.length_squared() {
                best = d;
            }
        }
        let u = (best - n * n.dot(best)).normalize();
        let v = n.cross(u);
        let frame = Frame { origin: o, u, v };
        let section: Vec<DVec2> = polygon
            .iter()
            .map(|&p| DVec2::new((p - o).dot(u), (p - o).dot(v)))
            .collect();
        Beam::new(apex, frame, section, 0.0, 1.0)
    }

    /// Move the apex to `apex`, keeping frame, section and `near`/`far`: for a beam from
    /// [`Beam::towards_polygon`], whose frame and section depend on the polygon only, this is
    /// the beam `towards_polygon(apex, polygon)` without recomputing (or allocating) them.
    /// `false`, and the beam unchanged, when `apex` is not finite or lies on the frame plane
    /// (where `towards_polygon` gives `None`).
    pub fn set_apex(&mut self, apex: DVec3) -> bool {
        if !apex.is_finite() || Projector::new(apex, &self.frame).is_none() {
            return false;
        }
        self.apex = apex;
        true
    }

    /// The projector of this beam. A beam built by hand (public fields) with a degenerate
    /// frame gets [`Projector::degenerate`]: nothing is in front of it.
    pub fn projector(&self) -> Projector {
        Projector::new(self.apex, &self.frame).unwrap_or(Projector::degenerate(self.apex))
    }

    /// Map a 3D point to the frame as seen from the apex.
    pub fn project(&self, p: DVec3) -> Projected {
        let h = self.projector().homogeneous(p);
        let in_front = h.z > 0.0 && h.is_finite();
        let xy = if in_front {
            DVec2::new(h.x / h.z, h.y / h.z)
        } else {
            DVec2::ZERO
        };
        Projected {
            xy,
            t: h.z,
            in_front,
        }
    }

    /// The ray through frame point `xy`: `(origin, direction)` with the point at parameter
    /// `t` being `origin + t * direction` (`t = 1` on the frame plane).
    pub fn ray(&self, xy: DVec2) -> (DVec3, DVec3) {
        (self.apex, self.frame.point(xy) - self.apex)
    }

    /// Sign `s` with `s * ((A - apex) x (B - apex))` pointing into the beam for a
    /// counter-clockwise section edge `A -> B` (the orientation of the frame seen from the
    /// apex).
    fn inward_sign(&self) -> f64 {
        let s = self.frame.normal().dot(self.frame.origin - self.apex);
        if s > 0.0 { 1.0 } else { -1.0 }
    }

    /// The plane through the apex and frame points `a`, `b`, with the left of `a -> b` inside.
    /// Computed in a canonical (lexicographic) order of `a`, `b`, so that the plane of `b -> a`
    /// is the bit-identical negation. The normal is `(P(lo) - apex) x ((hi - lo) in 3D)`:
    /// the edge vector comes from the 2D difference, so it keeps its relative precision for
    /// short edges (where `P(hi) - P(lo)` would cancel).
    pub fn edge_plane(&self, a: DVec2, b: DVec2) -> Plane {
        let swap = (b.x, b.y) < (a.x, a.y);
        let (lo, hi) = if swap { (b, a) } else { (a, b) };
        // Relative to the apex first: P(lo) - apex = (origin - apex) + lo.x u + lo.y v keeps
        // its precision far from the world origin.
        let pa = (self.frame.origin - self.apex) + lo.x * self.frame.u + lo.y * self.frame.v;
        let e = hi - lo;
        let edge = e.x * self.frame.u + e.y * self.frame.v;
        let n = pa.cross(edge);
        let sign = if swap {
            -self.inward_sign()
        } else {
            self.inward_sign()
        };
        let n = n * sign;
        Plane {
            n,
            d: -n.dot(self.apex),
        }
    }

    /// The side planes, one per section edge `i -> i+1`, oriented inwards.
    pub fn side_planes(&self) -> Vec<Plane> {
        let m = self.section.len();
        (0..m)
            .map(|i| self.edge_plane(self.section[i], self.section[(i + 1) % m]))
            .collect()
    }

    /// The near plane `t >= near` as a half-space.
    pub fn near_plane(&self) -> Plane {
        let pr = self.projector();
        Plane {
            n: pr.row_gamma,
            d: -pr.row_gamma.dot(self.apex) - self.near,
        }
    }

    /// The far plane `t <= far` as a half-space (`None` when `far` is infinite).
    pub fn far_plane(&self) -> Option<Plane> {
        if !self.far.is_finite() {
            return None;
        }
        let pr = self.projector();
        Some(Plane {
            n: -pr.row_gamma,
            d: pr.row_gamma.dot(self.apex) + self.far,
        })
    }

    /// Area of the section in frame units.
    pub fn section_area(&self) -> f64 {
        poly::signed_area(&self.section)
    }

    /// The sub-beam through the 2D convex `piece` (clipped to this section); `None` when
    /// nothing of positive area is left.
    pub fn sub_beam(&self, piece: &[DVec2]) -> Option<Beam> {
        let mut p = piece.to_vec();
        poly::make_ccw(&mut p);
        let c = poly::clip_convex(&p, &self.section);
        let ext = section_extent(&self.section);
        if poly::signed_area(&c) <= tol::DEGENERATE_AREA_REL * ext * ext {
            return None;
        }
        Beam::new(self.apex, self.frame, c, self.near, self.far)
    }

    /// Split into sub-beams, one per convex piece with positive area inside the section.
    pub fn split(&self, pieces: &[Vec<DVec2>]) -> Vec<Beam> {
        pieces.iter().filter_map(|p| self.sub_beam(p)).collect()
    }
}

/// Largest coordinate extent of a 3D point set.
pub(crate) fn polygon_extent(p: &[DVec3]) -> f64 {
    let b = crate::Aabb::from_points(p);
    b.extent().max_element()
}

/// Largest coordinate extent of a 2D point set.
pub(crate) fn section_extent(p: &[DVec2]) -> f64 {
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for &q in p {
        lo = lo.min(q);
        hi = hi.max(q);
    }
    (hi - lo).max_element().max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_apex_is_towards_polygon_from_the_new_apex() {
        let light = [
            DVec3::new(343.0, 548.7, 227.0),
            DVec3::new(343.0, 548.7, 332.0),
            DVec3::new(213.0, 548.7, 332.0),
            DVec3::new(213.0, 548.7, 227.0),
        ];
        let mut b = Beam::towards_polygon(DVec3::new(1.0, 2.0, 3.0), &light).unwrap();
        for (k, &apex) in [
            DVec3::new(300.0, 100.0, 200.0),
            DVec3::new(-5.0, 1000.0, 7.5),
            DVec3::new(278.0, 0.0, 280.0),
        ]
        .iter()
        .enumerate()
        {
            assert!(b.set_apex(apex), "{k}");
            assert_eq!(Some(b.clone()), Beam::towards_polygon(apex, &light));
        }
        // In the light's plane, or not finite: refused like towards_polygon, beam unchanged.
        let before = b.clone();
        for apex in [DVec3::new(0.0, 548.7, 0.0), DVec3::NAN] {
            assert!(!b.set_apex(apex));
            assert_eq!(Beam::towards_polygon(apex, &light), None);
            assert_eq!(b, before);
        }
    }
    use proptest::prelude::*;

    fn pixel_beam() -> Beam {
        // Camera-like: apex at origin, image plane z = 1, pixel units 0.01, v pointing down.
        let frame = Frame {
            origin: DVec3::new(-0.5, 0.5, 1.0),
            u: DVec3::new(0.01, 0.0, 0.0),
            v: DVec3::new(0.0, -0.01, 0.0),
        };
        let sec = vec![
            DVec2::new(10.0, 20.0),
            DVec2::new(11.0, 20.0),
            DVec2::new(11.0, 21.0),
            DVec2::new(10.0, 21.0),
        ];
        Beam::new(DVec3::ZERO, frame, sec, 0.0, f64::INFINITY).unwrap()
    }

    #[test]
    fn side_planes_contain_interior_rays() {
        let b = pixel_beam();
        let planes = b.side_planes();
        let (o, d) = b.ray(DVec2::new(10.5, 20.5));
        for t in [0.5, 1.0, 7.0] {
            for pl in &planes {
                assert!(pl.eval(o + t * d) > 0.0);
            }
        }
        let (o, d) = b.ray(DVec2::new(11.5, 20.5));
        assert!(planes.iter().any(|pl| pl.eval(o + 2.0 * d) < 0.0));
    }

    #[test]
    fn shared_edge_planes_are_negated_bit_identically() {
        let b = pixel_beam();
        let a = DVec2::new(10.3, 20.1);
        let c = DVec2::new(10.9, 20.7);
        let p1 = b.edge_plane(a, c);
        let p2 = b.edge_plane(c, a);
        assert_eq!(p1.n, -p2.n);
        assert_eq!(p1.d, -p2.d);
        // Two sub-beams sharing the diagonal.
        let s1 = b
            .sub_beam(&[
                DVec2::new(10.0, 20.0),
                DVec2::new(11.0, 20.0),
                DVec2::new(11.0, 21.0),
            ])
            .unwrap();
        let s2 = b
            .sub_beam(&[
                DVec2::new(10.0, 20.0),
                DVec2::new(11.0, 21.0),
                DVec2::new(10.0, 21.0),
            ])
            .unwrap();
        let pl1 = s1.side_planes();
        let pl2 = s2.side_planes();
        let shared = pl1
            .iter()
            .any(|p| pl2.iter().any(|q| p.n == -q.n && p.d == -q.d));
        assert!(shared);
    }

    #[test]
    fn near_far_planes() {
        let mut b = pixel_beam();
        b.near = 2.0;
        b.far = 3.0;
        let (o, d) = b.ray(DVec2::new(10.5, 20.5));
        assert!(b.near_plane().eval(o + 2.5 * d) > 0.0);
        assert!(b.near_plane().eval(o + 1.5 * d) < 0.0);
        assert!(b.far_plane().unwrap().eval(o + 2.5 * d) > 0.0);
        assert!(b.far_plane().unwrap().eval(o + 3.5 * d) < 0.0);
    }

    #[test]
    fn towards_polygon_frame_is_in_the_plane() {
        let light = [
            DVec3::new(343.0, 548.7, 227.0),
            DVec3::new(343.0, 548.7, 332.0),
            DVec3::new(213.0, 548.7, 332.0),
            DVec3::new(213.0, 548.7, 227.0),
        ];
        let apex = DVec3::new(278.0, 0.0, 280.0);
        let b = Beam::towards_polygon(apex, &light).unwrap();
        assert!((b.section_area() - 130.0 * 105.0).abs() < 1e-9);
        for &l in &light {
            let pr = b.project(l);
            assert!(pr.in_front && (pr.t - 1.0).abs() < 1e-12);
            assert!((b.frame.point(pr.xy) - l).length() < 1e-9);
        }
        assert!(Beam::towards_polygon(DVec3::new(0.0, 548.7, 0.0), &light).is_none());
        assert!(Beam::towards_polygon(apex, &light[..2]).is_none());
    }

    #[test]
    fn bad_beams_are_refused() {
        let b = pixel_beam();
        let f = b.frame;
        assert!(Beam::new(DVec3::NAN, f, b.section.clone(), 0.0, 1.0).is_none());
        assert!(Beam::new(b.apex, f, b.section.clone(), 1.0, 1.0).is_none());
        assert!(
            Beam::new(
                b.apex,
                f,
                vec![DVec2::ZERO, DVec2::X, DVec2::X * 2.0],
                0.0,
                1.0
            )
            .is_none()
        );
        let on_plane = f.point(DVec2::new(3.0, 4.0));
        assert!(Beam::new(on_plane, f, b.section.clone(), 0.0, 1.0).is_none());
        assert!(b.sub_beam(&[DVec2::ZERO, DVec2::X, DVec2::Y]).is_none());
    }

    proptest! {
        #[test]
        fn round_trip_3d_2d_ray(
            ax in -5.0..5.0f64, ay in -5.0..5.0f64, az in -5.0..5.0f64,
            ux in -2.0..2.0f64, uy in -2.0..2.0f64, uz in -2.0..2.0f64,
            vx in -2.0..2.0f64, vy in -2.0..2.0f64, vz in -2.0..2.0f64,
            px in -9.0..9.0f64, py in -9.0..9.0f64, pz in -9.0..9.0f64,
        ) {
            let apex = DVec3::new(ax, ay, az);
            let frame = Frame { origin: DVec3::new(1.0, 2.0, 3.0), u: DVec3::new(ux, uy, uz), v: DVec3::new(vx, vy, vz) };
            let sec = vec![DVec2::ZERO, DVec2::X, DVec2::Y];
            let Some(b) = Beam::new(apex, frame, sec, 0.0, f64::INFINITY) else { return Ok(()); };
            // Keep the basis reasonably conditioned (relative determinant above 0.05).
            let w = frame.origin - apex;
            prop_assume!(frame.normal().dot(w).abs() > 0.05 * frame.u.length() * frame.v.length() * w.length());
            let p = DVec3::new(px, py, pz);
            let pr = b.project(p);
            let (o, d) = b.ray(pr.xy);
            // Distance of p from the apex along the frame normal decides "in front".
            let nrm = frame.normal();
            let side = nrm.dot(p - apex) * nrm.dot(frame.origin - apex);
            prop_assume!(side.abs() > 1e-6 * nrm.length_squared() * (p - apex).length() * (frame.origin - apex).length());
            prop_assert_eq!(pr.in_front, side > 0.0);
            if pr.in_front {
                let back = o + pr.t * d;
                let scale = 1.0 + (p - apex).length();
                prop_assert!((back - p).length() < 1e-7 * scale * (1.0 + pr.xy.length()), "{back} vs {p}");
            }
        }
    }
}
