//! Stress tests (an independent review's) of the large-face triangulation paths (constrained Delaunay, the
//! reflex-vertex grid): random simple polygons of 64-3000 vertices (tree polyominoes with
//! every lattice point on the boundary, star polygons on a coarse lattice, random walks made
//! star-like), weakly simple ones (touching at a vertex, along an edge), and random loops.
//! Oracle: the winding number at sample points equals the number of covering triangles.

use super::tests::{shoelace, winding};
use super::*;

fn rng(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Sample points off the lattice (irrational offsets), `m` x `m` over the loop's box.
fn samples(q: &[DVec2], m: usize) -> (DVec2, DVec2, Vec<DVec2>) {
    let lo = q.iter().fold(DVec2::splat(f64::INFINITY), |a, &p| a.min(p));
    let hi = q
        .iter()
        .fold(DVec2::splat(f64::NEG_INFINITY), |a, &p| a.max(p));
    let mut s = Vec::with_capacity(m * m);
    for j in 0..m {
        for i in 0..m {
            s.push(DVec2::new(
                lo.x + (hi.x - lo.x) * (i as f64 + 0.318_21) / m as f64,
                lo.y + (hi.y - lo.y) * (j as f64 + 0.577_215_664) / m as f64,
            ));
        }
    }
    (lo, hi, s)
}

/// Number of triangles covering each sample (strictly inside by the exact predicate; a
/// sample on a triangle edge counts as an error: it would hide a gap or overlap).
/// `corners`: the triangles' corners by index (the loop's vertices, then any Steiner points).
fn coverage(
    q: &[DVec2],
    corners: &[DVec2],
    tris: &[[usize; 3]],
    m: usize,
) -> Result<Vec<i32>, String> {
    let (lo, hi, s) = samples(q, m);
    let mut cover = vec![0i32; s.len()];
    let step = (hi - lo) / m as f64;
    for tr in tris {
        if tr.iter().any(|&i| i >= corners.len()) {
            return Err(format!("index out of range {tr:?}"));
        }
        let t = [corners[tr[0]], corners[tr[1]], corners[tr[2]]];
        let o = orient2d(t[0], t[1], t[2]);
        if o <= 0.0 {
            return Err(format!("triangle {tr:?} not CCW ({o})"));
        }
        let tl = t[0].min(t[1]).min(t[2]);
        let th = t[0].max(t[1]).max(t[2]);
        let i0 = (((tl.x - lo.x) / step.x).floor().max(0.0) as usize).min(m - 1);
        let i1 = (((th.x - lo.x) / step.x).ceil().max(0.0) as usize).min(m - 1);
        let j0 = (((tl.y - lo.y) / step.y).floor().max(0.0) as usize).min(m - 1);
        let j1 = (((th.y - lo.y) / step.y).ceil().max(0.0) as usize).min(m - 1);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let p = s[j * m + i];
                let d = [
                    orient2d(t[0], t[1], p),
                    orient2d(t[1], t[2], p),
                    orient2d(t[2], t[0], p),
                ];
                if d.iter().all(|&x| x > 0.0) {
                    cover[j * m + i] += 1;
                }
            }
        }
    }
    Ok(cover)
}

/// Coverage minus winding at the samples: `(bad samples, first bad)`.
fn compare(q: &[DVec2], tris: &[[usize; 3]], m: usize) -> Result<(usize, String), String> {
    compare_with(q, q, tris, m, false)
}

/// [`compare`] with the corners given ([`coverage`]); `nonzero`: against the nonzero fill
/// rule (coverage 1 where the winding number is not 0) instead of the winding number itself.
fn compare_with(
    q: &[DVec2],
    corners: &[DVec2],
    tris: &[[usize; 3]],
    m: usize,
    nonzero: bool,
) -> Result<(usize, String), String> {
    let cover = coverage(q, corners, tris, m)?;
    let (_, _, s) = samples(q, m);
    let mut bad = 0;
    let mut first = String::new();
    for (k, p) in s.iter().enumerate() {
        let w = winding(q, *p);
        let w = if nonzero { (w != 0) as i32 } else { w };
        if cover[k] != w {
            if bad == 0 {
                first = format!("{p:?}: cover {} winding {w}", cover[k]);
            }
            bad += 1;
        }
    }
    Ok((bad, first))
}

