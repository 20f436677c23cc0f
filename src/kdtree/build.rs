//! SAH KD-tree construction in O(N log N) after Wald & Havran 2006.
//!
//! Every node carries its triangles with their bounds *clipped* to the node box (the bounds of
//! the triangle polygon clipped to the box: "perfect splits"). A split sends each triangle to
//! the side its clipped bounds lie on; only the straddling ones are clipped again, to each
//! child.
//!
//! Nodes with more than `BIN_MIN_TRIS` triangles choose their plane with a binned SAH (32 bins
//! per axis over the clipped bounds) in linear time. Smaller nodes run the exact SAH sweep of
//! Wald & Havran: every face of a clipped bound is a candidate plane, the cost is evaluated
//! at each with the counts of triangles below and above, with Havran's rule for triangles
//! lying in the plane. Their triangles live in one arena of the subtree being built (a node's
//! refs are a range of it, its children's ranges are pushed behind and popped when done).
//!
//! In the AVX2 build (the default x86-64-v3 one) a node of up to `COUNT_MAX` (32) triangles
//! takes the *counted* sweep on every axis where none of its triangles is flat: no sorting,
//! each candidate plane counts the starts below and the ends above it by comparing with all
//! of them, four candidates per register, and the cheapest, lowest plane wins: the grouped
//! sweep's counts, costs (the same operations, the same bits) and tie rule, without a
//! data-dependent branch (one copy of the search per triangle count). Axes with flat
//! triangles, larger nodes and other targets sort the node's events afresh and sweep them
//! (a sorting network and a branch-free sweep for up to 4 triangles). Either way the same
//! candidate planes, costs and choices as the event sweep of round 4 (unit-tested).

use super::{KD_MIN_REF_BUDGET, KdParams, Node};
use beams::Aabb;
use glam::DVec3;
use std::mem::MaybeUninit;

/// Subtrees above this depth are built in parallel (2^4 = 16 tasks at most)...
const PAR_DEPTH: usize = 4;
/// ...when the node holds at least this many triangles (smaller ones are not worth a task).
const PAR_MIN_TRIS: usize = 20_000;

/// Ends each sorted list of event positions in the sweep (positions are finite).
const POS_SENTINEL: f64 = f64::INFINITY;
/// Event lists up to this length are sorted by insertion (nearly all: the exact stage's nodes
/// hold 3 triangles on average), longer ones by `sort_unstable_by`.
const INSERTION_SORT_MAX: usize = 24;

/// Sorts finite positions ascending (no NaN: `<` is a total order on them): insertion up to
/// [`INSERTION_SORT_MAX`] values, else `sort_unstable_by`.
#[inline]
fn sort_positions(v: &mut [f64]) {
    if v.len() > INSERTION_SORT_MAX {
        v.sort_unstable_by(f64::total_cmp);
        return;
    }
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && x < v[j - 1] {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
}

pub(crate) struct Built {
    pub nodes: Vec<Node>,
    pub prims: Vec<u32>,
    pub max_depth: usize,
}

struct Builder<'a> {
    tris: &'a [[DVec3; 3]],
    params: &'a KdParams,
    max_depth: usize,
    nodes: Vec<Node>,
    prims: Vec<u32>,
    /// Refs of the exact stage: the nodes on the current path and their children's ranges,
    /// below `arena_top`. Every slot is initialised (the slots above `arena_top`, and the
    /// unused ones of a left child's range, hold stale refs or [`NO_REF`]).
    arena: Vec<TriRef>,
    /// The used part of `arena`.
    arena_top: usize,
    /// Split-search scratch.
    scratch: Scratch,
    /// Ref lists of the binned stage's finished nodes, kept for reuse (fewer fresh pages).
    ref_pool: Vec<Vec<TriRef>>,
    /// Nodes above [`PAR_DEPTH`] with at least this many triangles build their children in
    /// parallel ([`PAR_MIN_TRIS`]; tests lower it).
    par_min_tris: usize,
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
    // On one thread the parallel tasks would only add work (each task's nodes built in its
    // own arrays and copied into its parent's, one copy per parallel level): the plain
    // recursion builds the same arrays.
    let par_min_tris = if rayon::current_num_threads() > 1 {
        PAR_MIN_TRIS
    } else {
        usize::MAX
    };
    build_par(tris, bounds, params, par_min_tris)
}

/// [`build`] with the parallel threshold as a parameter.
fn build_par(tris: &[[DVec3; 3]], bounds: Aabb, params: &KdParams, par_min_tris: usize) -> Built {
    let usable: Vec<u32> = (0..tris.len() as u32)
        .filter(|&i| tris[i as usize].iter().all(|p| p.is_finite()))
        .collect();
    let max_depth = depth_limit(usable.len(), params);
    let mut b = Builder::new(tris, params, max_depth);
    b.par_min_tris = par_min_tris;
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
    // The reference budget (`KD_MAX_REFS_PER_TRI` per triangle plus `KD_MIN_REF_BUDGET`);
    // at least one per triangle, so the root can always be a leaf.
    let n = usable.len() as u64;
    let budget = ((params.max_refs_per_tri * n as f64) as u64)
        .saturating_add(KD_MIN_REF_BUDGET)
        .max(n);
    b.recurse_binned(bounds, refs, 0, budget);
    Built {
        nodes: b.nodes,
        prims: b.prims,
        max_depth,
    }
}

/// Asks the CPU to fetch the cache lines of the 72 bytes at `p` (a hint only: any address is
/// allowed).
#[inline(always)]
fn prefetch(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch does not access memory architecturally (any address is allowed).
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>(p as *const i8);
        _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(71) as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// How many refs ahead the binned partition prefetches a straddler's corners.
const PREFETCH_AHEAD: usize = 32;

/// A triangle of a node, with its bounds clipped to the node box.
#[derive(Clone, Copy, Debug)]
struct TriRef {
    tri: u32,
    cb: Aabb,
}

/// Fills the exact stage's arena above its used part.
const NO_REF: TriRef = TriRef {
    tri: 0,
    cb: Aabb::EMPTY,
};

/// Bins per axis of the binned SAH (upper levels): 32 candidate planes per axis cost within a
/// few per cent of the exact sweep on SAH-built trees (Wald 2007, Shevtsov et al. 2007).
const BINS: usize = 32;
/// Nodes with more triangles than this choose their split from [`BINS`] bins per axis, in
/// linear time; smaller nodes continue with the exact sweep (perfect splits, planar triangles,
/// tight empty cut-offs).
/// (Round 3: 16 with one bin per triangle below 32 built the 10^5 soup with 5 % fewer
/// instructions, but grew the 10^5 terrain's tree from 423 k to 571 k nodes and made its
/// rays slower; kept at 32.)
const BIN_MIN_TRIS: usize = 32;

/// The best split of a node: axis, plane, whether planar triangles go below, and its cost.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Split {
    axis: usize,
    pos: f64,
    planar_left: bool,
    cost: f64,
}

/// The children's shares of a node's reference budget `b` (>= nl + nr), in proportion to
/// their counts: each at least its count, together `b`.
fn share(b: u64, nl: usize, nr: usize) -> (u64, u64) {
    debug_assert!(nl + nr > 0 && (nl + nr) as u64 <= b);
    // In f64 (an integer division per node would cost a few percent of the build), then
    // clamped so that each child keeps at least its count whatever the rounding.
    let bl = (b as f64 * (nl as f64 / (nl + nr) as f64)) as u64;
    let bl = bl.clamp(nl as u64, b - nr as u64);
    (bl, b - bl)
}

/// How many of `refs` straddle the binned stage's split `s` (go to both children), by the
/// distribution's own test.
fn straddlers(refs: &[TriRef], s: &Split) -> usize {
    let (k, p) = (s.axis, s.pos);
    refs.iter()
        .filter(|r| {
            let (a, b) = (r.cb.min[k], r.cb.max[k]);
            (b - p).min(p - a) > 0.0
        })
        .count()
}

/// Which child a triangle goes to at the exact stage's split `s`, from its clipped bounds
/// `(a, b)` on the split axis: `(below, above)`.
#[inline]
fn sides(a: f64, b: f64, s: &Split) -> (bool, bool) {
    let p = s.pos;
    if a == b {
        // Lying in the plane: the side the SAH chose for planar triangles.
        let left = a < p || (a == p && s.planar_left);
        (left, !left)
    } else if b <= p {
        (true, false)
    } else if a >= p {
        (false, true)
    } else {
        (true, true)
    }
}

