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
//! walk with the cone's outer pyramid ([`ConeCuller::outer`]) gathers the occluders,
//! [`ConeClip`] clips them to the circumscribed 16-gon (those whose box lies outside the
//! pyramid skipped), the exact partition gives the unoccluded regions; each is cut to the
//! receiver's upper half-plane `n_w + n_xy . x >= 0` (there `n . omega >= 0`) and its
//! directions inside the cap measured exactly by their vector irradiance
//! `Phi = integral of omega d omega` ([`disk_flux`]: Stokes' theorem turns it into a contour
//! integral over great-circle arcs, the straight edges, and arcs of the cap's rim, each in
//! closed form). Then `P = n . sum Phi`, exact up to rounding for any cap width
//! (`P = pi sin^2 alpha (n . w)` unoccluded above the horizon). Caps wider than
//! `tan alpha` = [`tol::ROUND_LIGHT_MAX_TAN`] are sampled instead: the frame's coordinates
//! grow with `tan alpha` and the partition loses the occluders against them.
//! (Before 2026-12-13 the cosine weight was taken to first order, `cos^2(alpha) (n_w A +
//! n_xy . M)` from the area `A` and moment `M` of the piece, off by up to `tan^2 alpha`
//! relative: 6.98 against 0.65 for a 179-degree distant light.)
//!
//! Occluders count between the receiver and the plane of the sphere's tangent circle (depth
//! `(d^2 - R^2) / d` along `w`), which holds exactly when nothing lies inside the sphere: a
//! sphere light that geometry enters ([`geometry_enters_ball`]) is sampled instead. A distant
//! light has no far limit. A sphere light is not
//! geometry: it casts no shadow and the camera does not see it. A receiver inside a sphere
//! light gets nothing from it.

use crate::gather::Gather;
use crate::kdtree::Ray;
use crate::sampling::{Rng, stratified_2d};
use crate::shading::{RayCounts, RenderContext};
use beams::beam::Frame;
use beams::clip::{ClipScratch, ConeClip};
use beams::cone::{Cone, Ellipse};
use beams::cull::ConeCuller;
use beams::partition::Partitioner;
use beams::{Aabb, Facet, tol};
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
                let mut d = v.length();
                if d == f64::INFINITY && v.is_finite() {
                    // |v|^2 overflows (a light beyond about 1.3e154): scaled by its largest
                    // component. (Such a light was "inside" and gave no light, by a review.)
                    let m = v.abs().max_element();
                    d = m * (v / m).length();
                }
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
                    far: Some((d - radius) * (d + radius) / d)
                        .filter(|f| f.is_finite())
                        .unwrap_or((d - radius) * (1.0 + s)),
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
    clip: ClipScratch,
    /// Shadow cones computed / fallen back on sampling (for statistics).
    pub cones: u64,
    pub fallbacks: u64,
}

/// Whether some triangle of `scene` has a point strictly inside the ball (`center`, `radius`):
/// then a sphere light there is sampled rather than shadowed by cones, which count occluders
/// up to the plane of the tangent circle, so also inside the sphere (an independent review: a
/// wall through a sphere light, 36 % off at a point next to it). Triangles whose box misses
/// the ball's are skipped; the others are measured by their closest point to the centre.
pub fn geometry_enters_ball(scene: &crate::scene::Scene, center: DVec3, radius: f64) -> bool {
    let (lo, hi) = (center - DVec3::splat(radius), center + DVec3::splat(radius));
    (0..scene.triangles.len() as u32).any(|t| {
        let tri = scene.triangle_positions(t);
        let (a, b) = (
            tri[0].min(tri[1]).min(tri[2]),
            tri[0].max(tri[1]).max(tri[2]),
        );
        if a.cmpgt(hi).any() || b.cmplt(lo).any() {
            return false;
        }
        let q = closest_on_triangle(center, &tri);
        (q - center).length_squared() < radius * radius
    })
}

