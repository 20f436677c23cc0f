//! Exact areas: polygons, polygon ∩ disk, polygon ∩ ellipse.
//!
//! Polygon ∩ disk is a closed form: the signed area of `poly ∩ disk` is the sum over the
//! polygon's edges of the signed area of (triangle centre-a-b) ∩ disk. Each edge is cut at its
//! crossings with the circle; a piece inside the circle contributes its triangle
//! `cross(p, q) / 2`, a piece outside the circular sector `r^2 angle(p, q) / 2`. This is exact
//! up to rounding for any simple polygon (either orientation; the result is the absolute
//! value), including edges tangent to the circle, polygons inside the disk and disks inside
//! the polygon. Ellipses go through the affine map onto the unit disk (areas scale by
//! `a b`).

use glam::DVec2;

use crate::cone::Ellipse;
use crate::poly::{self, cross2};

/// Area of a simple polygon (absolute value of the signed area; 0 for NaN input).
pub fn polygon_area(poly: &[DVec2]) -> f64 {
    let a = poly::signed_area(poly).abs();
    if a.is_finite() { a } else { 0.0 }
}

/// Signed area of (triangle `0, p, q`) ∩ unit disk.
#[inline]
fn edge_unit_disk(p: DVec2, q: DVec2) -> f64 {
    // Step 1: segment p + s (q - p) against |x| = 1: s^2 |d|^2 + 2 s (p.d) + |p|^2 - 1 = 0.
    let d = q - p;
    let a = d.length_squared();
    let sector = |x: DVec2, y: DVec2| 0.5 * cross2(x, y).atan2(x.dot(y));
    if a == 0.0 {
        return 0.0;
    }
    let b = p.dot(d);
    let c = p.length_squared() - 1.0;
    // Discriminant / 4, written so that it stays accurate for short segments far out.
    let perp = cross2(p, d); // |d| times the distance of the line from the centre
    let disc = a - perp * perp; // = b^2 - a c scaled: a (1 - dist^2)
    if disc <= 0.0 {
        // The line does not enter the open disk: the whole piece is a sector.
        return sector(p, q);
    }
    let sq = disc.sqrt();
    // Roots s = (-b -+ sq) / a, computed stably.
    let (s1, s2) = if b >= 0.0 {
        let t = -b - sq;
        (t / a, if t != 0.0 { c / t } else { 0.0 })
    } else {
        let t = -b + sq;
        (if t != 0.0 { c / t } else { 0.0 }, t / a)
    };
    let (s1, s2) = (s1.min(s2), s1.max(s2));
    if s1 >= 1.0 || s2 <= 0.0 || s1.is_nan() || s2.is_nan() {
        // Both crossings lie beyond the segment's ends: the whole piece is outside.
        return sector(p, q);
    }
    let s1 = s1.clamp(0.0, 1.0);
    let s2 = s2.clamp(0.0, 1.0);
    // Step 2: outside [0, s1], inside [s1, s2], outside [s2, 1].
    let m1 = if s1 <= 0.0 { p } else { p + s1 * d };
    let m2 = if s2 >= 1.0 { q } else { p + s2 * d };
    let mut area = 0.5 * cross2(m1, m2);
    if s1 > 0.0 {
        area += sector(p, m1);
    }
    if s2 < 1.0 {
        area += sector(m2, q);
    }
    area
}

/// Area of `poly ∩ disk(center, r)` (any orientation; 0 for bad input).
pub fn polygon_disk_area(poly: &[DVec2], center: DVec2, r: f64) -> f64 {
    if poly.len() < 3 || !(r > 0.0 && r.is_finite()) || !center.is_finite() {
        return 0.0;
    }
    let inv = 1.0 / r;
    let n = poly.len();
    let mut s = 0.0;
    for i in 0..n {
        // Work in the unit disk's coordinates to keep the arithmetic scale-free.
        let p = (poly[i] - center) * inv;
        let q = (poly[(i + 1) % n] - center) * inv;
        s += edge_unit_disk(p, q);
    }
    let a = (s * r * r).abs();
    if a.is_finite() {
        // Clamp to the bounds that rounding may cross by an ulp.
        a.min(std::f64::consts::PI * r * r).min(polygon_area(poly))
    } else {
        0.0
    }
}

