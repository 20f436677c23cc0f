//! Exact partition against independent references: a Sutherland-Hodgman clip (exact areas of
//! non-overlapping facets), jittered stratified point sampling (visible areas with depth), and
//! closed forms. The reference code here shares nothing with `beams::partition`.

use beams::partition::{Partitioner, PathTaken};
use beams::{Facet, Partition, PartitionError};
use glam::{DVec2, DVec3};
use proptest::prelude::*;

// ---- test-only reference -------------------------------------------------------------------

fn v(x: f64, y: f64) -> DVec2 {
    DVec2::new(x, y)
}

fn facet(id: u32, verts: &[DVec2], q: DVec3) -> Facet {
    Facet {
        id,
        verts: verts.to_vec(),
        inv_depth: q,
        inv_depth_err: DVec3::ZERO,
    }
}

/// Shoelace area, signed (CCW positive).
fn shoelace(p: &[DVec2]) -> f64 {
    let n = p.len();
    if n == 0 {
        return 0.0;
    }
    // relative to the first vertex: no cancellation at large offsets
    let o = p[0];
    (0..n)
        .map(|k| {
            let (a, b) = (p[k] - o, p[(k + 1) % n] - o);
            a.x * b.y - b.x * a.y
        })
        .sum::<f64>()
        * 0.5
}

/// Sutherland-Hodgman: `subject` clipped by the convex counter-clockwise `clip`.
fn sutherland_hodgman(subject: &[DVec2], clip: &[DVec2]) -> Vec<DVec2> {
    let mut out: Vec<DVec2> = subject.to_vec();
    let m = clip.len();
    for k in 0..m {
        let (c0, c1) = (clip[k], clip[(k + 1) % m]);
        let side = |p: DVec2| (c1.x - c0.x) * (p.y - c0.y) - (c1.y - c0.y) * (p.x - c0.x);
        let input = std::mem::take(&mut out);
        let n = input.len();
        for i in 0..n {
            let (cur, nxt) = (input[i], input[(i + 1) % n]);
            let (sc, sn) = (side(cur), side(nxt));
            if sc >= 0.0 {
                out.push(cur);
            }
            if (sc >= 0.0) != (sn >= 0.0) {
                let t = sc / (sc - sn);
                out.push(cur + (nxt - cur) * t);
            }
        }
        if out.is_empty() {
            break;
        }
    }
    out
}

fn ccw(p: &[DVec2]) -> Vec<DVec2> {
    let mut p = p.to_vec();
    if shoelace(&p) < 0.0 {
        p.reverse();
    }
    p
}

/// Winding number of `poly` around `p` (nonzero = inside).
fn winding(p: DVec2, poly: &[DVec2]) -> i32 {
    let n = poly.len();
    let mut w = 0;
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        let side = (b.x - a.x) * (p.y - a.y) - (p.x - a.x) * (b.y - a.y);
        if a.y <= p.y {
            if b.y > p.y && side > 0.0 {
                w += 1;
            }
        } else if b.y <= p.y && side < 0.0 {
            w -= 1;
        }
    }
    w
}

/// Reference front-most id at `p`: largest q, exact ties to the lowest id.
fn reference_front(p: DVec2, facets: &[Facet]) -> Option<u32> {
    let mut best: Option<(f64, u32)> = None;
    for f in facets {
        if f.verts.len() < 3 || winding(p, &f.verts) == 0 {
            continue;
        }
        let q = f.inv_depth.x * p.x + f.inv_depth.y * p.y + f.inv_depth.z;
        best = match best {
            None => Some((q, f.id)),
            Some((bq, bid)) => {
                if q > bq || (q == bq && f.id < bid) {
                    Some((q, f.id))
                } else {
                    Some((bq, bid))
                }
            }
        };
    }
    best.map(|b| b.1)
}

/// Small deterministic generator for the jitter.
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

