//! The boundary of a convex polygon minus a union of convex polygons, without triangulating.
//!
//! The visible part of an area light (the "mask", convex, counter-clockwise) past projected
//! occluders (convex, counter-clockwise, inside the mask) enters the irradiance only through
//! its boundary: Lambert's formula is a sum over boundary edges, and the area is the shoelace
//! sum over them. [`Boundary::build`] finds that boundary as oriented segments, the visible
//! side on their left, with the following steps:
//! 1. every edge of every polygon is split where an edge of another polygon crosses it or
//!    ends on it (within the tolerance `tol`, a distance in the mask's frame);
//! 2. each sub-segment is classified at its midpoint `m`: the side of it that its own polygon
//!    does not cover (the outside of an occluder edge, the inside of a mask edge) is visible
//!    when it is inside the mask and inside no other occluder. Sides are decided by a
//!    lexicographic half-plane test: an edge line within `tol` of `m` decides by the sign of
//!    its inward normal along the side's direction;
//! 3. a sub-segment that lies on a collinear edge of a polygon listed before its own (a shared
//!    or repeated edge) is left to that polygon, so no boundary segment is counted twice;
//!    edges shared by two occluders lying on opposite sides cover both their sides and drop;
//! 4. checks: the segments must close up (their vector sum vanishes) and the area lie in
//!    `[0, mask area]`. A doubt (a side test that cannot be decided, a non-convex input, a
//!    failed check) is an `Err`: the caller then uses the partition.
//!
//! Cost: O(E^2) for E edges in all (with box rejection per polygon), no allocation once the
//! buffers have grown. Deterministic: the result depends only on the input order.

use glam::DVec2;

use crate::poly::{self, cross2};
use crate::tol;

/// Why [`Boundary::build`] gave up (the caller falls back on the partition).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoundaryDoubt {
    /// A polygon is not convex counter-clockwise, or a value is not finite.
    NotConvex,
    /// A side test at a midpoint could not be decided (an edge nearly perpendicular to the
    /// segment passes through its midpoint).
    Ambiguous,
    /// The segments do not close up, or the area is out of range.
    Inconsistent,
}

/// One edge: `a -> b`, unit left (inward) normal `n`, `c = n . a`, owner polygon index.
#[derive(Clone, Copy, Debug)]
struct Edge {
    a: DVec2,
    b: DVec2,
    n: DVec2,
    c: f64,
    len: f64,
    owner: u32,
    /// Bounding box of the edge.
    lo: DVec2,
    hi: DVec2,
}

/// A polygon's edge range and bounding box.
#[derive(Clone, Copy, Debug)]
struct PolyRange {
    start: u32,
    end: u32,
    lo: DVec2,
    hi: DVec2,
}

/// Status of one polygon at a midpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    /// The side is covered by the polygon.
    In,
    /// The side is not covered.
    Out,
    /// Undecidable.
    Doubt,
}

/// Scratch and result of [`Boundary::build`]: push the mask first, then the occluders.
#[derive(Clone, Debug, Default)]
pub struct Boundary {
    edges: Vec<Edge>,
    polys: Vec<PolyRange>,
    /// (edge index, parameter along it) of every split point.
    params: Vec<(u32, f64)>,
    /// The split parameters grouped by edge (counting sort of `params`) and each group's end.
    sorted: Vec<f64>,
    group_end: Vec<u32>,
    /// The oriented boundary segments `[from, to]`, visible side on the left.
    pub segments: Vec<[DVec2; 2]>,
}

impl Boundary {
    pub fn new() -> Boundary {
        Boundary::default()
    }

    /// Forget all polygons and segments (keeps the buffers).
    pub fn clear(&mut self) {
        self.edges.clear();
        self.polys.clear();
        self.params.clear();
        self.segments.clear();
    }

    /// `true` when one occluder contains every mask vertex (within `tol`): nothing is
    /// visible (the occluders are convex, so they contain the whole mask).
    fn one_occluder_covers_mask(&self, tol: f64) -> bool {
        let Some(mask) = self.polys.first() else {
            return false;
        };
        let mverts = &self.edges[mask.start as usize..mask.end as usize];
        self.polys[1..].iter().any(|pr| {
            pr.lo.x <= mask.lo.x + tol
                && pr.lo.y <= mask.lo.y + tol
                && pr.hi.x >= mask.hi.x - tol
                && pr.hi.y >= mask.hi.y - tol
                && mverts.iter().all(|v| {
                    self.edges[pr.start as usize..pr.end as usize]
                        .iter()
                        .all(|f| f.n.dot(v.a) - f.c >= -tol)
                })
        })
    }

    /// Number of polygons pushed (the mask counts).
    pub fn polygon_count(&self) -> usize {
        self.polys.len()
    }

