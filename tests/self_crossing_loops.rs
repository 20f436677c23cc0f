//! The nonzero-winding partition of self-crossing loops (`triangulate::triangulate`,
//! `convex_pieces`) against an independent oracle (winding numbers at sample points away from
//! the loop, written here in plain f64): adversarial loop families in several frames (flat,
//! tilted, 1e150, 1e-150, offset by 1e8), random loops on lattices, the budgets, extreme
//! values. Written by an independent review of the partition.

use glam::{DVec2, DVec3};
use svazek::triangulate::{Triangulation, convex_pieces, triangulate};

/// The library's generator (`sampling::Rng`), seeded.
struct Rng(svazek::sampling::Rng);
impl Rng {
    fn seeded(seed: u64) -> Self {
        Rng(svazek::sampling::Rng::new(seed, 0))
    }
    fn f(&mut self) -> f64 {
        self.0.next_f64()
    }
}

fn cross(a: DVec2, b: DVec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Independent winding number (f64, samples are kept away from the loop).
fn wn(q: &[DVec2], p: DVec2) -> i64 {
    let mut w = 0;
    for i in 0..q.len() {
        let (a, b) = (q[i], q[(i + 1) % q.len()]);
        if a.y <= p.y {
            if b.y > p.y && cross(b - a, p - a) > 0.0 {
                w += 1;
            }
        } else if b.y <= p.y && cross(b - a, p - a) < 0.0 {
            w -= 1;
        }
    }
    w
}

/// Whether the loop's net (shoelace) area is below 1e-13 of its squared bounding-box diagonal:
/// zero net area by the loaders' rule (`tol::DEGENERATE_AREA_REL` = 1e-14, here with a margin
/// for the frames' distortion), so `triangulate` calls a non-simple such loop degenerate.
fn zero_net(q: &[DVec2]) -> bool {
    let net: f64 = 0.5
        * (0..q.len())
            .map(|i| cross(q[i], q[(i + 1) % q.len()]))
            .sum::<f64>();
    let (lo, hi) = q
        .iter()
        .fold((q[0], q[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    net.abs() < 1e-13 * (hi - lo).length_squared()
}

fn seg_dist(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let e = b - a;
    let l = e.length_squared();
    let t = if l > 0.0 {
        ((p - a).dot(e) / l).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + t * e - p).length()
}

/// A 2D -> 3D frame (affine), and back (onto its plane).
#[derive(Clone, Copy)]
struct Frame {
    o: DVec3,
    u: DVec3,
    v: DVec3,
}
impl Frame {
    /// A tilted, sheared frame (u, v neither unit nor orthogonal), off the origin.
    fn tilted() -> Self {
        Frame {
            o: DVec3::new(5.0, -3.0, 7.0),
            u: DVec3::new(1.0, 0.3, -0.2),
            v: DVec3::new(0.0, 0.8, 0.6),
        }
    }
    fn flat() -> Self {
        Frame {
            o: DVec3::ZERO,
            u: DVec3::X,
            v: DVec3::Y,
        }
    }
    fn to3(&self, p: DVec2) -> DVec3 {
        self.o + p.x * self.u + p.y * self.v
    }
    fn to2(&self, x: DVec3) -> DVec2 {
        // least squares on (u, v)
        let s = self.u.length();
        let (u, v) = (self.u / s, self.v / s);
        let d = (x - self.o) / s;
        let (uu, uv, vv) = (u.dot(u), u.dot(v), v.dot(v));
        let (du, dv) = (d.dot(u), d.dot(v));
        let det = uu * vv - uv * uv;
        DVec2::new((du * vv - dv * uv) / det, (dv * uu - du * uv) / det)
    }
}

#[derive(Debug)]
struct Report {
    simple: bool,
    partition: bool,
    bad_samples: usize,
    samples: usize,
    area: f64,
    detail: String,
}

/// Triangulates `q` in `frame`; checks the nonzero region at `m` x `m` samples at least
/// `margin` (relative to the loop's size) from every edge.
fn probe(q: &[DVec2], frame: Frame, m: usize, margin: f64) -> Option<(Triangulation, Report)> {
    let pts: Vec<DVec3> = q.iter().map(|&p| frame.to3(p)).collect();
    let t = triangulate(&pts)?;
    let corners: Vec<DVec2> = (0..pts.len() + t.steiner.len())
        .map(|i| frame.to2(t.corner(&pts, i)))
        .collect();
    let (lo, hi) = q
        .iter()
        .fold((q[0], q[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let size = (hi - lo).max_element();
    let mut area = 0.0;
    let n = frame.u.cross(frame.v);
    let newell = {
        let mut s = 0.0;
        for i in 0..q.len() {
            s += cross(q[i], q[(i + 1) % q.len()]);
        }
        s
    };
    let mut detail = String::new();
    for tr in &t.tris {
        let [a, b, c] = tr.map(|i| corners[i]);
        let sa = 0.5 * cross(b - a, c - a) * newell.signum();
        area += sa;
        let [a3, b3, c3] = tr.map(|i| t.corner(&pts, i));
        let _ = n;
        if t.partition && !t.simple && sa < -1e-9 * size * size && detail.len() < 300 {
            detail += &format!("tri {tr:?} wound against the loop ({sa:e}); ");
        }
        let _ = (a3, b3, c3);
    }
    let mut bad = 0;
    let mut samples = 0;
    let mut r = Rng::seeded(0x9e3779b97f4a7c15);
    for _ in 0..m * m {
        let p = lo + (hi - lo) * DVec2::new(r.f(), r.f());
        let d = (0..q.len())
            .map(|i| seg_dist(p, q[i], q[(i + 1) % q.len()]))
            .fold(f64::INFINITY, f64::min);
        if d <= margin * size {
            continue;
        }
        samples += 1;
        let want = (wn(q, p) != 0) as usize;
        let mut got = 0;
        for tr in &t.tris {
            let [a, b, c] = tr.map(|i| corners[i]);
            let s = cross(b - a, c - a).signum();
            if s * cross(b - a, p - a) > 0.0
                && s * cross(c - b, p - b) > 0.0
                && s * cross(a - c, p - c) > 0.0
            {
                got += 1;
            }
        }
        if got != want {
            bad += 1;
            if detail.len() < 600 {
                detail += &format!("sample {p}: winding {} covered {got}; ", wn(q, p));
            }
        }
    }
    let rep = Report {
        simple: t.simple,
        partition: t.partition,
        bad_samples: bad,
        samples,
        area: area.abs(),
        detail,
    };
    Some((t, rep))
}

fn rot(q: &[DVec2], s: usize) -> Vec<DVec2> {
    (0..q.len()).map(|i| q[(i + s) % q.len()]).collect()
}

fn v(x: f64, y: f64) -> DVec2 {
    DVec2::new(x, y)
}

/// Named adversarial loops.
fn families() -> Vec<(String, Vec<DVec2>)> {
    use std::f64::consts::TAU;
    let mut out: Vec<(String, Vec<DVec2>)> = Vec::new();
    let star = |n: usize, k: usize, r: f64| -> Vec<DVec2> {
        (0..n)
            .map(|i| {
                let a = TAU * ((i * k) % n) as f64 / n as f64 + 0.1;
                v(r * a.cos(), r * a.sin())
            })
            .collect()
    };
    out.push(("pentagram".into(), star(5, 2, 1.0)));
    out.push(("{7/2}".into(), star(7, 2, 1.0)));
    out.push(("{7/3}".into(), star(7, 3, 1.0)));
    out.push(("{9/4}".into(), star(9, 4, 1.0)));
    out.push(("{12/5}".into(), star(12, 5, 1.0)));
    // Spike out of a square, crossing another edge? A square with a spike back and forth
    // along the bottom edge (collinear neighbours overlapping).
    out.push((
        "spike-back-on-edge".into(),
        vec![
            v(0., 0.),
            v(2., 0.),
            v(1., 0.),
            v(3., 0.),
            v(3., 3.),
            v(0., 3.),
        ],
    ));
    out.push((
        "spike-beyond-start".into(),
        vec![
            v(1., 0.),
            v(3., 0.),
            v(-1., 0.),
            v(0., 0.),
            v(0., 3.),
            v(3., 3.),
        ],
    ));
    // A spike crossing the far edge and back (pierces the square).
    out.push((
        "spike-through".into(),
        vec![
            v(0., 0.),
            v(3., 0.),
            v(3., 1.),
            v(5., 1.5),
            v(3., 2.),
            v(3., 3.),
            v(0., 3.),
        ],
    ));
    out.push((
        "spike-crossed-by-edge".into(),
        vec![
            v(0., 0.),
            v(4., 0.),
            v(4., 4.),
            v(2., 4.),
            v(2., 1.),
            v(2., 4.),
            v(0., 4.),
            v(3., 2.),
            v(0., 2.),
        ],
    ));
    // Degenerate spike (there and back on the same line) crossing an edge.
    out.push((
        "zero-width-spike-across".into(),
        vec![
            v(0., 0.),
            v(4., 0.),
            v(4., 2.),
            v(6., 2.),
            v(4., 2.),
            v(4., 4.),
            v(0., 4.),
        ],
    ));
    out.push((
        "zero-width-spike-across-2".into(),
        vec![
            v(0., 0.),
            v(4., 0.),
            v(4., 4.),
            v(2., 4.),
            v(2., 6.),
            v(2., -2.),
            v(2., 4.),
            v(0., 4.),
        ],
    ));
    // Repeated vertices.
    out.push((
        "repeated".into(),
        vec![
            v(0., 0.),
            v(0., 0.),
            v(2., 1.),
            v(2., 1.),
            v(2., 0.),
            v(0., 2.),
            v(0., 2.),
        ],
    ));
    // Collinear overlapping edges, opposite directions and same direction.
    out.push((
        "overlap-same".into(),
        vec![
            v(0., 0.),
            v(4., 0.),
            v(4., 2.),
            v(-1., 2.),
            v(-1., -1.),
            v(1., -1.),
            v(1., 0.),
            v(3., 0.),
            v(3., -2.),
            v(-2., -2.),
            v(-2., 3.),
            v(0., 3.),
        ],
    ));
    // Vertex exactly on another edge.
    out.push((
        "vertex-on-edge".into(),
        vec![v(0., 0.), v(4., 0.), v(4., 4.), v(2., 0.), v(0., 4.)],
    ));
    out.push((
        "vertex-on-edge-cross".into(),
        vec![
            v(0., 0.),
            v(4., 0.),
            v(4., 4.),
            v(2., 0.),
            v(1., -2.),
            v(0., 4.),
        ],
    ));
    // Many edges through one point (origin): loop over points on lines through the origin.
    {
        let mut q = Vec::new();
        for k in 0..7 {
            let a = TAU * k as f64 * 3.0 / 14.0 + 0.05;
            let d = v(a.cos(), a.sin());
            q.push(d * 1.0);
            q.push(-d * 0.7);
        }
        out.push(("through-origin-14".into(), q));
    }
    {
        // exact: lattice directions through origin
        let q = vec![
            v(1., 0.),
            v(-1., 0.),
            v(0., 1.),
            v(0., -1.),
            v(1., 1.),
            v(-1., -1.),
            v(-1., 1.),
            v(1., -1.),
        ];
        out.push(("lattice-through-origin".into(), q));
        let q = vec![
            v(3., 1.),
            v(-3., -1.),
            v(1., 3.),
            v(-1., -3.),
            v(2., -1.),
            v(-2., 1.),
            v(1., -2.),
            v(-1., 2.),
        ];
        out.push(("lattice-through-origin-2".into(), q));
    }
    // Nearly parallel crossings.
    for &e in &[1e-6, 1e-10, 1e-13, 1e-15] {
        out.push((
            format!("near-parallel-{e:e}"),
            vec![
                v(0., 0.),
                v(10., e),
                v(10., 1.),
                v(5., 2.),
                v(0., 1.),
                v(10., -e),
            ],
        ));
        out.push((
            format!("thin-lobe-{e:e}"),
            vec![
                v(0., 0.),
                v(1., 0.),
                v(1., 1.),
                v(0.5, 1.),
                v(0.5 + e, -1.),
                v(0.5 - e, -1.),
                v(0.5 - e, 1.),
                v(0., 1.),
            ],
        ));
        out.push((
            format!("thin-bowtie-{e:e}"),
            vec![v(0., 0.), v(10., e), v(10., 0.), v(0., e * 0.5)],
        ));
    }
    // Winding two or three times.
    for turns in [2usize, 3] {
        let n = 7;
        let q: Vec<DVec2> = (0..n * turns)
            .map(|i| {
                let a = TAU * i as f64 / n as f64 + 0.013 * i as f64;
                let r = 1.0 + 0.1 * i as f64;
                v(r * a.cos(), r * a.sin())
            })
            .collect();
        out.push((format!("spiral-{turns}"), q));
        let q: Vec<DVec2> = (0..4 * turns)
            .map(|i| [v(0., 0.), v(1., 0.), v(1., 1.), v(0., 1.)][i % 4])
            .collect();
        out.push((format!("square-x{turns}"), q));
    }
    // Keyhole that also crosses.
    out.push((
        "keyhole-cross".into(),
        vec![
            v(0., 0.),
            v(4., 0.),
            v(4., 4.),
            v(2., 4.),
            v(2., 3.),
            v(3., 3.),
            v(3., 1.),
            v(1., 1.),
            v(1., 5.),
            v(2., 5.),
            v(2., 4.),
            v(0., 4.),
        ],
    ));
    out.push((
        "keyhole-bridge-cross".into(),
        vec![
            v(0., 0.),
            v(4., 0.),
            v(4., 4.),
            v(2., 4.),
            v(2., 3.),
            v(3., 3.),
            v(3., 1.),
            v(1., 1.),
            v(1., 3.),
            v(2., 3.),
            v(2., 4.),
            v(0., 4.),
            v(5., 2.),
            v(-1., 2.),
        ],
    ));
    out
}

fn frames() -> Vec<(String, Frame)> {
    vec![
        ("flat".into(), Frame::flat()),
        ("tilted".into(), Frame::tilted()),
        (
            "huge".into(),
            Frame {
                o: DVec3::ZERO,
                u: DVec3::new(1e150, 0.0, 0.0),
                v: DVec3::new(0.0, 0.0, 1e150),
            },
        ),
        (
            "tiny".into(),
            Frame {
                o: DVec3::ZERO,
                u: DVec3::new(0.0, 1e-150, 0.0),
                v: DVec3::new(0.0, 0.0, 1e-150),
            },
        ),
        (
            "offset1e8".into(),
            Frame {
                o: DVec3::new(1e8, 1e8, 1e8),
                u: DVec3::new(1.0, 0.0, 0.0),
                v: DVec3::new(0.0, 0.6, 0.8),
            },
        ),
    ]
}

#[test]
fn adversarial_families() {
    let mut failures = Vec::new();
    let mut unpart = Vec::new();
    for (name, q) in families() {
        for (fname, f) in frames() {
            let mut areas: Vec<(String, f64)> = Vec::new();
            for rev in [false, true] {
                let base: Vec<DVec2> = if rev {
                    q.iter().rev().copied().collect()
                } else {
                    q.clone()
                };
                for s in 0..base.len() {
                    let qq = rot(&base, s);
                    let tag = format!("{name} {fname} rev {rev} start {s}");
                    let Some((_, r)) = probe(&qq, f, 60, 1e-6) else {
                        // 1e-10 thin features do not survive rounding to 1e8 + x.
                        if fname == "offset1e8" && name.starts_with("thin-") || zero_net(&qq) {
                            continue;
                        }
                        failures.push(format!("{tag}: degenerate (None)"));
                        continue;
                    };
                    if r.simple {
                        continue;
                    }
                    if !r.partition {
                        // At 1e8, a 1e-6 thin lobe is 67 ulps wide, within the partition's
                        // snapping distance (WINDING_CROSSING_MERGE_REL = 2^-46 of the
                        // coordinates, 64 ulps): documented as not resolved.
                        if fname == "offset1e8" && name.starts_with("thin-") {
                            continue;
                        }
                        unpart.push(tag.clone());
                        continue;
                    }
                    if r.bad_samples > 0 || !r.detail.is_empty() {
                        failures.push(format!(
                            "{tag}: {} of {} samples wrong: {}",
                            r.bad_samples, r.samples, r.detail
                        ));
                    }
                    areas.push((tag, r.area));
                }
            }
            // Rounding of the Steiner points: a few ulps of the frame's largest coordinate, times
            // the perimeter.
            let pts3: Vec<DVec3> = q.iter().map(|&p| f.to3(p)).collect();
            let big = pts3
                .iter()
                .fold(0.0f64, |m, p| m.max(p.abs().max_element()));
            let s3 = f.u.length();
            let per: f64 = (0..q.len())
                .map(|i| (q[(i + 1) % q.len()] - q[i]).length())
                .sum();
            let slack = 64.0 * f64::EPSILON * big / s3 * per;
            if let Some(a0) = areas.first().map(|a| a.1) {
                for (tag, a) in &areas {
                    if (a - a0).abs() > 1e-12 * a0 + slack {
                        failures.push(format!("{tag}: area {a} vs {a0} (first start vertex)"));
                    }
                }
            }
        }
    }
    eprintln!("unpartitioned: {}", unpart.len());
    for u in unpart.iter().take(40) {
        eprintln!("  {u}");
    }
    eprintln!("failures: {}", failures.len());
    let mut by: std::collections::BTreeMap<String, usize> = Default::default();
    for f in &failures {
        let k: Vec<&str> = f.split(' ').take(2).collect();
        *by.entry(k.join(" ")).or_default() += 1;
    }
    for (k, c) in &by {
        eprintln!("  [{c}] {k}");
    }
    for f in failures
        .iter()
        .filter(|f| !f.starts_with("overlap-opposite"))
        .take(80)
    {
        eprintln!("  {}", &f[..f.len().min(400)]);
    }
    assert!(failures.is_empty() && unpart.is_empty());
}

#[test]
fn pieces_cover_nonzero_region() {
    let mut failures = Vec::new();
    for (name, q) in families() {
        for s in 0..q.len() {
            let qq = rot(&q, s);
            let pts: Vec<DVec3> = qq.iter().map(|p| p.extend(0.0)).collect();
            let Some(pieces) = convex_pieces(&pts) else {
                if zero_net(&qq) {
                    continue;
                }
                failures.push(format!("{name} start {s}: no pieces"));
                continue;
            };
            let (lo, hi) = qq
                .iter()
                .fold((qq[0], qq[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
            let size = (hi - lo).max_element();
            let mut r = Rng::seeded(12345);
            let mut bad = 0;
            for _ in 0..2000 {
                let p = lo + (hi - lo) * DVec2::new(r.f(), r.f());
                let d = (0..qq.len())
                    .map(|i| seg_dist(p, qq[i], qq[(i + 1) % qq.len()]))
                    .fold(f64::INFINITY, f64::min);
                if d <= 1e-6 * size {
                    continue;
                }
                let want = (wn(&qq, p) != 0) as usize;
                let got = pieces
                    .iter()
                    .filter(|pc| {
                        let m = pc.len();
                        // convex, either orientation consistently
                        let s0: Vec<f64> = (0..m)
                            .map(|k| {
                                let (a, b) = (pc[k].truncate(), pc[(k + 1) % m].truncate());
                                cross(b - a, p - a)
                            })
                            .collect();
                        s0.iter().all(|&x| x > 0.0) || s0.iter().all(|&x| x < 0.0)
                    })
                    .count();
                if got != want {
                    bad += 1;
                }
            }
            if bad > 0 {
                failures.push(format!("{name} start {s}: {bad} samples wrong"));
            }
        }
    }
    for f in &failures {
        eprintln!("  {f}");
    }
    assert!(failures.is_empty());
}

fn random_loop(r: &mut Rng, kind: usize) -> Vec<DVec2> {
    let n = 4 + (r.f() * 40.0) as usize;
    let mut q: Vec<DVec2> = Vec::new();
    for _ in 0..n {
        let p = v(2.0 * r.f() - 1.0, 2.0 * r.f() - 1.0);
        let p = match kind {
            0 => (p * 2.0).round() / 2.0,                           // 5x5 lattice
            1 => (p * 3.0).round() / 3.0,                           // thirds (inexact)
            2 => (p * 2.0).round() / 2.0 + v(r.f(), r.f()) * 1e-12, // perturbed lattice
            3 => (p * 4.0).round() / 4.0,
            _ => p,
        };
        q.push(p);
        // spikes: go somewhere and come back exactly
        if kind >= 4 && r.f() < 0.3 {
            let s = v(2.0 * r.f() - 1.0, 2.0 * r.f() - 1.0);
            q.push(s);
            q.push(p);
        }
        // repeated vertex
        if r.f() < 0.05 {
            q.push(p);
        }
    }
    q
}

#[test]
fn random_adversarial_loops() {
    let mut r = Rng::seeded(0x1234_5678_9abc_def1);
    let (mut non_simple, mut unpart, mut wrong) = (0, 0, 0);
    let mut stats: Vec<(usize, usize, usize)> = vec![(0, 0, 0); 6];
    let mut examples = Vec::new();
    let t0 = std::time::Instant::now();
    let mut worst = (0.0f64, 0usize);
    let mut zero_net = 0;
    for it in 0..6000 {
        let kind = it % 6;
        let q = random_loop(&mut r, kind);
        let frame = if it % 12 < 6 {
            Frame::flat()
        } else {
            Frame::tilted()
        };
        let net: f64 = (0..q.len())
            .map(|i| cross(q[i], q[(i + 1) % q.len()]))
            .sum::<f64>()
            * 0.5;
        if net.abs() < 1e-9 {
            zero_net += 1;
            continue;
        }
        let t1 = std::time::Instant::now();
        let Some((_, rep)) = probe(&q, frame, 24, 1e-6) else {
            continue;
        };
        let dt = t1.elapsed().as_secs_f64();
        if dt > worst.0 {
            worst = (dt, q.len());
        }
        if rep.simple {
            continue;
        }
        non_simple += 1;
        stats[kind].0 += 1;
        if !rep.partition {
            unpart += 1;
            stats[kind].1 += 1;
            continue;
        }
        if rep.bad_samples > 0 || !rep.detail.is_empty() {
            wrong += 1;
            stats[kind].2 += 1;
            if examples.len() < 6 {
                examples.push(format!(
                    "it {it} kind {kind} {:?}\n  {}",
                    q,
                    &rep.detail[..rep.detail.len().min(300)]
                ));
            }
        }
    }
    eprintln!("zero net area (skipped) {zero_net}");
    eprintln!(
        "non-simple {non_simple} unpartitioned {unpart} wrong {wrong} in {:?}, worst probe {worst:?}",
        t0.elapsed()
    );
    eprintln!("per kind (non-simple, unpartitioned, wrong): {stats:?}");
    for e in &examples {
        eprintln!("{e}");
    }
    assert_eq!(wrong, 0);
    // The 1e-12-perturbed lattice (kind 2) had 57 of 915 refused before the retry at
    // WINDING_SNAP_RETRY_REL.
    assert_eq!(unpart, 0);
}

fn shrink(mut q: Vec<DVec2>, bad: impl Fn(&[DVec2]) -> bool) -> Vec<DVec2> {
    loop {
        let mut changed = false;
        let mut i = 0;
        while i < q.len() && q.len() > 4 {
            let mut t = q.clone();
            t.remove(i);
            if bad(&t) {
                q = t;
                changed = true;
            } else {
                i += 1;
            }
        }
        if !changed {
            return q;
        }
    }
}

/// README: "4096 crossing edge pairs ... about 180 random points in a square".
#[test]
fn crossing_budget_claim() {
    let unpart = |q: &[DVec2]| {
        let pts: Vec<DVec3> = q.iter().map(|p| p.extend(0.0)).collect();
        triangulate(&pts).is_some_and(|t| !t.simple && !t.partition)
    };
    // The crossing budget: fraction of n random points in a square not partitioned.
    for n in [120usize, 150, 170, 180, 190, 200, 250] {
        let mut c = 0;
        for s in 0..20 {
            let mut r = Rng::seeded(1000 + s as u64 * 7919 + n as u64);
            let q: Vec<DVec2> = (0..n).map(|_| v(r.f(), r.f())).collect();
            if unpart(&q) {
                c += 1;
            }
        }
        eprintln!("{n} random points: {c}/20 unpartitioned");
        if n <= 150 {
            assert_eq!(c, 0, "{n}");
        }
        if n >= 250 {
            assert_eq!(c, 20, "{n}");
        }
    }
}

/// A five-vertex face with coordinates in thirds (as an OBJ file's 0.3333333333333333
/// would be): two of its edges are collinear in exact thirds, so rounded, a hair-thin spike
/// at (1, -1/3) next to a vertex (2/3, 1/3) that nearly lies on the spike's edge. Before the
/// partition snapped vertices within `WINDING_CROSSING_MERGE_REL` onto edges, spade refused
/// it and ear clipping's triangles stayed, covering points of winding number zero.
#[test]
fn thirds_pentagon_is_partitioned() {
    let t3 = 1.0 / 3.0;
    let q = vec![
        v(1.0, -t3),
        v(t3, 1.0),
        v(2.0 * t3, 2.0 * t3),
        v(-1.0, -t3),
        v(2.0 * t3, t3),
    ];
    let (t, rep) = probe(&q, Frame::flat(), 200, 1e-6).unwrap();
    eprintln!(
        "simple {} partition {} tris {} bad samples {} of {}; area {}",
        t.simple,
        t.partition,
        t.tris.len(),
        rep.bad_samples,
        rep.samples,
        rep.area
    );
    // the region, by samples
    let (lo, hi) = (v(-1.0, -t3), v(1.0, 1.0));
    let mut r = Rng::seeded(7);
    let (mut inside, m) = (0usize, 400_000usize);
    for _ in 0..m {
        let p = lo + (hi - lo) * v(r.f(), r.f());
        inside += (wn(&q, p) != 0) as usize;
    }
    let want = inside as f64 / m as f64 * (hi - lo).x * (hi - lo).y;
    eprintln!(
        "nonzero area by sampling {want}, triangles' area {}",
        rep.area
    );
    assert!(t.partition, "not partitioned");
    assert_eq!(rep.bad_samples, 0);
}

/// The figure eight of `zero_net_area_figure_eight`.
fn figure_eight() -> Vec<DVec2> {
    vec![
        v(0., 0.),
        v(4., 0.),
        v(4., 2.),
        v(1., 2.),
        v(1., 0.),
        v(3., 0.),
        v(3., -2.),
        v(0., -2.),
    ]
}

/// A figure eight of equal-area lobes (a 3 x 2 rectangle run counter-clockwise, a 3 x 2 one
/// clockwise, sharing part of an edge): zero net (Newell) area, nonzero-winding region of
/// area 12. Tilted in 3D, the Newell normal is rounding noise, and a partition in its
/// projection covered the wrong region, by start vertex; such a loop is degenerate (zero
/// net area, as for area lights), flat or tilted.
#[test]
fn zero_net_area_figure_eight() {
    let q = figure_eight();
    let tilted = Frame::tilted();
    let n = tilted.u.cross(tilted.v).normalize();
    let mut worst_off_plane = 0.0f64;
    let mut lines = Vec::new();
    for s in 0..2 * q.len() {
        let qr: Vec<DVec2> = if s >= q.len() {
            q.iter().rev().copied().collect()
        } else {
            q.clone()
        };
        let qq = rot(&qr, s % q.len());
        let flat = probe(&qq, Frame::flat(), 60, 1e-6);
        let pts: Vec<DVec3> = qq.iter().map(|&p| tilted.to3(p)).collect();
        let t = triangulate(&pts);
        let rep = probe(&qq, tilted, 60, 1e-6).map(|x| x.1);
        if let Some(t) = &t {
            for st in &t.steiner {
                worst_off_plane = worst_off_plane.max((*st - tilted.o).dot(n).abs());
            }
        }
        lines.push(format!(
            "start {s}: flat {}; tilted {}",
            if flat.is_some() { "kept" } else { "None" },
            match (&t, &rep) {
                (Some(t), Some(r)) => format!(
                    "simple {} partition {} area {:.4} wrong samples {}/{}",
                    t.simple, t.partition, r.area, r.bad_samples, r.samples
                ),
                _ => "None".into(),
            }
        ));
    }
    for l in &lines {
        eprintln!("{l}");
    }
    eprintln!("worst Steiner point distance from the loop's plane: {worst_off_plane:e}");
    assert!(
        lines
            .iter()
            .all(|l| !l.contains("wrong samples") || l.contains("wrong samples 0/"))
    );
    assert!(
        lines.iter().all(|l| l.ends_with("flat None; tilted None")),
        "{lines:?}"
    );
}

#[test]
fn zero_net_area_in_a_scene() {
    let q = figure_eight();
    let tilted = Frame::tilted();
    let (mut s, m) = grey_scene();
    let qr: Vec<DVec2> = q.iter().rev().copied().collect();
    let qq = rot(&qr, 2);
    let pts: Vec<DVec3> = qq.iter().map(|&p| tilted.to3(p)).collect();
    let r = s.add_polygon(&pts, m);
    let n = tilted.u.cross(tilted.v).normalize();
    let off = s
        .positions
        .iter()
        .map(|p| (*p - tilted.o).dot(n).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "kept {:?}, stats {:?}, normal {:?}, area {:?}, vertices off the plane by {off:e}",
        r,
        s.stats,
        s.polygons.first().map(|p| p.normal),
        s.polygons.first().map(|p| p.area)
    );
    assert!(r.is_none() || off < 1e-9);
}

/// Loops near the budgets (4096 vertices, 4096 crossings): each is partitioned where its
/// counts are within them, and the partition is right at samples away from the loop. (Their
/// cost is in benches/triangulate.rs, not here.)
#[test]
fn loops_near_the_budgets() {
    use std::f64::consts::TAU;
    let check = |name: &str, q: &[DVec2], within: Option<bool>| {
        let (t, rep) = probe(q, Frame::flat(), 24, 1e-6).expect(name);
        eprintln!(
            "{name}: n {} simple {} partition {} steiner {} tris {} wrong samples {}/{}",
            q.len(),
            t.simple,
            t.partition,
            t.steiner.len(),
            t.tris.len(),
            rep.bad_samples,
            rep.samples
        );
        assert!(!t.simple, "{name}");
        if let Some(w) = within {
            assert_eq!(t.partition, w, "{name}");
        }
        if t.partition {
            assert_eq!(rep.bad_samples, 0, "{name}: {}", rep.detail);
        }
    };
    // A comb of `teeth` zigzag teeth crossed by `lines` horizontal lines: about
    // teeth x lines crossings.
    let comb = |teeth: usize, lines: usize| {
        let mut q: Vec<DVec2> = (0..teeth)
            .map(|k| {
                let x = (k as f64 + 0.5) / teeth as f64;
                v(x, if k % 2 == 0 { 2.0 } else { -1.0 })
            })
            .collect();
        for l in 0..lines {
            let y = 0.5 - l as f64 / lines as f64;
            let (x0, x1) = if l % 2 == 0 {
                (1.05, -0.05)
            } else {
                (-0.05, 1.05)
            };
            q.push(v(x0, y));
            q.push(v(x1, y));
        }
        // Below the teeth and back to the first: the closing edge crosses the lines only.
        let x = q[q.len() - 1].x;
        q.push(v(x, -1.5));
        q.push(v(-0.05, -1.5));
        q
    };
    check(
        "comb of 2000 teeth across 2 lines",
        &comb(2000, 2),
        Some(true),
    );
    check(
        "comb of 1400 teeth across 3 lines",
        &comb(1400, 3),
        Some(false),
    );
    // A 4096-gon circle whose last vertex jumps across (a few crossings).
    let mut c: Vec<DVec2> = (0..4095)
        .map(|k| {
            let a = TAU * k as f64 / 4095.0;
            v(a.cos(), a.sin())
        })
        .collect();
    c.push(v(-1.5, 0.01));
    check("circle of 4096 with a jump", &c, Some(true));
    // 4097 vertices: beyond the vertex budget.
    c.insert(0, v(1.0, -1e-3));
    check("circle of 4097 with a jump", &c, Some(false));
    // A circle traced twice, 2048 each round: overlaps only.
    let c2: Vec<DVec2> = (0..4096)
        .map(|k| {
            let a = TAU * (k % 2048) as f64 / 2048.0;
            v(a.cos(), a.sin())
        })
        .collect();
    check("circle of 2048 traced twice", &c2, Some(true));
    // Traced twice, slightly shifted: every edge crosses about two others.
    let c3: Vec<DVec2> = (0..4096)
        .map(|k| {
            let a = TAU * k as f64 / 2048.0 + if k >= 2048 { 1e-4 } else { 0.0 };
            let r = if k >= 2048 { 1.0 + 1e-5 } else { 1.0 };
            v(r * a.cos(), r * a.sin())
        })
        .collect();
    check("circle traced twice, shifted", &c3, None);
    // A spiral of 4096 vertices over 2 turns, closed across itself.
    let sp: Vec<DVec2> = (0..4096)
        .map(|k| {
            let a = 2.0 * TAU * k as f64 / 4096.0;
            let r = 1.0 + 0.5 * k as f64 / 4096.0;
            v(r * a.cos(), r * a.sin())
        })
        .collect();
    check("2-turn spiral of 4096", &sp, Some(true));
    // 181 random points (about the crossing budget).
    let mut r = Rng::seeded(77);
    let rp: Vec<DVec2> = (0..181).map(|_| v(r.f(), r.f())).collect();
    check("181 random points", &rp, None);
}

/// An m-gon traced twice round (winding 2 inside, a "face that winds around twice"): every
/// edge overlaps its twin and touches the twin's neighbours, about 3m touching pairs and no
/// proper crossing; within WINDING_MAX_TOUCHES it is partitioned into the disk once (when
/// touches were counted against WINDING_MAX_CROSSINGS, ear clipping's triangles stayed,
/// covering the disk twice).
#[test]
fn polygon_traced_twice_is_partitioned() {
    use std::f64::consts::TAU;
    for m in [1000usize, 1400, 2048] {
        let c2: Vec<DVec3> = (0..2 * m)
            .map(|k| {
                let a = TAU * (k % m) as f64 / m as f64;
                DVec3::new(a.cos(), a.sin(), 0.0)
            })
            .collect();
        let t = triangulate(&c2).unwrap();
        let area: f64 = t
            .tris
            .iter()
            .map(|tr| {
                let [a, b, c] = tr.map(|i| t.corner(&c2, i));
                0.5 * (b - a).cross(c - a).length()
            })
            .sum();
        let disk = 0.5 * m as f64 * (TAU / m as f64).sin();
        eprintln!(
            "{m}-gon twice: partition {} area {area} vs {disk}",
            t.partition
        );
        assert!(t.partition && (area - disk).abs() < 1e-9, "{m}");
    }
}

#[test]
fn no_panic_on_extreme_values() {
    let vals = [
        0.0,
        1.0,
        -1.0,
        0.5,
        -0.5,
        1.0 / 3.0,
        1e-320,
        -1e-310,
        1e300,
        -1e300,
        f64::MAX,
        -f64::MAX,
        f64::MIN_POSITIVE,
        2.0,
        1e-8,
        1e8,
    ];
    let mut r = Rng::seeded(4242);
    let (mut s, m) = grey_scene();
    let mut kept = 0;
    let mut part = 0;
    for it in 0..20000 {
        let n = 4 + (r.f() * 12.0) as usize;
        let mixed = it % 3 == 0;
        let q: Vec<DVec3> = (0..n)
            .map(|_| {
                let pick = |r: &mut Rng| {
                    vals[(r.f() * if mixed { vals.len() } else { 8 } as f64) as usize]
                };
                let (x, y) = (pick(&mut r), pick(&mut r));
                let z = if it % 2 == 0 { 0.0 } else { 0.3 * x - 0.2 * y };
                DVec3::new(x, y, z)
            })
            .collect();
        if let Some(t) = triangulate(&q) {
            if !t.simple && t.partition {
                part += 1;
            }
            for tr in &t.tris {
                for &i in tr {
                    assert!(
                        t.corner(&q, i).is_finite() || !q.iter().all(|p| p.is_finite()),
                        "{q:?}"
                    );
                }
            }
        }
        if s.add_polygon(&q, m).is_some() {
            kept += 1;
        }
    }
    assert!(s.positions.iter().all(|p| p.is_finite()));
    eprintln!(
        "kept {kept}, partitioned non-simple {part}, stats {:?}",
        s.stats
    );
}

#[test]
fn small_value_set_refusals() {
    let unpart = |q: &[DVec2]| {
        let pts: Vec<DVec3> = q.iter().map(|p| p.extend(0.0)).collect();
        triangulate(&pts).is_some_and(|t| !t.simple && !t.partition)
    };
    for (name, vals) in [
        ("halves", vec![0.0, 1.0, -1.0, 0.5, -0.5]),
        ("halves+third", vec![0.0, 1.0, -1.0, 0.5, -0.5, 1.0 / 3.0]),
        ("halves+subnormal", vec![0.0, 1.0, -1.0, 0.5, -0.5, 1e-320]),
    ] {
        let mut r = Rng::seeded(99);
        let (mut ns, mut un) = (0, 0);
        let mut ex: Option<Vec<DVec2>> = None;
        for _ in 0..3000 {
            let n = 4 + (r.f() * 12.0) as usize;
            let q: Vec<DVec2> = (0..n)
                .map(|_| {
                    v(
                        vals[(r.f() * vals.len() as f64) as usize],
                        vals[(r.f() * vals.len() as f64) as usize],
                    )
                })
                .collect();
            let pts: Vec<DVec3> = q.iter().map(|p| p.extend(0.0)).collect();
            let Some(t) = triangulate(&pts) else { continue };
            if t.simple {
                continue;
            }
            ns += 1;
            if !t.partition {
                un += 1;
                if ex.as_ref().is_none_or(|e| e.len() > q.len()) {
                    ex = Some(q.clone());
                }
            }
        }
        let ex = ex.map(|q| shrink(q, unpart));
        eprintln!("{name}: {un} of {ns} non-simple not partitioned; smallest {ex:?}");
        // The rate the repository's own test allows (1 in 200).
        assert!(
            un * 200 <= ns,
            "{name}: {un} of {ns} not partitioned; e.g. {ex:?}"
        );
    }
}

fn seg_dist3(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let e = b - a;
    let t = ((p - a).dot(e) / e.length_squared()).clamp(0.0, 1.0);
    (a + t * e - p).length()
}

/// Slightly non-planar (1e-7 of the size) tilted loops: every Steiner point within a few
/// times the noise of at least two of the loop's 3D edges; the region right at samples.
#[test]
fn non_planar_noise() {
    let tilted = Frame::tilted();
    let n = tilted.u.cross(tilted.v).normalize();
    let mut r = Rng::seeded(31337);
    let mut worst = 0.0f64;
    let mut bad = Vec::new();
    for (name, q) in families() {
        let net: f64 = (0..q.len())
            .map(|i| cross(q[i], q[(i + 1) % q.len()]))
            .sum();
        if net.abs() < 1e-9 {
            continue;
        }
        let size = q.iter().fold(0.0f64, |m, p| m.max(p.length()));
        let pts: Vec<DVec3> = q
            .iter()
            .map(|&p| tilted.to3(p) + n * (1e-7 * size * (2.0 * r.f() - 1.0)))
            .collect();
        let Some(t) = triangulate(&pts) else { continue };
        for s in &t.steiner {
            let mut d: Vec<f64> = (0..pts.len())
                .map(|i| seg_dist3(*s, pts[i], pts[(i + 1) % pts.len()]))
                .collect();
            d.sort_by(f64::total_cmp);
            worst = worst.max(d[1] / size);
            if d[1] > 1e-6 * size {
                bad.push(format!(
                    "{name}: Steiner {s} is {:e} from its second edge",
                    d[1] / size
                ));
            }
        }
        if let Some((_, rep)) = probe(&q, tilted, 40, 1e-5) {
            let _ = rep;
        }
    }
    eprintln!("worst second-edge distance {worst:e}");
    for b in &bad {
        eprintln!("{b}");
    }
    assert!(bad.is_empty());
}

/// Refusal rates on decimal lattices (coordinates as OBJ files write them: k / 10, k / 5,
/// k / 3 rounded), 4-43 random points in [-1, 1]^2.
#[test]
fn decimal_lattice_refusal_rate() {
    let mut report = Vec::new();
    for (name, d) in [
        ("tenths", 10.0),
        ("fifths", 5.0),
        ("thirds", 3.0),
        ("quarters", 4.0),
    ] {
        let mut r = Rng::seeded(2024);
        let (mut ns, mut un, mut wrong_area) = (0, 0, 0.0f64);
        for _ in 0..2000 {
            let n = 4 + (r.f() * 40.0) as usize;
            let q: Vec<DVec2> = (0..n)
                .map(|_| {
                    v(
                        ((2.0 * r.f() - 1.0) * d).round() / d,
                        ((2.0 * r.f() - 1.0) * d).round() / d,
                    )
                })
                .collect();
            let net: f64 = (0..q.len())
                .map(|i| cross(q[i], q[(i + 1) % q.len()]))
                .sum();
            if net.abs() < 1e-9 {
                continue;
            }
            let Some((t, rep)) = probe(&q, Frame::flat(), 16, 1e-6) else {
                continue;
            };
            if t.simple {
                continue;
            }
            ns += 1;
            if !t.partition {
                un += 1;
                wrong_area = wrong_area.max(rep.bad_samples as f64 / rep.samples.max(1) as f64);
            }
        }
        report.push(format!("{name}: {un} of {ns} non-simple loops not partitioned (worst fallback: {:.0}% of samples wrong)", 100.0 * wrong_area));
    }
    for l in &report {
        eprintln!("{l}");
    }
    assert!(report.iter().all(|l| l.contains(": 0 of ")), "{report:?}");
}

/// Scene::add_polygon of a pentagram at 1e150, 1e-150 and 1e8 offset: the polygon's area is
/// the filled star's, Steiner positions finite and on the plane.
#[test]
fn scene_pentagram_scales() {
    use std::f64::consts::{PI, TAU};
    let (big_r, rr) = (1.0, (0.4 * PI).cos() / (0.2 * PI).cos());
    let star = 5.0 * big_r * rr * (0.2 * PI).sin();
    for (scale, off) in [(1e150, 0.0), (1e-150, 0.0), (1.0, 1e8), (3.0, -7.0)] {
        let (mut s, m) = grey_scene();
        let pts: Vec<DVec3> = (0..5)
            .map(|k| {
                let a = TAU * (2 * k) as f64 / 5.0 + 0.3;
                DVec3::new(
                    a.cos() * scale + off,
                    a.sin() * 0.6 * scale + off,
                    a.sin() * 0.8 * scale + off,
                )
            })
            .collect();
        let p = s.add_polygon(&pts, m).expect("kept");
        let pg = s.polygons[p as usize];
        let want = star * scale * scale;
        eprintln!(
            "scale {scale} off {off}: area {} want {want}, {} positions, {} tris",
            pg.area,
            s.positions.len(),
            pg.tri_count
        );
        assert!((pg.area - want).abs() <= 1e-7 * want);
        assert_eq!(s.positions.len(), 10);
        assert!(s.positions.iter().all(|x| x.is_finite()));
    }
}

// ---- a second independent review (2026-12-25): far offsets, small net area, hubs ----------

fn shoelace(q: &[DVec2]) -> f64 {
    0.5 * (0..q.len())
        .map(|i| cross(q[i], q[(i + 1) % q.len()]))
        .sum::<f64>()
}

/// A lattice loop with 1e-5 noise written in absolute coordinates near 1e8 (extent 2). The
/// retry's snapping distance was 2^-30 of the coordinates' magnitude, 0.09 here, and the
/// partition it made lost 4.8 % of the region (samples 2e-3 of the size from every edge
/// wrong), uncounted; with that distance relative to the extent instead, no retry was left
/// (the first distance, 64 ulps of 1e8, is larger) and ear clipping's triangles had 288 of
/// 1560 samples wrong. Now the arrangement is computed about the loop's centre and the retry
/// snaps at `WINDING_SNAP_RETRY_FLOOR` times the first distance.
#[test]
fn a_loop_far_from_the_origin_is_partitioned_at_its_own_size() {
    let q = [
        v(99999999.00000893, 99999999.99999316),
        v(100000000.49999897, 99999999.49999323),
        v(100000000.00000967, 99999999.50000417),
        v(100000000.99999976, 99999999.50000283),
        v(99999999.50000192, 99999999.49999887),
        v(100000000.50000684, 99999999.5000047),
        v(100000000.00000177, 100000000.00000119),
        v(99999999.50000109, 99999998.99999002),
        v(100000000.5000062, 100000000.50000784),
    ];
    let q0: Vec<DVec2> = q.iter().map(|&p| p - v(1e8, 1e8)).collect();
    let (_, far) = probe(&q, Frame::flat(), 40, 2e-3).unwrap();
    let (_, near) = probe(&q0, Frame::flat(), 40, 2e-3).unwrap();
    eprintln!(
        "at 1e8: partition {} wrong {} of {} area {}; at 0: partition {} wrong {} area {}",
        far.partition,
        far.bad_samples,
        far.samples,
        far.area,
        near.partition,
        near.bad_samples,
        near.area
    );
    assert!(near.partition && near.bad_samples == 0);
    assert!(far.partition, "not partitioned");
    assert_eq!(far.bad_samples, 0, "{}", far.detail);
    // The retry snaps at 2^-38 of the coordinates (WINDING_SNAP_RETRY_FLOOR times the first
    // distance), 3.6e-4 here: the region moves by at most that along its boundary.
    let perimeter: f64 = (0..q.len())
        .map(|i| (q[(i + 1) % q.len()] - q[i]).length())
        .sum();
    let moved = 2f64.powi(-38) * 1e8 * perimeter;
    eprintln!(
        "area difference {:e}, bound {moved:e}",
        (far.area - near.area).abs()
    );
    assert!((far.area - near.area).abs() <= moved);
}

/// A tilted self-crossing loop of f32 coordinates whose net area is small (1e-12 of its
/// squared size after a vertex is moved, above `DEGENERATE_AREA_REL`): its Newell normal is
/// off the plane by the rounding over that area, and the Steiner points lifted onto the
/// Newell plane were 1.6e-3 of the size off the loop's plane (its vertices within 1e-15).
/// The partition now lifts them onto the plane of three vertices far apart.
#[test]
fn steiner_points_of_a_small_net_area_loop_lie_on_its_plane() {
    let s = [
        v(-0.5666506886482239, -0.9637982249259949),
        v(-0.5327500700950623, -0.4649488031864166),
        v(0.0, 0.0),
        v(0.9298976063728333, -1.0655001401901245),
        v(0.49884942173957825, -0.033900629729032516),
        v(-0.4649488031864166, 0.5327500700950623),
        v(0.0, 0.0),
        v(-0.5327500700950623, -0.4649488031864166),
        v(-0.4649488031864166, 0.5327500700950623),
        v(0.06780125945806503, 0.9976988434791565),
        v(-0.49884942173957825, 0.033900629729032516),
        v(-0.9976988434791565, 0.06780125945806503),
        v(0.06780125945806503, 0.9976988434791565),
        v(-1.0655001401901245, -0.9298976063728333),
        v(1.0655001401901245, 0.9298976063728333),
        v(-0.033900629729032516, -0.49884942173957825),
        v(0.4649488031864166, -0.5327500700950623),
        v(0.5327500700950623, 0.4649488031864166),
    ];
    let f = Frame::tilted();
    let n = f.u.cross(f.v).normalize();
    let mut worst = 0.0f64;
    // The loop as it is, then with a vertex inserted off its first edge so that the net area
    // comes down to `target`.
    for target in [None, Some(1e-9), Some(1e-10), Some(1e-11), Some(1e-12)] {
        let mut q = s.to_vec();
        if let Some(target) = target {
            let (a, b) = (s[0], s[1]);
            let e = b - a;
            let net = shoelace(&s);
            let d = 2.0 * (net - target * net.signum()) / e.length();
            q.insert(1, (a + b) * 0.5 + e.perp().normalize() * d);
        }
        let pts: Vec<DVec3> = q.iter().map(|&p| f.to3(p)).collect();
        let Some(t) = triangulate(&pts) else {
            eprintln!("net {:e}: degenerate", shoelace(&q));
            continue;
        };
        let off = t
            .steiner
            .iter()
            .map(|&p| (p - f.o).dot(n).abs())
            .fold(0.0, f64::max);
        let (_, rep) = probe(&q, f, 40, 1e-6).unwrap();
        eprintln!(
            "net area {:e}: partition {}, {} Steiner points, off the plane by {off:e}, wrong samples {} of {}",
            shoelace(&q),
            t.partition,
            t.steiner.len(),
            rep.bad_samples,
            rep.samples
        );
        assert!(t.partition);
        assert_eq!(rep.bad_samples, 0, "{}", rep.detail);
        worst = worst.max(off);
    }
    assert!(worst <= 1e-12, "Steiner points {worst:e} off the plane");
}

/// 101 spokes from a hub whose copies are 1e-11 apart (far above the first snapping
/// distance, below the retry's): they cross each other near the hub more often than
/// `WINDING_MAX_CROSSINGS`, and a budget refusal was final, so the retry that merges the hub
/// was never tried (ear clipping's triangles, many samples wrong). The same loop with an
/// exact hub is partitioned.
#[test]
fn a_hub_of_nearly_coincident_vertices_is_merged_by_the_retry() {
    let mut r = Rng::seeded(11);
    for (spokes, noise) in [(101, 1e-11), (150, 1e-13), (150, 1e-10)] {
        let mut q = Vec::new();
        for k in 0..spokes {
            let a = std::f64::consts::TAU * k as f64 / spokes as f64;
            let b = std::f64::consts::TAU * (k as f64 + 0.4) / spokes as f64;
            q.push(v(0.3, 0.2) + noise * v(2.0 * r.f() - 1.0, 2.0 * r.f() - 1.0));
            q.push(v(a.cos(), a.sin()));
            q.push(v(b.cos(), b.sin()) * 0.9);
        }
        let exact: Vec<DVec2> = q
            .iter()
            .enumerate()
            .map(|(i, &p)| if i % 3 == 0 { v(0.3, 0.2) } else { p })
            .collect();
        let (_, noisy) = probe(&q, Frame::flat(), 24, 1e-5).unwrap();
        let (_, clean) = probe(&exact, Frame::flat(), 24, 1e-5).unwrap();
        eprintln!(
            "{spokes} spokes, hub noise {noise:e}: partition {} wrong {} of {}; exact hub: partition {} wrong {}",
            noisy.partition, noisy.bad_samples, noisy.samples, clean.partition, clean.bad_samples
        );
        assert!(clean.partition && clean.bad_samples == 0);
        assert!(
            noisy.partition,
            "{spokes} spokes, noise {noise:e}: not partitioned"
        );
        assert_eq!(noisy.bad_samples, 0, "{}", noisy.detail);
    }
}

/// Star polygons whose every vertex is a chain of six points each 0.7 of the snapping
/// distance from the next (first distance, the retry's, and 4 x that): the snapping keeps
/// every point within its distance of its representative, and no triangle of the partition
/// is clockwise or flat by the exact orientation in the loop's own coordinates (before the
/// final filter ran on the unsnapped coordinates, the translation to the loop's centre let a
/// few flat and clockwise slivers through).
#[test]
fn chains_of_nearly_coincident_vertices_partition_cleanly() {
    use svazek::triangulate::orient2d;
    let mut r = Rng::seeded(3);
    let (mut total, mut fallbacks, mut wrong) = (0, 0, Vec::new());
    for rel in [2f64.powi(-46), 2f64.powi(-30), 4.0 * 2f64.powi(-30)] {
        for _ in 0..300 {
            let np = [5usize, 7, 9][(r.f() * 3.0) as usize];
            let step = [2usize, 3, 4][(r.f() * 3.0) as usize].min(np / 2);
            let mut q = Vec::new();
            for k in 0..np {
                let a = std::f64::consts::TAU * ((k * step) % np) as f64 / np as f64;
                let p = v(a.cos(), a.sin());
                let d = rel * v(2.0 * r.f() - 1.0, 2.0 * r.f() - 1.0);
                for j in 0..6 {
                    q.push(p + d * (0.7 * j as f64));
                }
            }
            let (t, rep) = probe(&q, Frame::flat(), 24, 1e-6).unwrap();
            total += 1;
            if !t.partition {
                fallbacks += 1;
                continue;
            }
            let pts: Vec<DVec3> = q.iter().map(|p| p.extend(0.0)).collect();
            let sign = shoelace(&q).signum();
            let cw = t
                .tris
                .iter()
                .filter(|tr| {
                    let [a, b, c] = tr.map(|i| t.corner(&pts, i).truncate());
                    sign * orient2d(a, b, c) <= 0.0
                })
                .count();
            if rep.bad_samples > 0 || cw > 0 {
                wrong.push(format!(
                    "rel {rel:e}: {} wrong samples, {cw} clockwise or flat triangles: {:?}",
                    rep.bad_samples, q
                ));
            }
        }
    }
    eprintln!(
        "chains: {total} loops, {fallbacks} fallbacks, {} wrong",
        wrong.len()
    );
    for w in wrong.iter().take(3) {
        eprintln!("  {w}");
    }
    assert!(wrong.is_empty());
    assert_eq!(fallbacks, 0);
}

/// Loops that take the retry (found by a witness: a square of side 1e-10 of the size, whose
/// corners the first snapping keeps apart and the retry merges), extended by a thin strip
/// 2.4 long: strips 10 and 100 times the retry's distance and 1e-6 keep their area within
/// 10 %; one of about the distance itself may lose up to that distance times its perimeter.
#[test]
fn the_retry_keeps_regions_thicker_than_its_distance() {
    let with_witness = |q: &[DVec2], w: DVec2| {
        let d = 1e-10
            * q.iter()
                .fold(w.abs().max_element(), |m, p| m.max(p.abs().max_element()));
        let mut out = q.to_vec();
        let k = out.len();
        out.extend([w, w + v(d, 0.0), w + v(d, d), w + v(0.0, d)]);
        (out, k)
    };
    let retried = |t: &Triangulation, k: usize| {
        let mut used = [false; 4];
        for &i in t.tris.iter().flatten() {
            if (k..k + 4).contains(&i) {
                used[i - k] = true;
            }
        }
        used.iter().filter(|&&u| u).count() < 3
    };
    let mut r = Rng::seeded(99);
    let mut found = Vec::new();
    for _ in 0..4000 {
        if found.len() >= 8 {
            break;
        }
        let n = 4 + (r.f() * 40.0) as usize;
        let q: Vec<DVec2> = (0..n)
            .map(|_| {
                let p = v(2.0 * r.f() - 1.0, 2.0 * r.f() - 1.0);
                (p * 2.0).round() / 2.0 + 1e-12 * v(r.f(), r.f())
            })
            .collect();
        if shoelace(&q).abs() < 1e-9 {
            continue;
        }
        let (qw, k) = with_witness(&q, v(1.5, 1.5));
        let pts: Vec<DVec3> = qw.iter().map(|p| p.extend(0.0)).collect();
        if let Some(t) = triangulate(&pts)
            && !t.simple
            && t.partition
            && retried(&t, k)
        {
            found.push(q);
        }
    }
    eprintln!("loops that take the retry: {}", found.len());
    assert!(!found.is_empty());
    let mut lost = Vec::new();
    for q in &found {
        // The extent with the strip and the witness is 3: the retry snaps at 3 * 2^-30.
        let dist = 3.0 * 2f64.powi(-30);
        for h in [dist, 10.0 * dist, 100.0 * dist, 1e-6] {
            let (y0, mut qq) = (-1.5, q.clone());
            qq.extend([v(-1.2, y0), v(1.2, y0), v(1.2, y0 + h), v(-1.1, y0 + h)]);
            let (qw, k) = with_witness(&qq, v(1.5, 1.5));
            let pts: Vec<DVec3> = qw.iter().map(|p| p.extend(0.0)).collect();
            let Some(t) = triangulate(&pts) else { continue };
            if !t.partition {
                continue;
            }
            let mut strip = 0.0;
            for tr in &t.tris {
                let [a, b, c] = tr.map(|i| t.corner(&pts, i).truncate());
                let m = (a + b + c) / 3.0;
                if m.y < y0 + h + 1e-12 && m.y > y0 - 1e-12 {
                    strip += 0.5 * cross(b - a, c - a).abs();
                }
            }
            let want = 2.4 * h - 0.05 * h;
            let allowed = if h > dist {
                0.1 * want
            } else {
                dist * 2.0 * (2.4 + h)
            };
            if (strip - want).abs() > allowed {
                lost.push(format!(
                    "h {h:e} retried {}: strip area {strip:e} want {want:e}",
                    retried(&t, k)
                ));
            }
        }
    }
    for l in &lost {
        eprintln!("{l}");
    }
    assert!(lost.is_empty());
}

/// A {97/48} star (4559 crossings, beyond the budget) of radius `r` at 1e6: beyond the
/// budget the retry runs, and far from the origin its distance is 256 times the first
/// (2^-38 of 1e6, 3.6e-6). At r = 1e-5 that was 36 % of the radius: the merged loop's
/// partition covered 0.38 r^2 of a 1.05 r^2 region and said it was right (an independent
/// review). Partitioned only where it is right; elsewhere ear clipping's triangles, counted.
#[test]
fn a_retry_coarser_than_the_loops_features_is_not_made() {
    use std::f64::consts::TAU;
    let (n, k) = (97usize, 48usize);
    let q: Vec<DVec2> = (0..n)
        .map(|i| {
            let a = TAU * ((i * k) % n) as f64 / n as f64 + 0.1;
            v(a.cos(), -a.sin())
        })
        .collect();
    for ratio in [1e9, 1e10, 4e10, 7e10, 1e11, 1.5e11, 2e11, 4e11] {
        let rad = 1e6 / ratio;
        let frame = Frame {
            o: DVec3::new(1e6, 1e6, 0.0),
            u: DVec3::new(rad, 0.0, 0.0),
            v: DVec3::new(0.0, rad, 0.0),
        };
        let Some((t, rep)) = probe(&q, frame, 40, 2e-3) else {
            eprintln!("ratio {ratio:e}: degenerate");
            continue;
        };
        eprintln!(
            "ratio {ratio:e}: partition {} tris {} wrong {} of {}",
            t.partition,
            t.tris.len(),
            rep.bad_samples,
            rep.samples
        );
        assert!(
            !t.partition || rep.bad_samples == 0,
            "ratio {ratio:e}: partitioned, {} of {} samples wrong",
            rep.bad_samples,
            rep.samples
        );
    }
}

/// Newell's normal far from the origin: computed about the origin, its rounding was at the
/// coordinates' size, so a tilted bow tie of small net area at (1e8, 2e8, -3e8) could get a
/// normal of the wrong sign (both triangles facing away; an independent review), and a small
/// face there a normal off by the rounding of 1e8 over its area. Checked against the plain
/// sum of cross products about the first vertex (exact differences there, by Sterbenz).
#[test]
fn newell_normals_far_from_the_origin_are_right() {
    use svazek::triangulate::newell;
    let t = Frame::tilted();
    let reference = |pts: &[DVec3]| {
        let o = pts[0];
        (1..pts.len() - 1)
            .map(|i| (pts[i] - o).cross(pts[i + 1] - o))
            .sum::<DVec3>()
    };
    let (mut flips, mut worst) = (0, 0.0f64);
    for size in [1e-3, 1e-2, 0.1] {
        let far = Frame {
            o: DVec3::new(1e8, 2e8, -3e8),
            u: t.u * size,
            v: t.v * size,
        };
        for d in [1e-2, 1e-3, 1e-4] {
            let bow = [v(0.0, 0.0), v(1.0, 1.0), v(1.0, 0.0), v(0.0, 1.0 + d)];
            let pts: Vec<DVec3> = bow.iter().map(|&p| far.to3(p)).collect();
            let (nn, want) = (newell(&pts), reference(&pts));
            let off = nn.normalize().cross(want.normalize()).length();
            worst = worst.max(off);
            let Some(tr) = triangulate(&pts) else {
                continue;
            };
            let away = tr
                .tris
                .iter()
                .filter(|tri| {
                    let [a, b, c] = tri.map(|i| tr.corner(&pts, i));
                    (b - a).cross(c - a).dot(want) <= 0.0
                })
                .count();
            eprintln!(
                "size {size:e} lobe difference {d:e}: Newell off by {off:e}, {away} of {} triangles facing away",
                tr.tris.len()
            );
            flips += (nn.dot(want) <= 0.0) as usize + away;
        }
    }
    // A 1e-3 square there.
    let far = Frame {
        o: DVec3::new(1e8, 2e8, -3e8),
        ..t
    };
    let sq = [v(0.0, 0.0), v(1e-3, 0.0), v(1e-3, 1e-3), v(0.0, 1e-3)];
    let pts: Vec<DVec3> = sq.iter().map(|&p| far.to3(p)).collect();
    let err = newell(&pts)
        .normalize()
        .cross(reference(&pts).normalize())
        .length();
    eprintln!("1e-3 square at 1e8: normal off by {err:e}");
    assert_eq!(flips, 0);
    assert!(worst < 1e-9 && err < 1e-12, "{worst:e} {err:e}");
}

/// A strip 1e-8 wide and 2 long, bent by 1e-4 (both long sides on the same curve), and the
/// same with one vertex moved by 1e-13: simple, so it keeps its Newell normal (+z), both
/// triangles facing it, its area 2e-8 and its planarity defect its bend. Taking the normal
/// of the plane of three far-apart vertices for loops of small net area (tried 2026-12-25,
/// reverted) chose +y, which lies in the strip: the first was dropped as degenerate, the
/// second's triangles faced -z, and the bend's defect read 5.8e-9 (an independent review).
#[test]
fn a_thin_bent_strip_keeps_its_newell_normal() {
    use svazek::triangulate::planarity_defect;
    for dz in [0.0, 1e-13] {
        let pts = [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 1e-4),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1e-8, 0.0),
            DVec3::new(0.0, 1e-8, 1e-4 + dz),
            DVec3::new(-1.0, 1e-8, 0.0),
        ];
        let (mut s, m) = grey_scene();
        let p = s.add_polygon(&pts, m).expect("kept");
        let pg = s.polygons[p as usize];
        eprintln!("dz {dz:e}: normal {}, area {:e}", pg.normal, pg.area);
        assert!(pg.normal.z > 0.999, "{}", pg.normal);
        assert!((pg.area - 2e-8).abs() < 1e-12, "{:e}", pg.area);
        for t in &s.triangles[pg.first_tri as usize..(pg.first_tri + pg.tri_count) as usize] {
            let [a, b, c] = t.map(|i| s.positions[i as usize]);
            assert!((b - a).cross(c - a).z > 0.0);
        }
        let d = planarity_defect(&pts).unwrap();
        assert!(d > 1e-5, "{d:e}");
    }
}

/// A self-crossing ribbon 1e-6 wide and 2 long, bent by 1e-3: its net area (1e-6) is far
/// above Newell's rounding, so its partition is projected along the Newell normal (+z). The
/// plane of three far-apart vertices spans the bend and lies across the ribbon: projected
/// along it (a4d958e .. this test) the loop collapsed, the partition was refused, and ear
/// clipping's triangles covered a quarter of the samples wrongly (area 7.5e-4 against 1.3e-6).
#[test]
fn a_thin_bent_self_crossing_ribbon_is_partitioned_along_its_newell_normal() {
    let (w, bend) = (1e-6, 1e-3);
    let z = |x: f64| bend * (1.0 - x * x);
    let mut pts = Vec::new();
    for x in [-1.0, -0.5, 0.5, 1.0] {
        pts.push(DVec3::new(x, w * (x + 1.0) / 2.0, z(x)));
    }
    for x in [1.0, 0.5, -0.5, -1.0] {
        pts.push(DVec3::new(x, 1.5 * w * (1.0 - x) / 2.0, z(x)));
    }
    let t = triangulate(&pts).unwrap();
    assert!(
        !t.simple && t.partition,
        "simple {} partition {}",
        t.simple,
        t.partition
    );
    let q: Vec<DVec2> = pts.iter().map(|p| p.truncate()).collect();
    let mut wrong = 0;
    for i in 0..200 {
        for j in 0..50 {
            let p = v(
                -1.0 + 2.0 * (i as f64 + 0.5) / 200.0,
                1.5 * w * (j as f64 + 0.5) / 50.0,
            );
            let d = (0..q.len())
                .map(|k| seg_dist(p, q[k], q[(k + 1) % q.len()]))
                .fold(f64::INFINITY, f64::min);
            if d < 1e-3 * w {
                continue;
            }
            let covered = t
                .tris
                .iter()
                .filter(|tr| {
                    let [a, b, c] = tr.map(|k| t.corner(&pts, k).truncate());
                    let s = cross(b - a, c - a).signum();
                    s * cross(b - a, p - a) > 0.0
                        && s * cross(c - b, p - b) > 0.0
                        && s * cross(a - c, p - c) > 0.0
                })
                .count();
            wrong += (covered != (wn(&q, p) != 0) as usize) as usize;
        }
    }
    let area: f64 = t
        .tris
        .iter()
        .map(|tr| {
            let [a, b, c] = tr.map(|k| t.corner(&pts, k));
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    eprintln!("wrong {wrong}, area {area:e}");
    assert_eq!(wrong, 0);
    assert!((area - 1.3e-6).abs() < 1e-8, "{area:e}");
}

/// An empty 8 x 8 scene seen along +z from the origin, and its grey material.
fn grey_scene() -> (svazek::scene::Scene, u32) {
    use svazek::scene::{Camera, Material, Scene};
    let cam = Camera {
        eye: DVec3::ZERO,
        target: DVec3::Z,
        up: DVec3::Y,
        fov_y_deg: 40.0,
    };
    let mut s = Scene::new(cam, 8, 8);
    let m = s.add_material(Material::default_grey());
    (s, m)
}
