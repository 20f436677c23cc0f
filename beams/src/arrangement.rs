//! Planar arrangement of line segments, built without the triangulation.
//!
//! spade's `add_constraint_and_split` panics or loops when many intersections fall at or near
//! one point, so the partition computes the arrangement itself and hands spade only
//! sub-segments that meet at shared end points:
//!
//! 1. every pair of segments: end points lying on the other segment (within `tol`) and proper
//!    crossings are recorded as incidences (segment, parameter, point);
//! 2. all points closer than `tol` are merged (single-linkage clusters found by an x-sorted
//!    sweep); each cluster is represented by its most important member (section vertex, then
//!    border point, then facet vertex, then crossing; lowest index on ties);
//! 3. each segment is cut at its incidences in parameter order, the pieces are mapped to cluster
//!    representatives, degenerate pieces dropped and duplicates removed.
//!
//! Every loop is bounded by the number of input segments and points; nothing iterates until a
//! condition holds. Coordinates are expected normalised (unit-sized); `tol` is absolute in them.

use glam::DVec2;

use crate::tol;

/// How a point came to be; lower is more important when a cluster chooses its representative.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PointKind {
    /// A vertex of the cross-section (never moved).
    SectionVertex = 0,
    /// A point on the cross-section's border (a clipped end point).
    Border = 1,
    /// A vertex of a facet outline.
    FacetVertex = 2,
    /// A computed crossing of two segments.
    Crossing = 3,
}

/// Why an arrangement could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArrangementError {
    /// More points (end points plus crossings) than the caller's budget.
    TooManyPoints(usize),
}

/// A reusable segment arrangement. Add segments, call [`Arrangement::build`], read
/// [`Arrangement::points`] and [`Arrangement::edges`].
#[derive(Clone, Debug, Default)]
pub struct Arrangement {
    segs: Vec<[DVec2; 2]>,
    seg_kinds: Vec<[PointKind; 2]>,
    seg_border: Vec<bool>,
    /// Output: merged points (cluster representatives).
    pub points: Vec<DVec2>,
    /// Output: sub-segments as sorted index pairs into `points`, sorted and without duplicates.
    pub edges: Vec<[u32; 2]>,
    /// Output, parallel to `edges`: the sub-segment lies only on segments added with
    /// `border = true` (no other segment runs along it).
    pub border_only: Vec<bool>,
    /// Pieces as packed (low << 32 | high) point pairs, with their border flag.
    cut: Vec<(u64, bool)>,
    /// (x order key, point index) for the clustering sweep.
    xkeys: Vec<(u64, u32)>,
    /// Per segment: start of its incidences in `grouped` (prefix sums; `n + 1` entries).
    start: Vec<usize>,
    /// Fill cursors of the counting sort.
    fill: Vec<usize>,
    /// Incidences grouped by segment: (parameter bits, point index).
    grouped: Vec<(u64, u32)>,
    raw: Vec<(DVec2, PointKind)>,
    inc: Vec<(u32, f64, u32)>,
    order: Vec<u32>,
    parent: Vec<u32>,
    best: Vec<u32>,
    map: Vec<u32>,
    bbox: Vec<[DVec2; 2]>,
}

impl Arrangement {
    pub fn new() -> Arrangement {
        Arrangement::default()
    }

    /// Forget all segments and results; keeps the allocations.
    pub fn clear(&mut self) {
        self.segs.clear();
        self.seg_kinds.clear();
        self.seg_border.clear();
        self.points.clear();
        self.edges.clear();
        self.border_only.clear();
    }

    /// Number of segments added since the last [`Arrangement::clear`].
    pub fn num_segments(&self) -> usize {
        self.segs.len()
    }

    /// Add the segment `a -> b`; `kinds` says what its end points are. `border` marks the
    /// cross-section's own edges (their crossings become [`PointKind::Border`] points).
    pub fn add_segment(&mut self, a: DVec2, b: DVec2, kinds: [PointKind; 2], border: bool) {
        self.segs.push([a, b]);
        self.seg_kinds.push(kinds);
        self.seg_border.push(border);
    }

