//! The beam renderer against point rays on the Cornell box (default scene) at 512 x 512, flat
//! and full shading (one area light, light_samples 1): the beam render and point rays at
//! 1, 4, 16, 64 spp, each timed by criterion; each one's RMSE against a 4096-spp point-ray
//! reference is computed once in the setup and printed (eprintln).
//!
//! The reference is cached as an EXR under `target/beam-bench/`, keyed by scene, size and
//! options; delete it to recompute. In criterion's test mode (`cargo test --all-targets`,
//! `--test`) the image is 32 x 32 and the reference 64 spp, not cached.
mod common;

use common::{opts, rmse, test_mode};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::PathBuf;
use svazek::beamtrace::{BeamParams, render_with};
use svazek::load::default_scene;
use svazek::output::Image;
use svazek::raytrace::{Rendered, render};
use svazek::scene::Scene;
use svazek::shading::{RenderContext, RenderOptions, Shading};

fn no_progress(_: u64) {}

fn to_image(r: &Rendered) -> Image {
    Image {
        width: r.width,
        height: r.height,
        rgb: r.rgb.clone(),
        layers: Vec::new(),
    }
}

/// The point-ray reference, from the cache when present (only outside test mode).
fn reference(scene: &Scene, o: RenderOptions, name: &str) -> Vec<[f32; 3]> {
    let key = format!(
        "cornell-default-{}x{}-{:?}-spp{}-ls{}-seed{}.exr",
        scene.width, scene.height, o.shading, o.spp, o.light_samples, o.seed
    );
    let path: PathBuf = [env!("CARGO_MANIFEST_DIR"), "target", "beam-bench", &key]
        .iter()
        .collect();
    let cache = !test_mode();
    if cache
        && let Ok(img) = Image::read(&path)
        && (img.width, img.height) == (scene.width, scene.height)
    {
        eprintln!("{name}: reference from {}", path.display());
        return img.rgb;
    }
    eprintln!("{name}: rendering the {}-spp reference ...", o.spp);
    let ctx = RenderContext::new(scene, o).unwrap();
    let r = render(&ctx, &no_progress);
    if cache {
        let _ = std::fs::create_dir_all(path.parent().unwrap());
        if let Err(e) = to_image(&r).write_exr(&path) {
            eprintln!("{name}: cannot cache the reference: {e}");
        }
    }
    r.rgb
}

fn bench_shading(c: &mut Criterion, shading: Shading, name: &str) {
    let size = if test_mode() { 32 } else { 512 };
    let ref_spp = if test_mode() { 64 } else { 4096 };
    let mut scene = default_scene().unwrap();
    scene.width = size;
    scene.height = size;
    let want = reference(&scene, opts(shading, ref_spp, 4096), name);
    // The beam at equal light samples: quadrature density 4 points per pixel area (full
    // shading); flat shading does not use it.
    let beam_ctx = RenderContext::new(&scene, opts(shading, 4, 0)).unwrap();
    let params = BeamParams::default();
    let b = render_with(&beam_ctx, &params, &no_progress);
    eprintln!(
        "{name} {size}x{size}: beam RMSE {:.6} (fallback pixels {}, regions {})",
        rmse(&b.image.rgb, &want),
        b.stats.fallbacks,
        b.stats.regions
    );
    let ray_ctx: Vec<(u32, RenderContext)> = [1, 4, 16, 64]
        .iter()
        .map(|&spp| {
            (
                spp,
                RenderContext::new(&scene, opts(shading, spp, 0)).unwrap(),
            )
        })
        .collect();
    for (spp, ctx) in &ray_ctx {
        let r = render(ctx, &no_progress);
        eprintln!(
            "{name} {size}x{size}: ray {spp} spp RMSE {:.6}",
            rmse(&r.rgb, &want)
        );
    }
    let mut g = c.benchmark_group(format!("beam_{name}"));
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_millis(500));
    g.measurement_time(std::time::Duration::from_secs(2));
    g.bench_function("beam", |bn| {
        bn.iter(|| black_box(render_with(black_box(&beam_ctx), &params, &no_progress)))
    });
    for (spp, ctx) in &ray_ctx {
        g.bench_function(format!("ray_{spp}spp"), |bn| {
            bn.iter(|| black_box(render(black_box(ctx), &no_progress)))
        });
    }
    g.finish();
}

fn flat(c: &mut Criterion) {
    bench_shading(c, Shading::Flat, "flat");
}

fn full(c: &mut Criterion) {
    bench_shading(c, Shading::Full, "full");
}

