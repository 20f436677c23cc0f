//! KD-tree build time and ray throughput (closest hit and any hit), single-threaded.
//!
//! Run briefly: `cargo bench --bench kdtree -- --warm-up-time 1 --measurement-time 3`.
//! Every ray set is timed one ray at a time and in 2 x 2 packets of neighbouring pixels
//! (`*_packet4`), the same rays both ways.
//! Scenes are procedural and deterministic: random small triangles in a cube (build, and a
//! 10^5-triangle ray scene), a 10^5-triangle wavy terrain seen by a camera, and the real
//! Cornell box (`svazek::load::default_scene()`) seen by its own camera.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use std::hint::black_box;
use svazek::kdtree::{KdTree, Ray};

struct Rng(u64);

impl Rng {
    fn f(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn v3(&mut self) -> DVec3 {
        DVec3::new(self.f(), self.f(), self.f())
    }
}

type Mesh = (Vec<DVec3>, Vec<[u32; 3]>);

/// `n` random triangles of size ~ n^(-1/3) in the unit cube.
fn soup(n: usize, seed: u64) -> Mesh {
    let mut rng = Rng(seed);
    let s = 1.0 / (n as f64).cbrt();
    let mut p = Vec::with_capacity(3 * n);
    for _ in 0..n {
        let c = rng.v3();
        for _ in 0..3 {
            p.push(c + s * (rng.v3() - DVec3::splat(0.5)));
        }
    }
    let t = (0..n as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    (p, t)
}

/// A wavy height field over [0, 1]^2 with `2 * nx * ny` triangles.
fn terrain(nx: usize, ny: usize) -> Mesh {
    let mut p = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            let (x, z) = (i as f64 / nx as f64, j as f64 / ny as f64);
            let y = 0.05 * ((17.0 * x).sin() * (13.0 * z).cos() + 0.5 * (41.0 * (x + z)).sin());
            p.push(DVec3::new(x, y, z));
        }
    }
    let mut t = Vec::with_capacity(2 * nx * ny);
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    for j in 0..ny {
        for i in 0..nx {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (p, t)
}

/// Pinhole camera rays on a `w x w` grid.
fn camera_rays(eye: DVec3, target: DVec3, fov_y_deg: f64, w: usize) -> Vec<Ray> {
    let f = (target - eye).normalize();
    let r = f.cross(DVec3::Y).normalize();
    let u = r.cross(f);
    let h = (0.5 * fov_y_deg.to_radians()).tan();
    let mut out = Vec::with_capacity(w * w);
    for j in 0..w {
        for i in 0..w {
            let x = (2.0 * (i as f64 + 0.5) / w as f64 - 1.0) * h;
            let y = (1.0 - 2.0 * (j as f64 + 0.5) / w as f64) * h;
            out.push(Ray {
                origin: eye,
                dir: (f + x * r + y * u).normalize(),
            });
        }
    }
    out
}

/// Shadow rays from the camera rays' hit points to random points of the quad `light`, per
/// camera ray (`None` where it misses).
fn shadow_rays(kd: &KdTree, cam: &[Ray], light: [DVec3; 3], seed: u64) -> Vec<Option<(Ray, f64)>> {
    let mut rng = Rng(seed);
    cam.iter()
        .map(|r| {
            let h = kd.intersect(r, 0.0, f64::INFINITY)?;
            let x = r.origin + h.t * r.dir;
            let l = light[0] + rng.f() * (light[1] - light[0]) + rng.f() * (light[2] - light[0]);
            let d = l - x;
            // Start slightly off the surface, end just before the light.
            Some((
                Ray {
                    origin: x + 1e-6 * d,
                    dir: d,
                },
                1.0 - 1e-6,
            ))
        })
        .collect()
}

/// The rays of a `w x w` grid (row-major) in packets of 2 x 2 neighbours; a missing ray
/// (`None`) becomes a lane with an empty interval.
fn packets(grid: &[Option<(Ray, f64)>], w: usize) -> Vec<([Ray; 4], [f64; 4])> {
    let mut out = Vec::with_capacity(grid.len() / 4);
    for by in (0..w).step_by(2) {
        for bx in (0..w).step_by(2) {
            let cells = [(bx, by), (bx + 1, by), (bx, by + 1), (bx + 1, by + 1)]
                .map(|(x, y)| grid[y * w + x]);
            let Some(&Some((any, _))) = cells.iter().find(|c| c.is_some()) else {
                continue;
            };
            out.push((
                cells.map(|c| c.map_or(any, |(r, _)| r)),
                cells.map(|c| c.map_or(0.0, |(_, t)| t)),
            ));
        }
    }
    out
}

fn bench_build(c: &mut Criterion) {
    let mut g = c.benchmark_group("kdtree_build");
    for n in [10_000usize, 100_000, 1_000_000] {
        let (p, t) = soup(n, n as u64);
        if n >= 100_000 {
            g.sample_size(10);
        }
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("soup", n), &n, |b, _| {
            b.iter(|| black_box(KdTree::build(black_box(&p), black_box(&t))))
        });
    }
    g.finish();
}

/// Closest-hit and any-hit camera rays and any-hit shadow rays of a `w x w` grid, one by one
/// and in 2 x 2 packets ([`KdTree::intersect4`], [`KdTree::occluded4`]), the same rays both ways.
fn bench_scene(
    c: &mut Criterion,
    name: &str,
    kd: &KdTree,
    cam: &[Ray],
    w: usize,
    shadow: &[Option<(Ray, f64)>],
) {
    let cam_grid: Vec<Option<(Ray, f64)>> = cam.iter().map(|&r| Some((r, f64::INFINITY))).collect();
    let cam_packets = packets(&cam_grid, w);
    let shadow_single: Vec<(Ray, f64)> = shadow.iter().flatten().copied().collect();
    let shadow_packets = packets(shadow, w);
    let mut g = c.benchmark_group(format!("kdtree_rays_{name}"));
    g.throughput(Throughput::Elements(cam.len() as u64));
    g.bench_function("closest", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for r in cam {
                n += kd.intersect(black_box(r), 0.0, f64::INFINITY).is_some() as u32;
            }
            n
        })
    });
    g.bench_function("closest_packet4", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for (r, t_max) in &cam_packets {
                let h = kd.intersect4(black_box(r), [0.0; 4], *t_max);
                n += h.iter().filter(|h| h.is_some()).count() as u32;
            }
            n
        })
    });
    // Any hit on the camera rays themselves (the issue's "any-hit rays on the primary
    // rays"): a query that may stop at the first triangle it finds in front.
    g.bench_function("any_hit_primary", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for r in cam {
                n += kd.occluded(black_box(r), 0.0, f64::INFINITY) as u32;
            }
            n
        })
    });
    g.bench_function("any_hit_primary_packet4", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for (r, t_max) in &cam_packets {
                let o = kd.occluded4(black_box(r), [0.0; 4], *t_max);
                n += o.iter().filter(|&&o| o).count() as u32;
            }
            n
        })
    });
    g.throughput(Throughput::Elements(shadow_single.len() as u64));
    g.bench_function("any_hit", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for (r, tmax) in &shadow_single {
                n += kd.occluded(black_box(r), 0.0, *tmax) as u32;
            }
            n
        })
    });
    g.bench_function("any_hit_packet4", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for (r, t_max) in &shadow_packets {
                let o = kd.occluded4(black_box(r), [0.0; 4], *t_max);
                n += o.iter().filter(|&&o| o).count() as u32;
            }
            n
        })
    });
    g.finish();
}