fn winding_range(q: &[DVec2], m: usize) -> (i32, i32) {
    let (_, _, s) = samples(q, m);
    s.iter()
        .map(|&p| winding(q, p))
        .fold((0, 0), |(a, b), w| (a.min(w), b.max(w)))
}

/// The boundary of a union of unit cells as one CCW loop through every lattice point on it
/// (so long collinear runs), or `None` if it is not a single loop. At a pinch (two boundary
/// edges leaving a vertex) `left` picks the leftmost turn.
fn cell_boundary(
    cells: &std::collections::HashSet<(i32, i32)>,
    left: bool,
) -> Option<Vec<(i32, i32)>> {
    use std::collections::{HashMap, HashSet};
    let mut edges: HashSet<((i32, i32), (i32, i32))> = HashSet::new();
    for &(x, y) in cells {
        let c = [(x, y), (x + 1, y), (x + 1, y + 1), (x, y + 1)];
        for k in 0..4 {
            let e = (c[k], c[(k + 1) % 4]);
            if !edges.remove(&(e.1, e.0)) {
                edges.insert(e);
            }
        }
    }
    let mut out: HashMap<(i32, i32), Vec<(i32, i32)>> = HashMap::new();
    for &(a, b) in &edges {
        out.entry(a).or_default().push(b);
    }
    let start = *edges.iter().min()?;
    let mut lp = vec![start.0];
    let (mut prev, mut cur) = start;
    let mut used = 1;
    let mut seen: HashSet<((i32, i32), (i32, i32))> = HashSet::new();
    seen.insert(start);
    while cur != start.0 || used < edges.len() {
        lp.push(cur);
        let d = (cur.0 - prev.0, cur.1 - prev.1);
        let cands: Vec<(i32, i32)> = out
            .get(&cur)?
            .iter()
            .copied()
            .filter(|&n| !seen.contains(&(cur, n)))
            .collect();
        if cands.is_empty() {
            return None;
        }
        // Cross of the direction with the candidate's: > 0 is a left turn.
        let turn = |n: (i32, i32)| {
            let e = (n.0 - cur.0, n.1 - cur.1);
            let cr = d.0 * e.1 - d.1 * e.0;
            let dt = d.0 * e.0 + d.1 * e.1;
            // Order: left (cr>0), straight, right.
            if cr > 0 {
                0
            } else if cr == 0 && dt > 0 {
                1
            } else if cr < 0 {
                2
            } else {
                3
            }
        };
        let n = if left {
            *cands.iter().min_by_key(|&&n| turn(n))?
        } else {
            *cands
                .iter()
                .max_by_key(|&&n| if turn(n) == 3 { -1 } else { turn(n) })?
        };
        seen.insert((cur, n));
        used += 1;
        prev = cur;
        cur = n;
        if cur == start.0 && used == edges.len() {
            break;
        }
    }
    (used == edges.len()).then_some(lp)
}

/// A tree polyomino: nodes on the even cells of an `m` x `m` grid joined by a random spanning
/// tree; no holes, no pinches: a simple orthogonal polygon.
fn tree_polyomino(m: i32, r: &mut impl FnMut() -> f64) -> std::collections::HashSet<(i32, i32)> {
    let mut cells = std::collections::HashSet::new();
    let mut seen = std::collections::HashSet::new();
    let mut stack = vec![(0, 0)];
    seen.insert((0, 0));
    cells.insert((0, 0));
    while let Some(&(x, y)) = stack.last() {
        let mut nb: Vec<(i32, i32)> = [(1, 0), (-1, 0), (0, 1), (0, -1)]
            .iter()
            .map(|&(dx, dy)| (x + dx, y + dy))
            .filter(|&(a, b)| a >= 0 && b >= 0 && a < m && b < m && !seen.contains(&(a, b)))
            .collect();
        if nb.is_empty() {
            stack.pop();
            continue;
        }
        let k = ((r() * nb.len() as f64) as usize).min(nb.len() - 1);
        let n = nb.swap_remove(k);
        seen.insert(n);
        cells.insert((2 * n.0, 2 * n.1));
        cells.insert((x + n.0, y + n.1));
        stack.push(n);
    }
    cells
}

fn to_q(lp: &[(i32, i32)], scale: f64, off: DVec2) -> Vec<DVec2> {
    lp.iter()
        .map(|&(x, y)| DVec2::new(x as f64 * scale, y as f64 * scale) + off)
        .collect()
}

