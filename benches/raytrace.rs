//! A whole 512x512, 16-spp point-ray render of the Cornell-like box (one area light,
//! light_samples 1), on all cores.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use svazek::raytrace::{render, test_scenes::cornell_like};
use svazek::shading::{RenderContext, RenderOptions};

fn render_box(c: &mut Criterion) {
    let scene = cornell_like(512, 512);
    let opts = RenderOptions {
        spp: 16,
        ..RenderOptions::default()
    };
    let ctx = RenderContext::new(&scene, opts).unwrap();
    let mut g = c.benchmark_group("raytrace");
    g.sample_size(10);
    g.bench_function("cornell_like_512x512_16spp", |b| {
        b.iter(|| black_box(render(black_box(&ctx), &|_| {})))
    });
    g.finish();
}

criterion_group!(benches, render_box);
criterion_main!(benches);
