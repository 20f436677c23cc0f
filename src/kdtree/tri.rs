//! Watertight ray/triangle intersection (Woop, Benthin & Wald 2013) in f64.
//!
//! The ray is moved to the origin, its dominant axis becomes z, and a shear maps its direction
//! to +z. A triangle is then tested in 2D at the origin with three edge functions. Each edge
//! function whose value is within its rounding error bound of zero is recomputed exactly
//! (two-product and an expansion sign), so the sign is exact for the sheared coordinates. Two
//! triangles sharing an edge compute that edge's function from the same sheared vertices with
//! the roles swapped, so they get exactly negated values: a ray through the edge or a shared
//! vertex is inside at least one of them (zero counts as inside).

use beams::tol::KD_EDGE_ERRBOUND;
use glam::DVec3;

/// Per-ray constants of the watertight test.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RayShear {
    origin: [f64; 3],
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f64,
    sy: f64,
    sz: f64,
}

impl RayShear {
    /// `None` for a zero or non-finite direction or a non-finite origin.
    pub(crate) fn new(origin: DVec3, dir: DVec3) -> Option<RayShear> {
        if !origin.is_finite() || !dir.is_finite() {
            return None;
        }
        let ad = dir.abs();
        // Dominant axis becomes z; x, y follow cyclically (swapped to keep the winding when the
        // dominant component is negative).
        let kz = if ad.x >= ad.y && ad.x >= ad.z {
            0
        } else if ad.y >= ad.z {
            1
        } else {
            2
        };
        let d = dir.to_array();
        if d[kz] == 0.0 {
            return None;
        }
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let sz = 1.0 / d[kz];
        let sx = d[kx] * sz;
        let sy = d[ky] * sz;
        if !(sx.is_finite() && sy.is_finite() && sz.is_finite()) {
            return None;
        }
        Some(RayShear {
            origin: origin.to_array(),
            kx,
            ky,
            kz,
            sx,
            sy,
            sz,
        })
    }

    /// Hit `(t, u, v)` with `t_min < t < t_max`; `u`, `v` weigh vertices 1 and 2.
    #[inline]
    pub(crate) fn intersect(
        &self,
        tri: &[DVec3; 3],
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, f64, f64)> {
        let o = self.origin;
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        // Step 1: vertices relative to the origin, sheared to ray space.
        let rel = |p: DVec3| {
            let p = p.to_array();
            [p[0] - o[0], p[1] - o[1], p[2] - o[2]]
        };
        let a = rel(tri[0]);
        let b = rel(tri[1]);
        let c = rel(tri[2]);
        let ax = a[kx] - self.sx * a[kz];
        let ay = a[ky] - self.sy * a[kz];
        let bx = b[kx] - self.sx * b[kz];
        let by = b[ky] - self.sy * b[kz];
        let cx = c[kx] - self.sx * c[kz];
        let cy = c[ky] - self.sy * c[kz];
        // Step 2: edge functions with exact sign (u: edge BC, weight of A; v: CA; w: AB).
        let u = edge(cx, by, cy, bx);
        let v = edge(ax, cy, ay, cx);
        let w = edge(bx, ay, by, ax);
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        // Step 3: interpolated z gives t (the shear makes z distance along the ray).
        let tz = u * (self.sz * a[kz]) + v * (self.sz * b[kz]) + w * (self.sz * c[kz]);
        let t = tz / det;
        if !(t > t_min && t < t_max) {
            return None;
        }
        let inv = 1.0 / det;
        Some((t, v * inv, w * inv))
    }
}

/// `a*d - b*c`, with the sign exact: the plain evaluation when it is clear of its error bound,
/// else the exact expansion rounded once (nonzero exactly when the true value is).
#[inline]
fn edge(a: f64, d: f64, b: f64, c: f64) -> f64 {
    let p = a * d;
    let q = b * c;
    let r = p - q;
    if r.abs() > KD_EDGE_ERRBOUND * (p.abs() + q.abs()) {
        return r;
    }
    edge_exact(a, d, b, c)
}

#[cold]
fn edge_exact(a: f64, d: f64, b: f64, c: f64) -> f64 {
    // p + pe = a*d and q + qe = b*c exactly (FMA two-product).
    let p = a * d;
    let pe = a.mul_add(d, -p);
    let q = b * c;
    let qe = b.mul_add(c, -q);
    // (p + pe) - (q + qe) as a nonoverlapping expansion x0..x3 (Shewchuk's two-two-diff).
    let (i, x0) = two_sum(pe, -qe);
    let (j, k) = two_sum(p, i);
    let (l, x1) = two_sum(k, -q);
    let (x3, x2) = two_sum(j, l);
    // Summing smallest first keeps the sign of the largest nonzero component.
    ((x0 + x1) + x2) + x3
}

/// Knuth's two-sum: `s + e == a + b` exactly.
#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    (s, e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_edge_sign_on_near_cancellation() {
        // (1 + 2^-30)^2 - (1 + 2^-29) = 2^-60: the plain evaluation rounds it to 0.
        let x = 1.0 + 2f64.powi(-30);
        let y = 1.0 + 2f64.powi(-29);
        assert_eq!(x * x - y, 0.0);
        assert_eq!(edge(x, x, y, 1.0), 2f64.powi(-60));
        assert_eq!(edge(y, 1.0, x, x), -(2f64.powi(-60)));
        // Exactly zero stays zero.
        assert_eq!(edge(3.0, 5.0, 15.0, 1.0), 0.0);
        assert_eq!(edge_exact(0.1, 0.3, 0.3, 0.1), 0.0);
    }

    #[test]
    fn edge_is_antisymmetric() {
        // Deterministic pseudo-random inputs; the swapped evaluation must be the exact negation.
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..10_000 {
            let (a, d, b, c) = (r(), r(), r(), r());
            assert_eq!(edge(a, d, b, c), -edge(b, c, a, d));
            let (a2, d2) = (b * 1.0, c);
            assert_eq!(edge(a2, d2, b, c), 0.0);
        }
    }

    #[test]
    fn hit_reports_t_and_barycentrics() {
        let tri = [
            DVec3::new(0.0, 0.0, 5.0),
            DVec3::new(1.0, 0.0, 5.0),
            DVec3::new(0.0, 1.0, 5.0),
        ];
        let rs = RayShear::new(DVec3::new(0.25, 0.5, 0.0), DVec3::new(0.0, 0.0, 2.0)).unwrap();
        let (t, u, v) = rs.intersect(&tri, 0.0, f64::INFINITY).unwrap();
        assert!((t - 2.5).abs() < 1e-15);
        assert!((u - 0.25).abs() < 1e-15 && (v - 0.5).abs() < 1e-15);
        // Outside, behind, and beyond t_max.
        let rs2 = RayShear::new(DVec3::new(0.75, 0.5, 0.0), DVec3::Z).unwrap();
        assert!(rs2.intersect(&tri, 0.0, f64::INFINITY).is_none());
        assert!(rs.intersect(&tri, 3.0, f64::INFINITY).is_none());
        assert!(rs.intersect(&tri, 0.0, 2.0).is_none());
        // Degenerate input.
        assert!(RayShear::new(DVec3::ZERO, DVec3::ZERO).is_none());
        assert!(RayShear::new(DVec3::NAN, DVec3::Z).is_none());
    }
}
