//! SAH KD-tree construction in O(N log N) after Wald & Havran 2006.
//!
//! Each node carries, per axis, the sorted list of split events of its triangles' *clipped*
//! bounds (the bounds of the triangle polygon clipped to the node box: "perfect splits"). A
//! triangle flat in an axis gives one planar event there, else a start and an end event. One
//! sweep per axis evaluates the SAH at every candidate plane in linear time; after the split,
//! triangles wholly on one side keep their events (order is preserved by a stable filter), and
//! only the straddling ones are clipped to both children, their new events sorted and merged.
//!
//! Nodes with more than `BIN_MIN_TRIS` triangles skip the event lists: a binned SAH (32 bins
//! per axis over the triangles' clipped bounds) picks their plane in linear time, and the
//! exact sweep starts from one sort of each small node's events. This is what makes the
//! build O(N log N) with a small constant: the upper levels never sort or merge events.

use super::{KdParams, Node};
use beams::Aabb;
use glam::DVec3;

/// Subtrees above this depth are built in parallel (2^4 = 16 tasks at most)...
const PAR_DEPTH: usize = 4;
/// ...when the node holds at least this many triangles (smaller ones are not worth a task).
const PAR_MIN_TRIS: usize = 20_000;

/// Event kinds, in the order they sort at equal positions.
const END: u8 = 0;
const PLANAR: u8 = 1;
const START: u8 = 2;

#[derive(Clone, Copy, Debug)]
struct Event {
    pos: f64,
    tri: u32,
    kind: u8,
}

/// The event order (position, then kind, then triangle) as one integer, so sorting compares
/// without branches: the position's bits mapped to an unsigned key in `f64::total_cmp` order.
#[inline]
fn ev_key(e: &Event) -> u128 {
    let b = e.pos.to_bits();
    let pos = if b >> 63 == 1 { !b } else { b | (1 << 63) };
    ((pos as u128) << 64) | ((e.kind as u128) << 32) | e.tri as u128
}

/// Side of a triangle with respect to the chosen split.
const BOTH: u8 = 0;
const LEFT: u8 = 1;
const RIGHT: u8 = 2;

pub(crate) struct Built {
    pub nodes: Vec<Node>,
    pub prims: Vec<u32>,
    pub max_depth: usize,
}

struct Builder<'a> {
    tris: &'a [[DVec3; 3]],
    params: &'a KdParams,
    max_depth: usize,
    side: Vec<u8>,
    nodes: Vec<Node>,
    prims: Vec<u32>,
    /// Event lists of finished subtrees, kept for reuse (no allocation per node).
    pool: Vec<Vec<Event>>,
    /// Per-split scratch: straddling triangles and their new events for each child.
    straddlers: Vec<u32>,
    new_left: [Vec<Event>; 3],
    new_right: [Vec<Event>; 3],
}

/// The depth limit for `n` triangles: `8 + 1.3 log2 n`, capped so the traversal stack fits.
pub(crate) fn depth_limit(n: usize, params: &KdParams) -> usize {
    if let Some(d) = params.max_depth {
        return d.min(super::MAX_DEPTH_CAP);
    }
    let d = 8.0 + 1.3 * (n.max(1) as f64).log2();
    (d.round() as usize).min(super::MAX_DEPTH_CAP)
}

/// Builds over `tris` (already resolved to corner positions) inside `bounds`; triangles with
/// non-finite corners are left out.
pub(crate) fn build(tris: &[[DVec3; 3]], bounds: Aabb, params: &KdParams) -> Built {
    let usable: Vec<u32> = (0..tris.len() as u32)
        .filter(|&i| tris[i as usize].iter().all(|p| p.is_finite()))
        .collect();
    let max_depth = depth_limit(usable.len(), params);
    let mut b = Builder {
        tris,
        params,
        max_depth,
        side: vec![BOTH; tris.len()],
        nodes: Vec::new(),
        prims: Vec::new(),
        pool: Vec::new(),
        straddlers: Vec::new(),
        new_left: Default::default(),
        new_right: Default::default(),
    };
    if usable.is_empty() || bounds.is_empty() {
        b.nodes.push(Node::leaf(0, 0));
        return Built {
            nodes: b.nodes,
            prims: b.prims,
            max_depth,
        };
    }
    let refs: Vec<TriRef> = usable
        .iter()
        .map(|&t| TriRef {
            tri: t,
            cb: clip_bounds(&tris[t as usize], &bounds),
        })
        .collect();
    b.recurse_binned(bounds, refs, 0);
    Built {
        nodes: b.nodes,
        prims: b.prims,
        max_depth,
    }
}

