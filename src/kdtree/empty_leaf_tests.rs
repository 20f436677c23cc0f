//! The empty-leaf flags (`EMPTY_BELOW`, `EMPTY_ABOVE`) against the same tree with the flags
//! cleared (which walks as before the flags, visiting every empty leaf), bit for bit: every
//! walk (single ray plain and in space, closest and any hit; packets closest and any hit,
//! mixed signs, dead lanes) on height fields, boxes, soups (big triangles mixed with small
//! ones: hits found in one leaf that lie in later cells, the case that needs the in-place exit
//! test), tiny trees and the Cornell box. From an independent review of the change.

use super::tests::add_box;
use super::*;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn f(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn r(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn v(&mut self, lo: DVec3, hi: DVec3) -> DVec3 {
        DVec3::new(self.r(lo.x, hi.x), self.r(lo.y, hi.y), self.r(lo.z, hi.z))
    }
}

fn ulps(x: f64, k: i64) -> f64 {
    if !x.is_finite() {
        return x;
    }
    f64::from_bits((x.to_bits() as i64 + k) as u64)
}

fn bits(h: &Option<Hit>) -> Option<(u64, u32, u64, u64)> {
    h.map(|h| (h.t.to_bits(), h.tri, h.u.to_bits(), h.v.to_bits()))
}

fn cleared(p: &[DVec3], t: &[[u32; 3]]) -> KdTree {
    KdTree::build(p, t).without_empty_leaf_flags()
}

fn singles(kd: &KdTree, ray: &Ray, a: f64, b: f64) -> [Option<(u64, u32, u64, u64)>; 4] {
    let Some(shear) = tri::RayShear::new(ray.origin, ray.dir) else {
        return [None; 4];
    };
    if a.is_nan() || b.is_nan() || a >= b {
        return [None; 4];
    }
    [
        bits(&kd.walk_on::<false, false>(&shear, ray, a, b)),
        bits(&kd.walk_on::<false, true>(&shear, ray, a, b)),
        bits(&kd.walk_on::<true, false>(&shear, ray, a, b)).map(|_| (1, 0, 0, 0)),
        bits(&kd.walk_on::<true, true>(&shear, ray, a, b)).map(|_| (1, 0, 0, 0)),
    ]
}

fn splits(kd: &KdTree) -> [Vec<f64>; 3] {
    let mut s: [Vec<f64>; 3] = Default::default();
    for n in &kd.nodes {
        if n.bits & 3 != LEAF {
            s[(n.bits & 3) as usize].push(n.split);
        }
    }
    s
}

/// Compares the flagged and the cleared tree of `(p, t)` on `n` rays; returns the number of
/// queries and of differences (printing the first few).
fn compare(name: &str, p: &[DVec3], t: &[[u32; 3]], n: usize, seed: u64) -> (usize, usize) {
    let kd = KdTree::build(p, t);
    kd.validate().unwrap();
    let old = cleared(p, t);
    let mut rng = Rng(seed);
    let (lo, hi) = if t.is_empty() {
        (DVec3::splat(-1.0), DVec3::splat(1.0))
    } else {
        (kd.bounds.min, kd.bounds.max)
    };
    let e = hi - lo;
    let sp = splits(&kd);
    let (mut queries, mut differ) = (0usize, 0usize);
    let mut report = |what: &str,
                      ray: &Ray,
                      a: f64,
                      b: f64,
                      x: &dyn std::fmt::Debug,
                      y: &dyn std::fmt::Debug| {
        differ += 1;
        if differ <= 10 {
            eprintln!("[{name}] {what}: {ray:?} ({a:e}, {b:e}): flags {x:?} cleared {y:?}");
        }
    };
    let mut rays = Vec::new();
    for r in 0..n {
        let mut o = rng.v(lo - e * 0.3, hi + e * 0.3);
        let mut d = rng.v(lo, hi) - o;
        match r % 6 {
            1 => {
                // zero components, origin on a split plane
                for k in 0..3 {
                    if rng.below(2) == 0 {
                        d[k] = 0.0;
                        if !sp[k].is_empty() && rng.below(3) != 0 {
                            o[k] = ulps(sp[k][rng.below(sp[k].len())], rng.below(3) as i64 - 1);
                        }
                    }
                }
                if d == DVec3::ZERO {
                    d.x = 1.0;
                }
            }
            2 => {
                let k = rng.below(3);
                d[k] = [1e-310, -1e-310, 1e-300, -5e-324, 1e-170][rng.below(5)];
            }
            3 => {
                let k = rng.below(3);
                if !sp[k].is_empty() {
                    o[k] = sp[k][rng.below(sp[k].len())];
                }
            }
            4 => {
                // from above, steep (height fields)
                o = rng.v(lo, hi);
                o.y = hi.y + e.y * rng.r(0.0, 3.0);
                d = rng.v(lo, hi) - o;
            }
            _ => {}
        }
        rays.push(Ray { origin: o, dir: d });
    }
    for ray in &rays {
        let h = kd.intersect(ray, 0.0, f64::INFINITY);
        let mut iv = vec![
            (0.0, f64::INFINITY),
            (f64::NEG_INFINITY, f64::INFINITY),
            (rng.r(0.0, 1.0), f64::INFINITY),
            (0.0, rng.r(0.0, 1.5)),
            (rng.r(0.0, 0.5), rng.r(0.5, 1.0)),
        ];
        if let Some(h) = h {
            for k in [-3, -1, 0, 1, 3] {
                iv.push((0.0, ulps(h.t, k)));
                iv.push((ulps(h.t, k), f64::INFINITY));
            }
        }
        for (a, b) in iv {
            queries += 1;
            let (x, y) = (singles(&kd, ray, a, b), singles(&old, ray, a, b));
            if x != y {
                report("single", ray, a, b, &x, &y);
            }
        }
    }
    // Packets: coherent, mixed signs (any hit), dead lanes.
    for i in 0..rays.len() {
        let mut rs = [rays[i]; 4];
        let mut a = [0.0; 4];
        let mut b = [f64::INFINITY; 4];
        let mode = i % 5;
        for l in 1..4 {
            let mut d = rs[0].dir;
            match mode {
                0 => d += rng.v(-DVec3::ONE, DVec3::ONE) * d.length() * 0.02,
                1 | 2 => {
                    for k in 0..3 {
                        if rng.below(3) == 0 {
                            d[k] = -d[k];
                        }
                    }
                }
                3 => d = rays[rng.below(rays.len())].dir,
                _ => {
                    let k = rng.below(3);
                    d[k] = 0.0;
                    d += rng.v(-DVec3::ONE, DVec3::ONE) * 0.01;
                    d[k] = 0.0;
                }
            }
            rs[l].dir = d;
        }
        if mode == 4 {
            // a common zero component
            let k = (0..3).find(|&k| rs[1].dir[k] == 0.0).unwrap_or(0);
            for r in &mut rs {
                r.dir[k] = 0.0;
                if r.dir == DVec3::ZERO {
                    r.dir[(k + 1) % 3] = 1.0;
                }
            }
        }
        for l in 0..4 {
            match rng.below(6) {
                0 => b[l] = rng.r(0.1, 1.0),
                1 => {
                    if let Some(h) = kd.intersect(&rs[l], 0.0, f64::INFINITY) {
                        b[l] = ulps(h.t, rng.below(7) as i64 - 3);
                    }
                }
                2 => {
                    if let Some(h) = kd.intersect(&rs[l], 0.0, f64::INFINITY) {
                        a[l] = ulps(h.t, rng.below(7) as i64 - 3);
                    }
                }
                3 if mode == 2 => {
                    // dead lane
                    match rng.below(3) {
                        0 => rs[l].dir = DVec3::ZERO,
                        1 => a[l] = f64::NAN,
                        _ => (a[l], b[l]) = (1.0, 0.5),
                    }
                }
                _ => {}
            }
        }
        queries += 1;
        let (x, y) = (kd.intersect4(&rs, a, b), old.intersect4(&rs, a, b));
        let (xb, yb) = (x.map(|h| bits(&h)), y.map(|h| bits(&h)));
        if xb != yb {
            report("intersect4", &rs[0], a[0], b[0], &(rs, a, b, xb), &yb);
        }
        let (x, y) = (kd.occluded4(&rs, a, b), old.occluded4(&rs, a, b));
        if x != y {
            report("occluded4", &rs[0], a[0], b[0], &(rs, a, b, x), &y);
        }
        // and lane by lane against single rays
        let s: [bool; 4] = std::array::from_fn(|l| kd.occluded(&rs[l], a[l], b[l]));
        if s != x {
            report(
                "occluded4 vs occluded",
                &rs[0],
                a[0],
                b[0],
                &(rs, a, b, x),
                &s,
            );
        }
        let si: [_; 4] = std::array::from_fn(|l| bits(&kd.intersect(&rs[l], a[l], b[l])));
        if si != xb {
            report(
                "intersect4 vs intersect",
                &rs[0],
                a[0],
                b[0],
                &(rs, a, b, xb),
                &si,
            );
        }
    }
    (queries, differ)
}

fn height_field(n: usize, flat: bool) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    let mut t = Vec::new();
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
            let mut h = 0.05 * (17.0 * x).sin() * (13.0 * y).cos();
            if flat && h < 0.0 {
                h = 0.0;
            }
            p.push(DVec3::new(x, h, y));
        }
    }
    for j in 0..n {
        for i in 0..n {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (p, t)
}

fn check(name: &str, p: &[DVec3], t: &[[u32; 3]], n: usize, seed: u64) {
    let (q, d) = compare(name, p, t, n, seed);
    assert_eq!(d, 0, "[{name}] {d} of {q} queries differ");
}

#[test]
fn flags_agree_on_height_fields() {
    let (p, t) = height_field(10, true);
    check("hf10flat", &p, &t, 3000, 1);
    let (p, t) = height_field(64, true);
    check("hf64flat", &p, &t, 3000, 2);
    let (p, t) = height_field(64, false);
    check("hf64", &p, &t, 3000, 3);
}

#[test]
fn flags_agree_on_boxes_soups_and_the_cornell_box() {
    let (mut p, mut t) = (Vec::new(), Vec::new());
    let mut rng = Rng(99);
    for i in 0..7 {
        for j in 0..7 {
            for k in 0..7 {
                if rng.below(3) == 0 {
                    let lo = DVec3::new(i as f64, j as f64, k as f64) * 2.0;
                    add_box(&mut p, &mut t, lo, lo + DVec3::splat(1.0));
                }
            }
        }
    }
    check("sparse boxes", &p, &t, 3000, 4);
    let (mut p, mut t) = (Vec::new(), Vec::new());
    add_box(&mut p, &mut t, DVec3::ZERO, DVec3::ONE);
    add_box(&mut p, &mut t, DVec3::splat(3.0), DVec3::splat(4.0));
    check("two boxes", &p, &t, 3000, 5);
    for (n, size, seed) in [
        (30, 0.3, 6),
        (2000, 0.1, 7),
        (300, 3.0, 12),
        (1500, 1.5, 13),
    ] {
        let mut p = Vec::new();
        let t: Vec<[u32; 3]> = (0..n as u32)
            .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect();
        for _ in 0..n {
            let c = rng.v(DVec3::ZERO, DVec3::splat(10.0));
            for _ in 0..3 {
                p.push(c + rng.v(-DVec3::ONE, DVec3::ONE) * size);
            }
        }
        check("soup", &p, &t, 3000, seed);
    }
    // Big and small triangles mixed: hits found in one leaf lie in later cells.
    let mut p = Vec::new();
    let n = 1200u32;
    let t: Vec<[u32; 3]> = (0..n).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    for i in 0..n {
        let size = if i % 10 == 0 { 6.0 } else { 0.2 };
        let c = rng.v(DVec3::ZERO, DVec3::splat(10.0));
        for _ in 0..3 {
            p.push(c + rng.v(-DVec3::ONE, DVec3::ONE) * size);
        }
    }
    check("big+small soup", &p, &t, 20000, 14);
    let s = crate::load::default_scene().unwrap();
    check("cornell", &s.positions, &s.triangles, 3000, 8);
}

#[test]
fn flags_agree_on_tiny_trees() {
    check("empty", &[], &[], 200, 9);
    let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y];
    check("one", &p, &[[0, 1, 2]], 1000, 10);
    let mut p = p;
    p.extend([
        DVec3::splat(10.0),
        DVec3::new(11.0, 10.0, 10.0),
        DVec3::new(10.0, 11.0, 10.0),
    ]);
    check("two", &p, &[[0, 1, 2], [3, 4, 5]], 1000, 11);
}

