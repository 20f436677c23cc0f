//! The KD-tree against an independent brute-force ray caster, watertightness on closed meshes,
//! and determinism of the build.

use beams::Aabb;
use glam::DVec3;
use svazek::kdtree::{
    KD_MAX_REFS_PER_TRI, KD_MIN_REF_BUDGET, KD_SPACE_TEST_MIN_NODES, KdParams, KdTree, NodeId,
    NodeRef, Ray,
};

// ---- helpers -------------------------------------------------------------------------------

/// SplitMix64: a small deterministic generator for test data.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn f(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
    fn v3(&mut self, a: f64, b: f64) -> DVec3 {
        DVec3::new(self.range(a, b), self.range(a, b), self.range(a, b))
    }
    fn unit(&mut self) -> DVec3 {
        loop {
            let v = self.v3(-1.0, 1.0);
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Möller–Trumbore, written independently of the tree: `(t, u, v, min barycentric)`.
fn moller_trumbore(o: DVec3, d: DVec3, tri: &[DVec3; 3]) -> Option<(f64, f64, f64, f64)> {
    let e1 = tri[1] - tri[0];
    let e2 = tri[2] - tri[0];
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - tri[0];
    let u = s.dot(p) * inv;
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    let w = 1.0 - u - v;
    if u < 0.0 || v < 0.0 || w < 0.0 {
        return None;
    }
    Some((e2.dot(q) * inv, u, v, u.min(v).min(w)))
}

/// A hit whose barycentrics are this close to an edge may be decided either way by two
/// different (both correct to rounding) ray/triangle tests.
const EDGE_AMBIGUITY: f64 = 1e-9;
/// Relative agreement required of the hit distance.
const T_REL: f64 = 1e-9;

struct Brute {
    t: f64,
    tri: u32,
    u: f64,
    v: f64,
    min_bary: f64,
}

fn brute_closest(tris: &[[DVec3; 3]], ray: &Ray, t_min: f64, t_max: f64) -> Option<Brute> {
    let mut best: Option<Brute> = None;
    for (i, tri) in tris.iter().enumerate() {
        if let Some((t, u, v, m)) = moller_trumbore(ray.origin, ray.dir, tri)
            && t > t_min
            && t < t_max
            && best.as_ref().is_none_or(|b| t < b.t)
        {
            best = Some(Brute {
                t,
                tri: i as u32,
                u,
                v,
                min_bary: m,
            });
        }
    }
    best
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= T_REL * a.abs().max(b.abs()).max(1e-300)
}

/// A uniformly random point of triangle `t`.
fn point_on(rng: &mut Rng, t: &[DVec3; 3]) -> DVec3 {
    let (a, b) = (rng.f(), rng.f());
    let (a, b) = if a + b > 1.0 {
        (1.0 - a, 1.0 - b)
    } else {
        (a, b)
    };
    t[0] + a * (t[1] - t[0]) + b * (t[2] - t[0])
}

/// Checks a tree over `(positions, tris)` against brute force on `n_rays` rays: random rays
/// through the scene box and rays aimed at random points of random triangles, with random
/// segment ends for the any-hit query. Also runs `validate()`. Returns the number of rays
/// that hit (so callers can make sure the test exercised hits).
pub fn check_against_brute_force(
    positions: &[DVec3],
    tris: &[[u32; 3]],
    n_rays: usize,
    seed: u64,
) -> usize {
    check_rays(positions, tris, n_rays, seed, |rng, i, bb, corners| {
        let (lo, hi) = if bb.is_empty() {
            (DVec3::splat(-1.0), DVec3::splat(1.0))
        } else {
            let pad = 0.25 * bb.extent().max_element().max(1e-3);
            (bb.min - DVec3::splat(pad), bb.max + DVec3::splat(pad))
        };
        let origin = DVec3::new(
            rng.range(lo.x, hi.x),
            rng.range(lo.y, hi.y),
            rng.range(lo.z, hi.z),
        );
        let dir = if i % 2 == 0 || corners.is_empty() {
            rng.unit() * rng.range(0.5, 2.0)
        } else {
            let t = &corners[rng.below(corners.len())];
            point_on(rng, t) - origin
        };
        let t_max = if i % 3 == 0 {
            f64::INFINITY
        } else {
            rng.range(0.0, 2.0)
        };
        (dir != DVec3::ZERO).then_some((Ray { origin, dir }, t_max))
    })
}

/// Rays with one or two direction components tiny (subnormal, or normal but small enough
/// that a split plane's ray parameter overflows to infinity), each aimed through a random
/// point of a random triangle, checked as in [`check_against_brute_force`].
fn check_nearly_parallel(
    positions: &[DVec3],
    tris: &[[u32; 3]],
    n_rays: usize,
    seed: u64,
) -> usize {
    let tiny = [1e-308, 5e-324, 1e-310, 1e-300, 1e-200];
    check_rays(positions, tris, n_rays, seed, |rng, i, _, corners| {
        let t = &corners[rng.below(corners.len())];
        let target = point_on(rng, t);
        // Tiny components only on axes the triangle's plane is not normal to: a ray aimed at
        // an axis-aligned triangle with a tiny component along its normal would run inside
        // its plane, where hits are ambiguous (brute force and the tree may both be right).
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        let axes: Vec<usize> = (0..3).filter(|&k| n[k].abs() < 0.9 * n.length()).collect();
        let mut dir = rng.unit();
        let sign = if rng.f() < 0.5 { 1.0 } else { -1.0 };
        let first = rng.below(axes.len());
        dir[axes[first]] = sign * tiny[rng.below(tiny.len())];
        if i % 3 == 0 && axes.len() > 1 {
            dir[axes[(first + 1) % axes.len()]] = -sign * tiny[rng.below(tiny.len())];
        }
        let t_max = if i % 2 == 0 {
            f64::INFINITY
        } else {
            rng.range(0.5, 2.0)
        };
        let origin = target - rng.range(0.5, 1.5) * dir;
        (dir.abs().max_element() >= 1e-3).then_some((Ray { origin, dir }, t_max))
    })
}

/// The checks of [`check_against_brute_force`] on the rays `make_ray(rng, i, scene box, corners)`
/// makes (`None`: skip), `i` in `0..n_rays`: closest hit (t, triangle, barycentrics, hit
/// point) and any hit against brute force, ambiguous edge hits aside. Returns the hits.
fn check_rays(
    positions: &[DVec3],
    tris: &[[u32; 3]],
    n_rays: usize,
    seed: u64,
    mut make_ray: impl FnMut(&mut Rng, usize, Aabb, &[[DVec3; 3]]) -> Option<(Ray, f64)>,
) -> usize {
    let kd = KdTree::build(positions, tris);
    kd.validate().unwrap();
    let corners: Vec<[DVec3; 3]> = tris
        .iter()
        .map(|t| t.map(|i| positions[i as usize]))
        .collect();
    let mut rng = Rng(seed);
    let mut hits = 0;
    for i in 0..n_rays {
        let Some((ray, t_max)) = make_ray(&mut rng, i, kd.bounds(), &corners) else {
            continue;
        };
        let got = kd.intersect(&ray, 0.0, t_max);
        let want = brute_closest(&corners, &ray, 0.0, t_max);
        match (&got, &want) {
            (Some(g), Some(w)) => {
                hits += 1;
                assert!(
                    close(g.t, w.t),
                    "ray {i} {ray:?}: t {} (tri {}) vs brute {} (tri {})",
                    g.t,
                    g.tri,
                    w.t,
                    w.tri
                );
                if g.tri == w.tri {
                    assert!(
                        (g.u - w.u).abs() < 1e-6 && (g.v - w.v).abs() < 1e-6,
                        "ray {i}: barycentrics ({}, {}) vs ({}, {})",
                        g.u,
                        g.v,
                        w.u,
                        w.v
                    );
                }
                // The reported hit lies on the reported triangle.
                let c = &corners[g.tri as usize];
                let p = c[0] + g.u * (c[1] - c[0]) + g.v * (c[2] - c[0]);
                let x = ray.origin + g.t * ray.dir;
                let scale = 1.0 + x.abs().max_element() + ray.dir.length();
                assert!((p - x).length() <= 1e-9 * scale, "ray {i}: hit point off");
            }
            (None, Some(w)) => assert!(
                w.min_bary < EDGE_AMBIGUITY,
                "ray {i} {ray:?} t_max {t_max}: tree missed tri {} at t {}",
                w.tri,
                w.t
            ),
            (Some(g), None) => {
                let m = g.u.min(g.v).min(1.0 - g.u - g.v);
                assert!(
                    m < EDGE_AMBIGUITY,
                    "ray {i} {ray:?}: tree hit tri {} at t {} that brute force misses",
                    g.tri,
                    g.t
                );
            }
            (None, None) => {}
        }
        // Any-hit agrees with the closest-hit answer of the tree itself and of brute force.
        let occ = kd.occluded(&ray, 0.0, t_max);
        assert_eq!(
            occ,
            got.is_some(),
            "ray {i}: occluded disagrees with intersect"
        );
        if let Some(w) = &want
            && w.min_bary >= EDGE_AMBIGUITY
        {
            assert!(occ, "ray {i}: occluded misses brute-force hit");
        }
    }
    hits
}

fn soup(rng: &mut Rng, n: usize, size: f64) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut p = Vec::with_capacity(3 * n);
    let mut t = Vec::with_capacity(n);
    for i in 0..n {
        let c = rng.v3(0.0, 1.0);
        for _ in 0..3 {
            p.push(c + rng.v3(-size, size));
        }
        let b = 3 * i as u32;
        t.push([b, b + 1, b + 2]);
    }
    (p, t)
}

/// Long thin triangles (slivers) crossing the unit cube.
fn slivers(rng: &mut Rng, n: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    let mut t = Vec::new();
    for i in 0..n {
        let a = rng.v3(0.0, 1.0);
        let b = rng.v3(0.0, 1.0);
        let w = rng.unit() * 1e-3;
        p.extend([a, b, 0.5 * (a + b) + w]);
        let k = 3 * i as u32;
        t.push([k, k + 1, k + 2]);
    }
    (p, t)
}

/// Axis-aligned triangles lying in a few shared planes (they become planar events and
/// split planes), mixed with random ones.
fn axis_aligned(rng: &mut Rng, n: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    let mut t = Vec::new();
    for i in 0..n {
        let k = rng.below(3);
        let level = rng.below(5) as f64 * 0.25;
        let c = rng.v3(0.0, 1.0);
        let mut tri = [c, c + rng.v3(-0.2, 0.2), c + rng.v3(-0.2, 0.2)];
        if i % 5 != 4 {
            for v in tri.iter_mut() {
                v[k] = level;
            }
        }
        p.extend(tri);
        let b = 3 * i as u32;
        t.push([b, b + 1, b + 2]);
    }
    (p, t)
}

fn add_quad(p: &mut Vec<DVec3>, t: &mut Vec<[u32; 3]>, q: [DVec3; 4]) {
    let b = p.len() as u32;
    p.extend(q);
    t.push([b, b + 1, b + 2]);
    t.push([b, b + 2, b + 3]);
}

/// Axis-aligned box [lo, hi] as 6 quads (12 triangles), vertices not shared between faces.
fn add_box(p: &mut Vec<DVec3>, t: &mut Vec<[u32; 3]>, lo: DVec3, hi: DVec3) {
    let c = |i: usize| {
        DVec3::new(
            if i & 1 != 0 { hi.x } else { lo.x },
            if i & 2 != 0 { hi.y } else { lo.y },
            if i & 4 != 0 { hi.z } else { lo.z },
        )
    };
    for f in [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ] {
        add_quad(p, t, f.map(c));
    }
}

/// A Cornell-like closed room of axis-aligned quads: room, two blocks, a light quad just
/// under the ceiling (38 triangles).
fn cornell_like() -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    let mut t = Vec::new();
    add_box(&mut p, &mut t, DVec3::ZERO, DVec3::splat(555.0));
    add_box(
        &mut p,
        &mut t,
        DVec3::new(130.0, 0.0, 65.0),
        DVec3::new(295.0, 165.0, 230.0),
    );
    add_box(
        &mut p,
        &mut t,
        DVec3::new(265.0, 0.0, 295.0),
        DVec3::new(430.0, 330.0, 460.0),
    );
    let y = 548.7;
    add_quad(
        &mut p,
        &mut t,
        [
            DVec3::new(213.0, y, 227.0),
            DVec3::new(343.0, y, 227.0),
            DVec3::new(343.0, y, 332.0),
            DVec3::new(213.0, y, 332.0),
        ],
    );
    (p, t)
}

