//! Watertight ray/triangle intersection (Woop, Benthin & Wald 2013) in f64.
//!
//! The ray is moved to the origin, its dominant axis becomes z, and a shear maps its direction
//! to +z. A triangle is then tested in 2D at the origin with three edge functions. Each edge
//! function whose value is within its rounding error bound of zero is recomputed exactly
//! (two-product and an expansion sign), so the sign is exact for the sheared coordinates. Two
//! triangles sharing an edge compute that edge's function from the same sheared vertices with
//! the roles swapped, so they get exactly negated values: a ray through the edge or a shared
//! vertex is inside at least one of them (zero counts as inside).

use super::PACKET;
use super::lanes::V4;
use beams::tol::KD_EDGE_ERRBOUND;
use glam::DVec3;

/// Per-ray constants of the watertight test.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RayShear {
    origin: [f64; 3],
    /// Dominant axis of the direction (becomes z); x and y are the next two axes cyclically.
    pub(crate) kz: usize,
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
        // Dominant axis becomes z; x, y follow cyclically. (Woop et al. swap x and y for a
        // negative z to keep the winding; we accept either winding, and the swap would only
        // negate the three edge functions exactly, so t and the barycentrics are the same.)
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
        let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
        let sz = 1.0 / d[kz];
        let sx = d[kx] * sz;
        let sy = d[ky] * sz;
        if !(sx.is_finite() && sy.is_finite() && sz.is_finite()) {
            return None;
        }
        Some(RayShear {
            origin: origin.to_array(),
            kz,
            sx,
            sy,
            sz,
        })
    }

    /// Hit `(t, u, v)` with `t_min < t < t_max`; `u`, `v` weigh vertices 1 and 2.
    #[cfg(test)]
    pub(crate) fn intersect(
        &self,
        tri: &[DVec3; 3],
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, f64, f64)> {
        match self.kz {
            0 => self.hit::<0, false>(tri, t_min, t_max),
            1 => self.hit::<1, false>(tri, t_min, t_max),
            _ => self.hit::<2, false>(tri, t_min, t_max),
        }
    }

    /// The test for a ray whose dominant axis is `KZ` (= `self.kz`; the axes are compile-time
    /// constants so the coordinates stay in registers). `ANY`: the same accept/reject
    /// decision and the same `t`, without the barycentrics (returned as 0).
    #[inline(always)]
    pub(crate) fn hit<const KZ: usize, const ANY: bool>(
        &self,
        tri: &[DVec3; 3],
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, f64, f64)> {
        debug_assert_eq!(KZ, self.kz);
        let (kx, ky) = ((KZ + 1) % 3, (KZ + 2) % 3);
        let o = self.origin;
        // Step 1: vertices relative to the origin, sheared to ray space.
        let rel = |p: &DVec3| {
            let p = p.to_array();
            let z = p[KZ] - o[KZ];
            (
                (p[kx] - o[kx]) - self.sx * z,
                (p[ky] - o[ky]) - self.sy * z,
                z,
            )
        };
        let (ax, ay, az) = rel(&tri[0]);
        let (bx, by, bz) = rel(&tri[1]);
        let (cx, cy, cz) = rel(&tri[2]);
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
        let tz = u * (self.sz * az) + v * (self.sz * bz) + w * (self.sz * cz);
        let t = tz / det;
        if !(t > t_min && t < t_max) {
            return None;
        }
        if ANY {
            return Some((t, 0.0, 0.0));
        }
        let inv = 1.0 / det;
        Some((t, v * inv, w * inv))
    }
}

/// The constants of four rays with the same dominant axis, lane by lane those of their
/// [`RayShear`]s.
#[derive(Clone, Copy)]
pub(crate) struct Shear4 {
    origin: [V4; 3],
    sx: V4,
    sy: V4,
    sz: V4,
}

impl Shear4 {
    /// From the lanes' origins (per axis) and shear constants, which the caller computes as
    /// [`RayShear::new`] does (`sz = 1 / d[kz]`, `sx = d[kx] sz`, `sy = d[ky] sz`).
    pub(crate) fn from_lanes(origin: [V4; 3], sx: V4, sy: V4, sz: V4) -> Shear4 {
        Shear4 { origin, sx, sy, sz }
    }

