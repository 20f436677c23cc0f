//! Whole-render tests of the point-ray renderer against closed forms and high-spp references.

use glam::DVec3;
use svazek::compare::compare;
use svazek::load::default_scene;
use svazek::output::Image;
use svazek::raytrace::{Rendered, render, render_with_threads, test_scenes::cornell_like};
use svazek::sampling::{Purpose, Rng};
use svazek::scene::{Camera, Material, Scene};
use svazek::shading::{RayCounts, RenderContext, RenderOptions, Scratch, Shading, irradiance};

fn no_progress(_: u64) {}

fn to_image(r: &Rendered) -> Image {
    Image {
        width: r.width,
        height: r.height,
        rgb: r.rgb.clone(),
        layers: Vec::new(),
    }
}

fn grey(s: &mut Scene, albedo: DVec3, emission: DVec3) -> u32 {
    s.add_material(Material {
        name: "m".into(),
        albedo,
        emission,
    })
}

/// Lambert's closed form for the irradiance at the origin (normal +z) from a uniform
/// rectangle of radiance `l` in the plane z = h, spanning [x0, x1] x [y0, y1], facing the
/// point: superposition of four corner rectangles, each with the view factor
/// F(X, Y) = 1/(2 pi) [X/sqrt(1+X^2) atan(Y/sqrt(1+X^2)) + Y/sqrt(1+Y^2) atan(X/sqrt(1+Y^2))]
/// of a rectangle with one corner above the point (X, Y its sides over h; odd in X and in Y,
/// so signed sides superpose). E = pi L F.
fn lambert_parallel_rect(l: f64, h: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    let f = |x: f64, y: f64| {
        let (x, y) = (x / h, y / h);
        let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * std::f64::consts::PI)
    };
    let ff = f(x1, y1) - f(x0, y1) - f(x1, y0) + f(x0, y0);
    std::f64::consts::PI * l * ff
}

/// A floor y = 0 ([-5, 5]^2) under a square light [-1, 1]^2 at height `h` facing down.
fn light_over_floor(h: f64, radiance: DVec3) -> Scene {
    let cam = Camera {
        eye: DVec3::new(0.0, 3.0, -8.0),
        target: DVec3::ZERO,
        up: DVec3::Y,
        fov_y_deg: 45.0,
    };
    let mut s = Scene::new(cam, 8, 8);
    let floor = grey(&mut s, DVec3::splat(0.5), DVec3::ZERO);
    let light = grey(&mut s, DVec3::splat(0.5), radiance);
    let p = DVec3::new;
    s.add_polygon(
        &[
            p(-5., 0., -5.),
            p(-5., 0., 5.),
            p(5., 0., 5.),
            p(5., 0., -5.),
        ],
        floor,
    )
    .unwrap();
    let lp = s
        .add_polygon(
            &[p(-1., h, -1.), p(1., h, -1.), p(1., h, 1.), p(-1., h, 1.)],
            light,
        )
        .unwrap();
    assert!(
        s.polygons[lp as usize].normal.y < 0.0,
        "light must face down"
    );
    s
}

