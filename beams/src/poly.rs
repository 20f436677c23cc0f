//! Polygon utilities in 2D (frame coordinates) and 3D (world coordinates).
//!
//! 2D polygons are `&[DVec2]`, closed implicitly (last vertex joins the first). Functions that
//! need an orientation say so; [`signed_area`] is positive for counter-clockwise polygons.
//! Clipping functions write into a caller-provided `Vec` so hot callers can reuse buffers.

use glam::{DVec2, DVec3};

use crate::tol;

/// A half-space `n . x + d >= 0` in 3D (the "inside" is where the value is non-negative).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub n: DVec3,
    pub d: f64,
}

impl Plane {
    /// The plane through `p` with inward normal `n`.
    pub fn through(p: DVec3, n: DVec3) -> Plane {
        Plane { n, d: -n.dot(p) }
    }

    /// Signed value `n . x + d` (not normalised).
    #[inline]
    pub fn eval(&self, x: DVec3) -> f64 {
        self.n.dot(x) + self.d
    }

    /// The same plane with the other side inside (exact: only signs change).
    pub fn flipped(&self) -> Plane {
        Plane {
            n: -self.n,
            d: -self.d,
        }
    }
}

/// `!(a > b)`: true when `a <= b` **or either is NaN**, so bad values take the safe branch.
#[inline]
pub fn not_above(a: f64, b: f64) -> bool {
    !matches!(a.partial_cmp(&b), Some(std::cmp::Ordering::Greater))
}