/// Jittered stratified estimate of each id's visible area over `section` (using its bounding
/// box with `n x n` strata; samples outside the section are discarded), plus the number of
/// strata whose corners disagree (a proxy of the strata a boundary crosses).
fn sample_areas(section: &[DVec2], facets: &[Facet], n: usize) -> (Vec<(Option<u32>, f64)>, usize) {
    let lo = section
        .iter()
        .fold(DVec2::splat(f64::INFINITY), |a, p| a.min(*p));
    let hi = section
        .iter()
        .fold(DVec2::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
    let h = (hi - lo) / n as f64;
    let cell = h.x * h.y;
    let mut rng = Lcg(0x9e3779b97f4a7c15);
    let mut acc: Vec<(Option<u32>, f64)> = Vec::new();
    let mut cut = 0;
    let label = |p: DVec2| {
        if winding(p, section) == 0 {
            None
        } else {
            Some(reference_front(p, facets))
        }
    };
    for i in 0..n {
        for j in 0..n {
            let c = lo + h * v(i as f64, j as f64);
            let p = c + h * v(rng.next(), rng.next());
            let corners = [c, c + v(h.x, 0.0), c + v(0.0, h.y), c + h];
            let l0 = label(corners[0]);
            if corners.iter().any(|q| label(*q) != l0) {
                cut += 1;
            }
            if let Some(id) = label(p) {
                match acc.iter_mut().find(|a| a.0 == id) {
                    Some(a) => a.1 += cell,
                    None => acc.push((id, cell)),
                }
            }
        }
    }
    acc.sort_by_key(|a| a.0);
    (acc, cut)
}

fn area_of(p: &Partition, id: Option<u32>) -> f64 {
    p.regions
        .iter()
        .filter(|r| r.id == id)
        .map(|r| r.area)
        .sum()
}

/// Checks every partition must pass: sorted unique ids, areas equal their triangles' areas,
/// triangles counter-clockwise, regions sum to the section's area.
fn check_invariants(p: &Partition, section: &[DVec2], rel: f64) {
    for w in p.regions.windows(2) {
        assert!(w[0].id < w[1].id, "regions not sorted/unique");
    }
    let sec_area = shoelace(section).abs();
    assert!((p.section_area - sec_area).abs() <= 1e-12 * sec_area.max(1e-300) + 1e-300);
    let mut sum = 0.0;
    for r in &p.regions {
        assert!(r.area.is_finite() && r.area >= 0.0);
        let t: f64 = r.triangles.iter().map(|t| shoelace(t)).sum();
        for t in &r.triangles {
            assert!(
                shoelace(t) >= 0.0,
                "clockwise triangle {t:?} {}",
                shoelace(t)
            );
        }
        // the triangles are in the caller's coordinates: their rounding (relative to the
        // largest coordinate) bounds how well their areas can match
        let big = section
            .iter()
            .map(|p| p.abs().max_element())
            .fold(0.0, f64::max);
        let round = 64.0 * f64::EPSILON * big * sec_area.sqrt() * r.triangles.len() as f64;
        assert!(
            (t - r.area).abs() <= 1e-9 * sec_area + round,
            "triangles {t} vs area {}",
            r.area
        );
        assert!(r.triangles.iter().flatten().all(|p| p.is_finite()));
        sum += r.area;
    }
    assert!(
        (sum - sec_area).abs() <= rel * sec_area,
        "area not conserved: {sum} vs {sec_area}"
    );
}

/// Compare partition areas with sampling; bound: 6 sigma of the jittered estimate, where each
/// stratum crossed by a boundary contributes a variance <= cell^2 / 4 (others are exact).
fn compare_with_sampling(p: &Partition, section: &[DVec2], facets: &[Facet], n: usize) {
    let (est, cut) = sample_areas(section, facets, n);
    let lo = section
        .iter()
        .fold(DVec2::splat(f64::INFINITY), |a, p| a.min(*p));
    let hi = section
        .iter()
        .fold(DVec2::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
    let cell = (hi - lo).x * (hi - lo).y / (n * n) as f64;
    // +4 strata of slack for boundaries that cut a stratum between its corners
    let bound = 6.0 * 0.5 * cell * ((cut + 4) as f64).sqrt() + 1e-12;
    let mut ids: Vec<Option<u32>> = est.iter().map(|e| e.0).collect();
    ids.extend(p.regions.iter().map(|r| r.id));
    ids.sort();
    ids.dedup();
    for id in ids {
        let e = est.iter().find(|e| e.0 == id).map_or(0.0, |e| e.1);
        let a = area_of(p, id);
        assert!(
            (a - e).abs() <= bound,
            "id {id:?}: partition {a} vs sampling {e} (bound {bound}, cut {cut})"
        );
    }
}

/// Partition with the default partitioner (fast and split paths on) and with the general path
/// forced (spade triangulation); both must pass the invariants and give every id the same area
/// within `rel` of the section's area. Returns the default result.
fn both_paths(section: &[DVec2], facets: &[Facet], rel: f64) -> Partition {
    let mut fast = Partitioner::new();
    let a = fast.partition(section, facets).unwrap();
    let mut slow = Partitioner::new();
    slow.set_fast_paths(false);
    let b = slow.partition(section, facets).unwrap();
    assert_eq!(slow.last_path(), PathTaken::General);
    check_invariants(&a, section, rel);
    check_invariants(&b, section, rel);
    let sec_area = shoelace(section).abs();
    let mut ids: Vec<Option<u32>> = a.regions.iter().chain(&b.regions).map(|r| r.id).collect();
    ids.sort();
    ids.dedup();
    for id in ids {
        let (x, y) = (area_of(&a, id), area_of(&b, id));
        assert!(
            (x - y).abs() <= rel * sec_area,
            "{id:?}: {x} ({:?}) vs {y} (general)",
            fast.last_path()
        );
    }
    a
}

fn unit_square() -> Vec<DVec2> {
    vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)]
}

// ---- exact references ----------------------------------------------------------------------

#[test]
fn one_triangle_matches_exact_clip() {
    let sec = unit_square();
    let t = [v(-0.3, 0.2), v(0.8, -0.1), v(0.6, 1.4)];
    let f = [facet(9, &t, DVec3::new(0.0, 0.0, 1.0))];
    let p = Partitioner::new().partition(&sec, &f).unwrap();
    check_invariants(&p, &sec, 1e-12);
    let exact = shoelace(&sutherland_hodgman(&ccw(&t), &sec));
    assert!((area_of(&p, Some(9)) - exact).abs() <= 1e-12, "{p:?}");
    assert!((area_of(&p, None) - (1.0 - exact)).abs() <= 1e-12);
}

