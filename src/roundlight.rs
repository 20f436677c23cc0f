//! Round lights (a sphere, a distant disk such as the sun): the cap of directions under which
//! a receiver point sees the light, Monte Carlo sampling uniform in that cap (point rays), and
//! the exact visible part of the cap by a **shadow cone** (cone and beam renderers).
//!
//! Both lights are uniform radiance `L` over a spherical cap of directions of half-angle
//! `alpha` about the unit axis `w` (toward the light): a sphere of radius `R` at distance `d`
//! gives `sin alpha = R / d`; a distant light gives `alpha` = half its angular diameter. The
//! irradiance is `E = L * P`, `P = integral over the visible cap of max(n . omega, 0) d omega`
//! (the projected solid angle).
//!
//! Exact path ([`shadow_cone_projected`]): the cone with apex at the receiver, frame at
//! distance 1 along `w` (gnomonic projection: planes through the apex become lines, so an
//! occluding triangle becomes a polygon) and section the disk of radius `tan alpha`. The KD-tree
//! walk with [`ConeCuller`] gathers the occluders, [`project_polygon_cone`] clips them to the
//! circumscribed 16-gon, the exact partition gives the unoccluded regions; each is cut to the
//! receiver's upper half-plane `n_w + n_xy . x >= 0` and measured exactly against the disk:
//! area `A` and first moment `M` ([`disk_area_moment`]). Then
//! `P ~= cos^2(alpha) (n_w A + n_xy . M)`.
//! In gnomonic coordinates the exact integrand is `(n_w + n_xy . x) / (1 + |x|^2)^2`; the
//! factor `cos^2 alpha` replaces `(1 + |x|^2)^-2`, which lies in `[cos^4 alpha, 1]` on the
//! disk, so the relative error is below `tan^2 alpha` (1 % for `R / d = 0.1`, 2e-5 for the
//! sun) and **zero for an unoccluded cap above the horizon** (`P = pi sin^2 alpha (n . w)`).
//!
//! Occluders count between the receiver and the plane of the sphere's tangent circle (depth
//! `(d^2 - R^2) / d` along `w`); a distant light has no far limit. A sphere light is not
//! geometry: it casts no shadow and the camera does not see it. A receiver inside a sphere
//! light gets nothing from it.

use crate::gather::Gather;
use crate::kdtree::Ray;
use crate::sampling::{Rng, stratified_2d};
use crate::shading::{RayCounts, RenderContext};
use beams::beam::Frame;
use beams::clip::{CONE_CLIP_SIDES, project_polygon_cone};
use beams::cone::{Cone, Ellipse};
use beams::cull::ConeCuller;
use beams::partition::Partitioner;
use beams::{Facet, tol};
use glam::{DVec2, DVec3};
use std::f64::consts::{PI, TAU};

/// Most occluder facets a shadow cone may meet before its point falls back on sampling (a
/// budget for the partition's quadratic cost, not a tolerance).
pub const MAX_SHADOW_FACETS: usize = 64;

/// A round light as seen from one receiver point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cap {
    /// Unit direction toward the light's centre.
    pub axis: DVec3,
    /// Half-angle of the cap: cosine, sine, tangent.
    pub cos_half: f64,
    pub sin_half: f64,
    pub tan_half: f64,
    /// Depth along `axis` beyond which nothing occludes (infinite for a distant light).
    pub far: f64,
    /// Distance to the sphere's centre (infinite for a distant light).
    pub dist: f64,
    pub radius: f64,
}

/// A round light prepared for shading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RoundLight {
    Sphere {
        center: DVec3,
        radius: f64,
        radiance: DVec3,
    },
    /// `direction` is unit, toward the light; `half_angle` in radians.
    Distant {
        direction: DVec3,
        half_angle: f64,
        radiance: DVec3,
    },
}

impl RoundLight {
    /// `None` for lights that emit nothing or have bad parameters (skipped by shading).
    pub fn sphere(center: DVec3, radius: f64, radiance: DVec3) -> Option<RoundLight> {
        (center.is_finite()
            && radius > 0.0
            && radius.is_finite()
            && radiance.is_finite()
            && radiance.max_element() > 0.0)
            .then_some(RoundLight::Sphere {
                center,
                radius,
                radiance,
            })
    }

    /// `angular_diameter` in radians, in `(0, pi)`.
    pub fn distant(direction: DVec3, angular_diameter: f64, radiance: DVec3) -> Option<RoundLight> {
        let d = direction.normalize_or_zero();
        (d != DVec3::ZERO
            && angular_diameter > 0.0
            && angular_diameter < PI
            && radiance.is_finite()
            && radiance.max_element() > 0.0)
            .then_some(RoundLight::Distant {
                direction: d,
                half_angle: 0.5 * angular_diameter,
                radiance,
            })
    }