fn bench_rays(c: &mut Criterion) {
    // The real Cornell box (the embedded default scene): primary rays of its camera at
    // 512 x 512, shadow rays from their hits to random points of the ceiling light.
    let scene = svazek::load::default_scene().expect("embedded scene");
    let kd = KdTree::build(&scene.positions, &scene.triangles);
    let frame = svazek::camera::CameraFrame::new(&scene.camera, 512, 512).expect("camera");
    let cam: Vec<Ray> = (0..512 * 512)
        .map(|k| frame.primary_ray((k % 512) as f64 + 0.5, (k / 512) as f64 + 0.5))
        .collect();
    let light = scene
        .lights
        .iter()
        .find_map(|l| match l {
            svazek::scene::Light::Area { polygon } => {
                Some(scene.polygon_positions(*polygon).collect::<Vec<_>>())
            }
            _ => None,
        })
        .expect("area light");
    let shadow = shadow_rays(&kd, &cam, [light[0], light[1], light[3]], 1);
    bench_scene(c, "cornell", &kd, &cam, 512, &shadow);

    // Terrain of 10^5 triangles seen from above at an angle, lit by a quad above it.
    let (p, t) = terrain(250, 200);
    let kd = KdTree::build(&p, &t);
    let cam = camera_rays(
        DVec3::new(0.5, 0.6, -0.4),
        DVec3::new(0.5, 0.0, 0.5),
        50.0,
        128,
    );
    let light = [
        DVec3::new(0.3, 1.0, 0.3),
        DVec3::new(0.7, 1.0, 0.3),
        DVec3::new(0.3, 1.0, 0.7),
    ];
    let shadow = shadow_rays(&kd, &cam, light, 2);
    bench_scene(c, "terrain100k", &kd, &cam, 128, &shadow);
    // The same terrain and camera at 512 x 512 (the Cornell box's resolution): neighbouring
    // rays 4 x closer, so more coherent packets and more cache reuse.
    let cam = camera_rays(
        DVec3::new(0.5, 0.6, -0.4),
        DVec3::new(0.5, 0.0, 0.5),
        50.0,
        512,
    );
    let shadow = shadow_rays(&kd, &cam, light, 2);
    bench_scene(c, "terrain100k_512", &kd, &cam, 512, &shadow);
    bench_empty_leaf_flags(c, &kd, &cam, &shadow);

    // 10^5 random triangles in a cube seen from outside.
    let (p, t) = soup(100_000, 5);
    let kd = KdTree::build(&p, &t);
    let cam = camera_rays(
        DVec3::new(0.5, 0.5, -1.5),
        DVec3::new(0.5, 0.5, 0.5),
        40.0,
        128,
    );
    let light = [
        DVec3::new(0.0, 2.0, 0.0),
        DVec3::new(1.0, 2.0, 0.0),
        DVec3::new(0.0, 2.0, 1.0),
    ];
    let shadow = shadow_rays(&kd, &cam, light, 3);
    bench_scene(c, "soup100k", &kd, &cam, 128, &shadow);
}

