//! Lambert's closed form for the irradiance from a uniform polygonal emitter.
//!
//! For a receiver point `p` with unit normal `n` and a planar polygon with vertices `x_i`,
//! the **cosine-weighted solid angle** (projected solid angle) is
//! `I(p, n, poly) = (1/2) |sum_i Theta_i (n . g_i)|`, where for the edge `x_i -> x_{i+1}`,
//! `r_i = x_i - p`, `Theta_i` is the angle between `r_i` and `r_{i+1}` and
//! `g_i = normalize(r_i x r_{i+1})`. The polygon is first clipped to `p`'s upper half-space
//! `n . (x - p) >= 0` (the horizon), so the formula integrates `max(cos, 0)`. The result is
//! `>= 0` for any winding (the absolute value of the planar polygon's signed sum) and at most
//! `pi`. The irradiance from an emitter of uniform radiance `L` is `E = L * I`.
//!
//! Which side the emitter radiates to is a separate question: [`emitter_faces`].

use glam::{DVec2, DVec3};

use crate::beam::Frame;

use crate::poly;
use crate::tol;

/// Contribution `Theta g` of the edge `a -> b` (relative to the receiver point); 0 for an
/// edge through the point.
#[inline]
fn edge_term(a: DVec3, b: DVec3) -> DVec3 {
    // Theta = atan2(|c|, a . b); g = c / |c|.
    let c = a.cross(b);
    let len = c.length();
    if len > 0.0 {
        c * (len.atan2(a.dot(b)) / len)
    } else {
        DVec3::ZERO
    }
}

/// Signed `(1/2) sum_i Theta_i g_i` over the edges of `poly` seen from `p` (the vector
/// irradiance per unit radiance, without horizon clipping). Edges through `p` add nothing.
pub fn vector_irradiance(p: DVec3, poly: &[DVec3]) -> DVec3 {
    let n = poly.len();
    let mut acc = DVec3::ZERO;
    if n < 3 {
        return acc;
    }
    let mut prev = poly[n - 1] - p;
    for &x in poly {
        let cur = x - p;
        acc += edge_term(prev, cur);
        prev = cur;
    }
    0.5 * acc
}

/// Cosine-weighted solid angle `I(p, n, poly)` of a planar polygon (module doc). `n` must be
/// a unit vector. Returns 0 for degenerate or non-finite input and for a polygon whose plane
/// passes through `p` (edge-on); never NaN. Does not allocate.
pub fn lambert(p: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    if !poly::all_finite3(poly) {
        return 0.0;
    }
    lambert_core(n, poly.len(), |i| poly[i] - p)
}

/// [`lambert`] of a polygon given in a 2D frame (for example a visible piece of an area light
/// in the light's frame from [`crate::beam::Beam::towards_polygon`]): the vertex `(x, y)` is
/// `frame.point((x, y))`, taken relative to `p` as `(origin - p) + x u + y v`.
pub fn lambert_in_frame(p: DVec3, n: DVec3, frame: &Frame, poly: &[DVec2]) -> f64 {
    if !poly::all_finite2(poly) {
        return 0.0;
    }
    let w = frame.origin - p;
    lambert_core(n, poly.len(), |i| {
        w + poly[i].x * frame.u + poly[i].y * frame.v
    })
}

/// Cosine-weighted solid angle of a region of a plane given by its **boundary**: oriented
/// segments `[from, to]` in `frame` (the region on their left, or consistently on their
/// right), for example [`crate::boundary::Boundary::segments`]. Lambert's formula is a sum
/// over edges, so the segments need not form closed loops one by one, only together. The
/// region must lie above `p`'s horizon (no clipping here; the occlusion clips the light
/// first). Returns `0.5 |n . sum Theta g|`, at most `pi`; 0 for non-finite input.
pub fn lambert_segments_in_frame(p: DVec3, n: DVec3, frame: &Frame, segs: &[[DVec2; 2]]) -> f64 {
    let w = frame.origin - p;
    let rel = |q: DVec2| w + q.x * frame.u + q.y * frame.v;
    let mut acc = DVec3::ZERO;
    for s in segs {
        acc += edge_term(rel(s[0]), rel(s[1]));
    }
    let i = 0.5 * n.dot(acc).abs();
    if i.is_finite() {
        i.min(std::f64::consts::PI)
    } else {
        0.0
    }
}