/// The point of triangle `t` closest to `p` (Ericson, Real-Time Collision Detection 5.1.5:
/// Voronoi regions of the vertices, edges and face).
fn closest_on_triangle(p: DVec3, t: &[DVec3; 3]) -> DVec3 {
    let [a, b, c] = *t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Irradiance from a round light at `origin` (the receiver point already offset off its
/// surface) with unit normal `n`: the exact shadow cone when `ctx.round_shadows_exact` and
/// `exact` (false for a sphere light that geometry enters, [`geometry_enters_ball`]), else
/// `ctx.opts.light_samples` stratified samples uniform in the cap, each with a shadow ray
/// (where an exact shadow cone was asked for but is refused or not applicable, at least
/// [`crate::shading::EXACT_FALLBACK_MIN_LIGHT_SAMPLES`], counted as a fallback).
#[allow(clippy::too_many_arguments)]
pub fn irradiance(
    ctx: &RenderContext,
    light: &RoundLight,
    exact: bool,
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
    let samples = if ctx.round_shadows_exact {
        if exact && let Some(p) = shadow_cone_projected(ctx, &cap, origin, n, skip_polygon, scratch)
        {
            scratch.cones += 1;
            return light.radiance() * p;
        }
        scratch.fallbacks += 1;
        ctx.opts.fallback_light_samples()
    } else {
        ctx.opts.light_samples
    };
    light.radiance() * sampled_projected_with(ctx, &cap, origin, n, samples, rng, square, counts)
}

/// Monte Carlo estimate of the visible projected solid angle: `ctx.opts.light_samples`
/// stratified samples uniform in the cap's solid angle (estimator
/// `Omega / N sum max(n . d, 0) V(d)`).
pub fn sampled_projected(
    ctx: &RenderContext,
    cap: &Cap,
    origin: DVec3,
    n: DVec3,
    rng: &mut Rng,
    square: &mut Vec<DVec2>,
    counts: &mut RayCounts,
) -> f64 {
    let k = ctx.opts.light_samples;
    sampled_projected_with(ctx, cap, origin, n, k, rng, square, counts)
}

/// [`sampled_projected`] with `samples` (at least 1) samples.
#[allow(clippy::too_many_arguments)]
fn sampled_projected_with(
    ctx: &RenderContext,
    cap: &Cap,
    origin: DVec3,
    n: DVec3,
    samples: u32,
    rng: &mut Rng,
    square: &mut Vec<DVec2>,
    counts: &mut RayCounts,
) -> f64 {
    let k = samples.max(1);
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
/// or `None` when the cap is wider than `tan(alpha)` = [`tol::ROUND_LIGHT_MAX_TAN`], the cone
/// cannot be built, meets more than [`MAX_SHADOW_FACETS`] occluders or its partition fails
/// (the caller samples instead).
pub fn shadow_cone_projected(
    ctx: &RenderContext,
    cap: &Cap,
    origin: DVec3,
    n: DVec3,
    skip_polygon: Option<u32>,
    scratch: &mut ShadowScratch,
) -> Option<f64> {
    if cap.tan_half.is_nan() || cap.tan_half > tol::ROUND_LIGHT_MAX_TAN {
        return None;
    }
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
    let culler = ConeCuller::outer(&cone);
    scratch.gather.collect(&ctx.kd, |b| culler.is_outside(b));
    scratch.facets.clear();
    let clip = ConeClip::new(&cone);
    let section = clip.section();
    // The projection drops facets of area below DEGENERATE_AREA_REL times the squared
    // section size; under a wide cap (a big section) whole tessellated occluders fell below
    // it and cast no shadow (found by an independent review). Their areas are summed (a
    // bound on what they could hide: the weight of the projected solid angle is at most 1
    // per unit of frame area) and the cone refuses when that could matter.
    let (lo, hi) = section.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), &q| (lo.min(q), hi.max(q)),
    );
    let ext = (hi - lo).max_element();
    let tiny = tol::DEGENERATE_AREA_REL * ext * ext;
    let pr = clip.projector();
    let mut dropped = 0.0;
    let off = ctx.offset_at(skip_polygon);
    for &t in &scratch.gather.tris {
        let id = ctx.scene.tri_polygon[t as usize];
        if skip_polygon == Some(id) {
            continue;
        }
        let tri = ctx.kd.triangle(t);
        // The leaves met hold whole triangles: one whose box lies outside the cone's outer
        // pyramid (which holds the 16-gon's pyramid) has nothing to project.
        if culler.is_outside(&Aabb::from_points(&tri)) {
            continue;
        }
        // A closed mesh's facets facing away from the point hide nothing its facing ones do
        // not (`Solids::faces_away`): half a tessellated solid's facets, under the budget.
        if ctx.solids.faces_away(id, &tri, origin, skip_polygon, off) {
            continue;
        }
        if let Some(f) = clip.project(&mut scratch.clip, &tri, &[], id) {
            scratch.facets.push(f);
            if scratch.facets.len() > MAX_SHADOW_FACETS {
                return None;
            }
        } else if let Some(a) = dropped_area(pr, &tri, cone.far, lo, hi) {
            dropped += a.min(tiny);
        }
    }
    if dropped > tol::ROUND_LIGHT_DROPPED_REL * cap.solid_angle() {
        return None;
    }
    // Step 2: the receiver's horizon in the frame: h(x) = n_w + n_xy . x >= 0 above it.
    let h = DVec3::new(n.dot(e1), n.dot(e2), n.dot(cap.axis));
    let mut acc = DVec3::ZERO;
    let mut add = |tri: &[DVec2], poly: &mut Vec<DVec2>| {
        clip_half_plane(tri, h, poly);
        acc += disk_flux(poly, cap);
    };
    let mut poly = std::mem::take(&mut scratch.poly);
    if scratch.facets.is_empty() {
        // Step 3a: nothing in the way: the whole disk (inside the section) is visible. With
        // the whole cap above the horizon that is the closed form
        // ([`Cap::projected_unoccluded`]; most of a lit scene's cones: the contour sum over
        // the 16-gon's rim arcs gives the same up to rounding, at 16 arc tangents).
        if let Some(p) = cap.projected_unoccluded(n) {
            scratch.poly = poly;
            return Some(if p.is_finite() { p } else { 0.0 });
        }
        add(section, &mut poly);
    } else {
        // Step 3b: exact partition; regions without a facet are the visible part.
        let part = scratch
            .partitioner
            .partition(section, &scratch.facets)
            .ok()?;
        for reg in part.regions.iter().filter(|reg| reg.id.is_none()) {
            for t in &reg.triangles {
                add(t, &mut poly);
            }
        }
    }
    scratch.poly = poly;
    let p = h.dot(acc);
    // Rounding may leave a tiny negative value at a grazing horizon; never NaN.
    Some(if p.is_finite() { p.max(0.0) } else { 0.0 })
}

/// The frame area of triangle `tri`'s image when it lies wholly in front of the apex and
/// short of `far` and its image's box meets the box `lo..hi` (the section's): a triangle the
/// projection may have dropped for its size. `None` otherwise (behind, beyond, aside, or
/// not finite).
fn dropped_area(
    pr: &beams::beam::Projector,
    tri: &[DVec3; 3],
    far: f64,
    lo: DVec2,
    hi: DVec2,
) -> Option<f64> {
    let mut q = [DVec2::ZERO; 3];
    for (k, &v) in tri.iter().enumerate() {
        let h = pr.homogeneous(v);
        if !(h.z > tol::CLIP_T_MIN && h.z <= far) {
            return None;
        }
        q[k] = DVec2::new(h.x / h.z, h.y / h.z);
    }
    let (a, b) = (q[0].min(q[1]).min(q[2]), q[0].max(q[1]).max(q[2]));
    if a.x > hi.x || a.y > hi.y || b.x < lo.x || b.y < lo.y {
        return None;
    }
    let area = 0.5 * (q[1] - q[0]).perp_dot(q[2] - q[0]).abs();
    area.is_finite().then_some(area)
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

/// The vector irradiance `Phi = integral of omega d omega` over the directions whose gnomonic
/// images lie in `poly ∩ disk(0, tan alpha)`, in frame coordinates (x along `e1`, y along
/// `e2`, z along the axis): exact up to rounding, for a simple polygon of either orientation;
/// zero for bad input. The projected solid angle of that set for a unit normal with frame
/// coordinates `h` is `h . Phi` where `h . omega >= 0` on the set.
///
/// By Stokes (the cone over the set is closed), `Phi = 1/2 (contour integral of omega x
/// d omega)` around its boundary. Per edge `p -> q` the signed set (triangle 0-p-q) ∩ disk is
/// cut at the circle: the radial sides cancel between neighbouring edges, a piece of the edge
/// inside the disk is a great-circle arc (angle `theta` between the directions `A`, `B`:
/// `theta A x B / |A x B|`), a piece outside becomes an arc of the cap's rim from angle `a` to
/// `b` (`(sin alpha cos alpha (sin a - sin b), sin alpha cos alpha (cos b - cos a),
/// sin^2 alpha (b - a))`). The whole cap gives `(0, 0, pi sin^2 alpha)`.
pub fn disk_flux(poly: &[DVec2], cap: &Cap) -> DVec3 {
    let r = cap.tan_half;
    if poly.len() < 3 || !(r > 0.0 && r.is_finite()) {
        return DVec3::ZERO;
    }
    let inv = 1.0 / r;
    let n = poly.len();
    let mut phi = DVec3::ZERO;
    let mut area = 0.0;
    for k in 0..n {
        let (p, q) = (poly[k], poly[(k + 1) % n]);
        area += p.perp_dot(q);
        phi += edge_flux(p * inv, q * inv, r, cap.sin_half, cap.cos_half);
    }
    let phi = if area < 0.0 { -0.5 * phi } else { 0.5 * phi };
    if phi.is_finite() { phi } else { DVec3::ZERO }
}

/// Twice the contour integral's share of edge `p -> q` (in units of the disk's radius `r`,
/// the cap's half-angle of sine `s` and cosine `c`): see [`disk_flux`].
fn edge_flux(p: DVec2, q: DVec2, r: f64, s: f64, c: f64) -> DVec3 {
    // The rim from the angle of x to the angle of y (less than pi apart, signed).
    let rim = |x: DVec2, y: DVec2| {
        let (ux, uy) = (x.normalize_or_zero(), y.normalize_or_zero());
        let ang = x.perp_dot(y).atan2(x.dot(y));
        let sc = s * c;
        DVec3::new(sc * (ux.y - uy.y), sc * (uy.x - ux.x), s * s * ang)
    };
    // The great-circle arc between the directions of frame points x r and y r.
    let great = |x: DVec2, y: DVec2| {
        let (a, b) = ((x * r).extend(1.0), (y * r).extend(1.0));
        let cr = a.cross(b);
        let len = cr.length();
        if len == 0.0 || !len.is_finite() {
            return DVec3::ZERO;
        }
        cr * (len.atan2(a.dot(b)) / len)
    };
    let d = q - p;
    let a = d.length_squared();
    if a == 0.0 {
        return DVec3::ZERO;
    }
    // Crossings p + t d with |x| = 1: a t^2 + 2 b t + (|p|^2 - 1) = 0.
    let b = p.dot(d);
    let perp = p.perp_dot(d);
    let disc = a - perp * perp; // = b^2 - a c
    if disc <= 0.0 {
        return rim(p, q);
    }
    let sq = disc.sqrt();
    let (t1, t2) = ((-b - sq) / a, (-b + sq) / a);
    if t1 >= 1.0 || t2 <= 0.0 || !(t1.is_finite() && t2.is_finite()) {
        return rim(p, q);
    }
    let (t1, t2) = (t1.max(0.0), t2.min(1.0));
    let m1 = if t1 <= 0.0 { p } else { p + d * t1 };
    let m2 = if t2 >= 1.0 { q } else { p + d * t2 };
    let mut f = great(m1, m2);
    if t1 > 0.0 {
        f += rim(p, m1);
    }
    if t2 < 1.0 {
        f += rim(m2, q);
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cap of half-angle `alpha` about the z axis.
    fn cap_of(alpha: f64) -> Cap {
        RoundLight::distant(DVec3::Z, 2.0 * alpha, DVec3::ONE)
            .unwrap()
            .cap(DVec3::ZERO)
            .unwrap()
    }

    /// `integral of omega d omega` over the directions of the cap (about z) whose gnomonic
    /// images `tan(theta) (cos phi, sin phi)` lie in `poly`: midpoint quadrature in the cap's
    /// polar angles (independent reference).
    fn polar(poly: &[DVec2], alpha: f64, nt: usize, np: usize) -> DVec3 {
        let mut f = DVec3::ZERO;
        let (dt, dp) = (alpha / nt as f64, TAU / np as f64);
        for i in 0..nt {
            let th = dt * (i as f64 + 0.5);
            let (st, ct) = th.sin_cos();
            for k in 0..np {
                let (sp, cp) = (dp * (k as f64 + 0.5)).sin_cos();
                if beams::poly::point_in_polygon(DVec2::new(cp, sp) * (st / ct), poly) {
                    f += DVec3::new(st * cp, st * sp, ct) * (st * dt * dp);
                }
            }
        }
        f
    }

    #[test]
    fn flux_against_polar_quadrature_and_closed_forms() {
        let cases: Vec<Vec<DVec2>> = vec![
            // The half-plane x >= 0.3 (a big square).
            vec![
                DVec2::new(0.3, -50.0),
                DVec2::new(50.0, -50.0),
                DVec2::new(50.0, 50.0),
                DVec2::new(0.3, 50.0),
            ],
            // A triangle crossing the rim, clockwise.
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
            // Around the centre, crossing the rim of the narrow caps.
            vec![
                DVec2::new(-2.0, -0.5),
                DVec2::new(1.5, -1.0),
                DVec2::new(0.5, 3.0),
            ],
        ];
        // Narrow to nearly a hemisphere (tan alpha = 0.1 .. 14): the first-order weight
        // of earlier versions was off by up to tan^2(alpha) here.
        for alpha in [0.1, 0.7, 1.2, 1.5] {
            let cap = cap_of(alpha);
            for (i, poly) in cases.iter().enumerate() {
                let got = disk_flux(poly, &cap);
                let want = polar(poly, alpha, 600, 1200);
                let scale = cap.solid_angle();
                assert!(
                    (got - want).length() < 3e-3 * scale,
                    "alpha {alpha}, case {i}: {got} vs {want}"
                );
                // Either orientation.
                let rev: Vec<DVec2> = poly.iter().rev().copied().collect();
                assert!((disk_flux(&rev, &cap) - got).length() <= 1e-14 * scale);
            }
            // Closed forms: the whole cap (pi sin^2 alpha along the axis) and the half
            // x >= 0 (alpha - sin alpha cos alpha along x).
            let (s, c) = alpha.sin_cos();
            let big = 1e3 * cap.tan_half;
            let square = [
                DVec2::new(-big, -big),
                DVec2::new(big, -big),
                DVec2::new(big, big),
                DVec2::new(-big, big),
            ];
            let whole = disk_flux(&square, &cap);
            let want = DVec3::new(0.0, 0.0, PI * s * s);
            assert!((whole - want).length() < 1e-14, "{whole} vs {want}");
            let half = [
                DVec2::new(0.0, -big),
                DVec2::new(big, -big),
                DVec2::new(big, big),
                DVec2::new(0.0, big),
            ];
            let got = disk_flux(&half, &cap);
            let want = DVec3::new(alpha - s * c, 0.0, 0.5 * PI * s * s);
            assert!((got - want).length() < 1e-13, "{got} vs {want}");
        }
        // Bad input.
        let cap = cap_of(0.3);
        assert_eq!(disk_flux(&cases[0][..2], &cap), DVec3::ZERO);
        let nan = [DVec2::new(f64::NAN, 0.0), DVec2::X, DVec2::Y];
        assert_eq!(disk_flux(&nan, &cap), DVec3::ZERO);
    }

    /// An unoccluded shadow cone with the whole cap above the horizon takes the closed form
    /// (`Cap::projected_unoccluded`); it is what the contour sum over the circumscribed 16-gon
    /// (clipped to the horizon) gives, up to the sum's rounding, from the cap touching the
    /// horizon to overhead, narrow to wide caps; there is no closed form once the horizon cuts
    /// the cap.
    #[test]
    fn the_unoccluded_closed_form_is_the_contour_sum() {
        let section = Ellipse::circle(DVec2::ZERO, 1.0).polygon(beams::clip::CONE_CLIP_SIDES, true);
        let mut poly = Vec::new();
        for alpha in [1e-4, 0.01, 0.3, 0.9, 1.4] {
            let cap = cap_of(alpha);
            let r = cap.tan_half;
            let sec: Vec<DVec2> = section.iter().map(|&q| q * r).collect();
            // n . axis from sin(alpha) (the cap touching the horizon) to 1.
            for k in 0..=8 {
                let nw = cap.sin_half + (1.0 - cap.sin_half) * f64::from(k) / 8.0;
                let nw = nw.min(1.0);
                let phi = 0.7 + f64::from(k);
                let s = (1.0 - nw * nw).max(0.0).sqrt();
                let n = DVec3::new(s * phi.cos(), s * phi.sin(), nw);
                let closed = cap.projected_unoccluded(n).expect("whole cap above");
                clip_half_plane(&sec, n, &mut poly);
                let contour = n.dot(disk_flux(&poly, &cap));
                // The contour's x and y parts (rim arcs of size sin cos each) cancel, so its
                // rounding follows them times |n_xy|, not the result (at a grazing horizon
                // under a narrow cap the result is far smaller).
                let scale = closed + cap.sin_half * cap.cos_half * s;
                assert!(
                    (closed - contour).abs() <= 1e-12 * scale,
                    "alpha {alpha} n.w {nw}: {closed} vs {contour}"
                );
            }
            // Just below: the horizon cuts the cap; the form would count the part below it
            // negatively, so the contour sum (the part above only) exceeds it.
            let nw = cap.sin_half * 0.9;
            let s = (1.0 - nw * nw).sqrt();
            let n = DVec3::new(s, 0.0, nw);
            assert!(cap.projected_unoccluded(n).is_none());
            clip_half_plane(&sec, n, &mut poly);
            assert!(n.dot(disk_flux(&poly, &cap)) > PI * cap.sin_half * cap.sin_half * nw);
        }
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
