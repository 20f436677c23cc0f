//! Whole-render tests of the cone renderer (disk filter) and of the round lights (sphere,
//! distant) against independent references: polar quadrature of the disk filter, closed forms
//! of circle-segment areas and moments, dense Monte Carlo, and point rays.

use beams::cone::Ellipse;
use beams::poly::point_in_polygon;
use glam::{DVec2, DVec3};
use std::f64::consts::TAU;
use svazek::conetrace::{ConeParams, render_with};
use svazek::raytrace::{self, test_scenes::cornell_like};
use svazek::roundlight::{RoundLight, ShadowScratch, sampled_projected, shadow_cone_projected};
use svazek::sampling::Rng;
use svazek::scene::{Camera, Light, Material, Scene};
use svazek::shading::{Filter, Method, RayCounts, RenderContext, RenderOptions, Shading, Shadows};

fn no_progress(_: u64) {}

fn mat(s: &mut Scene, albedo: f64) -> u32 {
    s.add_material(Material {
        name: "m".into(),
        albedo: DVec3::splat(albedo),
        emission: DVec3::ZERO,
    })
}

/// Screen-parallel squares (centre x, y, half side, depth z, albedo) seen from the origin.
fn parallel_scene(w: u32, h: u32, squares: &[(f64, f64, f64, f64, f64)]) -> Scene {
    let cam = Camera {
        eye: DVec3::ZERO,
        target: DVec3::Z,
        up: DVec3::Y,
        fov_y_deg: 40.0,
    };
    let mut s = Scene::new(cam, w, h);
    for &(cx, cy, hs, z, a) in squares {
        let m = mat(&mut s, a);
        let q = [
            DVec3::new(cx - hs, cy - hs, z),
            DVec3::new(cx + hs, cy - hs, z),
            DVec3::new(cx + hs, cy + hs, z),
            DVec3::new(cx - hs, cy + hs, z),
        ];
        s.add_polygon(&q, m).unwrap();
    }
    s
}

fn flat_opts() -> RenderOptions {
    RenderOptions {
        method: Method::Cone,
        shading: Shading::Flat,
        ..RenderOptions::default()
    }
}

/// Flat-shaded reference of the footprint `ell` by polar midpoint quadrature of the unit disk
/// mapped onto the ellipse (equal-area map up to the constant a b): front-most square
/// containing each point (squares sorted by depth), background 0.
fn polar_reference(ctx: &RenderContext, ell: &Ellipse, nr: usize, na: usize) -> f64 {
    let s = &*ctx.scene;
    // Projected outlines with depth and albedo, nearest first.
    let mut outl: Vec<(f64, Vec<DVec2>, f64)> = (0..s.polygons.len() as u32)
        .map(|p| {
            let pts: Vec<DVec3> = s.polygon_positions(p).collect();
            let film = pts.iter().map(|&x| ctx.frame.project(x).unwrap()).collect();
            let albedo = s.materials[s.polygons[p as usize].material as usize]
                .albedo
                .x;
            (pts[0].z, film, albedo)
        })
        .collect();
    outl.sort_by(|a, b| a.0.total_cmp(&b.0));
    polar_mean(ell, nr, na, |x| {
        outl.iter()
            .find(|o| point_in_polygon(x, &o.1))
            .map_or(0.0, |o| o.2)
    })
}

/// The mean of `f` over the footprint `ell`: polar midpoint quadrature (`nr` radii x `na`
/// angles) of the unit disk mapped onto the ellipse (area-preserving up to the constant a b),
/// each point weighted by its radius.
fn polar_mean(ell: &Ellipse, nr: usize, na: usize, mut f: impl FnMut(DVec2) -> f64) -> f64 {
    let m = ell.from_unit_disk();
    let (mut sum, mut wsum) = (0.0, 0.0);
    for i in 0..nr {
        let rho = (i as f64 + 0.5) / nr as f64;
        for k in 0..na {
            let th = TAU * (k as f64 + 0.5) / na as f64;
            let x = m.transform_point2(DVec2::new(th.cos(), th.sin()) * rho);
            sum += rho * f(x);
            wsum += rho;
        }
    }
    sum / wsum
}

/// Flat-shaded disk-filter reference with the visible polygon found per quadrature point by
/// brute force: the ray through the film point against every polygon's plane, inside its
/// projected outline; the nearest wins, and of two at the same depth (coplanar, 1e-12
/// relative) the lower polygon index, as in the partition.
fn polar_reference_by_planes(ctx: &RenderContext, ell: &Ellipse, nr: usize, na: usize) -> f64 {
    let s = &*ctx.scene;
    let polys: Vec<(DVec3, DVec3, Vec<DVec2>, f64)> = (0..s.polygons.len() as u32)
        .map(|p| {
            let pts: Vec<DVec3> = s.polygon_positions(p).collect();
            let film = pts.iter().map(|&x| ctx.frame.project(x).unwrap()).collect();
            let poly = &s.polygons[p as usize];
            (
                pts[0],
                poly.normal,
                film,
                s.materials[poly.material as usize].albedo.x,
            )
        })
        .collect();
    polar_mean(ell, nr, na, |x| {
        let ray = ctx.frame.primary_ray(x.x, x.y);
        let mut best: Option<(f64, f64)> = None;
        for (p0, n, film, albedo) in &polys {
            let t = (*p0 - ray.origin).dot(*n) / ray.dir.dot(*n);
            if t.is_nan() || t <= 0.0 || !point_in_polygon(x, film) {
                continue;
            }
            if best.is_none_or(|(bt, _)| t < bt * (1.0 - 1e-12)) {
                best = Some((t, *albedo));
            }
        }
        best.map_or(0.0, |b| b.1)
    })
}

/// The disk filter where visibility is hardest: two squares crossing each other (their
/// intersection line across several pixels), two coplanar overlapping squares of different
/// albedo (the lower index must win), and a square whose edge runs through a column of
/// pixel centres and another tangent to their disks.
#[test]
fn disk_filter_flat_interpenetration_coplanar_and_centre_edges() {
    let cam = Camera {
        eye: DVec3::ZERO,
        target: DVec3::Z,
        up: DVec3::Y,
        fov_y_deg: 40.0,
    };
    let (w, h) = (12, 12);
    let mut s = Scene::new(cam, w, h);
    let frame = svazek::camera::CameraFrame::new(&cam, w, h).unwrap();
    let p = DVec3::new;
    let mut quad = |q: [DVec3; 4], a: f64| {
        let m = mat(&mut s, a);
        s.add_polygon(&q, m).unwrap();
    };
    // Crossing squares, tilted about the y axis in opposite senses: x from -0.5 to 0.1, y
    // from y0 to y1, depth zl on the left and zr on the right.
    let tilted = |y0: f64, y1: f64, zl: f64, zr: f64| {
        [
            p(-0.5, y0, zl),
            p(0.1, y0, zr),
            p(0.1, y1, zr),
            p(-0.5, y1, zl),
        ]
    };
    quad(tilted(-0.4, 0.1, 2.6, 2.0), 0.8);
    quad(tilted(-0.3, 0.2, 2.0, 2.6), 0.4);
    // Coplanar overlap at depth 3: index 2 (albedo 0.7) over index 3 (albedo 0.2).
    let rect = |x0: f64, y0: f64, x1: f64, y1: f64| {
        [
            p(x0, y0, 3.0),
            p(x1, y0, 3.0),
            p(x1, y1, 3.0),
            p(x0, y1, 3.0),
        ]
    };
    quad(rect(0.05, 0.0, 0.6, 0.6), 0.7);
    quad(rect(0.3, 0.25, 0.9, 0.9), 0.2);
    // Edges through the pixel centres of column 3 (x = 3.5) and tangent to the disks of
    // column 8 (x = 8.5 - 0.5), at depth 4.
    let at = |x: f64, y: f64| frame.eye + (frame.film_point(x, y) - frame.eye) * 4.0;
    quad(
        [at(3.5, 7.2), at(8.0, 7.2), at(8.0, 11.5), at(3.5, 11.5)],
        0.5,
    );
    let ctx = RenderContext::new(&s, flat_opts()).unwrap();
    let params = ConeParams::default();
    let out = render_with(&ctx, &params, &no_progress);
    assert_eq!(out.stats.fallbacks, 0, "{:?}", out.stats);
    let mut worst: (f64, u32, u32) = (0.0, 0, 0);
    for j in 0..h {
        for i in 0..w {
            let want = polar_reference_by_planes(&ctx, &params.ellipse(i, j), 120, 480);
            let got = f64::from(out.image.rgb[(j * w + i) as usize][0]);
            if (got - want).abs() > worst.0 {
                worst = ((got - want).abs(), i, j);
            }
        }
    }
    // As in `disk_filter_flat_matches_polar_quadrature`: the quadrature's own error is about
    // a cell row per crossing edge.
    assert!(
        worst.0 < 1e-3,
        "worst {} at pixel ({}, {})",
        worst.0,
        worst.1,
        worst.2
    );
}

const SQUARES: [(f64, f64, f64, f64, f64); 3] = [
    (0.0, 0.0, 0.5, 3.0, 0.3),
    (0.3, 0.2, 0.35, 2.0, 0.9),
    (-0.25, 0.15, 0.2, 1.5, 0.6),
];

#[test]
fn disk_filter_flat_matches_polar_quadrature() {
    let s = parallel_scene(12, 12, &SQUARES);
    let ctx = RenderContext::new(&s, flat_opts()).unwrap();
    for params in [
        ConeParams::default(),
        ConeParams {
            radius: 0.9,
            ..ConeParams::default()
        },
    ] {
        let out = render_with(&ctx, &params, &no_progress);
        assert_eq!(out.stats.fallbacks, 0);
        let mut worst: f64 = 0.0;
        for j in 0..12 {
            for i in 0..12 {
                let want = polar_reference(&ctx, &params.ellipse(i, j), 120, 480);
                let got = f64::from(out.image.rgb[(j * 12 + i) as usize][0]);
                worst = worst.max((got - want).abs());
            }
        }
        // Polar midpoint quadrature (120 x 480 cells) of a discontinuous integrand: about
        // one cell row per crossing edge, measured 2e-4 here; 1e-3 catches a 0.2 % weight
        // error on the brightest square (albedo 0.9) and any misplaced edge.
        eprintln!("radius {}: worst {worst}", params.radius);
        assert!(worst < 1e-3, "radius {}: worst {worst}", params.radius);
    }
    // The filter matters: the box-filtered beam image differs by far more at the edges.
    let beam = svazek::beamtrace::render(&ctx, &no_progress);
    let cone = render_with(&ctx, &ConeParams::default(), &no_progress);
    let diff = beam
        .image
        .rgb
        .iter()
        .zip(&cone.image.rgb)
        .map(|(a, b)| (a[0] - b[0]).abs())
        .fold(0.0f32, f32::max);
    eprintln!("box vs disk max diff {diff}");
    assert!(diff > 0.02, "box and disk agree too well: {diff}");
}