fn lift(q: &[DVec2]) -> Vec<DVec3> {
    q.iter().map(|p| DVec3::new(p.x, p.y, 0.0)).collect()
}

/// Runs every path on `q` (CCW or not) and returns a description of what is wrong.
fn probe(q: &[DVec2], m: usize, expect_simple: Option<bool>) -> Vec<String> {
    let mut errs = Vec::new();
    let mut q = q.to_vec();
    if shoelace(&q) < 0.0 {
        q.reverse();
    }
    let (wlo, whi) = winding_range(&q, m);
    let weakly_simple = wlo >= 0 && whi <= 1;
    let d = std::panic::catch_unwind(|| delaunay(&q));
    match &d {
        Err(_) => errs.push("delaunay panicked".into()),
        Ok(Some(t)) => {
            if !weakly_simple {
                errs.push(format!("delaunay accepted a loop of winding {wlo}..{whi}"));
            }
            match compare(&q, &t.tris, m) {
                Err(e) => errs.push(format!("delaunay: {e}")),
                Ok((0, _)) => {}
                Ok((n, f)) => errs.push(format!("delaunay: {n} samples wrong, {f}")),
            }
        }
        Ok(None) => {
            if expect_simple == Some(true) {
                errs.push("delaunay refused a simple loop".into());
            }
        }
    }
    let walk = ear_clip_with(&q, false, EAR_RELAXED_LAP);
    let grid = ear_clip_with(&q, true, EAR_RELAXED_LAP);
    if walk != grid {
        errs.push("grid differs from walk".into());
    }
    let t = std::panic::catch_unwind(|| triangulate(&lift(&q)));
    match t {
        Err(_) => errs.push("triangulate panicked".into()),
        Ok(None) => errs.push("triangulate: None".into()),
        Ok(Some(t)) => {
            // The loop lies in z = 0, counter-clockwise: the projection is (x, y).
            let mut corners = q.clone();
            corners.extend(t.steiner.iter().map(|p| p.truncate()));
            if weakly_simple {
                match compare_with(&q, &corners, &t.tris, m, false) {
                    Err(e) => errs.push(format!("triangulate: {e}")),
                    Ok((0, _)) => {}
                    Ok((n, f)) => errs.push(format!(
                        "triangulate (delaunay {}): {n} samples wrong, {f}; simple {}",
                        matches!(d, Ok(Some(_))),
                        t.simple
                    )),
                }
            } else if t.simple {
                errs.push(format!("winding {wlo}..{whi} but simple = true"));
            } else if t.partition {
                match compare_with(&q, &corners, &t.tris, m, true) {
                    Err(e) => errs.push(format!("partition: {e}")),
                    Ok((0, _)) => {}
                    Ok((n, f)) => errs.push(format!("partition: {n} samples wrong, {f}")),
                }
            }
            if let Some(s) = expect_simple
                && s != t.simple
            {
                errs.push(format!("simple = {} expected {s}", t.simple));
            }
        }
    }
    errs
}

#[test]
fn tree_polyominoes_every_lattice_point() {
    let mut r = rng(1);
    let mut fails = Vec::new();
    for (k, m) in [4, 6, 8, 12, 16].into_iter().enumerate() {
        for rep in 0..3 {
            let cells = tree_polyomino(m, &mut r);
            let lp = cell_boundary(&cells, true).expect("one loop");
            for (scale, off) in [
                (1.0, DVec2::ZERO),
                (0.1, DVec2::new(1e6, -3e5)),
                (3.0e-7, DVec2::new(0.37, 0.0)),
            ] {
                let q = to_q(&lp, scale, off);
                let e = probe(&q, 50, Some(true));
                if !e.is_empty() {
                    fails.push(format!(
                        "m {m} rep {rep} k {k} n {} scale {scale}: {e:?}",
                        q.len()
                    ));
                }
            }
        }
    }
    assert!(fails.is_empty(), "{fails:#?}");
}