/// Skipping empty leaves by their parent's flags gives the answers of visiting them: a
/// height field (whose trees hold many empty leaves above the surface) against a copy of
/// its tree with the flags cleared, both walks, closest and any hit, rays from above and
/// from the sides, segment ends at random and a few ulps around the hits.
#[test]
fn skipping_empty_leaves_gives_the_answers_of_visiting_them() {
    let (p, t) = height_field(40, false);
    let kd = KdTree::build(&p, &t);
    kd.validate().unwrap();
    let flagged = kd
        .nodes
        .iter()
        .filter(|n| n.bits & 3 != LEAF && n.count != 0)
        .count();
    assert!(
        kd.nodes.len() >= KD_SPACE_TEST_MIN_NODES && flagged > 100,
        "{flagged}"
    );
    let plain = cleared(&p, &t);
    assert!(plain.validate().unwrap_err().contains("flags"));
    let mut rng = Rng(0x51a7_2e1d_0b3c_9f47);
    let mut f = || rng.f();
    let (mut hits, mut queries, mut differ) = (0, 0, 0);
    for r in 0..20_000 {
        let origin = if r % 2 == 0 {
            DVec3::new(f() * 1.4 - 0.2, 0.1 + f(), f() * 1.4 - 0.2)
        } else {
            DVec3::new(f() * 3.0 - 1.0, f() * 0.2 - 0.1, -0.5 - f())
        };
        let aim = DVec3::new(f(), f() * 0.1 - 0.05, f());
        let ray = Ray {
            origin,
            dir: aim - origin,
        };
        let t_max = if r % 3 == 0 { f() * 2.0 } else { f64::INFINITY };
        let mut segments = vec![(0.0, t_max)];
        if let Some(h) = kd.intersect(&ray, 0.0, f64::INFINITY) {
            hits += 1;
            for k in [-3, -1, 0, 1, 3] {
                segments.push((0.0, ulps(h.t, k)));
                segments.push((ulps(h.t, k), f64::INFINITY));
            }
        }
        for (a, b) in segments {
            queries += 1;
            differ += (singles(&kd, &ray, a, b) != singles(&plain, &ray, a, b)) as usize;
        }
    }
    assert!(hits > 8000, "only {hits} hits");
    assert_eq!(differ, 0, "answers differ on {differ} of {queries} queries");
}