impl<'a> Builder<'a> {
    fn new(tris: &'a [[DVec3; 3]], params: &'a KdParams, max_depth: usize) -> Builder<'a> {
        Builder {
            tris,
            params,
            max_depth,
            nodes: Vec::new(),
            prims: Vec::new(),
            arena: Vec::new(),
            arena_top: 0,
            scratch: Scratch::default(),
            ref_pool: Vec::new(),
            par_min_tris: PAR_MIN_TRIS,
        }
    }

    /// Exact stage: the node whose refs are `self.arena[start..start + n]`, its subtree
    /// holding at most `budget >= n` refs. Children's refs are placed above
    /// `self.arena_top`; on return it has its entry value.
    fn recurse_exact(
        &mut self,
        bx: Aabb,
        start: usize,
        n: usize,
        depth: usize,
        budget: u64,
    ) -> u32 {
        let id = self.nodes.len() as u32;
        let entry = self.arena_top;
        debug_assert!(start + n <= entry);
        let split = if depth >= self.max_depth || n == 0 {
            None
        } else {
            find_split_exact(
                self.params,
                &bx,
                &self.arena[start..start + n],
                &mut self.scratch,
            )
        };
        let Some(s) = split.filter(|s| s.cost < self.params.intersection_cost * n as f64) else {
            self.make_leaf(start, n);
            return id;
        };
        // Placeholder; the above child index is patched after the below subtree is built.
        self.nodes.push(Node::inner(s.axis, s.pos, 0));
        let (lb, rb) = bx.split(s.axis, s.pos);
        // Step 1: distribute; the left refs go to `[entry, entry + n)`, the right ones to
        // `[entry + n, entry + 2n)` (each child gets at most `n`; no copy of either list).
        // Straddlers are clipped to each child.
        let k = s.axis;
        let rs = entry + n;
        if self.arena.len() < rs + n {
            self.arena.resize(rs + n, NO_REF);
        }
        let ap = self.arena.as_mut_ptr();
        let (mut nl, mut nr) = (0, 0);
        for i in start..start + n {
            // SAFETY: `i < start + n <= entry`, and the writes go to `entry + nl` and
            // `rs + nr` with `nl, nr <= i - start < n`: all below `rs + n <= arena.len()`,
            // and the read slots are below the written ones.
            // (Read in place and copied memory to memory, as in the binned partition.)
            let src = unsafe { ap.add(i) };
            // (Indexing the arrays: `DVec3`'s `Index` is a `match` on the axis.)
            let (a, b) = unsafe {
                let (mn, mx): (&[f64; 3], &[f64; 3]) =
                    ((*src).cb.min.as_ref(), (*src).cb.max.as_ref());
                (mn[k], mx[k])
            };
            match sides(a, b, &s) {
                (true, false) => {
                    unsafe { std::ptr::copy_nonoverlapping(src, ap.add(entry + nl), 1) };
                    nl += 1;
                }
                (false, true) => {
                    unsafe { std::ptr::copy_nonoverlapping(src, ap.add(rs + nr), 1) };
                    nr += 1;
                }
                _ => {
                    let t = unsafe { (*src).tri };
                    let tri = &self.tris[t as usize];
                    let (lr, rr) = (
                        TriRef {
                            tri: t,
                            cb: clip_bounds(tri, &lb),
                        },
                        TriRef {
                            tri: t,
                            cb: clip_bounds(tri, &rb),
                        },
                    );
                    unsafe {
                        ap.add(entry + nl).write(lr);
                        ap.add(rs + nr).write(rr);
                    }
                    nl += 1;
                    nr += 1;
                }
            }
        }
        // Over the node's share of the reference budget: a leaf after all.
        if (nl + nr) as u64 > budget {
            self.nodes.truncate(id as usize);
            self.make_leaf(start, n);
            return id;
        }
        let (bl, br) = share(budget, nl, nr);
        self.arena_top = rs + nr;
        // Step 2: the children, below first.
        let ls = entry;
        let above = if depth < PAR_DEPTH && nl + nr >= self.par_min_tris {
            // Upper levels: build both subtrees in parallel into their own arrays, then
            // append them in a fixed order (the result does not depend on the thread count).
            let mut lbuild = self.child();
            let mut rbuild = self.child();
            lbuild.arena.extend_from_slice(&self.arena[ls..ls + nl]);
            lbuild.arena_top = nl;
            rbuild.arena.extend_from_slice(&self.arena[rs..rs + nr]);
            rbuild.arena_top = nr;
            rayon::join(
                || lbuild.recurse_exact(lb, 0, nl, depth + 1, bl),
                || rbuild.recurse_exact(rb, 0, nr, depth + 1, br),
            );
            self.append(lbuild);
            let above = self.nodes.len() as u32;
            self.append(rbuild);
            above
        } else {
            let below = self.recurse_exact(lb, ls, nl, depth + 1, bl);
            debug_assert_eq!(below, id + 1);
            self.recurse_exact(rb, rs, nr, depth + 1, br)
        };
        self.arena_top = entry;
        self.nodes[id as usize] = Node::inner(s.axis, s.pos, above);
        id
    }

    /// Upper levels: binned SAH over the node's triangle refs; hands over to the exact sweep
    /// ([`Builder::recurse_exact`]) when the node is small, at the depth limit, or when no
    /// binned plane beats a leaf or fits the node's share `budget` (>= n) of the reference
    /// budget (the exact sweep then decides).
    fn recurse_binned(
        &mut self,
        bx: Aabb,
        mut refs: Vec<TriRef>,
        depth: usize,
        budget: u64,
    ) -> u32 {
        let n = refs.len();
        let split = if n <= BIN_MIN_TRIS || depth >= self.max_depth {
            None
        } else {
            self.find_split_binned(&bx, &refs)
        };
        let fits =
            |s: &Split| 2 * n as u64 <= budget || (n + straddlers(&refs, s)) as u64 <= budget;
        let split = split.filter(|s| s.cost < self.params.intersection_cost * n as f64 && fits(s));
        let Some(s) = split else {
            // Step 1: the exact stage takes over, its refs at the start of the (empty) arena.
            debug_assert_eq!(self.arena_top, 0);
            if self.arena.len() < n {
                self.arena.resize(n, NO_REF);
            }
            self.arena[..n].copy_from_slice(&refs);
            // The subtree's straddlers read their corners: fetched now, during the first
            // split search.
            for r in &refs {
                prefetch(self.tris.as_ptr().wrapping_add(r.tri as usize) as *const u8);
            }
            self.arena_top = n;
            self.put_refs(refs);
            let id = self.recurse_exact(bx, 0, n, depth, budget);
            self.arena_top = 0;
            return id;
        };
        let id = self.nodes.len() as u32;
        self.nodes.push(Node::inner(s.axis, s.pos, 0));
        let (lb, rb) = bx.split(s.axis, s.pos);
        // Step 2: distribute; straddlers are clipped to each child (as in the exact path).
        // The left refs go to a pooled list, the right ones are compacted in place (each ref
        // gives at most one right ref, so the write index never passes the read index).
        let (k, p) = (s.axis, s.pos);
        let mut lrefs = self.take_refs();
        lrefs.reserve(n);
        let lp = lrefs.as_mut_ptr();
        let rp = refs.as_mut_ptr();
        let (mut nl, mut w) = (0, 0);
        let tp = self.tris.as_ptr();
        for i in 0..n {
            // Step 2a: the corners of a straddler `PREFETCH_AHEAD` refs on are fetched now
            // (the refs are in triangle order, the corners far apart in memory); a ref that
            // does not straddle prefetches itself instead (no branch).
            if i + PREFETCH_AHEAD < n {
                // SAFETY: `i + PREFETCH_AHEAD < n`, a slot not yet written (`w <= i`).
                let q = unsafe { &*rp.add(i + PREFETCH_AHEAD) };
                let (mn, mx): (&[f64; 3], &[f64; 3]) = (q.cb.min.as_ref(), q.cb.max.as_ref());
                let straddles = (mx[k] - p).min(p - mn[k]) > 0.0;
                let m = (straddles as usize).wrapping_neg();
                let at =
                    (tp.wrapping_add(q.tri as usize) as usize & m) | (q as *const _ as usize & !m);
                prefetch(at as *const u8);
            }
            // SAFETY: `i < n = refs.len()`; the right list is compacted in place, `w <= i`.
            // (The ref is read in place and copied memory to memory: a copy through a local
            // went through the stack, and its reload stalled.)
            let src = unsafe { rp.add(i) };
            // (Indexing the arrays: `DVec3`'s `Index` is a `match` on the axis.)
            let (a, b) = unsafe {
                let (mn, mx): (&[f64; 3], &[f64; 3]) =
                    ((*src).cb.min.as_ref(), (*src).cb.max.as_ref());
                (mn[k], mx[k])
            };
            // Straddling: `a < p < b`, as one test (`x - y > 0` is `x > y` for finite
            // values), so that the compiler emits one rarely taken branch, not a branch on
            // `a < p`.
            if (b - p).min(p - a) > 0.0 {
                let t = unsafe { (*src).tri };
                let tri = &self.tris[t as usize];
                // SAFETY: `nl <= i < n`, inside the reserved capacity; `w <= i`.
                unsafe {
                    lp.add(nl).write(TriRef {
                        tri: t,
                        cb: clip_bounds(tri, &lb),
                    });
                    rp.add(w).write(TriRef {
                        tri: t,
                        cb: clip_bounds(tri, &rb),
                    });
                }
                nl += 1;
                w += 1;
                continue;
            }
            // One side (a triangle lying in the plane: below): the ref written to both lists,
            // only that side's length advances.
            // SAFETY: as above (`lp` and `rp` are different lists; `rp.add(w)` may be `src`).
            unsafe {
                std::ptr::copy_nonoverlapping(src, lp.add(nl), 1);
                std::ptr::copy(src, rp.add(w), 1);
            }
            let below = b <= p;
            nl += below as usize;
            w += !below as usize;
        }
        // SAFETY: the first `nl` reserved slots are written.
        unsafe { lrefs.set_len(nl) };
        refs.truncate(w);
        let rrefs = refs;
        let (bl, br) = share(budget, nl, w);
        let above = if depth < PAR_DEPTH && n >= self.par_min_tris {
            let mut lbuild = self.child();
            let mut rbuild = self.child();
            rayon::join(
                || lbuild.recurse_binned(lb, lrefs, depth + 1, bl),
                || rbuild.recurse_binned(rb, rrefs, depth + 1, br),
            );
            self.append(lbuild);
            let above = self.nodes.len() as u32;
            self.append(rbuild);
            above
        } else {
            let below = self.recurse_binned(lb, lrefs, depth + 1, bl);
            debug_assert_eq!(below, id + 1);
            self.recurse_binned(rb, rrefs, depth + 1, br)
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
        // Step 1: bin the starts and ends of all three axes in one pass over the refs. An axis
        // the box is flat in (or of infinite extent) is binned with scale 0 and not swept.
        let ok = |k: usize| bx.min[k] < bx.max[k] && (bx.max[k] - bx.min[k]).is_finite();
        let lo = bx.min.to_array();
        let scale: [f64; 3] = std::array::from_fn(|k| {
            if ok(k) {
                BINS as f64 / (bx.max[k] - lo[k])
            } else {
                0.0
            }
        });
        let mut starts = [[0u32; BINS]; 3];
        let mut ends = [[0u32; BINS]; 3];
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        bin_refs_avx2(refs, lo, scale, &mut starts, &mut ends);
        #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
        bin_refs(refs, lo, scale, &mut starts, &mut ends);
        for k in 0..3 {
            if !ok(k) {
                continue;
            }
            let (lo, hi) = (bx.min[k], bx.max[k]);
            let (starts, ends) = (&starts[k], &ends[k]);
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

    /// An empty ref list, reusing a pooled one's storage.
    fn take_refs(&mut self) -> Vec<TriRef> {
        self.ref_pool.pop().unwrap_or_default()
    }

    /// Keeps a finished node's ref list for reuse.
    fn put_refs(&mut self, mut refs: Vec<TriRef>) {
        refs.clear();
        self.ref_pool.push(refs);
    }

    /// An empty builder for a subtree (own node, prim and scratch arrays).
    fn child(&self) -> Builder<'a> {
        Builder {
            par_min_tris: self.par_min_tris,
            ..Builder::new(self.tris, self.params, self.max_depth)
        }
    }

    /// Appends a subtree built by [`Builder::child`], shifting its indices.
    fn append(&mut self, sub: Builder<'a>) {
        let node_base = self.nodes.len() as u32;
        let prim_base = self.prims.len() as u32;
        shift_nodes(&mut self.nodes, &sub.nodes, node_base, prim_base);
        self.prims.extend_from_slice(&sub.prims);
    }

    /// A leaf of the refs `self.arena[start..start + n]`, triangle indices ascending.
    fn make_leaf(&mut self, start: usize, n: usize) {
        let first = self.prims.len();
        self.prims
            .extend(self.arena[start..start + n].iter().map(|r| r.tri));
        self.prims[first..].sort_unstable();
        self.nodes.push(Node::leaf(first as u32, n as u32));
    }
}

/// Appends `src` shifted by `node_base` / `prim_base` ([`Node::shifted`]) to `dst`, without a
/// branch on the node kind (leaves and inner nodes alternate in no predictable order, and the
/// compiler turns a select here into a branch): with AVX2 two nodes per register, the base
/// chosen by a blend on the kind bits; else `Node::shifted`.
fn shift_nodes(dst: &mut Vec<Node>, src: &[Node], node_base: u32, prim_base: u32) {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        use std::arch::x86_64::*;
        // `Node` is `repr(C)`: `split: f64` (32-bit lanes 0, 1), `bits: u32` (lane 2),
        // `count: u32` (lane 3); 16 bytes.
        const _: () = {
            assert!(size_of::<Node>() == 16);
            assert!(std::mem::offset_of!(Node, bits) == 8);
        };
        dst.reserve(src.len());
        let old = dst.len();
        let pairs = src.len() / 2;
        // SAFETY: the build enables AVX2 (the `cfg`); pair `i` reads `src[2i..2i + 2]` and
        // writes the reserved `dst[old + 2i..old + 2i + 2]` (unaligned accesses).
        unsafe {
            let kind = _mm256_setr_epi32(0, 0, 3, 0, 0, 0, 3, 0);
            // The kind bits of a leaf, in the `bits` lanes only (other lanes: never equal).
            let leaf = _mm256_setr_epi32(-1, -1, 3, -1, -1, -1, 3, -1);
            let (nb, pb) = ((node_base << 2) as i32, (prim_base << 2) as i32);
            let inner_add = _mm256_setr_epi32(0, 0, nb, 0, 0, 0, nb, 0);
            let leaf_add = _mm256_setr_epi32(0, 0, pb, 0, 0, 0, pb, 0);
            let (s, d) = (src.as_ptr(), dst.as_mut_ptr().add(old));
            for i in 0..pairs {
                let v = _mm256_loadu_si256(s.add(2 * i).cast());
                let is_leaf = _mm256_cmpeq_epi32(_mm256_and_si256(v, kind), leaf);
                let add = _mm256_blendv_epi8(inner_add, leaf_add, is_leaf);
                _mm256_storeu_si256(d.add(2 * i).cast(), _mm256_add_epi32(v, add));
            }
            dst.set_len(old + 2 * pairs);
        }
        dst.extend(
            src[2 * pairs..]
                .iter()
                .map(|n| n.shifted(node_base, prim_base)),
        );
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    dst.extend(src.iter().map(|n| n.shifted(node_base, prim_base)));
}

/// Counts the refs' clipped starts and ends per axis `k` in [`BINS`] bins from `lo[k]`,
/// `scale[k]` bins per unit (0 for an axis not swept). (The AVX2 build runs
/// [`bin_refs_avx2`]; this is its reference in the tests.)
#[cfg_attr(all(target_arch = "x86_64", target_feature = "avx2"), allow(dead_code))]
fn bin_refs(
    refs: &[TriRef],
    lo: [f64; 3],
    scale: [f64; 3],
    starts: &mut [[u32; BINS]; 3],
    ends: &mut [[u32; BINS]; 3],
) {
    // Clamped in floating point first (a NaN becomes 0), so the conversion is the plain
    // truncation; same bins as `((x - lo) * scale) as usize).min(BINS - 1)`.
    let bin = |x: f64, k: usize| {
        let b = ((x - lo[k]) * scale[k]).max(0.0).min((BINS - 1) as f64);
        // SAFETY: `b` is finite and in [0, BINS - 1].
        unsafe { b.to_int_unchecked::<u32>() as usize }
    };
    for r in refs {
        for k in 0..3 {
            starts[k][bin(r.cb.min[k], k)] += 1;
            ends[k][bin(r.cb.max[k], k)] += 1;
        }
    }
}

/// The clipped bounds' six coordinates are contiguous in a [`TriRef`]: `min` then `max`, each
/// three `f64` (checked at compile time), so [`bin_refs_avx2`] loads them as two overlapping
/// vectors.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
const _: () = {
    use std::mem::offset_of;
    assert!(offset_of!(Aabb, max) == offset_of!(Aabb, min) + 24);
    assert!(offset_of!(DVec3, y) == 8 && offset_of!(DVec3, z) == 16);
};

/// [`bin_refs`] with AVX2, the same bins (the same IEEE
/// operations: `((x - lo) * scale)` clamped by `max(0)` (a NaN becomes 0, as `f64::max`
/// gives) and `min(BINS - 1)`, then truncated): the coordinates `(min.x, min.y, min.z,
/// max.x)` and `(min.z, max.x, max.y, max.z)` of a ref in two registers.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
fn bin_refs_avx2(
    refs: &[TriRef],
    lo: [f64; 3],
    scale: [f64; 3],
    starts: &mut [[u32; BINS]; 3],
    ends: &mut [[u32; BINS]; 3],
) {
    use std::arch::x86_64::*;
    // SAFETY: the build enables AVX2 (the `cfg`); each ref's two loads read its six bound
    // coordinates (contiguous: the layout assertion above); bin indices are in [0, BINS).
    unsafe {
        let lo_a = _mm256_setr_pd(lo[0], lo[1], lo[2], lo[0]);
        let lo_b = _mm256_setr_pd(lo[2], lo[0], lo[1], lo[2]);
        let sc_a = _mm256_setr_pd(scale[0], scale[1], scale[2], scale[0]);
        let sc_b = _mm256_setr_pd(scale[2], scale[0], scale[1], scale[2]);
        let zero = _mm256_setzero_pd();
        let top = _mm256_set1_pd((BINS - 1) as f64);
        let bins = |v: __m256d, lo: __m256d, sc: __m256d| {
            let x = _mm256_mul_pd(_mm256_sub_pd(v, lo), sc);
            // `max_pd(x, 0)` returns its second operand, 0, when `x` is NaN.
            _mm256_cvttpd_epi32(_mm256_min_pd(_mm256_max_pd(x, zero), top))
        };
        for r in refs {
            let c = std::ptr::from_ref(&r.cb.min).cast::<f64>();
            let a = bins(_mm256_loadu_pd(c), lo_a, sc_a);
            let b = bins(_mm256_loadu_pd(c.add(2)), lo_b, sc_b);
            let at = |v: __m128i, i: usize| match i {
                0 => _mm_extract_epi32::<0>(v) as usize,
                1 => _mm_extract_epi32::<1>(v) as usize,
                2 => _mm_extract_epi32::<2>(v) as usize,
                _ => _mm_extract_epi32::<3>(v) as usize,
            };
            *starts[0].get_unchecked_mut(at(a, 0)) += 1;
            *starts[1].get_unchecked_mut(at(a, 1)) += 1;
            *starts[2].get_unchecked_mut(at(a, 2)) += 1;
            *ends[0].get_unchecked_mut(at(b, 1)) += 1;
            *ends[1].get_unchecked_mut(at(b, 2)) += 1;
            *ends[2].get_unchecked_mut(at(b, 3)) += 1;
        }
    }
}

/// Scratch of the exact split search.
struct Scratch {
    /// Per-axis sweep scratch: sorted positions of starts, ends and planar triangles.
    keys: [Vec<f64>; 3],
    /// The counted sweep's candidate planes, per axis (see [`fill_candidates`]).
    cand: [f64; 3 * 2 * COUNT_MAX],
}

impl Default for Scratch {
    fn default() -> Scratch {
        Scratch {
            keys: Default::default(),
            cand: [0.0; 3 * 2 * COUNT_MAX],
        }
    }
}

/// Nodes of up to this many refs take the counted sweep ([`counted::axis_best`]) on the
/// axes where none of their refs is flat, when the build targets AVX2.
const COUNT_MAX: usize = 32;

/// `split_search::<n>` for a runtime `n` among the listed counts.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
macro_rules! counted_dispatch {
    ($n:expr, $prm:expr, $bx:expr, $refs:expr, $sc:expr; $($k:literal)+) => {
        match $n {
            $($k => split_search::<$k>($prm, $bx, $refs, $sc),)+
            _ => unreachable!("counted sweep of more than COUNT_MAX refs"),
        }
    };
}

/// Writes the candidate planes of the counted sweep for the `N` refs: per axis `k` a block of
/// `len` values at `cand[k * len..]`, the refs' clipped starts (`+ 0.0`, so -0.0 becomes
/// +0.0) at `[0, N)`, their ends at `[N, 2N)`, `+inf` up to `len`, the smallest multiple of 4
/// holding `2N`. Returns `len` and, per axis, whether some ref is flat in it.
#[inline(always)]
fn fill_candidates<const N: usize>(refs: &[TriRef], cand: &mut [f64]) -> (usize, [bool; 3]) {
    let refs: &[TriRef; N] = refs.try_into().expect("N refs");
    let len = (2 * N).div_ceil(4) * 4;
    let cand = &mut cand[..3 * len];
    let mut flat = [false; 3];
    for k in 0..3 {
        let c = &mut cand[k * len..(k + 1) * len];
        for (i, r) in refs.iter().enumerate() {
            let (a, b) = (r.cb.min[k] + 0.0, r.cb.max[k] + 0.0);
            c[i] = a;
            c[N + i] = b;
            flat[k] |= a == b;
        }
        c[2 * N..].fill(f64::INFINITY);
    }
    (len, flat)
}

/// Exact SAH sweep over every axis (Wald & Havran's algorithm 4) for the refs of a node with
/// box `bx`: every face of a clipped bound is a candidate plane. `sc` is scratch. (Out of
/// line: one call per node, and profiles show the split search on its own.)
#[inline(never)]
fn find_split_exact(prm: &KdParams, bx: &Aabb, refs: &[TriRef], sc: &mut Scratch) -> Option<Split> {
    // Small nodes: one copy of the search per count (loops unrolled, no loop-exit
    // mispredicts), with the counted sweep.
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if refs.len() == 1
        && let Some(split) = counted::single(prm, bx, &refs[0])
    {
        return split;
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if (1..=COUNT_MAX).contains(&refs.len()) {
        return counted_dispatch!(refs.len(), prm, bx, refs, sc;
            1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32);
    }
    split_search::<0>(prm, bx, refs, sc)
}

/// [`find_split_exact`] for `N` refs taking the counted sweep on the axes without flat refs,
/// or (`N == 0`) for any number of refs with the sorted sweeps only.
#[inline(always)]
fn split_search<const N: usize>(
    prm: &KdParams,
    bx: &Aabb,
    refs: &[TriRef],
    sc: &mut Scratch,
) -> Option<Split> {
    let sa = bx.surface_area();
    if !(sa > 0.0 && sa.is_finite()) {
        return None;
    }
    let n = if N > 0 { N } else { refs.len() };
    debug_assert_eq!(n, refs.len());
    let (len, flat) = if N > 0 {
        fill_candidates::<N>(refs, &mut sc.cand)
    } else {
        (0, [true; 3])
    };
    let inv_sa = 1.0 / sa;
    let mut best = Split {
        axis: 0,
        pos: 0.0,
        planar_left: true,
        cost: f64::INFINITY,
    };
    // The axes one after the other (unrolled: `k` a constant in each copy; arrays, as
    // `DVec3`'s `Index` is a `match` on the axis).
    let g = AxisInput {
        prm,
        lo: bx.min.to_array(),
        hi: bx.max.to_array(),
        ext: bx.extent().to_array(),
        inv_sa,
        refs,
        len,
        flat,
    };
    axis_step::<N>(0, &g, sc, &mut best);
    axis_step::<N>(1, &g, sc, &mut best);
    axis_step::<N>(2, &g, sc, &mut best);
    (best.cost < f64::INFINITY).then_some(best)
}

/// The node-wide inputs of [`axis_step`].
struct AxisInput<'r> {
    prm: &'r KdParams,
    lo: [f64; 3],
    hi: [f64; 3],
    ext: [f64; 3],
    inv_sa: f64,
    refs: &'r [TriRef],
    /// The counted sweep's candidate block length and flat axes ([`fill_candidates`]; read
    /// only by the AVX2 search).
    #[cfg_attr(
        not(all(target_arch = "x86_64", target_feature = "avx2")),
        allow(dead_code)
    )]
    len: usize,
    #[cfg_attr(
        not(all(target_arch = "x86_64", target_feature = "avx2")),
        allow(dead_code)
    )]
    flat: [bool; 3],
}