/// Star polygons of 64-3000 vertices: continuous, on a coarse lattice (rounding makes runs
/// of exactly collinear vertices, repeats, touching), far from the origin, flattened to an
/// aspect ratio of 1e-9, and nearly collinear arcs of a huge circle.
#[test]
fn star_polygons_lattice_far_flat() {
    let mut r = rng(2);
    let mut fails = Vec::new();
    let mut accepted = 0;
    for (case, n) in [64usize, 65, 100, 300, 1000, 2000].into_iter().enumerate() {
        for variant in 0..6 {
            let c = DVec2::new(r() - 0.5, r() - 0.5) * 0.2;
            let mut ang: Vec<f64> = (0..n).map(|_| r() * std::f64::consts::TAU).collect();
            ang.sort_by(f64::total_cmp);
            let q: Vec<DVec2> = ang
                .iter()
                .map(|&a| {
                    let rad = 0.2 + 0.8 * r();
                    let p = c + rad * DVec2::new(a.cos(), a.sin());
                    match variant {
                        0 => p,
                        1 => (p * 20.0).round(),
                        2 => (p * 200.0).round(),
                        3 => p + DVec2::new(1e15, -2e15),
                        4 => DVec2::new(p.x, p.y * 1e-9),
                        _ => {
                            // An arc of a circle of radius 1e8: nearly collinear neighbours.
                            let t = a * 1e-8;
                            DVec2::new(1e8 * t.cos(), 1e8 * t.sin()) * rad.sqrt()
                        }
                    }
                })
                .collect();
            if shoelace(&q).abs() == 0.0 {
                continue;
            }
            let e = probe(&q, 40, if variant == 0 { Some(true) } else { None });
            let mut qq = q.clone();
            if shoelace(&qq) < 0.0 {
                qq.reverse();
            }
            accepted += delaunay(&qq).is_some() as usize;
            if !e.is_empty() {
                fails.push(format!("case {case} n {n} variant {variant}: {e:?}"));
            }
        }
    }
    assert!(fails.is_empty(), "{fails:#?}");
    assert!(accepted > 10, "{accepted}");
}

/// Random loops on a small lattice (edges along other edges, vertices on edges, repeats)
/// and random blobs of cells traced through their pinch vertices: no panic, the Delaunay
/// path only accepts what it covers exactly, the grid equals the walk, weakly simple loops
/// are covered per winding number, the others are reported not simple.
#[test]
fn lattice_loops_and_pinched_blobs() {
    let mut r = rng(3);
    let mut fails = Vec::new();
    for n in [64usize, 80, 200, 500] {
        for side in [3.0, 6.0, 12.0] {
            let q: Vec<DVec2> = (0..n)
                .map(|_| DVec2::new((r() * side).floor(), (r() * side).floor()))
                .collect();
            if shoelace(&q) == 0.0 {
                continue;
            }
            let e = probe(&q, 40, None);
            if !e.is_empty() {
                fails.push(format!("random n {n} side {side}: {e:?}"));
            }
        }
    }
    let mut blobs = 0;
    for rep in 0..40 {
        let m = 10 + rep % 20;
        let p = 0.5 + 0.25 * r();
        let mut cells = std::collections::HashSet::new();
        for x in 0..m {
            for y in 0..m {
                if r() < p {
                    cells.insert((x, y));
                }
            }
        }
        let cells = main_component_filled(&cells, m);
        let mut traced = false;
        for left in [true, false] {
            let Some(lp) = cell_boundary(&cells, left) else {
                continue;
            };
            traced = true;
            blobs += 1;
            let q = to_q(&lp, 1.0, DVec2::ZERO);
            if q.len() < 64 {
                continue;
            }
            let e = probe(&q, 40, None);
            if !e.is_empty() {
                fails.push(format!("blob rep {rep} left {left} n {}: {e:?}", q.len()));
            }
        }
        assert!(traced, "blob {rep}");
    }
    assert!(blobs >= 40, "{blobs}");
    assert!(fails.is_empty(), "{fails:#?}");
}

/// A tree polyomino tilted into 3D with noise: triangulate's triangles cover the loop in
/// the projection it works in.
#[test]
fn tilted_noisy_polyomino() {
    let mut r = rng(4);
    let mut fails = Vec::new();
    for rep in 0..6 {
        let cells = tree_polyomino(10, &mut r);
        let lp = cell_boundary(&cells, true).unwrap();
        let axis = DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5).normalize();
        let rot = glam::DQuat::from_axis_angle(axis, 3.0 * r());
        let noise = [0.0, 1e-9, 1e-4][rep % 3];
        let pts: Vec<DVec3> = lp
            .iter()
            .map(|&(x, y)| rot * DVec3::new(x as f64 * 0.05, y as f64 * 0.05, noise * (r() - 0.5)))
            .collect();
        let t = match std::panic::catch_unwind(|| triangulate(&pts)) {
            Ok(Some(t)) => t,
            other => {
                fails.push(format!("rep {rep}: {:?}", other.map(|o| o.is_some())));
                continue;
            }
        };
        let (np, k) = normalize_scale(&pts).unwrap();
        let q = project(&np, newell(&np));
        let steiner: Vec<DVec3> = t.steiner.iter().map(|&p| scale_pow2(p, -k)).collect();
        let mut corners = q.clone();
        corners.extend(project(&steiner, newell(&np)));
        match compare_with(&q, &corners, &t.tris, 50, !t.simple) {
            Ok((0, _)) => {}
            other => fails.push(format!(
                "rep {rep} noise {noise}: {other:?} simple {}",
                t.simple
            )),
        }
    }
    assert!(fails.is_empty(), "{fails:#?}");
}

