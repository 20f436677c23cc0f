//! Exact shadow irradiance per shading point against sampled shadows with 1, 16 and 256 light
//! samples, on the same visible points of the Cornell box (`default_scene`, 512 x 512): the
//! hits of camera rays through 1024 pixel centres, in three sets:
//! - `sparse`: every 16th pixel of the whole image (no two points share a coherence cell);
//! - `tile_penumbra`: a contiguous 32 x 32 pixel block of floor in the short block's penumbra
//!   (pixels 100..132 x 420..452: every point needs a partition);
//! - `tile_lit`: a contiguous 32 x 32 block of lit floor (pixels 300..332 x 400..432).
//!
//! Each iteration shades all 1024 points with a fresh scratch (cold candidate cache, as a
//! render tile starts). Divide by 1024 for the time per point.
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use std::hint::black_box;
use svazek::load::default_scene;
use svazek::sampling::Rng;
use svazek::shading::{RayCounts, RenderContext, RenderOptions, Scratch, Shadows, irradiance};

fn points(ctx: &RenderContext, pixels: &[(u32, u32)]) -> Vec<(DVec3, DVec3, u32)> {
    let mut out = Vec::new();
    for &(i, j) in pixels {
        {
            let ray = ctx
                .frame
                .primary_ray(f64::from(i) + 0.5, f64::from(j) + 0.5);
            let Some(hit) = ctx.kd.intersect(&ray, 0.0, f64::INFINITY) else {
                continue;
            };
            let [a, b, c] = ctx.kd.triangle(hit.tri);
            let p = a * (1.0 - hit.u - hit.v) + b * hit.u + c * hit.v;
            let mut n = (b - a).cross(c - a).normalize();
            if n.dot(ray.dir) > 0.0 {
                n = -n;
            }
            out.push((p, n, ctx.scene.tri_polygon[hit.tri as usize]));
        }
    }
    out
}

#[inline(never)]
fn shade_all(ctx: &RenderContext, pts: &[(DVec3, DVec3, u32)]) -> DVec3 {
    let (mut s, mut c, mut rng) = (Scratch::default(), RayCounts::default(), Rng::new(1, 1));
    let mut acc = DVec3::ZERO;
    for &(p, n, poly) in pts {
        acc += irradiance(ctx, p, n, Some(poly), &mut rng, &mut s, &mut c);
    }
    acc
}

fn shadows(c: &mut Criterion) {
    let mut scene = default_scene().unwrap();
    scene.width = 512;
    scene.height = 512;
    let mut g = c.benchmark_group("shadows_1024_points");
    g.sample_size(10);
    let configs = [
        ("exact", Shadows::Exact, 1),
        ("sampled_1", Shadows::Sampled, 1),
        ("sampled_16", Shadows::Sampled, 16),
        ("sampled_256", Shadows::Sampled, 256),
    ];
    let block = |i0: u32, j0: u32| -> Vec<(u32, u32)> {
        (j0..j0 + 32)
            .flat_map(|j| (i0..i0 + 32).map(move |i| (i, j)))
            .collect()
    };
    let sparse: Vec<(u32, u32)> = (0..32)
        .flat_map(|j| (0..32).map(move |i| (8 + 16 * i, 8 + 16 * j)))
        .collect();
    let sets = [
        ("sparse", sparse),
        ("tile_penumbra", block(100, 420)),
        ("tile_lit", block(300, 400)),
    ];
    for (set, pixels) in &sets {
        for (name, shadows, light_samples) in configs {
            let opts = RenderOptions {
                shadows,
                light_samples,
                ..RenderOptions::default()
            };
            let ctx = RenderContext::new(&scene, opts).unwrap();
            let pts = points(&ctx, pixels);
            g.bench_function(format!("{set}/{name}"), |b| {
                b.iter(|| black_box(shade_all(black_box(&ctx), black_box(&pts))))
            });
        }
    }
    g.finish();
}

/// Whole renders, the comparison: the Cornell box at 512 x 512 (24 x 24 in
/// criterion's test mode), full shading, 1 spp (the same camera samples for every render),
/// exact shadow beams against 1, 4, 16 and 64 light samples per camera sample (256 and 1024
/// are in `svazek sweep`'s shadow comparison; here they would take minutes per sample).
fn renders(c: &mut Criterion) {
    let test = std::env::args().any(|a| a == "--test") || !std::env::args().any(|a| a == "--bench");
    let size = if test { 24 } else { 512 };
    let mut scene = default_scene().unwrap();
    scene.width = size;
    scene.height = size;
    let mut g = c.benchmark_group("shadows_render_512");
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_millis(500));
    g.measurement_time(std::time::Duration::from_secs(3));
    let mut configs = vec![("exact".to_string(), Shadows::Exact, 1)];
    for n in [1, 4, 16, 64] {
        configs.push((format!("sampled_{n}"), Shadows::Sampled, n));
    }
    for (name, shadows, light_samples) in configs {
        let opts = RenderOptions {
            spp: 1,
            shadows,
            light_samples,
            ..RenderOptions::default()
        };
        let ctx = RenderContext::new(&scene, opts).unwrap();
        g.bench_function(name, |b| {
            b.iter(|| black_box(svazek::raytrace::render(black_box(&ctx), &|_| {})))
        });
    }
    g.finish();
}