/// Round 9's empty-leaf flags against their absence on the same tree, in one run, single
/// rays alternating: camera rays (closest hit) and shadow rays (any hit) of the 512 x 512
/// terrain. Same answers either way (unit tests); only the walks' cost differs.
fn bench_empty_leaf_flags(
    c: &mut Criterion,
    kd: &KdTree,
    cam: &[Ray],
    shadow: &[Option<(Ray, f64)>],
) {
    let plain = kd.without_empty_leaf_flags();
    let shadow: Vec<(Ray, f64)> = shadow.iter().flatten().copied().collect();
    let mut g = c.benchmark_group("kdtree_empty_leaf_flags_terrain100k_512");
    for (name, tree) in [("flags", kd), ("no_flags", &plain)] {
        g.throughput(Throughput::Elements(cam.len() as u64));
        g.bench_function(format!("closest/{name}"), |b| {
            b.iter(|| {
                let mut n = 0u32;
                for r in cam {
                    n += tree.intersect(black_box(r), 0.0, f64::INFINITY).is_some() as u32;
                }
                n
            })
        });
        g.throughput(Throughput::Elements(shadow.len() as u64));
        g.bench_function(format!("shadow/{name}"), |b| {
            b.iter(|| {
                let mut n = 0u32;
                for (r, t_max) in &shadow {
                    n += tree.occluded(black_box(r), 0.0, *t_max) as u32;
                }
                n
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_build, bench_rays);
criterion_main!(benches);