/// 2D cross product `a x b` (z component).
#[inline]
pub fn cross2(a: DVec2, b: DVec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Twice the signed area of triangle `a b c` (positive when counter-clockwise).
#[inline]
pub fn orient2d(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    cross2(b - a, c - a)
}

/// `x * 2^k`, exact whenever the result is a normal double (applied in steps of at most
/// 2^±1000, so that `2^k` itself need not be representable).
pub fn scale_pow2(x: DVec3, mut k: i32) -> DVec3 {
    let mut x = x;
    while k != 0 {
        let step = k.clamp(-1000, 1000);
        x *= 2f64.powi(step);
        k -= step;
    }
    x
}

/// [`scale_pow2`] of one number (the same multiplications, so the same bits).
pub fn scale_pow2_f64(x: f64, k: i32) -> f64 {
    scale_pow2(DVec3::splat(x), k).x
}

/// The binary exponent `e` of a positive finite `x` (`x = m 2^e`, `m` in [1, 2)), subnormal
/// `x` included.
pub fn binary_exponent(x: f64) -> i32 {
    let bits = |x: f64| ((x.to_bits() >> 52) & 0x7ff) as i32 - 1023;
    if x < f64::MIN_POSITIVE {
        bits(x * 2f64.powi(64)) - 64
    } else {
        bits(x)
    }
}

/// True only when `p` lies strictly behind the plane of triangle `a b c` (on the side
/// opposite its normal `(b - a) x (c - a)`), decided with a certified error bound: a `false`
/// may also mean "in front", "in the plane" or "too close to tell" (or a non-finite value).
/// The determinant `[a - p, b - p, c - p]` equals `-((b - a) x (c - a)) . (p - a)`, so `p` is
/// behind when it is positive beyond its rounding bound ([`tol::ORIENT3D_ERRBOUND`] times
/// the permanent). Shewchuk's bound assumes no product underflows, so the differences are
/// first scaled by a power of two (exact) to a largest magnitude in [1, 2), and a permanent
/// below [`tol::ORIENT3D_MIN_PERMANENT`] (where underflowed products could matter) answers
/// `false`. (Without the scaling, coordinates about 1e-110 gave wrong answers: an
/// independent review's find.)
pub fn certainly_behind(a: DVec3, b: DVec3, c: DVec3, p: DVec3) -> bool {
    let (ad, bd, cd) = (a - p, b - p, c - p);
    let m = ad.abs().max(bd.abs()).max(cd.abs()).max_element();
    if !(m > 0.0 && m.is_finite()) {
        return false;
    }
    let e = binary_exponent(m);
    let (ad, bd, cd) = (scale_pow2(ad, -e), scale_pow2(bd, -e), scale_pow2(cd, -e));
    let (bc_yz, cb_yz) = (bd.y * cd.z, bd.z * cd.y);
    let (ca_yz, ac_yz) = (cd.y * ad.z, cd.z * ad.y);
    let (ab_yz, ba_yz) = (ad.y * bd.z, ad.z * bd.y);
    let det = ad.x * (bc_yz - cb_yz) + bd.x * (ca_yz - ac_yz) + cd.x * (ab_yz - ba_yz);
    let permanent = (bc_yz.abs() + cb_yz.abs()) * ad.x.abs()
        + (ca_yz.abs() + ac_yz.abs()) * bd.x.abs()
        + (ab_yz.abs() + ba_yz.abs()) * cd.x.abs();
    permanent >= tol::ORIENT3D_MIN_PERMANENT && det > tol::ORIENT3D_ERRBOUND * permanent
}

/// True when every coordinate is finite.
pub fn all_finite2(poly: &[DVec2]) -> bool {
    poly.iter().all(|p| p.is_finite())
}

/// True when every coordinate is finite.
pub fn all_finite3(poly: &[DVec3]) -> bool {
    poly.iter().all(|p| p.is_finite())
}

/// Signed area (shoelace, relative to the first vertex to limit cancellation far from the
/// origin). Positive for counter-clockwise polygons; 0 for fewer than 3 vertices.
pub fn signed_area(poly: &[DVec2]) -> f64 {
    if poly.len() < 3 {
        return 0.0;
    }
    let o = poly[0];
    let mut s = 0.0;
    for w in poly[1..].windows(2) {
        s += cross2(w[0] - o, w[1] - o);
    }
    0.5 * s
}

/// Area centroid; `None` for a polygon of (numerically) zero area or non-finite input.
pub fn centroid(poly: &[DVec2]) -> Option<DVec2> {
    if poly.len() < 3 || !all_finite2(poly) {
        return None;
    }
    let o = poly[0];
    let mut a2 = 0.0;
    let mut c = DVec2::ZERO;
    for w in poly[1..].windows(2) {
        let (p, q) = (w[0] - o, w[1] - o);
        let cr = cross2(p, q);
        a2 += cr;
        c += cr * (p + q);
    }
    if a2 == 0.0 {
        return None;
    }
    let r = o + c / (3.0 * a2);
    r.is_finite().then_some(r)
}

/// Reverse the polygon in place if it is clockwise (so that it becomes counter-clockwise).
pub fn make_ccw(poly: &mut [DVec2]) {
    if signed_area(poly) < 0.0 {
        poly.reverse();
    }
}

/// True when the polygon is convex and counter-clockwise (collinear and repeated vertices
/// allowed), with positive area. Every turn `orient2d(a, b, c)` may be negative by at most
/// [`tol::CONVEX_REL`] times the squared extent of the polygon (so near-duplicate vertices
/// from clipping do not count as concavities), and the polygon must wind once around its
/// centroid (which rejects star polygons whose turns are all left).
pub fn is_convex_ccw(poly: &[DVec2]) -> bool {
    let n = poly.len();
    if n < 3 || !all_finite2(poly) || signed_area(poly) <= 0.0 {
        return false;
    }
    if n == 3 {
        // a triangle of positive area is convex and winds once
        return true;
    }
    let (mut lo, mut hi) = (poly[0], poly[0]);
    for &p in poly {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let ext = (hi - lo).max_element();
    let slack = tol::CONVEX_REL * ext * ext;
    for i in 0..n {
        let (a, b, c) = (poly[i], poly[(i + 1) % n], poly[(i + 2) % n]);
        if orient2d(a, b, c) < -slack {
            return false;
        }
    }
    // Winding once around the (interior) centroid, each edge turning counter-clockwise about
    // it: the winding number is the signed count of edges crossing the ray from the centroid
    // along +x (upwards with the crossing at x > 0, i.e. cross > 0, counts +1; downwards with
    // cross < 0 counts -1). No angles are summed.
    let Some(c) = centroid(poly) else {
        return false;
    };
    let mut winding = 0i32;
    for i in 0..n {
        let (p, q) = (poly[i] - c, poly[(i + 1) % n] - c);
        let cr = cross2(p, q);
        if cr < -slack {
            return false;
        }
        let (pb, qb) = (p.y < 0.0, q.y < 0.0);
        if pb && !qb && cr > 0.0 {
            winding += 1;
        } else if !pb && qb && cr < 0.0 {
            winding -= 1;
        }
    }
    winding == 1
}

/// Remove consecutive repeated vertices (exact equality, including last == first).
pub fn dedup_closed(poly: &mut Vec<DVec2>) {
    poly.dedup();
    while poly.len() > 1 && poly.first() == poly.last() {
        poly.pop();
    }
}

/// Point in polygon by the winding number (any orientation, any simple polygon). Points
/// exactly on the boundary may go either way; a NaN point is outside.
pub fn point_in_polygon(p: DVec2, poly: &[DVec2]) -> bool {
    let n = poly.len();
    if n < 3 || !p.is_finite() {
        return false;
    }
    let mut wn: i32 = 0;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        if a.y <= p.y {
            // Upward crossing with p strictly left of the edge.
            if b.y > p.y && orient2d(a, b, p) > 0.0 {
                wn += 1;
            }
        } else if b.y <= p.y && orient2d(a, b, p) < 0.0 {
            // Downward crossing with p strictly right of the edge.
            wn -= 1;
        }
    }
    wn != 0
}

/// Sutherland-Hodgman step: keep the part of `poly` where `f(x) >= 0`, `f` affine, given the
/// values `f` at the vertices. Intersection points interpolate between the two endpoints from
/// the endpoint nearer to the line, so that a vertex on the line is kept exactly.
fn clip_generic<T, F, L>(poly: &[T], f: F, lerp: L, out: &mut Vec<T>)
where
    T: Copy,
    F: Fn(T) -> f64,
    L: Fn(T, T, f64) -> T,
{
    out.clear();
    let n = poly.len();
    if n == 0 {
        return;
    }
    let mut prev = poly[n - 1];
    let mut fp = f(prev);
    for &cur in poly {
        let fc = f(cur);
        let (pin, cin) = (fp >= 0.0, fc >= 0.0);
        if pin != cin {
            // The edge crosses the line: emit the crossing point.
            let s = fp / (fp - fc);
            let x = if s <= 0.5 {
                lerp(prev, cur, s)
            } else {
                lerp(cur, prev, 1.0 - s)
            };
            out.push(x);
        }
        if cin {
            out.push(cur);
        }
        prev = cur;
        fp = fc;
    }
}

/// Clip a 2D polygon to the half-plane `n . x + d >= 0`. The output has the input's
/// orientation; it may be empty or degenerate (fewer than 3 vertices means nothing is left).
pub fn clip_half_plane(poly: &[DVec2], n: DVec2, d: f64, out: &mut Vec<DVec2>) {
    clip_generic(poly, |x| n.dot(x) + d, |a, b, s| a + s * (b - a), out);
}

/// Clip `subject` (any simple polygon, any orientation) to a convex counter-clockwise polygon
/// `clip` (Sutherland-Hodgman). A concave subject may give a polygon with zero-width bridges
/// along the clip boundary; its area is still right. Repeated vertices are removed; fewer
/// than 3 vertices left gives an empty result.
pub fn clip_convex(subject: &[DVec2], clip: &[DVec2]) -> Vec<DVec2> {
    let mut cur: Vec<DVec2> = subject.to_vec();
    let mut tmp = Vec::with_capacity(subject.len() + clip.len());
    clip_convex_in_place(&mut cur, clip, &mut tmp);
    cur
}

/// [`clip_convex`] without allocating (once the buffers have grown): the result replaces
/// `poly`; `tmp` is scratch.
pub fn clip_convex_in_place(poly: &mut Vec<DVec2>, clip: &[DVec2], tmp: &mut Vec<DVec2>) {
    let m = clip.len();
    for i in 0..m {
        if poly.is_empty() {
            break;
        }
        let a = clip[i];
        let b = clip[(i + 1) % m];
        // Left of a->b is inside: cross(b - a, x - a) >= 0.
        let e = b - a;
        // every vertex inside: Sutherland-Hodgman would give the same list, skip the copy
        if poly.iter().all(|&x| cross2(e, x - a) >= 0.0) {
            continue;
        }
        clip_generic(poly, |x| cross2(e, x - a), |p, q, s| p + s * (q - p), tmp);
        std::mem::swap(poly, tmp);
    }
    dedup_closed(poly);
    if poly.len() < 3 {
        poly.clear();
    }
}

/// Squared distance from `p` to the closest point of triangle `[a, b, c]`: the least of its
/// three edges' (clamped segments) and, when `p` projects inside it, its plane's. Degenerate
/// triangles (no normal) are their edges.
pub fn point_triangle_distance_sq(p: DVec3, [a, b, c]: [DVec3; 3]) -> f64 {
    let segment = |x: DVec3, y: DVec3| {
        let e = y - x;
        let t = (e.dot(p - x) / e.length_squared()).clamp(0.0, 1.0);
        let t = if t.is_finite() { t } else { 0.0 };
        (p - (x + e * t)).length_squared()
    };
    let mut best = segment(a, b).min(segment(b, c)).min(segment(c, a));
    let n = (b - a).cross(c - a);
    let n2 = n.length_squared();
    if n2 > 0.0 && n2.is_finite() {
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(x, y)| (y - x).cross(p - x).dot(n) >= 0.0);
        if inside {
            let d = n.dot(p - a);
            best = best.min(d * d / n2);
        }
    }
    best
}