/// Axis `k` of [`split_search`]: its cheapest plane replaces `best` if cheaper.
#[inline(always)]
fn axis_step<const N: usize>(k: usize, g: &AxisInput, sc: &mut Scratch, best: &mut Split) {
    let prm = g.prm;
    let n = g.refs.len();
    let (lo, hi) = (g.lo[k], g.hi[k]);
    if lo >= hi {
        return; // flat in k: no plane can separate anything
    }
    // Child surface areas are affine in the plane position.
    let (e1, e2) = (g.ext[(k + 1) % 3], g.ext[(k + 2) % 3]);
    let geo = SweepAxis {
        axis: k,
        lo,
        hi,
        cap: 2.0 * e1 * e2,
        perim: 2.0 * (e1 + e2),
        inv_sa: g.inv_sa,
    };
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if N > 0 && !g.flat[k] {
        let (c, p) = counted::axis_best::<N>(prm, &geo, &sc.cand[k * g.len..(k + 1) * g.len]);
        counted::keep_better(best, k, c, p);
        return;
    }
    // A single triangle not flat in the axis: its two events directly, as
    // `sweep_tiny::<1>` would take them (the start with counts (0, 1), then the end with
    // (1, 0)); no lists.
    if n == 1 && merged_sweep_ok(prm) {
        let (a, b) = (g.refs[0].cb.min[k] + 0.0, g.refs[0].cb.max[k] + 0.0);
        if a < b {
            for (p, nl, nr) in [(a, 0, 1), (b, 1, 0)] {
                let c = geo.cost(prm, p, nl, nr);
                if lo < p && p < hi && c < best.cost {
                    *best = Split {
                        axis: k,
                        pos: p,
                        planar_left: true,
                        cost: c,
                    };
                }
            }
            return;
        }
    }
    for v in sc.keys.iter_mut() {
        if v.len() < n + 1 {
            v.resize(n + 1, 0.0);
        }
    }
    sorted_axis(prm, &geo, g.refs, &mut sc.keys, best);
}