/// The largest 4-connected component of `cells` (inside 0..m), its holes filled.
fn main_component_filled(
    cells: &std::collections::HashSet<(i32, i32)>,
    m: i32,
) -> std::collections::HashSet<(i32, i32)> {
    use std::collections::HashSet;
    // The exterior is flooded 8-connected: diagonal gaps leave pinch vertices on the loop.
    let flood = |start: (i32, i32), inside: &dyn Fn((i32, i32)) -> bool, diag: bool| {
        let mut seen = HashSet::new();
        let mut st = vec![start];
        seen.insert(start);
        while let Some((x, y)) = st.pop() {
            let d4 = [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)];
            let d8 = [
                (x + 1, y + 1),
                (x - 1, y - 1),
                (x - 1, y + 1),
                (x + 1, y - 1),
            ];
            for n in d4.into_iter().chain(d8.into_iter().filter(|_| diag)) {
                if inside(n) && seen.insert(n) {
                    st.push(n);
                }
            }
        }
        seen
    };
    let mut best: HashSet<(i32, i32)> = HashSet::new();
    let mut done: HashSet<(i32, i32)> = HashSet::new();
    let mut sorted: Vec<_> = cells.iter().copied().collect();
    sorted.sort();
    for c in sorted {
        if done.contains(&c) {
            continue;
        }
        let comp = flood(c, &|p| cells.contains(&p), false);
        done.extend(comp.iter().copied());
        if comp.len() > best.len() {
            best = comp;
        }
    }
    // Exterior: complement cells in a margin box reachable from its corner.
    let b = best.clone();
    let ext = flood(
        (-1, -1),
        &|(x, y)| x >= -1 && y >= -1 && x <= m && y <= m && !b.contains(&(x, y)),
        true,
    );
    let mut out = HashSet::new();
    for x in 0..m {
        for y in 0..m {
            if !ext.contains(&(x, y)) {
                out.insert((x, y));
            }
        }
    }
    out
}

/// x-monotone polygons whose bottom and top chains are runs of hundreds of vertices exactly
/// on a line or a few ulps off it (vertices on or next to the constraint edges of their
/// neighbours), at the origin and far from it.
#[test]
fn ulp_zigzag_chains() {
    let mut r = rng(5);
    let mut fails = Vec::new();
    let mut accepted = 0;
    for n in [64usize, 300, 500] {
        for (y0, off) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1e12), (1e-3, 3.0)] {
            for ulps in [0i64, 1, 3] {
                let nudge = |y: f64, k: i64| {
                    let b = y.to_bits() as i64;
                    if y == 0.0 {
                        k as f64 * 1e-30
                    } else {
                        f64::from_bits((b + k) as u64)
                    }
                };
                let mut q = Vec::new();
                for k in 0..n {
                    let x = k as f64 / n as f64 + off;
                    let d = ((r() * 3.0) as i64 - 1) * ulps;
                    q.push(DVec2::new(x, nudge(y0, d)));
                }
                for k in (0..n).rev() {
                    let x = (k as f64 + 0.5) / n as f64 + off;
                    let d = ((r() * 3.0) as i64 - 1) * ulps;
                    q.push(DVec2::new(x, nudge(y0 + 0.25, d)));
                }
                let e = probe(&q, 40, Some(true));
                accepted += delaunay(&q).is_some() as usize;
                if !e.is_empty() {
                    fails.push(format!("n {n} y0 {y0} off {off} ulps {ulps}: {e:?}"));
                }
            }
        }
    }
    assert!(fails.is_empty(), "{fails:#?}");
    assert_eq!(accepted, 36);
}