    /// Compute the arrangement with merge distance `tol`. At most `max_points` points
    /// (end points plus crossings) are allowed.
    pub fn build(&mut self, tol: f64, max_points: usize) -> Result<(), ArrangementError> {
        self.points.clear();
        self.edges.clear();
        self.border_only.clear();
        self.cut.clear();
        self.raw.clear();
        self.inc.clear();
        self.bbox.clear();
        let n = self.segs.len();
        // Step 1a: end points and their incidences; boxes inflated by tol.
        for (s, seg) in self.segs.iter().enumerate() {
            let kinds = self.seg_kinds[s];
            for e in 0..2 {
                let idx = self.raw.len() as u32;
                self.raw.push((seg[e], kinds[e]));
                self.inc.push((s as u32, e as f64, idx));
            }
            let lo = seg[0].min(seg[1]) - DVec2::splat(tol);
            let hi = seg[0].max(seg[1]) + DVec2::splat(tol);
            self.bbox.push([lo, hi]);
        }
        // Step 1b: all pairs (O(n^2); n is small for a pixel-sized section).
        for i in 0..n {
            let [p, p1] = self.segs[i];
            let r = p1 - p;
            let len_r = r.length();
            if len_r <= tol {
                continue;
            }
            for j in (i + 1)..n {
                // box rejection
                let (bi, bj) = (self.bbox[i], self.bbox[j]);
                if bi[1].x < bj[0].x || bj[1].x < bi[0].x || bi[1].y < bj[0].y || bj[1].y < bi[0].y
                {
                    continue;
                }
                let [q, q1] = self.segs[j];
                let w = q1 - q;
                let len_w = w.length();
                if len_w <= tol {
                    continue;
                }
                // end points of one lying on the other
                for e in 0..2 {
                    if let Some(t) = on_segment(p, r, len_r, self.segs[j][e], tol) {
                        self.inc.push((i as u32, t, (2 * j + e) as u32));
                    }
                    if let Some(u) = on_segment(q, w, len_w, self.segs[i][e], tol) {
                        self.inc.push((j as u32, u, (2 * i + e) as u32));
                    }
                }
                // proper crossing
                let denom = r.perp_dot(w);
                if denom.abs() <= tol::PARTITION_PARALLEL_SIN * len_r * len_w {
                    continue;
                }
                let qp = q - p;
                let t = qp.perp_dot(w) / denom;
                let u = qp.perp_dot(r) / denom;
                let (tt, tu) = (tol / len_r, tol / len_w);
                if t < -tt || t > 1.0 + tt || u < -tu || u > 1.0 + tu {
                    continue;
                }
                // a crossing within tol of an end point is that end point (already recorded
                // on the other segment when it lies within tol of it; record it anyway)
                let near_i = if t <= tt {
                    Some(2 * i)
                } else if t >= 1.0 - tt {
                    Some(2 * i + 1)
                } else {
                    None
                };
                let near_j = if u <= tu {
                    Some(2 * j)
                } else if u >= 1.0 - tu {
                    Some(2 * j + 1)
                } else {
                    None
                };
                let idx = match (near_i, near_j) {
                    (Some(a), _) => a as u32,
                    (None, Some(b)) => b as u32,
                    (None, None) => {
                        let kind = if self.seg_border[i] || self.seg_border[j] {
                            PointKind::Border
                        } else {
                            PointKind::Crossing
                        };
                        let idx = self.raw.len() as u32;
                        self.raw.push((p + r * t, kind));
                        idx
                    }
                };
                self.inc.push((i as u32, unit_param(t), idx));
                self.inc.push((j as u32, unit_param(u), idx));
                if self.raw.len() > max_points {
                    return Err(ArrangementError::TooManyPoints(self.raw.len()));
                }
            }
        }
        let m = self.raw.len();
        if m > max_points {
            return Err(ArrangementError::TooManyPoints(m));
        }
        // Step 2: single-linkage clusters of points closer than tol (sweep over x).
        // sort (x key, index) pairs: integer keys compare in one instruction
        self.xkeys.clear();
        self.xkeys.extend(
            self.raw
                .iter()
                .enumerate()
                .map(|(k, r)| (order_key(r.0.x), k as u32)),
        );
        self.xkeys.sort_unstable();
        self.order.clear();
        self.order.extend(self.xkeys.iter().map(|&(_, k)| k));
        let raw = &self.raw;
        self.parent.clear();
        self.parent.extend(0..m as u32);
        let tol2 = tol * tol;
        for a in 0..m {
            let i = self.order[a] as usize;
            for b in (a + 1)..m {
                let j = self.order[b] as usize;
                if raw[j].0.x - raw[i].0.x > tol {
                    break;
                }
                if (raw[j].0 - raw[i].0).length_squared() <= tol2 {
                    union(&mut self.parent, i as u32, j as u32);
                }
            }
        }
        // representative: most important kind, then lowest index
        self.best.clear();
        self.best.extend(0..m as u32);
        for i in 0..m {
            let root = find(&mut self.parent, i as u32) as usize;
            let cur = self.best[root] as usize;
            if (raw[i].1, i) < (raw[cur].1, cur) {
                self.best[root] = i as u32;
            }
        }
        self.map.clear();
        self.map.resize(m, u32::MAX);
        for i in 0..m {
            let root = find(&mut self.parent, i as u32) as usize;
            if self.map[root] == u32::MAX {
                self.map[root] = self.points.len() as u32;
                self.points.push(raw[self.best[root] as usize].0);
            }
            self.map[i] = self.map[root];
        }
        // Step 3: cut every segment at its incidences, in parameter order.
        // Step 3a: group the incidences by segment (counting sort: O(n + incidences)).
        self.start.clear();
        self.start.resize(n + 1, 0);
        for &(s, _, _) in &self.inc {
            self.start[s as usize + 1] += 1;
        }
        for s in 0..n {
            self.start[s + 1] += self.start[s];
        }
        self.fill.clear();
        self.fill.extend_from_slice(&self.start[..n]);
        self.grouped.clear();
        self.grouped.resize(self.inc.len(), (0, 0));
        for &(s, t, idx) in &self.inc {
            let slot = &mut self.fill[s as usize];
            // parameters are in [0, 1] and never -0.0 (unit_param): their bits sort like values
            self.grouped[*slot] = (t.to_bits(), idx);
            *slot += 1;
        }
        for s in 0..n {
            let (lo, hi) = (self.start[s], self.start[s + 1]);
            // Step 3b: order one segment's incidences by (parameter, point): a segment has
            // few of them (two end points and its crossings), so insertion sort.
            let g = &mut self.grouped[lo..hi];
            for a in 1..g.len() {
                let mut b = a;
                while b > 0 && g[b - 1] > g[b] {
                    g.swap(b - 1, b);
                    b -= 1;
                }
            }
            // Step 3c: consecutive distinct cluster representatives are the pieces.
            let border = self.seg_border[s];
            let mut prev = u32::MAX;
            for &(_, idx) in g.iter() {
                let o = self.map[idx as usize];
                if o != prev {
                    if prev != u32::MAX {
                        let (a, b) = (prev.min(o), prev.max(o));
                        self.cut.push(((u64::from(a) << 32) | u64::from(b), border));
                    }
                    prev = o;
                }
            }
        }
        // sort (packed pairs compare as integers); duplicates merge, border-only if all
        // copies are
        self.cut.sort_unstable();
        for &(key, border) in &self.cut {
            let e = [(key >> 32) as u32, key as u32];
            if self.edges.last() == Some(&e) {
                let last = self.border_only.len() - 1;
                self.border_only[last] &= border;
            } else {
                self.edges.push(e);
                self.border_only.push(border);
            }
        }
        Ok(())
    }
}

