//! Conservative and tight beam-vs-box and cone-vs-box tests for KD-tree traversal.
//!
//! A culler is built once per beam or cone (it allocates its plane list then) and classifies
//! boxes without allocating. Guarantees:
//! - **Conservative**: `Outside` only when no point of the beam (`near <= t <= far`) is in the
//!   box, with slacks [`tol::CULL_PLANE_REL`] (relative to the distance from the apex) and
//!   [`tol::CULL_COORD_REL`] (relative to the coordinates) on every half-space test. A box that
//!   contains the apex is never `Outside`. A box with NaN coordinates is never `Outside`.
//! - **Tight**: a box is rejected when it lies beyond one side plane (tested at its extreme
//!   corner), beyond the near or far plane, beyond one of the planes through the apex and the
//!   section's bounding-rectangle edges (the separating-axis test of the box's projected
//!   corners against the section's bounding rectangle, valid without projecting), or, for a
//!   finite `far`, outside the bounding box of the frustum (the box-axis separating test).
//! - `Inside` only when the whole box is inside the beam (every corner passes every side, near
//!   and far plane with the slack on the safe side).
//!
//! Cones are culled through two pyramids: the beam over the circumscribed
//! [`CONE_CULL_SIDES`]-gon of the ellipse (contains the cone: used for `Outside`) and the beam
//! over the inscribed one (inside the cone: used for `Inside`).

use glam::{DVec2, DVec3};

use crate::Aabb;
use crate::beam::Beam;
use crate::cone::Cone;
use crate::poly;
use crate::tol;

/// Sides of the polygons bracketing a cone's ellipse. The circumscribed octagon has 5.5 % more
/// area than the ellipse: few false `Intersects`, at 8 plane tests.
pub const CONE_CULL_SIDES: usize = 8;

/// Classification of a box against a beam or cone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cull {
    /// No ray of the beam meets the box (within `near..=far`).
    Outside,
    /// The box may meet the beam.
    Intersects,
    /// The box lies entirely inside the beam.
    Inside,
}

/// A beam prepared for box tests. All planes pass through the apex and are stored by their
/// inward normal `n` (value `n . (p - apex)`).
#[derive(Clone, Debug, PartialEq)]
pub struct BeamCuller {
    apex: DVec3,
    /// Side planes first (`n_side` of them), then the bounding-rectangle planes; each with
    /// its absolute slack `CULL_COORD_REL * coords * |n|_1`.
    normals: Vec<(DVec3, f64)>,
    n_side: usize,
    /// Relative slack: `CULL_PLANE_REL + CULL_COORD_REL * coords / |origin - apex|`.
    rel: f64,
    /// `t(p) = depth . (p - apex)`, and the absolute slack of `t`.
    depth: DVec3,
    depth_abs: f64,
    near: f64,
    far: f64,
    /// Bounding box of the frustum when `far` is finite (slightly enlarged).
    hull: Option<Aabb>,
    /// A hand-built beam with a degenerate frame or bad bounds: everything `Intersects`.
    degenerate: bool,
}

#[inline]
fn select(mask_pos: DVec3, lo: DVec3, hi: DVec3) -> DVec3 {
    // Componentwise: hi where mask_pos > 0, else lo.
    DVec3::new(
        if mask_pos.x > 0.0 { hi.x } else { lo.x },
        if mask_pos.y > 0.0 { hi.y } else { lo.y },
        if mask_pos.z > 0.0 { hi.z } else { lo.z },
    )
}