/// Unit-radius icosphere subdivided `levels` times (shared vertices).
fn icosphere(levels: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut p: Vec<DVec3> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut t: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut m = |a: u32, b: u32, p: &mut Vec<DVec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                p.push((0.5 * (p[a as usize] + p[b as usize])).normalize());
                p.len() as u32 - 1
            })
        };
        let mut nt = Vec::with_capacity(4 * t.len());
        for &[a, b, c] in &t {
            let ab = m(a, b, &mut p);
            let bc = m(b, c, &mut p);
            let ca = m(c, a, &mut p);
            nt.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        t = nt;
    }
    (p, t)
}

/// Cube [-1, 1]^3 with each face an n x n grid of quads (shared vertices within a face and
/// along the cube's edges).
fn tessellated_cube(n: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    let mut index = std::collections::HashMap::new();
    let mut t = Vec::new();
    let coord = |i: usize| -1.0 + 2.0 * i as f64 / n as f64;
    let mut vid = |g: [usize; 3], p: &mut Vec<DVec3>| {
        *index.entry(g).or_insert_with(|| {
            p.push(DVec3::new(coord(g[0]), coord(g[1]), coord(g[2])));
            p.len() as u32 - 1
        })
    };
    for k in 0..3 {
        for side in [0, n] {
            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
            for i in 0..n {
                for j in 0..n {
                    let mut q = [[0usize; 3]; 4];
                    for (c, (di, dj)) in [(0, 0), (1, 0), (1, 1), (0, 1)].into_iter().enumerate() {
                        q[c][k] = side;
                        q[c][a] = i + di;
                        q[c][b] = j + dj;
                    }
                    let q = q.map(|g| vid(g, &mut p));
                    t.push([q[0], q[1], q[2]]);
                    t.push([q[0], q[2], q[3]]);
                }
            }
        }
    }
    (p, t)
}