    pub fn radiance(&self) -> DVec3 {
        match *self {
            RoundLight::Sphere { radiance, .. } | RoundLight::Distant { radiance, .. } => radiance,
        }
    }

    /// The cap seen from `p`; `None` when `p` is inside (or on) a sphere light.
    pub fn cap(&self, p: DVec3) -> Option<Cap> {
        match *self {
            RoundLight::Sphere { center, radius, .. } => {
                let v = center - p;
                let d = v.length();
                if d.is_nan() || d <= radius * (1.0 + tol::ROUND_LIGHT_INSIDE_REL) || !d.is_finite()
                {
                    return None;
                }
                let s = radius / d;
                let c = (1.0 - s * s).sqrt();
                Some(Cap {
                    axis: v / d,
                    cos_half: c,
                    sin_half: s,
                    tan_half: s / c,
                    far: (d - radius) * (d + radius) / d,
                    dist: d,
                    radius,
                })
            }
            RoundLight::Distant {
                direction,
                half_angle,
                ..
            } => {
                let (s, c) = half_angle.sin_cos();
                Some(Cap {
                    axis: direction,
                    cos_half: c,
                    sin_half: s,
                    tan_half: s / c,
                    far: f64::INFINITY,
                    dist: f64::INFINITY,
                    radius: 0.0,
                })
            }
        }
    }
}

impl Cap {
    /// Solid angle `2 pi (1 - cos alpha)`, written without cancellation.
    pub fn solid_angle(&self) -> f64 {
        TAU * self.sin_half * self.sin_half / (1.0 + self.cos_half)
    }

    /// The direction of unit-square sample `u`, uniform in solid angle over the cap.
    pub fn direction(&self, u: DVec2) -> DVec3 {
        // 1 - cos(theta) = u.x (1 - cos alpha), stable for tiny caps.
        let one_minus = u.x * self.sin_half * self.sin_half / (1.0 + self.cos_half);
        let cos_t = 1.0 - one_minus;
        let sin_t = (one_minus * (2.0 - one_minus)).max(0.0).sqrt();
        let (sp, cp) = (TAU * u.y).sin_cos();
        let (e1, e2) = self.axis.any_orthonormal_pair();
        self.axis * cos_t + (e1 * cp + e2 * sp) * sin_t
    }

    /// Distance along unit direction `d` (from the point the cap was computed for) to the
    /// light's near surface: where a shadow ray stops. Infinite for a distant light.
    pub fn reach(&self, d: DVec3) -> f64 {
        if !self.dist.is_finite() {
            return f64::INFINITY;
        }
        let b = self.dist * d.dot(self.axis);
        let disc = b * b - (self.dist - self.radius) * (self.dist + self.radius);
        (b - disc.max(0.0).sqrt()).max(0.0)
    }

    /// Unoccluded projected solid angle when the whole cap is above the horizon of `n`.
    pub fn projected_unoccluded(&self, n: DVec3) -> Option<f64> {
        let nw = n.dot(self.axis);
        (nw >= self.sin_half).then_some(PI * self.sin_half * self.sin_half * nw)
    }
}

/// Per-worker buffers of the exact shadow cones.
#[derive(Default)]
pub struct ShadowScratch {
    pub gather: Gather,
    pub partitioner: Partitioner,
    pub facets: Vec<Facet>,
    poly: Vec<DVec2>,
    /// Shadow cones computed / fallen back on sampling (for statistics).
    pub cones: u64,
    pub fallbacks: u64,
}

/// Irradiance from a round light at `origin` (the receiver point already offset off its
/// surface) with unit normal `n`: the exact shadow cone when `ctx.round_shadows_exact`, else
/// (or when the cone's partition fails or is over budget) `ctx.opts.light_samples` stratified
/// samples uniform in the cap, each with a shadow ray.
#[allow(clippy::too_many_arguments)]
pub fn irradiance(
    ctx: &RenderContext,
    light: &RoundLight,
    origin: DVec3,
    n: DVec3,
    skip_polygon: Option<u32>,
    rng: &mut Rng,
    square: &mut Vec<DVec2>,
    scratch: &mut ShadowScratch,
    counts: &mut RayCounts,
) -> DVec3 {
    let Some(cap) = light.cap(origin) else {
        return DVec3::ZERO;
    };
    // Nothing of the cap above the horizon: no light, no ray.
    if n.dot(cap.axis) <= -cap.sin_half {
        return DVec3::ZERO;
    }
    if ctx.round_shadows_exact {
        if let Some(p) = shadow_cone_projected(ctx, &cap, origin, n, skip_polygon, scratch) {
            scratch.cones += 1;
            return light.radiance() * p;
        }
        scratch.fallbacks += 1;
    }
    light.radiance() * sampled_projected(ctx, &cap, origin, n, rng, square, counts)
}

