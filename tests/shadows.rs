//! Exact soft shadows (`--shadows exact`) against the Monte Carlo reference (sampled shadow
//! rays) on the real Cornell box (`svazek::load::default_scene()`).

use glam::{DVec2, DVec3};
use svazek::compare::compare;
use svazek::load::default_scene;
use svazek::output::Image;
use svazek::raytrace::{Rendered, render, trace_film_point};
use svazek::sampling::{Purpose, Rng, mix64, stratified_2d};
use svazek::scene::Scene;
use svazek::shading::{RayCounts, RenderContext, RenderOptions, Scratch, Shadows, irradiance};

fn no_progress(_: u64) {}

/// Visible points of the scene: camera rays through pseudo-random film points (the lower
/// two thirds are oversampled: the floor holds the blocks' penumbrae). Each is (point,
/// normal facing the camera, polygon).
fn visible_points(ctx: &RenderContext, n: usize) -> Vec<(DVec3, DVec3, u32)> {
    let mut rng = Rng::new(0x5eed, 11);
    let mut out = Vec::new();
    let (w, h) = (f64::from(ctx.frame.width), f64::from(ctx.frame.height));
    while out.len() < n {
        let x = rng.next_f64() * w;
        let y = if out.len() % 2 == 0 {
            rng.next_f64() * h
        } else {
            (0.33 + 0.67 * rng.next_f64()) * h
        };
        let ray = ctx.frame.primary_ray(x, y);
        let Some(hit) = ctx.kd.intersect(&ray, 0.0, f64::INFINITY) else {
            continue;
        };
        let [a, b, c] = ctx.kd.triangle(hit.tri);
        let p = a * (1.0 - hit.u - hit.v) + b * hit.u + c * hit.v;
        let mut nrm = (b - a).cross(c - a).normalize();
        if nrm.dot(ray.dir) > 0.0 {
            nrm = -nrm;
        }
        out.push((p, nrm, ctx.scene.tri_polygon[hit.tri as usize]));
    }
    out
}

fn ctx_for(scene: &Scene, shadows: Shadows, light_samples: u32) -> RenderContext<'_> {
    let opts = RenderOptions {
        shadows,
        light_samples,
        ..RenderOptions::default()
    };
    RenderContext::new(scene, opts).unwrap()
}

/// Irradiance (all channels) and unoccluded fraction at a point.
fn eval(
    ctx: &RenderContext,
    (p, n, poly): (DVec3, DVec3, u32),
    rng: &mut Rng,
    scratch: &mut Scratch,
    counts: &mut RayCounts,
) -> (DVec3, f64) {
    scratch.lit_area = 0.0;
    scratch.light_area = 0.0;
    let e = irradiance(ctx, p, n, Some(poly), rng, scratch, counts);
    assert!(e.is_finite());
    (e, scratch.lit_area / scratch.light_area)
}

/// Mean and standard error of the mean from independent runs.
fn mean_se(xs: &[f64]) -> (f64, f64) {
    let k = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / k;
    let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (k - 1.0);
    (m, (var / k).sqrt())
}

#[test]
fn exact_irradiance_agrees_with_stratified_estimates() {
    // 4096 light samples per point as 64 independent stratified runs of 64 samples: the runs'
    // spread gives the standard error of their mean (63 degrees of freedom, so a 4 SE bound
    // is exceeded with probability ~2e-4 per point and channel; seeds are fixed).
    let scene = default_scene().unwrap();
    let exact = ctx_for(&scene, Shadows::Exact, 1);
    let sampled = ctx_for(&scene, Shadows::Sampled, 64);
    let pts = visible_points(&exact, 40);
    let (mut sx, mut ss) = (Scratch::default(), Scratch::default());
    let (mut cx, mut cs) = (RayCounts::default(), RayCounts::default());
    let mut rng = Rng::new(1, 1);
    let mut kinds = [0usize; 3];
    for (k, &pt) in pts.iter().enumerate() {
        let (e, fr) = eval(&exact, pt, &mut rng, &mut sx, &mut cx);
        assert!((0.0..=1.0).contains(&fr));
        let runs: Vec<(DVec3, f64)> = (0..64)
            .map(|r| {
                let mut rr = Rng::new(mix64(k as u64 * 1000 + r), 7);
                eval(&sampled, pt, &mut rr, &mut ss, &mut cs)
            })
            .collect();
        for ch in 0..3 {
            let xs: Vec<f64> = runs.iter().map(|(e, _)| e[ch]).collect();
            let (m, se) = mean_se(&xs);
            // Floor: the sampled rays start RAY_OFFSET_REL * diagonal off the surface and stop
            // as far short of the light; relative 1e-6 bounds that geometric difference.
            // In an umbra every sample is blocked (m = se = 0) while the partition may leave
            // slivers of rounding size: an absolute 1e-12 (against values ~1..10) covers them.
            let tol = 4.0 * se + 1e-6 * m.abs().max(e[ch].abs()) + 1e-12;
            assert!(
                (e[ch] - m).abs() <= tol,
                "point {k} {pt:?} channel {ch}: exact {} vs {m} +- {se}",
                e[ch]
            );
        }
        let fs: Vec<f64> = runs.iter().map(|(_, f)| *f).collect();
        let (m, se) = mean_se(&fs);
        assert!(
            (fr - m).abs() <= 4.0 * se + 1e-6,
            "point {k}: fraction {fr} vs {m} +- {se}"
        );
        kinds[if fr < 1e-9 {
            0
        } else if fr < 1.0 - 1e-9 {
            1
        } else {
            2
        }] += 1;
    }
    // The sample covers penumbrae, and the exact path did its work without falling back.
    assert!(kinds[1] > 0, "penumbra points: {kinds:?}");
    assert!(cx.shadow_beams > 0 && cx.shadow_partitions > 0, "{cx:?}");
    assert_eq!(cx.shadow_fallbacks, 0);
}

#[test]
fn neighbouring_points_share_one_gather_and_get_the_same_answer() {
    // 100 points on a 4 x 4 patch of the floor in the short block's penumbra (fraction ~0.6): the candidate
    // list is gathered once per coherence cell, and a point's result does not depend on
    // whether the cache was warm (fresh scratch: bit-identical).
    let scene = default_scene().unwrap();
    let ctx = ctx_for(&scene, Shadows::Exact, 1);
    let floor = (0..scene.polygons.len() as u32)
        .find(|&p| scene.polygons[p as usize].normal.y > 0.9)
        .unwrap();
    let (mut s, mut c, mut rng) = (Scratch::default(), RayCounts::default(), Rng::new(3, 3));
    let mut kinds = [0usize; 2];
    for k in 0..100 {
        let p = DVec3::new(
            40.0 + 0.4 * (k % 10) as f64,
            0.0,
            40.0 + 0.4 * (k / 10) as f64,
        );
        let warm = eval(&ctx, (p, DVec3::Y, floor), &mut rng, &mut s, &mut c);
        let mut fresh = Scratch::default();
        let mut c2 = RayCounts::default();
        let cold = eval(&ctx, (p, DVec3::Y, floor), &mut rng, &mut fresh, &mut c2);
        assert_eq!(warm, cold, "point {p}");
        kinds[usize::from(warm.1 > 1e-9 && warm.1 < 1.0 - 1e-9)] += 1;
    }
    assert_eq!(c.shadow_beams, 100);
    assert!(c.shadow_gathers <= 8, "{c:?}");
    assert!(kinds[1] > 0, "penumbra points: {kinds:?}");
}

#[test]
fn points_without_occluders_skip_the_partition() {
    // A point high on the back wall sees the whole light with nothing in between (the
    // blocks are far lower): no partition.
    let scene = default_scene().unwrap();
    let ctx = ctx_for(&scene, Shadows::Exact, 1);
    let (mut s, mut c, mut rng) = (Scratch::default(), RayCounts::default(), Rng::new(2, 2));
    let back = (0..scene.polygons.len() as u32)
        .find(|&p| scene.polygons[p as usize].normal.z < -0.9)
        .unwrap();
    let before = c.shadow_partitions;
    let q = DVec3::new(278.0, 500.0, 559.2);
    let (e, fr) = eval(&ctx, (q, -DVec3::Z, back), &mut rng, &mut s, &mut c);
    assert!(e.x > 0.0 && fr == 1.0, "{e} {fr}");
    assert_eq!(c.shadow_partitions, before, "{c:?}");
}

const SIDE: u32 = 32;
const SPP: u32 = 4;

/// A small render of the Cornell box with fixed film samples (from `film_seed`) and light
/// samples from a separate stream (`light_seed`), so that two references differ only by
/// their light sampling: returns RGB and the shadow layer (the per-sample unoccluded
/// fraction averaged like the radiance, as in the renderer).
fn render_cornell(shadows: Shadows, light_samples: u32, light_seed: u64) -> (Image, Image) {
    let mut scene = default_scene().unwrap();
    scene.width = SIDE;
    scene.height = SIDE;
    let opts = RenderOptions {
        shadows,
        light_samples,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&scene, opts).unwrap();
    let (mut scratch, mut counts) = (Scratch::default(), RayCounts::default());
    let (mut rgb, mut shadow) = (Vec::new(), Vec::new());
    let mut film = Vec::new();
    for j in 0..SIDE {
        for i in 0..SIDE {
            let mut frng = Rng::for_pixel(1, i, j, Purpose::Other);
            film.clear();
            stratified_2d(SPP, &mut frng, &mut film);
            let mut lrng = Rng::for_pixel(light_seed, i, j, Purpose::Pixel);
            let (mut l, mut f) = (DVec3::ZERO, 0.0);
            for s in &film {
                scratch.lit_area = 0.0;
                scratch.light_area = 0.0;
                let x = f64::from(i) + s.x;
                let y = f64::from(j) + s.y;
                l += trace_film_point(&ctx, x, y, &mut lrng, &mut scratch, &mut counts);
                if scratch.light_area > 0.0 {
                    f += scratch.lit_area / scratch.light_area;
                }
            }
            let k = f64::from(SPP);
            rgb.push([(l.x / k) as f32, (l.y / k) as f32, (l.z / k) as f32]);
            shadow.push([(f / k) as f32; 3]);
        }
    }
    if shadows == Shadows::Exact {
        assert!(
            counts.shadow_beams > 0 && counts.shadow_fallbacks == 0,
            "{counts:?}"
        );
    }
    let img = |rgb| Image {
        width: SIDE,
        height: SIDE,
        rgb,
        layers: Vec::new(),
    };
    (img(rgb), img(shadow))
}

fn mean_image(a: &Image, b: &Image) -> Image {
    Image {
        rgb: a
            .rgb
            .iter()
            .zip(&b.rgb)
            .map(|(x, y)| {
                [
                    0.5 * (x[0] + y[0]),
                    0.5 * (x[1] + y[1]),
                    0.5 * (x[2] + y[2]),
                ]
            })
            .collect(),
        ..a.clone()
    }
}

