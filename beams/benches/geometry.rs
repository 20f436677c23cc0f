//! Benchmarks of the beam and cone geometry kernels (one call each; box tests averaged over a
//! fixed set of 64 boxes mixing the three verdicts).
use beams::Aabb;
use beams::area::{polygon_disk_area, polygon_ellipse_area};
use beams::beam::{Beam, Frame};
use beams::clip::{ClipScratch, project_polygon, project_polygon_with};
use beams::cone::{Cone, Ellipse};
use beams::cull::{BeamCuller, ConeCuller};
use beams::irradiance::lambert;
use criterion::{Criterion, criterion_group, criterion_main};
use glam::{DVec2, DVec3};
use std::hint::black_box;

fn pixel_frame() -> Frame {
    // A 512 x 512 camera with fov 37 degrees at the origin looking down +z.
    let h = (37f64.to_radians() / 2.0).tan();
    let px = 2.0 * h / 512.0;
    Frame {
        origin: DVec3::new(-h, h, 1.0),
        u: DVec3::new(px, 0.0, 0.0),
        v: DVec3::new(0.0, -px, 0.0),
    }
}

fn pixel_beam() -> Beam {
    let sec = vec![
        DVec2::new(200.0, 300.0),
        DVec2::new(201.0, 300.0),
        DVec2::new(201.0, 301.0),
        DVec2::new(200.0, 301.0),
    ];
    Beam::new(DVec3::ZERO, pixel_frame(), sec, 0.0, f64::INFINITY).unwrap()
}

fn boxes() -> Vec<Aabb> {
    // Boxes along and around the pixel's ray at several depths and sizes.
    let b = pixel_beam();
    let (o, d) = b.ray(DVec2::new(200.5, 300.5));
    (0..64)
        .map(|i| {
            let t = 1.0 + (i % 8) as f64 * 50.0;
            let s = 0.001 * (1 + i / 8) as f64 * t;
            let off = DVec3::new(((i * 7) % 5) as f64 - 2.0, ((i * 3) % 5) as f64 - 2.0, 0.0) * s;
            let c = o + t * d + off;
            Aabb::new(c - DVec3::splat(s), c + DVec3::splat(s))
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let square = [
        DVec2::new(-0.6, -0.6),
        DVec2::new(0.7, -0.5),
        DVec2::new(0.6, 0.8),
        DVec2::new(-0.5, 0.6),
    ];
    c.bench_function("polygon_disk_area (quad crossing the circle)", |b| {
        b.iter(|| polygon_disk_area(black_box(&square), black_box(DVec2::new(0.1, 0.0)), 0.8))
    });
    let e = Ellipse {
        center: DVec2::new(0.1, 0.0),
        semi_axes: DVec2::new(0.9, 0.4),
        angle: 0.3,
    };
    c.bench_function("polygon_ellipse_area (quad crossing the ellipse)", |b| {
        b.iter(|| polygon_ellipse_area(black_box(&square), black_box(&e)))
    });
    let light = [
        DVec3::new(343.0, 548.7, 227.0),
        DVec3::new(343.0, 548.7, 332.0),
        DVec3::new(213.0, 548.7, 332.0),
        DVec3::new(213.0, 548.7, 227.0),
    ];
    c.bench_function("lambert (quad light, no horizon cut)", |b| {
        b.iter(|| {
            lambert(
                black_box(DVec3::new(278.0, 0.0, 280.0)),
                black_box(DVec3::Y),
                black_box(&light),
            )
        })
    });
    c.bench_function("lambert (quad light straddling the horizon)", |b| {
        b.iter(|| {
            lambert(
                black_box(DVec3::new(278.0, 548.0, 280.0)),
                black_box(DVec3::new(0.0, 0.6, 0.8)),
                black_box(&light),
            )
        })
    });
    let bx = boxes();
    let culler = BeamCuller::new(&pixel_beam());
    c.bench_function("beam-box classify (x64 boxes)", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for x in &bx {
                n += culler.classify(black_box(x)) as u32;
            }
            n
        })
    });
    let cone = Cone::new(
        DVec3::ZERO,
        pixel_frame(),
        Ellipse::circle(DVec2::new(200.5, 300.5), 0.71),
        0.0,
        f64::INFINITY,
    )
    .unwrap();
    let cc = ConeCuller::new(&cone);
    c.bench_function("cone-box classify (x64 boxes)", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for x in &bx {
                n += cc.classify(black_box(x)) as u32;
            }
            n
        })
    });
    c.bench_function("BeamCuller::new (pixel beam)", |b| {
        let beam = pixel_beam();
        b.iter(|| BeamCuller::new(black_box(&beam)))
    });
    let beam = pixel_beam();
    let (o, d) = beam.ray(DVec2::new(200.5, 300.5));
    let hit = o + 300.0 * d;
    let tri = [
        hit + DVec3::new(-0.4, -0.3, 0.1),
        hit + DVec3::new(0.5, -0.2, -0.1),
        hit + DVec3::new(0.0, 0.6, 0.05),
    ];
    c.bench_function("project_polygon (triangle across the pixel)", |b| {
        b.iter(|| project_polygon(black_box(&beam), black_box(&tri), &[], 0))
    });
    let mut scratch = ClipScratch::default();
    c.bench_function("project_polygon_with (scratch reused)", |b| {
        b.iter(|| project_polygon_with(&mut scratch, black_box(&beam), black_box(&tri), &[], 0))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