/// Newell's normal of a 3D polygon: its direction is the normal by the right-hand rule over
/// the vertex order, its length twice the area. Computed relative to the first vertex.
pub fn newell_normal(poly: &[DVec3]) -> DVec3 {
    if poly.len() < 3 {
        return DVec3::ZERO;
    }
    let o = poly[0];
    let mut nrm = DVec3::ZERO;
    for w in poly[1..].windows(2) {
        nrm += (w[0] - o).cross(w[1] - o);
    }
    nrm
}

/// Clip a 3D polygon to the half-space `plane.eval(x) >= 0`.
pub fn clip_plane_3d(poly: &[DVec3], plane: &Plane, out: &mut Vec<DVec3>) {
    clip_generic(poly, |x| plane.eval(x), |a, b, s| a + s * (b - a), out);
}

#[cfg(test)]
mod tests {

    #[test]
    fn binary_exponents_and_exact_power_of_two_scaling() {
        for (x, e) in [(1.0, 0), (1.5, 0), (2.0, 1), (0.75, -1), (f64::MAX, 1023)] {
            assert_eq!(binary_exponent(x), e, "{x}");
        }
        assert_eq!(binary_exponent(f64::MIN_POSITIVE), -1022);
        assert_eq!(binary_exponent(f64::from_bits(1)), -1074);
        assert_eq!(binary_exponent(3.0 * f64::from_bits(1 << 20)), -1053);
        let v = DVec3::new(1.25, -3.0, 0.1);
        // exact while the results stay normal (0.1 * 2^-1000 and 3 * 2^1000 do)
        for k in [-1000, -600, 0, 700, 1000] {
            let w = scale_pow2(v, k);
            assert_eq!(scale_pow2(w, -k), v, "2^{k}");
        }
    }