#[test]
fn exact_render_is_within_the_references_own_error() {
    // Two sampled references (64 light samples per film sample, independent light seeds,
    // the same film samples as the exact render). Their RMSE against each other is sqrt(2)
    // times one reference's own error sigma; an unbiased exact render is sigma away from one
    // reference and sigma / sqrt(2) from their mean. A bias b would add in quadrature. The
    // factor 1.25 allows for the spread of these RMSE estimates over 1024 pixels.
    let (r1, s1) = render_cornell(Shadows::Sampled, 64, 11);
    let (r2, s2) = render_cornell(Shadows::Sampled, 64, 12);
    let (ex, sx) = render_cornell(Shadows::Exact, 1, 13);
    for (what, a, b, e) in [("rgb", &r1, &r2, &ex), ("shadow", &s1, &s2, &sx)] {
        let own = compare(a, b).unwrap().rmse;
        let sigma = own / 2f64.sqrt();
        let to1 = compare(e, a).unwrap().rmse;
        let to2 = compare(e, b).unwrap().rmse;
        let to_mean = compare(e, &mean_image(a, b)).unwrap().rmse;
        println!("{what}: reference sigma {sigma}, exact vs refs {to1} {to2}, vs mean {to_mean}");
        assert!(sigma > 0.0, "{what}");
        assert!(
            to1 <= 1.25 * sigma && to2 <= 1.25 * sigma,
            "{what}: {to1} {to2} vs {sigma}"
        );
        assert!(
            to_mean <= 1.25 * sigma / 2f64.sqrt(),
            "{what}: {to_mean} vs {sigma}"
        );
    }
    // The shadow layer is a fraction in [0, 1] with penumbra pixels.
    assert!(sx.rgb.iter().all(|f| (0.0..=1.0).contains(&f[0])));
    assert!(
        sx.rgb.iter().any(|f| f[0] > 0.0 && f[0] < 1.0),
        "penumbra pixels"
    );
}

#[test]
fn renderer_writes_the_shadow_layer() {
    let mut scene = default_scene().unwrap();
    scene.width = 16;
    scene.height = 12;
    for shadows in [Shadows::Sampled, Shadows::Exact] {
        let opts = RenderOptions {
            shadows,
            spp: 2,
            ..RenderOptions::default()
        };
        let ctx = RenderContext::new(&scene, opts).unwrap();
        let r: Rendered = render(&ctx, &no_progress);
        assert_eq!(r.shadow.len(), r.rgb.len());
        assert!(r.shadow.iter().all(|f| (0.0..=1.0).contains(f)));
        assert!(r.shadow.iter().any(|&f| f > 0.0));
        let img = r.to_image();
        assert!(
            img.layers
                .iter()
                .any(|(n, v)| n == "shadow" && v == &r.shadow)
        );
    }
}

#[test]
fn exact_render_does_not_depend_on_thread_count() {
    let mut scene = default_scene().unwrap();
    scene.width = 24;
    scene.height = 20;
    let opts = RenderOptions {
        shadows: Shadows::Exact,
        spp: 2,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&scene, opts).unwrap();
    let a = svazek::raytrace::render_with_threads(&ctx, 1, &no_progress).unwrap();
    let b = svazek::raytrace::render_with_threads(&ctx, 2, &no_progress).unwrap();
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(a.shadow, b.shadow);
}

#[test]
fn frozen_partition_refusals_fall_back_without_harm() {
    // Floor points of a 256 x 256, 4 spp exact render where the partition refused a
    // constraint (spade) on the first run: the light is then sampled for that point. Whatever
    // the partition does with them, the answer is finite and non-negative, never a panic.
    let scene = default_scene().unwrap();
    let ctx = ctx_for(&scene, Shadows::Exact, 16);
    let floor = (0..scene.polygons.len() as u32)
        .find(|&p| scene.polygons[p as usize].normal.y > 0.9)
        .unwrap();
    let (mut s, mut c, mut rng) = (Scratch::default(), RayCounts::default(), Rng::new(4, 4));
    for p in [
        DVec3::new(543.6990803054622, 0.0, 120.8401827325397),
        DVec3::new(297.667907677882, 0.0, 89.65868528695991),
    ] {
        let (e, fr) = eval(&ctx, (p, DVec3::Y, floor), &mut rng, &mut s, &mut c);
        assert!(e.is_finite() && e.min_element() >= 0.0, "{p}: {e}");
        assert!((0.0..=1.0).contains(&fr), "{p}: {fr}");
    }
    assert_eq!(c.shadow_beams, 2);
    assert!(c.shadow_fallbacks <= 2);
}