/// The counted sweep (AVX2, four candidate planes per register): the exact sweep of one axis
/// without sorting. At a candidate plane `p` the grouped sweep counts `#{starts < p}` below
/// and `#{ends > p}` above (no flat refs); here every candidate counts them directly by
/// comparing with all `n` starts and ends (`4 n^2` comparisons per axis, no data-dependent
/// branch), evaluates the same cost expression (the same IEEE operations in the same order,
/// so the same bits) and keeps the cheapest, lowest plane: the first cheapest plane in
/// position order, as the sweep's strict `<` keeps.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod counted {
    use super::{KdParams, Split, SweepAxis, TriRef};
    use beams::Aabb;
    use std::arch::x86_64::*;

    /// The terms of [`SweepAxis::cost`] in four lanes (one axis or one per lane).
    pub(super) struct Geo4 {
        pub lo: __m256d,
        pub hi: __m256d,
        pub cap: __m256d,
        pub perim: __m256d,
        pub inv_sa: __m256d,
        pub tc: __m256d,
        pub ic: __m256d,
    }

    /// [`SweepAxis::cost`] without the empty bonus, lane by lane the same operations in the
    /// same order (so the same bits), for planes `p` with `nl` triangles below and `nr` above.
    #[inline(always)]
    pub(super) fn sah4(g: &Geo4, p: __m256d, nl: __m256d, nr: __m256d) -> __m256d {
        // SAFETY: the build enables AVX2 (the module's `cfg`).
        unsafe {
            let pl = _mm256_mul_pd(
                _mm256_add_pd(g.cap, _mm256_mul_pd(g.perim, _mm256_sub_pd(p, g.lo))),
                g.inv_sa,
            );
            let pr = _mm256_mul_pd(
                _mm256_add_pd(g.cap, _mm256_mul_pd(g.perim, _mm256_sub_pd(g.hi, p))),
                g.inv_sa,
            );
            _mm256_add_pd(
                g.tc,
                _mm256_mul_pd(
                    g.ic,
                    _mm256_add_pd(_mm256_mul_pd(pl, nl), _mm256_mul_pd(pr, nr)),
                ),
            )
        }
    }

    /// The cheapest plane `(cost, position)` of axis `g` inside the box (lowest position
    /// among equal costs; cost `+inf` if none). `cand`: the axis' block of
    /// [`super::fill_candidates`] (starts at `[0, n)`, ends at `[n, 2n)`, `+inf` pad; its
    /// length a multiple of 4, at least `2n`).
    #[inline(always)]
    pub(super) fn axis_best<const N: usize>(
        prm: &KdParams,
        g: &SweepAxis,
        cand: &[f64],
    ) -> (f64, f64) {
        let n = N;
        assert!(cand.len() == (2 * N).div_ceil(4) * 4);
        // SAFETY: the build enables AVX2 (the `cfg`); every load reads inside `cand` (the
        // assert: `v + 4 <= cand.len()`, `i < n`, `n + i < 2n <= cand.len()`).
        unsafe {
            let geo = Geo4 {
                lo: _mm256_set1_pd(g.lo),
                hi: _mm256_set1_pd(g.hi),
                cap: _mm256_set1_pd(g.cap),
                perim: _mm256_set1_pd(g.perim),
                inv_sa: _mm256_set1_pd(g.inv_sa),
                tc: _mm256_set1_pd(prm.traversal_cost),
                ic: _mm256_set1_pd(prm.intersection_cost),
            };
            let (lo, hi) = (geo.lo, geo.hi);
            let inf = _mm256_set1_pd(f64::INFINITY);
            let zero = _mm256_setzero_pd();
            // 2^52 as bits and as a value: `(k | bits(2^52)) - 2^52` is `k as f64` for
            // 0 <= k < 2^52.
            let magic_i = _mm256_set1_epi64x(0x4330_0000_0000_0000);
            let magic_f = _mm256_set1_pd(4_503_599_627_370_496.0);
            let (mut bc, mut bp) = (inf, inf);
            let base = cand.as_ptr();
            for v in (0..(2 * N).div_ceil(4)).map(|v| 4 * v) {
                let p = _mm256_loadu_pd(base.add(v));
                // Step 1: the counts (a true comparison is all ones, -1 as an integer).
                let (mut nl, mut nr) = (_mm256_setzero_si256(), _mm256_setzero_si256());
                for i in 0..n {
                    let s = _mm256_broadcast_sd(&*base.add(i));
                    let e = _mm256_broadcast_sd(&*base.add(n + i));
                    let below = _mm256_cmp_pd::<_CMP_LT_OQ>(s, p);
                    let above = _mm256_cmp_pd::<_CMP_GT_OQ>(e, p);
                    nl = _mm256_sub_epi64(nl, _mm256_castpd_si256(below));
                    nr = _mm256_sub_epi64(nr, _mm256_castpd_si256(above));
                }
                let nl = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(nl, magic_i)), magic_f);
                let nr = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(nr, magic_i)), magic_f);
                // Step 2: the cost, as `SweepAxis::cost` computes it.
                let mut c = sah4(&geo, p, nl, nr);
                if prm.empty_bonus != 1.0 {
                    // The plane is inside the box (else masked below): an empty side has
                    // nonzero volume.
                    let empty = _mm256_or_pd(
                        _mm256_cmp_pd::<_CMP_EQ_OQ>(nl, zero),
                        _mm256_cmp_pd::<_CMP_EQ_OQ>(nr, zero),
                    );
                    let bonus = _mm256_mul_pd(_mm256_set1_pd(prm.empty_bonus), c);
                    c = _mm256_blendv_pd(c, bonus, empty);
                }
                // Step 3: only planes inside the box count; keep the cheaper, then the lower.
                let inside = _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_LT_OQ>(lo, p),
                    _mm256_cmp_pd::<_CMP_LT_OQ>(p, hi),
                );
                let c = _mm256_blendv_pd(inf, c, inside);
                let better = _mm256_or_pd(
                    _mm256_cmp_pd::<_CMP_LT_OQ>(c, bc),
                    _mm256_and_pd(
                        _mm256_cmp_pd::<_CMP_EQ_OQ>(c, bc),
                        _mm256_cmp_pd::<_CMP_LT_OQ>(p, bp),
                    ),
                );
                bc = _mm256_blendv_pd(bc, c, better);
                bp = _mm256_blendv_pd(bp, p, better);
            }
            // Step 4: across the lanes, the cheapest cost, then its lowest position.
            let m = hmin(bc);
            let bp = _mm256_blendv_pd(inf, bp, _mm256_cmp_pd::<_CMP_EQ_OQ>(bc, m));
            (_mm256_cvtsd_f64(m), _mm256_cvtsd_f64(hmin(bp)))
        }
    }

    /// `best` becomes the plane `p` of axis `k` (planar triangles below) if its cost `c` is
    /// lower, by a blend: which axis wins follows no pattern, and the compiler turns plain
    /// selects here into branches.
    #[inline(always)]
    pub(super) fn keep_better(best: &mut Split, k: usize, c: f64, p: f64) {
        // SAFETY: the build enables AVX2 (the module's `cfg`); the store writes the array.
        unsafe {
            // The axis and the planar side travel as the bits of their lanes.
            let cur = _mm256_setr_pd(
                best.cost,
                best.pos,
                f64::from_bits(best.axis as u64),
                f64::from_bits(best.planar_left as u64),
            );
            let new = _mm256_setr_pd(c, p, f64::from_bits(k as u64), f64::from_bits(1));
            let m = _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_set1_pd(c), _mm256_set1_pd(best.cost));
            let mut r = [0.0; 4];
            _mm256_storeu_pd(r.as_mut_ptr(), _mm256_blendv_pd(cur, new, m));
            *best = Split {
                cost: r[0],
                pos: r[1],
                axis: r[2].to_bits() as usize,
                planar_left: r[3].to_bits() != 0,
            };
        }
    }

    /// [`super::find_split_exact`] for a node of one triangle not flat in any axis (29 % of
    /// the exact stage's nodes), the three axes in the lanes of one register: per axis the
    /// start (counts 0 below, 1 above) and the end (1, 0) of its clipped bounds, the same cost
    /// expression as [`axis_best`], the start on a tie (the lower plane), then the cheapest
    /// axis, the first among equals. `None` if the triangle is flat in an axis (the general
    /// search then runs).
    #[inline(always)]
    pub(super) fn single(prm: &KdParams, bx: &Aabb, r: &TriRef) -> Option<Option<Split>> {
        let (a, b) = (r.cb.min.to_array(), r.cb.max.to_array());
        if (a[0] == b[0]) | (a[1] == b[1]) | (a[2] == b[2]) {
            return None;
        }
        let sa = bx.surface_area();
        if !(sa > 0.0 && sa.is_finite()) {
            return Some(None);
        }
        let (lo, hi, e) = (bx.min.to_array(), bx.max.to_array(), bx.extent().to_array());
        // SAFETY: the build enables AVX2 (the module's `cfg`); the store writes the array.
        unsafe {
            let zero = _mm256_setzero_pd();
            let one = _mm256_set1_pd(1.0);
            let inf = _mm256_set1_pd(f64::INFINITY);
            let lo = _mm256_setr_pd(lo[0], lo[1], lo[2], 0.0);
            // Lane 3 (no axis): no plane is inside.
            let hi = _mm256_setr_pd(hi[0], hi[1], hi[2], f64::NEG_INFINITY);
            // Per axis k the extents of the two other axes, `(k + 1) % 3` and `(k + 2) % 3`.
            let e1 = _mm256_setr_pd(e[1], e[2], e[0], 0.0);
            let e2 = _mm256_setr_pd(e[2], e[0], e[1], 0.0);
            let two = _mm256_set1_pd(2.0);
            let cap = _mm256_mul_pd(_mm256_mul_pd(two, e1), e2);
            let perim = _mm256_mul_pd(two, _mm256_add_pd(e1, e2));
            let inv_sa = _mm256_set1_pd(1.0 / sa);
            let tc = _mm256_set1_pd(prm.traversal_cost);
            let ic = _mm256_set1_pd(prm.intersection_cost);
            let geo = Geo4 {
                lo,
                hi,
                cap,
                perim,
                inv_sa,
                tc,
                ic,
            };
            let cost = |p: __m256d, nl: __m256d, nr: __m256d| {
                let mut c = sah4(&geo, p, nl, nr);
                if prm.empty_bonus != 1.0 {
                    // One side is always empty, of nonzero volume for a plane inside.
                    c = _mm256_mul_pd(_mm256_set1_pd(prm.empty_bonus), c);
                }
                let inside = _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_LT_OQ>(lo, p),
                    _mm256_cmp_pd::<_CMP_LT_OQ>(p, hi),
                );
                _mm256_blendv_pd(inf, c, inside)
            };
            // (`+ 0.0`: -0.0 becomes +0.0, as in the sweeps.)
            let ps = _mm256_add_pd(_mm256_setr_pd(a[0], a[1], a[2], 0.0), zero);
            let pe = _mm256_add_pd(_mm256_setr_pd(b[0], b[1], b[2], 0.0), zero);
            let (cs, ce) = (cost(ps, zero, one), cost(pe, one, zero));
            let take_end = _mm256_cmp_pd::<_CMP_LT_OQ>(ce, cs);
            let c = _mm256_blendv_pd(cs, ce, take_end);
            let p = _mm256_blendv_pd(ps, pe, take_end);
            let m = hmin(c);
            let cost = _mm256_cvtsd_f64(m);
            if cost == f64::INFINITY {
                return Some(None);
            }
            let k = (_mm256_movemask_pd(_mm256_cmp_pd::<_CMP_EQ_OQ>(c, m)) as u32).trailing_zeros();
            let mut pos = [0.0; 4];
            _mm256_storeu_pd(pos.as_mut_ptr(), p);
            Some(Some(Split {
                axis: k as usize,
                pos: pos[k as usize & 3],
                planar_left: true,
                cost,
            }))
        }
    }

    /// The minimum of the four lanes, in every lane (no NaN here).
    #[inline(always)]
    fn hmin(x: __m256d) -> __m256d {
        // SAFETY: the build enables AVX2 (the module's `cfg`).
        unsafe {
            let x = _mm256_min_pd(x, _mm256_permute4x64_pd::<0b01_00_11_10>(x));
            _mm256_min_pd(x, _mm256_permute_pd::<0b0101>(x))
        }
    }
}