/// Monte Carlo estimate of the visible projected solid angle: `light_samples` stratified
/// samples uniform in the cap's solid angle (estimator `Omega / N sum max(n . d, 0) V(d)`).
pub fn sampled_projected(
    ctx: &RenderContext,
    cap: &Cap,
    origin: DVec3,
    n: DVec3,
    rng: &mut Rng,
    square: &mut Vec<DVec2>,
    counts: &mut RayCounts,
) -> f64 {
    let k = ctx.opts.light_samples.max(1);
    square.clear();
    stratified_2d(k, rng, square);
    let mut sum = 0.0;
    for u in square.iter() {
        let d = cap.direction(*u);
        let cos = n.dot(d);
        if cos.is_nan() || cos <= 0.0 {
            continue;
        }
        counts.shadow += 1;
        let ray = Ray { origin, dir: d };
        if !ctx.kd.occluded(&ray, 0.0, cap.reach(d)) {
            sum += cos;
        }
    }
    sum * cap.solid_angle() / f64::from(k)
}

/// The shadow cone of `cap` from `origin` (module doc): the visible projected solid angle,
/// or `None` when the cone cannot be built, meets more than [`MAX_SHADOW_FACETS`] occluders
/// or its partition fails (the caller samples instead).
pub fn shadow_cone_projected(
    ctx: &RenderContext,
    cap: &Cap,
    origin: DVec3,
    n: DVec3,
    skip_polygon: Option<u32>,
    scratch: &mut ShadowScratch,
) -> Option<f64> {
    let (e1, e2) = cap.axis.any_orthonormal_pair();
    // The frame's plane at distance `d` (the scene's diagonal) along the axis, its unit
    // steps `d` long: frame coordinates are the same directions (tangents of the angle from
    // the axis) at any scale, and the cone's parameter (1 on the plane) stays of order 1. At
    // distance 1, a scene of size 10^-15 lay below the clipping's smallest parameter (shadows
    // lost) and one of 10^15 lost the unit step to rounding.
    let d = ctx.scale;
    let frame = Frame {
        origin: origin + cap.axis * d,
        u: e1 * d,
        v: e2 * d,
    };
    let r = cap.tan_half;
    let cone = Cone::new(
        origin,
        frame,
        Ellipse::circle(DVec2::ZERO, r),
        0.0,
        cap.far / d,
    )?;
    // Step 1: gather the occluders the cone may meet and project them (clipped to the 16-gon).
    let culler = ConeCuller::new(&cone);
    scratch.gather.collect(&ctx.kd, |b| culler.classify(b));
    scratch.facets.clear();
    for &t in &scratch.gather.tris {
        let id = ctx.scene.tri_polygon[t as usize];
        if skip_polygon == Some(id) {
            continue;
        }
        if let Some(f) = project_polygon_cone(&cone, &ctx.kd.triangle(t), &[], id) {
            scratch.facets.push(f);
        }
    }
    if scratch.facets.len() > MAX_SHADOW_FACETS {
        return None;
    }
    // Step 2: the receiver's horizon in the frame: h(x) = n_w + n_xy . x >= 0 above it.
    let h = DVec3::new(n.dot(e1), n.dot(e2), n.dot(cap.axis));
    let section = cone.ellipse.polygon(CONE_CLIP_SIDES, true);
    let mut acc = (0.0, DVec2::ZERO);
    let mut add = |tri: &[DVec2], poly: &mut Vec<DVec2>| {
        clip_half_plane(tri, h, poly);
        let (a, m) = disk_area_moment(poly, r);
        acc.0 += a;
        acc.1 += m;
    };
    let mut poly = std::mem::take(&mut scratch.poly);
    if scratch.facets.is_empty() {
        // Step 3a: nothing in the way: the whole disk (inside the section) is visible.
        add(&section, &mut poly);
    } else {
        // Step 3b: exact partition; regions without a facet are the visible part.
        let part = scratch
            .partitioner
            .partition(&section, &scratch.facets)
            .ok()?;
        for reg in part.regions.iter().filter(|reg| reg.id.is_none()) {
            for t in &reg.triangles {
                add(t, &mut poly);
            }
        }
    }
    scratch.poly = poly;
    let p = cap.cos_half * cap.cos_half * (h.z * acc.0 + h.x * acc.1.x + h.y * acc.1.y);
    // Rounding may leave a tiny negative value at a grazing horizon; never NaN.
    Some(if p.is_finite() { p.max(0.0) } else { 0.0 })
}