#[test]
fn cli_exact_shadows_write_the_shadow_layer() {
    let dir = std::env::temp_dir().join(format!("svazek-shadows-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("exact.exr");
    let args = [
        "svazek",
        "render",
        "--shadows",
        "exact",
        "--width",
        "12",
        "--height",
        "10",
        "--spp",
        "1",
        "-o",
        out.to_str().unwrap(),
    ];
    assert_eq!(svazek::cli::run(args), 0);
    let img = Image::read(&out).unwrap();
    let shadow = &img
        .layers
        .iter()
        .find(|(n, _)| n == "shadow")
        .expect("shadow layer")
        .1;
    assert_eq!(shadow.len(), 120);
    assert!(shadow.iter().all(|f| (0.0..=1.0).contains(f)));
    assert!(shadow.iter().any(|&f| f > 0.0));
    // A bad value is a one-line usage error, not a panic.
    assert_ne!(
        svazek::cli::run(["svazek", "render", "--shadows", "maybe"]),
        0
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A floor under a 2 x 2 light at height 2 facing down, with a 6 x 6 grey ceiling quad at
/// height `ceiling` around it (`None`: no ceiling).
fn light_in_ceiling(ceiling: Option<f64>) -> Scene {
    let eye = (DVec3::new(0.0, 1.0, -6.0), DVec3::new(0.0, 0.5, 0.0));
    let mut s = floor_and_light(eye, 8, 1.0);
    if let Some(y) = ceiling {
        s.add_polygon(&square_at(3.0, y), 0).unwrap();
    }
    s
}

/// The square of half side `r` in the plane at height `y`, centred on the y axis, normal +y.
fn square_at(r: f64, y: f64) -> [DVec3; 4] {
    let p = DVec3::new;
    [p(-r, y, -r), p(r, y, -r), p(r, y, r), p(-r, y, r)]
}

/// A 10 x 10 grey floor (polygon 0, y = 0, material 0, albedo 0.5) under a square light of
/// half side `half` at height 2 facing down (polygon 1, material 1), seen from `eye.0`
/// towards `eye.1` on `side` x `side` pixels.
fn floor_and_light(eye: (DVec3, DVec3), side: u32, half: f64) -> Scene {
    use svazek::scene::{Camera, Material};
    let cam = Camera {
        eye: eye.0,
        target: eye.1,
        up: DVec3::Y,
        fov_y_deg: 60.0,
    };
    let mut s = Scene::new(cam, side, side);
    let mut material = |emission| {
        s.add_material(Material {
            name: "m".into(),
            albedo: DVec3::splat(0.5),
            emission,
        })
    };
    let (grey, light) = (material(DVec3::ZERO), material(DVec3::ONE));
    s.add_polygon(&square_at(5.0, 0.0), grey).unwrap();
    s.add_polygon(&square_at(half, 2.0), light).unwrap();
    s
}

/// A surface in the light's own plane (a ceiling around a light set into it) does not shadow
/// it, with exact shadows as with shadow rays (which stop the ray offset short of the light);
/// exact shadows once made the whole floor black under such a ceiling. A ceiling a little
/// below the light does shadow it, both ways.
#[test]
fn a_surface_in_the_lights_plane_does_not_shadow_it() {
    let open = light_in_ceiling(None);
    let (flush, below) = (light_in_ceiling(Some(2.0)), light_in_ceiling(Some(1.999)));
    let mut c = RayCounts::default();
    for k in 0..30 {
        // Points on the floor facing up, and (k >= 20) points above it whose tilted normal
        // puts part of the light below their horizon (the light clipped by it: a second
        // code path, which once dropped the beam's far plane).
        let (q, n) = if k < 20 {
            (
                DVec3::new(-2.0 + 0.2 * k as f64, 0.0, 0.3 - 0.05 * k as f64),
                DVec3::Y,
            )
        } else {
            let a = 0.15 * (k - 20) as f64;
            let n = DVec3::new(a.cos(), 0.3, a.sin() - 0.5).normalize();
            (
                DVec3::new(
                    0.3 - 0.05 * (k - 20) as f64,
                    0.5 + 0.05 * (k - 20) as f64,
                    0.2,
                ),
                n,
            )
        };
        // Irradiance and lit fraction at q (receiver polygon 0, the floor), a fresh scratch
        // each time (its caches hold one scene's occluder lists).
        let mut at = |scene: &Scene, shadows| {
            let ctx = ctx_for(scene, shadows, 16);
            let mut s = Scratch::default();
            eval(&ctx, (q, n, 0), &mut Rng::new(k, 7), &mut s, &mut c)
        };
        for shadows in [Shadows::Exact, Shadows::Sampled] {
            let (e_open, f_open) = at(&open, shadows);
            assert!(
                e_open.x > 0.0 && f_open > 0.05,
                "point {k}, {shadows:?}: {f_open}"
            );
            if k < 20 {
                assert!((f_open - 1.0).abs() <= 1e-12, "point {k}: {f_open}");
            }
            // Under the flush ceiling: the same as without it (sampled: the same samples).
            let (e, f) = at(&flush, shadows);
            let d = (e - e_open).abs().max_element();
            assert!(
                d <= 1e-12 * e_open.x && (f - f_open).abs() <= 1e-12,
                "point {k}, {shadows:?}: {e} {f} vs {e_open} {f_open} (flush)"
            );
            let (e, f) = at(&below, shadows);
            assert!(
                f == 0.0 && e == DVec3::ZERO,
                "point {k}, {shadows:?}: {e} {f} (below)"
            );
        }
    }
}

/// A floor (polygon 0, y = 0) under a 1 x 1 light at height 2 facing down (polygon 1), with
/// occluders at height 1 from `occluders` (each a polygon), seen from above and in front:
/// 16 x 16 pixels, a pixel about 0.3 units wide at the occluders.
fn light_over_floor(occluders: &[Vec<DVec3>]) -> Scene {
    let eye = (DVec3::new(0.0, 3.0, -4.0), DVec3::new(0.0, 0.3, 0.0));
    let mut s = floor_and_light(eye, 16, 0.5);
    for o in occluders {
        s.add_polygon(o, 0).unwrap();
    }
    s
}

/// Length of [c - h, c + h] ∩ [-0.5, 0.5] (the light's extent along x or z).
fn overlap(c: f64, h: f64) -> f64 {
    ((c + h).min(0.5) - (c - h).max(-0.5)).max(0.0)
}

/// Sub-pixel occluders under exact soft shadows: (1) a square of half side 0.3 at height 1
/// tessellated into 70 x 70 cells of two triangles each (9800 triangle polygons, cells 0.0086
/// wide, 1/35 of a pixel; an umbra where |x|, |z| <= 0.1); (2) grids of 40 x 40 separate
/// squares of side 1e-3 and 1e-6, 0.015 apart (1600 convex polygons each). Closed form of
/// the unoccluded fraction at floor points q:
/// an occluder point o at height 1 shades the light's point 2 o - q, so every square's
/// shadow on the light is a square and the fraction is 1 minus their overlaps with the light
/// (disjoint: the occluders are disjoint and coplanar). Within 1e-9 (1e-12 relative to a
/// square's share for the 1e-6 grid: each of its squares hides 4e-12 of the light). The
/// irradiance agrees with 64 independent stratified runs of 64 sampled shadow rays (4
/// standard errors). Then every pixel centre of the camera's view, shaded as the point-ray
/// renderer does: on the floor the same closed form (1e-9), on an occluder's top the whole
/// light (its coplanar neighbours are edge-on). No fallback, nothing NaN.
#[test]
fn subpixel_occluders_match_the_rectangle_closed_form() {
    let p = DVec3::new;
    let sq = |x0: f64, z0: f64, x1: f64, z1: f64| {
        vec![
            p(x0, 1.0, z0),
            p(x1, 1.0, z0),
            p(x1, 1.0, z1),
            p(x0, 1.0, z1),
        ]
    };
    let (n, nt) = (40, 70);
    let half = 0.3;
    let step = 2.0 * half / f64::from(n);
    let at = |i: u32| -half + step * f64::from(i);
    let tstep = 2.0 * half / f64::from(nt);
    let tat = |i: u32| -half + tstep * f64::from(i);
    let mut tess = Vec::new();
    for i in 0..nt {
        for j in 0..nt {
            let (x0, x1, z0, z1) = (tat(i), tat(i + 1), tat(j), tat(j + 1));
            // Alternate diagonals: both orientations of shared internal edges.
            if (i + j) % 2 == 0 {
                tess.push(vec![p(x0, 1.0, z0), p(x1, 1.0, z0), p(x1, 1.0, z1)]);
                tess.push(vec![p(x0, 1.0, z0), p(x1, 1.0, z1), p(x0, 1.0, z1)]);
            } else {
                tess.push(vec![p(x0, 1.0, z0), p(x1, 1.0, z0), p(x0, 1.0, z1)]);
                tess.push(vec![p(x1, 1.0, z0), p(x1, 1.0, z1), p(x0, 1.0, z1)]);
            }
        }
    }
    let grid = |side: f64| -> Vec<Vec<DVec3>> {
        (0..n * n)
            .map(|k| {
                let (x, z) = (at(k % n) + 0.5 * step, at(k / n) + 0.5 * step);
                sq(
                    x - 0.5 * side,
                    z - 0.5 * side,
                    x + 0.5 * side,
                    z + 0.5 * side,
                )
            })
            .collect()
    };
    // (name, occluders, the squares' (centre x, centre z, half side) for the closed form)
    type Case = (String, Vec<Vec<DVec3>>, Vec<(f64, f64, f64)>);
    let mut cases: Vec<Case> = vec![("tessellated".into(), tess, vec![(0.0, 0.0, half)])];
    for side in [1e-3, 1e-6] {
        let squares = (0..n * n)
            .map(|k| (at(k % n) + 0.5 * step, at(k / n) + 0.5 * step, 0.5 * side))
            .collect();
        cases.push((format!("grid of {side:e} squares"), grid(side), squares));
    }
    for (name, occ, squares) in &cases {
        let scene = light_over_floor(occ);
        assert_eq!(scene.stats.degenerate_faces, 0, "{name}");
        let exact = ctx_for(&scene, Shadows::Exact, 1);
        let sampled = ctx_for(&scene, Shadows::Sampled, 64);
        let (mut sx, mut ss) = (Scratch::default(), Scratch::default());
        let (mut cx, mut cs) = (RayCounts::default(), RayCounts::default());
        let mut rng = Rng::new(5, 5);
        let (mut worst, mut kinds) = (0.0f64, [0usize; 3]);
        let t0 = std::time::Instant::now();
        for k in 0..16 {
            let x = -0.75 + 0.1 * f64::from(k);
            let q = p(x, 0.0, 0.6 * x + 0.03);
            let (e, fr) = eval(&exact, (q, DVec3::Y, 0), &mut rng, &mut sx, &mut cx);
            assert!(e.is_finite() && fr.is_finite(), "{name}, {q}: {e} {fr}");
            // Shadow of the square (cx, cz, h) on the light: centre 2 (cx, cz) - q, half 2 h.
            let hidden: f64 = squares
                .iter()
                .map(|&(sx, sz, h)| {
                    overlap(2.0 * sx - q.x, 2.0 * h) * overlap(2.0 * sz - q.z, 2.0 * h)
                })
                .sum();
            let want = 1.0 - hidden;
            worst = worst.max((fr - want).abs());
            assert!(
                (fr - want).abs() <= 1e-9,
                "{name}, point {q}: fraction {fr} vs closed form {want}"
            );
            if name.contains("e-6") {
                // Each square's share is 4e-12: they are all counted.
                assert!(
                    (fr - want).abs() <= 1e-3 * hidden,
                    "{name}, {q}: {fr} vs {want}"
                );
            }
            let runs: Vec<f64> = (0..64)
                .map(|r| {
                    let mut rr = Rng::new(mix64(k as u64 * 1000 + r), 9);
                    eval(&sampled, (q, DVec3::Y, 0), &mut rr, &mut ss, &mut cs)
                        .0
                        .x
                })
                .collect();
            let (m, se) = mean_se(&runs);
            assert!(
                (e.x - m).abs() <= 4.0 * se + 1e-6 * m.abs().max(e.x.abs()) + 1e-12,
                "{name}, point {q}: exact {} vs sampled {m} +- {se}",
                e.x
            );
            kinds[if fr < 1e-9 {
                0
            } else if fr < 1.0 - 1e-9 {
                1
            } else {
                2
            }] += 1;
        }
        eprintln!(
            "{name}: worst fraction error {worst:e}, points umbra/penumbra/lit {kinds:?}, {:?}, counts {cx:?}",
            t0.elapsed()
        );
        assert!(kinds[1] >= 4, "{name}: {kinds:?}");
        assert_eq!(cx.shadow_fallbacks, 0, "{name}: {cx:?}");
        assert!(cx.shadow_partitions >= 8, "{name}: {cx:?}");

        // The pixel centres, as the point-ray renderer with exact shadows shades them.
        let hidden_at = |q: DVec3| -> f64 {
            squares
                .iter()
                .map(|&(sx, sz, h)| {
                    overlap(2.0 * sx - q.x, 2.0 * h) * overlap(2.0 * sz - q.z, 2.0 * h)
                })
                .sum()
        };
        let on_occluder = |q: DVec3| {
            squares
                .iter()
                .any(|&(sx, sz, h)| (q.x - sx).abs() < h && (q.z - sz).abs() < h)
        };
        let (mut counts, mut px, mut worst) = (RayCounts::default(), [0usize; 3], 0.0f64);
        let t0 = std::time::Instant::now();
        for j in 0..scene.height {
            for i in 0..scene.width {
                let (x, y) = (f64::from(i) + 0.5, f64::from(j) + 0.5);
                let ray = exact.frame.primary_ray(x, y);
                let plane = |h: f64| ray.origin + ray.dir * ((h - ray.origin.y) / ray.dir.y);
                let (q2, q1, q0) = (plane(2.0), plane(1.0), plane(0.0));
                let want = if q2.x.abs() <= 0.5 && q2.z.abs() <= 0.5 {
                    continue; // the light's back
                } else if on_occluder(q1) {
                    px[2] += 1;
                    1.0
                } else if q0.x.abs() < 5.0 && q0.z.abs() < 5.0 {
                    1.0 - hidden_at(q0)
                } else {
                    continue;
                };
                sx.lit_area = 0.0;
                sx.light_area = 0.0;
                let l = trace_film_point(&exact, x, y, &mut rng, &mut sx, &mut counts);
                assert!(
                    l.is_finite() && sx.light_area > 0.0,
                    "{name}, pixel ({i}, {j})"
                );
                let fr = sx.lit_area / sx.light_area;
                worst = worst.max((fr - want).abs());
                assert!(
                    (fr - want).abs() <= 1e-9,
                    "{name}, pixel ({i}, {j}): fraction {fr} vs closed form {want}"
                );
                if !on_occluder(q1) {
                    px[usize::from(want > 0.0 && want < 1.0)] += 1;
                }
            }
        }
        eprintln!(
            "{name}: pixel centres: worst {worst:e}, floor {} (penumbra {}), occluder {}, {:?}, counts {counts:?}",
            px[0] + px[1],
            px[1],
            px[2],
            t0.elapsed()
        );
        assert!(px[1] >= 10, "{name}: {px:?}");
        if name == "tessellated" {
            assert!(px[2] >= 1, "{name}: {px:?}");
        }
        assert_eq!(counts.shadow_fallbacks, 0, "{name}: {counts:?}");
    }
}

/// The six faces of the box `[lo, hi]` as vertex loops over 8 shared vertices (indices into
/// `corners(lo, hi)`), wound outward; `n` cuts each face into n x n quads (shared vertices,
/// so the mesh stays closed).
fn box_faces(
    s: &mut Scene,
    lo: DVec3,
    hi: DVec3,
    n: usize,
    mat: u32,
    inward: bool,
    skip_top: bool,
) {
    use std::collections::HashMap;
    let mut ids: HashMap<[i64; 3], u32> = HashMap::new();
    let mut vid = |s: &mut Scene, g: [i64; 3]| -> u32 {
        *ids.entry(g).or_insert_with(|| {
            let f = |k: usize| lo[k] + (hi[k] - lo[k]) * g[k] as f64 / n as f64;
            s.positions.push(DVec3::new(f(0), f(1), f(2)));
            (s.positions.len() - 1) as u32
        })
    };
    let n = n as i64;
    // (fixed axis, its grid value, the two running axes in the order that winds outward)
    let faces = [
        (0, 0, 2, 1),
        (0, n, 1, 2),
        (1, 0, 0, 2),
        (1, n, 2, 0),
        (2, 0, 1, 0),
        (2, n, 0, 1),
    ];
    for &(k, v, a, b) in &faces {
        if skip_top && k == 1 && v == n {
            continue;
        }
        for i in 0..n {
            for j in 0..n {
                let g = |di: i64, dj: i64| {
                    let mut q = [0i64; 3];
                    q[k] = v;
                    q[a] = i + di;
                    q[b] = j + dj;
                    q
                };
                let mut loop_ = [g(0, 0), g(1, 0), g(1, 1), g(0, 1)].map(|q| vid(s, q));
                if inward {
                    loop_.reverse();
                }
                s.add_polygon_indexed(&loop_, mat).unwrap();
            }
        }
    }
}

/// The unoccluded fraction of the light (y = 2, |x|, |z| <= 0.5) from floor point `q` past
/// the box `[lo, hi]` (a solid box: its faces block whichever way they are wound), by
/// stratified sampling of the light with a slab test per sample, independent of the
/// occlusion code: (fraction, its standard deviation bound 1 / (2 sqrt N)).
fn box_fraction_sampled(q: DVec3, lo: DVec3, hi: DVec3, side: u32) -> (f64, f64) {
    let mut rng = Rng::new(77, 7);
    let mut lit = 0u32;
    for i in 0..side {
        for j in 0..side {
            let (u, v) = (rng.next_f64(), rng.next_f64());
            let x = DVec3::new(
                -0.5 + (f64::from(i) + u) / f64::from(side),
                2.0,
                -0.5 + (f64::from(j) + v) / f64::from(side),
            );
            let d = x - q;
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            for k in 0..3 {
                if d[k] == 0.0 {
                    if q[k] < lo[k] || q[k] > hi[k] {
                        t1 = -1.0;
                    }
                    continue;
                }
                let (a, b) = ((lo[k] - q[k]) / d[k], (hi[k] - q[k]) / d[k]);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
            if t0 > t1 {
                lit += 1;
            }
        }
    }
    let n = f64::from(side * side);
    (f64::from(lit) / n, 0.5 / n.sqrt())
}

/// Closed meshes (`svazek::shadow::Solids`): a floor point outside a closed mesh's box drops the
/// mesh's facets facing away from it. The answer must not change: boxes tessellated into 1..4 x 4
/// quads per face, wound outward and inward, a box without its top (not closed, so nothing is
/// dropped), a box the floor passes through (points inside it keep every facet and see nothing of
/// the light through its top) and one around the light's middle (its far half lies beyond the
/// light: the half that faces the point is the one that blocks). Against the same computation with
/// no solids (1e-12) and against sampled slab tests (4 standard deviations).
#[test]
fn closed_meshes_drop_their_far_facets_and_keep_the_answer() {
    use svazek::shadow::Solids;
    let p = DVec3::new;
    for (name, lo, hi, n, inward, open, solids) in [
        (
            "closed",
            p(-0.25, 0.8, -0.2),
            p(0.25, 1.2, 0.3),
            1,
            false,
            false,
            1,
        ),
        (
            "tessellated",
            p(-0.25, 0.8, -0.2),
            p(0.25, 1.2, 0.3),
            4,
            false,
            false,
            1,
        ),
        (
            "inward",
            p(-0.25, 0.8, -0.2),
            p(0.25, 1.2, 0.3),
            3,
            true,
            false,
            1,
        ),
        (
            "open top",
            p(-0.25, 0.8, -0.2),
            p(0.25, 1.2, 0.3),
            2,
            false,
            true,
            0,
        ),
        (
            "through the floor",
            p(-0.3, -0.2, -0.3),
            p(0.3, 0.4, 0.3),
            2,
            false,
            false,
            1,
        ),
        // the light's middle inside the box: the box's far half lies beyond the light, so
        // only its near half blocks (dropping the wrong half would show here)
        (
            "around the light",
            p(-0.2, 1.6, -0.15),
            p(0.25, 2.4, 0.2),
            2,
            false,
            false,
            1,
        ),
    ] {
        let mut scene = light_over_floor(&[]);
        let grey = 0;
        box_faces(&mut scene, lo, hi, n, grey, inward, open);
        let with = ctx_for(&scene, Shadows::Exact, 1);
        assert_eq!(with.solids.len(), solids, "{name}");
        let mut without = ctx_for(&scene, Shadows::Exact, 1);
        without.solids = Solids::none();
        let (mut s1, mut s2) = (Scratch::default(), Scratch::default());
        let (mut c1, mut c2) = (RayCounts::default(), RayCounts::default());
        let mut rng = Rng::new(3, 3);
        for k in 0..24 {
            // (off the boxes' faces: a point on a face is not shadowed by it, as shadow rays
            // start the ray offset away, which the slab test would not know)
            let x = -1.17 + 0.1 * f64::from(k);
            let q = p(x, 0.0, 0.35 * x - 0.05);
            let (e1, f1) = eval(&with, (q, DVec3::Y, 0), &mut rng, &mut s1, &mut c1);
            let (e2, f2) = eval(&without, (q, DVec3::Y, 0), &mut rng, &mut s2, &mut c2);
            assert!(
                (f1 - f2).abs() <= 1e-12
                    && (e1 - e2).abs().max_element() <= 1e-12 * e2.max_element().max(1e-300),
                "{name}, {q}: {f1} vs {f2} without solids"
            );
            let (want, sd) = box_fraction_sampled(q, lo, hi, 128);
            assert!(
                (f1 - want).abs() <= 4.0 * sd,
                "{name}, {q}: exact {f1}, sampled {want} (sd {sd})"
            );
            // The culling is at work: from a point outside a closed box some facets face
            // away (about half of them), from inside or for the open box none.
            let away = (2..scene.polygons.len() as u32)
                .filter(|&f| {
                    let v: Vec<DVec3> = scene.polygon_positions(f).collect();
                    with.solids.faces_away(f, &v, q, Some(0), with.offset)
                })
                .count();
            let outside = (0..3).any(|k| q[k] < lo[k] || q[k] > hi[k]);
            assert_eq!(
                away > 0,
                outside && solids == 1,
                "{name}, {q}: {away} facets face away"
            );
            if name == "through the floor" && q.x.abs() < 0.3 && q.z.abs() < 0.3 {
                assert_eq!(f1, 0.0, "{name}, {q}: inside the box");
            }
        }
        assert_eq!(c1.shadow_fallbacks + c2.shadow_fallbacks, 0, "{name}");
    }
}

/// A closed room (a box of 6 quads, either winding) under a light outside it, seen from
/// inside: everything is black. Found by an independent review of the closed-mesh culling:
/// a point on the room's floor rounded a few ulps out of the room's box culled the ceiling
/// (facing away from it) while the floor itself, the receiver, never occludes, so the light
/// shone in (561 of 1024 pixels of a point-ray render lit, every pixel of a beam render).
/// Checked at such a point (exactly 0 lit) and on whole renders (every pixel 0) with every
/// method.
#[test]
fn a_closed_room_keeps_a_light_outside_dark() {
    use svazek::scene::Camera;
    use svazek::shading::Method;
    use svazek::shadow::Solids;
    let p = DVec3::new;
    let (lo, hi) = (p(-1.1, 0.1, -1.3), p(1.3, 1.7, 1.1));
    for inward in [false, true] {
        let mut scene = light_over_floor(&[]);
        scene.camera = Camera {
            eye: p(0.1, 1.0, -0.3),
            target: p(0.05, 0.1, 0.2),
            up: DVec3::Y,
            fov_y_deg: 90.0,
        };
        box_faces(&mut scene, lo, hi, 1, 0, inward, false);
        let ctx = ctx_for(&scene, Shadows::Exact, 1);
        assert_eq!(ctx.solids.len(), 1);
        // The room's floor: the polygon in the plane y = lo.y.
        let floor = (0..scene.polygons.len() as u32)
            .find(|&f| scene.polygon_positions(f).all(|v| v.y == lo.y))
            .unwrap();
        let q = p(0.2, lo.y.next_down(), 0.1);
        let (mut s, mut c, mut rng) = (Scratch::default(), RayCounts::default(), Rng::new(1, 1));
        let (e, f) = eval(&ctx, (q, DVec3::Y, floor), &mut rng, &mut s, &mut c);
        assert_eq!(
            (e, f),
            (DVec3::ZERO, 0.0),
            "inward {inward}: the room's floor is lit"
        );
        for method in [Method::Ray, Method::Beam, Method::Cone] {
            let opts = RenderOptions {
                method,
                shadows: Shadows::Exact,
                spp: 4,
                ..RenderOptions::default()
            };
            let mut ctx = RenderContext::new(&scene, opts).unwrap();
            let lit = |ctx: &RenderContext| {
                let img = svazek::render(ctx, &no_progress);
                img.rgb
                    .iter()
                    .filter(|px| px.iter().any(|&v| v != 0.0))
                    .count()
            };
            assert_eq!(lit(&ctx), 0, "inward {inward}, {method:?}: lit pixels");
            ctx.solids = Solids::none();
            assert_eq!(
                lit(&ctx),
                0,
                "inward {inward}, {method:?}: lit without solids"
            );
        }
    }
}

/// A 10 x 10 grey floor (polygon 0, y = 0) lit by the emissive polygon `light` (radiance 1,
/// polygon 1), with grey `occluders` after it, seen from above the floor (8 x 8 pixels).
fn lit_floor(light: &[DVec3], occluders: &[Vec<DVec3>]) -> Scene {
    use svazek::scene::{Camera, Material};
    let cam = Camera {
        eye: DVec3::new(0.0, 3.0, -4.0),
        target: DVec3::new(0.0, 0.3, 0.0),
        up: DVec3::Y,
        fov_y_deg: 60.0,
    };
    let mut s = Scene::new(cam, 8, 8);
    let grey = s.add_material(Material {
        name: "grey".into(),
        albedo: DVec3::splat(0.5),
        emission: DVec3::ZERO,
    });
    let lm = s.add_material(Material {
        name: "light".into(),
        albedo: DVec3::splat(0.5),
        emission: DVec3::ONE,
    });
    s.add_polygon(&square_at(5.0, 0.0), grey).unwrap();
    s.add_polygon(light, lm).unwrap();
    for o in occluders {
        s.add_polygon(o, grey).unwrap();
    }
    s
}

/// Concave area lights (documented as allowed) are exact: split into convex pieces whose
/// shadow beams add up. An L over the floor, unoccluded, against Lambert's closed form for the
/// L; behind a square occluder parallel to it, against Lambert of the L minus its part hidden
/// behind the occluder's shadow (the occluder projected from the point onto the light's plane:
/// a rectangle, cut from each of the L's two rectangles in closed form); a ten-pointed star
/// against Lambert; all within 1e-12 of the unoccluded value, no fallback. Sampled shadows
/// (16 384 light samples) within 2 % of it. (Concave lights once gave no light at all with
/// exact shadows, then were sampled.)
#[test]
fn a_concave_area_light_is_exact_in_convex_pieces() {
    let lambert = |q: DVec3, poly: &[DVec3]| beams::irradiance::lambert(q, DVec3::Y, poly);
    // A rectangle at height 2 in the winding of `square_at` (facing down).
    let rect = |x0: f64, x1: f64, z0: f64, z1: f64| {
        let p = |x: f64, z: f64| DVec3::new(x, 2.0, z);
        [p(x0, z0), p(x1, z0), p(x1, z1), p(x0, z1)]
    };
    let p = |x: f64, z: f64| DVec3::new(x, 2.0, z);
    let l = vec![
        p(-0.5, -0.5),
        p(0.5, -0.5),
        p(0.5, 0.0),
        p(0.0, 0.0),
        p(0.0, 0.5),
        p(-0.5, 0.5),
    ];
    // The L's two rectangles: [-0.5, 0.5] x [-0.5, 0] and [-0.5, 0] x [0, 0.5].
    let l_rects = [(-0.5, 0.5, -0.5, 0.0), (-0.5, 0.0, 0.0, 0.5)];
    let star: Vec<DVec3> = (0..20)
        .map(|k| {
            let a = std::f64::consts::PI * f64::from(k) / 10.0;
            let r = if k % 2 == 0 { 0.6 } else { 0.25 };
            p(r * a.cos(), r * a.sin())
        })
        .collect();
    // The occluder at height 1: x in [-0.1, 0.7], z in [-0.3, 0.2].
    let occ = (-0.1, 0.7, -0.3, 0.2);
    let scene = |light: &[DVec3], occluded: bool| {
        let o = rect(occ.0, occ.1, occ.2, occ.3)
            .map(|v| v - DVec3::Y)
            .to_vec();
        lit_floor(
            light,
            if occluded {
                std::slice::from_ref(&o)
            } else {
                &[]
            },
        )
    };
    let points: Vec<DVec3> = (0..12)
        .map(|k| DVec3::new(-1.5 + 0.25 * f64::from(k), 0.0, 0.7 - 0.1 * f64::from(k)))
        .collect();
    let mut hidden_somewhere = 0;
    for (name, light, occluded) in [
        ("L", &l, false),
        ("L behind the occluder", &l, true),
        ("star", &star, false),
    ] {
        let s = scene(light, occluded);
        for (k, &q) in points.iter().enumerate() {
            let mut want = lambert(q, light);
            if occluded {
                // The occluder's shadow on the light's plane (y = 2) seen from q (y = 0): its
                // corners pushed to twice their height.
                let proj = |x: f64, qx: f64| qx + 2.0 * (x - qx);
                let (x0, x1) = (proj(occ.0, q.x), proj(occ.1, q.x));
                let (z0, z1) = (proj(occ.2, q.z), proj(occ.3, q.z));
                for &(a0, a1, b0, b1) in &l_rects {
                    let (u0, u1, v0, v1) = (
                        f64::max(a0, x0),
                        f64::min(a1, x1),
                        f64::max(b0, z0),
                        f64::min(b1, z1),
                    );
                    if u0 < u1 && v0 < v1 {
                        want -= lambert(q, &rect(u0, u1, v0, v1));
                        hidden_somewhere += 1;
                    }
                }
            }
            // Errors are measured against the unoccluded value (umbra points have none).
            let full = lambert(q, light);
            assert!(full > 0.005, "{name}, point {k}: {full}");
            for shadows in [Shadows::Exact, Shadows::Sampled] {
                let ctx = ctx_for(&s, shadows, 1 << 14);
                let mut c = RayCounts::default();
                let (e, _) = eval(
                    &ctx,
                    (q, DVec3::Y, 0),
                    &mut Rng::new(k as u64, 3),
                    &mut Scratch::default(),
                    &mut c,
                );
                let tol = if shadows == Shadows::Exact {
                    1e-12
                } else {
                    0.02
                };
                assert!(
                    (e.x - want).abs() <= tol * full,
                    "{name}, point {k}, {shadows:?}: {} against {want}",
                    e.x
                );
                if shadows == Shadows::Exact {
                    assert_eq!(c.shadow_fallbacks, 0, "{name}, point {k}");
                    assert!(
                        c.shadow_beams >= 2,
                        "{name}, point {k}: one beam for a concave light"
                    );
                }
            }
        }
    }
    assert!(
        hidden_somewhere >= 8,
        "the occluder must hide part of the L: {hidden_somewhere}"
    );
}

/// A self-crossing area light (a pentagram) emits from its region by the nonzero winding
/// rule, the filled star, whichever vertex its loop starts at: exact shadows (its partition's
/// convex pieces, no fallback) against Lambert's closed form of the star as a simple 10-gon
/// (1e-12); behind an occluder against the exact shadow of that 10-gon as the light (1e-12;
/// concave lights are checked against quadrature above) and against grid quadrature of the
/// pentagram's nonzero-winding region (4800^2 cells, 1e-3 of the unoccluded value: at 1200^2
/// the quadrature itself was off by 2e-3); sampled shadows (16 384 light samples over the
/// partition's triangles) within 2 % of Lambert. The loader counts it as non-simple and emissive, and as
/// partitioned. Before, ear clipping's two triangles covered 0.18 outside the star and gave
/// 0.0955 .. 0.0824 at (-1, 0, 0.3) by start vertex, against 0.0616.
#[test]
fn a_self_crossing_light_emits_from_its_nonzero_winding_region() {
    use std::f64::consts::{PI, TAU};
    let (big_r, r) = (0.6, 0.6 * (0.4 * PI).cos() / (0.2 * PI).cos());
    let star10: Vec<DVec3> = (0..10)
        .map(|k| {
            let a = TAU * f64::from(k) / 10.0;
            let rr = if k % 2 == 0 { big_r } else { r };
            at2(rr * a.cos(), rr * a.sin())
        })
        .collect();
    let occ = (-0.3, 0.2, -0.25, 0.15);
    let o = vec![
        DVec3::new(occ.0, 1.0, occ.2),
        DVec3::new(occ.1, 1.0, occ.2),
        DVec3::new(occ.1, 1.0, occ.3),
        DVec3::new(occ.0, 1.0, occ.3),
    ];
    let points = [
        DVec3::new(-1.0, 0.0, 0.3),
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.3, 0.0, -0.4),
        DVec3::new(1.2, 0.0, 0.9),
    ];
    let explicit = lit_floor(&star10, std::slice::from_ref(&o));
    let pentagram: Vec<DVec3> = (0..5)
        .map(|k| {
            let a = TAU * f64::from(2 * k) / 5.0;
            at2(big_r * a.cos(), big_r * a.sin())
        })
        .collect();
    let hidden: Vec<(f64, f64)> = points
        .iter()
        .enumerate()
        .map(|(k, &q)| {
            let (e, c) = floor_irradiance(&explicit, Shadows::Exact, 1, q, k as u64);
            assert_eq!(c.shadow_fallbacks, 0);
            (e, quadrature(&pentagram, q, Some(occ), 4800).0)
        })
        .collect();
    for start in 0..5u32 {
        let star: Vec<DVec3> = (0..5)
            .map(|k| {
                let a = TAU * f64::from(2 * (k + start)) / 5.0;
                at2(big_r * a.cos(), big_r * a.sin())
            })
            .collect();
        let open = lit_floor(&star, &[]);
        let st = &open.stats;
        assert_eq!(
            (
                st.non_simple_faces,
                st.non_simple_lights,
                st.unpartitioned_faces
            ),
            (1, 1, 0),
            "start {start}"
        );
        let shadowed = lit_floor(&star, std::slice::from_ref(&o));
        for (k, &q) in points.iter().enumerate() {
            let want = beams::irradiance::lambert(q, DVec3::Y, &star10);
            let (e, c) = floor_irradiance(&open, Shadows::Exact, 1, q, k as u64);
            assert!(
                (e - want).abs() <= 1e-12 * want,
                "start {start}, point {k}: {e} vs {want}"
            );
            assert_eq!(c.shadow_fallbacks, 0, "start {start}, point {k}");
            let (e, _) = floor_irradiance(&open, Shadows::Sampled, 16_384, q, k as u64);
            assert!(
                (e - want).abs() <= 0.02 * want,
                "sampled, start {start}, point {k}: {e} vs {want}"
            );
            let (e, c) = floor_irradiance(&shadowed, Shadows::Exact, 1, q, k as u64);
            let (ten, quad) = hidden[k];
            assert!(
                (e - ten).abs() <= 1e-12 * want && (e - quad).abs() <= 1e-3 * want,
                "occluded, start {start}, point {k}: {e} vs {ten} (10-gon), {quad} (quadrature)"
            );
            assert_eq!(c.shadow_fallbacks, 0, "occluded, start {start}, point {k}");
        }
    }
}

/// An area light of many vertices (a 64-gon disk; the coherence culler then takes its side
/// axes from a bounding octagon, not from the 64 edges) behind square occluders of several
/// sizes and places, some over the disk's rim: exact shadows against Lambert of the disk minus
/// the part hidden behind each occluder's shadow (the occluder projected from the point onto
/// the light's plane, a rectangle, clipped against the disk in closed form), 1e-12 of the
/// unoccluded value, at points over a grid under and around the light (penumbra, umbra and
/// lit), no fallback.
#[test]
fn a_light_of_many_vertices_is_exact_behind_occluders() {
    use beams::poly::clip_convex;
    use glam::DVec2;
    let n = 64;
    // Counter-clockwise in (x, z): facing down; at height 2.
    let disk2: Vec<DVec2> = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * f64::from(k) / f64::from(n);
            DVec2::new(0.5 * a.cos(), 0.5 * a.sin())
        })
        .collect();
    let lift =
        |q: &[DVec2], y: f64| -> Vec<DVec3> { q.iter().map(|v| DVec3::new(v.x, y, v.y)).collect() };
    let rect2 = |x0: f64, x1: f64, z0: f64, z1: f64| {
        vec![
            DVec2::new(x0, z0),
            DVec2::new(x1, z0),
            DVec2::new(x1, z1),
            DVec2::new(x0, z1),
        ]
    };
    let (mut penumbra, mut umbra) = (0, 0);
    // Occluders at height 1: a large one (umbra under it), one over the rim in the
    // octagon's corner direction (45 degrees), a thin strip across.
    for occ in [
        (-0.4, 0.8, -0.35, 0.4),
        (0.2, 0.45, 0.2, 0.45),
        (-0.6, 0.6, -0.02, 0.01),
    ] {
        let light = lift(&disk2, 2.0);
        let s = lit_floor(&light, &[lift(&rect2(occ.0, occ.1, occ.2, occ.3), 1.0)]);
        let ctx = ctx_for(&s, Shadows::Exact, 1);
        let mut scratch = Scratch::default();
        for i in 0..13 {
            for j in 0..13 {
                let q = DVec3::new(-1.2 + 0.2 * f64::from(i), 0.0, -1.2 + 0.2 * f64::from(j));
                let full = beams::irradiance::lambert(q, DVec3::Y, &light);
                // The occluder's shadow on the light's plane seen from q: corners pushed to
                // twice their height.
                let pr = |x: f64, qx: f64| qx + 2.0 * (x - qx);
                let shadow = rect2(
                    pr(occ.0, q.x),
                    pr(occ.1, q.x),
                    pr(occ.2, q.z),
                    pr(occ.3, q.z),
                );
                let hidden = clip_convex(&disk2, &shadow);
                let want = if hidden.len() >= 3 {
                    full - beams::irradiance::lambert(q, DVec3::Y, &lift(&hidden, 2.0))
                } else {
                    full
                };
                let mut c = RayCounts::default();
                let (e, _) = eval(
                    &ctx,
                    (q, DVec3::Y, 0),
                    &mut Rng::new(1, 1),
                    &mut scratch,
                    &mut c,
                );
                assert!(
                    (e.x - want).abs() <= 1e-12 * full,
                    "occluder {occ:?}, point {q}: {} against {want} (unoccluded {full})",
                    e.x
                );
                assert_eq!(c.shadow_fallbacks, 0);
                penumbra += usize::from(want > 1e-3 * full && want < 0.999 * full);
                umbra += usize::from(want <= 1e-12 * full);
            }
        }
    }
    assert!(
        penumbra >= 30 && umbra >= 3,
        "penumbra {penumbra}, umbra {umbra}"
    );
}

// ---- concave lights of awkward shapes (tests of an independent review, 2026-12-13) ----

/// Irradiance (red channel) at floor point `q` (normal +y) and the counts.
fn floor_irradiance(
    s: &Scene,
    shadows: Shadows,
    light_samples: u32,
    q: DVec3,
    seed: u64,
) -> (f64, RayCounts) {
    let opts = RenderOptions {
        shadows,
        light_samples,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(s, opts).unwrap();
    let mut c = RayCounts::default();
    let e = irradiance(
        &ctx,
        q,
        DVec3::Y,
        Some(0),
        &mut Rng::new(seed, 3),
        &mut Scratch::default(),
        &mut c,
    );
    assert!(e.is_finite());
    (e.x, c)
}

/// Winding number of (x, z) about the loop `poly` (projected on y).
fn winding(x: f64, z: f64, poly: &[DVec3]) -> i32 {
    let mut w = 0;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let side = (b.x - a.x) * (z - a.z) - (b.z - a.z) * (x - a.x);
        if a.z <= z {
            if b.z > z && side > 0.0 {
                w += 1;
            }
        } else if b.z <= z && side < 0.0 {
            w -= 1;
        }
    }
    w
}

/// Midpoint-grid quadrature (`nc` x `nc` cells over the light's box) of `cos cos / r^2` over
/// the light (in the plane y = 2, facing down) at floor point `q`, over the cells where
/// `keep(winding)`, with the cells hidden by the rectangle `occ` (x0, x1, z0, z1) at height 1
/// left out. Returns (nonzero-winding fill, even-odd fill).
fn quadrature(
    light: &[DVec3],
    q: DVec3,
    occ: Option<(f64, f64, f64, f64)>,
    nc: usize,
) -> (f64, f64) {
    let (lo, hi) = light.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), &v| (lo.min(v), hi.max(v)),
    );
    let (dx, dz) = ((hi.x - lo.x) / nc as f64, (hi.z - lo.z) / nc as f64);
    let (mut nonzero, mut even_odd) = (0.0, 0.0);
    for i in 0..nc {
        for j in 0..nc {
            let (x, z) = (lo.x + (i as f64 + 0.5) * dx, lo.z + (j as f64 + 0.5) * dz);
            let w = winding(x, z, light);
            if w == 0 {
                continue;
            }
            if let Some((x0, x1, z0, z1)) = occ {
                let (mx, mz) = ((x + q.x) / 2.0, (z + q.z) / 2.0);
                if mx > x0 && mx < x1 && mz > z0 && mz < z1 {
                    continue;
                }
            }
            let v = DVec3::new(x, 2.0, z) - q;
            let r2 = v.length_squared();
            let t = (v.y / r2.sqrt()) * (v.y / r2.sqrt()) / r2 * dx * dz;
            nonzero += t;
            if w % 2 != 0 {
                even_odd += t;
            }
        }
    }
    (nonzero, even_odd)
}