    /// Against brute force: the least distance over a fine barycentric grid of the triangle
    /// is at least the closed form, and within the grid's spacing of it; random points and
    /// triangles, thin ones and degenerate (collinear, a point) ones included.
    #[test]
    fn point_triangle_distance_matches_a_dense_grid() {
        let mut r = crate::testutil::uniforms(7, -2.0, 2.0);
        let n = 200;
        for k in 0..300 {
            let mut t = [0; 3].map(|_| DVec3::new(r(), r(), r()));
            match k % 10 {
                0 => t[2] = t[0] + (t[1] - t[0]) * 0.3,
                1 => t = [t[0]; 3],
                2 => t[2] = t[1] + DVec3::splat(1e-9),
                _ => {}
            }
            let p = DVec3::new(r(), r(), r()) * 1.5;
            let got = point_triangle_distance_sq(p, t).sqrt();
            let mut best = f64::INFINITY;
            for i in 0..=n {
                for j in 0..=n - i {
                    let (u, v) = (f64::from(i) / f64::from(n), f64::from(j) / f64::from(n));
                    let q = t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v;
                    best = best.min((p - q).length());
                }
            }
            let spacing = (t[1] - t[0]).length().max((t[2] - t[0]).length()) / f64::from(n);
            assert!(
                got <= best + 1e-12 && best <= got + spacing + 1e-12,
                "case {k}: {got} against the grid's {best}"
            );
        }
    }