/// Lambert's sum over the `m` vertices `rel(i)` (relative to the receiver point).
#[inline]
fn lambert_core(n: DVec3, m: usize, rel: impl Fn(usize) -> DVec3) -> f64 {
    if m < 3 || !n.is_finite() {
        return 0.0;
    }
    // Step 1: a polygon whose plane holds p is seen edge-on and contributes nothing (the
    // edge sum would give the limit from one side, pi or 0, which is meaningless here).
    let r0 = rel(0);
    let mut nrm = DVec3::ZERO;
    let mut reach = r0.length();
    for i in 1..m {
        let ri = rel(i);
        reach = reach.max(ri.length());
        if i + 1 < m {
            nrm += (ri - r0).cross(rel(i + 1) - r0);
        }
    }
    if poly::not_above(nrm.dot(r0).abs(), tol::EDGE_ON_REL * nrm.length() * reach) {
        return 0.0;
    }
    // Step 2: stream the horizon clip h(x) = n . (x - p) >= 0 (Sutherland-Hodgman, as
    // poly::clip_plane_3d) and sum the edge terms of the clipped polygon as vertices come.
    let mut acc = DVec3::ZERO;
    let mut first = DVec3::ZERO;
    let mut last = DVec3::ZERO;
    let mut count = 0usize;
    let mut emit = |r: DVec3| {
        if count == 0 {
            first = r;
        } else {
            acc += edge_term(last, r);
        }
        last = r;
        count += 1;
    };
    let mut prev = rel(m - 1);
    let mut hp = n.dot(prev);
    for i in 0..m {
        let cur = rel(i);
        let hc = n.dot(cur);
        if (hp >= 0.0) != (hc >= 0.0) {
            // The edge crosses the horizon: emit the crossing, interpolated from the nearer end.
            let s = hp / (hp - hc);
            emit(if s <= 0.5 {
                prev + s * (cur - prev)
            } else {
                cur + (1.0 - s) * (prev - cur)
            });
        }
        if hc >= 0.0 {
            emit(cur);
        }
        prev = cur;
        hp = hc;
    }
    if count < 3 {
        return 0.0;
    }
    acc += edge_term(last, first);
    // Step 3: project on the normal.
    let i = 0.5 * n.dot(acc).abs();
    if i.is_finite() {
        i.min(std::f64::consts::PI)
    } else {
        0.0
    }
}