/// A point of the light plane y = 2.
fn at2(x: f64, z: f64) -> DVec3 {
    DVec3::new(x, 2.0, z)
}

/// A comb of 20 teeth 0.025 wide (80 vertices, concave), at height 2.
fn comb_light() -> Vec<DVec3> {
    let mut comb = vec![at2(-0.5, -0.5), at2(0.5, -0.5)];
    for k in (0..20).rev() {
        let x = -0.5 + 0.05 * f64::from(k);
        comb.extend([
            at2(x + 0.05, 0.5),
            at2(x + 0.025, 0.5),
            at2(x + 0.025, -0.3),
            at2(x, -0.3),
        ]);
    }
    comb.pop();
    comb.push(at2(-0.5, 0.5));
    comb
}

/// A square light with a square hole reached by a slit (a weakly simple loop: the slit's two
/// edges coincide), at height 2.
fn keyhole_light() -> Vec<DVec3> {
    [
        (-0.5, -0.5),
        (0.5, -0.5),
        (0.5, 0.5),
        (-0.5, 0.5),
        (-0.5, 0.0),
        (-0.2, 0.0),
        (-0.2, 0.2),
        (0.2, 0.2),
        (0.2, -0.2),
        (-0.2, -0.2),
        (-0.2, 0.0),
        (-0.5, 0.0),
    ]
    .map(|(x, z)| at2(x, z))
    .to_vec()
}