fn push_events(events: &mut [Vec<Event>; 3], tri: u32, cb: &Aabb) {
    for (k, ev) in events.iter_mut().enumerate() {
        // `+ 0.0` turns -0.0 into +0.0 so equal positions sort together.
        let lo = cb.min[k] + 0.0;
        let hi = cb.max[k] + 0.0;
        if lo == hi {
            ev.push(Event {
                pos: lo,
                tri,
                kind: PLANAR,
            });
        } else {
            ev.push(Event {
                pos: lo,
                tri,
                kind: START,
            });
            ev.push(Event {
                pos: hi,
                tri,
                kind: END,
            });
        }
    }
}

/// A triangle of a node in the binned upper levels, with its bounds clipped to the node box.
#[derive(Clone, Copy, Debug)]
struct TriRef {
    tri: u32,
    cb: Aabb,
}

/// Bins per axis of the binned SAH (upper levels): 32 candidate planes per axis cost within a
/// few per cent of the exact sweep on SAH-built trees (Wald 2007, Shevtsov et al. 2007).
const BINS: usize = 32;
/// Nodes with more triangles than this choose their split from [`BINS`] bins per axis, in
/// linear time without sorted event lists; smaller nodes get their events sorted once and
/// continue with the exact sweep (perfect splits, planar triangles, tight empty cut-offs).
/// (Round 3: 16 with one bin per triangle below 32 built the 10^5 soup with 5 % fewer
/// instructions, but grew the 10^5 terrain's tree from 423 k to 571 k nodes and made its
/// rays slower; kept at 32.)
const BIN_MIN_TRIS: usize = 32;

/// The best split of a node: axis, plane, whether planar triangles go below, and its cost.
#[derive(Clone, Copy, Debug)]
struct Split {
    axis: usize,
    pos: f64,
    planar_left: bool,
    cost: f64,
}

impl<'a> Builder<'a> {
    fn recurse(&mut self, bx: Aabb, events: [Vec<Event>; 3], n: usize, depth: usize) -> u32 {
        let id = self.nodes.len() as u32;
        let split = if depth >= self.max_depth || n == 0 {
            None
        } else {
            self.find_split(&bx, &events, n)
        };
        let Some(s) = split.filter(|s| s.cost < self.params.intersection_cost * n as f64) else {
            self.make_leaf(&events[0]);
            self.recycle(events);
            return id;
        };
        // Placeholder; the above child index is patched after the below subtree is built.
        self.nodes.push(Node::inner(s.axis, s.pos, 0));
        let (lb, rb) = bx.split(s.axis, s.pos);
        let (lev, rev, nl, nr) = self.distribute(events, &s, &lb, &rb);
        let above = if depth < PAR_DEPTH && nl + nr >= PAR_MIN_TRIS {
            // Upper levels: build both subtrees in parallel into their own arrays, then
            // append them in a fixed order (the result does not depend on the thread count).
            let mut lbuild = self.child();
            let mut rbuild = self.child();
            rayon::join(
                || lbuild.recurse(lb, lev, nl, depth + 1),
                || rbuild.recurse(rb, rev, nr, depth + 1),
            );
            self.append(lbuild);
            let above = self.nodes.len() as u32;
            self.append(rbuild);
            above
        } else {
            let below = self.recurse(lb, lev, nl, depth + 1);
            debug_assert_eq!(below, id + 1);
            self.recurse(rb, rev, nr, depth + 1)
        };
        self.nodes[id as usize] = Node::inner(s.axis, s.pos, above);
        id
    }