/// Sutherland-Hodgman clip of a convex polygon to `h.x x + h.y y + h.z >= 0` into `out`.
fn clip_half_plane(poly: &[DVec2], h: DVec3, out: &mut Vec<DVec2>) {
    out.clear();
    let f = |p: DVec2| h.x * p.x + h.y * p.y + h.z;
    let n = poly.len();
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        let (fa, fb) = (f(a), f(b));
        if fa >= 0.0 {
            out.push(a);
        }
        if (fa >= 0.0) != (fb >= 0.0) {
            let s = fa / (fa - fb);
            out.push(a + (b - a) * s);
        }
    }
}

/// Area and first moment (integral of x over the set) of `poly ∩ disk(0, r)`, exact up to
/// rounding, for a simple polygon of either orientation; `(0, 0)` for bad input.
///
/// Per edge `p -> q` the signed set (triangle 0-p-q) ∩ disk is cut at the circle: a piece
/// inside is a triangle (area `cross / 2`, moment `area (m1 + m2) / 3`), a piece outside a
/// circular sector (area `angle / 2`, moment `(sin b - sin a, cos a - cos b) / 3` in the unit
/// disk, for the sector from angle a to b).
pub fn disk_area_moment(poly: &[DVec2], r: f64) -> (f64, DVec2) {
    if poly.len() < 3 || !(r > 0.0 && r.is_finite()) {
        return (0.0, DVec2::ZERO);
    }
    let inv = 1.0 / r;
    let n = poly.len();
    let (mut area, mut mom) = (0.0, DVec2::ZERO);
    for k in 0..n {
        let (a, m) = edge_unit(poly[k] * inv, poly[(k + 1) % n] * inv);
        area += a;
        mom += m;
    }
    if area < 0.0 {
        area = -area;
        mom = -mom;
    }
    let (area, mom) = (area * r * r, mom * (r * r * r));
    if area.is_finite() && mom.is_finite() {
        (area, mom)
    } else {
        (0.0, DVec2::ZERO)
    }
}