    #[test]
    fn certainly_behind_is_sure_or_silent() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y); // normal +z
        assert!(certainly_behind(a, b, c, DVec3::new(0.3, 0.3, -1.0)));
        assert!(!certainly_behind(a, b, c, DVec3::new(0.3, 0.3, 1.0)));
        assert!(!certainly_behind(a, b, c, DVec3::new(5.0, -7.0, 0.0)));
        assert!(!certainly_behind(a, b, c, DVec3::new(f64::NAN, 0.0, -1.0)));
        // Against the exact sign: coordinates k / 1024 with |k| < 2^30, so every difference
        // times 1024 is an integer below 2^31 and the determinant times 2^30 is exact in
        // i128. Points close to the plane (offsets of a few units of 1/1024 on coordinates
        // near 2^20) make the floating-point determinant round.
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = |m: i64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % (2 * m as u64 + 1)) as i64 - m
        };
        let (mut sure, mut behind) = (0, 0);
        for _ in 0..20_000 {
            let base = [next(1 << 29), next(1 << 29), next(1 << 29)];
            let pt = |d: [i64; 3]| [base[0] + d[0], base[1] + d[1], base[2] + d[2]];
            let (ia, ib, ic) = (
                pt([0, 0, 0]),
                pt([next(4096), next(4096), next(4096)]),
                pt([next(4096), next(4096), next(4096)]),
            );
            // p: a + u (b - a) + v (c - a), rounded to the grid, plus a small offset
            let (u, v) = (next(8), next(8));
            let mut ip = [0i64; 3];
            for k in 0..3 {
                ip[k] = ia[k] + u * (ib[k] - ia[k]) + v * (ic[k] - ia[k]) + next(3);
            }
            let f = |q: [i64; 3]| DVec3::new(q[0] as f64, q[1] as f64, q[2] as f64) / 1024.0;
            let d = |q: [i64; 3]| {
                [
                    i128::from(q[0] - ip[0]),
                    i128::from(q[1] - ip[1]),
                    i128::from(q[2] - ip[2]),
                ]
            };
            let (ad, bd, cd) = (d(ia), d(ib), d(ic));
            let exact = ad[0] * (bd[1] * cd[2] - bd[2] * cd[1])
                + bd[0] * (cd[1] * ad[2] - cd[2] * ad[1])
                + cd[0] * (ad[1] * bd[2] - ad[2] * bd[1]);
            if certainly_behind(f(ia), f(ib), f(ic), f(ip)) {
                assert!(exact > 0, "claimed behind, exact {exact}");
                sure += 1;
            }
            // The same points scaled by powers of two (exact) down to where products of
            // coordinates underflow: the answer must stay right (it once went wrong from
            // about 2^-362 on).
            for k in (-400..=-330).step_by(2).chain([-480, -700, -900, 200, 600]) {
                let g = |q: [i64; 3]| {
                    let h = 2f64.powi(k / 2) * 2f64.powi(k - k / 2);
                    f(q) * h
                };
                if certainly_behind(g(ia), g(ib), g(ic), g(ip)) {
                    assert!(exact > 0, "2^{k}: claimed behind, exact {exact}");
                }
            }
            if exact > 0 {
                behind += 1;
            }
        }
        // The filter decides most of the truly-behind cases (it may leave close ones).
        assert!(
            behind > 1000 && sure * 10 >= behind * 5,
            "{sure} of {behind}"
        );
    }

    use super::*;

    fn sq() -> Vec<DVec2> {
        vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(0.0, 1.0),
        ]
    }

    #[test]
    fn area_and_centroid_of_rectangle() {
        let mut p = sq();
        assert_eq!(signed_area(&p), 2.0);
        assert_eq!(centroid(&p), Some(DVec2::new(1.0, 0.5)));
        p.reverse();
        assert_eq!(signed_area(&p), -2.0);
        make_ccw(&mut p);
        assert_eq!(signed_area(&p), 2.0);
    }

    #[test]
    fn area_far_from_origin_keeps_precision() {
        let off = DVec2::new(1e6, -3e6);
        let p: Vec<DVec2> = sq().iter().map(|&v| v * 1e-3 + off).collect();
        let a = signed_area(&p);
        assert!((a - 2e-6).abs() < 1e-12, "{a}");
    }

    #[test]
    fn point_in_concave_polygon() {
        // An L shape.
        let l = [
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 2.0),
            DVec2::new(0.0, 2.0),
        ];
        assert!(point_in_polygon(DVec2::new(0.5, 1.5), &l));
        assert!(point_in_polygon(DVec2::new(1.5, 0.5), &l));
        assert!(!point_in_polygon(DVec2::new(1.5, 1.5), &l));
        assert!(!point_in_polygon(DVec2::new(-0.1, 0.5), &l));
        let mut r = l.to_vec();
        r.reverse();
        assert!(point_in_polygon(DVec2::new(0.5, 1.5), &r));
        assert!(!point_in_polygon(DVec2::new(f64::NAN, 0.5), &r));
    }

    #[test]
    fn convexity() {
        assert!(is_convex_ccw(&sq()));
        let mut r = sq();
        r.reverse();
        assert!(!is_convex_ccw(&r));
        let l = [
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 2.0),
            DVec2::new(0.0, 2.0),
        ];
        assert!(!is_convex_ccw(&l));
        // A pentagram-like self-winding polygon with all left turns is rejected.
        let star: Vec<DVec2> = (0..5)
            .map(|k| {
                let a = k as f64 * 4.0 * std::f64::consts::PI / 5.0;
                DVec2::new(a.cos(), a.sin())
            })
            .collect();
        assert!(!is_convex_ccw(&star));
    }

    #[test]
    fn convexity_tolerates_near_duplicates_but_not_concavity() {
        let mut p = sq();
        // A vertex 1 ulp off its neighbour, on the wrong side of the edge direction.
        p.insert(2, DVec2::new(2.0, f64::from_bits(1.0f64.to_bits() - 1)));
        p.insert(2, DVec2::new(2.0 - 1e-15, 1.0 - 3e-16));
        assert!(is_convex_ccw(&p));
        // A dent of 1e-3: concave.
        let mut d = sq();
        d.insert(1, DVec2::new(1.0, 1e-3));
        assert!(!is_convex_ccw(&d));
        let mut dup = sq();
        dup.push(dup[0]);
        dup.insert(1, dup[1]);
        dedup_closed(&mut dup);
        assert_eq!(dup, sq());
    }

    #[test]
    fn clip_square_by_triangle_area() {
        // Unit square clipped by the triangle (0,0),(2,0),(0,2): the part below x + y <= 2 is
        // the whole square; shift the square to (0.5..1.5)^2: area 1 - 0.5^2/2... checked
        // against a brute-force grid count.
        let s: Vec<DVec2> = [(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5)]
            .iter()
            .map(|&(x, y)| DVec2::new(x, y))
            .collect();
        let t = [
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(0.0, 2.0),
        ];
        let c = clip_convex(&s, &t);
        let a = signed_area(&c);
        // Closed form: square minus the corner triangle above x + y = 2 (legs 1): 1 - 0.5.
        assert!((a - 0.5).abs() < 1e-15, "{a}");
        // Brute force count.
        let n = 400;
        let mut hit = 0;
        for i in 0..n {
            for j in 0..n {
                let p = DVec2::new(
                    (i as f64 + 0.5) / n as f64 * 2.0,
                    (j as f64 + 0.5) / n as f64 * 2.0,
                );
                if point_in_polygon(p, &s) && point_in_polygon(p, &t) {
                    hit += 1;
                }
            }
        }
        let bf = hit as f64 * 4.0 / (n * n) as f64;
        assert!((bf - a).abs() < 0.01, "{bf} vs {a}");
    }

    #[test]
    fn clip_half_plane_keeps_vertex_on_line() {
        let mut out = Vec::new();
        clip_half_plane(&sq(), DVec2::new(-1.0, 0.0), 1.0, &mut out); // x <= 1
        assert!((signed_area(&out) - 1.0).abs() < 1e-15);
        clip_half_plane(&sq(), DVec2::new(1.0, 0.0), 5.0, &mut out); // everything
        assert_eq!(out, sq());
        clip_half_plane(&sq(), DVec2::new(1.0, 0.0), -5.0, &mut out); // nothing
        assert!(out.is_empty());
    }

    #[test]
    fn newell_and_plane_clip() {
        let p = [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        ];
        assert_eq!(newell_normal(&p), DVec3::new(0.0, 0.0, 2.0));
        let mut out = Vec::new();
        clip_plane_3d(
            &p,
            &Plane::through(DVec3::new(0.25, 0.0, 0.0), DVec3::X),
            &mut out,
        );
        assert!((newell_normal(&out).z - 1.5).abs() < 1e-15);
        assert!(out.iter().all(|v| v.x >= 0.25));
    }

    #[test]
    fn nan_and_degenerate_inputs() {
        let nan = [DVec2::new(f64::NAN, 0.0), DVec2::X, DVec2::Y];
        assert_eq!(centroid(&nan), None);
        assert!(!is_convex_ccw(&nan));
        let line = [DVec2::ZERO, DVec2::X, DVec2::new(2.0, 0.0)];
        assert_eq!(centroid(&line), None);
        assert_eq!(signed_area(&line), 0.0);
        assert!(
            clip_convex(&line, &sq()).len() < 3 || signed_area(&clip_convex(&line, &sq())) == 0.0
        );
    }
}