/// The exact sweep of one axis over sorted events (any node): three sorted position lists
/// (starts, ends, planar triangles), each closed by the sentinel, then the sweep. `keys`
/// holds at least `refs.len() + 1` slots per list.
fn sorted_axis(
    prm: &KdParams,
    g: &SweepAxis,
    refs: &[TriRef],
    keys: &mut [Vec<f64>; 3],
    best: &mut Split,
) {
    let k = g.axis;
    // Step 1: the lists. (`+ 0.0` turns -0.0 into +0.0 so that `total_cmp` sorts equal
    // positions together.)
    let [st, en, fl] = keys;
    let (mut m, mut f) = (0, 0);
    for r in refs {
        let (a, b) = (r.cb.min[k] + 0.0, r.cb.max[k] + 0.0);
        if a == b {
            fl[f] = a;
            f += 1;
        } else {
            st[m] = a;
            en[m] = b;
            m += 1;
        }
    }
    // Step 2: tiny nodes without planar triangles: the branch-free sweep.
    if f == 0 && m <= TINY_MAX && merged_sweep_ok(prm) {
        match m {
            0 => {}
            1 => sweep_tiny::<1>(prm, g, st, en, best),
            2 => sweep_tiny::<2>(prm, g, st, en, best),
            3 => sweep_tiny::<3>(prm, g, st, en, best),
            _ => sweep_tiny::<4>(prm, g, st, en, best),
        }
        return;
    }
    sort_positions(&mut st[..m]);
    sort_positions(&mut en[..m]);
    sort_positions(&mut fl[..f]);
    st[m] = POS_SENTINEL;
    en[m] = POS_SENTINEL;
    fl[f] = POS_SENTINEL;
    // Step 3: the sweep (without planar triangles, the simpler loop).
    if f == 0 {
        sweep_plain(prm, g, &st[..=m], &en[..=m], best);
    } else {
        sweep_general(prm, g, refs.len(), &st[..=m], &en[..=m], &fl[..=f], best);
    }
}

/// One axis of a node for the exact sweep: the box's extent on it and the terms of the child
/// surface areas, which are affine in the plane position.
struct SweepAxis {
    axis: usize,
    lo: f64,
    hi: f64,
    cap: f64,
    perim: f64,
    inv_sa: f64,
}