/// Signed area and moment of (triangle 0-p-q) ∩ unit disk.
fn edge_unit(p: DVec2, q: DVec2) -> (f64, DVec2) {
    let sector = |x: DVec2, y: DVec2| {
        let (ux, uy) = (x.normalize_or_zero(), y.normalize_or_zero());
        let ang = x.perp_dot(y).atan2(x.dot(y));
        (0.5 * ang, DVec2::new(uy.y - ux.y, ux.x - uy.x) / 3.0)
    };
    let tri = |x: DVec2, y: DVec2| {
        let a = 0.5 * x.perp_dot(y);
        (a, a * (x + y) / 3.0)
    };
    let d = q - p;
    let a = d.length_squared();
    if a == 0.0 {
        return (0.0, DVec2::ZERO);
    }
    // Crossings p + s d with |x| = 1: a s^2 + 2 b s + (|p|^2 - 1) = 0.
    let b = p.dot(d);
    let perp = p.perp_dot(d);
    let disc = a - perp * perp; // = b^2 - a c
    if disc <= 0.0 {
        return sector(p, q);
    }
    let sq = disc.sqrt();
    let (s1, s2) = ((-b - sq) / a, (-b + sq) / a);
    if s1 >= 1.0 || s2 <= 0.0 || !(s1.is_finite() && s2.is_finite()) {
        return sector(p, q);
    }
    let (s1, s2) = (s1.max(0.0), s2.min(1.0));
    let m1 = if s1 <= 0.0 { p } else { p + d * s1 };
    let m2 = if s2 >= 1.0 { q } else { p + d * s2 };
    let (mut ar, mut mo) = tri(m1, m2);
    if s1 > 0.0 {
        let (x, y) = sector(p, m1);
        ar += x;
        mo += y;
    }
    if s2 < 1.0 {
        let (x, y) = sector(m2, q);
        ar += x;
        mo += y;
    }
    (ar, mo)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Area and moment of poly ∩ disk by polar midpoint quadrature (independent reference).
    fn polar(poly: &[DVec2], r: f64, nr: usize, na: usize) -> (f64, DVec2) {
        let (mut a, mut m) = (0.0, DVec2::ZERO);
        for i in 0..nr {
            let rho = r * (i as f64 + 0.5) / nr as f64;
            for k in 0..na {
                let th = TAU * (k as f64 + 0.5) / na as f64;
                let x = DVec2::new(th.cos(), th.sin()) * rho;
                if beams::poly::point_in_polygon(x, poly) {
                    let w = rho * (r / nr as f64) * (TAU / na as f64);
                    a += w;
                    m += x * w;
                }
            }
        }
        (a, m)
    }

    #[test]
    fn area_moment_against_polar_quadrature() {
        let cases: Vec<Vec<DVec2>> = vec![
            // Half-plane-ish big square cut at x = 0.3.
            vec![
                DVec2::new(0.3, -5.0),
                DVec2::new(5.0, -5.0),
                DVec2::new(5.0, 5.0),
                DVec2::new(0.3, 5.0),
            ],
            // A triangle crossing the circle, clockwise.
            vec![
                DVec2::new(-0.2, 0.1),
                DVec2::new(0.4, 1.5),
                DVec2::new(1.3, -0.4),
            ],
            // Inside the disk.
            vec![
                DVec2::new(-0.2, -0.2),
                DVec2::new(0.3, -0.1),
                DVec2::new(0.0, 0.4),
            ],
        ];
        let r = 1.0;
        for poly in &cases {
            let (a, m) = disk_area_moment(poly, r);
            let (qa, qm) = polar(poly, r, 800, 1600);
            assert!((a - qa).abs() < 2e-3, "{a} vs {qa}");
            assert!((m - qm).length() < 2e-3, "{m} vs {qm}");
        }
        // Closed form: the segment x >= 0.3 of the unit disk.
        let h = 0.3f64;
        let seg_area = h.acos() - h * (1.0 - h * h).sqrt();
        let seg_mx = 2.0 / 3.0 * (1.0 - h * h).powf(1.5);
        let (a, m) = disk_area_moment(&cases[0], 1.0);
        assert!((a - seg_area).abs() < 1e-13 && (m.x - seg_mx).abs() < 1e-13 && m.y.abs() < 1e-13);
        // Scaling: r = 2 multiplies the area by 4 and the moment by 8.
        let s: Vec<DVec2> = cases[0].iter().map(|&p| p * 2.0).collect();
        let (a2, m2) = disk_area_moment(&s, 2.0);
        assert!((a2 - 4.0 * seg_area).abs() < 1e-12 && (m2.x - 8.0 * seg_mx).abs() < 1e-12);
        // Bad input.
        assert_eq!(disk_area_moment(&cases[0], f64::NAN), (0.0, DVec2::ZERO));
        assert_eq!(disk_area_moment(&cases[0][..2], 1.0), (0.0, DVec2::ZERO));
    }

    #[test]
    fn cap_geometry_and_sampling() {
        let l = RoundLight::sphere(DVec3::new(0.0, 10.0, 0.0), 2.0, DVec3::ONE).unwrap();
        let cap = l.cap(DVec3::ZERO).unwrap();
        assert!((cap.sin_half - 0.2).abs() < 1e-15);
        assert!((cap.solid_angle() - TAU * (1.0 - cap.cos_half)).abs() < 1e-12);
        // Inside the sphere: nothing.
        assert!(l.cap(DVec3::new(0.0, 9.0, 0.0)).is_none());
        // Sampled directions lie in the cap; reach hits the sphere surface.
        for k in 0..50 {
            let u = DVec2::new((k as f64 + 0.5) / 50.0, (k as f64 * 0.618) % 1.0);
            let d = cap.direction(u);
            assert!((d.length() - 1.0).abs() < 1e-12);
            assert!(d.dot(cap.axis) >= cap.cos_half - 1e-12);
            let x = d * cap.reach(d);
            assert!(((x - DVec3::new(0.0, 10.0, 0.0)).length() - 2.0).abs() < 1e-9);
        }
        // Closed form of the unoccluded sphere: pi (R/d)^2 cos.
        let n = DVec3::new(0.6, 0.8, 0.0);
        let p = cap.projected_unoccluded(n).unwrap();
        assert!((p - PI * 0.04 * 0.8).abs() < 1e-15);
        assert!(RoundLight::sphere(DVec3::ZERO, 0.0, DVec3::ONE).is_none());
        assert!(RoundLight::distant(DVec3::ZERO, 0.01, DVec3::ONE).is_none());
        assert!(RoundLight::distant(DVec3::Y, 0.01, DVec3::ZERO).is_none());
    }
}