/// Parameter of `x` on the segment `p + t r` if `x` lies within `tol` of it.
fn on_segment(p: DVec2, r: DVec2, len_r: f64, x: DVec2, tol: f64) -> Option<f64> {
    let d = x - p;
    let t = d.dot(r) / (len_r * len_r);
    let tt = tol / len_r;
    if t < -tt || t > 1.0 + tt {
        return None;
    }
    if (d.perp_dot(r) / len_r).abs() > tol {
        return None;
    }
    Some(unit_param(t))
}

/// A key whose unsigned order is the total order of `x` (`f64::total_cmp`).
fn order_key(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 { !b } else { b | (1 << 63) }
}

/// `t` clamped to [0, 1] and never -0.0, so that its bits sort like its value.
fn unit_param(t: f64) -> f64 {
    t.clamp(0.0, 1.0) + 0.0
}

/// Root of `i` with path halving (bounded by the tree height).
fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let g = parent[parent[i as usize] as usize];
        parent[i as usize] = g;
        i = g;
    }
    i
}

/// Merge the clusters of `a` and `b`; the lower root index becomes the root.
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi as usize] = lo;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(segs: &[[DVec2; 2]]) -> Arrangement {
        let mut a = Arrangement::new();
        for s in segs {
            a.add_segment(s[0], s[1], [PointKind::FacetVertex; 2], false);
        }
        a.build(1e-10, 1 << 20).unwrap();
        a
    }

    fn v(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    #[test]
    fn two_crossing_segments_give_four_pieces() {
        let a = build(&[[v(-1.0, 0.0), v(1.0, 0.0)], [v(0.0, -1.0), v(0.0, 1.0)]]);
        assert_eq!(a.points.len(), 5);
        assert_eq!(a.edges.len(), 4);
        let c = a.points.iter().position(|p| p.length() < 1e-15).unwrap() as u32;
        assert!(a.edges.iter().all(|e| e[0] == c || e[1] == c));
    }

    #[test]
    fn t_junction_splits_the_through_segment() {
        let a = build(&[[v(-1.0, 0.0), v(1.0, 0.0)], [v(0.25, 0.0), v(0.25, 1.0)]]);
        assert_eq!(a.points.len(), 4);
        assert_eq!(a.edges.len(), 3);
    }

    #[test]
    fn coincident_and_overlapping_segments_are_deduplicated() {
        let a = build(&[
            [v(0.0, 0.0), v(1.0, 0.0)],
            [v(1.0, 0.0), v(0.0, 0.0)],
            [v(0.5, 1e-12), v(2.0, 0.0)],
        ]);
        // points 0, 0.5, 1, 2 on one line -> three pieces
        assert_eq!(a.points.len(), 4);
        assert_eq!(a.edges.len(), 3);
    }

    #[test]
    fn pencil_through_one_point_merges_to_one_centre() {
        let mut segs = Vec::new();
        for k in 0..40 {
            let ang = k as f64 * std::f64::consts::PI / 40.0 + 0.01;
            let d = v(ang.cos(), ang.sin());
            segs.push([v(0.1, 0.2) - d, v(0.1, 0.2) + d]);
        }
        let a = build(&segs);
        // 80 end points plus one merged centre, 80 pieces
        assert_eq!(a.points.len(), 81);
        assert_eq!(a.edges.len(), 80);
    }

    #[test]
    fn border_only_marks_pieces_no_other_segment_runs_along() {
        let mut a = Arrangement::new();
        let sq = [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)];
        for k in 0..4 {
            a.add_segment(sq[k], sq[(k + 1) % 4], [PointKind::SectionVertex; 2], true);
        }
        // along the bottom edge from 0.5 to 1, and across the square
        a.add_segment(v(0.5, 0.0), v(1.0, 0.0), [PointKind::Border; 2], false);
        a.add_segment(v(0.0, 0.5), v(1.0, 0.5), [PointKind::Border; 2], false);
        a.build(1e-10, 100).unwrap();
        assert_eq!(a.edges.len(), 8);
        let inner: Vec<bool> = a.border_only.iter().map(|b| !b).collect();
        assert_eq!(inner.iter().filter(|x| **x).count(), 2);
        for (e, b) in a.edges.iter().zip(&a.border_only) {
            let (p, q) = (a.points[e[0] as usize], a.points[e[1] as usize]);
            let on_piece =
                (p.y == 0.0 && q.y == 0.0 && p.x.min(q.x) >= 0.5) || (p.y == 0.5 && q.y == 0.5);
            assert_eq!(!*b, on_piece, "{p:?} {q:?}");
        }
    }

    #[test]
    fn order_key_sorts_like_total_cmp() {
        let xs = [
            f64::NEG_INFINITY,
            -1e300,
            -1.5,
            -f64::MIN_POSITIVE,
            -0.0,
            0.0,
            5e-324,
            1.0,
            1.0 + f64::EPSILON,
            1e300,
            f64::INFINITY,
        ];
        for a in xs {
            for b in xs {
                assert_eq!(order_key(a).cmp(&order_key(b)), a.total_cmp(&b), "{a} {b}");
            }
        }
    }

    #[test]
    fn budget_is_enforced() {
        let mut a = Arrangement::new();
        for k in 0..10 {
            let x = k as f64 / 10.0;
            a.add_segment(
                v(x, -1.0),
                v(x + 0.05, 1.0),
                [PointKind::FacetVertex; 2],
                false,
            );
            a.add_segment(
                v(-1.0, x),
                v(1.0, x + 0.05),
                [PointKind::FacetVertex; 2],
                false,
            );
        }
        assert_eq!(a.build(1e-10, 50), Err(ArrangementError::TooManyPoints(51)));
    }
}
