//! Cones against beams and point rays on the Cornell-like box (`test_scenes::cornell_like`):
//! - `flat`: flat shading, 64x64: cone (disk r = 0.5, exact), beam (box, exact), rays 16 spp;
//! - `sphere`: a sphere light (radius 40, radiance 20) replacing the ceiling light, full
//!   shading, 32x32: cone (exact shadow cones, spp 4 quadrature) against rays with the same
//!   disk filter (16 spp x 16 light samples);
//! - `area`: the box's own polygonal ceiling light, full shading, 32x32: cone (spp 4
//!   quadrature, 16 light samples per point, the shadow rays of a region's points traced
//!   together in packets) against rays with the same disk filter (16 spp x 16 light samples).
//!
//! Before timing (bench mode only), the error of each against a point-ray reference with the
//! same filter (1024 spp flat; 256 spp x 64 light samples sphere and area) is printed as the relative
//! RMS of the green channel. In criterion's test mode (`cargo bench -- --test`) images are
//! 8x8 and no reference is computed.
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use std::hint::black_box;
use svazek::raytrace::{Rendered, render, test_scenes::cornell_like};
use svazek::scene::Scene;
use svazek::shading::{Filter, Method, RenderContext, RenderOptions, Shading};

fn quiet(_: u64) {}

/// Criterion's smoke-test mode: `--test`, or no `--bench` (cargo test runs bench targets
/// without it).
fn test_mode() -> bool {
    let args: Vec<String> = std::env::args().collect();
    args.iter().any(|a| a == "--test") || !args.iter().any(|a| a == "--bench")
}

fn rel_rms(a: &Rendered, b: &Rendered) -> f64 {
    let (mut se, mut sr) = (0.0, 0.0);
    for (x, y) in a.rgb.iter().zip(&b.rgb) {
        se += f64::from(x[1] - y[1]).powi(2);
        sr += f64::from(y[1]).powi(2);
    }
    (se / sr.max(f64::MIN_POSITIVE)).sqrt()
}

fn sphere_scene(side: u32) -> Scene {
    let mut s = cornell_like(side, side);
    s.lights.clear();
    s.add_sphere_light(DVec3::new(278.0, 450.0, 280.0), 40.0, DVec3::splat(20.0));
    s
}

fn opts(method: Method, shading: Shading, spp: u32, ls: u32, filter: Filter) -> RenderOptions {
    RenderOptions {
        method,
        shading,
        spp,
        light_samples: ls,
        filter,
        ..RenderOptions::default()
    }
}

fn bench(c: &mut Criterion) {
    let disk = Filter::Disk { radius: 0.5 };
    let (flat_side, sphere_side) = if test_mode() { (8, 8) } else { (64, 32) };

    // Flat shading: exact coverage of the two filters against 16-spp rays.
    let flat = cornell_like(flat_side, flat_side);
    let cone_ctx =
        RenderContext::new(&flat, opts(Method::Cone, Shading::Flat, 1, 1, disk)).unwrap();
    let beam_ctx =
        RenderContext::new(&flat, opts(Method::Beam, Shading::Flat, 1, 1, Filter::Box)).unwrap();
    let ray_ctx = RenderContext::new(&flat, opts(Method::Ray, Shading::Flat, 16, 1, disk)).unwrap();
    if !test_mode() {
        let rf =
            RenderContext::new(&flat, opts(Method::Ray, Shading::Flat, 1024, 1, disk)).unwrap();
        let reference = render(&rf, &quiet);
        let cone = svazek::conetrace::render(&cone_ctx, &quiet);
        let ray = render(&ray_ctx, &quiet);
        eprintln!(
            "cones/flat error vs 1024-spp disk rays: cone {:.2e}, ray 16 spp {:.2e}",
            rel_rms(&cone.image, &reference),
            rel_rms(&ray, &reference)
        );
    }
    let mut g = c.benchmark_group("cones_flat");
    g.sample_size(10);
    g.bench_function("cone_disk", |b| {
        b.iter(|| black_box(svazek::conetrace::render(black_box(&cone_ctx), &quiet)))
    });
    g.bench_function("beam_box", |b| {
        b.iter(|| black_box(svazek::beamtrace::render(black_box(&beam_ctx), &quiet)))
    });
    g.bench_function("ray_disk_16spp", |b| {
        b.iter(|| black_box(render(black_box(&ray_ctx), &quiet)))
    });
    g.finish();

    // Sphere light: exact shadow cones against sampled shadows.
    let sph = sphere_scene(sphere_side);
    let cone_ctx = RenderContext::new(&sph, opts(Method::Cone, Shading::Full, 4, 1, disk)).unwrap();
    let ray_ctx = RenderContext::new(&sph, opts(Method::Ray, Shading::Full, 16, 16, disk)).unwrap();
    if !test_mode() {
        let rf = RenderContext::new(&sph, opts(Method::Ray, Shading::Full, 256, 64, disk)).unwrap();
        let reference = render(&rf, &quiet);
        let cone = svazek::conetrace::render(&cone_ctx, &quiet);
        let ray = render(&ray_ctx, &quiet);
        eprintln!(
            "cones/sphere error vs 256x64 disk rays: cone {:.2e} ({} shadow cones, {} \
             fallbacks), ray 16x16 {:.2e}",
            rel_rms(&cone.image, &reference),
            cone.stats.shadow_cones,
            cone.stats.shadow_fallbacks,
            rel_rms(&ray, &reference)
        );
    }
    let mut g = c.benchmark_group("cones_sphere");
    g.sample_size(10);
    g.bench_function("cone_exact_shadows", |b| {
        b.iter(|| black_box(svazek::conetrace::render(black_box(&cone_ctx), &quiet)))
    });
    g.bench_function("ray_16spp_16ls", |b| {
        b.iter(|| black_box(render(black_box(&ray_ctx), &quiet)))
    });
    g.finish();

    // The polygonal ceiling light: sampled shadows, cast by shadow rays.
    let area = cornell_like(sphere_side, sphere_side);
    let cone_ctx =
        RenderContext::new(&area, opts(Method::Cone, Shading::Full, 4, 16, disk)).unwrap();
    let ray_ctx =
        RenderContext::new(&area, opts(Method::Ray, Shading::Full, 16, 16, disk)).unwrap();
    if !test_mode() {
        let rf =
            RenderContext::new(&area, opts(Method::Ray, Shading::Full, 256, 64, disk)).unwrap();
        let reference = render(&rf, &quiet);
        let cone = svazek::conetrace::render(&cone_ctx, &quiet);
        let ray = render(&ray_ctx, &quiet);
        eprintln!(
            "cones/area error vs 256x64 disk rays: cone {:.2e} ({} shadow rays), ray 16x16 \
             {:.2e} ({} shadow rays)",
            rel_rms(&cone.image, &reference),
            cone.image.counts.shadow,
            rel_rms(&ray, &reference),
            ray.counts.shadow
        );
    }
    let mut g = c.benchmark_group("cones_area");
    g.sample_size(10);
    g.bench_function("cone_16ls", |b| {
        b.iter(|| black_box(svazek::conetrace::render(black_box(&cone_ctx), &quiet)))
    });
    g.bench_function("ray_16spp_16ls", |b| {
        b.iter(|| black_box(render(black_box(&ray_ctx), &quiet)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