/// Edge midpoints and vertices of a mesh.
fn edge_and_vertex_targets(p: &[DVec3], t: &[[u32; 3]]) -> Vec<DVec3> {
    let mut out: Vec<DVec3> = p.to_vec();
    for tri in t {
        for e in 0..3 {
            let (a, b) = (tri[e], tri[(e + 1) % 3]);
            if a < b {
                out.push(0.5 * (p[a as usize] + p[b as usize]));
            }
        }
    }
    out
}

/// Rays from the centre and from outside at the mesh's edges and vertices never miss.
fn check_watertight(p: &[DVec3], t: &[[u32; 3]], seed: u64) {
    let kd = KdTree::build(p, t);
    kd.validate().unwrap();
    let mut rng = Rng(seed);
    let targets = edge_and_vertex_targets(p, t);
    for (i, &x) in targets.iter().enumerate() {
        // From the centre; the mesh is star-shaped around it, so the first hit is at t ~ 1.
        let r = Ray {
            origin: DVec3::ZERO,
            dir: x,
        };
        let h = kd
            .intersect(&r, 0.0, f64::INFINITY)
            .unwrap_or_else(|| panic!("target {i} {x}: ray from the centre slipped through"));
        assert!((h.t - 1.0).abs() < 1e-9, "target {i}: t {}", h.t);
        assert!(kd.occluded(&r, 0.0, f64::INFINITY));
        // From outside, radially: the target is the first hit.
        let r = Ray {
            origin: 3.0 * x,
            dir: x - 3.0 * x,
        };
        let h = kd
            .intersect(&r, 0.0, f64::INFINITY)
            .unwrap_or_else(|| panic!("target {i} {x}: radial outside ray slipped through"));
        assert!((h.t - 1.0).abs() < 1e-9, "target {i}: t {}", h.t);
        // Obliquely from outside, on the line through the target and a random interior point
        // `q`, so the ray enters the (convex) mesh at the target: the first hit is at t ~ 1.
        let q = rng.unit() * rng.range(0.0, 0.5);
        let o = x + 2.0 * (x - q);
        let r = Ray {
            origin: o,
            dir: x - o,
        };
        let h = kd
            .intersect(&r, 0.0, f64::INFINITY)
            .unwrap_or_else(|| panic!("target {i} {x}: ray from {o} slipped through"));
        assert!((h.t - 1.0).abs() < 1e-9, "target {i}: t {}", h.t);
        assert!(kd.occluded(&r, 0.0, f64::INFINITY));
    }
}

// ---- tests ---------------------------------------------------------------------------------

#[test]
fn random_soups_match_brute_force() {
    for (n, seeds, rays) in [(1, 8, 2000), (10, 6, 3000), (1000, 3, 10_000)] {
        for s in 0..seeds {
            let mut rng = Rng(1000 * n as u64 + s);
            let size = if n == 1 { 0.5 } else { 0.6 / (n as f64).cbrt() };
            let (p, t) = soup(&mut rng, n, size);
            let hits = check_against_brute_force(&p, &t, rays, 77 + s);
            assert!(hits > rays / 10, "n {n} seed {s}: only {hits} hits");
        }
    }
}

#[test]
fn nearly_axis_parallel_rays_match_brute_force() {
    // A direction component of 1e-308 has a finite reciprocal, but (split - o) / d overflows
    // to infinity: the traversal must still take the side the ray is on (it once took both
    // with the whole interval, and a hit in the wrong cell ended the walk early).
    let mut rng = Rng(31337);
    let scenes = [
        soup(&mut rng, 2000, 0.05),
        axis_aligned(&mut rng, 1000),
        cornell_like(),
        tessellated_cube(7),
    ];
    let mut walks = [false; 2];
    for (s, (p, t)) in scenes.iter().enumerate() {
        let hits = check_nearly_parallel(p, t, 5000, 60 + s as u64);
        assert!(hits > 1000, "scene {s}: only {hits} hits");
        walks[(KdTree::build(p, t).stats().nodes >= KD_SPACE_TEST_MIN_NODES) as usize] = true;
    }
    // Both single-ray walks ran: the plain one and the one that tests planes in space first.
    assert_eq!(walks, [true; 2]);
}