#[test]
fn shared_edge_covers_exactly_once() {
    // a quad split along a diagonal crossing the section, two ids
    let sec = unit_square();
    let a = [v(-0.5, -0.3), v(1.6, 0.1), v(1.2, 1.7)];
    let b = [v(-0.5, -0.3), v(1.2, 1.7), v(-0.4, 1.5)];
    let (pa, pb) = (
        shoelace(&sutherland_hodgman(&a, &sec)),
        shoelace(&sutherland_hodgman(&b, &sec)),
    );
    assert!(
        (pa + pb - 1.0).abs() < 1e-12,
        "test setup: the quad covers the section"
    );
    let f = [
        facet(1, &a, DVec3::new(0.0, 0.0, 1.0)),
        // the other triangle given clockwise and with a different plane
        facet(2, &[b[2], b[1], b[0]], DVec3::new(0.3, -0.2, 1.0)),
    ];
    let p = Partitioner::new().partition(&sec, &f).unwrap();
    check_invariants(&p, &sec, 1e-12);
    assert_eq!(area_of(&p, None), 0.0, "crack along the shared edge: {p:?}");
    assert!((area_of(&p, Some(1)) - pa).abs() < 1e-12);
    assert!((area_of(&p, Some(2)) - pb).abs() < 1e-12);
}

#[test]
fn same_id_triangles_sharing_an_edge_give_one_region() {
    let sec = unit_square();
    let q = DVec3::new(0.2, 0.1, 1.0);
    let f = [
        facet(3, &[v(0.1, 0.1), v(0.9, 0.2), v(0.7, 0.8)], q),
        facet(3, &[v(0.1, 0.1), v(0.7, 0.8), v(0.2, 0.9)], q),
    ];
    let p = Partitioner::new().partition(&sec, &f).unwrap();
    check_invariants(&p, &sec, 1e-12);
    let exact = shoelace(&[v(0.1, 0.1), v(0.9, 0.2), v(0.7, 0.8), v(0.2, 0.9)]);
    assert_eq!(p.regions.len(), 2);
    assert!((area_of(&p, Some(3)) - exact).abs() < 1e-12);
}

#[test]
fn interpenetration_closed_form() {
    // two facets covering the section; q1 = x + y, q2 = 1: facet 1 in front where x + y > 1
    let sec = unit_square();
    let cover = [v(-3.0, -3.0), v(4.0, -3.0), v(-3.0, 4.0), v(4.0, 4.0)];
    let tri = [cover[0], cover[1], cover[3], cover[2]];
    let f = [
        facet(1, &tri, DVec3::new(1.0, 1.0, 0.0)),
        facet(2, &tri, DVec3::new(0.0, 0.0, 1.0)),
    ];
    let p = Partitioner::new().partition(&sec, &f).unwrap();
    check_invariants(&p, &sec, 1e-12);
    assert!((area_of(&p, Some(1)) - 0.5).abs() < 1e-14);
    assert!((area_of(&p, Some(2)) - 0.5).abs() < 1e-14);
}

#[test]
fn interpenetrating_triangles_match_sampling() {
    let sec = unit_square();
    let f = [
        facet(
            4,
            &[v(-0.2, 0.1), v(1.1, 0.3), v(0.4, 1.2)],
            DVec3::new(0.8, -0.3, 1.0),
        ),
        facet(
            6,
            &[v(0.1, -0.3), v(1.2, 0.9), v(-0.1, 0.8)],
            DVec3::new(-0.5, 0.6, 1.1),
        ),
    ];
    let p = Partitioner::new().partition(&sec, &f).unwrap();
    check_invariants(&p, &sec, 1e-12);
    assert_eq!(p.regions.len(), 3);
    compare_with_sampling(&p, &sec, &f, 300);
}

#[test]
fn coplanar_overlap_lower_id_wins_deterministically() {
    let sec = unit_square();
    let q = DVec3::new(0.3, 0.2, 1.0);
    let t5 = [v(-0.2, -0.2), v(0.9, 0.1), v(0.3, 0.9)];
    let t3 = [v(0.2, 0.0), v(1.2, 0.4), v(0.6, 1.1)];
    let f = vec![facet(5, &t5, q), facet(3, &t3, q)];
    let mut part = Partitioner::new();
    let p1 = part.partition(&sec, &f).unwrap();
    check_invariants(&p1, &sec, 1e-12);
    let a3 = shoelace(&sutherland_hodgman(&t3, &sec));
    let a5 = shoelace(&sutherland_hodgman(&t5, &sec));
    let a35 = shoelace(&sutherland_hodgman(&sutherland_hodgman(&t5, &t3), &sec));
    assert!((area_of(&p1, Some(3)) - a3).abs() < 1e-12);
    assert!((area_of(&p1, Some(5)) - (a5 - a35)).abs() < 1e-12);
    // same answer with the facets in the other order, and again with the reused partitioner
    let rev: Vec<Facet> = f.iter().rev().cloned().collect();
    let p2 = part.partition(&sec, &rev).unwrap();
    let p3 = part.partition(&sec, &f).unwrap();
    for p in [&p2, &p3] {
        assert_eq!(p.regions.len(), p1.regions.len());
        for (x, y) in p.regions.iter().zip(&p1.regions) {
            assert_eq!(x.id, y.id);
            assert!((x.area - y.area).abs() < 1e-14);
        }
    }
}