fn floor_points() -> Vec<DVec3> {
    (0..8)
        .map(|k| DVec3::new(-1.2 + 0.3 * f64::from(k), 0.0, 0.5 - 0.13 * f64::from(k)))
        .collect()
}

/// Concave (simple or weakly simple) lights of awkward loops, unoccluded, against Lambert's
/// closed form of the loop (1e-12 of it, no fallback): an L with two copies of every vertex
/// and two collinear vertices on every edge, a keyhole (a square with a square hole reached
/// by a slit, the slit's two edges coincident), two squares touching at a vertex (the loop
/// passes through it twice), a comb of 20 teeth.
#[test]
fn awkward_concave_lights_are_exact() {
    let l = [
        at2(-0.5, -0.5),
        at2(0.5, -0.5),
        at2(0.5, 0.0),
        at2(0.0, 0.0),
        at2(0.0, 0.5),
        at2(-0.5, 0.5),
    ];
    let mut dup_collinear = Vec::new();
    for i in 0..l.len() {
        let (a, b) = (l[i], l[(i + 1) % l.len()]);
        dup_collinear.extend([a, a, a.lerp(b, 0.3), a.lerp(b, 0.7)]);
    }
    let keyhole = keyhole_light();
    let touching = vec![
        at2(-0.5, -0.5),
        at2(0.0, -0.5),
        at2(0.0, 0.0),
        at2(0.5, 0.0),
        at2(0.5, 0.5),
        at2(0.0, 0.5),
        at2(0.0, 0.0),
        at2(-0.5, 0.0),
    ];
    let comb = comb_light();
    for (name, light) in [
        ("L, duplicated and collinear vertices", &dup_collinear),
        ("keyhole", &keyhole),
        ("touching at a vertex", &touching),
        ("comb", &comb),
    ] {
        let s = lit_floor(light, &[]);
        for (k, &q) in floor_points().iter().enumerate() {
            let want = beams::irradiance::lambert(q, DVec3::Y, light);
            assert!(want > 1e-3, "{name}, point {k}");
            let (e, c) = floor_irradiance(&s, Shadows::Exact, 1, q, k as u64);
            assert!(
                (e - want).abs() <= 1e-12 * want,
                "{name}, point {k}: {e} vs {want}"
            );
            assert_eq!(c.shadow_fallbacks, 0, "{name}, point {k}");
        }
    }
}