    /// Add a polygon: the first one pushed is the mask, later ones occluders. It must be
    /// convex and counter-clockwise ([`poly::is_convex_ccw`]); edges of zero length are
    /// skipped. `Err(NotConvex)` otherwise (nothing is added).
    pub fn push_polygon(&mut self, verts: &[DVec2]) -> Result<(), BoundaryDoubt> {
        if !poly::is_convex_ccw(verts) {
            return Err(BoundaryDoubt::NotConvex);
        }
        let owner = self.polys.len() as u32;
        let start = self.edges.len() as u32;
        let (mut lo, mut hi) = (verts[0], verts[0]);
        let k = verts.len();
        for i in 0..k {
            let (a, b) = (verts[i], verts[(i + 1) % k]);
            lo = lo.min(a);
            hi = hi.max(a);
            let d = b - a;
            let len = d.length();
            if len <= 0.0 {
                continue;
            }
            let n = d.perp() / len;
            self.edges.push(Edge {
                a,
                b,
                n,
                c: n.dot(a),
                len,
                owner,
                lo: a.min(b),
                hi: a.max(b),
            });
        }
        self.polys.push(PolyRange {
            start,
            end: self.edges.len() as u32,
            lo,
            hi,
        });
        Ok(())
    }

    /// Find the boundary segments of `mask \ union(occluders)` (module doc). `tol` is the
    /// distance below which points count as on a line (see
    /// [`tol::SHADOW_BOUNDARY_TOL_REL`]). On `Err` the segments are meaningless.
    pub fn build(&mut self, tol: f64) -> Result<(), BoundaryDoubt> {
        self.segments.clear();
        if self.polys.is_empty() || !(tol > 0.0 && tol.is_finite()) {
            return Err(BoundaryDoubt::Inconsistent);
        }
        if self.one_occluder_covers_mask(tol) {
            // Umbra of one occluder: no boundary, area 0.
            return Ok(());
        }
        let Boundary {
            edges,
            polys,
            params,
            sorted,
            group_end,
            segments,
        } = self;
        // Step 1: split parameters, once per pair of edges of different polygons whose
        // boxes meet (both edges get their split points from the same four distances).
        params.clear();
        for (k1, p1) in polys.iter().enumerate() {
            for p2 in &polys[k1 + 1..] {
                if p1.hi.x < p2.lo.x - tol
                    || p1.lo.x > p2.hi.x + tol
                    || p1.hi.y < p2.lo.y - tol
                    || p1.lo.y > p2.hi.y + tol
                {
                    continue;
                }
                for i in p1.start..p1.end {
                    let e = &edges[i as usize];
                    let (elo, ehi) = (e.lo - DVec2::splat(tol), e.hi + DVec2::splat(tol));
                    for j in p2.start..p2.end {
                        let f = &edges[j as usize];
                        if ehi.x < f.lo.x || elo.x > f.hi.x || ehi.y < f.lo.y || elo.y > f.hi.y {
                            continue;
                        }
                        split_pair(e, i, f, j, tol, params);
                    }
                }
            }
        }
        // Group the split parameters by edge (counting sort), each group sorted.
        group_end.clear();
        group_end.resize(edges.len(), 0);
        for &(i, _) in params.iter() {
            group_end[i as usize] += 1;
        }
        let mut acc = 0u32;
        for g in group_end.iter_mut() {
            acc += *g;
            *g = acc - *g; // start for now
        }
        sorted.clear();
        sorted.resize(params.len(), 0.0);
        for &(i, t) in params.iter() {
            let g = &mut group_end[i as usize];
            sorted[*g as usize] = t;
            *g += 1;
        }
        let mut start = 0usize;
        for &end in group_end.iter() {
            sorted[start..end as usize].sort_unstable_by(f64::total_cmp);
            start = end as usize;
        }
        // Step 2: walk each edge's sub-segments (merging split points closer than tol).
        let mut start = 0usize;
        for (ei, e) in edges.iter().enumerate() {
            let end = group_end[ei] as usize;
            let ts = &sorted[start..end];
            start = end;
            let d = e.b - e.a;
            let mut t0 = 0.0;
            for i in 0..=ts.len() {
                let t1 = if i < ts.len() { ts[i] } else { 1.0 };
                if i < ts.len() && ((t1 - t0) * e.len <= tol || (1.0 - t1) * e.len <= tol) {
                    continue;
                }
                let (p0, p1) = (e.a + t0 * d, e.a + t1 * d);
                t0 = t1;
                let m = 0.5 * (p0 + p1);
                let side = if e.owner == 0 { e.n } else { -e.n };
                match classify(edges, polys, e.owner, m, side, tol) {
                    Some(true) => segments.push(if e.owner == 0 { [p0, p1] } else { [p1, p0] }),
                    Some(false) => {}
                    None => return Err(BoundaryDoubt::Ambiguous),
                }
            }
        }
        // Step 4: closure and area range.
        let mut sum = DVec2::ZERO;
        for s in segments.iter() {
            sum += s[1] - s[0];
        }
        let closure = tol::SHADOW_BOUNDARY_CLOSURE * tol * (segments.len() as f64 + 1.0);
        let gap = sum.length();
        if gap.is_nan() || gap > closure {
            return Err(BoundaryDoubt::Inconsistent);
        }
        let area = self.area();
        let mask = self.mask_area();
        let slack = tol::SHADOW_BOUNDARY_CLOSURE * tol * self.mask_perimeter();
        if !(area >= -slack && area <= mask + slack) {
            return Err(BoundaryDoubt::Inconsistent);
        }
        Ok(())
    }