impl BeamCuller {
    pub fn new(beam: &Beam) -> BeamCuller {
        let apex = beam.apex;
        // Side planes; zero normals (repeated vertices) carry no constraint: leave them out.
        let m = beam.section.len();
        // Coordinate magnitude: rounding of points and planes scales with it.
        let coords = apex.abs().max(beam.frame.origin.abs()).max_element();
        let w = (beam.frame.origin - apex).abs().max_element();
        let rel = tol::CULL_PLANE_REL + tol::CULL_COORD_REL * coords / w;
        let abs_of = |n: DVec3| tol::CULL_COORD_REL * coords * n.abs().element_sum();
        let mut normals: Vec<(DVec3, f64)> = Vec::with_capacity(m + 4);
        let mut push = |n: DVec3| normals.push((n, abs_of(n)));
        for i in 0..m {
            let n = beam
                .edge_plane(beam.section[i], beam.section[(i + 1) % m])
                .n;
            if n != DVec3::ZERO {
                push(n);
            }
        }
        let pr = beam.projector();
        // Bounding-rectangle planes, skipped where a section edge already lies on them.
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for &q in &beam.section {
            lo = lo.min(q);
            hi = hi.max(q);
        }
        let on_line = |axis: usize, val: f64| {
            (0..m).any(|i| beam.section[i][axis] == val && beam.section[(i + 1) % m][axis] == val)
        };
        let n_side = normals.len();
        let mut push = |n: DVec3| normals.push((n, abs_of(n)));
        if !on_line(0, lo.x) {
            push(pr.row_alpha - lo.x * pr.row_gamma);
        }
        if !on_line(0, hi.x) {
            push(hi.x * pr.row_gamma - pr.row_alpha);
        }
        if !on_line(1, lo.y) {
            push(pr.row_beta - lo.y * pr.row_gamma);
        }
        if !on_line(1, hi.y) {
            push(hi.y * pr.row_gamma - pr.row_beta);
        }
        let hull = (beam.far.is_finite() && !beam.section.is_empty()).then(|| {
            let mut b =
                Aabb::EMPTY.grow(apex + beam.near * (beam.frame.point(beam.section[0]) - apex));
            for &q in &beam.section {
                let d = beam.frame.point(q) - apex;
                b = b.grow(apex + beam.near * d).grow(apex + beam.far * d);
            }
            let slack = tol::CULL_PLANE_REL
                * (b.extent().max_element() + b.min.abs().max(b.max.abs()).max_element());
            Aabb::new(b.min - DVec3::splat(slack), b.max + DVec3::splat(slack))
        });
        let degenerate = pr.is_degenerate()
            || !(rel.is_finite() && beam.near >= 0.0 && beam.near < beam.far)
            || beam.section.len() < 3
            || !poly::all_finite2(&beam.section);
        BeamCuller {
            degenerate,
            apex,
            normals,
            n_side,
            rel,
            depth: pr.row_gamma,
            depth_abs: abs_of(pr.row_gamma),
            near: beam.near,
            far: beam.far,
            hull,
        }
    }

    /// Classify a box (see the module doc for the guarantees).
    pub fn classify(&self, b: &Aabb) -> Cull {
        if self.is_outside(b) {
            Cull::Outside
        } else if !self.degenerate && self.contains_box_rel(b.min - self.apex, b.max - self.apex) {
            Cull::Inside
        } else {
            Cull::Intersects
        }
    }

    /// True when [`BeamCuller::classify`] gives [`Cull::Outside`], without its `Inside` test
    /// (for the KD gathers, which only skip what is outside).
    pub fn is_outside(&self, b: &Aabb) -> bool {
        if b.min.x > b.max.x || b.min.y > b.max.y || b.min.z > b.max.z {
            return true; // empty box (NaN compares false and falls through)
        }
        if self.degenerate {
            return false;
        }
        // Step 1: box relative to the apex; a box holding the apex always intersects.
        let lo = b.min - self.apex;
        let hi = b.max - self.apex;
        if !(lo.cmpgt(DVec3::ZERO).any() || hi.cmplt(DVec3::ZERO).any()) {
            return false;
        }
        // Step 2: frustum bounding box (finite far only).
        if let Some(h) = &self.hull
            && (b.max.cmplt(h.min).any() || b.min.cmpgt(h.max).any())
        {
            return true;
        }
        // Step 3: side and bounding-rectangle planes at the box's extreme corner.
        for &(n, abs) in &self.normals {
            let pv = select(n, lo, hi);
            let val = n.dot(pv);
            if val < -(self.rel * n.abs().dot(pv.abs()) + abs) {
                return true;
            }
        }
        // Step 4: near and far planes (t along the frame normal).
        let dn = self.depth;
        let pv = select(dn, lo, hi); // corner of largest t
        let nv = select(-dn, lo, hi); // corner of smallest t
        let (tmax, tmin) = (dn.dot(pv), dn.dot(nv));
        // Slacks of t at those corners.
        let emax = self.rel * (dn.abs().dot(pv.abs()) + self.near) + self.depth_abs;
        let emin = self.rel * (dn.abs().dot(nv.abs()) + self.far) + self.depth_abs;
        tmax - self.near < -emax || (self.far.is_finite() && self.far - tmin < -emin)
    }