#[test]
fn eccentric_ellipse_matches_polar_quadrature() {
    let s = parallel_scene(10, 10, &SQUARES);
    let ctx = RenderContext::new(&s, flat_opts()).unwrap();
    for (aspect, angle) in [(0.01, 0.3), (4.0, -1.1)] {
        let params = ConeParams {
            radius: 0.4,
            aspect,
            angle,
            ..ConeParams::default()
        };
        let out = render_with(&ctx, &params, &no_progress);
        for j in 0..10 {
            for i in 0..10 {
                let want = polar_reference(&ctx, &params.ellipse(i, j), 120, 480);
                let got = f64::from(out.image.rgb[(j * 10 + i) as usize][0]);
                assert!(got.is_finite());
                assert!(
                    (got - want).abs() < 4e-3,
                    "aspect {aspect} pixel ({i}, {j}): {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn point_rays_with_disk_filter_converge_to_cones() {
    let s = parallel_scene(12, 12, &SQUARES);
    let ctx = RenderContext::new(&s, flat_opts()).unwrap();
    let cone = render_with(&ctx, &ConeParams::default(), &no_progress);
    let err = |spp: u32| {
        let opts = RenderOptions {
            method: Method::Ray,
            spp,
            filter: Filter::Disk { radius: 0.5 },
            ..flat_opts()
        };
        let ctx = RenderContext::new(&s, opts).unwrap();
        let ray = raytrace::render(&ctx, &no_progress);
        let se: f64 = ray
            .rgb
            .iter()
            .zip(&cone.image.rgb)
            .map(|(a, b)| f64::from(a[0] - b[0]).powi(2))
            .sum();
        (se / ray.rgb.len() as f64).sqrt()
    };
    let (e16, e1024) = (err(16), err(1024));
    eprintln!("disk rays rmse {e16} (16 spp) {e1024} (1024 spp)");
    // Stratified disk sampling of edges: error ~ N^-3/4; 64x the samples, about 22x less
    // error (measured 26x).
    assert!(e1024 < 2e-3, "rmse at 1024 spp {e1024}");
    assert!(e1024 < e16 / 10.0, "{e16} -> {e1024}");
}

#[test]
fn tiny_cones_agree_with_centre_rays_and_edge_on_polygons_are_harmless() {
    // One extra polygon whose plane contains the eye (seen edge-on).
    let mut s = parallel_scene(12, 12, &SQUARES);
    let m = mat(&mut s, 0.5);
    s.add_polygon(
        &[
            DVec3::new(-1.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 4.0),
            DVec3::new(-1.0, 0.0, 4.0),
        ],
        m,
    )
    .unwrap();
    let ctx = RenderContext::new(&s, flat_opts()).unwrap();
    let params = ConeParams {
        radius: 1e-6,
        ..ConeParams::default()
    };
    let cone = render_with(&ctx, &params, &no_progress);
    let ray_opts = RenderOptions {
        method: Method::Ray,
        spp: 1,
        filter: Filter::Disk { radius: 1e-6 },
        ..flat_opts()
    };
    let rctx = RenderContext::new(&s, ray_opts).unwrap();
    let ray = raytrace::render(&rctx, &no_progress);
    let mut differ = 0;
    for (a, b) in cone.image.rgb.iter().zip(&ray.rgb) {
        assert!(a.iter().all(|v| v.is_finite()));
        if (a[0] - b[0]).abs() > 1e-5 {
            differ += 1;
        }
    }
    // Pixel centres lie on no edge here (edges at non-centre film positions), so all agree.
    assert_eq!(differ, 0, "{differ} pixels differ");
    // Full shading with a sphere light, cones and rays also stay finite.
    let mut s2 = s.clone();
    s2.add_sphere_light(DVec3::new(0.0, 1.0, 0.5), 0.2, DVec3::splat(3.0));
    let opts = RenderOptions {
        shading: Shading::Full,
        ..flat_opts()
    };
    let ctx2 = RenderContext::new(&s2, opts).unwrap();
    let out = render_with(&ctx2, &params, &no_progress);
    assert!(out.image.rgb.iter().flatten().all(|v| v.is_finite()));
}

/// A floor y = 0 (normal +y), an occluding slab y = h over x < 0, and a light above.
/// The camera of the shadow scenes below, looking down at the floor from the front.
fn shadow_camera() -> Camera {
    Camera {
        eye: DVec3::new(0.0, 5.0, -10.0),
        target: DVec3::ZERO,
        up: DVec3::Y,
        fov_y_deg: 40.0,
    }
}

fn shadow_scene(h: f64) -> Scene {
    let mut s = Scene::new(shadow_camera(), 8, 8);
    let m = mat(&mut s, 0.5);
    let l = 50.0;
    s.add_polygon(
        &[
            DVec3::new(-l, 0.0, -l),
            DVec3::new(-l, 0.0, l),
            DVec3::new(l, 0.0, l),
            DVec3::new(l, 0.0, -l),
        ],
        m,
    )
    .unwrap();
    s.add_polygon(
        &[
            DVec3::new(-l, h, -l),
            DVec3::new(-l, h, l),
            DVec3::new(0.0, h, l),
            DVec3::new(0.0, h, -l),
        ],
        m,
    )
    .unwrap();
    s
}

/// Tanh-sinh (double exponential) quadrature of `f` over `[a, b]`: exact to rounding for
/// integrands analytic inside the interval, even with square-root kinks at its ends.
fn tanh_sinh(a: f64, b: f64, f: impl Fn(f64) -> f64) -> f64 {
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    let h = 1.0 / 64.0;
    let mut sum = 0.0;
    for k in -256i32..=256 {
        let t = h * f64::from(k);
        let u = std::f64::consts::FRAC_PI_2 * t.sinh();
        let w = std::f64::consts::FRAC_PI_2 * t.cosh() / (u.cosh() * u.cosh());
        let x = u.tanh();
        if x.abs() < 1.0 {
            sum += w * f(mid + half * x);
        }
    }
    sum * half * h
}

/// The projected solid angle (normal `n`) of the part of the cap on the side `m . d >= 0` of
/// a plane through the receiver point (unit normal `m`), the whole cap above the horizon of
/// `n` (or `m = n`: the part above the horizon). Independent of the shadow cone's contour formula: ring by ring at angle `theta` from
/// the axis the plane keeps the arc `|phi - phi_m| <= beta(theta)`, over which the integral of
/// `n . omega d phi` is `2 beta n_w cos theta + 2 sin theta sin beta (n_xy . m_xy / |m_xy|)`;
/// then tanh-sinh over `theta` in `[0, alpha]`, split where the plane touches a ring.
fn cap_beyond_plane(cap: &svazek::roundlight::Cap, n: DVec3, m: DVec3) -> f64 {
    let (e1, e2) = cap.axis.any_orthonormal_pair();
    let (nw, mw) = (n.dot(cap.axis), m.dot(cap.axis));
    assert!(
        nw >= cap.sin_half || m == n,
        "the kept part must lie above the horizon"
    );
    let mxy = DVec2::new(m.dot(e1), m.dot(e2));
    let nxy = DVec2::new(n.dot(e1), n.dot(e2));
    let ml = mxy.length();
    let cross = nxy.dot(mxy) / ml;
    let ring = |th: f64| {
        let (st, ct) = th.sin_cos();
        let c = -mw * ct / (st * ml);
        let beta = c.clamp(-1.0, 1.0).acos();
        (2.0 * beta * nw * ct + 2.0 * st * beta.sin() * cross) * st
    };
    let alpha = cap.sin_half.atan2(cap.cos_half);
    let touch = (mw.abs() / ml).atan();
    if touch > 0.0 && touch < alpha {
        tanh_sinh(0.0, touch, ring) + tanh_sinh(touch, alpha, ring)
    } else {
        tanh_sinh(0.0, alpha, ring)
    }
}

#[test]
fn sphere_light_behind_half_plane_closed_form_and_monte_carlo() {
    let h = 1.0;
    let s = {
        let mut s = shadow_scene(h);
        s.add_sphere_light(DVec3::new(0.0, 6.0, 0.0), 0.6, DVec3::ONE);
        s
    };
    let opts = RenderOptions {
        light_samples: 1 << 16,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    let Light::Sphere {
        center,
        radius,
        radiance,
    } = s.lights[0]
    else {
        unreachable!()
    };
    let light = RoundLight::sphere(center, radius, radiance).unwrap();
    let mut scratch = ShadowScratch::default();
    let n = DVec3::Y;
    let mut partial = 0;
    for k in 0..=20 {
        let x = -0.3 + 0.03 * f64::from(k);
        let p = DVec3::new(x, 1e-7, 0.1);
        let cap = light.cap(p).unwrap();
        let exact = shadow_cone_projected(&ctx, &cap, p, n, Some(0), &mut scratch).unwrap();
        // Closed form: the occluder's edge line (x = 0, y = h) and p span a plane; in the
        // cap's gnomonic frame it is the chord at distance tan(delta) from the centre.
        let m = (DVec3::new(0.0, h, 0.0) - p).cross(DVec3::Z).normalize(); // toward +x side
        let m = if m.x < 0.0 { -m } else { m };
        let closed = cap_beyond_plane(&cap, n, m);
        assert!(
            (exact - closed).abs() < 1e-9 * cap.solid_angle(),
            "x {x}: {exact} vs {closed}"
        );
        // Dense Monte Carlo (stratified, 65536 samples): each sample lies in [0, Omega], so
        // the estimator's standard deviation is below Omega / (2 sqrt N) (Popoviciu;
        // stratification only lowers it): four of them.
        let mut rng = Rng::new(7, k as u64);
        let (mut sq, mut cnt) = (Vec::new(), RayCounts::default());
        let mc = sampled_projected(&ctx, &cap, p, n, &mut rng, &mut sq, &mut cnt);
        let full = cap.projected_unoccluded(n).unwrap();
        let bound = 4.0 * cap.solid_angle() / (2.0 * f64::from(1u32 << 16).sqrt());
        assert!((exact - mc).abs() < bound, "x {x}: exact {exact} mc {mc}");
        if exact > 0.05 * full && exact < 0.95 * full {
            partial += 1;
        }
    }
    assert!(partial >= 5, "the sweep should cross the penumbra");
}

/// A sphere light over a floor with two occluders that cut through each other (tilted
/// quads crossing along a line above the floor), and, for the fallback, a grid of 100 small
/// quads under the light: exact shadow cones against dense stratified Monte Carlo, and the
/// cone refused (the caller samples) when more than `MAX_SHADOW_FACETS` facets meet it.
#[test]
fn sphere_light_interpenetrating_occluders_and_the_facet_fallback() {
    let mut s = Scene::new(shadow_camera(), 8, 8);
    let m = mat(&mut s, 0.5);
    let p = DVec3::new;
    let quads = [
        [
            p(-50.0, 0.0, -50.0),
            p(-50.0, 0.0, 50.0),
            p(50.0, 0.0, 50.0),
            p(50.0, 0.0, -50.0),
        ],
        // Crossing along x = 0.1 at height 1.5 (tilted in opposite senses about the z axis).
        [
            p(-0.4, 1.2, -2.0),
            p(-0.4, 1.2, 2.0),
            p(0.6, 1.8, 2.0),
            p(0.6, 1.8, -2.0),
        ],
        [
            p(-0.4, 1.8, -2.0),
            p(-0.4, 1.8, 2.0),
            p(0.6, 1.2, 2.0),
            p(0.6, 1.2, -2.0),
        ],
    ];
    for q in &quads {
        s.add_polygon(q, m).unwrap();
    }
    s.add_sphere_light(p(0.0, 6.0, 0.0), 0.6, DVec3::ONE);
    let opts = RenderOptions {
        light_samples: 1 << 16,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    let light = RoundLight::sphere(p(0.0, 6.0, 0.0), 0.6, DVec3::ONE).unwrap();
    let mut scratch = ShadowScratch::default();
    let n = DVec3::Y;
    let (mut partial, mut dark) = (0, 0);
    for k in 0..=24 {
        let q = p(-1.5 + 0.125 * f64::from(k), 1e-7, 0.2);
        let cap = light.cap(q).unwrap();
        let exact = shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch).unwrap();
        let mut rng = Rng::new(11, k as u64);
        let (mut sq, mut cnt) = (Vec::new(), RayCounts::default());
        let mc = sampled_projected(&ctx, &cap, q, n, &mut rng, &mut sq, &mut cnt);
        let full = cap.projected_unoccluded(n).unwrap();
        // Four standard deviations, as in
        // `sphere_light_behind_half_plane_closed_form_and_monte_carlo`.
        let bound = 4.0 * cap.solid_angle() / (2.0 * f64::from(1u32 << 16).sqrt());
        assert!(
            (exact - mc).abs() < bound,
            "point {k}: exact {exact} mc {mc}"
        );
        partial += (exact > 0.05 * full && exact < 0.95 * full) as u32;
        dark += (exact == 0.0) as u32;
    }
    assert!(
        partial >= 4 && dark >= 2,
        "penumbra {partial}, umbra {dark}"
    );
    // 100 small quads under the light: more facets than a shadow cone takes.
    let mut s2 = s.clone();
    for i in 0..10 {
        for j in 0..10 {
            let (x, z) = (-0.5 + 0.1 * f64::from(i), -0.5 + 0.1 * f64::from(j));
            let y = 3.0;
            s2.add_polygon(
                &[
                    p(x, y, z),
                    p(x, y, z + 0.05),
                    p(x + 0.05, y, z + 0.05),
                    p(x + 0.05, y, z),
                ],
                m,
            )
            .unwrap();
        }
    }
    let ctx2 = RenderContext::new(&s2, opts).unwrap();
    let q = p(0.0, 1e-7, 0.0);
    let cap = light.cap(q).unwrap();
    assert!(shadow_cone_projected(&ctx2, &cap, q, n, Some(0), &mut scratch).is_none());
}

/// Round lights of nearly a hemisphere (tan(alpha) up to 1100): distant lights of angular
/// diameter 120 to 179.9 degrees, tilted, and a sphere light lying on the floor seen from
/// points close to it (its cap reaching below their horizon). (1) Unoccluded, against the
/// ring quadrature of the part above the horizon (`cap_beyond_plane` with `m = n`), 1e-9 of
/// the solid angle; (2) behind the half-plane occluder, against 2^18 stratified samples within
/// four standard deviations (Popoviciu). The first-order weight `cos^2(alpha)` of earlier
/// versions gave 6.98 for the 179-degree light where sampling gave 0.65 (beam renders).
#[test]
fn wide_round_lights_against_quadrature_and_sampling() {
    let p = DVec3::new;
    let floor_only = {
        let mut s = Scene::new(shadow_camera(), 8, 8);
        let m = mat(&mut s, 0.5);
        s.add_polygon(&flat_quad(-50.0, 50.0, -50.0, 50.0, 0.0), m)
            .unwrap();
        s
    };
    let occluded = shadow_scene(1.0);
    let n = DVec3::Y;
    let k = 1u32 << 18;
    let opts = RenderOptions {
        light_samples: k,
        ..RenderOptions::default()
    };
    let mut lights: Vec<(RoundLight, Vec<DVec3>)> = Vec::new();
    let dir = p(0.3, 1.0, 0.2);
    let along: Vec<DVec3> = (0..=8)
        .map(|i| p(-2.0 + 0.5 * f64::from(i), 1e-7, 0.1))
        .collect();
    for deg in [120.0f64, 170.0, 179.0, 179.9] {
        lights.push((
            RoundLight::distant(dir, deg.to_radians(), DVec3::ONE).unwrap(),
            along.clone(),
        ));
    }
    // The sphere on the floor, centre (1.5, 0, 0.5), radius 0.3: points 0.3003 .. 2.5 away.
    let centre = p(1.5, 0.0, 0.5);
    let near: Vec<DVec3> = [0.3003, 0.31, 0.35, 0.5, 1.0, 2.5]
        .into_iter()
        .map(|d| centre + p(-0.6, 0.0, -0.8) * d + p(0.0, 1e-7, 0.0))
        .collect();
    lights.push((RoundLight::sphere(centre, 0.3, DVec3::ONE).unwrap(), near));
    let (mut worst_q, mut worst_mc, mut partial, mut max_tan) = (0.0f64, 0.0f64, 0, 0.0f64);
    let mut scratch = ShadowScratch::default();
    for (li, (light, points)) in lights.iter().enumerate() {
        for (pi, &q) in points.iter().enumerate() {
            let cap = light.cap(q).unwrap();
            max_tan = max_tan.max(cap.tan_half);
            // (1) Unoccluded.
            let ctx = RenderContext::new(&floor_only, opts).unwrap();
            let got = shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch)
                .unwrap_or_else(|| panic!("light {li}, point {pi}: refused"));
            let want = cap_beyond_plane(&cap, n, n);
            worst_q = worst_q.max((got - want).abs() / cap.solid_angle());
            assert!(
                (got - want).abs() <= 1e-9 * cap.solid_angle(),
                "light {li}, point {pi} (tan alpha {}): {got} vs quadrature {want}",
                cap.tan_half
            );
            // (2) Behind the occluder.
            let ctx = RenderContext::new(&occluded, opts).unwrap();
            let got = shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch)
                .unwrap_or_else(|| panic!("light {li}, point {pi}: refused"));
            let mut rng = Rng::new(29, (li * 100 + pi) as u64);
            let (mut sq, mut cnt) = (Vec::new(), RayCounts::default());
            let mc = sampled_projected(&ctx, &cap, q, n, &mut rng, &mut sq, &mut cnt);
            let sd = cap.solid_angle() / (2.0 * f64::from(k).sqrt());
            worst_mc = worst_mc.max((got - mc).abs() / sd);
            assert!(
                (got - mc).abs() < 4.0 * sd,
                "light {li}, point {pi} (tan alpha {}): exact {got} vs sampled {mc} (sd {sd})",
                cap.tan_half
            );
            partial += u32::from(got > 0.05 * want && got < 0.95 * want);
        }
    }
    eprintln!(
        "wide caps (tan alpha up to {max_tan:.0}): worst {worst_q:e} of the solid angle against quadrature, {worst_mc:.2} sd against sampling, {partial} points partly shadowed"
    );
    assert!(
        max_tan > 1000.0 && partial >= 10,
        "max tan {max_tan}, partial {partial}"
    );
    // Wider than tan(alpha) = ROUND_LIGHT_MAX_TAN: refused, and the renderers sample it.
    let ctx = RenderContext::new(&occluded, opts).unwrap();
    let q = p(0.5, 1e-7, 0.1);
    for t in [1.01, 1e3, 1e8] {
        let t = t * svazek::tol::ROUND_LIGHT_MAX_TAN;
        let light = RoundLight::distant(dir, 2.0 * t.atan(), DVec3::ONE).unwrap();
        let cap = light.cap(q).unwrap();
        assert!(shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch).is_none());
    }
    let r = 0.3;
    let sphere = RoundLight::sphere(centre, r, DVec3::ONE).unwrap();
    let q = centre + p(-0.6, 0.0, -0.8) * (r * (1.0 + 4e-9)) + p(0.0, 1e-7, 0.0);
    let cap = sphere.cap(q).unwrap();
    assert!(cap.tan_half > svazek::tol::ROUND_LIGHT_MAX_TAN);
    assert!(shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch).is_none());
}

/// The beam renderer counts its round lights' shadow cones and sampled fallbacks (the
/// summary line prints them): a 5-degree sun is exact everywhere, a sun wider than
/// `tan(alpha)` = `ROUND_LIGHT_MAX_TAN` is sampled everywhere, and the image stays finite.
#[test]
fn beam_renders_count_round_light_cones_and_fallbacks() {
    let mut s = svazek::load::load_scene(&scenes_dir().join("square-sun.toml")).unwrap();
    s.width = 8;
    s.height = 8;
    let opts = RenderOptions {
        method: svazek::shading::Method::Beam,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    let st = svazek::beamtrace::render(&ctx, &no_progress).stats;
    assert!(st.round_cones > 0 && st.round_fallbacks == 0, "{st:?}");
    let t = 2.0 * svazek::tol::ROUND_LIGHT_MAX_TAN;
    s.lights.clear();
    s.add_distant_light(DVec3::new(0.3, 1.0, 0.2), 2.0 * t.atan(), DVec3::ONE);
    let ctx = RenderContext::new(&s, opts).unwrap();
    let out = svazek::beamtrace::render(&ctx, &no_progress);
    let st = out.stats;
    assert!(st.round_cones == 0 && st.round_fallbacks > 0, "{st:?}");
    // One sample in a cap of solid angle up to 2 pi: at most twice the albedo.
    assert!(
        out.image
            .rgb
            .iter()
            .flatten()
            .all(|v| v.is_finite() && *v <= 2.0)
    );
}

/// Where a round light's exact shadow cone is refused (a sun wider than `ROUND_LIGHT_MAX_TAN`)
/// or does not apply (a sphere light that a wall passes through), the beam and cone renderers
/// sample it with at least `EXACT_FALLBACK_MIN_LIGHT_SAMPLES` (16) samples: the image has the
/// same bits with `light_samples` 1, 4 and 16 and other bits with 17, while the point-ray reference
/// (no shadow cones) still takes the samples asked for (1 and 16 differ). Before, such points
/// took the one sample of the default.
#[test]
fn round_light_fallbacks_take_at_least_the_floor_of_light_samples() {
    use svazek::shading::{EXACT_FALLBACK_MIN_LIGHT_SAMPLES as FLOOR, Method};
    let mut sun = svazek::load::load_scene(&scenes_dir().join("square-sun.toml")).unwrap();
    sun.width = 8;
    sun.height = 8;
    sun.lights.clear();
    let t = 2.0 * svazek::tol::ROUND_LIGHT_MAX_TAN;
    sun.add_distant_light(DVec3::new(0.3, 1.0, 0.2), 2.0 * t.atan(), DVec3::ONE);
    let mut pierced = shadow_scene(1.0);
    pierced.width = 8;
    pierced.height = 8;
    let m = mat(&mut pierced, 0.5);
    let p = DVec3::new;
    pierced
        .add_polygon(
            &[
                p(0.6, 0.0, -2.0),
                p(0.6, 0.0, 2.0),
                p(0.6, 1.0, 2.0),
                p(0.6, 1.0, -2.0),
            ],
            m,
        )
        .unwrap();
    pierced.add_sphere_light(p(0.6, 0.5, 0.0), 0.15, DVec3::ONE);
    for (name, s) in [("wide sun", &sun), ("pierced sphere", &pierced)] {
        let image = |method: Method, light_samples: u32| {
            let opts = RenderOptions {
                method,
                light_samples,
                spp: 2,
                ..RenderOptions::default()
            };
            let ctx = RenderContext::new(s, opts).unwrap();
            let (rgb, fallbacks) = match method {
                Method::Beam => {
                    let out = svazek::beamtrace::render(&ctx, &no_progress);
                    (out.image.rgb, out.stats.round_fallbacks)
                }
                Method::Cone => {
                    let out = svazek::conetrace::render(&ctx, &no_progress);
                    (out.image.rgb, out.stats.shadow_fallbacks)
                }
                Method::Ray => (svazek::raytrace::render(&ctx, &no_progress).rgb, 0),
            };
            assert!(rgb.iter().flatten().all(|v| v.is_finite()), "{name}");
            let bits: Vec<u32> = rgb.iter().flatten().map(|v| v.to_bits()).collect();
            (bits, fallbacks)
        };
        for method in [Method::Beam, Method::Cone] {
            let (one, fallbacks) = image(method, 1);
            assert!(fallbacks > 0, "{name}, {method:?}");
            for ls in [4, FLOOR] {
                assert!(
                    one == image(method, ls).0,
                    "{name}, {method:?}: 1 and {ls} differ"
                );
            }
            assert!(one != image(method, FLOOR + 1).0, "{name}, {method:?}");
        }
        assert!(
            image(Method::Ray, 1).0 != image(Method::Ray, FLOOR).0,
            "{name}"
        );
    }
}

/// A sphere light that geometry passes through is sampled (its shadow cones would count
/// occluders inside the sphere: an independent review found 36 % off next to a wall through
/// the light), counted as round-light fallbacks; one clear of geometry keeps its cones.
/// `geometry_enters_ball` against a brute-force minimum distance over a barycentric grid of
/// each triangle, on random triangles and balls.
#[test]
fn a_sphere_light_that_geometry_enters_is_sampled() {
    use svazek::roundlight::geometry_enters_ball;
    let mut rng = Rng::new(41, 0);
    let mut rnd = || rng.next_f64();
    let (mut inside, mut outside) = (0, 0);
    for case in 0..400 {
        let mut s = Scene::new(shadow_camera(), 8, 8);
        let m = mat(&mut s, 0.5);
        let mut v = || DVec3::new(rnd() * 2.0 - 1.0, rnd() * 2.0 - 1.0, rnd() * 2.0 - 1.0);
        let tri = [v(), v(), v()];
        let centre = v();
        if s.add_polygon(&tri, m).is_none() {
            continue;
        }
        // Brute force: the nearest of 200 x 200 barycentric grid points.
        let n = 200;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=n - i {
                let (a, b) = (f64::from(i) / f64::from(n), f64::from(j) / f64::from(n));
                let x = tri[0] + (tri[1] - tri[0]) * a + (tri[2] - tri[0]) * b;
                best = best.min((x - centre).length());
            }
        }
        // Radii clearly below and above the distance (the grid is within 0.02 of it).
        for (r, want) in [(best * 0.9 - 0.02, false), (best + 0.03, true)] {
            if r > 0.0 {
                assert_eq!(
                    geometry_enters_ball(&s, centre, r),
                    want,
                    "case {case}: radius {r}, distance about {best}"
                );
                if want {
                    inside += 1;
                } else {
                    outside += 1;
                }
            }
        }
    }
    assert!(inside > 300 && outside > 100, "{inside} / {outside}");
    // Renders: a wall at x = 0.6 through the light, and the light moved clear of it.
    let wall = |s: &mut Scene| {
        let m = mat(s, 0.5);
        let p = DVec3::new;
        s.add_polygon(
            &[
                p(0.6, 0.0, -2.0),
                p(0.6, 0.0, 2.0),
                p(0.6, 1.0, 2.0),
                p(0.6, 1.0, -2.0),
            ],
            m,
        )
        .unwrap();
    };
    let opts = RenderOptions {
        method: svazek::shading::Method::Beam,
        ..RenderOptions::default()
    };
    for (centre, pierced) in [
        (DVec3::new(0.6, 0.5, 0.0), true),
        (DVec3::new(1.2, 0.5, 0.0), false),
    ] {
        let mut s = shadow_scene(1.0);
        wall(&mut s);
        s.add_sphere_light(centre, 0.15, DVec3::ONE);
        let ctx = RenderContext::new(&s, opts).unwrap();
        let st = svazek::beamtrace::render(&ctx, &no_progress).stats;
        if pierced {
            assert!(st.round_cones == 0 && st.round_fallbacks > 0, "{st:?}");
        } else {
            assert!(st.round_cones > 0 && st.round_fallbacks == 0, "{st:?}");
        }
    }
}

/// Shadow cones drop a closed mesh's facets that face away from the point (as the area
/// lights' exact shadows do): the shipped icosphere under a 60-degree distant light, from
/// points of the floor around it. With the culling the cone must give what it gives without
/// (`Solids::none()`, where it does not refuse), within 1e-12 of the cap's solid angle, agree
/// with 2^14 samples within four standard deviations, and refuse (more than
/// `MAX_SHADOW_FACETS` facets) at far fewer points: the sphere's front half fits the budget.
#[test]
fn shadow_cones_drop_the_far_facets_of_closed_meshes() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/icosphere.toml");
    let mut s = svazek::load::load_scene(&path).unwrap();
    s.lights.clear();
    let dir = DVec3::new(0.3, 1.0, 0.2);
    s.add_distant_light(dir, 60f64.to_radians(), DVec3::ONE);
    let k = 1u32 << 14;
    let opts = RenderOptions {
        method: svazek::shading::Method::Cone,
        light_samples: k,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    let mut bare = RenderContext::new(&s, opts).unwrap();
    bare.solids = svazek::shadow::Solids::none();
    let light = RoundLight::distant(dir, 60f64.to_radians(), DVec3::ONE).unwrap();
    // The floor's polygon: the triangles in the plane y = 0 (the scene also holds the sphere
    // and the quad of its area light, which stays as geometry).
    let floor = (0..s.triangles.len() as u32)
        .find(|&t| s.triangle_positions(t).iter().all(|v| v.y == 0.0))
        .map(|t| s.tri_polygon[t as usize])
        .unwrap();
    let mut scratch = ShadowScratch::default();
    let (mut both, mut only_culled, mut only_bare, mut worst) = (0, 0, 0, 0.0f64);
    for i in 0..15 {
        for j in 0..15 {
            let q = DVec3::new(-1.4 + 0.2 * f64::from(i), 1e-7, -1.4 + 0.2 * f64::from(j));
            let cap = light.cap(q).unwrap();
            let a = shadow_cone_projected(&ctx, &cap, q, DVec3::Y, Some(floor), &mut scratch);
            let b = shadow_cone_projected(&bare, &cap, q, DVec3::Y, Some(floor), &mut scratch);
            match (a, b) {
                (Some(a), Some(b)) => {
                    both += 1;
                    worst = worst.max((a - b).abs() / cap.solid_angle());
                    assert!(
                        (a - b).abs() <= 1e-12 * cap.solid_angle(),
                        "point {q}: {a} culled, {b} not"
                    );
                }
                (Some(_), None) => only_culled += 1,
                (None, Some(_)) => only_bare += 1,
                (None, None) => {}
            }
            if let Some(a) = a {
                let mut rng = Rng::new(31, (i * 15 + j) as u64);
                let (mut sq, mut cnt) = (Vec::new(), RayCounts::default());
                let mc = sampled_projected(&ctx, &cap, q, DVec3::Y, &mut rng, &mut sq, &mut cnt);
                let sd = cap.solid_angle() / (2.0 * f64::from(k).sqrt());
                assert!(
                    (a - mc).abs() < 4.0 * sd,
                    "point {q}: exact {a}, sampled {mc}, without culling {b:?}, unoccluded {:?}",
                    cap.projected_unoccluded(DVec3::Y)
                );
            }
        }
    }
    eprintln!(
        "closed-mesh culling: {both} points both ways (worst {worst:e} of the cap), {only_culled} only with it, {only_bare} only without"
    );
    assert!(
        only_bare == 0 && only_culled >= 20 && both >= 20,
        "{both} {only_culled} {only_bare}"
    );
}

#[test]
fn distant_light_penumbra_width() {
    let h = 2.0;
    let deg = 4.0_f64;
    let mut s = shadow_scene(h);
    s.add_distant_light(DVec3::Y, deg.to_radians(), DVec3::ONE);
    let ctx = RenderContext::new(&s, RenderOptions::default()).unwrap();
    let light = RoundLight::distant(DVec3::Y, deg.to_radians(), DVec3::ONE).unwrap();
    let mut scratch = ShadowScratch::default();
    let e = |x: f64, scratch: &mut ShadowScratch| {
        let p = DVec3::new(x, 1e-7, 0.0);
        let cap = light.cap(p).unwrap();
        let v = shadow_cone_projected(&ctx, &cap, p, DVec3::Y, Some(0), scratch).unwrap();
        v / cap.projected_unoccluded(DVec3::Y).unwrap()
    };
    // Sun overhead, edge at height h: the penumbra spans |x| <= h tan(alpha).
    let half = h * (0.5 * deg.to_radians()).tan();
    assert!(e(-1.02 * half, &mut scratch) < 1e-12);
    assert!(e(-0.98 * half, &mut scratch) > 1e-5);
    assert!(e(0.98 * half, &mut scratch) < 1.0 - 1e-5);
    assert!((e(1.02 * half, &mut scratch) - 1.0).abs() < 1e-12);
    assert!((e(0.0, &mut scratch) - 0.5).abs() < 1e-9);
    // Point-ray sampling of the same light agrees at the penumbra's middle.
    let opts = RenderOptions {
        light_samples: 1 << 14,
        ..RenderOptions::default()
    };
    let mctx = RenderContext::new(&s, opts).unwrap();
    let p = DVec3::new(0.3 * half, 1e-7, 0.0);
    let cap = light.cap(p).unwrap();
    let mut rng = Rng::new(3, 3);
    let (mut sq, mut cnt) = (Vec::new(), RayCounts::default());
    let mc = sampled_projected(&mctx, &cap, p, DVec3::Y, &mut rng, &mut sq, &mut cnt)
        / cap.projected_unoccluded(DVec3::Y).unwrap();
    assert!((mc - e(0.3 * half, &mut scratch)).abs() < 5e-3, "mc {mc}");
}

#[test]
fn cornell_sphere_light_cones_match_point_rays_and_threads() {
    let mut s = cornell_like(20, 20);
    // The ceiling light's emission off: a sphere light instead.
    s.lights.clear();
    s.add_sphere_light(DVec3::new(278.0, 450.0, 280.0), 40.0, DVec3::splat(20.0));
    let opts = RenderOptions {
        method: Method::Cone,
        spp: 4,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    let cone = render_with(&ctx, &ConeParams::default(), &no_progress);
    assert!(cone.stats.shadow_cones > 0);
    let one = svazek::conetrace::render_with_threads(&ctx, 1, &no_progress).unwrap();
    assert_eq!(
        one.image.rgb, cone.image.rgb,
        "thread count changed the image"
    );
    let ray_opts = RenderOptions {
        method: Method::Ray,
        spp: 64,
        light_samples: 64,
        filter: Filter::Disk { radius: 0.5 },
        ..RenderOptions::default()
    };
    let rctx = RenderContext::new(&s, ray_opts).unwrap();
    let ray = raytrace::render(&rctx, &no_progress);
    let (mut se, mut sr) = (0.0, 0.0);
    for (a, b) in cone.image.rgb.iter().zip(&ray.rgb) {
        se += f64::from(a[1] - b[1]).powi(2);
        sr += f64::from(b[1]).powi(2);
    }
    let rel = (se / sr).sqrt();
    let ray2 = raytrace::render(
        &RenderContext::new(
            &s,
            RenderOptions {
                seed: 9,
                ..ray_opts
            },
        )
        .unwrap(),
        &no_progress,
    );
    let (mut se2, mut sr2) = (0.0, 0.0);
    for (a, b) in ray2.rgb.iter().zip(&ray.rgb) {
        se2 += f64::from(a[1] - b[1]).powi(2);
        sr2 += f64::from(b[1]).powi(2);
    }
    let noise = (se2 / sr2).sqrt();
    eprintln!("ray vs ray {noise}");
    // Two independent ray images differ by sqrt(2) times the ray noise; an exact cone image
    // differs from one by the noise alone (ratio 0.71); a bias of the cones would raise it.
    assert!(rel < 0.85 * noise, "cone vs ray {rel}, ray vs ray {noise}");
    eprintln!("cornell sphere: relative rms cone vs ray {rel}");
    assert!(rel < 0.05, "relative rms difference {rel}");
    assert!(cone.image.rgb.iter().flatten().all(|v| v.is_finite()));
}

fn scenes_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

#[test]
fn round_light_scene_files_load_and_bad_ones_name_the_line() {
    let s = svazek::load::load_scene(&scenes_dir().join("square-sun.toml")).unwrap();
    match s.lights[..] {
        [
            Light::Distant {
                direction,
                angular_diameter,
                radiance,
            },
        ] => {
            assert_eq!(direction, DVec3::Y);
            assert!((angular_diameter - 5f64.to_radians()).abs() < 1e-15);
            // The scene's comment: unoccluded irradiance 1.0.
            let e = PI_ * (0.5 * angular_diameter).sin().powi(2) * radiance.x;
            assert!((e - 1.0).abs() < 1e-3, "{e}");
        }
        _ => panic!("{:?}", s.lights),
    }
    let s = svazek::load::load_scene(&scenes_dir().join("cornell-sphere.toml")).unwrap();
    assert!(matches!(s.lights[..], [Light::Sphere { radius: 40.0, .. }]));
    let head = "[camera]\neye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n\
                [[mesh]]\npath = \"square-receiver.obj\"\n[[light]]\n";
    let cases = [
        (
            "type = \"sphere\"\ncenter = [0.0, 1.0, 0.0]\nradius = -1.0\nradiance = [1.0, 1.0, 1.0]\n",
            "radius",
            10,
        ),
        (
            "type = \"distant\"\ndirection = [0.0, 0.0, 0.0]\nangular_diameter = 1.0\nradiance = [1.0, 1.0, 1.0]\n",
            "direction",
            9,
        ),
        (
            "type = \"distant\"\ndirection = [0.0, 1.0, 0.0]\nangular_diameter = 200.0\nradiance = [1.0, 1.0, 1.0]\n",
            "angular_diameter",
            10,
        ),
        (
            "type = \"sphere\"\ncenter = [0.0, 1.0, 0.0]\nradius = 1.0\nintensity = [1.0, 1.0, 1.0]\n",
            "intensity",
            11,
        ),
        // A missing key: the error names the table's `[[light]]` line.
        ("type = \"sphere\"\ncenter = [0.0, 1.0, 0.0]\n", "needs", 7),
    ];
    for (body, word, line) in cases {
        let text = format!("{head}{body}");
        let e = svazek::load::load_scene_str(&text, &scenes_dir(), "t.toml")
            .err()
            .unwrap_or_else(|| panic!("accepted: {body}"))
            .to_string();
        assert!(e.contains(word), "{e}");
        assert!(e.contains(&format!(":{line}")), "line {line}: {e}");
    }
}

const PI_: f64 = std::f64::consts::PI;

#[test]
fn cli_cone_render_states_the_filter_in_the_exr_header() {
    let dir = std::env::temp_dir().join(format!("svazek-cones-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("sun.exr");
    let scene = scenes_dir().join("square-sun.toml");
    let args = |m: &str, extra: &[&str]| {
        let mut v = vec![
            "svazek".to_string(),
            "render".into(),
            scene.to_str().unwrap().into(),
            "-o".into(),
            out.to_str().unwrap().into(),
            "--method".into(),
            m.into(),
            "--width".into(),
            "12".into(),
            "--height".into(),
            "12".into(),
            "--spp".into(),
            "2".into(),
        ];
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let filter_attr = |p: &std::path::Path| {
        let meta = exr::meta::MetaData::read_from_file(p, false).unwrap();
        meta.headers[0]
            .own_attributes
            .other
            .get(&exr::meta::attribute::Text::from("filter"))
            .map(|a| format!("{a:?}"))
    };
    assert_eq!(
        svazek::cli::run(args("cone", &["--filter-radius", "0.7"])),
        0
    );
    let a = filter_attr(&out).expect("no filter attribute");
    assert!(a.contains("disk r=0.7"), "{a}");
    let img = svazek::output::Image::read(&out).unwrap();
    assert!(img.rgb.iter().flatten().all(|v| v.is_finite()));
    assert!(
        img.rgb.iter().any(|p| p[1] > 0.1),
        "the sun lights the receiver"
    );
    // The cone EXR's layers; the sun is a round light, not an area light: shadow 0.
    let names: Vec<&str> = img.layers.iter().map(|l| l.0.as_str()).collect();
    for want in ["Z", "shadow", "fallback", "regions"] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    let shadow = &img.layers.iter().find(|l| l.0 == "shadow").unwrap().1;
    assert_eq!(shadow.len(), 144);
    assert!(shadow.iter().all(|&v| v == 0.0));
    assert_eq!(svazek::cli::run(args("ray", &["--filter", "disk"])), 0);
    assert!(filter_attr(&out).unwrap().contains("disk r=0.5"));
    // Refused combinations: a box for cones, a disk for beams, a bad radius.
    for extra in [
        &["--filter", "box"][..],
        &["--filter-radius", "0"][..],
        &["--filter-radius", "NaN"][..],
    ] {
        assert_ne!(svazek::cli::run(args("cone", extra)), 0, "{extra:?}");
    }
    assert_ne!(svazek::cli::run(args("beam", &["--filter", "disk"])), 0);
    std::fs::remove_dir_all(&dir).ok();
}

// ---- the `shadow` layer of cone renders ----
//
// The layer is the disk-filtered unoccluded fraction of the area lights' area (module doc of
// src/conetrace.rs). References: the point rays with the same disk filter (Monte Carlo,
// sampled shadows), and on the square light over the square receiver the closed form of the
// fraction per receiver point integrated over each pixel's disk by polar quadrature.

/// Side of the small shadow-layer renders.
const SHADOW_SIDE: u32 = 24;

/// A scene file resized to `SHADOW_SIDE` squared.
fn small_scene(name: &str) -> Scene {
    let mut s = svazek::load::load_scene(&scenes_dir().join(name)).unwrap();
    s.width = SHADOW_SIDE;
    s.height = SHADOW_SIDE;
    s
}

fn cone_shadow(s: &Scene, opts: RenderOptions) -> svazek::conetrace::ConeRendered {
    let ctx = RenderContext::new(s, opts).unwrap();
    render_with(&ctx, &ConeParams::default(), &no_progress)
}

fn cone_opts(spp: u32, shadows: Shadows) -> RenderOptions {
    RenderOptions {
        method: Method::Cone,
        spp,
        shadows,
        ..RenderOptions::default()
    }
}

/// Mean of the squared differences of two layers.
fn mean_sq(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(&p, &q)| (f64::from(p) - f64::from(q)).powi(2))
        .sum::<f64>()
        / a.len() as f64
}

fn layer_mean(a: &[f32]) -> f64 {
    a.iter().map(|&v| f64::from(v)).sum::<f64>() / a.len() as f64
}

#[test]
fn cone_shadow_layer_matches_disk_filtered_point_rays() {
    let s = small_scene("square-occluder.toml");
    // The cone with exact shadows: deterministic, its only error the film quadrature of a
    // continuous penumbra (16 points per disk) and rounding.
    let cone = cone_shadow(&s, cone_opts(16, Shadows::Exact)).image.shadow;
    // The reference: point rays, the same disk, sampled shadows (independent of the exact
    // occlusion code), two seeds.
    const N: u32 = 256;
    let ray = |seed: u64| {
        let o = RenderOptions {
            method: Method::Ray,
            spp: N,
            light_samples: 16,
            filter: Filter::Disk { radius: 0.5 },
            seed,
            ..RenderOptions::default()
        };
        raytrace::render(&RenderContext::new(&s, o).unwrap(), &no_progress).shadow
    };
    let (r1, r2) = (ray(1), ray(2));
    let p = cone.len() as f64;
    // A real penumbra: many pixels strictly between umbra and full light.
    let pen = cone.iter().filter(|&&v| v > 0.05 && v < 0.95).count();
    assert!(pen > 20, "{pen} penumbra pixels");
    // 1. The image means. A ray pixel is the mean of N stratified samples of a fraction in
    // [0, 1]: its variance is at most that of N independent ones, 1 / (4 N) (Popoviciu), and
    // pixels are independent, so the image mean of r has standard deviation at most
    // 1 / (2 sqrt(N P)) (1.3e-3 here). Four of them bound the difference.
    let sd_mean = 1.0 / (2.0 * (f64::from(N) * p).sqrt());
    let dm = (layer_mean(&cone) - layer_mean(&r1)).abs();
    eprintln!(
        "shadow layer means: cone {} ray {dm} apart (4 sd {})",
        layer_mean(&cone),
        4.0 * sd_mean
    );
    assert!(dm < 4.0 * sd_mean, "means differ by {dm}");
    // 2. Per pixel, self-calibrated by the second seed: E (r1 - r2)^2 = 2 var(r), while an
    // unbiased cone gives E (c - r1)^2 = var(r) (expected ratio 1/2). A bias of the cone as
    // large as the ray noise itself makes the ratio 1 or more.
    let (cr, rr) = (mean_sq(&cone, &r1), mean_sq(&r1, &r2));
    eprintln!(
        "shadow layer: cone vs ray {cr}, ray vs ray {rr}, ratio {}",
        cr / rr
    );
    assert!(rr > 0.0, "the reference has no noise");
    assert!(cr < rr, "cone vs ray {cr} against ray vs ray {rr}");
    // 3. No pixel further than 6 of the per-pixel bound sd 1 / (2 sqrt N) from the reference.
    let worst = cone
        .iter()
        .zip(&r1)
        .map(|(&c, &r)| (f64::from(c) - f64::from(r)).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 6.0 / (2.0 * f64::from(N).sqrt()),
        "worst pixel {worst}"
    );
}

/// The square light (y = 1, |x|, |z| <= 0.5) over the receiver (y = 0, |x|, |z| <= 2) with
/// an optional parallel square occluder of half side `occ` at y = 0.5 (both centred on the y
/// axis): the exact unoccluded fraction seen through film point `f`, by ray-plane
/// intersection. From a receiver point (x, 0, z) the occluder covers, on the light's plane,
/// the square of half side 2 occ centred at (-x, -z): the fraction is 1 minus its overlap
/// with the light (whose area is 1). The occluder's top sees the whole light (1); the light
/// itself and background count 0.
fn square_fraction(ctx: &RenderContext, f: DVec2, occ: Option<f64>) -> f64 {
    let ray = ctx.frame.primary_ray(f.x, f.y);
    let at = |y: f64, half: f64| {
        let t = (y - ray.origin.y) / ray.dir.y;
        let p = ray.origin + ray.dir * t;
        (t > 0.0 && p.x.abs() <= half && p.z.abs() <= half).then_some((t, p))
    };
    let mut hits = [
        at(1.0, 0.5).map(|(t, _)| (t, 0.0)),
        occ.and_then(|h| at(0.5, h)).map(|(t, _)| (t, 1.0)),
        at(0.0, 2.0).map(|(t, p)| {
            let overlap = |c: f64| {
                let h = 2.0 * occ.unwrap_or(0.0);
                ((c + h).min(0.5) - (c - h).max(-0.5)).max(0.0)
            };
            (t, 1.0 - overlap(-p.x) * overlap(-p.z))
        }),
    ];
    hits.sort_by(|a, b| {
        let key = |h: &Option<(f64, f64)>| h.map_or(f64::INFINITY, |h| h.0);
        key(a).total_cmp(&key(b))
    });
    hits[0].map_or(0.0, |h| h.1)
}

/// Polar midpoint quadrature of [`square_fraction`] over the disk of pixel (i, j).
fn square_reference(ctx: &RenderContext, i: u32, j: u32, occ: Option<f64>) -> f64 {
    polar_mean(&ConeParams::default().ellipse(i, j), 120, 480, |x| {
        square_fraction(ctx, x, occ)
    })
}

#[test]
fn exact_cone_shadow_layer_matches_the_square_light_closed_form() {
    let unlit = small_scene("square-light.toml");
    let shipped = small_scene("square-occluder.toml");
    // A wider occluder (half side 0.7): its shadow on the light's plane (half side 1.4)
    // covers the whole light from receiver points with |x|, |z| <= 0.9, an umbra some
    // pixels' disks lie in entirely (a pixel spans about 0.8 in z on the receiver).
    let mut umbra = small_scene("square-light.toml");
    let m = mat(&mut umbra, 0.8);
    let q = |x: f64, z: f64| DVec3::new(x, 0.5, z);
    umbra
        .add_polygon(&[q(-0.7, -0.7), q(-0.7, 0.7), q(0.7, 0.7), q(0.7, -0.7)], m)
        .unwrap();
    for (name, s, occ) in [
        ("no occluder", &unlit, None),
        ("square-occluder", &shipped, Some(0.2)),
        ("umbra", &umbra, Some(0.7)),
    ] {
        let ctx = RenderContext::new(s, cone_opts(16, Shadows::Exact)).unwrap();
        let want: Vec<f64> = (0..SHADOW_SIDE * SHADOW_SIDE)
            .map(|k| square_reference(&ctx, k % SHADOW_SIDE, k / SHADOW_SIDE, occ))
            .collect();
        let mut worst = [0.0f64; 3];
        for (w, spp) in worst.iter_mut().zip([4, 64, 256]) {
            let ctx = RenderContext::new(s, cone_opts(spp, Shadows::Exact)).unwrap();
            let out = render_with(&ctx, &ConeParams::default(), &no_progress);
            assert_eq!(out.stats.fallbacks, 0);
            let (mut ones, mut zeros, mut umbra_px) = (0, 0, 0);
            for (k, (&got, &want)) in out.image.shadow.iter().zip(&want).enumerate() {
                let got = f64::from(got);
                *w = w.max((got - want).abs());
                // Disks wholly lit or wholly unlit (background, the light, the umbra) are
                // exact up to rounding.
                if want == 1.0 {
                    ones += 1;
                    assert!((got - 1.0).abs() < 1e-6, "{name} pixel {k}: {got}");
                }
                if want == 0.0 {
                    zeros += 1;
                    assert!(got < 1e-6, "{name} pixel {k}: {got}");
                    // In the umbra: the pixel centre's ray meets the receiver there.
                    let (i, j) = (k as u32 % SHADOW_SIDE, k as u32 / SHADOW_SIDE);
                    let c = ctx
                        .frame
                        .primary_ray(f64::from(i) + 0.5, f64::from(j) + 0.5);
                    let p = c.origin + c.dir * (-c.origin.y / c.dir.y);
                    umbra_px += usize::from(p.x.abs() < 0.9 && p.z.abs() < 0.9);
                }
            }
            eprintln!(
                "{name}, spp {spp}: worst {w}, {ones} lit, {zeros} unlit, {umbra_px} in the umbra"
            );
            assert!(zeros > 0, "{name}: no background or light pixel");
            match occ {
                // Without occluder every receiver point sees the whole light.
                None => assert!(ones > 100, "{name}: {ones} fully lit pixels"),
                Some(h) if h > 0.5 => assert!(umbra_px > 0, "no pixel in the umbra"),
                _ => {}
            }
        }
        // The polar quadrature (120 x 480 cells) of a fraction discontinuous at the
        // silhouettes is good to about 1e-4; the cone's quadrature on the penumbra (the
        // fraction is piecewise bilinear on the receiver: kinks) errs by O(h^2) = O(1 / spp)
        // (measured, with the whole-disk polar grid of covered pixels since 2026-12-25:
        // 2.4e-2 - 3.5e-2 at 4 spp, 1.9e-4 - 3.0e-4 at 64, 1.2e-4 - 1.9e-4 at 256, near the
        // reference's floor; until then 3.0e-3 - 6.1e-3 at 16 spp and 1.6e-4 - 1.9e-4 at
        // 256, where 16 -> 256 is no longer a 4x cut: 7.4e-4 -> 1.9e-4). So at 256 spp the cone
        // is within 1e-3, and on the penumbra scenes 16x the points (4 -> 64) must cut the
        // error by at least 4x (a wrong weight or normalisation would not converge at all).
        assert!(worst[2] < 1e-3, "{name}: worst {} at 256 spp", worst[2]);
        if occ.is_some() {
            assert!(
                worst[1] < worst[0] / 4.0,
                "{name}: {} -> {} from 4 to 64 spp",
                worst[0],
                worst[1]
            );
        }
    }
}

#[test]
fn cone_shadow_layer_is_in_range_and_zero_where_it_must_be() {
    let s = cornell_like(20, 20);
    let n = 400;
    for shadows in [Shadows::Sampled, Shadows::Exact] {
        let out = cone_shadow(&s, cone_opts(4, shadows));
        let f = &out.image.shadow;
        assert_eq!(f.len(), n);
        assert!(f.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
        // Mostly lit walls, the boxes' shadows darker.
        assert!(
            f.iter().filter(|&&v| v > 0.5).count() > n / 4,
            "{shadows:?}"
        );
        assert!(f.iter().any(|&v| v < 0.5), "{shadows:?}");
        // The EXR image carries it as layer `shadow`.
        let img = out.image.to_image();
        assert!(img.layers.iter().any(|l| l.0 == "shadow" && &l.1 == f));
    }
    // Flat shading: 0 everywhere (the image itself is not black).
    let flat = cone_shadow(
        &s,
        RenderOptions {
            shading: Shading::Flat,
            ..cone_opts(4, Shadows::Sampled)
        },
    );
    assert!(flat.image.shadow.iter().all(|&v| v == 0.0));
    assert!(flat.image.rgb.iter().any(|p| p[0] > 0.1));
    // Round lights are not area lights: a sphere light only gives 0 everywhere.
    let mut sphere = s.clone();
    sphere.lights.clear();
    sphere.add_sphere_light(DVec3::new(278.0, 450.0, 280.0), 40.0, DVec3::splat(20.0));
    let round = cone_shadow(&sphere, cone_opts(2, Shadows::Sampled));
    assert!(round.image.shadow.iter().all(|&v| v == 0.0));
    assert!(round.image.rgb.iter().any(|p| p[1] > 0.0));
    // Background (a disk that meets nothing) is 0: the parallel squares have no light at all,
    // so add one beside the eye (z = 0.1, x >= 0.3: out of the 40-degree view), facing +z.
    let bare = parallel_scene(12, 12, &SQUARES);
    let mut sq = bare.clone();
    let l = sq.add_material(Material {
        name: "light".into(),
        albedo: DVec3::ZERO,
        emission: DVec3::ONE,
    });
    let p = |x: f64, y: f64| DVec3::new(x, y, 0.1);
    sq.add_polygon(&[p(0.3, -1.0), p(3.0, -1.0), p(3.0, 1.0), p(0.3, 1.0)], l)
        .unwrap();
    let out = cone_shadow(&sq, cone_opts(4, Shadows::Exact));
    assert!(out.stats.empty > 0, "no background pixel");
    // The coverage reference on the scene without the (unseen) light.
    let ctx = RenderContext::new(&bare, cone_opts(4, Shadows::Exact)).unwrap();
    for j in 0..12 {
        for i in 0..12 {
            // Pixels whose whole disk misses every square: polar reference of coverage 0.
            let cover = polar_reference(&ctx, &ConeParams::default().ellipse(i, j), 20, 80);
            let v = out.image.shadow[(j * 12 + i) as usize];
            if cover == 0.0 {
                assert_eq!(v, 0.0, "background pixel ({i}, {j})");
            }
        }
    }
    assert!(
        out.image.shadow.iter().any(|&v| v > 0.5),
        "the squares are lit"
    );
}

#[test]
fn fallback_pixels_take_the_disk_filtered_point_ray_shadow() {
    let s = cornell_like(12, 12);
    let o = cone_opts(4, Shadows::Sampled);
    let ctx = RenderContext::new(&s, o).unwrap();
    // No facet allowed: every pixel that meets geometry falls back on point rays.
    let params = ConeParams {
        max_pixel_facets: 0,
        ..ConeParams::default()
    };
    let out = render_with(&ctx, &params, &no_progress);
    assert!(out.stats.fallbacks > 100);
    let mut scratch = svazek::shading::Scratch::default();
    let mut counts = RayCounts::default();
    for j in 0..12 {
        for i in 0..12 {
            let at = (j * 12 + i) as usize;
            if out.fallback[at] == 1.0 {
                let (_, f) = raytrace::render_pixel_filtered_with_shadow(
                    &ctx,
                    i,
                    j,
                    Filter::Disk { radius: 0.5 },
                    &mut scratch,
                    &mut counts,
                );
                assert_eq!(out.image.shadow[at], f as f32, "pixel ({i}, {j})");
            }
        }
    }
    assert!(out.image.shadow.iter().any(|&v| v > 0.5));
}

#[test]
fn cone_shadow_layer_does_not_depend_on_the_thread_count() {
    let s = cornell_like(40, 40);
    for shadows in [Shadows::Sampled, Shadows::Exact] {
        let ctx = RenderContext::new(&s, cone_opts(2, shadows)).unwrap();
        let one = svazek::conetrace::render_with_threads(&ctx, 1, &no_progress).unwrap();
        let two = svazek::conetrace::render_with_threads(&ctx, 2, &no_progress).unwrap();
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(&one.image.shadow),
            bits(&two.image.shadow),
            "{shadows:?}"
        );
        assert!(one.image.shadow.iter().any(|&v| v > 0.0));
        // The counters too (exact shadows' candidate lists are cached per tile, not per
        // worker), over several tiles.
        assert!(one.stats.tile_beams > 1, "{:?}", one.stats);
        if shadows == Shadows::Exact {
            assert!(one.image.counts.shadow_gathers > 0);
        }
        assert_eq!(one.image.counts, two.image.counts, "{shadows:?}");
        assert_eq!(one.stats, two.stats, "{shadows:?}");
    }
}

// ---- slivers under the disk filter ------------------------------------------------------

/// Area of `poly ∩ disk(c, r)` for a simple polygon of either orientation (absolute value),
/// written independently of `beams::area`: per edge, the signed piece (triangle centre-p-q) ∩
/// disk, the edge cut at its crossings with the circle; a sub-edge inside the circle adds its
/// triangle `cross / 2`, one outside its circular sector `r^2 angle / 2`.
fn polygon_disk_area(poly: &[DVec2], c: DVec2, r: f64) -> f64 {
    let mut sum = 0.0;
    for k in 0..poly.len() {
        let (a, b) = (poly[k] - c, poly[(k + 1) % poly.len()] - c);
        // |a + t (b - a)|^2 = r^2: t^2 dd + 2 t ad + aa - r^2 = 0.
        let d = b - a;
        let (dd, ad, aa) = (d.dot(d), a.dot(d), a.dot(a) - r * r);
        let mut ts = vec![0.0];
        let disc = ad * ad - dd * aa;
        if dd > 0.0 && disc > 0.0 {
            let s = disc.sqrt();
            for t in [(-ad - s) / dd, (-ad + s) / dd] {
                if t > 0.0 && t < 1.0 {
                    ts.push(t);
                }
            }
        }
        ts.push(1.0);
        for w in ts.windows(2) {
            let (p, q) = (a + d * w[0], a + d * w[1]);
            let m = a + d * (0.5 * (w[0] + w[1]));
            if m.length_squared() <= r * r {
                sum += 0.5 * p.perp_dot(q);
            } else {
                sum += 0.5 * r * r * p.perp_dot(q).atan2(p.dot(q));
            }
        }
    }
    sum.abs()
}

/// Below this, a `polygon_disk_area` is rounding noise of a polygon that misses the disk
/// (sector terms of order r^2 that cancel): an ulp of r^2 for r <= 1 is 2e-16.
const DISK_AREA_NOISE: f64 = 1e-15;

/// The camera of the sliver scenes (as `parallel_scene`'s) and the world point at `depth`
/// seen through film point `f`.
fn sliver_camera() -> Camera {
    Camera {
        eye: DVec3::ZERO,
        target: DVec3::Z,
        up: DVec3::Y,
        fov_y_deg: 40.0,
    }
}

fn at_depth(frame: &svazek::camera::CameraFrame, f: DVec2, depth: f64) -> DVec3 {
    frame.eye + (frame.film_point(f.x, f.y) - frame.eye) * depth
}

/// Widths of the slivers in pixels, cycled.
const SLIVER_WIDTHS: [f64; 5] = [1e-3, 1e-5, 1e-7, 1e-9, 1e-12];

/// Slivers that tile a quadrilateral exactly: starting from its two triangles, the largest
/// triangle (P, Q, R) is split `splits` times at its longest edge P-Q by a point M at distance
/// `w` (cycling through [`SLIVER_WIDTHS`]) from P-Q inside it, into the sliver (P, Q, M) and
/// (Q, R, M), (R, P, M). Every new edge is shared by two of the new triangles and P-Q by the
/// sliver and the old neighbour, so the triangles still cover the quad exactly once with
/// shared vertices (the same film points, hence the same world points). Returns the film
/// triangles, their sliver widths (0: not a sliver) and the quad.
fn sliver_tiling(splits: usize) -> (Vec<[DVec2; 3]>, Vec<f64>, [DVec2; 4]) {
    let v = DVec2::new;
    let quad = [v(2.3, 1.7), v(13.6, 3.1), v(14.2, 12.8), v(1.6, 14.4)];
    let mut tris = vec![[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]];
    let mut sliver = vec![0.0, 0.0];
    let area = |t: &[DVec2; 3]| 0.5 * (t[1] - t[0]).perp_dot(t[2] - t[0]).abs();
    for k in 0..splits {
        let (big, _) = tris
            .iter()
            .enumerate()
            .map(|(i, t)| (i, area(t)))
            .fold((0, 0.0), |b, x| if x.1 > b.1 { x } else { b });
        let t = tris[big];
        // Longest edge P-Q, R opposite.
        let e = (0..3)
            .max_by(|&a, &b| {
                let l = |i: usize| (t[(i + 1) % 3] - t[i]).length();
                l(a).total_cmp(&l(b))
            })
            .unwrap();
        let (p, q, r) = (t[e], t[(e + 1) % 3], t[(e + 2) % 3]);
        let w = SLIVER_WIDTHS[k % SLIVER_WIDTHS.len()];
        let along = [0.5, 0.31, 0.77][k % 3];
        let mut nrm = (q - p).perp().normalize();
        if nrm.dot(r - p) < 0.0 {
            nrm = -nrm;
        }
        let m = p + (q - p) * along + nrm * w;
        tris[big] = [p, q, m];
        sliver[big] = w;
        tris.push([q, r, m]);
        tris.push([r, p, m]);
        sliver.push(0.0);
        sliver.push(0.0);
    }
    (tris, sliver, quad)
}

/// Cones over slivers 1e-3 .. 1e-12 pixels wide, at the orientations of a quad's edges and
/// diagonals: (1) a tiling of a quad by slivers and their neighbours in front of a wall: all
/// of one albedo, every pixel must be the quad's disk-filtered value (closed form of the quad
/// ∩ disk area), and with an albedo per triangle each triangle's own disk area; (2) isolated
/// slivers, alone in their disks (background 0): the value is the sliver's area in the disk,
/// O(w), never NaN. Flat shading (exact); no pixel may fall back.
#[test]
fn disk_filter_slivers_tile_exactly_and_isolated_ones_count_their_area() {
    let (w, h) = (16, 16);
    let frame = svazek::camera::CameraFrame::new(&sliver_camera(), w, h).unwrap();
    let (tris, sliver, quad) = sliver_tiling(12);
    let nsliver = sliver.iter().filter(|&&s| s > 0.0).count();
    assert!(nsliver >= 10, "{nsliver} slivers");
    let wall_albedo = 0.25;
    let mut rng = Rng::new(17, 5);
    let albedos: Vec<f64> = tris.iter().map(|_| 0.2 + 0.7 * rng.next_f64()).collect();
    for (what, uniform) in [("one albedo", true), ("albedo per triangle", false)] {
        let mut s = Scene::new(sliver_camera(), w, h);
        let mut film = Vec::new(); // projected outlines and albedos, as the reference sees them
        for (k, t) in tris.iter().enumerate() {
            let a = if uniform { 0.6 } else { albedos[k] };
            let m = mat(&mut s, a);
            let world: Vec<DVec3> = t.iter().map(|&f| at_depth(&frame, f, 4.0)).collect();
            s.add_polygon(&world, m)
                .unwrap_or_else(|| panic!("triangle {k} {t:?} dropped"));
            film.push((world, a));
        }
        let wall = mat(&mut s, wall_albedo);
        let c = |x: f64, y: f64| at_depth(&frame, DVec2::new(x, y), 8.0);
        for t in [
            [c(-1.0, -1.0), c(17.0, -1.0), c(17.0, 17.0)],
            [c(-1.0, -1.0), c(17.0, 17.0), c(-1.0, 17.0)],
        ] {
            s.add_polygon(&t, wall).unwrap();
        }
        let ctx = RenderContext::new(&s, flat_opts()).unwrap();
        let proj: Vec<(Vec<DVec2>, f64)> = film
            .iter()
            .map(|(world, a)| {
                let f = world
                    .iter()
                    .map(|&x| ctx.frame.project(x).unwrap())
                    .collect();
                (f, *a)
            })
            .collect();
        let quad_world: Vec<DVec2> = quad
            .iter()
            .map(|&f| ctx.frame.project(at_depth(&frame, f, 4.0)).unwrap())
            .collect();
        for radius in [0.5, 0.9] {
            let params = ConeParams {
                radius,
                ..ConeParams::default()
            };
            let out = render_with(&ctx, &params, &no_progress);
            assert_eq!(
                out.stats.fallbacks, 0,
                "{what}, r {radius}: {:?}",
                out.stats
            );
            let disk = PI_ * radius * radius;
            let (mut worst, mut crossed, mut stake) = ((0.0f64, 0, 0), 0, 0.0f64);
            for j in 0..h {
                for i in 0..w {
                    let centre = DVec2::new(f64::from(i) + 0.5, f64::from(j) + 0.5);
                    let fq = polygon_disk_area(&quad_world, centre, radius) / disk;
                    let shares: Vec<f64> = proj
                        .iter()
                        .map(|(f, _)| polygon_disk_area(f, centre, radius) / disk)
                        .collect();
                    // The reference's own check of the tiling: the triangles' shares add up
                    // to the quad's.
                    let sum: f64 = shares.iter().sum();
                    assert!((sum - fq).abs() < 1e-12, "tiling: {sum} vs {fq}");
                    let want = if uniform {
                        0.6 * fq + wall_albedo * (1.0 - fq)
                    } else {
                        shares.iter().zip(&proj).map(|(s, p)| s * p.1).sum::<f64>()
                            + wall_albedo * (1.0 - fq)
                    };
                    let got = f64::from(out.image.rgb[(j * w + i) as usize][0]);
                    assert!(got.is_finite());
                    crossed += usize::from(
                        shares
                            .iter()
                            .zip(&sliver)
                            .any(|(&s, &wd)| wd > 0.0 && s * disk > DISK_AREA_NOISE),
                    );
                    if (got - want).abs() > worst.0 {
                        worst = ((got - want).abs(), i, j);
                    }
                    // What losing one 1e-3 sliver (the wall seen through) would change.
                    for ((&s, &wd), p) in shares.iter().zip(&sliver).zip(&proj) {
                        if wd == 1e-3 {
                            stake = stake.max(s * (p.1 - wall_albedo).abs());
                        }
                    }
                }
            }
            eprintln!(
                "sliver tiling, {what}, r {radius}: worst {:e} at {:?}, {crossed} pixels crossed by slivers",
                worst.0,
                (worst.1, worst.2)
            );
            assert!(crossed > 20, "{crossed} pixels crossed by slivers");
            // f32 output (values ~0.5: ulp 6e-8); 1e-6 is the beams' figure. Losing a 1e-3 px
            // sliver would move some pixel by `stake`, far more.
            eprintln!("  a lost 1e-3 sliver would cost up to {stake:e}");
            assert!(stake > 1e-4, "{stake}");
            assert!(
                worst.0 <= 1e-6,
                "{what}, r {radius}: worst {} at ({}, {})",
                worst.0,
                worst.1,
                worst.2
            );
        }
    }

    // (2) Isolated slivers: one per 4 x 4 cell, 2.2 px long, at 16 orientations (0 and 90
    // degrees among them), through a pixel centre (even cells) or not (odd), width cycling
    // through SLIVER_WIDTHS; nothing behind. Each lies within its cell's disks only.
    let mut s = Scene::new(sliver_camera(), w, h);
    let mut isolated = Vec::new();
    for k in 0..16u32 {
        let (cx, cy) = (f64::from(4 * (k % 4)), f64::from(4 * (k / 4)));
        let off = if k % 2 == 0 {
            DVec2::new(2.5, 2.5)
        } else {
            DVec2::new(2.17, 2.31)
        };
        let centre = DVec2::new(cx, cy) + off;
        let ang = PI_ * f64::from(k) / 16.0 + if k % 8 == 0 { 0.0 } else { 0.013 };
        let dir = DVec2::new(ang.cos(), ang.sin());
        let (p, q) = (centre - dir * 1.1, centre + dir * 1.1);
        let width = SLIVER_WIDTHS[k as usize % SLIVER_WIDTHS.len()];
        let m = p + (q - p) * [0.5, 0.3, 0.8][k as usize % 3] + dir.perp() * width;
        let albedo = 0.8;
        let mt = mat(&mut s, albedo);
        let world: Vec<DVec3> = [p, q, m]
            .iter()
            .map(|&f| at_depth(&frame, f, 3.0))
            .collect();
        s.add_polygon(&world, mt)
            .unwrap_or_else(|| panic!("sliver {k} dropped"));
        isolated.push((world, albedo, width));
    }
    let ctx = RenderContext::new(&s, flat_opts()).unwrap();
    let out = render_with(&ctx, &ConeParams::default(), &no_progress);
    assert_eq!(out.stats.fallbacks, 0, "isolated: {:?}", out.stats);
    let disk = PI_ * 0.25;
    // The absolute floor of the documented tolerances: the partition merges points closer
    // than PARTITION_MERGE_REL of the section's radius (the 16-gon's circumradius, 0.51 px),
    // which can move a sliver's apex by that much over a chord of at most its diameter, and
    // the projection drops facets of area under DEGENERATE_AREA_REL times the square of the
    // tile section's extent (a 16-pixel tile plus the disks' reach: under 18 px).
    let r_sec = 0.5 / (PI_ / 16.0).cos();
    let floor = 0.8 / disk
        * (2.0 * r_sec * r_sec * beams::tol::PARTITION_MERGE_REL
            + beams::tol::DEGENERATE_AREA_REL * 18.0 * 18.0);
    let mut worst_rel = [0.0f64; 5];
    let mut lost = 0;
    for j in 0..h {
        for i in 0..w {
            let centre = DVec2::new(f64::from(i) + 0.5, f64::from(j) + 0.5);
            let (mut want, mut width) = (0.0, 0.0);
            for (world, a, wd) in &isolated {
                let f: Vec<DVec2> = world
                    .iter()
                    .map(|&x| ctx.frame.project(x).unwrap())
                    .collect();
                let ar = polygon_disk_area(&f, centre, 0.5);
                if ar > DISK_AREA_NOISE {
                    assert_eq!(width, 0.0, "two slivers in the disk of ({i}, {j})");
                    want = a * ar / disk;
                    width = *wd;
                }
            }
            let got = f64::from(out.image.rgb[(j * w + i) as usize][0]);
            assert!(got.is_finite() && got >= 0.0, "pixel ({i}, {j}): {got}");
            if want == 0.0 {
                assert_eq!(got, 0.0, "pixel ({i}, {j}) is empty");
                continue;
            }
            lost += usize::from(got == 0.0);
            let k = SLIVER_WIDTHS.iter().position(|&x| x == width).unwrap();
            let rel = (got - want).abs() / want;
            worst_rel[k] = worst_rel[k].max(rel);
            assert!(
                (got - want).abs() <= 1e-6 * want + floor,
                "isolated sliver {width:e} px, pixel ({i}, {j}): {got:e} vs {want:e}"
            );
            // Wide enough that no merge can reach beyond its tips: relative 1e-6.
            if width >= 1e-7 {
                assert!(
                    rel <= 1e-6,
                    "sliver {width:e}, pixel ({i}, {j}): {got:e} vs {want:e}"
                );
            }
        }
    }
    eprintln!(
        "isolated slivers: worst relative error per width {SLIVER_WIDTHS:?}: {worst_rel:?}; {lost} pixels lost their sliver (absolute floor {floor:e})"
    );
    // What happens at 1e-12 px: the facets' area is under DEGENERATE_AREA_REL of the tile
    // section's, so the projection drops them (no fallback, the pixel is empty): all of
    // their pixels read 0, within the floor.
    assert!(worst_rel[4] == 1.0 && lost > 0, "{worst_rel:?}, {lost}");
}

// ---- round lights: coplanar and sliver occluders ----------------------------------------

/// The sphere light (centre (0, 6, 0), radius 0.6) over the floor (polygon 0, y = 0) of
/// `shadow_camera`, with extra quads (albedo 0.5).
fn sphere_over_floor(quads: &[[DVec3; 4]]) -> Scene {
    let mut s = Scene::new(shadow_camera(), 8, 8);
    let m = mat(&mut s, 0.5);
    let p = DVec3::new;
    let l = 50.0;
    s.add_polygon(
        &[p(-l, 0.0, -l), p(-l, 0.0, l), p(l, 0.0, l), p(l, 0.0, -l)],
        m,
    )
    .unwrap();
    for q in quads {
        s.add_polygon(q, m).unwrap();
    }
    s.add_sphere_light(p(0.0, 6.0, 0.0), 0.6, DVec3::ONE);
    s
}

/// A quad in the plane y = `y` over [x0, x1] x [z0, z1].
fn flat_quad(x0: f64, x1: f64, z0: f64, z1: f64, y: f64) -> [DVec3; 4] {
    let p = DVec3::new;
    [p(x0, y, z0), p(x0, y, z1), p(x1, y, z1), p(x1, y, z0)]
}

/// Round lights with coplanar occluders: (1) three coplanar occluders at height 1, two
/// overlapping ([-50, 0.3] and [0.1, 0.33] in x) and one sharing the second's edge x = 0.33
/// exactly ([0.33, 0.35]): the shadow is their union's, the half-plane x < 0.35 (closed form of
/// a circle segment, 1e-9 of the cap's solid angle, and 65 536 Monte Carlo samples), not a sum
/// (which would hide the overlap twice: penumbra points see it);
/// (2) occluders whose plane contains the shading point (a quad in the receiver's plane, not
/// skipped, under and around the point; vertical quads through the point, touching it or
/// above it: seen edge-on) hide nothing: exactly the unoccluded value.
#[test]
fn sphere_light_coplanar_occluders_union_and_edge_on_planes() {
    let s = sphere_over_floor(&[
        flat_quad(-50.0, 0.3, -50.0, 50.0, 1.0),
        flat_quad(0.1, 0.33, -50.0, 50.0, 1.0),
        flat_quad(0.33, 0.35, -50.0, 50.0, 1.0),
    ]);
    let opts = RenderOptions {
        light_samples: 1 << 16,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    let light = RoundLight::sphere(DVec3::new(0.0, 6.0, 0.0), 0.6, DVec3::ONE).unwrap();
    let mut scratch = ShadowScratch::default();
    let n = DVec3::Y;
    let (mut partial, mut dark, mut worst, mut worst_mc) = (0, 0, 0.0f64, 0.0f64);
    let mut sum_differs = 0;
    for k in 0..=60 {
        let x = -0.6 + 0.025 * f64::from(k);
        let p = DVec3::new(x, 1e-7, 0.1);
        let cap = light.cap(p).unwrap();
        let exact = shadow_cone_projected(&ctx, &cap, p, n, Some(0), &mut scratch).unwrap();
        // The part beyond (toward +x of) the plane through p and the line x = e at height 1.
        let beyond = |e: f64| {
            let m = (DVec3::new(e, 1.0, 0.0) - p).cross(DVec3::Z).normalize();
            cap_beyond_plane(&cap, n, if m.x < 0.0 { -m } else { m })
        };
        // The union's edge x = 0.35.
        let closed = beyond(0.35);
        // Summing the three shadows would hide the overlap [0.1, 0.3] twice.
        let summed = beyond(0.35) - (beyond(0.1) - beyond(0.3));
        let err = (exact - closed).abs() / cap.solid_angle();
        worst = worst.max(err);
        assert!(err < 1e-9, "x {x}: {exact} vs closed form {closed}");
        let mut rng = Rng::new(23, k as u64);
        let (mut sq, mut cnt) = (Vec::new(), RayCounts::default());
        let mc = sampled_projected(&ctx, &cap, p, n, &mut rng, &mut sq, &mut cnt);
        let full = cap.projected_unoccluded(n).unwrap();
        // The estimator's samples lie in [0, Omega], so its standard deviation is below
        // Omega / (2 sqrt N) (Popoviciu; stratification only lowers it): four of them.
        let sd = cap.solid_angle() / (2.0 * f64::from(1u32 << 16).sqrt());
        let bound = 4.0 * sd;
        worst_mc = worst_mc.max((exact - mc).abs() / full);
        assert!((exact - mc).abs() < bound, "x {x}: exact {exact} mc {mc}");
        partial += u32::from(exact > 0.05 * full && exact < 0.95 * full);
        dark += u32::from(exact == 0.0);
        sum_differs += u32::from((summed.max(0.0) - closed).abs() > 1e-2 * full);
    }
    eprintln!(
        "coplanar union: worst {worst:e} of the solid angle, {worst_mc:e} of full vs MC; {partial} penumbra, {dark} umbra points, {sum_differs} where a sum would differ by 1 %"
    );
    assert!(
        partial >= 8 && dark >= 10 && sum_differs >= 5,
        "penumbra {partial}, umbra {dark}, points where a sum would differ {sum_differs}"
    );

    // (2) Planes through the shading point.
    let p = DVec3::new;
    let vertical =
        |z: f64, y0: f64, y1: f64| [p(-2.0, y0, z), p(-2.0, y1, z), p(2.0, y1, z), p(2.0, y0, z)];
    let s = sphere_over_floor(&[
        flat_quad(-1.0, 1.0, -1.0, 1.0, 0.0), // polygon 1: in the receiver's plane
        vertical(0.1, 0.0, 3.0),              // polygon 2: through the points, from the floor
        vertical(0.1, 1.0, 3.0),              // polygon 3: in the points' plane z = 0.1, above
    ]);
    let ctx = RenderContext::new(&s, RenderOptions::default()).unwrap();
    let mut worst = 0.0f64;
    for k in 0..=10 {
        for (y, skip) in [(0.0, 0), (0.0, 1), (1e-7, 0)] {
            let q = p(-0.5 + 0.1 * f64::from(k), y, 0.1);
            let cap = light.cap(q).unwrap();
            let full = cap.projected_unoccluded(n).unwrap();
            let exact = shadow_cone_projected(&ctx, &cap, q, n, Some(skip), &mut scratch)
                .unwrap_or_else(|| panic!("point {q}: refused"));
            worst = worst.max((exact - full).abs() / full);
            assert!(
                (exact - full).abs() <= 1e-12 * full,
                "point {q}, receiver {skip}: {exact} vs unoccluded {full}"
            );
        }
    }
    eprintln!("edge-on occluders: worst relative error {worst:e}");
}

/// Round lights with sliver occluders: strips at height 3 over the point under the light,
/// 10 long (beyond the cap), of width f times the light's apparent diameter as seen from the
/// point (f = 1e-3 .. 1e-9), through the cap's centre and off it, at three orientations, and
/// from points off the axis. Closed form: the strip between its two edge planes, a difference
/// of two circle segments (`cap_beyond_plane`), within 1e-3 of the hidden part plus 1e-12 of
/// the unoccluded value. Thin triangles (the same widths) must hide between 0.8 and 1 times
/// their gnomonic area.
#[test]
fn sphere_light_sliver_occluders_hide_their_width() {
    let light = RoundLight::sphere(DVec3::new(0.0, 6.0, 0.0), 0.6, DVec3::ONE).unwrap();
    let n = DVec3::Y;
    let hgt = 3.0;
    let mut scratch = ShadowScratch::default();
    let mut worst = [0.0f64; 4];
    for (k, f) in [1e-3, 1e-5, 1e-7, 1e-9].into_iter().enumerate() {
        for (phi, off, px) in [
            (0.0f64, 0.0, 0.0),
            (0.7, 0.12, 0.0),
            (2.1, -0.2, 0.0),
            (0.0, 0.05, 0.4),
            (1.3, 0.0, -0.3),
        ] {
            let q = DVec3::new(px, 0.0, 0.1 * px);
            let cap = light.cap(q).unwrap();
            let full = cap.projected_unoccluded(n).unwrap();
            // Width: f of the light's apparent diameter 2 tan(alpha), at distance hgt.
            let w = f * 2.0 * cap.tan_half * hgt;
            let along = DVec3::new(phi.cos(), 0.0, phi.sin());
            let across = DVec3::new(-phi.sin(), 0.0, phi.cos());
            // The strip's centre line passes over (q.x, hgt, q.z) + across * off.
            let o = DVec3::new(q.x, hgt, q.z) + across * off;
            let (a, b) = (o - across * (0.5 * w), o + across * (0.5 * w));
            let quad = [
                a - along * 5.0,
                a + along * 5.0,
                b + along * 5.0,
                b - along * 5.0,
            ];
            let s = sphere_over_floor(&[quad]);
            let ctx = RenderContext::new(&s, RenderOptions::default()).unwrap();
            let got = shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch)
                .unwrap_or_else(|| panic!("f {f}: refused"));
            assert!(got.is_finite());
            // Edge planes through q, oriented toward the strip's centre line.
            let side = |e: DVec3| {
                let m = (e - q).cross(along).normalize();
                if m.dot(o - q) < 0.0 { -m } else { m }
            };
            let (m1, m2) = (side(a), side(b));
            let hidden = cap_beyond_plane(&cap, n, m1) - cap_beyond_plane(&cap, n, -m2);
            let want = full - hidden;
            let err = (got - want).abs();
            worst[k] = worst[k].max(err / hidden.max(1e-300));
            eprintln!(
                "sliver f {f:e} phi {phi} off {off} px {px}: hidden {:e} of full, got {got} want {want} err {:e} of hidden",
                hidden / full,
                err / hidden
            );
            assert!(
                hidden > 0.0 && err <= 1e-3 * hidden + 1e-12 * full,
                "f {f}, phi {phi}, offset {off}, point {q}: {got} vs {want} (hidden {hidden})"
            );
        }
        // A thin triangle over the axis: base 1 long, apex w off it.
        let q = DVec3::new(0.0, 0.0, 0.0);
        let cap = light.cap(q).unwrap();
        let full = cap.projected_unoccluded(n).unwrap();
        let w = f * 2.0 * cap.tan_half * hgt;
        let p = DVec3::new;
        let tri = [p(-0.5, hgt, 0.01), p(0.5, hgt, 0.01), p(0.1, hgt, 0.01 + w)];
        let mut s = sphere_over_floor(&[]);
        let m = mat(&mut s, 0.5);
        s.add_polygon(&tri, m).unwrap();
        let ctx = RenderContext::new(&s, RenderOptions::default()).unwrap();
        let got = shadow_cone_projected(&ctx, &cap, q, n, Some(0), &mut scratch).unwrap();
        // Seen from q straight below (axis = y, the frame's plane parallel to the
        // triangle's) the triangle's gnomonic image is itself scaled by 1 / hgt: area
        // 0.5 w / hgt^2; the weight (1 + |x|^2)^-2 n_w of the projected solid angle in
        // gnomonic coordinates is below 1.
        let bound = 0.5 * w / (hgt * hgt);
        // And at least 0.8 of it: the cap's disk (radius tan(alpha) = 0.1005 in the frame)
        // holds the triangle's image for |x| <= 0.3 / hgt, 5/6 of its area (its apex at 0.1),
        // with the weight (1 + |x|^2)^-2 n_w >= cos^4(alpha) = 0.98.
        let lower = 0.8 * bound;
        eprintln!(
            "triangle sliver f {f:e}: hidden {:e}, bound {bound:e}",
            full - got
        );
        assert!(
            got.is_finite() && full - got <= bound * (1.0 + 1e-9) && full - got >= lower,
            "triangle f {f}: {got} vs {full}, bound {bound}"
        );
    }
    eprintln!("sliver occluders: worst error relative to the hidden part per width {worst:?}");
}

/// A sphere light straight above a floor point, `sin(alpha)` = 0.1, as far as the f64 range
/// allows: the reflected radiance is the closed form `albedo * sin^2(alpha)` (irradiance
/// `pi L sin^2(alpha)`, unoccluded) with every method, also where `|centre - p|^2` overflows
/// (beyond about 1.3e154, where the light was taken for "inside" and gave no light: a review).
#[test]
fn sphere_lights_far_beyond_the_square_root_of_f64_max_still_shine() {
    use svazek::shading::Method;
    let cam = Camera {
        eye: DVec3::new(0.5, 0.9, 0.0),
        target: DVec3::new(0.5, 0.0, 0.0),
        up: DVec3::Z,
        fov_y_deg: 0.01,
    };
    for d in [10.0, 1e100, 1e154, 1e155, 1e200, 1e300] {
        let mut s = Scene::new(cam, 1, 1);
        let m = mat(&mut s, 0.8);
        let p = |x: f64, z: f64| DVec3::new(x, 0.0, z);
        s.add_polygon(&[p(-1.0, -1.0), p(-1.0, 2.0), p(2.0, 2.0), p(2.0, -1.0)], m)
            .unwrap();
        s.add_sphere_light(DVec3::new(0.5, d, 0.0), 0.1 * d, DVec3::ONE);
        let want = 0.8 * 0.01;
        for method in [Method::Ray, Method::Beam, Method::Cone] {
            let opts = RenderOptions {
                method,
                spp: 4,
                light_samples: 16,
                ..RenderOptions::default()
            };
            let ctx = RenderContext::new(&s, opts).unwrap();
            let rgb = match method {
                Method::Ray => svazek::raytrace::render(&ctx, &no_progress).rgb,
                Method::Beam => svazek::beamtrace::render(&ctx, &no_progress).image.rgb,
                Method::Cone => svazek::conetrace::render(&ctx, &no_progress).image.rgb,
            };
            let got = f64::from(rgb[0][1]);
            assert!(
                (got - want).abs() <= 1e-3 * want,
                "{method:?}, light at {d:e}: {got} vs {want}"
            );
        }
    }
}

/// A pixel inside one polygon is integrated with `--spp` quadrature points, as the option
/// says: the cells of a polar grid of the disk (`conetrace::DiskGrid`), not the 14-odd
/// triangles of the section's triangulation with 4^m points each (14 points for
/// `--spp` 1 to 4, 56 for 16, until 2026-12-25). With one point, it is the pixel centre: the
/// image is the point-lit square's radiance there, in closed form.
#[test]
fn a_pixel_inside_one_polygon_takes_spp_quadrature_points() {
    let (w, h) = (6, 4);
    let mut s = parallel_scene(w, h, &[(0.0, 0.0, 100.0, 10.0, 0.5)]);
    let light = DVec3::new(1.0, 2.0, 3.0);
    s.add_point_light(light, DVec3::splat(50.0));
    for spp in [1u32, 2, 4, 6, 9, 16] {
        let opts = RenderOptions {
            method: Method::Cone,
            spp,
            ..RenderOptions::default()
        };
        let ctx = RenderContext::new(&s, opts).unwrap();
        let out = svazek::conetrace::render(&ctx, &no_progress);
        assert_eq!(out.stats.fallbacks, 0);
        assert_eq!(out.stats.partitions, u64::from(w * h), "{:?}", out.stats);
        assert_eq!(out.stats.quad_points, u64::from(w * h * spp), "spp {spp}");
        if spp == 1 {
            // Lambertian square at z = 10 lit by the point light: L = albedo / pi * I cos / d^2
            // at the ray through the pixel centre.
            let frame = svazek::camera::CameraFrame::new(&ctx.scene.camera, w, h).unwrap();
            for j in 0..h {
                for i in 0..w {
                    let ray = frame.primary_ray(f64::from(i) + 0.5, f64::from(j) + 0.5);
                    let x = ray.origin + ray.dir * ((10.0 - ray.origin.z) / ray.dir.z);
                    let to = light - x;
                    let cos = (-to.z / to.length()).abs();
                    let want = 0.5 / std::f64::consts::PI * 50.0 * cos / to.length_squared();
                    // The image is f32.
                    let got = f64::from(out.image.rgb[(j * w + i) as usize][0]);
                    assert!(
                        (got - want).abs() <= 1e-6 * want,
                        "({i}, {j}): {got} vs {want}"
                    );
                }
            }
        }
    }
}
