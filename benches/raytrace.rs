//! A whole 512x512, 16-spp point-ray render of the real Cornell box (the embedded default
//! scene, one area light, light_samples 1), on all cores: what a bare `svazek` does, minus
//! loading and writing the PNG.
//!
//! In criterion's test mode (`cargo test --benches`, or `cargo bench -- --test`) the image is
//! 16x16 so the check stays quick.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use svazek::load::default_scene;
use svazek::raytrace::render;
use svazek::shading::{RenderContext, RenderOptions};

/// Whether criterion runs each benchmark only once as a smoke test: `--test`, or no
/// `--bench` (cargo test runs bench targets without it).
fn test_mode() -> bool {
    let args: Vec<String> = std::env::args().collect();
    args.iter().any(|a| a == "--test") || !args.iter().any(|a| a == "--bench")
}

fn render_cornell(c: &mut Criterion) {
    let mut scene = default_scene().expect("embedded scene loads");
    let side = if test_mode() { 16 } else { 512 };
    (scene.width, scene.height) = (side, side);
    let opts = RenderOptions {
        spp: 16,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&scene, opts).expect("default camera is valid");
    let mut g = c.benchmark_group("raytrace");
    g.sample_size(10);
    g.bench_function("cornell_box_512x512_16spp", |b| {
        b.iter(|| black_box(render(black_box(&ctx), &|_| {})))
    });
    g.finish();
}

criterion_group!(benches, render_cornell);
criterion_main!(benches);