    /// True when the whole box (relative to the apex) passes every side, near and far plane,
    /// each with its slack on the safe side.
    #[inline]
    fn contains_box_rel(&self, lo: DVec3, hi: DVec3) -> bool {
        let dn = self.depth;
        let pv = select(dn, lo, hi);
        let nv = select(-dn, lo, hi);
        let (tmax, tmin) = (dn.dot(pv), dn.dot(nv));
        if poly::not_above(
            tmin - self.near,
            self.rel * (dn.abs().dot(nv.abs()) + self.near) + self.depth_abs,
        ) {
            return false;
        }
        if self.far.is_finite()
            && poly::not_above(
                self.far - tmax,
                self.rel * (dn.abs().dot(pv.abs()) + self.far) + self.depth_abs,
            )
        {
            return false;
        }
        self.normals[..self.n_side].iter().all(|&(n, abs)| {
            let nv = select(-n, lo, hi);
            n.dot(nv) > self.rel * n.abs().dot(nv.abs()) + abs
        })
    }

    /// True when the whole box is inside the beam (the `Inside` test alone).
    pub fn contains_box(&self, b: &Aabb) -> bool {
        if self.degenerate || b.is_empty() || !(b.min.is_finite() && b.max.is_finite()) {
            return false;
        }
        self.contains_box_rel(b.min - self.apex, b.max - self.apex)
    }
}

/// A cone prepared for box tests (two bracketing pyramids, see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct ConeCuller {
    outer: BeamCuller,
    inner: BeamCuller,
}

impl ConeCuller {
    pub fn new(cone: &Cone) -> ConeCuller {
        ConeCuller {
            outer: ConeCuller::outer(cone),
            inner: BeamCuller::new(&cone.polygon_beam(CONE_CULL_SIDES, false)),
        }
    }

    /// The outer pyramid's culler alone: its [`BeamCuller::is_outside`] is this culler's
    /// `Outside`, all a KD gather needs (half the set-up of [`ConeCuller::new`]; the shadow
    /// cones use it).
    pub fn outer(cone: &Cone) -> BeamCuller {
        BeamCuller::new(&cone.polygon_beam(CONE_CULL_SIDES, true))
    }