/// Concave lights behind an occluder (a comb of 20 teeth, 59 convex pieces; a keyhole)
/// against grid quadrature of the visible part (1200^2 cells, 1e-3 of the unoccluded value),
/// no fallback (agreement about 1e-6).
#[test]
fn occluded_concave_lights_match_quadrature() {
    let comb = comb_light();
    let keyhole = keyhole_light();
    for (name, light, occ) in [
        ("comb", &comb, (-0.2, 0.5, -0.3, 0.1)),
        ("keyhole", &keyhole, (-0.3, 0.1, -0.35, 0.05)),
    ] {
        let (x0, x1, z0, z1) = occ;
        let o = vec![
            DVec3::new(x0, 1.0, z0),
            DVec3::new(x1, 1.0, z0),
            DVec3::new(x1, 1.0, z1),
            DVec3::new(x0, 1.0, z1),
        ];
        let s = lit_floor(light, &[o]);
        for k in 0..5 {
            let q = DVec3::new(-1.0 + 0.4 * f64::from(k), 0.0, 0.3 - 0.2 * f64::from(k));
            let full = beams::irradiance::lambert(q, DVec3::Y, light);
            let (want, _) = quadrature(light, q, Some(occ), 1200);
            let (e, c) = floor_irradiance(&s, Shadows::Exact, 1, q, k as u64);
            assert!(
                (e - want).abs() <= 1e-3 * full,
                "{name}, point {k}: {e} vs {want}"
            );
            assert_eq!(c.shadow_fallbacks, 0, "{name}, point {k}");
        }
    }
}

// ---- self-crossing lights an independent review found refused (2026-12-13) ----------------

/// Light in the plane y = 1 from (x, z); CCW in (x, z) emits down (-y).
fn at1(x: f64, z: f64) -> DVec3 {
    DVec3::new(x, 1.0, z)
}

/// Both lobes as triangles wound to emit down; their Lambert values add up.
fn lambert_down(tris: &[[DVec3; 3]], q: DVec3) -> f64 {
    tris.iter()
        .map(|t| {
            let o = (t[1] - t[0]).cross(t[2] - t[0]);
            let t: Vec<DVec3> = if o.y < 0.0 {
                t.to_vec()
            } else {
                t.iter().rev().copied().collect()
            };
            beams::irradiance::lambert(q, DVec3::Y, &t)
        })
        .sum()
}

/// The five-vertex light with coordinates in thirds ((1, -1/3), (1/3, 1), (2/3, 2/3),
/// (-1, -1/3), (2/3, 1/3), halved): in exact thirds two neighbouring edges are collinear (a
/// zero-width spike), so its nonzero region is the bow tie (2/3, 1/3), (1/3, 1), (2/3, 2/3),
/// (-1, -1/3), whose edges cross at (7/13, 23/39): two triangles. Rounded to f64, the spike is
/// 4e-17 wide; before the partition snapped it, spade refused it (unpartitioned_lights 1)
/// and ear clipping's triangles stayed: 0.667 of area against 0.291.
#[test]
fn thirds_light_matches_lambert_of_its_region() {
    let t3 = 1.0 / 3.0;
    let h = 0.5;
    let light: Vec<DVec3> = [
        (1.0, -t3),
        (t3, 1.0),
        (2.0 * t3, 2.0 * t3),
        (-1.0, -t3),
        (2.0 * t3, t3),
    ]
    .iter()
    .map(|&(x, z)| at1(h * x, h * z))
    .collect();
    let s = lit_floor(&light, &[]);
    eprintln!("stats {:?}", s.stats);
    let x = (7.0 / 13.0, 23.0 / 39.0);
    let p = |(a, b): (f64, f64)| at1(h * a, h * b);
    let lobes = [
        [p(x), p((t3, 1.0)), p((2.0 * t3, 2.0 * t3))],
        [p(x), p((-1.0, -t3)), p((2.0 * t3, t3))],
    ];
    let mut worst = 0.0f64;
    for q in [
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.3, 0.0, 0.2),
        DVec3::new(-0.5, 0.0, 0.4),
        DVec3::new(1.0, 0.0, -0.7),
    ] {
        let want = lambert_down(&lobes, q);
        let (e, c) = floor_irradiance(&s, Shadows::Exact, 1, q, 1);
        let (es, _) = floor_irradiance(&s, Shadows::Sampled, 4096, q, 1);
        eprintln!(
            "q {q}: exact {e} sampled {es} Lambert of the region {want}; fallbacks {}",
            c.shadow_fallbacks
        );
        worst = worst
            .max((e - want).abs() / want)
            .max((es - want).abs() / want);
    }
    assert_eq!(s.stats.unpartitioned_lights, 0);
    assert!(worst < 0.03, "worst relative error {worst}");
}