#[test]
fn large_soup_matches_brute_force() {
    let mut rng = Rng(4242);
    let (p, t) = soup(&mut rng, 10_000, 0.03);
    let hits = check_against_brute_force(&p, &t, 10_000, 5);
    assert!(hits > 3000, "only {hits} hits");
}

/// A disk of radius 2 in the plane y = 0 as a fan of `n` slivers around one shared centre
/// vertex (the review's 20 000-vertex convex OBJ face).
fn fan(n: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut p = vec![DVec3::ZERO];
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        p.push(DVec3::new(2.0 * a.cos(), 0.0, 2.0 * a.sin()));
    }
    let n = n as u32;
    let t = (0..n).map(|k| [0, 1 + k, 1 + (k + 1) % n]).collect();
    (p, t)
}

/// The SAH alone let a fan of slivers split to the depth limit with most slivers in every
/// cell near the centre: 4000 slivers gave 4.4 M nodes and 5.9 M references, 20 000 took 44 s
/// and 6.3 GB. The reference budget bounds the tree; the answers stay brute force's.
#[test]
fn a_fan_of_slivers_builds_a_bounded_tree_that_matches_brute_force() {
    let budget =
        |per_tri: f64, n: usize| (per_tri * n as f64) as usize + KD_MIN_REF_BUDGET as usize;
    for n in [4000, 20_000] {
        let (p, t) = fan(n);
        let kd = KdTree::build(&p, &t);
        kd.validate().unwrap();
        let st = kd.stats();
        // The default budget, written out (the constants checked below): 16 per triangle
        // plus 2^16.
        assert!(st.prim_refs <= 16 * n + 65_536, "{n} slivers: {st:?}");
    }
    let (p, t) = fan(4000);
    assert_eq!((KD_MAX_REFS_PER_TRI, KD_MIN_REF_BUDGET), (16.0, 1 << 16));
    let hits = check_against_brute_force(&p, &t, 4000, 77);
    assert!(hits > 1000, "only {hits} hits");
    // The budget is the parameter's: each tree within its own, a larger one used.
    let refs: Vec<usize> = [1.0, 4.0, 64.0]
        .iter()
        .map(|&per_tri| {
            let params = KdParams {
                max_refs_per_tri: per_tri,
                ..KdParams::default()
            };
            let kd = KdTree::build_with(&p, &t, &params);
            kd.validate().unwrap();
            let r = kd.stats().prim_refs;
            assert!(
                r <= budget(per_tri, 4000),
                "{per_tri} per triangle: {r} refs"
            );
            r
        })
        .collect();
    assert!(refs[0] < refs[1] && refs[1] < refs[2], "{refs:?}");
}

/// Whether the trees `a` and `b` have the same nodes: the same planes and the same leaves,
/// node for node from the root.
fn same_tree(a: &KdTree, b: &KdTree) -> bool {
    fn walk(a: &KdTree, na: NodeId, b: &KdTree, nb: NodeId) -> bool {
        match (a.node(na), b.node(nb)) {
            (NodeRef::Leaf { prims: p }, NodeRef::Leaf { prims: q }) => p == q,
            (
                NodeRef::Inner {
                    axis: ka,
                    split: sa,
                    below: ba,
                    above: aa,
                },
                NodeRef::Inner {
                    axis: kb,
                    split: sb,
                    below: bb,
                    above: ab,
                },
            ) => {
                ka == kb && sa.to_bits() == sb.to_bits() && walk(a, ba, b, bb) && walk(a, aa, b, ab)
            }
            _ => false,
        }
    }
    a.stats() == b.stats() && walk(a, a.root(), b, b.root())
}

/// The budget only binds on pathological input: every shipped scene, a soup and a height
/// field build the same tree with it as without it (an infinite budget).
#[test]
fn the_reference_budget_leaves_ordinary_trees_alone() {
    let mut meshes = vec![soup(&mut Rng(17), 5000, 0.05), height_field(40)];
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 8, "{files:?}");
    for f in &files {
        let s = svazek::load::load_scene(f).unwrap();
        meshes.push((s.positions.clone(), s.triangles.clone()));
    }
    let unbounded = KdParams {
        max_refs_per_tri: f64::INFINITY,
        ..KdParams::default()
    };
    for (k, (p, t)) in meshes.iter().enumerate() {
        let a = KdTree::build(p, t);
        let b = KdTree::build_with(p, t, &unbounded);
        assert!(
            same_tree(&a, &b),
            "mesh {k}: {:?} vs {:?}",
            a.stats(),
            b.stats()
        );
    }
    // And the comparison can tell trees apart: the fan's differ.
    let (p, t) = fan(2000);
    assert!(!same_tree(
        &KdTree::build(&p, &t),
        &KdTree::build_with(&p, &t, &unbounded)
    ));
}

#[test]
fn slivers_match_brute_force() {
    for s in 0..2 {
        let mut rng = Rng(900 + s);
        let (p, t) = slivers(&mut rng, 500);
        check_against_brute_force(&p, &t, 10_000, 31 + s);
    }
}

#[test]
fn axis_aligned_triangles_in_split_planes_match_brute_force() {
    for (n, s) in [(50, 0), (1000, 1), (3000, 2)] {
        let mut rng = Rng(500 + s);
        let (p, t) = axis_aligned(&mut rng, n);
        let hits = check_against_brute_force(&p, &t, 10_000, 13 + s);
        assert!(hits > 1000);
    }
}

#[test]
fn cornell_like_box_matches_brute_force() {
    let (p, t) = cornell_like();
    let hits = check_against_brute_force(&p, &t, 20_000, 3);
    assert!(hits > 10_000);
    // From inside the closed room every ray hits.
    let kd = KdTree::build(&p, &t);
    let mut rng = Rng(8);
    for _ in 0..10_000 {
        let o = DVec3::new(
            rng.range(1.0, 129.0),
            rng.range(1.0, 540.0),
            rng.range(1.0, 554.0),
        );
        let r = Ray {
            origin: o,
            dir: rng.unit(),
        };
        assert!(kd.intersect(&r, 0.0, f64::INFINITY).is_some(), "{r:?}");
    }
}