/// One face of many vertices: a star of 4000 vertices (alternate corners at radius 1 and
/// 0.5) filling most of a 64 x 64 image, under a point light, full shading: the beam render
/// and 16-spp point rays. The beam renderer finds each quadrature point's triangle on such a
/// face through the KD-tree (`beamtrace::HIT_POLYGON_KD_MIN_TRIS`); before, by a loop over the
/// face's 3998 triangles.
fn large_face(c: &mut Criterion) {
    use glam::DVec3;
    use svazek::scene::{Camera, Material};
    let cam = Camera {
        eye: DVec3::new(0.0, 0.0, -2.2),
        target: DVec3::ZERO,
        up: DVec3::Y,
        fov_y_deg: 60.0,
    };
    let mut scene = Scene::new(cam, 64, 64);
    let m = scene.add_material(Material::default_grey());
    let star: Vec<DVec3> = (0..4000)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 4000.0;
            let r = if k % 2 == 0 { 1.0 } else { 0.5 };
            DVec3::new(r * a.cos(), r * a.sin(), 0.0)
        })
        .collect();
    scene.add_polygon(&star, m).unwrap();
    scene.add_point_light(DVec3::new(0.3, 0.4, -1.5), DVec3::splat(2.0));
    let beam_ctx = RenderContext::new(&scene, opts(Shading::Full, 4, 0)).unwrap();
    let ray_ctx = RenderContext::new(&scene, opts(Shading::Full, 16, 0)).unwrap();
    let params = BeamParams::default();
    let b = render_with(&beam_ctx, &params, &no_progress);
    eprintln!(
        "large face: {} fallback pixels of {}, {} regions",
        b.stats.fallbacks,
        64 * 64,
        b.stats.regions
    );
    let mut g = c.benchmark_group("beam_large_face");
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_millis(500));
    g.measurement_time(std::time::Duration::from_secs(2));
    g.bench_function("beam", |bn| {
        bn.iter(|| black_box(render_with(black_box(&beam_ctx), &params, &no_progress)))
    });
    g.bench_function("ray_16spp", |bn| {
        bn.iter(|| black_box(render(black_box(&ray_ctx), &no_progress)))
    });
    g.finish();
}

/// One self-crossing face of 20 000 random vertices in the unit square (an independent
/// review's input): too large to partition by winding, so it is ear-clipped into long
/// overlapping slivers, thousands over each pixel, one id and one plane (a "group" for the
/// quadtree's cover test). Under a point light, full shading, 32 x 32, one thread: the beam
/// render against the cone render and 16-spp point rays. The beam's cover test searched
/// every member's edges for each edge, O(n^2) per square; it now uses a per-tile index
/// (`beamtrace::EdgeMates`).
fn self_crossing_face(c: &mut Criterion) {
    use glam::DVec3;
    use svazek::scene::{Camera, Material};
    use svazek::shading::Method;
    let cam = Camera {
        eye: DVec3::new(0.5, 0.5, -3.0),
        target: DVec3::new(0.5, 0.5, 0.0),
        up: DVec3::Y,
        fov_y_deg: 30.0,
    };
    let mut scene = Scene::new(cam, 32, 32);
    let m = scene.add_material(Material::default_grey());
    // splitmix64: a fixed loop, the same on every machine
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let n = if test_mode() { 2000 } else { 20_000 };
    let loop_: Vec<DVec3> = (0..n).map(|_| DVec3::new(next(), next(), 0.0)).collect();
    scene.add_polygon(&loop_, m).unwrap();
    scene.add_point_light(DVec3::new(0.5, 0.5, -1.0), DVec3::splat(1.0));
    let with = |method, spp| {
        let o = RenderOptions {
            method,
            ..opts(Shading::Full, spp, 0)
        };
        RenderContext::new(&scene, o).unwrap()
    };
    let (beam_ctx, cone_ctx, ray_ctx) = (
        with(Method::Beam, 4),
        with(Method::Cone, 4),
        with(Method::Ray, 16),
    );
    let params = BeamParams::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut g = c.benchmark_group("beam_self_crossing_face");
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_millis(500));
    g.measurement_time(std::time::Duration::from_secs(4));
    g.bench_function("beam", |bn| {
        bn.iter(|| pool.install(|| black_box(render_with(&beam_ctx, &params, &no_progress))))
    });
    g.bench_function("cone", |bn| {
        bn.iter(|| pool.install(|| black_box(svazek::render(&cone_ctx, &no_progress))))
    });
    g.bench_function("ray_16spp", |bn| {
        bn.iter(|| pool.install(|| black_box(render(&ray_ctx, &no_progress))))
    });
    g.finish();
}

criterion_group!(benches, flat, full, large_face, self_crossing_face);
criterion_main!(benches);