/// A 1400-gon light traced twice round (2800 vertices, no proper crossing): the nonzero
/// region is the 1400-gon once; every edge meets its twin and the twin's neighbours (4200
/// touching pairs: once counted against WINDING_MAX_CROSSINGS, so ear clipping's triangles
/// stayed, covering it twice: twice the light; now within WINDING_MAX_TOUCHES).
#[test]
fn twice_traced_light_emits_once() {
    use std::f64::consts::TAU;
    let m = 1400;
    let light: Vec<DVec3> = (0..2 * m)
        .map(|k| {
            let a = -TAU * (k % m) as f64 / m as f64; // clockwise in (x, z)?
            at1(0.4 * a.cos(), 0.4 * a.sin())
        })
        .collect();
    // Orient to emit down.
    let n = svazek::triangulate::newell(&light);
    let light: Vec<DVec3> = if n.y < 0.0 {
        light
    } else {
        light.into_iter().rev().collect()
    };
    let once: Vec<DVec3> = light[..m].to_vec();
    let s = lit_floor(&light, &[]);
    eprintln!("stats {:?}", s.stats);
    let q = DVec3::new(0.2, 0.0, 0.1);
    let want = beams::irradiance::lambert(q, DVec3::Y, &once);
    let (e, c) = floor_irradiance(&s, Shadows::Exact, 1, q, 1);
    let (es, _) = floor_irradiance(&s, Shadows::Sampled, 4096, q, 1);
    eprintln!(
        "exact {e} sampled {es} Lambert of the disk once {want}; fallbacks {}",
        c.shadow_fallbacks
    );
    assert!((e - want).abs() < 0.02 * want && (es - want).abs() < 0.02 * want);
}

/// Concave and self-crossing lights a little off planar (f32-like noise, 1e-7 .. 1e-5 of
/// their size, along the normal) in tilted planes: exact shadows stay exact, within the noise
/// of Lambert's formula over the noise-free region, with no fallback. Before, the convex
/// pieces of such a light could have corners straight to rounding (a pentagram's outline has
/// collinear vertices), which the noise turned reflex in the piece's own plane: the shadow
/// beam refused the piece, and every point sampled the light (with `--light-samples 1`, one
/// sample; found by an independent review). Now the light falls back on its triangles.
#[test]
fn slightly_non_planar_concave_lights_stay_exact() {
    use std::f64::consts::{PI, TAU};
    let rot = |axis: DVec3, ang: f64| {
        let k = axis.normalize();
        move |p: DVec3| p * ang.cos() + k.cross(p) * ang.sin() + k * k.dot(p) * (1.0 - ang.cos())
    };
    let (big_r, r) = (0.6, 0.6 * (0.4 * PI).cos() / (0.2 * PI).cos());
    let tip = |k: usize| {
        let a = TAU * k as f64 / 5.0;
        DVec2::new(big_r * a.cos(), big_r * a.sin())
    };
    let pentagram: Vec<DVec2> = (0..5).map(|k| tip(2 * k % 5)).collect();
    let outline: Vec<DVec2> = (0..10)
        .map(|k| {
            let a = TAU * k as f64 / 10.0;
            let rr = if k % 2 == 0 { big_r } else { r };
            DVec2::new(rr * a.cos(), rr * a.sin())
        })
        .collect();
    let points = [
        DVec3::new(-1.0, 0.0, 0.3),
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.3, 0.0, -0.4),
        DVec3::new(0.8, 0.0, 0.5),
    ];
    let (mut worst, mut fallbacks, mut checked) = (0.0f64, 0u64, 0);
    for noise in [1e-7, 1e-6, 1e-5] {
        for (name, shape) in [("pentagram", &pentagram), ("outline", &outline)] {
            for (axis, ang) in [
                (DVec3::X, PI / 4.0),
                (DVec3::new(1.0, 0.0, -1.0), (1.0f64 / 3f64.sqrt()).acos()),
            ] {
                let rot = rot(axis, ang);
                let c = DVec3::new(0.0, 2.0, 0.0);
                let n0 = rot(DVec3::NEG_Y);
                let to3 = |p: DVec2| c + rot(DVec3::new(p.x, 0.0, p.y));
                // Counter-clockwise in (x, z): emitting down (x cross z = -y).
                let light: Vec<DVec3> = shape
                    .iter()
                    .enumerate()
                    .map(|(i, &p)| to3(p) + n0 * noise * (((i * 7919) % 13) as f64 / 6.0 - 1.0))
                    .collect();
                let region: Vec<DVec3> = outline.iter().map(|&p| to3(p)).collect();
                let s = lit_floor(&light, &[]);
                for (k, &q) in points.iter().enumerate() {
                    if (q - c).dot(n0) < 0.2 {
                        continue;
                    }
                    checked += 1;
                    let want = beams::irradiance::lambert(q, DVec3::Y, &region);
                    let (e, counts) = floor_irradiance(&s, Shadows::Exact, 1, q, k as u64);
                    fallbacks += counts.shadow_fallbacks;
                    let err = (e - want).abs() / want;
                    if err > 1e-3 || counts.shadow_fallbacks > 0 {
                        eprintln!(
                            "{name} noise {noise:e} axis {axis} point {k}: exact {e} Lambert {want}, fallbacks {}",
                            counts.shadow_fallbacks
                        );
                    }
                    worst = worst.max(err);
                }
            }
        }
    }
    eprintln!("{checked} points, worst relative error {worst:e}, fallbacks {fallbacks}");
    assert!(checked >= 20);
    assert_eq!(fallbacks, 0);
    assert!(worst < 1e-3, "{worst:e}");
}