    pub fn classify(&self, b: &Aabb) -> Cull {
        match self.outer.classify(b) {
            Cull::Outside => Cull::Outside,
            _ if self.inner.contains_box(b) => Cull::Inside,
            _ => Cull::Intersects,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::Frame;
    use crate::cone::Ellipse;

    fn beam() -> Beam {
        let frame = Frame {
            origin: DVec3::new(-1.0, -1.0, 1.0),
            u: DVec3::X * 2.0,
            v: DVec3::Y * 2.0,
        };
        let sec = vec![
            DVec2::new(0.25, 0.25),
            DVec2::new(0.75, 0.25),
            DVec2::new(0.75, 0.75),
            DVec2::new(0.25, 0.75),
        ];
        Beam::new(DVec3::ZERO, frame, sec, 0.0, f64::INFINITY).unwrap()
    }

    fn unit_box(c: DVec3, h: f64) -> Aabb {
        Aabb::new(c - DVec3::splat(h), c + DVec3::splat(h))
    }

    #[test]
    fn basic_classification() {
        let c = BeamCuller::new(&beam());
        // The beam is |x|, |y| <= z / 2, z >= 0.
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, 10.0), 1.0)),
            Cull::Inside
        );
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, 10.0), 6.0)),
            Cull::Intersects
        );
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, -10.0), 1.0)),
            Cull::Outside
        );
        assert_eq!(
            c.classify(&unit_box(DVec3::new(20.0, 0.0, 10.0), 1.0)),
            Cull::Outside
        );
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, 0.0), 0.1)),
            Cull::Intersects
        );
        // Apex on a box corner, box behind: still not rejected.
        let b = Aabb::new(DVec3::new(-1.0, -1.0, -1.0), DVec3::ZERO);
        assert_eq!(c.classify(&b), Cull::Intersects);
        assert_eq!(c.classify(&Aabb::EMPTY), Cull::Outside);
        let nan = Aabb::new(DVec3::NAN, DVec3::NAN);
        assert_ne!(c.classify(&nan), Cull::Outside);
        // A hand-built beam with its apex on the frame plane: no panic, nothing rejected.
        let mut bad = beam();
        bad.apex = bad.frame.origin;
        let c = BeamCuller::new(&bad);
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, -10.0), 1.0)),
            Cull::Intersects
        );
        assert!(
            crate::clip::project_polygon(&bad, &unit_box(DVec3::ZERO, 1.0).corners()[..3], &[], 0)
                .is_none()
        );
    }

    #[test]
    fn near_far_and_hull() {
        let mut b = beam();
        b.near = 2.0;
        b.far = 4.0;
        let c = BeamCuller::new(&b);
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, 1.0), 0.5)),
            Cull::Outside
        );
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, 5.0), 0.5)),
            Cull::Outside
        );
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, 3.0), 0.5)),
            Cull::Inside
        );
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, 4.0), 0.5)),
            Cull::Intersects
        );
    }

    #[test]
    fn sharp_vertex_uses_bbox_planes() {
        // A thin triangle with a sharp vertex at the frame origin; a box just beyond that
        // vertex passes each side plane on its own and is rejected by the x >= 0 plane.
        let frame = Frame {
            origin: DVec3::new(0.0, 0.0, 1.0),
            u: DVec3::X,
            v: DVec3::Y,
        };
        let sec = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 0.1),
        ];
        let b = Beam::new(DVec3::ZERO, frame, sec, 0.0, f64::INFINITY).unwrap();
        let c = BeamCuller::new(&b);
        let bx = unit_box(DVec3::new(-0.2, 0.0, 1.0), 0.05);
        for pl in b.side_planes() {
            let corners = bx.corners();
            assert!(corners.iter().any(|&p| pl.eval(p) > 0.0));
        }
        assert_eq!(c.classify(&bx), Cull::Outside);
    }

    #[test]
    fn cone_classification() {
        let frame = Frame {
            origin: DVec3::new(0.0, 0.0, 1.0),
            u: DVec3::X,
            v: DVec3::Y,
        };
        let cone = Cone::new(
            DVec3::ZERO,
            frame,
            Ellipse::circle(DVec2::ZERO, 0.5),
            0.0,
            f64::INFINITY,
        )
        .unwrap();
        let c = ConeCuller::new(&cone);
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, 10.0), 1.0)),
            Cull::Inside
        );
        // Just outside the circle's diagonal but inside its bounding square.
        assert_eq!(
            c.classify(&unit_box(DVec3::new(4.2, 4.2, 10.0), 0.3)),
            Cull::Outside
        );
        assert_eq!(
            c.classify(&unit_box(DVec3::new(0.0, 0.0, -3.0), 1.0)),
            Cull::Outside
        );
        assert_eq!(
            c.classify(&unit_box(DVec3::new(5.0, 0.0, 10.0), 0.3)),
            Cull::Intersects
        );
    }
}