    /// Upper levels: binned SAH over the node's triangle refs; hands over to the exact event
    /// sweep ([`Builder::recurse`]) when the node is small, at the depth limit, or when no
    /// binned plane beats a leaf (the exact sweep then decides).
    fn recurse_binned(&mut self, bx: Aabb, refs: Vec<TriRef>, depth: usize) -> u32 {
        let n = refs.len();
        let split = if n <= BIN_MIN_TRIS || depth >= self.max_depth {
            None
        } else {
            self.find_split_binned(&bx, &refs)
        };
        let Some(s) = split.filter(|s| s.cost < self.params.intersection_cost * n as f64) else {
            // Step 1: the node's events, sorted once; the exact sweep takes over.
            let mut events: [Vec<Event>; 3] =
                [self.take_list(), self.take_list(), self.take_list()];
            for r in &refs {
                push_events(&mut events, r.tri, &r.cb);
            }
            for e in events.iter_mut() {
                e.sort_unstable_by_key(ev_key);
            }
            return self.recurse(bx, events, n, depth);
        };
        let id = self.nodes.len() as u32;
        self.nodes.push(Node::inner(s.axis, s.pos, 0));
        let (lb, rb) = bx.split(s.axis, s.pos);
        // Step 2: distribute; straddlers are clipped to each child (as in the exact path).
        let (k, p) = (s.axis, s.pos);
        let mut lrefs = Vec::with_capacity(n / 2 + n / 8);
        let mut rrefs = Vec::with_capacity(n / 2 + n / 8);
        for r in refs {
            if r.cb.max[k] <= p {
                lrefs.push(r); // includes a triangle lying in the plane: below
            } else if r.cb.min[k] >= p {
                rrefs.push(r);
            } else {
                let tri = &self.tris[r.tri as usize];
                lrefs.push(TriRef {
                    tri: r.tri,
                    cb: clip_bounds(tri, &lb),
                });
                rrefs.push(TriRef {
                    tri: r.tri,
                    cb: clip_bounds(tri, &rb),
                });
            }
        }
        let above = if depth < PAR_DEPTH && n >= PAR_MIN_TRIS {
            let mut lbuild = self.child();
            let mut rbuild = self.child();
            rayon::join(
                || lbuild.recurse_binned(lb, lrefs, depth + 1),
                || rbuild.recurse_binned(rb, rrefs, depth + 1),
            );
            self.append(lbuild);
            let above = self.nodes.len() as u32;
            self.append(rbuild);
            above
        } else {
            let below = self.recurse_binned(lb, lrefs, depth + 1);
            debug_assert_eq!(below, id + 1);
            self.recurse_binned(rb, rrefs, depth + 1)
        };
        self.nodes[id as usize] = Node::inner(s.axis, s.pos, above);
        id
    }

    /// Binned SAH: per axis, counts of clipped-bound starts and ends in [`BINS`] equal bins,
    /// costs at the `BINS - 1` inner bin boundaries (same cost model as the exact sweep).
    fn find_split_binned(&self, bx: &Aabb, refs: &[TriRef]) -> Option<Split> {
        let sa = bx.surface_area();
        if !(sa > 0.0 && sa.is_finite()) {
            return None;
        }
        let inv_sa = 1.0 / sa;
        let ext = bx.extent();
        let prm = self.params;
        let n = refs.len();
        let mut best: Option<Split> = None;
        for k in 0..3 {
            let (lo, hi) = (bx.min[k], bx.max[k]);
            if lo >= hi || !(hi - lo).is_finite() {
                continue;
            }
            // Step 1: bin the starts and ends.
            let scale = BINS as f64 / (hi - lo);
            // Clamped in floating point first (a NaN becomes 0), so the conversion is the
            // plain truncation; same bins as `((x - lo) * scale) as usize).min(BINS - 1)`.
            let bin = |x: f64| {
                let b = ((x - lo) * scale).max(0.0).min((BINS - 1) as f64);
                // SAFETY: `b` is finite and in [0, BINS - 1].
                unsafe { b.to_int_unchecked::<u32>() as usize }
            };
            let mut starts = [0u32; BINS];
            let mut ends = [0u32; BINS];
            for r in refs {
                starts[bin(r.cb.min[k])] += 1;
                ends[bin(r.cb.max[k])] += 1;
            }
            // Step 2: sweep the inner bin boundaries.
            let (e1, e2) = (ext[(k + 1) % 3], ext[(k + 2) % 3]);
            let cap = 2.0 * e1 * e2;
            let perim = 2.0 * (e1 + e2);
            let (mut nl, mut nr) = (0usize, n);
            for b in 1..BINS {
                nl += starts[b - 1] as usize;
                nr -= ends[b - 1] as usize;
                let p = lo + (hi - lo) * (b as f64 / BINS as f64);
                if !(lo < p && p < hi) {
                    continue;
                }
                let pl = (cap + perim * (p - lo)) * inv_sa;
                let pr = (cap + perim * (hi - p)) * inv_sa;
                let lambda = if nl == 0 || nr == 0 {
                    prm.empty_bonus
                } else {
                    1.0
                };
                let c = lambda
                    * (prm.traversal_cost
                        + prm.intersection_cost * (pl * nl as f64 + pr * nr as f64));
                if best.is_none_or(|s| c < s.cost) {
                    best = Some(Split {
                        axis: k,
                        pos: p,
                        planar_left: true,
                        cost: c,
                    });
                }
            }
        }
        best
    }