    /// [`RayShear::hit`] of one triangle against four rays at once (all with dominant axis
    /// `KZ`), lane by lane the same operations in the same order, so the same decisions and
    /// bits; edge functions near zero get the same exact recomputation. Returns the lanes
    /// (of `active`) that hit, and their `t`, `u`, `v` (`u`, `v` 0 for `ANY`).
    #[inline(always)]
    pub(crate) fn hit<const KZ: usize, const ANY: bool>(
        &self,
        tri: &[DVec3; 3],
        t_min: V4,
        t_max: V4,
        active: u8,
    ) -> (u8, V4, V4, V4) {
        let (kx, ky) = ((KZ + 1) % 3, (KZ + 2) % 3);
        let o = &self.origin;
        // Step 1: vertices relative to the origins, sheared to ray space.
        let rel = |p: &DVec3| {
            let p = p.to_array();
            let z = V4::splat(p[KZ]).sub(o[KZ]);
            (
                V4::splat(p[kx]).sub(o[kx]).sub(self.sx.mul(z)),
                V4::splat(p[ky]).sub(o[ky]).sub(self.sy.mul(z)),
                z,
            )
        };
        let (ax, ay, az) = rel(&tri[0]);
        let (bx, by, bz) = rel(&tri[1]);
        let (cx, cy, cz) = rel(&tri[2]);
        // Step 2: edge functions, exact sign (lanes near zero recomputed one by one).
        let u = edge4(cx, by, cy, bx, active);
        let v = edge4(ax, cy, ay, cx, active);
        let w = edge4(bx, ay, by, ax, active);
        let zero = V4::splat(0.0);
        let neg = u.lt(zero) | v.lt(zero) | w.lt(zero);
        let pos = u.gt(zero) | v.gt(zero) | w.gt(zero);
        let det = u.add(v).add(w);
        let mut m = active & !(neg & pos) & !det.eq(zero);
        if m == 0 {
            return (0, zero, zero, zero);
        }
        // Step 3: interpolated z gives t.
        let sz = self.sz;
        let tz = u
            .mul(sz.mul(az))
            .add(v.mul(sz.mul(bz)))
            .add(w.mul(sz.mul(cz)));
        let t = tz.div(det);
        m &= t.gt(t_min) & t.lt(t_max);
        if ANY || m == 0 {
            return (m, t, zero, zero);
        }
        let inv = V4::splat(1.0).div(det);
        (m, t, v.mul(inv), w.mul(inv))
    }
}

/// [`edge`] lane by lane: the plain evaluation, and the exact one for the `active` lanes
/// within the error bound.
#[inline(always)]
fn edge4(a: V4, d: V4, b: V4, c: V4, active: u8) -> V4 {
    let p = a.mul(d);
    let q = b.mul(c);
    let r = p.sub(q);
    let bound = V4::splat(KD_EDGE_ERRBOUND).mul(p.abs().add(q.abs()));
    let near = !r.abs().gt(bound) & active;
    if near == 0 {
        return r;
    }
    let (a, d, b, c) = (a.to_array(), d.to_array(), b.to_array(), c.to_array());
    let mut out = r.to_array();
    for i in 0..PACKET {
        if near & (1 << i) != 0 {
            out[i] = edge_exact(a[i], d[i], b[i], c[i]);
        }
    }
    V4::new(out)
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

    #[test]
    fn every_dominant_axis_and_sign_agrees_with_moller_trumbore() {
        // Independent reference: Moller-Trumbore in plain f64, trusted away from the edges.
        let mt = |o: DVec3, d: DVec3, t: &[DVec3; 3]| -> Option<(f64, f64, f64, f64)> {
            let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
            let p = d.cross(e2);
            let det = e1.dot(p);
            if det.abs() < 1e-14 {
                return None;
            }
            let s = o - t[0];
            let u = s.dot(p) / det;
            let q = s.cross(e1);
            let v = d.dot(q) / det;
            let tt = e2.dot(q) / det;
            Some((tt, u, v, u.min(v).min(1.0 - u - v)))
        };
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut counted = [[0usize; 2]; 3];
        let mut hits = 0;
        for _ in 0..20_000 {
            let tri = [
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
            ];
            let o = 3.0 * DVec3::new(r(), r(), r());
            let target = tri[0] + 0.6 * (r() + 0.5) * (tri[1] - tri[0]) + 0.4 * (tri[2] - tri[0]);
            let d = (target - o) * (1.0 + r());
            let Some(rs) = RayShear::new(o, d) else {
                continue;
            };
            counted[rs.kz][(d[rs.kz] < 0.0) as usize] += 1;
            let got = rs.intersect(&tri, 0.0, f64::INFINITY);
            let any = match rs.kz {
                0 => rs.hit::<0, true>(&tri, 0.0, f64::INFINITY),
                1 => rs.hit::<1, true>(&tri, 0.0, f64::INFINITY),
                _ => rs.hit::<2, true>(&tri, 0.0, f64::INFINITY),
            };
            // Any-hit: the same decision and the same t.
            assert_eq!(got.map(|h| h.0), any.map(|h| h.0));
            match (got, mt(o, d, &tri)) {
                (Some((t, u, v)), Some((tt, uu, vv, _))) => {
                    hits += 1;
                    assert!((t - tt).abs() <= 1e-9 * tt.abs().max(1.0), "t {t} vs {tt}");
                    assert!((u - uu).abs() < 1e-7 && (v - vv).abs() < 1e-7);
                }
                (None, Some((tt, _, _, m))) => assert!(m < 1e-9 || tt <= 0.0, "missed"),
                (Some((_, u, v)), None) => assert!(u.min(v).min(1.0 - u - v) < 1e-6),
                (None, None) => {}
            }
        }
        // Every dominant axis with both direction signs was exercised, and most rays hit.
        assert!(counted.iter().flatten().all(|&c| c > 500), "{counted:?}");
        assert!(hits > 10_000, "{hits}");
    }
}