#[test]
fn non_convex_section_matches_sampling() {
    let sec = vec![
        v(0.0, 0.0),
        v(1.0, 0.0),
        v(1.0, 0.4),
        v(0.4, 0.4),
        v(0.4, 1.0),
        v(0.0, 1.0),
    ];
    let f = [
        facet(
            1,
            &[v(0.2, -0.1), v(0.9, 0.8), v(-0.1, 0.7)],
            DVec3::new(0.0, 0.0, 1.0),
        ),
        facet(
            2,
            &[v(0.3, 0.2), v(1.1, 0.1), v(0.3, 1.1)],
            DVec3::new(0.5, 0.5, 0.7),
        ),
    ];
    let mut part = Partitioner::new();
    let p = part.partition(&sec, &f).unwrap();
    // the split path needs a convex section
    assert_eq!(part.last_path(), PathTaken::General);
    check_invariants(&p, &sec, 1e-12);
    compare_with_sampling(&p, &sec, &f, 300);
}

// ---- fast paths ----------------------------------------------------------------------------

/// `n` long triangles, each with one edge through the unit square at a random line (their
/// other edges far outside), random constant depths.
fn chords(n: usize, seed: u64) -> Vec<Facet> {
    let mut rng = Lcg(seed);
    (0..n)
        .map(|k| {
            let c = v(0.1 + 0.8 * rng.next(), 0.1 + 0.8 * rng.next());
            let ang = std::f64::consts::PI * rng.next();
            let d = v(ang.cos(), ang.sin());
            let side = d.perp() * if rng.next() < 0.5 { 1.0 } else { -1.0 };
            facet(
                k as u32,
                &[c - d * 50.0, c + d * 50.0, c + side * 40.0],
                DVec3::new(0.0, 0.0, 1.0 + rng.next()),
            )
        })
        .collect()
}

#[test]
fn split_path_up_to_its_line_limit_then_the_triangulation() {
    use beams::partition::SPLIT_MAX_LINES;
    let sec = unit_square();
    let mut part = Partitioner::new();
    for (n, want) in [
        (1, PathTaken::Split),
        (SPLIT_MAX_LINES, PathTaken::Split),
        (SPLIT_MAX_LINES + 1, PathTaken::General),
    ] {
        let f = chords(n, 77 + n as u64);
        let p = part.partition(&sec, &f).unwrap();
        assert_eq!(part.last_path(), want, "{n} chords");
        check_invariants(&p, &sec, 1e-9);
        compare_with_sampling(&p, &sec, &f, if n > 8 { 100 } else { 200 });
        both_paths(&sec, &f, 1e-9);
    }
    // the pencil of 40 edges takes the split path too
    part.partition(&sec, &pencil(v(0.5, 0.5), 1.0)).unwrap();
    assert_eq!(part.last_path(), PathTaken::Split);
}

#[test]
fn fast_paths_equal_general_path() {
    let sec = vec![v(0.0, 0.0), v(1.0, 0.1), v(0.9, 1.0), v(-0.1, 0.8)];
    let cover = [v(-4.0, -4.0), v(5.0, -4.0), v(0.5, 6.0)];
    let cases: Vec<(Vec<Facet>, PathTaken)> = vec![
        (vec![], PathTaken::NoEdge),
        (
            vec![facet(2, &cover, DVec3::new(0.0, 0.0, 1.0))],
            PathTaken::NoEdge,
        ),
        (
            vec![
                facet(2, &cover, DVec3::new(0.1, 0.0, 1.0)),
                facet(1, &cover, DVec3::new(0.0, 0.1, 2.0)),
                facet(
                    8,
                    &[v(2.0, 2.0), v(3.0, 2.0), v(2.0, 3.0)],
                    DVec3::new(0.0, 0.0, 9.0),
                ),
            ],
            PathTaken::NoEdge,
        ),
        (
            vec![
                facet(2, &cover, DVec3::new(0.0, 0.0, 3.0)),
                facet(
                    1,
                    &[v(0.2, 0.2), v(0.7, 0.3), v(0.4, 0.6)],
                    DVec3::new(0.0, 0.0, 1.0),
                ),
            ],
            PathTaken::Cover,
        ),
    ];
    for (facets, want) in cases {
        let mut fast = Partitioner::new();
        let a = fast.partition(&sec, &facets).unwrap();
        assert_eq!(fast.last_path(), want);
        let mut slow = Partitioner::new();
        slow.set_fast_paths(false);
        let b = slow.partition(&sec, &facets).unwrap();
        assert_eq!(slow.last_path(), PathTaken::General);
        check_invariants(&a, &sec, 1e-12);
        check_invariants(&b, &sec, 1e-12);
        assert_eq!(a.regions.len(), 1);
        assert_eq!(b.regions.len(), 1);
        assert_eq!(a.regions[0].id, b.regions[0].id);
        assert!((a.regions[0].area - b.regions[0].area).abs() < 1e-12);
    }
}

// ---- degenerate inputs ---------------------------------------------------------------------