#[test]
fn area_light_irradiance_matches_lambert_within_4_se() {
    let h = 1.5;
    let radiance = DVec3::new(2.0, 3.0, 5.0);
    let s = light_over_floor(h, radiance);
    let opts = RenderOptions {
        light_samples: 16,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    let mut scratch = Scratch::default();
    let mut counts = RayCounts::default();
    let k = 400;
    for (pi, &(x, z)) in [(0.0, 0.0), (0.5, 0.3), (-1.5, 0.7), (2.5, -2.0)]
        .iter()
        .enumerate()
    {
        let point = DVec3::new(x, 0.0, z);
        // Light rectangle relative to the point: x in [-1-x, 1-x], z in [-1-z, 1-z].
        let exact = lambert_parallel_rect(radiance.x, h, -1.0 - x, 1.0 - x, -1.0 - z, 1.0 - z);
        let est: Vec<f64> = (0..k)
            .map(|r| {
                let mut rng = Rng::for_pixel(7, pi as u32, r, Purpose::Other);
                let e = irradiance(
                    &ctx,
                    point,
                    DVec3::Y,
                    Some(0),
                    &mut rng,
                    &mut scratch,
                    &mut counts,
                );
                // Channels scale with the light's colour.
                assert!((e.y / e.x - 1.5).abs() < 1e-12 && (e.z / e.x - 2.5).abs() < 1e-12);
                e.x
            })
            .collect();
        let mean = est.iter().sum::<f64>() / k as f64;
        let var = est.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (k - 1) as f64;
        let se = (var / k as f64).sqrt();
        assert!(
            (mean - exact).abs() <= 4.0 * se,
            "point {point}: MC {mean} +- {se}, Lambert {exact}"
        );
        // The estimator must be informative: SE under 1 % of the value.
        assert!(se < 0.01 * exact, "SE {se} too large for {exact}");
    }
    assert_eq!(counts.shadow, 4 * 400 * 16);
}

#[test]
fn point_light_irradiance_is_exact() {
    // The (non-emitting) square sits at y = 10, above the point light.
    let mut s = light_over_floor(10.0, DVec3::ZERO);
    s.lights.clear();
    let pos = DVec3::new(0.3, 2.0, -0.4);
    let intensity = DVec3::new(5.0, 6.0, 7.0);
    s.add_point_light(pos, intensity);
    let ctx = RenderContext::new(&s, RenderOptions::default()).unwrap();
    let (mut scratch, mut counts) = (Scratch::default(), RayCounts::default());
    let mut rng = Rng::new(1, 2);
    let n = DVec3::new(0.2, 1.0, 0.1).normalize();
    for &(x, z) in &[(0.0, 0.0), (1.0, 2.0), (-3.0, 4.0)] {
        let p = DVec3::new(x, 0.0, z);
        let d = pos - p;
        let cos = n.dot(d) / d.length();
        let want = intensity * cos / d.length_squared();
        let e = irradiance(&ctx, p, n, Some(0), &mut rng, &mut scratch, &mut counts);
        for k in 0..3 {
            assert!((e[k] - want[k]).abs() <= 1e-12 * want[k], "{e} vs {want}");
        }
    }
    // A blocker between point and light: fully shadowed.
    let m = grey(&mut s, DVec3::ONE, DVec3::ZERO);
    let q = DVec3::new;
    s.add_polygon(
        &[
            q(-1., 1., -1.),
            q(-1., 1., 1.),
            q(1., 1., 1.),
            q(1., 1., -1.),
        ],
        m,
    );
    let ctx = RenderContext::new(&s, RenderOptions::default()).unwrap();
    let e = irradiance(
        &ctx,
        DVec3::ZERO,
        DVec3::Y,
        Some(0),
        &mut rng,
        &mut scratch,
        &mut counts,
    );
    assert_eq!(e, DVec3::ZERO);
}

/// The real Cornell box (the embedded default scene) at `w` x `h`, `spp` film samples.
fn render_cornell(spp: u32, seed: u64, w: u32, h: u32) -> Rendered {
    let mut s = default_scene().unwrap();
    (s.width, s.height) = (w, h);
    let opts = RenderOptions {
        spp,
        seed,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    render(&ctx, &no_progress)
}

#[test]
fn cornell_box_rmse_falls_with_spp() {
    // Independent seeds for the reference and each estimate. With per-pixel variance s^2,
    // RMSE(n) ~ s sqrt(1/n + 1/4096): the expected ratio RMSE(64) / RMSE(16) is about 0.51.
    let size = 32;
    let reference = to_image(&render_cornell(4096, 99, size, size));
    let rmse = |spp: u32, seed: u64| {
        compare(
            &to_image(&render_cornell(spp, seed, size, size)),
            &reference,
        )
        .unwrap()
        .rmse
    };
    let (r4, r16, r64) = (rmse(4, 1), rmse(16, 2), rmse(64, 3));
    eprintln!("Cornell box RMSE(4) = {r4:.5}, RMSE(16) = {r16:.5}, RMSE(64) = {r64:.5}");
    assert!(r64 > 0.0);
    assert!(r16 < r4, "RMSE(16) = {r16} vs RMSE(4) = {r4}");
    assert!(r64 <= 0.6 * r16, "RMSE(64) = {r64} vs RMSE(16) = {r16}");
    // The reference is lit and plausible: mean red well above zero (compare rejects NaN).
    let n = f64::from(size * size);
    let mean_red: f64 = reference.rgb.iter().map(|p| f64::from(p[0])).sum::<f64>() / n;
    assert!(mean_red > 0.05, "{mean_red}");
}

/// Whether film point `q` lies inside the convex polygon `poly` (either orientation).
fn inside_convex(poly: &[glam::DVec2], q: glam::DVec2) -> bool {
    let mut sign = 0.0f64;
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let c = (b - a).perp_dot(q - a);
        if c == 0.0 || (sign != 0.0 && c.signum() != sign) {
            return false;
        }
        sign = c.signum();
    }
    true
}

#[test]
fn cornell_box_light_and_ceiling_pixels_are_exact() {
    // Closed-form pixels of the real box: the light (a scene-file area light: albedo 0,
    // facing down, toward the camera's view from below) shows exactly its radiance; the
    // ceiling (y = 548.8) lies behind the light's front (y = 548.7), so in direct light it is
    // exactly black. Published coordinates, checked against the loaded scene.
    let ceiling = [
        DVec3::new(556.0, 548.8, 0.0),
        DVec3::new(556.0, 548.8, 559.2),
        DVec3::new(0.0, 548.8, 559.2),
        DVec3::new(0.0, 548.8, 0.0),
    ];
    let light = [
        DVec3::new(343.0, 548.7, 227.0),
        DVec3::new(343.0, 548.7, 332.0),
        DVec3::new(213.0, 548.7, 332.0),
        DVec3::new(213.0, 548.7, 227.0),
    ];
    let mut s = default_scene().unwrap();
    for p in ceiling.iter().chain(&light) {
        assert!(s.positions.contains(p), "scene lacks vertex {p}");
    }
    let (w, h) = (128u32, 128u32);
    (s.width, s.height) = (w, h);
    let opts = RenderOptions {
        spp: 4,
        seed: 3,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    let out = render(&ctx, &no_progress);
    let proj = |q: &[DVec3]| -> Vec<glam::DVec2> {
        q.iter().map(|&p| ctx.frame.project(p).unwrap()).collect()
    };
    let (fc, fl) = (proj(&ceiling), proj(&light));
    // Axis-aligned film box of the light, to keep ceiling pixels off it.
    let (lo, hi) = fl
        .iter()
        .fold((fl[0], fl[0]), |(lo, hi), &q| (lo.min(q), hi.max(q)));
    let (mut n_light, mut n_ceiling) = (0, 0);
    for j in 0..h {
        for i in 0..w {
            let c = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                .map(|(dx, dy)| glam::DVec2::new(f64::from(i) + dx, f64::from(j) + dy));
            let got = out.rgb[(j * w + i) as usize];
            if c.iter().all(|&q| inside_convex(&fl, q)) {
                n_light += 1;
                assert_eq!(got, [17.0, 12.0, 4.0], "light pixel ({i}, {j})");
            } else if c.iter().all(|&q| inside_convex(&fc, q))
                && (f64::from(i) > hi.x + 1.0
                    || f64::from(i) + 1.0 < lo.x - 1.0
                    || f64::from(j) > hi.y + 1.0
                    || f64::from(j) + 1.0 < lo.y - 1.0)
            {
                n_ceiling += 1;
                assert_eq!(got, [0.0; 3], "ceiling pixel ({i}, {j})");
            }
        }
    }
    assert!(n_light >= 20 && n_ceiling >= 200, "{n_light} {n_ceiling}");
    // Pixels just below the ceiling on the back wall are lit (the test above can fail).
    let lit = out.rgb.iter().filter(|p| p[0] > 0.01).count();
    assert!(lit > (w * h / 2) as usize, "{lit}");
}

#[test]
fn same_bits_with_one_and_two_threads() {
    // The real box at 40 x 24: partial tiles on both axes.
    let mut s = default_scene().unwrap();
    (s.width, s.height) = (40, 24);
    let opts = RenderOptions {
        spp: 4,
        light_samples: 2,
        seed: 5,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    let a = render_with_threads(&ctx, 1, &no_progress).unwrap();
    let b = render_with_threads(&ctx, 2, &no_progress).unwrap();
    let bits = |r: &Rendered| -> Vec<u32> {
        r.rgb
            .iter()
            .flat_map(|p| p.map(f32::to_bits))
            .chain(r.depth.iter().map(|z| z.to_bits()))
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.counts, b.counts);
    // The same with the stand-in box (a different tree shape and two blocks with bottoms open).
    let s2 = cornell_like(40, 24);
    let ctx2 = RenderContext::new(&s2, opts).unwrap();
    let c1 = render_with_threads(&ctx2, 1, &no_progress).unwrap();
    let c2 = render_with_threads(&ctx2, 2, &no_progress).unwrap();
    assert_eq!(bits(&c1), bits(&c2));
    // A different seed changes the image (the test can fail).
    let opts3 = RenderOptions { seed: 6, ..opts };
    let ctx3 = RenderContext::new(&s, opts3).unwrap();
    let d = render_with_threads(&ctx3, 2, &no_progress).unwrap();
    assert_ne!(bits(&a), bits(&d));
}

#[test]
fn flat_shading_is_exact_inside_polygons() {
    let cam = Camera {
        eye: DVec3::ZERO,
        target: DVec3::Z,
        up: DVec3::Y,
        fov_y_deg: 60.0,
    };
    let (w, h) = (32u32, 24u32);
    let mut s = Scene::new(cam, w, h);
    let wall_albedo = DVec3::new(0.8, 0.3, 0.1);
    let wall = grey(&mut s, wall_albedo, DVec3::ZERO);
    let light_albedo = DVec3::new(0.25, 0.5, 0.75);
    let emission = DVec3::new(2.0, 3.0, 4.0);
    let light = grey(&mut s, light_albedo, emission);
    let p = DVec3::new;
    // Rectangles perpendicular to the view: (x0, x1, y0, y1, z).
    let wall_r = (-3.0, 5.0, -2.0, 4.0, 10.0);
    let front_r = (-2.0, -0.5, -1.0, 1.0, 8.0); // emitter facing the camera (normal -z)
    let back_r = (1.0, 2.5, -1.5, 0.5, 8.0); // emitter facing away (normal +z)
    let quad = |r: (f64, f64, f64, f64, f64), facing_camera: bool| {
        let (x0, x1, y0, y1, z) = r;
        let mut q = vec![p(x0, y0, z), p(x0, y1, z), p(x1, y1, z), p(x1, y0, z)];
        if !facing_camera {
            q.reverse();
        }
        q
    };
    s.add_polygon(&quad(wall_r, true), wall).unwrap();
    let fp = s.add_polygon(&quad(front_r, true), light).unwrap();
    let bp = s.add_polygon(&quad(back_r, false), light).unwrap();
    assert!(s.polygons[fp as usize].normal.z < 0.0 && s.polygons[bp as usize].normal.z > 0.0);

    let opts = RenderOptions {
        spp: 9,
        shading: Shading::Flat,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&s, opts).unwrap();
    let out = render(&ctx, &no_progress);
    // Film rectangle of each quad (projection is axis-aligned for these planes).
    let film = |r: (f64, f64, f64, f64, f64)| {
        let a = ctx.frame.project(p(r.0, r.2, r.4)).unwrap();
        let b = ctx.frame.project(p(r.1, r.3, r.4)).unwrap();
        (a.x.min(b.x), a.x.max(b.x), a.y.min(b.y), a.y.max(b.y))
    };
    let inside = |f: (f64, f64, f64, f64), i: u32, j: u32| {
        let (i, j) = (f64::from(i), f64::from(j));
        f.0 < i && i + 1.0 < f.1 && f.2 < j && j + 1.0 < f.3
    };
    let touches = |f: (f64, f64, f64, f64), i: u32, j: u32| {
        let (i, j) = (f64::from(i), f64::from(j));
        f.0 <= i + 1.0 && i <= f.1 && f.2 <= j + 1.0 && j <= f.3
    };
    let (fw, ff, fb) = (film(wall_r), film(front_r), film(back_r));
    let mut tested = [0usize; 4];
    let f32v = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
    for j in 0..h {
        for i in 0..w {
            let got = out.rgb[(j * w + i) as usize];
            // Expected colour and depth of the pixel-centre hit (forward is +z; 0 = background).
            let want = if inside(ff, i, j) {
                tested[0] += 1;
                Some((f32v(emission), 8.0))
            } else if inside(fb, i, j) {
                // An emitter's back is black (CONVENTIONS.md: "the camera sees an emitter's
                // front as its radiance, its back as black"), whatever its albedo.
                tested[1] += 1;
                Some(([0.0; 3], 8.0))
            } else if inside(fw, i, j) && !touches(ff, i, j) && !touches(fb, i, j) {
                tested[2] += 1;
                Some((f32v(wall_albedo), 10.0))
            } else if !touches(fw, i, j) {
                tested[3] += 1;
                Some(([0.0; 3], 0.0))
            } else {
                None
            };
            if let Some((want, want_z)) = want {
                assert_eq!(got, want, "pixel ({i}, {j})");
                let z = f64::from(out.depth[(j * w + i) as usize]);
                assert!(
                    (z - want_z).abs() <= 1e-6 * want_z,
                    "depth ({i}, {j}) = {z}"
                );
            }
        }
    }
    assert!(
        tested.iter().all(|&t| t >= 4),
        "too few pixels tested: {tested:?}"
    );
}

/// The renderer traces a pixel's primary rays in packets of four before shading them; the
/// pixel must be bit for bit the mean of its samples traced one by one (the same film points
/// from the pixel's generator, each through `trace_film_point`). (The shadow-ray packets are
/// checked against single rays in tests/kdtree.rs.)
#[test]
fn packet_traced_pixels_equal_sample_by_sample_tracing() {
    // The pixel traces its primary rays in packets and the shadow rays of all its samples
    // together; `trace_film_point` traces and shades one sample at a time. Radiance and
    // shadow fraction must agree bit for bit, with area, point and sphere lights.
    use svazek::raytrace::{render_pixel_with_shadow, trace_film_point};
    use svazek::sampling::stratified_2d;
    use svazek::scene::Light;
    let plain = default_scene().unwrap();
    let mut mixed = plain.clone();
    mixed.lights.push(Light::Point {
        position: DVec3::new(400.0, 500.0, 100.0),
        intensity: DVec3::splat(2.0e4),
    });
    mixed.lights.push(Light::Sphere {
        center: DVec3::new(150.0, 450.0, 300.0),
        radius: 20.0,
        radiance: DVec3::splat(0.5),
    });
    for (s, spp, light_samples) in [
        (&plain, 16, 1),
        (&plain, 7, 6),
        (&plain, 1, 4),
        (&mixed, 16, 1),
        (&mixed, 5, 3),
    ] {
        let opts = RenderOptions {
            spp,
            light_samples,
            ..RenderOptions::default()
        };
        let ctx = RenderContext::new(s, opts).unwrap();
        let (w, h) = (ctx.frame.width, ctx.frame.height);
        let mut scratch = Scratch::default();
        let mut counts = RayCounts::default();
        for (i, j) in [(w / 2, h / 2), (3, 5), (w / 3, 2 * h / 3), (w - 1, h - 1)] {
            let (got, got_shadow) = render_pixel_with_shadow(&ctx, i, j, &mut scratch, &mut counts);
            let mut rng = Rng::for_pixel(0, i, j, Purpose::Pixel);
            let mut film = Vec::new();
            stratified_2d(spp, &mut rng, &mut film);
            let (mut mean, mut shadow) = (DVec3::ZERO, 0.0);
            for (k, f) in film.iter().enumerate() {
                let (x, y) = (f64::from(i) + f.x, f64::from(j) + f.y);
                scratch.lit_area = 0.0;
                scratch.light_area = 0.0;
                let l = trace_film_point(&ctx, x, y, &mut rng, &mut scratch, &mut counts);
                mean += (l - mean) / (k + 1) as f64;
                let f = if scratch.light_area > 0.0 {
                    (scratch.lit_area / scratch.light_area).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                shadow += (f - shadow) / (k + 1) as f64;
            }
            let case = format!("pixel {i},{j}, spp {spp}, {} lights", s.lights.len());
            assert_eq!(got, mean, "{case}");
            assert_eq!(got_shadow, shadow, "{case}");
            assert!(
                got.max_element() > 0.0 || (i, j) == (w - 1, h - 1),
                "{case}"
            );
        }
    }
}