/// Weakly simple loops without repeated vertices: notches whose tips touch the opposite
/// edge inside it (T-junctions; the interior falls apart into pieces), zero-area spikes
/// (a vertex between its neighbours' positions, in and out of the polygon), and a slit
/// along which the loop touches itself (two edges overlapping in opposite directions).
#[test]
fn t_junctions_spikes_and_slits() {
    let mut fails = Vec::new();
    for teeth in [20usize, 100] {
        // Bottom edge y = 0 from x = 0 to 2 teeth with a vertex at every integer; the top
        // at y = 4 has a notch per tooth whose tip touches the bottom at x = 2k + 1.5.
        let w = 2 * teeth;
        let mut q: Vec<DVec2> = (0..=w).map(|x| DVec2::new(x as f64, 0.0)).collect();
        for k in (0..teeth).rev() {
            let x = 2.0 * k as f64;
            q.extend([
                DVec2::new(x + 2.0, 4.0),
                DVec2::new(x + 1.6, 4.0),
                DVec2::new(x + 1.5, 0.0),
                DVec2::new(x + 1.4, 4.0),
            ]);
        }
        let e = probe(&q, 80, None);
        if !e.is_empty() {
            fails.push(format!("T-junction comb {teeth}: {e:?}"));
        }
        // The same with the tips one unit short of the bottom (simple): accepted.
        let q2: Vec<DVec2> = q
            .iter()
            .map(|p| {
                if p.y == 0.0 && p.x.fract() != 0.0 {
                    p + DVec2::Y
                } else {
                    *p
                }
            })
            .collect();
        let e = probe(&q2, 80, Some(true));
        if !e.is_empty() {
            fails.push(format!("comb {teeth}: {e:?}"));
        }
    }
    // A 200-gon on the integer lattice (a circle of radius 1000 rounded) with exact
    // zero-area spikes after every seventh vertex: out (or in) to a tip and back through the
    // exact midpoint to the vertex.
    for (inward, len) in [(false, 300.0), (true, 300.0), (true, 990.0)] {
        let mut q = Vec::new();
        for k in 0..200 {
            let a = std::f64::consts::TAU * k as f64 / 200.0;
            let p = (DVec2::new(a.cos(), a.sin()) * 1000.0).round();
            q.push(p);
            if k % 7 == 3 {
                let d = (DVec2::new(a.cos(), a.sin()) * len / 2.0).round() * 2.0;
                let tip = if inward { p - d } else { p + d };
                q.push(tip);
                q.push((p + tip) * 0.5);
                q.push(p);
            }
        }
        let e = probe(&q, 80, None);
        if !e.is_empty() {
            fails.push(format!("spikes inward {inward} len {len}: {e:?}"));
        }
    }
    // A slit: rectangle [0, 64] x [0, 2] with a zero-width cut along y = 1 from x = 64 in
    // to x = 8, the lower and upper edges of the cut at different lattice points.
    let mut q = Vec::new();
    for x in 0..=64 {
        q.push(DVec2::new(x as f64, 0.0));
    }
    q.push(DVec2::new(64.0, 0.5));
    q.push(DVec2::new(64.0, 1.0));
    for x in (8..64).rev().step_by(2) {
        q.push(DVec2::new(x as f64, 1.0));
    }
    for x in (9..64).step_by(2) {
        q.push(DVec2::new(x as f64, 1.0));
    }
    q.push(DVec2::new(64.5, 1.0));
    q.push(DVec2::new(64.5, 2.0));
    for x in (0..64).rev() {
        q.push(DVec2::new(x as f64, 2.0));
    }
    let e = probe(&q, 80, None);
    if !e.is_empty() {
        fails.push(format!("slit: {e:?}"));
    }
    assert!(fails.is_empty(), "{fails:#?}");
}