#[test]
fn nan_inf_and_huge_inputs_are_bad_input() {
    let sec = unit_square();
    let mut p = Partitioner::new();
    let ok = [v(0.1, 0.1), v(0.9, 0.1), v(0.5, 0.9)];
    for bad in [f64::NAN, f64::INFINITY, 1e200] {
        let f = [facet(1, &[v(0.1, 0.1), v(bad, 0.1), v(0.5, 0.9)], DVec3::Z)];
        assert!(matches!(
            p.partition(&sec, &f),
            Err(PartitionError::BadInput(_))
        ));
        let f = [facet(1, &ok, DVec3::new(bad, 0.0, 1.0))];
        assert!(matches!(
            p.partition(&sec, &f),
            Err(PartitionError::BadInput(_))
        ));
        let s = [v(0.0, 0.0), v(1.0, bad), v(0.0, 1.0)];
        assert!(matches!(
            p.partition(&s, &[]),
            Err(PartitionError::BadInput(_))
        ));
    }
    // degenerate sections
    assert!(matches!(
        p.partition(&[v(0.0, 0.0), v(1.0, 1.0)], &[]),
        Err(PartitionError::BadInput(_))
    ));
    assert!(matches!(
        p.partition(&[v(0.0, 0.0), v(1.0, 1.0), v(2.0, 2.0)], &[]),
        Err(PartitionError::BadInput(_))
    ));
    // a tiny section far from a huge facet: normalised coordinates would overflow
    let tiny = [v(0.0, 0.0), v(1e-200, 0.0), v(0.0, 1e-200)];
    let far = [facet(
        1,
        &[v(-1e99, -1e99), v(1e99, -1e99), v(0.0, 1e99)],
        DVec3::Z,
    )];
    match p.partition(&tiny, &far) {
        Err(PartitionError::BadInput(_)) => {}
        Ok(r) => check_invariants(&r, &tiny, 1e-9),
        Err(e) => panic!("{e}"),
    }
    // still usable afterwards
    let f = [facet(1, &ok, DVec3::Z)];
    check_invariants(&p.partition(&sec, &f).unwrap(), &sec, 1e-12);
}

#[test]
fn collinear_duplicate_and_zero_area_input() {
    let sec = vec![
        v(0.0, 0.0),
        v(0.5, 0.0),
        v(1.0, 0.0),
        v(1.0, 0.0),
        v(1.0, 1.0),
        v(0.0, 1.0),
        v(0.0, 0.0),
    ];
    let tri = [
        v(0.1, 0.1),
        v(0.5, 0.1),
        v(0.9, 0.1),
        v(0.9, 0.1),
        v(0.5, 0.8),
    ];
    let f = [
        facet(1, &tri, DVec3::Z),
        facet(
            2,
            &[v(0.0, 0.5), v(0.5, 0.5), v(1.0, 0.5)],
            DVec3::new(0.0, 0.0, 5.0),
        ),
        facet(
            3,
            &[v(0.3, 0.3), v(0.3, 0.3), v(0.3, 0.3)],
            DVec3::new(0.0, 0.0, 5.0),
        ),
        facet(4, &[v(0.2, 0.2), v(0.6, 0.6)], DVec3::new(0.0, 0.0, 5.0)),
    ];
    let p = Partitioner::new().partition(&sec, &f).unwrap();
    check_invariants(&p, &sec, 1e-12);
    let exact = shoelace(&[v(0.1, 0.1), v(0.9, 0.1), v(0.5, 0.8)]);
    assert!((area_of(&p, Some(1)) - exact).abs() < 1e-12);
    assert_eq!(p.regions.len(), 2);
}

#[test]
fn edges_on_the_section_border() {
    let sec = unit_square();
    // a facet whose edges run along the border, and one sharing the section's corner
    let f = [
        facet(1, &[v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0)], DVec3::Z),
        facet(2, &[v(0.0, 0.0), v(1.0, 1.0), v(-1.0, 1.0)], DVec3::Z),
        facet(3, &[v(0.0, 1.0), v(0.5, 1.0), v(0.5, 2.0)], DVec3::Z),
    ];
    let p = Partitioner::new().partition(&sec, &f).unwrap();
    check_invariants(&p, &sec, 1e-12);
    assert_eq!(area_of(&p, None), 0.0);
    assert!((area_of(&p, Some(1)) - 0.5).abs() < 1e-14);
    assert!((area_of(&p, Some(2)) - 0.5).abs() < 1e-14);
}

#[test]
fn near_coincident_edges() {
    let sec = unit_square();
    let d = 1e-13;
    let f = [
        facet(1, &[v(-0.5, -0.5), v(1.5, 1.5), v(-0.5, 1.5)], DVec3::Z),
        facet(
            2,
            &[v(-0.5, -0.5 + d), v(1.5, -0.5), v(1.5, 1.5 + d)],
            DVec3::new(0.0, 0.0, 2.0),
        ),
        facet(
            3,
            &[v(0.2, 0.2 + d), v(0.8, 0.8 - d), v(0.2, 0.8)],
            DVec3::new(0.0, 0.0, 3.0),
        ),
    ];
    let p = Partitioner::new().partition(&sec, &f).unwrap();
    check_invariants(&p, &sec, 1e-9);
    assert!(area_of(&p, None) < 1e-9);
    compare_with_sampling(&p, &sec, &f, 200);
}