/// Area of `poly ∩ ellipse` (any orientation; 0 for bad input or a degenerate ellipse).
pub fn polygon_ellipse_area(poly: &[DVec2], e: &Ellipse) -> f64 {
    if poly.len() < 3 || !e.is_valid() {
        return 0.0;
    }
    let m = e.to_unit_disk();
    let n = poly.len();
    let mut s = 0.0;
    // The affine map sends the ellipse onto the unit disk; compute there, scale back by a b.
    let mut prev = m.transform_point2(poly[n - 1]);
    for &v in poly {
        let cur = m.transform_point2(v);
        s += edge_unit_disk(prev, cur);
        prev = cur;
    }
    let a = (s * e.semi_axes.x * e.semi_axes.y).abs();
    if a.is_finite() {
        a.min(e.area()).min(polygon_area(poly))
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn square(c: DVec2, h: f64) -> Vec<DVec2> {
        vec![
            c + DVec2::new(-h, -h),
            c + DVec2::new(h, -h),
            c + DVec2::new(h, h),
            c + DVec2::new(-h, h),
        ]
    }

    #[test]
    fn closed_forms() {
        // Disk inside a big square: pi r^2.
        let a = polygon_disk_area(&square(DVec2::ZERO, 10.0), DVec2::new(1.0, 2.0), 1.5);
        assert!((a - PI * 2.25).abs() < 1e-12, "{a}");
        // Square inside the disk: its area.
        let a = polygon_disk_area(&square(DVec2::ZERO, 0.5), DVec2::ZERO, 1.0);
        assert!((a - 1.0).abs() < 1e-15);
        // Half plane through the centre (a huge rectangle): half the disk.
        let half = [
            DVec2::new(0.0, -5.0),
            DVec2::new(5.0, -5.0),
            DVec2::new(5.0, 5.0),
            DVec2::new(0.0, 5.0),
        ];
        assert!((polygon_disk_area(&half, DVec2::ZERO, 1.0) - PI / 2.0).abs() < 1e-14);
        // Square with edges tangent to the circle: the whole disk.
        let a = polygon_disk_area(&square(DVec2::ZERO, 1.0), DVec2::ZERO, 1.0);
        assert!((a - PI).abs() < 1e-14);
        // Circular segment: the strip x >= 0.5 cuts r^2 (theta - sin theta)/2, theta = 2 pi/3.
        let strip = [
            DVec2::new(0.5, -5.0),
            DVec2::new(5.0, -5.0),
            DVec2::new(5.0, 5.0),
            DVec2::new(0.5, 5.0),
        ];
        let th = 2.0 * PI / 3.0;
        let seg = 0.5 * (th - th.sin());
        assert!((polygon_disk_area(&strip, DVec2::ZERO, 1.0) - seg).abs() < 1e-14);
        // Ellipse inside a big polygon: pi a b.
        let e = Ellipse {
            center: DVec2::new(0.3, 0.1),
            semi_axes: DVec2::new(3.0, 0.01),
            angle: 0.4,
        };
        assert!((polygon_ellipse_area(&square(DVec2::ZERO, 10.0), &e) - e.area()).abs() < 1e-14);
        // Disjoint.
        assert_eq!(
            polygon_disk_area(&square(DVec2::new(5.0, 5.0), 1.0), DVec2::ZERO, 1.0),
            0.0
        );
    }

    #[test]
    fn bad_input_gives_zero() {
        let sq = square(DVec2::ZERO, 1.0);
        assert_eq!(polygon_disk_area(&sq, DVec2::ZERO, 0.0), 0.0);
        assert_eq!(polygon_disk_area(&sq, DVec2::NAN, 1.0), 0.0);
        let mut bad = sq.clone();
        bad[1] = DVec2::new(f64::NAN, 0.0);
        assert_eq!(polygon_disk_area(&bad, DVec2::ZERO, 1.0), 0.0);
        assert_eq!(polygon_area(&bad), 0.0);
        let line = [DVec2::ZERO, DVec2::X, DVec2::X * 2.0];
        assert_eq!(polygon_disk_area(&line, DVec2::ZERO, 1.0), 0.0);
        let e = Ellipse {
            center: DVec2::ZERO,
            semi_axes: DVec2::new(1.0, 0.0),
            angle: 0.0,
        };
        assert_eq!(polygon_ellipse_area(&sq, &e), 0.0);
    }
}