#[test]
fn real_cornell_box_matches_brute_force() {
    let scene = svazek::load::default_scene().unwrap();
    let (p, t) = (&scene.positions, &scene.triangles);
    assert!(t.len() >= 30, "{} triangles", t.len());
    let hits = check_against_brute_force(p, t, 10_000, 31);
    assert!(hits > 3000, "{hits} hits");
    // Primary rays of its camera (one per pixel of a 64 x 64 image) against brute force:
    // through the open front every one of them hits a wall, block or the light.
    let kd = KdTree::build(p, t);
    kd.validate().unwrap();
    let corners: Vec<[DVec3; 3]> = t.iter().map(|x| x.map(|i| p[i as usize])).collect();
    let w = 64u32;
    let frame = svazek::camera::CameraFrame::new(&scene.camera, w, w).unwrap();
    for j in 0..w {
        for i in 0..w {
            let ray = frame.primary_ray(i as f64 + 0.5, j as f64 + 0.5);
            let got = kd.intersect(&ray, 0.0, f64::INFINITY);
            let want = brute_closest(&corners, &ray, 0.0, f64::INFINITY);
            let (g, b) = (got.expect("primary ray must hit"), want.unwrap());
            assert!(close(g.t, b.t), "pixel {i},{j}: t {} vs {}", g.t, b.t);
            // Shadow ray from the hit to the light's centre: the tree's any-hit answer is
            // brute force's (up to rays grazing an edge).
            let x = ray.origin + g.t * ray.dir;
            let l = DVec3::new(278.0, 548.6, 279.5);
            let sray = Ray {
                origin: x,
                dir: l - x,
            };
            let occ = kd.occluded(&sray, 1e-6, 1.0 - 1e-6);
            let bocc = brute_closest(&corners, &sray, 1e-6, 1.0 - 1e-6);
            if bocc.as_ref().is_none_or(|h| h.min_bary >= EDGE_AMBIGUITY) {
                assert_eq!(occ, bocc.is_some(), "pixel {i},{j}: shadow ray");
            }
        }
    }
}

#[test]
fn empty_input_works() {
    let kd = KdTree::build(&[], &[]);
    kd.validate().unwrap();
    assert_eq!(kd.triangle_count(), 0);
    assert!(matches!(kd.node(kd.root()), NodeRef::Leaf { prims } if prims.is_empty()));
    assert_eq!(check_against_brute_force(&[], &[], 100, 1), 0);
}

#[test]
fn icosphere_is_watertight() {
    let (p, t) = icosphere(3);
    assert_eq!(t.len(), 1280);
    check_watertight(&p, &t, 21);
}

#[test]
fn tessellated_cube_is_watertight() {
    let (p, t) = tessellated_cube(7);
    check_watertight(&p, &t, 22);
    // Also rays aimed exactly along the cube's faces' grid lines from inside, axis-parallel
    // components included: corners of the cube are triple vertices.
    let kd = KdTree::build(&p, &t);
    for &c in &p {
        let r = Ray {
            origin: DVec3::ZERO,
            dir: c,
        };
        assert!(kd.intersect(&r, 0.0, f64::INFINITY).is_some(), "{c}");
    }
}

#[test]
fn build_is_deterministic() {
    let mut rng = Rng(99);
    let (mut p, mut t) = soup(&mut rng, 3000, 0.05);
    let (p2, t2) = axis_aligned(&mut rng, 500);
    let off = p.len() as u32;
    p.extend(p2);
    t.extend(t2.iter().map(|x| x.map(|i| i + off)));
    let a = KdTree::build(&p, &t);
    let b = KdTree::build(&p, &t);
    assert_eq!(a.stats(), b.stats());
    assert!(a.stats().nodes > 100);
    for i in 0..a.stats().nodes as u32 {
        assert_eq!(a.node(NodeId(i)), b.node(NodeId(i)), "node {i}");
    }
    assert_eq!(a.bounds(), b.bounds());
}

#[test]
fn build_does_not_depend_on_thread_count() {
    // Large enough for the builder's parallel upper levels.
    let mut rng = Rng(123);
    let (p, t) = soup(&mut rng, 60_000, 0.02);
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let one = pool(1).install(|| KdTree::build(&p, &t));
    let four = pool(4).install(|| KdTree::build(&p, &t));
    one.validate().unwrap();
    assert_eq!(one.stats(), four.stats());
    for i in 0..one.stats().nodes as u32 {
        assert_eq!(one.node(NodeId(i)), four.node(NodeId(i)), "node {i}");
    }
    // And it answers rays like brute force would: spot-check against the 1-thread tree's own
    // validated structure with a few hundred rays through both.
    for _ in 0..500 {
        let r = Ray {
            origin: rng.v3(-0.2, 1.2),
            dir: rng.unit(),
        };
        assert_eq!(
            one.intersect(&r, 0.0, f64::INFINITY),
            four.intersect(&r, 0.0, f64::INFINITY)
        );
    }
}

#[test]
fn cost_constants_change_the_tree_not_the_answers() {
    let mut rng = Rng(7);
    let (p, t) = soup(&mut rng, 2000, 0.05);
    let pbrt = KdParams {
        traversal_cost: 1.0,
        intersection_cost: 80.0,
        empty_bonus: 0.5,
        ..KdParams::default()
    };
    let a = KdTree::build(&p, &t);
    let b = KdTree::build_with(&p, &t, &pbrt);
    b.validate().unwrap();
    let shallow = KdTree::build_with(
        &p,
        &t,
        &KdParams {
            max_depth: Some(3),
            ..KdParams::default()
        },
    );
    shallow.validate().unwrap();
    assert!(shallow.stats().depth <= 3);
    for _ in 0..5000 {
        let r = Ray {
            origin: rng.v3(-0.2, 1.2),
            dir: rng.unit(),
        };
        let ha = a.intersect(&r, 0.0, f64::INFINITY);
        let hb = b.intersect(&r, 0.0, f64::INFINITY);
        let hs = shallow.intersect(&r, 0.0, f64::INFINITY);
        assert_eq!(ha.map(|h| h.tri), hb.map(|h| h.tri));
        assert_eq!(ha.map(|h| h.tri), hs.map(|h| h.tri));
    }
}