/// 40 edges through one point: 20 huge triangles, each with one edge through the centre.
fn pencil(center: DVec2, scale: f64) -> Vec<Facet> {
    (0..20)
        .map(|k| {
            let ang = k as f64 * std::f64::consts::PI / 20.0 + 0.013;
            let d = v(ang.cos(), ang.sin()) * scale;
            let n = d.perp();
            facet(
                k,
                &[
                    center - d * 3.0,
                    center + d * 3.0,
                    center + n * 0.7 + d * 0.1,
                ],
                DVec3::new(0.0, 0.0, 1.0 + k as f64 * 0.01),
            )
        })
        .collect()
}

#[test]
fn pencil_of_forty_edges_through_one_point() {
    let sec = unit_square();
    let f = pencil(v(0.5, 0.5), 1.0);
    let p = both_paths(&sec, &f, 1e-9);
    compare_with_sampling(&p, &sec, &f, 200);
    // and through a section corner
    let f = pencil(v(1.0, 1.0), 1.0);
    both_paths(&sec, &f, 1e-9);
}

#[test]
fn offsets_and_scales_behave_like_unit_input() {
    let sec = unit_square();
    let f = vec![
        facet(
            4,
            &[v(-0.2, 0.1), v(1.1, 0.3), v(0.4, 1.2)],
            DVec3::new(0.8, -0.3, 1.0),
        ),
        facet(
            6,
            &[v(0.1, -0.3), v(1.2, 0.9), v(-0.1, 0.8)],
            DVec3::new(-0.5, 0.6, 1.1),
        ),
        facet(
            7,
            &[v(0.3, 0.3), v(0.6, 0.35), v(0.45, 0.7)],
            DVec3::new(0.0, 0.0, 0.5),
        ),
    ];
    for (off, s) in [(1e6, 1.0), (0.0, 1e-6), (1e6, 1e-6), (-3e5, 1e4)] {
        let o = v(off, -off * 0.5);
        let map = |p: &DVec2| o + *p * s;
        let back = |p: &DVec2| (*p - o) / s;
        let sec2: Vec<DVec2> = sec.iter().map(map).collect();
        // q(x) = a (x-o)/s + ...: the planes in the new coordinates
        let f2: Vec<Facet> = f
            .iter()
            .map(|g| {
                let q = g.inv_depth;
                let (a, b) = (q.x / s, q.y / s);
                Facet {
                    id: g.id,
                    verts: g.verts.iter().map(map).collect(),
                    inv_depth: DVec3::new(a, b, q.z - a * o.x - b * o.y),
                    inv_depth_err: DVec3::ZERO,
                }
            })
            .collect();
        // the unit-frame input as the caller's f64 values actually represent it (vertices
        // mapped back; the planes keep an error of about ulp(offset)/scale in q)
        let sec1: Vec<DVec2> = sec2.iter().map(back).collect();
        let f1: Vec<Facet> = f2
            .iter()
            .zip(&f)
            .map(|(g, g0)| Facet {
                id: g.id,
                verts: g.verts.iter().map(back).collect(),
                inv_depth: g0.inv_depth,
                inv_depth_err: DVec3::ZERO,
            })
            .collect();
        let base = Partitioner::new().partition(&sec1, &f1).unwrap();
        let p = Partitioner::new().partition(&sec2, &f2).unwrap();
        check_invariants(&p, &sec2, 1e-9);
        // stated bound: 1e-8, plus 100 x the relative rounding of the planes' offset term
        let rel = 1e-8 + 100.0 * f64::EPSILON * (off.abs() + s) / s;
        assert_eq!(p.regions.len(), base.regions.len());
        for (x, y) in p.regions.iter().zip(&base.regions) {
            assert_eq!(x.id, y.id);
            assert!(
                (x.area / (s * s) - y.area).abs() < rel,
                "offset {off} scale {s}: {} vs {}",
                x.area / (s * s),
                y.area
            );
        }
    }
}

#[test]
fn budget_gives_too_complex() {
    let sec = unit_square();
    let f = pencil(v(0.5, 0.5), 1.0);
    let r = Partitioner::with_budget(8).partition(&sec, &f);
    assert!(matches!(r, Err(PartitionError::TooComplex { .. })), "{r:?}");
}

// ---- property tests ------------------------------------------------------------------------

fn pt() -> impl Strategy<Value = DVec2> {
    (-0.5..1.5f64, -0.5..1.5f64).prop_map(|(x, y)| v(x, y))
}

fn plane() -> impl Strategy<Value = DVec3> {
    (-1.0..1.0f64, -1.0..1.0f64, 1.0..3.0f64).prop_map(|(a, b, c)| DVec3::new(a, b, c))
}

fn facets_strategy(max: usize) -> impl Strategy<Value = Vec<Facet>> {
    prop::collection::vec((pt(), pt(), pt(), plane(), 0u32..6), 0..max).prop_map(|v| {
        v.into_iter()
            .map(|(a, b, c, q, id)| facet(id, &[a, b, c], q))
            .collect()
    })
}

/// A random convex quadrilateral around the unit square's centre.
fn section_strategy() -> impl Strategy<Value = Vec<DVec2>> {
    (
        0.0..std::f64::consts::TAU,
        prop::array::uniform4(0.3..1.0f64),
    )
        .prop_map(|(a0, r)| {
            (0..4)
                .map(|k| {
                    let a = a0 + k as f64 * std::f64::consts::FRAC_PI_2;
                    v(0.5 + r[k] * a.cos(), 0.5 + r[k] * a.sin())
                })
                .collect()
        })
}