impl SweepAxis {
    /// SAH cost of the plane at `p` with `nl` triangles below and `nr` above. (Counts are
    /// `i64`: their conversion to `f64` is one instruction.)
    #[inline(always)]
    fn cost(&self, prm: &KdParams, p: f64, nl: i64, nr: i64) -> f64 {
        let pl = (self.cap + self.perim * (p - self.lo)) * self.inv_sa;
        let pr = (self.cap + self.perim * (self.hi - p)) * self.inv_sa;
        let c = prm.traversal_cost + prm.intersection_cost * (pl * nl as f64 + pr * nr as f64);
        if prm.empty_bonus == 1.0 {
            return c; // no bonus: skip the test (1.0 * c is c)
        }
        // Empty-space bonus only for an empty child of nonzero volume (Havran: an empty flat
        // cell cuts nothing off).
        let bonus = (nl == 0 && p > self.lo) || (nr == 0 && p < self.hi);
        if bonus { prm.empty_bonus * c } else { c }
    }
}

/// The sweep of one axis without planar triangles: `st` and `en` are the sorted starts and
/// ends, each closed by [`POS_SENTINEL`]. Keeps the first cheapest plane in `best`.
#[inline(always)]
fn sweep_plain(prm: &KdParams, g: &SweepAxis, st: &[f64], en: &[f64], best: &mut Split) {
    let m = st.len() - 1;
    assert!(en.len() == m + 1 && st[m] == POS_SENTINEL && en[m] == POS_SENTINEL);
    // Both lists are sorted and end in the sentinel, and every position below it is finite, so
    // the index of an inner loop never passes the sentinel and `i, j <= m` throughout.
    let at = |v: &[f64], i: usize| {
        debug_assert!(i <= m);
        // SAFETY: `i <= m < v.len()` (see above).
        unsafe { *v.get_unchecked(i) }
    };
    let (mut nl, mut nr) = (0i64, m as i64);
    let (mut i, mut j) = (0, 0);
    loop {
        // Step 1: the next plane, and the events on it (the sentinels stop every loop).
        let (s, e) = (at(st, i), at(en, j));
        let p = if e <= s { e } else { s };
        if p == POS_SENTINEL {
            break;
        }
        let (i0, j0) = (i, j);
        while at(en, j) == p {
            j += 1;
        }
        while at(st, i) == p {
            i += 1;
        }
        // Step 2: triangles ending here leave the right side; a plane inside the box (one on
        // a box face cuts nothing off) is costed; triangles starting here join the left.
        nr -= (j - j0) as i64;
        if g.lo < p && p < g.hi {
            let c = g.cost(prm, p, nl, nr);
            if c < best.cost {
                *best = Split {
                    axis: g.axis,
                    pos: p,
                    planar_left: true,
                    cost: c,
                };
            }
        }
        nl += (i - i0) as i64;
    }
}

/// Longest event lists (triangles not flat in the axis) swept by [`sweep_tiny`]: four
/// triangles or fewer are 80 % of the exact stage's nodes.
const TINY_MAX: usize = 4;

/// [`sweep_plain`] for exactly `M <= TINY_MAX` triangles (`st`, `en`: unsorted starts and ends,
/// no sentinel), without data-dependent branches: a sorting network per list, then the events
/// merged one at a time (an end before a start at the same position) with the cost evaluated
/// after *every* event, unrolled. Ungrouped evaluation is exact: at a position `p` the
/// evaluation after its last end and before its first start has the counts of the grouped
/// sweep, and the others at `p` count more triangles on one side, so with nonnegative costs
/// and a bonus factor at most 1 ([`merged_sweep_ok`]) they cost at least as much (rounding is
/// monotone) at the same plane, and the same plane wins.
#[inline(always)]
fn sweep_tiny<const M: usize>(
    prm: &KdParams,
    g: &SweepAxis,
    st: &[f64],
    en: &[f64],
    best: &mut Split,
) {
    const W: usize = 8; // slots (power of two: indices are masked, no bounds checks)
    let mut s = [f64::INFINITY; W];
    let mut e = [f64::INFINITY; W];
    s[..M].copy_from_slice(&st[..M]);
    e[..M].copy_from_slice(&en[..M]);
    // Step 1: sorting networks (`min` / `max` compile without branches).
    let pairs: &[(usize, usize)] = match M {
        2 => &[(0, 1)],
        3 => &[(0, 1), (1, 2), (0, 1)],
        4 => &[(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)],
        _ => &[],
    };
    for &(a, b) in pairs {
        let (x, y) = (s[a], s[b]);
        s[a] = x.min(y);
        s[b] = x.max(y);
        let (x, y) = (e[a], e[b]);
        e[a] = x.min(y);
        e[b] = x.max(y);
    }
    // Step 2: the merged events. While events remain, `i, j <= M < W` (each triangle starts
    // strictly before it ends), and slot `M` of `s` is the +inf that makes the ends go last.
    let (mut nl, mut nr) = (0i64, M as i64);
    let (mut i, mut j) = (0usize, 0usize);
    let (mut bc, mut bp) = (best.cost, best.pos);
    let mut won = false;
    for _ in 0..2 * M {
        let (a, b) = (s[i & (W - 1)], e[j & (W - 1)]);
        let end = b <= a;
        let p = a.min(b);
        // An end leaves the right side before the plane is costed, a start joins the left
        // after; only a plane inside the box counts (one on a box face cuts nothing off).
        nr -= end as i64;
        let c = g.cost(prm, p, nl, nr);
        let better = (g.lo < p) & (p < g.hi) & (c < bc);
        bc = if better { c } else { bc };
        bp = if better { p } else { bp };
        won |= better;
        nl += !end as i64;
        i += !end as usize;
        j += end as usize;
    }
    if won {
        *best = Split {
            axis: g.axis,
            pos: bp,
            planar_left: true,
            cost: bc,
        };
    }
}

/// Whether [`sweep_tiny`]'s ungrouped evaluation is exact for these costs: nonnegative
/// costs and a bonus factor in [0, 1] (a count one too high on either side never lowers the
/// cost). Otherwise every axis takes the grouped sweep ([`sweep_general`]).
fn merged_sweep_ok(prm: &KdParams) -> bool {
    prm.traversal_cost >= 0.0
        && prm.intersection_cost >= 0.0
        && (0.0..=1.0).contains(&prm.empty_bonus)
}