    /// An empty builder for a subtree (own node, prim and scratch arrays).
    fn child(&self) -> Builder<'a> {
        Builder {
            tris: self.tris,
            params: self.params,
            max_depth: self.max_depth,
            side: vec![BOTH; self.tris.len()],
            nodes: Vec::new(),
            prims: Vec::new(),
            pool: Vec::new(),
            straddlers: Vec::new(),
            new_left: Default::default(),
            new_right: Default::default(),
        }
    }

    /// Appends a subtree built by [`Builder::child`], shifting its indices.
    fn append(&mut self, sub: Builder<'a>) {
        let node_base = self.nodes.len() as u32;
        let prim_base = self.prims.len() as u32;
        self.nodes
            .extend(sub.nodes.iter().map(|n| n.shifted(node_base, prim_base)));
        self.prims.extend_from_slice(&sub.prims);
    }

    /// Keeps a finished node's event lists for reuse.
    fn recycle(&mut self, events: [Vec<Event>; 3]) {
        for mut e in events {
            e.clear();
            self.pool.push(e);
        }
    }

    /// An empty event list, reused when one is pooled.
    fn take_list(&mut self) -> Vec<Event> {
        self.pool.pop().unwrap_or_default()
    }

    fn make_leaf(&mut self, ev0: &[Event]) {
        let start = self.prims.len();
        // Every triangle has exactly one START or PLANAR event per axis.
        self.prims
            .extend(ev0.iter().filter(|e| e.kind != END).map(|e| e.tri));
        self.prims[start..].sort_unstable();
        let count = self.prims.len() - start;
        self.nodes.push(Node::leaf(start as u32, count as u32));
    }

    /// SAH sweep over every axis's events (Wald & Havran's algorithm 4).
    fn find_split(&self, bx: &Aabb, events: &[Vec<Event>; 3], n: usize) -> Option<Split> {
        let sa = bx.surface_area();
        if !(sa > 0.0 && sa.is_finite()) {
            return None;
        }
        let inv_sa = 1.0 / sa;
        let ext = bx.extent();
        let prm = self.params;
        let mut best: Option<Split> = None;
        for (k, ev) in events.iter().enumerate() {
            let (lo, hi) = (bx.min[k], bx.max[k]);
            if lo >= hi {
                continue; // flat in k: no plane can separate anything
            }
            // Child surface areas are affine in the plane position.
            let (e1, e2) = (ext[(k + 1) % 3], ext[(k + 2) % 3]);
            let cap = 2.0 * e1 * e2;
            let perim = 2.0 * (e1 + e2);
            let (mut nl, mut nr) = (0usize, n);
            let mut i = 0;
            while i < ev.len() {
                // Step 1: count the events at this plane by kind.
                let p = ev[i].pos;
                // (Indexed by kind: END, PLANAR, START; no data-dependent branch.)
                let mut cnt = [0usize; 3];
                while i < ev.len() && ev[i].pos == p {
                    cnt[ev[i].kind as usize] += 1;
                    i += 1;
                }
                let [pe, pp, ps] = cnt;
                // Step 2: triangles ending or lying here leave the right side.
                nr -= pe + pp;
                // Step 3: cost of the plane, planar triangles on either side. A plane on the
                // box face only helps to cut planar triangles off into a flat cell.
                let at_lo = p <= lo;
                let at_hi = p >= hi;
                if !((at_lo || at_hi) && pp == 0) {
                    let pl = (cap + perim * (p - lo)) * inv_sa;
                    let pr = (cap + perim * (hi - p)) * inv_sa;
                    let cost = |nl: usize, nr: usize| {
                        // Empty-space bonus only for an empty child of nonzero volume
                        // (Havran: an empty flat cell cuts nothing off).
                        let bonus = (nl == 0 && p > lo) || (nr == 0 && p < hi);
                        let lambda = if bonus { prm.empty_bonus } else { 1.0 };
                        lambda
                            * (prm.traversal_cost
                                + prm.intersection_cost * (pl * nl as f64 + pr * nr as f64))
                    };
                    let (planar_left, c) = if at_lo {
                        (true, cost(nl + pp, nr))
                    } else if at_hi {
                        (false, cost(nl, nr + pp))
                    } else if pp == 0 {
                        (true, cost(nl, nr)) // the common case: nothing in the plane
                    } else {
                        let cl = cost(nl + pp, nr);
                        let cr = cost(nl, nr + pp);
                        if cl <= cr { (true, cl) } else { (false, cr) }
                    };
                    if best.is_none_or(|b| c < b.cost) {
                        best = Some(Split {
                            axis: k,
                            pos: p,
                            planar_left,
                            cost: c,
                        });
                    }
                }
                // Step 4: triangles starting or lying here join the left side.
                nl += ps + pp;
            }
        }
        best
    }

    /// Splits the events among the children; straddling triangles are clipped to each child.
    fn distribute(
        &mut self,
        events: [Vec<Event>; 3],
        s: &Split,
        lb: &Aabb,
        rb: &Aabb,
    ) -> ([Vec<Event>; 3], [Vec<Event>; 3], usize, usize) {
        let k = s.axis;
        let p = s.pos;
        // Step 1: classify in one pass over axis k (every triangle of the node has a PLANAR
        // event there, or a START before its END since the list is sorted).
        for e in &events[k] {
            let t = e.tri as usize;
            match e.kind {
                START => self.side[t] = if e.pos >= p { RIGHT } else { BOTH },
                END => {
                    if e.pos <= p {
                        self.side[t] = LEFT;
                    }
                }
                _ => {
                    self.side[t] = if e.pos < p || (e.pos == p && s.planar_left) {
                        LEFT
                    } else {
                        RIGHT
                    }
                }
            }
        }
        // Step 2: count and collect straddlers (one START event each on axis k).
        let mut straddlers = std::mem::take(&mut self.straddlers);
        straddlers.clear();
        let (mut nl, mut nr) = (0, 0);
        for e in &events[k] {
            if e.kind == END {
                continue;
            }
            match self.side[e.tri as usize] {
                LEFT => nl += 1,
                RIGHT => nr += 1,
                _ => {
                    nl += 1;
                    nr += 1;
                    straddlers.push(e.tri);
                }
            }
        }
        // Step 3: stable filter of the one-sided triangles' events: the left ones compacted in
        // place in the node's own list, the right ones copied out.
        let mut lev = events;
        let mut rev: [Vec<Event>; 3] = [self.take_list(), self.take_list(), self.take_list()];
        for (l, r) in lev.iter_mut().zip(rev.iter_mut()) {
            r.reserve(l.len() / 2 + 2 * straddlers.len());
            let mut w = 0;
            for i in 0..l.len() {
                let e = l[i];
                match self.side[e.tri as usize] {
                    LEFT => {
                        l[w] = e;
                        w += 1;
                    }
                    RIGHT => r.push(e),
                    _ => {}
                }
            }
            l.truncate(w);
        }
        // Step 4: new events of the straddlers clipped to each child, sorted, merged in.
        if !straddlers.is_empty() {
            let mut nlev = std::mem::take(&mut self.new_left);
            let mut nrev = std::mem::take(&mut self.new_right);
            for e in nlev.iter_mut().chain(nrev.iter_mut()) {
                e.clear();
            }
            for &t in &straddlers {
                let tri = &self.tris[t as usize];
                push_events(&mut nlev, t, &clip_bounds(tri, lb));
                push_events(&mut nrev, t, &clip_bounds(tri, rb));
            }
            for j in 0..3 {
                nlev[j].sort_unstable_by_key(ev_key);
                nrev[j].sort_unstable_by_key(ev_key);
                merge_into(&mut lev[j], &nlev[j]);
                merge_into(&mut rev[j], &nrev[j]);
            }
            // Hand the scratch lists back for the next split.
            self.new_left = nlev;
            self.new_right = nrev;
        }
        self.straddlers = straddlers;
        (lev, rev, nl, nr)
    }
}

