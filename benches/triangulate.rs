//! Triangulating one face of many vertices: a disk (every corner convex) and a star
//! (alternate corners reflex) of 8000 vertices, by `triangulate` (the loader's path: for
//! simple faces of `DELAUNAY_MIN_VERTICES` or more a constrained Delaunay triangulation) and
//! by ear clipping walking the ring for every candidate ear (`triangulate_walking`, the code
//! before; ear clipping with the reflex vertices in a grid, the path of large non-simple
//! faces, gives the same triangles: unit test
//! `ear_grid_gives_the_same_triangles_as_walking_the_ring`).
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
    for (name, pts) in [("disk8000", ring(8000, 1.0)), ("star8000", ring(8000, 0.5))] {
        let (a, b) = (
            triangulate(&pts).unwrap(),
            triangulate_walking(&pts).unwrap(),
        );
        assert_eq!(a.tris.len(), b.tris.len());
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