/// The sweep of one axis with planar triangles (Havran's rules): `st`, `en` and `fl` are the
/// sorted starts, ends and planar positions, each closed by [`POS_SENTINEL`]; `n` triangles in
/// all. Keeps the first cheapest plane in `best`.
fn sweep_general(
    prm: &KdParams,
    g: &SweepAxis,
    n: usize,
    st: &[f64],
    en: &[f64],
    fl: &[f64],
    best: &mut Split,
) {
    let (lo, hi) = (g.lo, g.hi);
    let (mut nl, mut nr) = (0i64, n as i64);
    let (mut i, mut j, mut q) = (0, 0, 0);
    loop {
        // Step 1: the next plane and how many events of each kind lie on it.
        let p = st[i].min(en[j]).min(fl[q]);
        if p == POS_SENTINEL {
            break;
        }
        let (i0, j0, q0) = (i, j, q);
        while en[j] == p {
            j += 1;
        }
        while fl[q] == p {
            q += 1;
        }
        while st[i] == p {
            i += 1;
        }
        let (pe, pp, ps) = ((j - j0) as i64, (q - q0) as i64, (i - i0) as i64);
        // Step 2: triangles ending or lying here leave the right side.
        nr -= pe + pp;
        // Step 3: cost of the plane, planar triangles on either side. A plane on the box face
        // only helps to cut planar triangles off into a flat cell.
        let at_lo = p <= lo;
        let at_hi = p >= hi;
        if !((at_lo || at_hi) && pp == 0) {
            let (planar_left, c) = if at_lo {
                (true, g.cost(prm, p, nl + pp, nr))
            } else if at_hi {
                (false, g.cost(prm, p, nl, nr + pp))
            } else if pp == 0 {
                (true, g.cost(prm, p, nl, nr)) // the common case: nothing in the plane
            } else {
                let cl = g.cost(prm, p, nl + pp, nr);
                let cr = g.cost(prm, p, nl, nr + pp);
                if cl <= cr { (true, cl) } else { (false, cr) }
            };
            if c < best.cost {
                *best = Split {
                    axis: g.axis,
                    pos: p,
                    planar_left,
                    cost: c,
                };
            }
        }
        // Step 4: triangles starting or lying here join the left side.
        nl += ps + pp;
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
    // Two polygon buffers used in turn (no copying of the polygon between planes); the six
    // planes in a fixed order, each a copy of `clip_plane` for its axis and side.
    // (Not zeroed: 768 bytes per call. `clip_plane` reads only slots written before.)
    let mut bufs = [[MaybeUninit::<DVec3>::uninit(); CLIP_SLOTS]; 2];
    for (slot, v) in bufs[0].iter_mut().zip(tri) {
        slot.write(*v);
    }
    let mut n = 3;
    let mut cur = 0;
    macro_rules! plane {
        ($k:literal) => {
            for above in [true, false] {
                // A plane the triangle lies wholly inside of keeps every vertex: skip it (the
                // clipped polygon is inside the triangle's bounds).
                let skip = if above {
                    tb.min[$k] >= bx.min[$k]
                } else {
                    tb.max[$k] <= bx.max[$k]
                };
                if skip {
                    continue;
                }
                let [b0, b1] = &mut bufs;
                let (poly, out) = if cur == 0 { (b0, b1) } else { (b1, b0) };
                n = if above {
                    clip_plane::<$k, true>(poly, n, out, bx.min[$k])
                } else {
                    clip_plane::<$k, false>(poly, n, out, bx.max[$k])
                };
                cur ^= 1;
                if n == 0 {
                    return fallback;
                }
            }
        };
    }
    plane!(0);
    plane!(1);
    plane!(2);
    let mut cb = Aabb::EMPTY;
    for p in &bufs[cur][..n] {
        // SAFETY: the last step wrote slots `0..n` of its output (or the triangle's three
        // slots are written, no plane clipped).
        cb = cb.grow(unsafe { p.assume_init() });
    }
    // Rounding of the interpolation may leave a coordinate a hair outside: clamp.
    Aabb::new(cb.min.max(bx.min), cb.max.min(bx.max))
}

/// Polygon slots of [`clip_bounds`]: a triangle clipped by six planes has at most 9
/// vertices, plus the wrap-around copy of the first one and the slot a dropped vertex is
/// written to; a power of two, so indices are masked (no bounds checks).
const CLIP_SLOTS: usize = 16;

/// One Sutherland-Hodgman step of [`clip_bounds`]: `poly[..n]` clipped to the half-space
/// `p[K] >= plane` (`ABOVE`) or `p[K] <= plane` into `out`; returns the new vertex count.
/// Crossing points are set exactly onto the plane. The inside vertices are written without a
/// branch (to the next slot, which only advances when the vertex is kept).
#[inline(always)]
fn clip_plane<const K: usize, const ABOVE: bool>(
    poly: &mut [MaybeUninit<DVec3>; CLIP_SLOTS],
    n: usize,
    out: &mut [MaybeUninit<DVec3>; CLIP_SLOTS],
    plane: f64,
) -> usize {
    const MASK: usize = CLIP_SLOTS - 1;
    // (At most 9 vertices: each plane adds at most one to a convex polygon. Were there more,
    // the masked indices would wrap onto written slots: a wrong polygon, never a read of an
    // unwritten slot.)
    debug_assert!(n + 2 <= CLIP_SLOTS);
    let inside = |p: &DVec3| if ABOVE { p[K] >= plane } else { p[K] <= plane };
    // SAFETY (the reads): slots `0..n` of `poly` are written (the caller's invariant: the
    // triangle, or the previous step's output; all of them if `n` wrapped), slot `n` just
    // below; `i + 1 <= n`.
    let at =
        |poly: &[MaybeUninit<DVec3>; CLIP_SLOTS], i: usize| unsafe { poly[i & MASK].assume_init() };
    // Edge i runs from vertex i to vertex i + 1, the last one back to the first.
    poly[n & MASK] = poly[0];
    let mut m = 0;
    let mut ib = inside(&at(poly, 0));
    for i in 0..n {
        let (a, b) = (at(poly, i), at(poly, i + 1));
        let ia = ib;
        ib = inside(&b);
        out[m & MASK].write(a);
        m += ia as usize;
        if ia != ib {
            // Edge crosses the plane: the crossing point, snapped onto the plane.
            let s = (plane - a[K]) / (b[K] - a[K]);
            let mut q = a + s * (b - a);
            q[K] = plane;
            out[m & MASK].write(q);
            m += 1;
        }
    }
    // Now slots `0..m` of `out` are written (each kept vertex and crossing point in order).
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    // ---- Reference: the event sweep of round 4 (Wald & Havran's sorted event lists) ----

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

    /// The event order (position, then kind, then triangle) as one integer: the position's
    /// bits mapped to an unsigned key in `f64::total_cmp` order.
    fn ev_key(e: &Event) -> u128 {
        let b = e.pos.to_bits();
        let pos = if b >> 63 == 1 { !b } else { b | (1 << 63) };
        ((pos as u128) << 64) | ((e.kind as u128) << 32) | e.tri as u128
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

    /// SAH sweep over every axis's events (Wald & Havran's algorithm 4).
    fn find_split_reference(
        prm: &KdParams,
        bx: &Aabb,
        events: &[Vec<Event>; 3],
        n: usize,
    ) -> Option<Split> {
        let sa = bx.surface_area();
        if !(sa > 0.0 && sa.is_finite()) {
            return None;
        }
        let inv_sa = 1.0 / sa;
        let ext = bx.extent();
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
        let b = Builder::new(&tris, &params, 20);
        let s = b.find_split_binned(&bx, &refs).expect("a split");
        assert_eq!(s.axis, 0);
        assert!(s.pos > 0.11 && s.pos < 0.9, "{s:?}");
        let left = refs.iter().filter(|r| r.cb.max.x <= s.pos).count();
        let right = refs.iter().filter(|r| r.cb.min.x >= s.pos).count();
        assert_eq!((left, right), (200, 200));
        // And it beats a leaf by far.
        assert!(s.cost < 0.75 * params.intersection_cost * refs.len() as f64);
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

    /// [`clip_bounds`] as round 5 wrote it (branches on the plane side and on every vertex):
    /// the reference of `clip_bounds_is_round_5_bit_for_bit`.
    fn clip_bounds_round5(tri: &[DVec3; 3], bx: &Aabb) -> Aabb {
        let tb = Aabb::from_points(tri);
        let fallback = Aabb::new(tb.min.max(bx.min), tb.max.min(bx.max));
        // Fast path: the triangle is inside the box.
        if bx.min.cmple(tb.min).all() && tb.max.cmple(bx.max).all() {
            return tb;
        }
        // Two polygon buffers used in turn (no copying of the polygon between planes).
        let mut bufs = [[DVec3::ZERO; 9]; 2];
        bufs[0][..3].copy_from_slice(tri);
        let mut cur = 0;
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
                let [b0, b1] = &mut bufs;
                let (poly, out) = if cur == 0 { (&*b0, b1) } else { (&*b1, b0) };
                let mut m = 0;
                let mut b = poly[0];
                for i in 0..n {
                    // Edge a -> b, b the next vertex cyclically (no modulo).
                    let a = b;
                    b = if i + 1 < n { poly[i + 1] } else { poly[0] };
                    let (ia, ib) = (inside(&a), inside(&b));
                    if ia {
                        out[m] = a;
                        m += 1;
                    }
                    if ia != ib {
                        // Edge crosses the plane: the crossing point, snapped onto the plane.
                        let s = (plane - a[k]) / (b[k] - a[k]);
                        let mut q = a + s * (b - a);
                        q[k] = plane;
                        out[m] = q;
                        m += 1;
                    }
                }
                n = m;
                cur ^= 1;
                if n == 0 {
                    return fallback;
                }
            }
        }
        let mut cb = Aabb::EMPTY;
        for p in &bufs[cur][..n] {
            cb = cb.grow(*p);
        }
        // Rounding of the interpolation may leave a coordinate a hair outside: clamp.
        Aabb::new(cb.min.max(bx.min), cb.max.min(bx.max))
    }

    #[test]
    fn clip_bounds_is_round_5_bit_for_bit() {
        // Random boxes and triangles, half of the corners on a coarse grid that contains the
        // box faces (vertices on a clipping plane, edges along it), some triangles flat:
        // the same bounds bit for bit (the same vertices, the same arithmetic).
        let mut rng = Rng(31);
        let (mut clipped, mut fallback) = (0, 0);
        for case in 0..40_000 {
            let grid = case % 2 == 0;
            let lo = DVec3::new(rng.coord(true), rng.coord(true), rng.coord(true)) * 0.5;
            let hi = lo + DVec3::new(0.125, 0.25, 0.375) + 0.5 * DVec3::splat(rng.coord(true));
            let bx = Aabb::new(lo, hi);
            let mut tri = [DVec3::ZERO; 3];
            for v in tri.iter_mut() {
                *v = DVec3::new(rng.coord(grid), rng.coord(grid), rng.coord(grid)) * 1.25
                    - DVec3::splat(0.125);
            }
            if case % 7 == 0 {
                let k = case % 3;
                let z = tri[0][k];
                tri.iter_mut().for_each(|v| v[k] = z);
            }
            let (got, want) = (clip_bounds(&tri, &bx), clip_bounds_round5(&tri, &bx));
            let bits = |b: &Aabb| {
                (
                    b.min.to_array().map(f64::to_bits),
                    b.max.to_array().map(f64::to_bits),
                )
            };
            assert_eq!(bits(&got), bits(&want), "case {case}: {tri:?} in {bx:?}");
            let tb = Aabb::from_points(&tri);
            let inside = bx.min.cmple(tb.min).all() && tb.max.cmple(bx.max).all();
            clipped += (!inside) as usize;
            fallback +=
                (got == Aabb::new(tb.min.max(bx.min), tb.max.min(bx.max)) && !inside) as usize;
        }
        assert!(clipped > 20_000 && fallback > 1000, "{clipped} {fallback}");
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
        let b = Builder::new(&tris, &params, 20);
        let s = b.find_split_binned(&bx, &refs).expect("a split");
        assert_eq!(s.axis, 0, "{s:?}");
        let left = refs.iter().filter(|r| r.cb.max.x <= s.pos).count();
        let right = refs.iter().filter(|r| r.cb.min.x >= s.pos).count();
        assert_eq!((left, right), (6, 6), "{s:?}");
    }

    /// A deterministic generator of the test scenes.
    struct Rng(u64);

    impl Rng {
        fn f(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        /// On a coarse grid half of the time, so that positions coincide (ties).
        fn coord(&mut self, grid: bool) -> f64 {
            let x = self.f();
            if grid { (x * 8.0).floor() / 8.0 } else { x }
        }
    }

    /// A random node: box, triangles (some flat in an axis, some on a grid so that events
    /// coincide, some crossing the box faces) and their refs clipped to the box.
    fn random_node(rng: &mut Rng, n: usize) -> (Aabb, Vec<[DVec3; 3]>, Vec<TriRef>) {
        let lo = DVec3::new(0.25 * rng.f(), 0.25 * rng.f(), 0.25 * rng.f());
        let hi = DVec3::new(
            0.75 + 0.25 * rng.f(),
            0.75 + 0.25 * rng.f(),
            0.75 + 0.25 * rng.f(),
        );
        let bx = Aabb::new(lo, hi);
        let mut tris = Vec::new();
        while tris.len() < n {
            let grid = rng.f() < 0.5;
            let mut t = [DVec3::ZERO; 3];
            let c = DVec3::new(rng.coord(grid), rng.coord(grid), rng.coord(grid));
            for v in t.iter_mut() {
                let d = DVec3::new(rng.coord(grid), rng.coord(grid), rng.coord(grid));
                *v = c + 0.4 * (d - DVec3::splat(0.5));
            }
            if rng.f() < 0.2 {
                // Flat in one axis (a planar triangle there).
                let k = (rng.f() * 3.0) as usize % 3;
                let z = t[0][k];
                for v in t.iter_mut() {
                    v[k] = z;
                }
            }
            let tb = Aabb::from_points(&t);
            if tb.min.cmple(bx.max).all() && bx.min.cmple(tb.max).all() {
                tris.push(t);
            }
        }
        let refs = (0..n as u32)
            .map(|t| TriRef {
                tri: t,
                cb: clip_bounds(&tris[t as usize], &bx),
            })
            .collect();
        (bx, tris, refs)
    }

    #[test]
    fn exact_split_matches_the_event_sweep() {
        // The exact stage's split (sort-free tiny sweep, grouped sweep, planar rules) against
        // the round 4 event sweep on the same refs: the same plane, side rule and cost bits.
        let params = [
            KdParams::default(),
            KdParams {
                empty_bonus: 0.8,
                ..KdParams::default()
            },
            KdParams {
                traversal_cost: 1.0,
                intersection_cost: 80.0,
                empty_bonus: 0.5,
                max_depth: None,
                ..KdParams::default()
            },
            // A bonus factor above 1 (a penalty): the tiny sweep is not exact, the grouped one
            // runs instead.
            KdParams {
                empty_bonus: 1.3,
                ..KdParams::default()
            },
        ];
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        let mut keys = Scratch::default();
        let (mut splits, mut planar_splits, mut tiny, mut counted) = (0, 0, 0, 0);
        for case in 0..6000 {
            let n = match case % 4 {
                0 => 1 + (case / 4) % 4,
                1 => 1 + case % 9,
                2 => 5 + case % 24,
                _ => 25 + case % 20,
            };
            let (bx, _tris, refs) = random_node(&mut rng, n);
            let prm = &params[case % params.len()];
            let mut events: [Vec<Event>; 3] = Default::default();
            for r in &refs {
                push_events(&mut events, r.tri, &r.cb);
            }
            for e in events.iter_mut() {
                e.sort_unstable_by_key(ev_key);
            }
            let want = find_split_reference(prm, &bx, &events, n);
            let got = find_split_exact(prm, &bx, &refs, &mut keys);
            match (got, want) {
                (Some(g), Some(w)) => {
                    assert_eq!(
                        (g.axis, g.pos.to_bits(), g.planar_left, g.cost.to_bits()),
                        (w.axis, w.pos.to_bits(), w.planar_left, w.cost.to_bits()),
                        "case {case}: {g:?} vs {w:?}"
                    );
                    splits += 1;
                    planar_splits += (!w.planar_left) as usize;
                    tiny += (n <= TINY_MAX) as usize;
                    counted += (n <= COUNT_MAX) as usize;
                }
                (g, w) => assert_eq!(g.is_none(), w.is_none(), "case {case}: {g:?} vs {w:?}"),
            }
        }
        // Every path was exercised.
        assert!(
            splits > 5000 && planar_splits > 20 && tiny > 1000 && counted > 4000,
            "{splits} {planar_splits} {tiny} {counted}"
        );
    }

    #[test]
    fn exact_split_cost_is_the_sah_of_the_chosen_plane() {
        // Independent check of the cost function: recount the chosen split's sides from the
        // refs with the distribution rule and evaluate the SAH formula directly.
        let prm = KdParams::default();
        let mut rng = Rng(77);
        let mut keys = Scratch::default();
        for case in 0..2000 {
            let n = 1 + case % 30;
            let (bx, _tris, refs) = random_node(&mut rng, n);
            let Some(s) = find_split_exact(&prm, &bx, &refs, &mut keys) else {
                continue;
            };
            let (mut nl, mut nr) = (0.0, 0.0);
            for r in &refs {
                let (l, rt) = sides(r.cb.min[s.axis] + 0.0, r.cb.max[s.axis] + 0.0, &s);
                nl += l as u8 as f64;
                nr += rt as u8 as f64;
            }
            let (lb, rb) = bx.split(s.axis, s.pos);
            let sa = bx.surface_area();
            let c = prm.traversal_cost
                + prm.intersection_cost
                    * (lb.surface_area() / sa * nl + rb.surface_area() / sa * nr);
            assert!((c - s.cost).abs() <= 1e-9 * c, "case {case}: {c} vs {s:?}");
            // And no candidate plane is cheaper (brute force over every clipped face).
            for r in &refs {
                for k in 0..3 {
                    for p in [r.cb.min[k], r.cb.max[k]] {
                        if !(bx.min[k] < p && p < bx.max[k]) {
                            continue;
                        }
                        for planar_left in [true, false] {
                            let t = Split {
                                axis: k,
                                pos: p,
                                planar_left,
                                cost: 0.0,
                            };
                            let (mut a, mut b) = (0.0, 0.0);
                            for q in &refs {
                                let (l, rt) = sides(q.cb.min[k], q.cb.max[k], &t);
                                a += l as u8 as f64;
                                b += rt as u8 as f64;
                            }
                            let (lb, rb) = bx.split(k, p);
                            let ct = prm.traversal_cost
                                + prm.intersection_cost
                                    * (lb.surface_area() / sa * a + rb.surface_area() / sa * b);
                            assert!(ct >= s.cost * (1.0 - 1e-9), "case {case}: {ct} < {s:?}");
                        }
                    }
                }
            }
        }
    }

    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    #[test]
    fn avx2_binning_matches_the_scalar_binning() {
        // Random refs with coordinates inside, on and outside the binned range (and on bin
        // boundaries), one axis with scale 0: the same counts in every bin.
        let mut rng = Rng(5);
        for case in 0..300 {
            let lo = [rng.f() - 0.5, rng.f(), 2.0 * rng.f()];
            let mut scale = [BINS as f64 / (0.1 + rng.f()); 3];
            scale[case % 3] = if case % 2 == 0 { 0.0 } else { scale[case % 3] };
            let n = 1 + case % 70;
            let refs: Vec<TriRef> = (0..n)
                .map(|t| {
                    let mut v = [0.0; 6];
                    for (i, x) in v.iter_mut().enumerate() {
                        let k = i % 3;
                        let u = 1.4 * rng.f() - 0.2; // a fifth below or above the range
                        let u = if rng.f() < 0.3 {
                            (u * BINS as f64).round() / BINS as f64
                        } else {
                            u
                        };
                        *x = lo[k] + u * BINS as f64 / scale[k].max(1.0);
                    }
                    TriRef {
                        tri: t as u32,
                        cb: Aabb::new(DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5])),
                    }
                })
                .collect();
            let mut want = ([[0u32; BINS]; 3], [[0u32; BINS]; 3]);
            let mut got = want;
            bin_refs(&refs, lo, scale, &mut want.0, &mut want.1);
            bin_refs_avx2(&refs, lo, scale, &mut got.0, &mut got.1);
            assert_eq!(got, want, "case {case}");
            // Every ref counted once per axis.
            assert!(got.0.iter().all(|a| a.iter().sum::<u32>() == n as u32));
        }
    }

    #[test]
    fn shift_nodes_is_node_shifted() {
        // Leaves and inner nodes in random order (odd and even counts), large indices: the
        // same nodes as `Node::shifted` one by one.
        let mut rng = Rng(11);
        for len in [0usize, 1, 2, 3, 17, 1000] {
            let src: Vec<Node> = (0..len)
                .map(|i| {
                    if rng.f() < 0.5 {
                        Node::leaf((rng.f() * 1e8) as u32, (rng.f() * 40.0) as u32)
                    } else {
                        Node::inner(i % 3, rng.f() - 0.5, (rng.f() * 1e8) as u32)
                    }
                })
                .collect();
            let mut dst = vec![Node::leaf(7, 1)];
            shift_nodes(&mut dst, &src, 123_456, 98_765);
            let want: Vec<Node> = std::iter::once(Node::leaf(7, 1))
                .chain(src.iter().map(|n| n.shifted(123_456, 98_765)))
                .collect();
            assert_eq!(dst, want, "len {len}");
        }
    }

    #[test]
    fn parallel_build_gives_the_same_tree() {
        // With the parallel threshold lowered, the upper levels of both stages run as rayon
        // tasks; the tree must equal the one built on one thread.
        let mut rng = Rng(99);
        let (_, tris, _) = random_node(&mut rng, 3000);
        let bounds = tris
            .iter()
            .fold(Aabb::EMPTY, |b, t| b.grow(t[0]).grow(t[1]).grow(t[2]));
        let params = KdParams::default();
        let pool = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
        };
        let one = pool(1).install(|| build_par(&tris, bounds, &params, usize::MAX));
        for par_min in [2, 40, 500] {
            let four = pool(4).install(|| build_par(&tris, bounds, &params, par_min));
            assert_eq!(one.nodes, four.nodes, "par_min {par_min}");
            assert_eq!(one.prims, four.prims, "par_min {par_min}");
        }
        assert!(one.nodes.len() > 1000);
        // The same where the reference budget decides (a fan of 3000 slivers around one
        // vertex holds millions of references without it): the children's shares are the
        // same in both builds.
        let mut p = vec![DVec3::ZERO];
        for k in 0..3000 {
            let a = std::f64::consts::TAU * k as f64 / 3000.0;
            p.push(DVec3::new(2.0 * a.cos(), 0.0, 2.0 * a.sin()));
        }
        let tris: Vec<[DVec3; 3]> = (0..3000)
            .map(|k| [p[0], p[1 + k], p[1 + (k + 1) % 3000]])
            .collect();
        let bounds = tris
            .iter()
            .fold(Aabb::EMPTY, |b, t| b.grow(t[0]).grow(t[1]).grow(t[2]));
        let params = KdParams {
            max_refs_per_tri: 2.0,
            ..KdParams::default()
        };
        let one = pool(1).install(|| build_par(&tris, bounds, &params, usize::MAX));
        let refs = one.prims.len() as u64;
        assert!(
            refs <= 6000 + KD_MIN_REF_BUDGET && refs > KD_MIN_REF_BUDGET / 2,
            "{refs} refs"
        );
        for par_min in [2, 40, 500] {
            let four = pool(4).install(|| build_par(&tris, bounds, &params, par_min));
            assert_eq!(one.nodes, four.nodes, "fan, par_min {par_min}");
            assert_eq!(one.prims, four.prims, "fan, par_min {par_min}");
        }
    }
}