/// A tessellated closed occluder: `scenes/icosphere.toml` (a 320-triangle sphere over a floor
/// under a square light), 96 x 96 (24 x 24 in test mode), 1 spp: exact shadows with the
/// closed-mesh culling (`solids`, the default), without it (`no_solids`, every facet of the
/// sphere projected) and sampled shadows with 16 light samples, in one run.
fn closed_mesh(c: &mut Criterion) {
    let test = std::env::args().any(|a| a == "--test") || !std::env::args().any(|a| a == "--bench");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/icosphere.toml");
    let mut scene = svazek::load::load_scene(&path).unwrap();
    let size = if test { 24 } else { 96 };
    scene.width = size;
    scene.height = size;
    let mut g = c.benchmark_group("shadows_icosphere");
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_millis(500));
    g.measurement_time(std::time::Duration::from_secs(3));
    for (name, shadows, light_samples, cull) in [
        ("exact_solids", Shadows::Exact, 1, true),
        ("exact_no_solids", Shadows::Exact, 1, false),
        ("sampled_16", Shadows::Sampled, 16, true),
    ] {
        let opts = RenderOptions {
            spp: 1,
            shadows,
            light_samples,
            ..RenderOptions::default()
        };
        let mut ctx = RenderContext::new(&scene, opts).unwrap();
        if !cull {
            ctx.solids = svazek::shadow::Solids::none();
        }
        g.bench_function(name, |b| {
            b.iter(|| black_box(svazek::raytrace::render(black_box(&ctx), &|_| {})))
        });
    }
    g.finish();
}

/// Round area lights as polygons of many vertices: a floor, a square occluder at height 1 and
/// a disk light of radius 0.5 at height 2 as one face of `n` = 4, 64 and 256 vertices (the
/// 4-gon a square), 48 x 48 (24 x 24 in test mode), 1 spp: exact shadows against 16 light
/// samples, in one run. The per-point cost of exact shadows grows with the light's vertex
/// count (Lambert's sum and the clipping are O(n); the boundary path's tests of the occluders'
/// clipped edges against the light are O(n) per edge).
fn disk_light(c: &mut Criterion) {
    use svazek::scene::{Camera, Material, Scene};
    let test = std::env::args().any(|a| a == "--test") || !std::env::args().any(|a| a == "--bench");
    let size = if test { 24 } else { 48 };
    let mut g = c.benchmark_group("shadows_disk_light");
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_millis(500));
    g.measurement_time(std::time::Duration::from_secs(3));
    for n in [4u32, 64, 256] {
        let cam = Camera {
            eye: DVec3::new(0.0, 3.0, -4.0),
            target: DVec3::new(0.0, 0.3, 0.0),
            up: DVec3::Y,
            fov_y_deg: 60.0,
        };
        let mut s = Scene::new(cam, size, size);
        let mut mat = |emission: DVec3| {
            s.add_material(Material {
                name: "m".into(),
                albedo: DVec3::splat(0.5),
                emission,
            })
        };
        let (grey, light) = (mat(DVec3::ZERO), mat(DVec3::splat(5.0)));
        let p = DVec3::new;
        let quad = |x0: f64, x1: f64, z0: f64, z1: f64, y: f64| {
            [p(x0, y, z0), p(x0, y, z1), p(x1, y, z1), p(x1, y, z0)]
        };
        s.add_polygon(&quad(-3.0, 3.0, -3.0, 3.0, 0.0), grey)
            .unwrap();
        s.add_polygon(&quad(-0.1, 0.7, -0.3, 0.2, 1.0), grey)
            .unwrap();
        // Counter-clockwise in (x, z): facing down.
        let disk: Vec<DVec3> = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / f64::from(n);
                p(0.5 * a.cos(), 2.0, 0.5 * a.sin())
            })
            .collect();
        s.add_polygon(&disk, light).unwrap();
        for (name, shadows, light_samples) in [
            ("exact", Shadows::Exact, 1),
            ("sampled_16", Shadows::Sampled, 16),
        ] {
            let opts = RenderOptions {
                spp: 1,
                shadows,
                light_samples,
                ..RenderOptions::default()
            };
            let ctx = RenderContext::new(&s, opts).unwrap();
            g.bench_function(format!("{n}/{name}"), |b| {
                b.iter(|| black_box(svazek::raytrace::render(black_box(&ctx), &|_| {})))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, shadows, renders, closed_mesh, disk_light);
criterion_main!(benches);