/// True when `p` is strictly in front of a single-sided emitter polygon, i.e. on the side its
/// normal points to (right-hand rule over the vertex order, as in the scene conventions).
pub fn emitter_faces(emitter: &[DVec3], p: DVec3) -> bool {
    if emitter.len() < 3 || !poly::all_finite3(emitter) || !p.is_finite() {
        return false;
    }
    let nrm = poly::newell_normal(emitter);
    let c = emitter.iter().copied().sum::<DVec3>() / emitter.len() as f64;
    nrm.dot(p - c) > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn rect(x0: f64, x1: f64, y0: f64, y1: f64, z: f64) -> Vec<DVec3> {
        vec![
            DVec3::new(x0, y0, z),
            DVec3::new(x1, y0, z),
            DVec3::new(x1, y1, z),
            DVec3::new(x0, y1, z),
        ]
    }

    /// Form factor from a differential area to a parallel rectangle with one corner above it
    /// (the standard closed form of radiation
    /// form-factor catalogues): sides a, b at height c.
    fn corner_form_factor(a: f64, b: f64, c: f64) -> f64 {
        let (x, y) = (a / c, b / c);
        let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
    }

    #[test]
    fn matches_rectangle_form_factor() {
        // I = pi * F for the corner-aligned rectangle.
        for &(a, b, c) in &[
            (1.0, 1.0, 1.0),
            (2.0, 0.5, 0.3),
            (10.0, 10.0, 0.01),
            (0.1, 3.0, 5.0),
        ] {
            let i = lambert(DVec3::ZERO, DVec3::Z, &rect(0.0, a, 0.0, b, c));
            let f = corner_form_factor(a, b, c);
            assert!((i - PI * f).abs() < 1e-12, "{a} {b} {c}: {i} vs {}", PI * f);
        }
    }

    #[test]
    fn winding_and_side() {
        let r = rect(-1.0, 1.0, -1.0, 1.0, 1.0);
        let mut rev = r.clone();
        rev.reverse();
        let a = lambert(DVec3::ZERO, DVec3::Z, &r);
        assert!(a > 0.0);
        assert_eq!(a, lambert(DVec3::ZERO, DVec3::Z, &rev));
        // Below the horizon: nothing.
        assert_eq!(lambert(DVec3::ZERO, -DVec3::Z, &r), 0.0);
        // A huge polygon over the hemisphere approaches pi.
        let big = rect(-1e6, 1e6, -1e6, 1e6, 1.0);
        assert!((lambert(DVec3::ZERO, DVec3::Z, &big) - PI).abs() < 1e-5);
    }

    #[test]
    fn straddling_the_tangent_plane() {
        // A vertical square x = 1, y in [-1, 1], z in [-1, 1]: only its upper half counts.
        let sq = vec![
            DVec3::new(1.0, -1.0, -1.0),
            DVec3::new(1.0, 1.0, -1.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(1.0, -1.0, 1.0),
        ];
        let half = vec![
            DVec3::new(1.0, -1.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(1.0, -1.0, 1.0),
        ];
        let a = lambert(DVec3::ZERO, DVec3::Z, &sq);
        let b = lambert(DVec3::ZERO, DVec3::Z, &half);
        assert!(a > 0.0 && (a - b).abs() < 1e-15, "{a} {b}");
        // The unclipped vector sum would cancel to ~0 by symmetry.
        assert!(DVec3::Z.dot(vector_irradiance(DVec3::ZERO, &sq)).abs() < 1e-15);
    }

    #[test]
    fn frame_version_matches_3d() {
        let light = [
            DVec3::new(343.0, 548.7, 227.0),
            DVec3::new(343.0, 548.7, 332.0),
            DVec3::new(213.0, 548.7, 332.0),
            DVec3::new(213.0, 548.7, 227.0),
        ];
        let p = DVec3::new(300.0, 100.0, 200.0);
        let n = DVec3::new(0.3, 0.9, -0.1).normalize();
        let b = crate::beam::Beam::towards_polygon(p, &light).unwrap();
        let a = lambert(p, n, &light);
        let f = lambert_in_frame(p, n, &b.frame, &b.section);
        assert!(a > 0.0 && (a - f).abs() < 1e-13 * a, "{a} {f}");
        // Half of the light in its frame is no more than the whole.
        let tri = [b.section[0], b.section[1], b.section[2]];
        let t = lambert_in_frame(p, n, &b.frame, &tri);
        assert!(t > 0.0 && t < f);
    }

    #[test]
    fn emitter_side() {
        // Counter-clockwise seen from below (-z): normal points down.
        let r = rect(0.0, 1.0, 0.0, 1.0, 1.0);
        let mut down = r.clone();
        down.reverse();
        assert!(emitter_faces(&down, DVec3::ZERO));
        assert!(!emitter_faces(&r, DVec3::ZERO));
        assert!(!emitter_faces(&r, DVec3::NAN));
    }

    #[test]
    fn degenerate_inputs() {
        let p = DVec3::ZERO;
        assert_eq!(lambert(p, DVec3::Z, &[]), 0.0);
        let line = [DVec3::Z, DVec3::Z * 2.0, DVec3::Z * 3.0];
        assert_eq!(lambert(p, DVec3::Z, &line), 0.0);
        let mut r = rect(0.0, 1.0, 0.0, 1.0, 1.0);
        r[2].x = f64::NAN;
        assert_eq!(lambert(p, DVec3::Z, &r), 0.0);
        // Polygon through p, in p's plane: zero.
        assert_eq!(lambert(p, DVec3::Z, &rect(-1.0, 1.0, -1.0, 1.0, 0.0)), 0.0);
    }
}