    /// The enclosed (visible) area: shoelace over the segments, relative to the mask's first
    /// vertex.
    pub fn area(&self) -> f64 {
        let o = self.edges.first().map_or(DVec2::ZERO, |e| e.a);
        let mut a = 0.0;
        for s in &self.segments {
            a += cross2(s[0] - o, s[1] - o);
        }
        0.5 * a
    }

    fn mask_area(&self) -> f64 {
        let Some(pr) = self.polys.first() else {
            return 0.0;
        };
        let es = &self.edges[pr.start as usize..pr.end as usize];
        let o = es.first().map_or(DVec2::ZERO, |e| e.a);
        0.5 * es.iter().map(|e| cross2(e.a - o, e.b - o)).sum::<f64>()
    }

    fn mask_perimeter(&self) -> f64 {
        let Some(pr) = self.polys.first() else {
            return 0.0;
        };
        self.edges[pr.start as usize..pr.end as usize]
            .iter()
            .map(|e| e.len)
            .sum()
    }
}

/// The split points that the edges `e` (index `i`) and `f` (index `j`) of two different
/// polygons put on each other: an end point within `tol` of the other's line, and a crossing
/// of the other's line within its reach. Parameters within `tol` of an edge's ends are left
/// out (the ends are split points anyway).
fn split_pair(e: &Edge, i: u32, f: &Edge, j: u32, tol: f64, params: &mut Vec<(u32, f64)>) {
    // distances of f's ends to e's line and of e's ends to f's line
    let dc = e.n.dot(f.a) - e.c;
    let dd = e.n.dot(f.b) - e.c;
    let da = f.n.dot(e.a) - f.c;
    let db = f.n.dot(e.b) - f.c;
    let push = |g: &Edge, k: u32, x: DVec2, params: &mut Vec<(u32, f64)>| {
        let t = (x - g.a).dot(g.b - g.a) / (g.len * g.len);
        let tmin = tol / g.len;
        if t > tmin && t < 1.0 - tmin {
            params.push((k, t));
        }
    };
    if dc.abs() <= tol {
        push(e, i, f.a, params);
    }
    if dd.abs() <= tol {
        push(e, i, f.b, params);
    }
    if da.abs() <= tol {
        push(f, j, e.a, params);
    }
    if db.abs() <= tol {
        push(f, j, e.b, params);
    }
    let f_straddles = (dc > tol && dd < -tol) || (dc < -tol && dd > tol);
    let e_straddles = (da > tol && db < -tol) || (da < -tol && db > tol);
    let e_beside = (da > tol && db > tol) || (da < -tol && db < -tol);
    let f_beside = (dc > tol && dd > tol) || (dc < -tol && dd < -tol);
    if f_straddles && !e_beside {
        // f crosses e's line where e reaches: the crossing, computed on f, splits e
        let s = dc / (dc - dd);
        push(e, i, f.a + s * (f.b - f.a), params);
    }
    if e_straddles && !f_beside {
        let s = da / (da - db);
        push(f, j, e.a + s * (e.b - e.a), params);
    }
}