/// Merges the sorted `b` into the sorted `a` in place, from the back (no two events are equal:
/// a triangle is in only one of the lists).
fn merge_into(a: &mut Vec<Event>, b: &[Event]) {
    let (n, m) = (a.len(), b.len());
    if m == 0 {
        return;
    }
    a.resize(n + m, b[0]);
    let (mut i, mut j) = (n, m);
    for k in (0..n + m).rev() {
        if j == 0 {
            break; // the rest of `a` is in place
        }
        if i > 0 && ev_key(&a[i - 1]) > ev_key(&b[j - 1]) {
            a[k] = a[i - 1];
            i -= 1;
        } else {
            a[k] = b[j - 1];
            j -= 1;
        }
    }
}

/// Bounds of the triangle clipped to the closed box `bx` (Sutherland-Hodgman against the six
/// planes; points on a plane are set exactly onto it), always inside `bx`. If rounding empties
/// the polygon, falls back on the triangle's box intersected with `bx`, so a triangle that
/// straddles a plane is never lost.
pub(crate) fn clip_bounds(tri: &[DVec3; 3], bx: &Aabb) -> Aabb {
    let tb = Aabb::from_points(tri);
    let fallback = Aabb::new(tb.min.max(bx.min), tb.max.min(bx.max));
    // Fast path: the triangle is inside the box.
    if bx.min.cmple(tb.min).all() && tb.max.cmple(bx.max).all() {
        return tb;
    }
    let mut poly = [DVec3::ZERO; 9];
    let mut tmp = [DVec3::ZERO; 9];
    poly[..3].copy_from_slice(tri);
    let mut n = 3;
    for k in 0..3 {
        for (plane, keep_above) in [(bx.min[k], true), (bx.max[k], false)] {
            // A plane the triangle lies wholly inside of keeps every vertex: skip it (the
            // clipped polygon is inside the triangle's bounds).
            if (keep_above && tb.min[k] >= plane) || (!keep_above && tb.max[k] <= plane) {
                continue;
            }
            let inside = |p: &DVec3| {
                if keep_above {
                    p[k] >= plane
                } else {
                    p[k] <= plane
                }
            };
            let mut m = 0;
            let mut b = poly[0];
            for i in 0..n {
                // Edge a -> b, b the next vertex cyclically (no modulo).
                let a = b;
                b = if i + 1 < n { poly[i + 1] } else { poly[0] };
                let (ia, ib) = (inside(&a), inside(&b));
                if ia {
                    tmp[m] = a;
                    m += 1;
                }
                if ia != ib {
                    // Edge crosses the plane: the crossing point, snapped onto the plane.
                    let s = (plane - a[k]) / (b[k] - a[k]);
                    let mut q = a + s * (b - a);
                    q[k] = plane;
                    tmp[m] = q;
                    m += 1;
                }
            }
            n = m;
            std::mem::swap(&mut poly, &mut tmp);
            if n == 0 {
                return fallback;
            }
        }
    }
    let mut cb = Aabb::EMPTY;
    for p in &poly[..n] {
        cb = cb.grow(*p);
    }
    // Rounding of the interpolation may leave a coordinate a hair outside: clamp.
    Aabb::new(cb.min.max(bx.min), cb.max.min(bx.max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_bounds_of_a_straddling_triangle() {
        let tri = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(4.0, 0.0, 0.0),
            DVec3::new(0.0, 4.0, 0.0),
        ];
        let bx = Aabb::new(DVec3::new(2.0, 0.0, -1.0), DVec3::new(5.0, 5.0, 1.0));
        let cb = clip_bounds(&tri, &bx);
        // The part with x >= 2 is the triangle (2,0), (4,0), (2,2).
        assert_eq!(cb.min, DVec3::new(2.0, 0.0, 0.0));
        assert_eq!(cb.max, DVec3::new(4.0, 2.0, 0.0));
        // Inside: unchanged.
        let big = Aabb::new(DVec3::splat(-10.0), DVec3::splat(10.0));
        assert_eq!(clip_bounds(&tri, &big), Aabb::from_points(&tri));
    }

    #[test]
    fn event_key_orders_by_position_kind_triangle() {
        // Reference: the lexicographic order on (position by total_cmp, kind, triangle).
        let lex = |a: &Event, b: &Event| {
            a.pos
                .total_cmp(&b.pos)
                .then(a.kind.cmp(&b.kind))
                .then(a.tri.cmp(&b.tri))
        };
        let pos = [
            -f64::INFINITY,
            -1e300,
            -2.5,
            -1.0,
            -f64::MIN_POSITIVE,
            0.0,
            f64::MIN_POSITIVE,
            1e-300,
            1.0,
            1.0 + f64::EPSILON,
            3.0,
            f64::MAX,
            f64::INFINITY,
        ];
        let mut evs = Vec::new();
        for &p in &pos {
            for kind in [END, PLANAR, START] {
                for tri in [0, 1, 7, u32::MAX] {
                    evs.push(Event { pos: p, tri, kind });
                }
            }
        }
        for a in &evs {
            for b in &evs {
                assert_eq!(ev_key(a).cmp(&ev_key(b)), lex(a, b), "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn binned_split_separates_two_clusters() {
        // 200 small triangles near x = 0.1 and 200 near x = 0.9 in the unit cube: the binned
        // SAH must cut on x between the clusters (brute reference: every ref on one side).
        let mut tris = Vec::new();
        for i in 0..400 {
            let x = if i < 200 { 0.1 } else { 0.9 };
            let y = (i % 20) as f64 / 20.0;
            let z = (i / 20 % 10) as f64 / 10.0;
            let o = DVec3::new(x, y, z);
            tris.push([
                o,
                o + DVec3::new(0.01, 0.0, 0.0),
                o + DVec3::new(0.0, 0.02, 0.02),
            ]);
        }
        let bx = Aabb::new(DVec3::ZERO, DVec3::ONE);
        let refs: Vec<TriRef> = (0..tris.len() as u32)
            .map(|t| TriRef {
                tri: t,
                cb: clip_bounds(&tris[t as usize], &bx),
            })
            .collect();
        let params = KdParams::default();
        let b = Builder {
            tris: &tris,
            params: &params,
            max_depth: 20,
            side: Vec::new(),
            nodes: Vec::new(),
            prims: Vec::new(),
            pool: Vec::new(),
            straddlers: Vec::new(),
            new_left: Default::default(),
            new_right: Default::default(),
        };
        let s = b.find_split_binned(&bx, &refs).expect("a split");
        assert_eq!(s.axis, 0);
        assert!(s.pos > 0.11 && s.pos < 0.9, "{s:?}");
        let left = refs.iter().filter(|r| r.cb.max.x <= s.pos).count();
        let right = refs.iter().filter(|r| r.cb.min.x >= s.pos).count();
        assert_eq!((left, right), (200, 200));
        // And it beats a leaf by far.
        assert!(s.cost < 0.75 * params.intersection_cost * refs.len() as f64);
    }

    #[test]
    fn merge_keeps_order() {
        let e = |pos: f64, kind: u8, tri: u32| Event { pos, tri, kind };
        let a = vec![e(0.0, START, 0), e(1.0, END, 0), e(3.0, PLANAR, 2)];
        let b = vec![
            e(-1.0, START, 1),
            e(1.0, START, 1),
            e(2.0, END, 1),
            e(4.0, END, 3),
        ];
        let mut want: Vec<Event> = a.iter().chain(&b).copied().collect();
        want.sort_unstable_by_key(ev_key);
        let mut m = a.clone();
        merge_into(&mut m, &b);
        assert_eq!(m.len(), 7);
        for (x, y) in m.iter().zip(&want) {
            assert_eq!(ev_key(x), ev_key(y));
        }
        let mut only_b = Vec::new();
        merge_into(&mut only_b, &b);
        assert_eq!(only_b.len(), b.len());
    }

    /// The clipping of [`clip_bounds`] without its shortcuts (no fast path, every plane).
    fn clip_bounds_reference(tri: &[DVec3; 3], bx: &Aabb) -> Aabb {
        let mut poly: Vec<DVec3> = tri.to_vec();
        for k in 0..3 {
            for (plane, keep_above) in [(bx.min[k], true), (bx.max[k], false)] {
                let inside = |p: &DVec3| {
                    if keep_above {
                        p[k] >= plane
                    } else {
                        p[k] <= plane
                    }
                };
                let mut out = Vec::new();
                for i in 0..poly.len() {
                    let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                    if inside(&a) {
                        out.push(a);
                    }
                    if inside(&a) != inside(&b) {
                        let s = (plane - a[k]) / (b[k] - a[k]);
                        let mut q = a + s * (b - a);
                        q[k] = plane;
                        out.push(q);
                    }
                }
                poly = out;
            }
        }
        let cb = poly.iter().fold(Aabb::EMPTY, |b, p| b.grow(*p));
        Aabb::new(cb.min.max(bx.min), cb.max.min(bx.max))
    }

    #[test]
    fn clip_bounds_matches_the_plain_clipping() {
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let bx = Aabb::new(DVec3::new(0.3, 0.25, 0.4), DVec3::new(0.7, 0.8, 0.6));
        let (mut cut, mut empty) = (0, 0);
        for _ in 0..20_000 {
            let tri = [
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
            ];
            let want = clip_bounds_reference(&tri, &bx);
            let got = clip_bounds(&tri, &bx);
            if want.is_empty() {
                // No part inside: the fallback is the bounds' overlap, inside the box.
                empty += 1;
                assert!(bx.min.cmple(got.min).all() && got.max.cmple(bx.max).all());
                continue;
            }
            cut += 1;
            // Skipped planes keep every vertex, so only rounding of crossing points differs.
            let d = (got.min - want.min).abs().max((got.max - want.max).abs());
            assert!(d.max_element() <= 1e-15, "{tri:?}: {got:?} vs {want:?}");
        }
        assert!(cut > 5000 && empty > 1000, "{cut} {empty}");
    }

    #[test]
    fn binned_split_of_a_small_node_separates_clusters() {
        // 12 triangles: 6 near x = 0 and 6 near x = 2.
        let mut tris = Vec::new();
        for i in 0..12 {
            let x = if i < 6 { 0.0 } else { 2.0 };
            let o = DVec3::new(x, 0.1 + 0.13 * (i % 6) as f64, 0.5);
            tris.push([
                o,
                o + DVec3::new(0.02, 0.0, 0.0),
                o + DVec3::new(0.0, 0.05, 0.1),
            ]);
        }
        // The node box is the triangles' bounds (no empty space to cut off).
        let bx = tris
            .iter()
            .fold(Aabb::EMPTY, |b, t| b.grow(t[0]).grow(t[1]).grow(t[2]));
        let refs: Vec<TriRef> = (0..tris.len() as u32)
            .map(|t| TriRef {
                tri: t,
                cb: clip_bounds(&tris[t as usize], &bx),
            })
            .collect();
        let params = KdParams::default();
        let b = Builder {
            tris: &tris,
            params: &params,
            max_depth: 20,
            side: Vec::new(),
            nodes: Vec::new(),
            prims: Vec::new(),
            pool: Vec::new(),
            straddlers: Vec::new(),
            new_left: Default::default(),
            new_right: Default::default(),
        };
        let s = b.find_split_binned(&bx, &refs).expect("a split");
        assert_eq!(s.axis, 0, "{s:?}");
        let left = refs.iter().filter(|r| r.cb.max.x <= s.pos).count();
        let right = refs.iter().filter(|r| r.cb.min.x >= s.pos).count();
        assert_eq!((left, right), (6, 6), "{s:?}");
    }
}