/// Where an exact shadow gives up and the light is sampled, it takes at least
/// `EXACT_FALLBACK_MIN_LIGHT_SAMPLES` samples, not `--light-samples` (default 1): a {201/100}
/// star light (19 899 crossings, beyond the partition's budget, so no convex pieces: sampled
/// at every point, counted as a fallback) gives the same bits with 1 and with 16 light
/// samples, other bits with 17 (more samples than the floor are used as given), and its
/// spread over 64 seeds at 1 sample is that of 16 samples: under 0.4 x the one-sample spread of
/// `--shadows sampled` (measured 0.25 x). (Before, such points took the one sample of the
/// default `--light-samples 1` in exact mode, and that spread.)
#[test]
fn exact_shadow_fallbacks_take_at_least_the_floor_of_light_samples() {
    use std::f64::consts::TAU;
    use svazek::shading::EXACT_FALLBACK_MIN_LIGHT_SAMPLES as FLOOR;
    let (n, k) = (201u32, 100u32);
    let star: Vec<DVec3> = (0..n)
        .map(|i| {
            let a = TAU * f64::from(i * k % n) / f64::from(n);
            at2(0.6 * a.cos(), 0.6 * a.sin())
        })
        .collect();
    let occ = vec![
        DVec3::new(-0.3, 1.0, -0.25),
        DVec3::new(0.2, 1.0, -0.25),
        DVec3::new(0.2, 1.0, 0.15),
        DVec3::new(-0.3, 1.0, 0.15),
    ];
    let s = lit_floor(&star, std::slice::from_ref(&occ));
    assert_eq!(s.stats.non_simple_lights, 1, "{:?}", s.stats);
    let q = DVec3::new(0.1, 0.0, 0.2);
    let spread = |shadows: Shadows, ls: u32| {
        let v: Vec<f64> = (0..64)
            .map(|seed| floor_irradiance(&s, shadows, ls, q, seed).0)
            .collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    for seed in 0..8 {
        let (one, c) = floor_irradiance(&s, Shadows::Exact, 1, q, seed);
        assert!(
            c.shadow_fallbacks > 0 && c.shadow == u64::from(FLOOR),
            "{c:?}"
        );
        let (floor, _) = floor_irradiance(&s, Shadows::Exact, FLOOR, q, seed);
        assert_eq!(one.to_bits(), floor.to_bits(), "seed {seed}");
        let (more, c) = floor_irradiance(&s, Shadows::Exact, FLOOR + 1, q, seed);
        assert_eq!(c.shadow, u64::from(FLOOR + 1));
        assert_ne!(one.to_bits(), more.to_bits(), "seed {seed}");
    }
    let (exact1, sampled1) = (spread(Shadows::Exact, 1), spread(Shadows::Sampled, 1));
    assert!(
        sampled1 > 0.0 && exact1 < 0.4 * sampled1,
        "{exact1} vs {sampled1}"
    );
}

// ---- folded (non-planar) area lights (an independent review, 2026-12-25) ----

/// A quad light of side 1 at height 1 over the origin, two opposite corners raised by `fold`
/// (the review's `np.obj` at fold 0.3), wound to emit down.
fn folded_quad(fold: f64) -> Vec<DVec3> {
    let p = DVec3::new;
    vec![
        p(-0.5, 1.0, -0.5),
        p(0.5, 1.0 + fold, -0.5),
        p(0.5, 1.0, 0.5),
        p(-0.5, 1.0 + fold, 0.5),
    ]
}

/// The scene's triangles of polygon `poly`.
fn polygon_triangles(s: &Scene, poly: usize) -> Vec<[DVec3; 3]> {
    let p = &s.polygons[poly];
    (p.first_tri..p.first_tri + p.tri_count)
        .map(|t| s.triangle_positions(t))
        .collect()
}

/// Whether triangle `t` faces `q` (`q` strictly on its front, by its winding).
fn faces(t: &[DVec3; 3], q: DVec3) -> bool {
    (t[1] - t[0]).cross(t[2] - t[0]).dot(q - t[0]) > 0.0
}

/// Irradiance (red) and `shadow` fraction at point `q` with unit normal `n` (on no polygon).
fn irradiance_at(
    s: &Scene,
    shadows: Shadows,
    light_samples: u32,
    q: DVec3,
    n: DVec3,
    seed: u64,
) -> (f64, f64, RayCounts) {
    let ctx = ctx_for(s, shadows, light_samples);
    let (mut c, mut scratch) = (RayCounts::default(), Scratch::default());
    let e = irradiance(
        &ctx,
        q,
        n,
        None,
        &mut Rng::new(seed, 5),
        &mut scratch,
        &mut c,
    );
    assert!(e.is_finite());
    (e.x, scratch.lit_fraction(), c)
}

/// [`irradiance_at`] sampled with 1024 light samples at seeds 0..32: the irradiances and the
/// `shadow` fractions.
fn sampled_runs(s: &Scene, q: DVec3, n: DVec3) -> (Vec<f64>, Vec<f64>) {
    (0..32)
        .map(|seed| {
            let (e, f, _) = irradiance_at(s, Shadows::Sampled, 1024, q, n, seed);
            (e, f)
        })
        .unzip()
}

/// A folded light emits from its triangles, each to its own front in its own plane (README,
/// "area light"), sampled and exact alike. The review's quad folded by 0.3 (and by 0.01)
/// over a floor: at floor points (every triangle in front) exact shadows within 1e-9 of
/// Lambert's formula summed over the triangles (per unit radiance), sampled shadows (32 seeds
/// of 1024 samples) within 4 standard errors of it, and the `shadow` layer 1 both ways; at
/// points beside the light that face one triangle's front and the other's back, Lambert of
/// the facing triangle only, and the `shadow` layer its share of the light's area. Before,
/// sampling used the face's averaged (Newell) normal on the tilted triangles (+10 % at fold
/// 0.3), the exact shadow flattened the quad onto one plane (-6 %; -0.28 % at fold 0.01) and
/// read 0.921 in the `shadow` layer at a fully lit point, and a point beside the light that
/// saw one triangle's front was dark with exact shadows (behind the Newell plane).
#[test]
fn a_folded_light_emits_from_its_triangles_sampled_and_exact_alike() {
    let mut mixed = 0;
    // (fold, point, normal): floor points under the quad; points beside the quad folded the
    // other way (its triangles' crease towards the front), facing it (-x), in front of one
    // triangle and behind the other.
    let mut cases = Vec::new();
    for fold in [0.3, 0.01] {
        for q in [
            DVec3::new(1.5, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.3, 0.0, -0.4),
            DVec3::new(-0.8, 0.0, 0.6),
        ] {
            cases.push((fold, q, DVec3::Y));
        }
        for q in [
            DVec3::new(0.9, 1.0 - fold, 0.0),
            DVec3::new(0.7, 1.0 - fold, 0.3),
        ] {
            cases.push((-fold, q, DVec3::NEG_X));
        }
    }
    for (fold, q, n) in cases {
        let s = lit_floor(&folded_quad(fold), &[]);
        let tris = polygon_triangles(&s, 1);
        assert_eq!(tris.len(), 2);
        let area: f64 = tris
            .iter()
            .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
            .sum();
        {
            let facing: Vec<&[DVec3; 3]> = tris.iter().filter(|t| faces(t, q)).collect();
            // No triangle hides another here: a triangle seen from behind could only hide
            // parts of the other that lie in front of its plane.
            for a in &facing {
                for b in tris.iter().filter(|t| !faces(t, q)) {
                    assert!(a.iter().all(|&v| !faces(b, v)), "fold {fold} q {q}");
                }
            }
            if facing.len() == 1 {
                mixed += 1;
            }
            let want: f64 = facing
                .iter()
                .map(|t| beams::irradiance::lambert(q, n, &t[..]))
                .sum();
            let lit: f64 = facing
                .iter()
                .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
                .sum::<f64>()
                / area;
            // every point sees the light above its horizon
            assert!(tris.iter().flatten().all(|&v| n.dot(v - q) > 0.0));
            let (e, frac, c) = irradiance_at(&s, Shadows::Exact, 1, q, n, 0);
            let (runs, fracs) = sampled_runs(&s, q, n);
            let (m, se) = mean_se(&runs);
            eprintln!(
                "fold {fold} q {q} n {n}: Lambert {want}, exact {e} (shadow {frac}), sampled \
                 {m} +- {se} (shadow {}); lit share {lit}",
                fracs[0]
            );
            assert_eq!(c.shadow_fallbacks, 0);
            assert!(
                (e - want).abs() <= 1e-9 * want,
                "fold {fold} q {q}: exact {e}, Lambert {want}"
            );
            assert!(
                (m - want).abs() <= 4.0 * se && se < 2e-3 * want,
                "fold {fold} q {q}: sampled {m} +- {se}, Lambert {want}"
            );
            assert!(
                (frac - lit).abs() <= 1e-12,
                "fold {fold} q {q}: {frac} {lit}"
            );
            assert!(
                fracs.iter().all(|f| (f - lit).abs() <= 0.02),
                "fold {fold} q {q}: {fracs:?} {lit}"
            );
            if facing.len() == 2 {
                assert!(fracs.iter().all(|f| (f - 1.0).abs() <= 1e-12), "{fracs:?}");
            }
        }
    }
    assert!(mixed >= 4, "{mixed} points face one triangle only");
}

/// Behind an occluder, and where one of its triangles hides part of the other, a folded
/// light's exact shadow agrees with its sampled one (within 4 standard errors of 32 seeds of
/// 1024 samples) and so does the `shadow` layer (within 0.01). Before: at floor points 6 %
/// (exact) and 10 % (sampled) apart from the truth in opposite directions; beside the
/// light, dark with exact shadows. (The light's own triangles are left out of the exact
/// path's occluders, so a folded light's triangles are added back as occluders of each other.)
#[test]
fn a_folded_light_behind_an_occluder_is_exact_as_sampled() {
    let p = DVec3::new;
    let occ = vec![
        p(-0.3, 0.5, -0.6),
        p(0.2, 0.5, -0.6),
        p(0.2, 0.55, 0.1),
        p(-0.3, 0.5, 0.1),
    ];
    let s = lit_floor(&folded_quad(0.3), std::slice::from_ref(&occ));
    let tris = polygon_triangles(&s, 1);
    let (mut partial, mut self_shadowed) = (0, 0);
    let cases = [
        (p(0.0, 0.0, 0.0), DVec3::Y),
        (p(0.4, 0.0, -0.3), DVec3::Y),
        (p(-0.5, 0.0, 0.2), DVec3::Y),
        (p(0.1, 0.0, 0.5), DVec3::Y),
        // beside the light (crease away from the front): the near triangle, seen from
        // behind, hides part of the far one
        (p(0.9, 1.2, 0.0), DVec3::NEG_X),
        (p(0.9, 1.4, -0.2), DVec3::NEG_X),
        (p(1.0, 1.1, 0.3), DVec3::NEG_X),
    ];
    for (q, n) in cases {
        let (e, frac, c) = irradiance_at(&s, Shadows::Exact, 1, q, n, 0);
        let (runs, fracs) = sampled_runs(&s, q, n);
        let (m, se) = mean_se(&runs);
        let (mf, _) = mean_se(&fracs);
        let unblocked: f64 = tris
            .iter()
            .filter(|t| faces(t, q))
            .map(|t| beams::irradiance::lambert(q, n, &t[..]))
            .sum();
        eprintln!(
            "q {q}: exact {e} (shadow {frac}), sampled {m} +- {se} (shadow {mf}); \
             unblocked {unblocked}"
        );
        if n == DVec3::NEG_X && e < 0.98 * unblocked {
            self_shadowed += 1;
        }
        assert_eq!(c.shadow_fallbacks, 0);
        // (plus 1e-6 of the unblocked light: where the near triangle hides all of the far
        // one, the exact path sees a sliver of it along their shared edge, as wide as the ray
        // offset by which the near triangle is cut short of the far one's plane, as shadow
        // rays stop short of the light: 7e-8 of its area measured)
        assert!(
            (e - m).abs() <= 4.0 * se + 1e-6 * unblocked,
            "q {q}: exact {e}, sampled {m} +- {se}"
        );
        assert!((frac - mf).abs() <= 0.01, "q {q}: {frac} {mf}");
        if frac > 0.05 && frac < 0.95 {
            partial += 1;
        }
    }
    assert!(partial >= 2, "{partial} points in the penumbra");
    assert!(self_shadowed >= 3, "{self_shadowed}");
}

/// The camera sees a folded light as it emits: each triangle from its own front (README,
/// "area light"). A quad folded into a ridge along its diagonal from (1, 0, 0) to
/// (0.4, 0.6, -1), the fronts outward; seen from the side of one slope, along (1, 1.5, 0),
/// that triangle shows its front (nothing in front of it) while the quad's averaged (Newell)
/// normal points away from the camera. Every method shows it at the light's radiance, flat and
/// full shading alike; before, the camera judged it by the Newell normal and saw it black.
#[test]
fn the_camera_sees_a_folded_light_by_its_triangles_fronts() {
    use svazek::scene::{Camera, Material};
    use svazek::shading::{Method, Shading};
    let quad = [
        DVec3::ZERO,
        DVec3::new(0.4, 0.6, -1.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
    ];
    let view = DVec3::new(1.0, 1.5, 0.0).normalize();
    let scene = |cam| {
        let mut s = Scene::new(cam, 4, 4);
        let m = s.add_material(Material {
            name: "light".into(),
            albedo: DVec3::ZERO,
            emission: DVec3::splat(2.0),
        });
        s.add_polygon(&quad, m).unwrap();
        s
    };
    let cam = |target: DVec3| Camera {
        eye: target + view * 6.0,
        target,
        up: DVec3::Z,
        fov_y_deg: 0.5,
    };
    // The triangle facing the camera (the other faces away), and the Newell normal away.
    let s = scene(cam(DVec3::ZERO));
    assert!(s.polygons[0].normal.dot(view) < 0.0);
    let tris: Vec<[DVec3; 3]> = (0..2).map(|t| s.triangle_positions(t)).collect();
    let facing: Vec<&[DVec3; 3]> = tris
        .iter()
        .filter(|t| (t[1] - t[0]).cross(t[2] - t[0]).dot(view) > 0.0)
        .collect();
    assert_eq!((s.triangles.len(), facing.len()), (2, 1), "{tris:?}");
    let t = facing[0];
    let s = scene(cam((t[0] + t[1] + t[2]) / 3.0));
    for method in [Method::Ray, Method::Beam, Method::Cone] {
        for shading in [Shading::Flat, Shading::Full] {
            let opts = RenderOptions {
                method,
                shading,
                spp: 4,
                ..RenderOptions::default()
            };
            let img = svazek::render(&RenderContext::new(&s, opts).unwrap(), &no_progress);
            for (k, px) in img.rgb.iter().enumerate() {
                assert!(
                    (f64::from(px[0]) - 2.0).abs() <= 1e-6,
                    "{method:?} {shading:?}: pixel {k} is {}, want 2",
                    px[0]
                );
            }
        }
    }
}