#[test]
fn stats_and_depth_limit() {
    let mut rng = Rng(3);
    let (p, t) = soup(&mut rng, 5000, 0.02);
    let kd = KdTree::build(&p, &t);
    let s = kd.stats();
    assert!(s.depth <= s.depth_limit);
    assert_eq!(s.depth_limit, (8.0 + 1.3 * 5000f64.log2()).round() as usize);
    assert_eq!(s.nodes, 2 * s.leaves - 1);
    // Small triangles in a big cube: the SAH keeps leaves small on average.
    assert!(
        s.prim_refs as f64 / ((s.leaves - s.empty_leaves) as f64) < 8.0,
        "{s:?}"
    );
}

#[test]
fn hostile_coordinates_never_panic_or_give_nan() {
    let mut rng = Rng(66);
    let specials = [
        f64::NAN,
        f64::INFINITY,
        -f64::INFINITY,
        1e300,
        -1e300,
        1e-300,
        0.0,
        -0.0,
        f64::MIN_POSITIVE / 4.0,
    ];
    let pick = |rng: &mut Rng| {
        if rng.below(4) == 0 {
            specials[rng.below(specials.len())]
        } else {
            rng.range(-1.0, 1.0) * 10f64.powi(rng.below(40) as i32 - 20)
        }
    };
    let mut hits = 0;
    for round in 0..20 {
        let p: Vec<DVec3> = (0..60)
            .map(|_| DVec3::new(pick(&mut rng), pick(&mut rng), pick(&mut rng)))
            .collect();
        let t: Vec<[u32; 3]> = (0..40)
            .map(|_| {
                [
                    rng.below(64) as u32,
                    rng.below(64) as u32,
                    rng.below(64) as u32,
                ]
            })
            .collect();
        let kd = KdTree::build(&p, &t);
        kd.validate().unwrap();
        for _ in 0..300 {
            let r = Ray {
                origin: DVec3::new(pick(&mut rng), pick(&mut rng), pick(&mut rng)),
                dir: DVec3::new(pick(&mut rng), pick(&mut rng), pick(&mut rng)),
            };
            if let Some(h) = kd.intersect(&r, 0.0, f64::INFINITY) {
                assert!(
                    h.t.is_finite() && h.u.is_finite() && h.v.is_finite(),
                    "round {round}: {h:?}"
                );
                assert!((h.tri as usize) < t.len());
                hits += 1;
            }
            kd.occluded(&r, 0.0, f64::INFINITY);
        }
    }
    // The hostile rays still meet some of the hostile triangles.
    assert!(hits > 0);
}