/// Whether the side `side` (unit normal direction) of a sub-segment of an edge of `owner`
/// with midpoint `m` is visible: `Some(true)` when it is in the mask and in no other
/// occluder and no polygon before `owner` has the sub-segment on a collinear edge; `None`
/// on doubt.
fn classify(
    edges: &[Edge],
    polys: &[PolyRange],
    owner: u32,
    m: DVec2,
    side: DVec2,
    tol: f64,
) -> Option<bool> {
    let mut doubt = false;
    for (k, pr) in polys.iter().enumerate() {
        let k = k as u32;
        if k == 0 && owner == 0 {
            // A sub-segment of the mask's own edge: the mask is convex (`push_polygon`
            // checks), so the edge's inner side is inside it. Testing it against every mask
            // edge cost O(E) per sub-segment, O(E^2) for a mask of many edges (a 256-gon
            // light spent half its render time here), and could only add doubts next to
            // the mask's corners.
            continue;
        }
        if (k == owner && owner != 0)
            || m.x < pr.lo.x - tol
            || m.x > pr.hi.x + tol
            || m.y < pr.lo.y - tol
            || m.y > pr.hi.y + tol
        {
            if k == 0 {
                // Outside the mask's box: not visible.
                return Some(false);
            }
            continue;
        }
        // Step 2a: m against each edge line of polygon k (lexicographic side test).
        let mut m_out = false;
        let mut collinear = false;
        let mut st = Side::In;
        for f in &edges[pr.start as usize..pr.end as usize] {
            let h = f.n.dot(m) - f.c;
            if h > tol {
                continue;
            }
            if h < -tol {
                m_out = true;
                break;
            }
            let c = f.n.dot(side);
            if c.abs() >= tol::SHADOW_BOUNDARY_PARALLEL_COS {
                collinear = true;
            }
            if c >= tol::SHADOW_BOUNDARY_SIDE_MIN {
                continue;
            }
            if c <= -tol::SHADOW_BOUNDARY_SIDE_MIN {
                st = Side::Out;
            } else if st == Side::In {
                st = Side::Doubt;
            }
        }
        if m_out {
            if k == 0 {
                return Some(false);
            }
            continue;
        }
        // Step 3: a collinear edge of an earlier polygon owns this sub-segment.
        if collinear && k < owner {
            return Some(false);
        }
        match (k == 0, st) {
            (true, Side::Out) | (false, Side::In) => return Some(false),
            (_, Side::Doubt) => doubt = true,
            _ => {}
        }
    }
    if doubt { None } else { Some(true) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<DVec2> {
        vec![
            DVec2::new(x0, y0),
            DVec2::new(x1, y0),
            DVec2::new(x1, y1),
            DVec2::new(x0, y1),
        ]
    }

    fn area_of(mask: &[DVec2], occ: &[Vec<DVec2>]) -> Result<f64, BoundaryDoubt> {
        let mut b = Boundary::new();
        b.push_polygon(mask)?;
        for o in occ {
            b.push_polygon(o)?;
        }
        b.build(1e-10)?;
        Ok(b.area())
    }

    #[test]
    fn unit_square_cases() {
        let m = rect(0.0, 0.0, 1.0, 1.0);
        assert_eq!(area_of(&m, &[]).unwrap(), 1.0);
        // A hole in the middle.
        let a = area_of(&m, &[rect(0.25, 0.25, 0.75, 0.75)]).unwrap();
        assert!((a - 0.75).abs() < 1e-15, "{a}");
        // Two overlapping occluders.
        let a = area_of(
            &m,
            &[rect(0.0, 0.0, 0.5, 0.5), rect(0.25, 0.25, 0.75, 0.75)],
        )
        .unwrap();
        assert!((a - (1.0 - 0.25 - 0.25 + 0.0625)).abs() < 1e-15, "{a}");
        // Whole mask covered: nothing visible, no segment.
        let mut b = Boundary::new();
        b.push_polygon(&m).unwrap();
        b.push_polygon(&m).unwrap();
        b.build(1e-10).unwrap();
        assert!(b.segments.is_empty());
        // A quad split into two triangles along its diagonal (shared edge drops).
        let t1 = vec![
            DVec2::new(0.2, 0.2),
            DVec2::new(0.8, 0.2),
            DVec2::new(0.8, 0.8),
        ];
        let t2 = vec![
            DVec2::new(0.2, 0.2),
            DVec2::new(0.8, 0.8),
            DVec2::new(0.2, 0.8),
        ];
        let mut b = Boundary::new();
        b.push_polygon(&m).unwrap();
        b.push_polygon(&t1).unwrap();
        b.push_polygon(&t2).unwrap();
        b.build(1e-10).unwrap();
        assert!((b.area() - (1.0 - 0.36)).abs() < 1e-15);
        assert_eq!(b.segments.len(), 8);
        // The same triangle twice (a folded silhouette): its edges count once.
        let a = area_of(&m, &[t1.clone(), t1.clone()]).unwrap();
        assert!((a - (1.0 - 0.18)).abs() < 1e-15, "{a}");
    }

    #[test]
    fn rejects_non_convex_and_bad_input() {
        let mut b = Boundary::new();
        let bow = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(0.0, 1.0),
        ];
        assert_eq!(b.push_polygon(&bow), Err(BoundaryDoubt::NotConvex));
        let mut r = rect(0.0, 0.0, 1.0, 1.0);
        r.reverse();
        assert_eq!(b.push_polygon(&r), Err(BoundaryDoubt::NotConvex));
        r[1].x = f64::NAN;
        assert_eq!(b.push_polygon(&r), Err(BoundaryDoubt::NotConvex));
        assert_eq!(b.build(1e-10), Err(BoundaryDoubt::Inconsistent));
    }
}
