//! Partition time against the number of facet edges crossing a pixel-sized (1 x 1) section.
//!
//! Each crossing edge is the edge of a long triangle whose other two edges stay far from the
//! section; depths are constant per triangle (no depth-flip segments), so "n edges" means
//! exactly n constraint segments besides the section's border. n = 0 is one triangle covering
//! the section (the no-edge fast path). Group `partition_edges_in_pixel` returns a fresh
//! `Partition` per call; `partition_into_edges_in_pixel` reuses one. Both take the default
//! paths: the no-edge fast path for n = 0, the split path (convex cells, no triangulation) for
//! 1 <= n <= `SPLIT_MAX_LINES`. `partition_general_edges_in_pixel` forces the general path
//! (arrangement and spade triangulation) with `set_fast_paths(false)`.

use beams::partition::{Partitioner, PathTaken};
use beams::{Facet, Partition};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::{DVec2, DVec3};
use std::hint::black_box;

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` long triangles, each with one edge through the unit square.
fn crossing_triangles(n: usize, seed: u64) -> Vec<Facet> {
    let mut rng = Lcg(seed);
    if n == 0 {
        return vec![Facet {
            id: 0,
            verts: vec![
                DVec2::new(-20.0, -20.0),
                DVec2::new(20.0, -20.0),
                DVec2::new(0.0, 30.0),
            ],
            inv_depth: DVec3::new(0.0, 0.0, 1.0),
            inv_depth_err: DVec3::ZERO,
        }];
    }
    (0..n)
        .map(|k| {
            // a line through a random point of the square, random direction
            let c = DVec2::new(0.1 + 0.8 * rng.next(), 0.1 + 0.8 * rng.next());
            let ang = std::f64::consts::PI * rng.next();
            let d = DVec2::new(ang.cos(), ang.sin());
            let side = d.perp() * if rng.next() < 0.5 { 1.0 } else { -1.0 };
            Facet {
                id: k as u32,
                verts: vec![c - d * 50.0, c + d * 50.0, c + side * 40.0],
                inv_depth: DVec3::new(0.0, 0.0, 1.0 + rng.next()),
                inv_depth_err: DVec3::ZERO,
            }
        })
        .collect()
}

fn bench_partition(c: &mut Criterion) {
    let section = [
        DVec2::new(0.0, 0.0),
        DVec2::new(1.0, 0.0),
        DVec2::new(1.0, 1.0),
        DVec2::new(0.0, 1.0),
    ];
    let mut group = c.benchmark_group("partition_edges_in_pixel");
    for n in [0usize, 1, 2, 4, 8, 16, 64, 256] {
        let facets = crossing_triangles(n, 0x5eed + n as u64);
        let mut part = Partitioner::new();
        // check once that the input is usable and takes the path described above
        part.partition(&section, &facets).expect("benchmark input");
        let want = if n == 0 {
            PathTaken::NoEdge
        } else {
            PathTaken::Split
        };
        assert_eq!(part.last_path(), want, "{n} edges");
        group.bench_with_input(BenchmarkId::from_parameter(n), &facets, |b, f| {
            b.iter(|| black_box(part.partition(black_box(&section), black_box(f))))
        });
    }
    group.finish();
    // The same with a kept `Partition` (`partition_into`: no allocation once warm).
    let mut group = c.benchmark_group("partition_into_edges_in_pixel");
    for n in [0usize, 1, 2, 4, 8, 16, 64, 256] {
        let facets = crossing_triangles(n, 0x5eed + n as u64);
        let mut part = Partitioner::new();
        let mut out = Partition::default();
        group.bench_with_input(BenchmarkId::from_parameter(n), &facets, |b, f| {
            b.iter(|| {
                part.partition_into(black_box(&section), black_box(f), &mut out)
                    .expect("benchmark input");
                black_box(out.regions.len())
            })
        });
    }
    group.finish();
    // The general path (arrangement + constrained triangulation) on the same inputs.
    let mut group = c.benchmark_group("partition_general_edges_in_pixel");
    for n in [1usize, 4, 16, 64, 256] {
        let facets = crossing_triangles(n, 0x5eed + n as u64);
        let mut part = Partitioner::new();
        part.set_fast_paths(false);
        let mut out = Partition::default();
        group.bench_with_input(BenchmarkId::from_parameter(n), &facets, |b, f| {
            b.iter(|| {
                part.partition_into(black_box(&section), black_box(f), &mut out)
                    .expect("benchmark input");
                black_box(out.regions.len())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_partition);
criterion_main!(benches);