/// A wavy height field over [0, 1]^2 with `2 * n * n` triangles (a tessellated surface: many
/// nodes near the 16-triangle hand-over from binned to exact splits share edges).
fn height_field(n: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut p = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (i as f64 / n as f64, j as f64 / n as f64);
            let y = 0.05 * ((17.0 * x).sin() * (13.0 * z).cos() + 0.5 * (41.0 * (x + z)).sin());
            p.push(DVec3::new(x, y, z));
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut t = Vec::with_capacity(2 * n * n);
    for j in 0..n {
        for i in 0..n {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (p, t)
}

#[test]
fn height_field_matches_brute_force_and_is_watertight_from_above() {
    let (p, t) = height_field(40);
    let hits = check_against_brute_force(&p, &t, 10_000, 21);
    assert!(hits > 2000, "only {hits} hits");
    // Rays straight down through every grid vertex and edge midpoint (shared by 2 to 6
    // triangles) never slip through.
    let kd = KdTree::build(&p, &t);
    let n = 40;
    for j in 0..2 * n {
        for i in 0..2 * n {
            let (x, z) = (i as f64 / (2 * n) as f64, j as f64 / (2 * n) as f64);
            let r = Ray {
                origin: DVec3::new(x, 1.0, z),
                dir: DVec3::new(0.0, -1.0, 0.0),
            };
            assert!(kd.intersect(&r, 0.0, f64::INFINITY).is_some(), "{x} {z}");
            assert!(kd.occluded(&r, 0.0, f64::INFINITY), "{x} {z}");
        }
    }
}

#[test]
fn default_costs_keep_empty_leaves_a_minority() {
    // Without an empty-space bonus the SAH cuts off only empty space that pays for itself:
    // on small random triangles (where the former 0.8 bonus left two thirds of the leaves
    // empty and 6.7 nodes per triangle) empty leaves stay under half and nodes under 4 per
    // triangle, with about the same references.
    let mut rng = Rng(8);
    let (p, t) = soup(&mut rng, 20_000, 0.6 / 20_000f64.cbrt());
    let kd = KdTree::build(&p, &t);
    kd.validate().unwrap();
    let s = kd.stats();
    assert!(2 * s.empty_leaves < s.leaves, "{s:?}");
    assert!(s.nodes < 4 * t.len(), "{s:?}");
    assert!(s.prim_refs < 2 * t.len(), "{s:?}");
    let old = KdTree::build_with(
        &p,
        &t,
        &KdParams {
            empty_bonus: 0.8,
            ..KdParams::default()
        },
    );
    old.validate().unwrap();
    assert!(old.stats().nodes > s.nodes, "{:?} vs {s:?}", old.stats());
}

// ---- packets -------------------------------------------------------------------------------

/// Whether the packet's rays share the dominant axis and the sign class of every direction
/// component (the condition for the shared walk; other packets are traced ray by ray).
fn coherent(rays: &[Ray; 4]) -> bool {
    let class = |d: DVec3| {
        let a = d.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        (kz, d.to_array().map(|c| c.partial_cmp(&0.0)))
    };
    rays.iter().all(|r| class(r.dir) == class(rays[0].dir))
}

/// Packets of four rays against the same rays traced alone: every closest hit and every
/// any-hit answer must be bit-identical. Packet kinds: one origin with directions jittered
/// about a target (camera / shadow rays), parallel rays from nearby origins, axis-parallel
/// rays (parallel class), rays of random directions (mostly traced ray by ray), and lanes with
/// an empty interval, a zero or a NaN direction mixed in. Returns (packets, coherent ones).
fn check_packets(p: &[DVec3], t: &[[u32; 3]], n_packets: usize, seed: u64) -> (usize, usize) {
    let kd = KdTree::build(p, t);
    let corners: Vec<[DVec3; 3]> = t.iter().map(|x| x.map(|i| p[i as usize])).collect();
    let mut rng = Rng(seed);
    let bb = kd.bounds();
    let pad = 0.25 * bb.extent().max_element().max(1e-3);
    let (lo, hi) = (bb.min - DVec3::splat(pad), bb.max + DVec3::splat(pad));
    let point = |rng: &mut Rng| {
        DVec3::new(
            rng.range(lo.x, hi.x),
            rng.range(lo.y, hi.y),
            rng.range(lo.z, hi.z),
        )
    };
    let (mut n, mut n_coherent) = (0, 0);
    for k in 0..n_packets {
        let target = if corners.is_empty() {
            point(&mut rng)
        } else {
            let c = &corners[rng.below(corners.len())];
            let (a, b) = (rng.f() * 0.5, rng.f() * 0.5);
            c[0] + a * (c[1] - c[0]) + b * (c[2] - c[0])
        };
        let o = point(&mut rng);
        let spread = 1e-3 * pad * [1.0, 10.0, 100.0][k % 3];
        let mut rays: [Ray; 4] = std::array::from_fn(|_| Ray {
            origin: o,
            dir: target + rng.v3(-spread, spread) - o,
        });
        match k % 6 {
            1 => {
                // Parallel rays from nearby origins.
                let d = target - o;
                for r in rays.iter_mut() {
                    r.origin = o + rng.v3(-spread, spread);
                    r.dir = d;
                }
            }
            2 => {
                // Axis-parallel: one axis, origins possibly in a split plane.
                let axis = rng.below(3);
                let mut d = DVec3::ZERO;
                d[axis] = if rng.f() < 0.5 { 1.0 } else { -1.0 };
                let split = match kd.node(kd.root()) {
                    NodeRef::Inner { axis: a, split, .. } => Some((a, split)),
                    NodeRef::Leaf { .. } => None,
                };
                for r in rays.iter_mut() {
                    r.origin = target - 2.0 * pad * d + rng.v3(-spread, spread);
                    if let Some((a, s)) = split
                        && a != axis
                        && rng.f() < 0.5
                    {
                        r.origin[a] = s;
                    }
                    r.dir = d;
                }
            }
            3 => {
                for r in rays.iter_mut() {
                    r.dir = rng.unit();
                }
            }
            5 => {
                // Straight at the target along an axis: the other components change sign
                // within the packet (a mixed any-hit packet).
                let axis = rng.below(3);
                let mut origin = target;
                origin[axis] -= pad;
                for r in rays.iter_mut() {
                    r.origin = origin;
                    r.dir = target + rng.v3(-spread, spread) - origin;
                }
            }
            4 => {
                // Nearly parallel to a plane: a subnormal component, whose reciprocal is
                // finite but overflows the split parameters to infinity.
                let axis = rng.below(3);
                let tiny = if rng.f() < 0.5 { 1e-308 } else { -1e-308 };
                for r in rays.iter_mut() {
                    r.dir[axis] = tiny;
                }
            }
            _ => {}
        }
        let mut t_min = [0.0; 4];
        let mut t_max = [f64::INFINITY; 4];
        for i in 0..4 {
            if rng.f() < 0.3 {
                t_max[i] = rng.range(0.2, 1.5);
            }
            if rng.f() < 0.1 {
                t_min[i] = rng.range(0.0, 0.5);
            }
        }
        if k % 7 == 5 {
            // Dead lanes next to live ones.
            match rng.below(3) {
                0 => t_max[1] = t_min[1],
                1 => rays[2].dir = DVec3::ZERO,
                _ => rays[3].dir = DVec3::new(f64::NAN, 1.0, 0.0),
            }
        }
        n += 1;
        n_coherent += coherent(&rays) as usize;
        let got = kd.intersect4(&rays, t_min, t_max);
        let occ = kd.occluded4(&rays, t_min, t_max);
        for i in 0..4 {
            let want = kd.intersect(&rays[i], t_min[i], t_max[i]);
            assert_eq!(got[i], want, "packet {k} lane {i}: {:?}", rays[i]);
            assert_eq!(
                occ[i],
                kd.occluded(&rays[i], t_min[i], t_max[i]),
                "packet {k} lane {i}"
            );
        }
    }
    (n, n_coherent)
}

#[test]
fn packets_match_single_rays() {
    let mut rng = Rng(7007);
    let scenes = [
        soup(&mut rng, 2000, 0.05),
        slivers(&mut rng, 500),
        axis_aligned(&mut rng, 1000),
        cornell_like(),
        icosphere(3),
        tessellated_cube(7),
    ];
    for (s, (p, t)) in scenes.iter().enumerate() {
        let (n, c) = check_packets(p, t, 3000, 40 + s as u64);
        // Most packets take the shared walk (not only the ray-by-ray fallback).
        assert!(c > n / 2, "scene {s}: {c} of {n} packets coherent");
    }
    let (n, c) = check_packets(&[], &[], 50, 3);
    assert!(n == 50 && c > 0);
}

#[test]
fn camera_packets_of_the_cornell_box_match_single_rays() {
    // 2 x 2 pixel blocks of the real Cornell box camera (the renderer's packets are the
    // samples of one pixel) and shadow-ray packets from one hit point to four light points.
    let scene = svazek::load::default_scene().unwrap();
    let kd = KdTree::build(&scene.positions, &scene.triangles);
    let w = 96u32;
    let frame = svazek::camera::CameraFrame::new(&scene.camera, w, w).unwrap();
    let mut coherent_packets = 0;
    for j in (0..w).step_by(2) {
        for i in (0..w).step_by(2) {
            let rays: [Ray; 4] = std::array::from_fn(|l| {
                frame.primary_ray(
                    (i + l as u32 % 2) as f64 + 0.5,
                    (j + l as u32 / 2) as f64 + 0.5,
                )
            });
            coherent_packets += coherent(&rays) as usize;
            let hits = kd.intersect4(&rays, [0.0; 4], [f64::INFINITY; 4]);
            for l in 0..4 {
                assert_eq!(
                    hits[l],
                    kd.intersect(&rays[l], 0.0, f64::INFINITY),
                    "pixel {i},{j}"
                );
            }
            let h = hits[0].expect("primary rays hit");
            let x = rays[0].origin + h.t * rays[0].dir;
            let shadow: [Ray; 4] = std::array::from_fn(|l| {
                let target = DVec3::new(
                    213.0 + 40.0 * l as f64,
                    548.6,
                    227.0 + 30.0 * (l % 2) as f64,
                );
                Ray {
                    origin: x,
                    dir: target - x,
                }
            });
            let occ = kd.occluded4(&shadow, [1e-6; 4], [1.0 - 1e-6; 4]);
            for l in 0..4 {
                assert_eq!(
                    occ[l],
                    kd.occluded(&shadow[l], 1e-6, 1.0 - 1e-6),
                    "pixel {i},{j}"
                );
            }
        }
    }
    assert!(coherent_packets > 2000, "{coherent_packets}");
}

/// A closest hit as bits (t, triangle, u, v) and the any-hit answer.
type Answer = (Option<(u64, u32, u64, u64)>, bool);

/// Scaling a scene and its rays (origins and directions) by a power of two changes no
/// rounding anywhere: the build compares ratios of areas and the ray test forms differences,
/// products and quotients of coordinates, all of which scale exactly while they stay normal
/// numbers. So every answer must be bit for bit that of the unit scene, across 1000 binary
/// orders of magnitude (2^±500, about 10^±150: products of two coordinates, such as areas
/// and edge functions, must stay finite and normal; at 2^-520 the areas become subnormal and
/// the tree differs). The tree's shape is also the same. This checks the tree far beyond
/// `hostile_coordinates_never_panic_or_give_nan`, which only asks for finite answers, and
/// without a tolerance: the unit scene's answers are themselves checked against brute force
/// in `random_soups_match_brute_force` and `height_field_matches_brute_force_...`.
#[test]
fn answers_do_not_change_when_the_scene_is_scaled_by_powers_of_two() {
    let mut rng = Rng(4242);
    let (mut p, mut t) = soup(&mut rng, 400, 0.08);
    let (hp, ht) = height_field(12);
    let base = p.len() as u32;
    p.extend(hp.iter().map(|&q| q + DVec3::new(-0.5, -0.3, 0.2)));
    t.extend(ht.iter().map(|tri| tri.map(|i| i + base)));
    let rays: Vec<(Ray, f64, f64)> = (0..3000)
        .map(|i| {
            let origin = rng.v3(-0.6, 1.6);
            let dir = if i % 2 == 0 {
                rng.unit() * rng.range(0.1, 3.0)
            } else {
                let tri = t[rng.below(t.len())].map(|k| p[k as usize]);
                point_on(&mut rng, &tri) - origin
            };
            let (t_min, t_max) = match i % 3 {
                0 => (0.0, f64::INFINITY),
                1 => (rng.range(0.0, 0.5), rng.range(0.5, 2.0)),
                _ => (1e-9, 1.0),
            };
            (Ray { origin, dir }, t_min, t_max)
        })
        .collect();
    let unit = KdTree::build(&p, &t);
    let answers = |kd: &KdTree, k: i32| -> Vec<Answer> {
        rays.iter()
            .map(|(r, t0, t1)| {
                let r = Ray {
                    origin: beams::poly::scale_pow2(r.origin, k),
                    dir: beams::poly::scale_pow2(r.dir, k),
                };
                let h = kd
                    .intersect(&r, *t0, *t1)
                    .map(|h| (h.t.to_bits(), h.tri, h.u.to_bits(), h.v.to_bits()));
                (h, kd.occluded(&r, *t0, *t1))
            })
            .collect()
    };
    let want = answers(&unit, 0);
    let hits = want.iter().filter(|a| a.0.is_some()).count();
    assert!(hits > 800, "only {hits} hits");
    let su = unit.stats();
    for k in [-500, -300, -160, -53, -1, 1, 7, 64, 200, 330, 500] {
        let q: Vec<DVec3> = p.iter().map(|&v| beams::poly::scale_pow2(v, k)).collect();
        let kd = KdTree::build(&q, &t);
        kd.validate().unwrap();
        let s = kd.stats();
        assert_eq!(
            (s.nodes, s.leaves, s.prim_refs, s.depth),
            (su.nodes, su.leaves, su.prim_refs, su.depth),
            "2^{k}: a different tree"
        );
        let got = answers(&kd, k);
        // Packets give the single rays' answers at every scale too.
        for (c, chunk) in rays.chunks_exact(4).enumerate() {
            let r: [Ray; 4] = std::array::from_fn(|l| Ray {
                origin: beams::poly::scale_pow2(chunk[l].0.origin, k),
                dir: beams::poly::scale_pow2(chunk[l].0.dir, k),
            });
            let (t0, t1) = (
                std::array::from_fn(|l| chunk[l].1),
                std::array::from_fn(|l| chunk[l].2),
            );
            let h4 = kd.intersect4(&r, t0, t1);
            let o4 = kd.occluded4(&r, t0, t1);
            for l in 0..4 {
                let h = h4[l].map(|h| (h.t.to_bits(), h.tri, h.u.to_bits(), h.v.to_bits()));
                assert_eq!((h, o4[l]), got[4 * c + l], "2^{k}: packet {c} lane {l}");
            }
        }
        let differ: Vec<usize> = (0..rays.len()).filter(|&i| got[i] != want[i]).collect();
        assert!(
            differ.is_empty(),
            "2^{k}: {} of {} answers differ, first ray {}: {:?} vs {:?}",
            differ.len(),
            rays.len(),
            differ[0],
            got[differ[0]],
            want[differ[0]]
        );
    }
}