/// Disjoint or edge-sharing facets: a jittered grid of quads (spacing 0.45, jitter < 0.1 per
/// axis keeps every quad convex, so both diagonals split it), each split into two triangles
/// with ids drawn per triangle.
fn tiling_strategy() -> impl Strategy<Value = (Vec<Facet>, Vec<[DVec2; 3]>)> {
    (
        prop::collection::vec((-0.1..0.1f64, -0.1..0.1f64), 25),
        prop::collection::vec((0u32..4, any::<bool>()), 32),
    )
        .prop_map(|(jit, ids)| {
            let g = |i: usize, j: usize| {
                let (dx, dy) = jit[i * 5 + j];
                let inner = (1..4).contains(&i) && (1..4).contains(&j);
                let (dx, dy) = if inner { (dx, dy) } else { (0.0, 0.0) };
                v(-0.4 + 0.45 * i as f64 + dx, -0.4 + 0.45 * j as f64 + dy)
            };
            let mut facets = Vec::new();
            let mut tris = Vec::new();
            for i in 0..4 {
                for j in 0..4 {
                    let (a, b, c, d) = (g(i, j), g(i + 1, j), g(i + 1, j + 1), g(i, j + 1));
                    let (id0, flip) = ids[(i * 4 + j) * 2];
                    let (id1, _) = ids[(i * 4 + j) * 2 + 1];
                    let pair = if flip {
                        [[a, b, c], [a, c, d]]
                    } else {
                        [[a, b, d], [b, c, d]]
                    };
                    for (t, id) in pair.into_iter().zip([id0, id1]) {
                        facets.push(facet(id, &t, DVec3::new(0.0, 0.0, 1.0 + id as f64)));
                        tris.push(t);
                    }
                }
            }
            (facets, tris)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn random_facets_conserve_area(sec in section_strategy(), f in facets_strategy(8)) {
        both_paths(&sec, &f, 1e-9);
    }

    #[test]
    fn random_facets_match_sampling(f in facets_strategy(5)) {
        let sec = unit_square();
        let p = both_paths(&sec, &f, 1e-9);
        compare_with_sampling(&p, &sec, &f, 120);
        // every non-sliver triangle is labelled as the reference labels its centroid
        for r in &p.regions {
            for t in &r.triangles {
                let (e0, e1, e2) = (t[1] - t[0], t[2] - t[1], t[0] - t[2]);
                let longest = e0.length().max(e1.length()).max(e2.length());
                // height of the triangle at least 1e-6: its centroid is far from any boundary
                if 2.0 * shoelace(t) / longest > 1e-6 {
                    let c = (t[0] + t[1] + t[2]) / 3.0;
                    prop_assert_eq!(reference_front(c, &f), r.id, "triangle {:?}", t);
                }
            }
        }
    }

    #[test]
    fn tilings_match_exact_clip((f, tris) in tiling_strategy(), sec in section_strategy()) {
        let p = both_paths(&sec, &f, 1e-9);
        let sec_ccw = ccw(&sec);
        let mut exact = [0.0f64; 4];
        for (g, t) in f.iter().zip(&tris) {
            exact[g.id as usize] += shoelace(&sutherland_hodgman(&ccw(t), &sec_ccw));
        }
        let sec_area = shoelace(&sec_ccw);
        for (id, e) in exact.iter().enumerate() {
            let a = area_of(&p, Some(id as u32));
            prop_assert!((a - e).abs() <= 1e-9 * sec_area, "id {}: {} vs {}", id, a, e);
        }
        let covered: f64 = exact.iter().sum();
        prop_assert!((area_of(&p, None) - (sec_area - covered)).abs() <= 1e-9 * sec_area);
    }

    #[test]
    fn grid_snapped_facets_never_panic(
        f in prop::collection::vec(
            (prop::array::uniform6(-4i32..12), plane(), 0u32..5), 1..10)
    ) {
        // coordinates on a 1/8 grid: many exact coincidences, collinear edges and
        // intersections at vertices (the case that breaks add_constraint_and_split)
        let facets: Vec<Facet> = f
            .into_iter()
            .map(|(c, q, id)| {
                let p = |k: usize| v(c[2 * k] as f64 / 8.0, c[2 * k + 1] as f64 / 8.0);
                facet(id, &[p(0), p(1), p(2)], q)
            })
            .collect();
        let sec = unit_square();
        let p = both_paths(&sec, &facets, 1e-9);
        compare_with_sampling(&p, &sec, &facets, 64);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Pencils: many edges through one random point (inside, on the border or at a corner),
    /// with random depth planes (so depth-flip segments cross the pencil too).
    #[test]
    fn random_pencils_conserve_area(
        centre in prop_oneof![
            (0.0..1.0f64, 0.0..1.0f64).prop_map(|(x, y)| v(x, y)),
            (0.0..1.0f64).prop_map(|x| v(x, 0.0)),
            Just(v(1.0, 1.0)),
        ],
        dirs in prop::collection::vec((0.0..std::f64::consts::PI, plane()), 2..24),
    ) {
        let sec = unit_square();
        let f: Vec<Facet> = dirs
            .iter()
            .enumerate()
            .map(|(k, &(a, q))| {
                let d = v(a.cos(), a.sin());
                facet(k as u32, &[centre - d * 3.0, centre + d * 3.0, centre + d.perp() * 2.0], q)
            })
            .collect();
        let p = both_paths(&sec, &f, 1e-9);
        compare_with_sampling(&p, &sec, &f, 64);
    }
}

/// Near-parallel pencils (directions within 1e-12 .. 1 rad of each other) through a random
/// point, a border point or a corner, with random planes: hundreds of depth-flip segments
/// through one point. Every result must be right; the default paths may refuse (spade's
/// constraint refusals on the general path) in at most 1 % of these cases.
#[test]
fn near_parallel_pencils_with_depth_flips() {
    let mut rng = Lcg(777);
    let sec = unit_square();
    let (mut refused, mut split, total) = (0, 0, 600);
    for case in 0..total {
        let c = match case % 3 {
            0 => v(rng.next(), rng.next()),
            1 => v(rng.next(), 0.0),
            _ => v(1.0, 1.0),
        };
        let n = 2 + (rng.next() * 30.0) as usize;
        let base = rng.next() * std::f64::consts::PI;
        let spread = [1e-12, 1e-9, 1e-6, 1.0][(rng.next() * 4.0) as usize];
        let f: Vec<Facet> = (0..n)
            .map(|k| {
                let a = base + spread * rng.next();
                let d = v(a.cos(), a.sin());
                let q = DVec3::new(rng.next() - 0.5, rng.next() - 0.5, 1.0 + rng.next());
                facet(k as u32, &[c - d * 3.0, c + d * 3.0, c + d.perp() * 2.0], q)
            })
            .collect();
        let mut part = Partitioner::new();
        match part.partition(&sec, &f) {
            Ok(p) => {
                split += usize::from(part.last_path() == PathTaken::Split);
                check_invariants(&p, &sec, 1e-9);
                compare_with_sampling(&p, &sec, &f, 64);
            }
            Err(PartitionError::Failed(_)) => refused += 1,
            Err(e) => panic!("case {case}: {e}"),
        }
    }
    assert!(refused * 100 <= total, "{refused} of {total} refused");
    assert!(
        split * 10 >= total * 9,
        "split path taken {split} of {total} times"
    );
}

/// A star-shaped polygon (usually not convex): `k` vertices at increasing angles around a
/// centre, each at its own radius.
fn star_strategy() -> impl Strategy<Value = Facet> {
    (
        pt(),
        prop::collection::vec((0.05..1.0f64, 0.1..1.0f64), 4..9),
        plane(),
        0u32..6,
    )
        .prop_map(|(c, rays, q, id)| {
            let total: f64 = rays.iter().map(|r| r.0).sum();
            let mut ang = 0.0;
            let verts: Vec<DVec2> = rays
                .iter()
                .map(|&(da, r)| {
                    ang += da / total * std::f64::consts::TAU;
                    c + v(ang.cos(), ang.sin()) * r
                })
                .collect();
            facet(id, &verts, q)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Non-convex facets (stars) with random planes: both paths agree and match sampling.
    #[test]
    fn star_facets_match_sampling(
        f in prop::collection::vec(star_strategy(), 1..5),
        sec in section_strategy(),
    ) {
        let p = both_paths(&sec, &f, 1e-9);
        compare_with_sampling(&p, &sec, &f, 120);
    }
}

/// A facet covering the unit square (a big triangle around it), with a random plane.
fn covering_strategy() -> impl Strategy<Value = Facet> {
    (0.0..std::f64::consts::TAU, plane(), 0u32..6).prop_map(|(a, q, id)| {
        let c = v(0.5, 0.5);
        let corner = |k: f64| {
            let t = a + k * std::f64::consts::TAU / 3.0;
            c + v(t.cos(), t.sin()) * 5.0
        };
        facet(id, &[corner(0.0), corner(1.0), corner(2.0)], q)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// With and without the fast paths the regions agree; the fast paths are taken often.
    #[test]
    fn fast_paths_agree_with_general_path(
        covering in prop::collection::vec(covering_strategy(), 0..3),
        small in facets_strategy(3),
        use_small in any::<bool>(),
    ) {
        let sec = unit_square();
        let mut f = covering;
        if use_small {
            f.extend(small);
        }
        let mut fast = Partitioner::new();
        let a = fast.partition(&sec, &f).unwrap();
        let mut slow = Partitioner::new();
        slow.set_fast_paths(false);
        let b = slow.partition(&sec, &f).unwrap();
        check_invariants(&a, &sec, 1e-9);
        check_invariants(&b, &sec, 1e-9);
        // the general path may split a region the fast path keeps whole: compare per id
        let mut ids: Vec<Option<u32>> =
            a.regions.iter().chain(&b.regions).map(|r| r.id).collect();
        ids.sort();
        ids.dedup();
        for id in ids {
            let (x, y) = (area_of(&a, id), area_of(&b, id));
            prop_assert!((x - y).abs() <= 1e-9, "{:?}: {} vs {} ({:?})", id, x, y, fast.last_path());
        }
    }
}
