//! Triangulating one face of many vertices: a disk (every corner convex) and a star
//! (alternate corners reflex) of 8000 vertices, and self-crossing faces of 150 and 2000 random
//! points, by `triangulate` (the loader's path: for simple and weakly simple faces of
//! `DELAUNAY_MIN_VERTICES` or more a constrained Delaunay triangulation, else ear clipping
//! with the reflex vertices in a grid and, once a face needed a relaxed clip, at most
//! `EAR_RELAXED_LAP` candidates per search for a proper ear; then for a face that is not
//! simple the partition of its nonzero-winding region, within `WINDING_MAX_CROSSINGS`: the
//! 150 points cross about 2900 times, the 2000 beyond it) and by `triangulate_walking` (the
//! code before: ear clipping walking the ring for every candidate ear, whole laps, no
//! partition).
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use std::hint::black_box;
use svazek::triangulate::{triangulate, triangulate_walking};

fn ring(n: usize, inner: f64) -> Vec<DVec3> {
    (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            let r = if k % 2 == 0 { 1.0 } else { inner };
            DVec3::new(r * a.cos(), 0.0, r * a.sin())
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("triangulate");
    g.sample_size(10);
    // A self-crossing face: 2000 random points in the unit square (ear clipping only).
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut r = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let random: Vec<DVec3> = (0..2000).map(|_| DVec3::new(r(), 0.0, r())).collect();
    let random150: Vec<DVec3> = (0..150).map(|_| DVec3::new(r(), 0.0, r())).collect();
    for (name, pts) in [
        ("disk8000", ring(8000, 1.0)),
        ("star8000", ring(8000, 0.5)),
        ("random2000", random),
        ("random150", random150),
    ] {
        let (a, b) = (
            triangulate(&pts).unwrap(),
            triangulate_walking(&pts).unwrap(),
        );
        // The same count for simple faces; a self-crossing one clips spikes without a
        // triangle, so its count may differ, and a partitioned one has a triangle or two
        // per crossing.
        assert!(a.partition || a.tris.len().abs_diff(b.tris.len()) <= pts.len() / 4);
        g.bench_function(format!("{name}/triangulate"), |b| {
            b.iter(|| triangulate(black_box(&pts)).map(|t| t.tris.len()))
        });
        g.bench_function(format!("{name}/ear_walk"), |b| {
            b.iter(|| triangulate_walking(black_box(&pts)).map(|t| t.tris.len()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
