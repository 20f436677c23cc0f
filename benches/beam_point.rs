//! Exact point-light shadow edges in the beam renderer against shadow rays at its quadrature
//! points and against point rays (`cargo bench --bench beam_point`). In criterion's test mode
//! (`cargo test --all-targets`) the image is 24 x 24 and the reference 64 spp.
mod common;

use common::{opts, rmse, test_mode};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use svazek::beamtrace::{BeamParams, render_with};
use svazek::raytrace::render;
use svazek::shading::{RenderContext, Shading};

fn no_progress(_: u64) {}

/// The Cornell box under a point light (scenes/cornell-point.toml), 128 x 128, full shading:
/// the beam with exact shadow edges, the beam with shadow rays at its quadrature points
/// (`exact_point_shadows: false`) and point rays, each's RMSE against a 1024-spp point-ray
/// render (point lights: no light sampling noise, only pixel coverage) printed once.
fn point_light(c: &mut Criterion) {
    let size = if test_mode() { 24 } else { 128 };
    let ref_spp = if test_mode() { 64 } else { 1024 };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell-point.toml");
    let mut scene = svazek::load::load_scene(std::path::Path::new(path)).unwrap();
    scene.width = size;
    scene.height = size;
    let ctx = |spp| RenderContext::new(&scene, opts(Shading::Full, spp, 0)).unwrap();
    let want = render(&ctx(ref_spp), &no_progress).rgb;
    let beam_ctx = ctx(4);
    let exact = BeamParams::default();
    let rays_at_points = BeamParams {
        exact_point_shadows: false,
        ..BeamParams::default()
    };
    for (label, params) in [
        ("beam exact edges", &exact),
        ("beam shadow rays", &rays_at_points),
    ] {
        let b = render_with(&beam_ctx, params, &no_progress);
        eprintln!(
            "point {size}x{size}: {label} (4 points per pixel) RMSE {:.6}; {:?}",
            rmse(&b.image.rgb, &want),
            b.stats
        );
    }
    let ray_ctx: Vec<(u32, RenderContext)> = [4, 16, 64].iter().map(|&s| (s, ctx(s))).collect();
    for (spp, c) in &ray_ctx {
        let r = render(c, &no_progress);
        eprintln!(
            "point {size}x{size}: ray {spp} spp RMSE {:.6}",
            rmse(&r.rgb, &want)
        );
    }
    let mut g = c.benchmark_group("beam_point");
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_millis(500));
    g.measurement_time(std::time::Duration::from_secs(2));
    g.bench_function("beam_exact_edges", |bn| {
        bn.iter(|| black_box(render_with(black_box(&beam_ctx), &exact, &no_progress)))
    });
    g.bench_function("beam_shadow_rays", |bn| {
        bn.iter(|| {
            black_box(render_with(
                black_box(&beam_ctx),
                &rays_at_points,
                &no_progress,
            ))
        })
    });
    for (spp, c) in &ray_ctx {
        g.bench_function(format!("ray_{spp}spp"), |bn| {
            bn.iter(|| black_box(render(black_box(c), &no_progress)))
        });
    }
    g.finish();
}

criterion_group!(benches, point_light);
criterion_main!(benches);