/// A thin lobe hanging off a vertex p of an n-gon (p, tip, a point eps beside the p-tip
/// line, p again): counter-clockwise (eps > 0) the loop touches itself at p and is covered
/// exactly; clockwise (eps < 0) it is not simple (winding -1 in the lobe, of area ~1e-10)
/// and is reported so (the relaxed ears then cover area outside the polygon far beyond the
/// lobe, a few % of the polygon: a known weakness of ear clipping, not asserted).
#[test]
fn thin_lobe_at_a_vertex() {
    for (n, eps) in [
        (4usize, 1e-9),
        (4, -1e-9),
        (8, 1e-9),
        (8, -1e-9),
        (100, 1e-9),
        (100, -1e-9),
        (100, 1e-3),
        (100, -1e-3),
    ] {
        let mut q = Vec::new();
        for k in 0..n {
            let a = std::f64::consts::TAU * (k as f64 + 0.5) / n as f64;
            q.push(DVec2::new(a.cos(), a.sin()));
        }
        let p = q[0];
        let mut l = vec![p, p + DVec2::new(0.3, 0.0), p + DVec2::new(0.15, eps)];
        l.extend(q.iter().copied());
        let t = triangulate(&lift(&l)).unwrap();
        let mut corners = l.clone();
        corners.extend(t.steiner.iter().map(|p| p.truncate()));
        let (bad, first) = compare_with(&l, &corners, &t.tris, 100, !t.simple).unwrap();
        if eps > 0.0 {
            assert!(t.simple && bad == 0, "n {n} eps {eps}: {bad} {first}");
        } else {
            // Not simple, and reported so; its region (nonzero rule: the lobe folded back
            // over the disk counts once) partitioned. (Ear clipping's relaxed ears covered 2-10
            // % of the polygon's area beyond it.)
            assert!(
                !t.simple && t.partition && bad == 0,
                "n {n} eps {eps}: {bad} {first}"
            );
        }
    }
}

/// Exactly collinear loops whose Newell normal rounds to a tiny nonzero vector (points on
/// y = x or y = 2x): the Delaunay path sees a degenerate (1D) triangulation; no panic, and
/// nothing (or nothing of positive area) comes out.
#[test]
fn exactly_collinear_loops_with_rounded_newell() {
    let mut r = rng(6);
    let mut nonzero = 0;
    for n in [3usize, 10, 64, 65, 200, 1000] {
        for slope in [1.0, 2.0, 0.5] {
            for shuffle in [false, true] {
                let mut xs: Vec<f64> = (0..n).map(|_| r() * 10.0 - 3.0).collect();
                if !shuffle {
                    // Out along the line and back, through different points.
                    xs.sort_by(f64::total_cmp);
                    let back: Vec<f64> = xs.iter().rev().map(|x| x * 0.75 + 0.1).collect();
                    xs.extend(back);
                }
                let pts: Vec<DVec3> = xs.iter().map(|&x| DVec3::new(x, slope * x, 0.0)).collect();
                let nw = newell(&pts);
                let q2: Vec<DVec2> = pts.iter().map(|p| DVec2::new(p.x, p.y)).collect();
                let d = std::panic::catch_unwind(|| delaunay(&q2));
                assert!(matches!(d, Ok(None)), "n {n} slope {slope}: delaunay {d:?}");
                nonzero += (nw != DVec3::ZERO) as usize;
                let t = std::panic::catch_unwind(|| triangulate(&pts));
                assert!(
                    t.is_ok(),
                    "n {n} slope {slope} shuffle {shuffle}: panicked (newell {nw})"
                );
                if let Ok(Some(t)) = t {
                    let q: Vec<DVec2> = pts.iter().map(|p| DVec2::new(p.x, p.y)).collect();
                    let area: f64 = t
                        .tris
                        .iter()
                        .map(|tr| orient2d(q[tr[0]], q[tr[1]], q[tr[2]]).abs())
                        .sum();
                    assert_eq!(area, 0.0, "n {n} slope {slope}: triangles of positive area");
                }
            }
        }
    }
    // Most of them reached the triangulation (a nonzero Newell normal).
    assert!(nonzero > 20, "{nonzero}");
}

/// Loops that wind twice around a disk (a spiral closed across itself; winding 2 inside)
/// are not simple: neither path may call them so.
#[test]
fn doubly_wound_loops_are_not_simple() {
    let mut fails = Vec::new();
    for n in [16usize, 64, 200, 1000] {
        for (r1, r2) in [(1.0, 0.9), (1.0, 0.5), (1.0, 0.999)] {
            let q: Vec<DVec2> = (0..2 * n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    let r = r1 + (r2 - r1) * k as f64 / (2 * n) as f64;
                    DVec2::new(r * a.cos(), r * a.sin())
                })
                .collect();
            let e = probe(&q, 60, Some(false));
            if !e.is_empty() {
                fails.push(format!("n {n} r {r1} {r2}: {e:?}"));
            }
        }
    }
    assert!(fails.is_empty(), "{fails:#?}");
}
