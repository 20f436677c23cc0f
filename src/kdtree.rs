//! The KD-tree that serves every query (point rays, beams, cones).
//!
//! Built with the surface area heuristic in O(N log N) (Wald & Havran 2006, module `build`);
//! nodes are 16 bytes in one Vec in depth-first order (the below child of inner node `i` is
//! `i + 1`), leaf triangle indices in another Vec. Point rays use an ordered traversal with a
//! fixed stack and the watertight ray/triangle test of Woop, Benthin & Wald 2013 (module `tri`).
//!
//! Cells are closed boxes: the root box is [`KdTree::bounds`], and an inner node's children are
//! `Aabb::split(axis, split)` of its box. At each split a triangle goes below when its bounds
//! clipped to the cell end at or before the plane, above when they start at or after it, and to
//! both when they straddle it; a triangle lying in the plane goes to one side only (the one the
//! SAH chose). A query lying exactly in a split plane must therefore visit both children.

mod build;
mod lanes;
mod tri;

use beams::Aabb;
use beams::tol::{KD_TRAVERSAL_COORD_PAD_REL, KD_TRAVERSAL_PAD_REL, KD_TRAVERSAL_REACH_REL};
use glam::DVec3;
use lanes::V4;
use std::mem::MaybeUninit;

/// A ray `origin + t * dir`; `dir` need not be unit length (t is in units of `dir`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: DVec3,
    pub dir: DVec3,
}

/// A ray hit: parameter `t`, triangle index (into the scene's `triangles`), and barycentric
/// coordinates `u`, `v` of the triangle's second and third vertex (the first has `1 - u - v`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f64,
    pub tri: u32,
    pub u: f64,
    pub v: f64,
}

/// Index of a node in the tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NodeId(pub u32);

/// What a node is, for the beam and cone traversals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NodeRef<'a> {
    /// Children split by the plane `axis = split`, with boxes `Aabb::split(axis, split)` of the
    /// node's box: `below` is the closed half `<= split`, `above` the closed half `>= split`.
    /// A triangle lying in the plane is in one of them only.
    Inner {
        axis: usize,
        split: f64,
        below: NodeId,
        above: NodeId,
    },
    /// Triangle indices (into the scene's `triangles`), ascending.
    Leaf { prims: &'a [u32] },
}

/// SAH cost constants and limits of the build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KdParams {
    /// Cost of one inner-node traversal step, relative to `intersection_cost`.
    pub traversal_cost: f64,
    /// Cost of one ray/triangle test.
    pub intersection_cost: f64,
    /// Factor (<= 1; 1: none) applied to the cost of a split that cuts off an empty cell.
    pub empty_bonus: f64,
    /// Depth limit; `None`: `8 + 1.3 log2 N` (at most [`MAX_DEPTH_CAP`]).
    pub max_depth: Option<usize>,
    /// Reference budget: the tree holds at most this many triangle references per usable
    /// triangle (see [`KD_MAX_REFS_PER_TRI`]).
    pub max_refs_per_tri: f64,
}

/// SAH traversal cost. Wald & Havran's values (traversal 15, intersection 20, empty factor
/// 0.8, as in Mitsuba) against pbrt's (1, 80, 0.5), counted on camera rays (timings on the
/// shared machine were too noisy to separate them): 10^5 random triangles 94 vs 119 traversal
/// steps and 9.2 vs 18.8 triangle tests per ray; 10^5-triangle terrain 53 vs 63 steps and 3.3
/// vs 6.8 tests. Ratios (1, 1.5..10, 0.8) gave the same counts as (15, 20, 0.8) on the terrain.
/// (Those counts are with the former empty factor 0.8; see [`KD_EMPTY_BONUS`].)
pub const KD_TRAVERSAL_COST: f64 = 15.0;
/// SAH intersection cost (see [`KD_TRAVERSAL_COST`]).
pub const KD_INTERSECTION_COST: f64 = 20.0;
/// SAH cost factor for a split with an empty child: 1.0, i.e. no bonus (round 3; was 0.8).
/// With 0.8 any split cutting off an empty slab beats a leaf of 3 or more triangles however
/// thin the slab (0.8 (15 + 20 n) < 20 n for n >= 3), which doubled the node count (10^5
/// soup 670 k against 307 k nodes, two thirds of the leaves empty). Measured with callgrind on
/// the bench scenes (instructions and simulated branch mispredictions of all ray queries),
/// 1.0 costs fewer of both on the Cornell box (1113 M / 8.6 M against 1160 M / 9.8 M), the
/// terrain and the soup, and the 2 * 10^4 soup build takes 0.79 x the instructions.
pub const KD_EMPTY_BONUS: f64 = 1.0;
/// Single rays of a tree with at least this many nodes test each split plane in space first
/// (against the padded box of the ray's segment in the cell, see
/// [`beams::tol::KD_TRAVERSAL_COORD_PAD_REL`]), and compute the plane's ray parameter only
/// when the plane cuts that box. That takes most node choices off the parameter's dependency
/// chain (fewer, cheaper mispredicted branches) for some 6 % more instructions and a box
/// update per cell. Measured (round 8 in benches/README.md, criterion, one thread, four alternating
/// pairs): the 10^5-triangle terrain (423 k nodes) gains about 10-15 % on closest and any hit
/// (0-33 % per pair); the Cornell box (121 nodes, short walks that the branch predictor
/// already gets right) lost 4-18 % in every comparison; 10^3- and 10^4-triangle terrains
/// (2.8 k, 35 k nodes) were within the noise. Trees below the threshold keep the plain walk.
/// The answers are the same either way: the box's slack is at least the plain walk's
/// parameter pad, so the test in space takes one side only where the plain test would
/// (apart from the two tests' own rounding); unit tests compare both walks on 20 000 rays
/// and at segment ends a few ulps around the hits.
pub const KD_SPACE_TEST_MIN_NODES: usize = 1024;
// The test in space keeps every cell the plain walk's parameter pad keeps (see the slack's
// comment in beams::tol).
const _: () = assert!(KD_TRAVERSAL_COORD_PAD_REL >= KD_TRAVERSAL_PAD_REL);
/// The build's reference budget per triangle. The SAH alone does not bound the tree's size:
/// long thin triangles crossing each other or sharing a vertex (a disk as a fan of slivers
/// around its centre) make it split until the depth limit, each cell keeping most of them;
/// a fan of 4000 slivers gave 4.4 M nodes and 5.9 M references (1480 per triangle), one of
/// 20 000 (a 1 MB OBJ) took 44 s and 6.3 GB. Each node gets a share of the budget (the
/// root `max_refs_per_tri` N, children in proportion to their triangle counts) and becomes
/// a leaf when its best split would hold more references than its share, so the whole tree
/// holds at most that many. 16 leaves every tree of the benches and shipped scenes as it
/// was (1.0-5.1 references per triangle; a path's product of duplication factors stays far
/// below 16), checked node for node.
pub const KD_MAX_REFS_PER_TRI: f64 = 16.0;
/// References every tree may hold beyond [`KD_MAX_REFS_PER_TRI`] per triangle: small scenes
/// of a few long triangles duplicate them heavily and harmlessly (the 5 concave polygons of
/// `scenes/concave.toml`: 700 references for 138 triangles), and 2^16 references are 5 MB.
pub const KD_MIN_REF_BUDGET: u64 = 1 << 16;
/// Hard depth cap: the traversal stack holds one entry per level.
pub const MAX_DEPTH_CAP: usize = 60;
const STACK_SIZE: usize = MAX_DEPTH_CAP + 4;
/// Traversal stack indices are taken modulo `STACK_SIZE` (a power of two) with this mask, a
/// no-op (at most one entry per level is live and the depth is at most `MAX_DEPTH_CAP`) that
/// drops the bounds checks.
const STACK_MASK: usize = STACK_SIZE - 1;
const _: () = assert!(STACK_SIZE.is_power_of_two() && MAX_DEPTH_CAP < STACK_SIZE);

impl Default for KdParams {
    fn default() -> KdParams {
        KdParams {
            traversal_cost: KD_TRAVERSAL_COST,
            intersection_cost: KD_INTERSECTION_COST,
            empty_bonus: KD_EMPTY_BONUS,
            max_depth: None,
            max_refs_per_tri: KD_MAX_REFS_PER_TRI,
        }
    }
}

/// Size figures of a built tree.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct KdStats {
    pub nodes: usize,
    pub leaves: usize,
    pub empty_leaves: usize,
    /// Sum of leaf sizes (a triangle counts once per leaf holding it).
    pub prim_refs: usize,
    /// Deepest leaf (the root is depth 0).
    pub depth: usize,
    /// The depth limit the build used.
    pub depth_limit: usize,
}

/// Rays per packet of [`KdTree::intersect4`] / [`KdTree::occluded4`].
pub const PACKET: usize = 4;

/// The per-lane inputs of a packet walk.
struct Lanes {
    /// Per axis: the lanes' origins and reciprocal directions (0 where it overflows).
    o: [V4; 3],
    inv: [V4; 3],
    t_min: [f64; PACKET],
    t_max: [f64; PACKET],
    /// Lanes with a valid ray and interval.
    live: u8,
    /// Sign class per axis shared by the live lanes: 0 parallel, 1 positive, 2 negative,
    /// or [`MIXED`] (any-hit packets only).
    sign: [u8; 3],
    /// Per axis: the lanes with a positive component, as bits and as a lane mask.
    pos: [u8; 3],
    pos_v: [V4; 3],
}

/// Sign class of an axis whose lanes' components have both signs (any hit only).
const MIXED: u8 = 3;

/// A far cell still to visit by a packet: per lane entry and exit parameters, and the lanes
/// that reach it.
#[derive(Clone, Copy)]
struct Entry4 {
    node: u32,
    tn: V4,
    tf: V4,
    mask: u8,
}

/// A node packed in 16 bytes: `split` (inner) and `bits`: the low 2 bits are the axis (0..=2)
/// or 3 for a leaf, the other 30 the above child (inner) or the first prim index (leaf);
/// `count` is the leaf's number of prims, and in an inner node its flags [`EMPTY_BELOW`] and
/// [`EMPTY_ABOVE`] (set by [`KdTree::build_with`] once the tree is complete).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub(crate) struct Node {
    split: f64,
    bits: u32,
    count: u32,
}

const LEAF: u32 = 3;
/// Inner-node flag (in `count`): the below child is a leaf without triangles. The walks then
/// treat the cell as visited without loading the child (empty leaves, the empty space above a
/// height field that the SAH cuts off, were three quarters of the leaf visits of the terrain
/// bench's camera rays; benches/README.md, round 9).
const EMPTY_BELOW: u32 = 1;
/// Inner-node flag: the above child is a leaf without triangles (see [`EMPTY_BELOW`]).
const EMPTY_ABOVE: u32 = 2;

impl Node {
    fn inner(axis: usize, split: f64, above: u32) -> Node {
        debug_assert!(axis < 3 && above < (1 << 30));
        Node {
            split,
            bits: axis as u32 | (above << 2),
            count: 0,
        }
    }
    /// The node with its child index moved by `node_base` (inner) or its first prim by
    /// `prim_base` (leaf).
    fn shifted(self, node_base: u32, prim_base: u32) -> Node {
        let base = if self.bits & 3 == LEAF {
            prim_base
        } else {
            node_base
        };
        Node {
            bits: self.bits + (base << 2),
            ..self
        }
    }
    fn leaf(first: u32, count: u32) -> Node {
        debug_assert!(first < (1 << 30));
        Node {
            split: 0.0,
            bits: LEAF | (first << 2),
            count,
        }
    }
}

pub struct KdTree {
    tris: Vec<[DVec3; 3]>,
    nodes: Vec<Node>,
    prims: Vec<u32>,
    /// The corners of `tris[prims[i]]` at index `i`: a leaf's triangles lie contiguous in
    /// leaf order, so the traversal reads them without an indirection.
    leaf_tris: Vec<[DVec3; 3]>,
    bounds: Aabb,
    /// The largest |coordinate| of the root box (0 without triangles), for `t_reach`.
    extent: f64,
    depth_limit: usize,
}

impl KdTree {
    /// Builds the tree over triangles `tris` (indices into `positions`) with default
    /// parameters. Triangles with an index out of range or a non-finite corner are kept (so
    /// indices stay those of `tris`) but never hit and are in no leaf.
    pub fn build(positions: &[DVec3], tris: &[[u32; 3]]) -> KdTree {
        KdTree::build_with(positions, tris, &KdParams::default())
    }

    /// [`KdTree::build`] with explicit cost constants.
    pub fn build_with(positions: &[DVec3], tris: &[[u32; 3]], params: &KdParams) -> KdTree {
        let tris: Vec<[DVec3; 3]> = tris
            .iter()
            .map(|t| {
                t.map(|i| {
                    positions
                        .get(i as usize)
                        .copied()
                        .unwrap_or(DVec3::splat(f64::NAN))
                })
            })
            .collect();
        let bounds = tris
            .iter()
            .filter(|t| t.iter().all(|p| p.is_finite()))
            .fold(Aabb::EMPTY, |b, t| b.grow(t[0]).grow(t[1]).grow(t[2]));
        let extent = if bounds.is_empty() {
            0.0
        } else {
            bounds.min.abs().max(bounds.max.abs()).max_element()
        };
        let mut built = build::build(&tris, bounds, params);
        let leaf_tris = built.prims.iter().map(|&p| tris[p as usize]).collect();
        mark_empty_children(&mut built.nodes);
        KdTree {
            tris,
            nodes: built.nodes,
            prims: built.prims,
            leaf_tris,
            bounds,
            extent,
            depth_limit: built.max_depth,
        }
    }

    /// Bounds of all triangles (the root's box; empty without triangles).
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    pub fn root(&self) -> NodeId {
        NodeId(0)
    }

    pub fn node(&self, id: NodeId) -> NodeRef<'_> {
        let n = self.nodes[id.0 as usize];
        let kind = n.bits & 3;
        if kind == LEAF {
            let first = (n.bits >> 2) as usize;
            NodeRef::Leaf {
                prims: &self.prims[first..first + n.count as usize],
            }
        } else {
            NodeRef::Inner {
                axis: kind as usize,
                split: n.split,
                below: NodeId(id.0 + 1),
                above: NodeId(n.bits >> 2),
            }
        }
    }

    /// The corners of triangle `tri` as stored in the tree.
    pub fn triangle(&self, tri: u32) -> [DVec3; 3] {
        self.tris[tri as usize]
    }

    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Node count, leaf count, references and depth.
    pub fn stats(&self) -> KdStats {
        let mut s = KdStats {
            nodes: self.nodes.len(),
            depth_limit: self.depth_limit,
            ..KdStats::default()
        };
        let mut stack = vec![(0u32, 0usize)];
        while let Some((id, d)) = stack.pop() {
            match self.node(NodeId(id)) {
                NodeRef::Leaf { prims } => {
                    s.leaves += 1;
                    s.empty_leaves += prims.is_empty() as usize;
                    s.prim_refs += prims.len();
                    s.depth = s.depth.max(d);
                }
                NodeRef::Inner { below, above, .. } => {
                    stack.push((below.0, d + 1));
                    stack.push((above.0, d + 1));
                }
            }
        }
        s
    }

    /// Closest hit with `t_min < t < t_max`.
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        self.traverse::<false>(ray, t_min, t_max)
    }

    /// Whether anything is hit with `t_min < t < t_max`.
    pub fn occluded(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        self.traverse::<true>(ray, t_min, t_max).is_some()
    }

    /// Closest hits of four rays traced together as a packet (each with its own interval
    /// `t_min[i] < t < t_max[i]`). Each result is bit-identical to [`KdTree::intersect`] of
    /// that ray alone. Coherent rays (the same dominant axis and direction signs, such as
    /// the camera rays of one pixel) share one walk down the tree: one node load, one plane
    /// test in SIMD lanes (SSE2 on x86_64) and one branch per step, and one 4-lane triangle
    /// test per leaf triangle. Other packets are traced ray by ray.
    pub fn intersect4(
        &self,
        rays: &[Ray; PACKET],
        t_min: [f64; PACKET],
        t_max: [f64; PACKET],
    ) -> [Option<Hit>; PACKET] {
        self.traverse4::<false>(rays, t_min, t_max)
    }

    /// Any-hit answers of four rays traced together (see [`KdTree::intersect4`]); each is
    /// that of [`KdTree::occluded`] for the ray alone. Here the lanes may also differ in the
    /// sign of a direction component (shadow rays from one point to the samples of a light
    /// overhead), since the visiting order does not change an any-hit answer.
    pub fn occluded4(
        &self,
        rays: &[Ray; PACKET],
        t_min: [f64; PACKET],
        t_max: [f64; PACKET],
    ) -> [bool; PACKET] {
        self.traverse4::<true>(rays, t_min, t_max)
            .map(|h| h.is_some())
    }

    /// The packet traversal's dispatch: lanes with an invalid ray or interval hit nothing (as
    /// in [`KdTree::traverse`]); a packet whose valid rays differ in dominant axis or in the
    /// sign class (positive, negative, parallel) of a direction component is traced ray by
    /// ray, since its rays would visit the children in different orders (any hit: only
    /// parallel against not parallel).
    fn traverse4<const ANY: bool>(
        &self,
        rays: &[Ray; PACKET],
        t_min: [f64; PACKET],
        t_max: [f64; PACKET],
    ) -> [Option<Hit>; PACKET] {
        // Step 1: per axis, the lanes' origins and directions; the reciprocal with the
        // traversal's rule that an overflowing one makes the component parallel (0).
        let o: [V4; 3] = std::array::from_fn(|k| V4::new(rays.map(|r| r.origin[k])));
        let d: [V4; 3] = std::array::from_fn(|k| V4::new(rays.map(|r| r.dir[k])));
        let one = V4::splat(1.0);
        let zero = V4::splat(0.0);
        let raw = d.map(|dk| one.div(dk));
        let inv = raw.map(V4::finite_or_zero);
        // Step 2: live lanes: a non-empty interval and what `RayShear::new` accepts (finite
        // origin and direction, a nonzero dominant component, finite shear constants).
        let finite = |v: V4| v.sub(v).eq(zero);
        let mut live = V4::new(t_min).lt(V4::new(t_max));
        for k in 0..3 {
            live &= finite(o[k]) & finite(d[k]);
        }
        if live == 0 {
            return [None; PACKET];
        }
        // The dominant axis as `RayShear::new` picks it (x on ties with y or z, then y).
        let a = d.map(V4::abs);
        let on_x = a[0].ge(a[1]) & a[0].ge(a[2]);
        let on_y = !on_x & a[1].ge(a[2]);
        let kz = if on_x & live != 0 {
            0
        } else if on_y & live != 0 {
            1
        } else {
            2
        };
        let on_kz = [on_x, on_y, !on_x & !on_y][kz];
        let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
        let sz = raw[kz];
        let (sx, sy) = (d[kx].mul(sz), d[ky].mul(sz));
        let shear_ok = !d[kz].eq(zero) & finite(sx) & finite(sy) & finite(sz);
        // Step 3: the dominant axis and the sign class per axis (0 parallel, 1 positive, 2
        // negative) must be shared by all live lanes, or the packet is traced ray by ray; an
        // any-hit packet may mix positive and negative components of an axis ([`MIXED`]).
        let mut coherent = on_kz & live == live && shear_ok & live == live;
        let mut sign = [0u8; 3];
        let mut pos = [0u8; 3];
        for k in 0..3 {
            let par = !finite(raw[k]) & live;
            pos[k] = d[k].gt(zero) & !par & live;
            let uniform = pos[k] == 0 || pos[k] == live;
            coherent &= (par == 0 || par == live) && (ANY || uniform);
            sign[k] = if par != 0 {
                0
            } else if !uniform {
                MIXED
            } else if pos[k] != 0 {
                1
            } else {
                2
            };
        }
        if !coherent {
            return std::array::from_fn(|i| self.traverse::<ANY>(&rays[i], t_min[i], t_max[i]));
        }
        let sh = tri::Shear4::from_lanes(o, sx, sy, sz);
        let lanes = Lanes {
            o,
            inv,
            t_min,
            t_max,
            live,
            sign,
            pos,
            pos_v: d.map(|dk| dk.gt_mask(zero)),
        };
        match kz {
            0 => self.walk4::<ANY, 0>(&sh, &lanes),
            1 => self.walk4::<ANY, 1>(&sh, &lanes),
            _ => self.walk4::<ANY, 2>(&sh, &lanes),
        }
    }

    /// The packet form of [`KdTree::walk`]. Per lane it makes exactly the plain single-ray
    /// walk's decisions (the same interval arithmetic and comparisons), so each lane visits
    /// the same cells in the same order with the same intervals, tests the same triangles in
    /// the same order and stops at the same point (on trees where single rays test planes in
    /// space first, [`KD_SPACE_TEST_MIN_NODES`], the single ray's cells are those of the plain
    /// walk up to rounding, and its answers the same); the packet descends into a child when any of
    /// its active lanes does, with the others masked off. (On a [`MIXED`] axis of an any-hit
    /// packet some lanes visit their two cells in the other order; without a hit a lane
    /// visits all its cells either way, so its answer is the same.)
    // Not inlined: six instantiations of a large loop; callgrind counted the same
    // instructions per ray inlined or not, and the callers stay small.
    #[inline(never)]
    fn walk4<const ANY: bool, const KZ: usize>(
        &self,
        shear: &tri::Shear4,
        lanes: &Lanes,
    ) -> [Option<Hit>; PACKET] {
        const ALL: u8 = (1 << PACKET) - 1;
        let (t_min, t_max) = (lanes.t_min, lanes.t_max);
        let (ov, iv) = (&lanes.o, &lanes.inv);
        let pad_rel = V4::splat(KD_TRAVERSAL_PAD_REL);
        // The pad, at most f64::MAX: for an infinite parameter (a subnormal direction
        // component) the padded bounds stay infinite instead of inf - inf = NaN.
        let pad = |t: V4| t.abs().mul(pad_rel).min_sel(V4::splat(f64::MAX));
        // Step 1: clip the lanes to the root box, as `walk` does: a parallel axis tests the
        // origins; else the entry and exit parameters (ordered by the axis's sign), padded.
        // (`max_sel` / `min_sel` with the new value first keep the old one for a NaN, as
        // `f64::max` / `min` do.)
        // Lane by lane `t_reach`, the same operations in the same order.
        let l = ov[0]
            .abs()
            .max_sel(ov[1].abs())
            .max_sel(ov[2].abs())
            .add(V4::splat(self.extent));
        let reach = l
            .mul(iv[KZ].abs())
            .mul(V4::splat(KD_TRAVERSAL_REACH_REL))
            .min_sel(V4::splat(f64::MAX));
        let (mut tn, mut tf) = (V4::new(t_min).sub(reach), V4::new(t_max).add(reach));
        let mut mask = lanes.live;
        for k in 0..3 {
            let (lo, hi) = (V4::splat(self.bounds.min[k]), V4::splat(self.bounds.max[k]));
            if lanes.sign[k] == 0 {
                mask &= ov[k].not_lt(lo) & ov[k].not_gt(hi);
            } else {
                let a = lo.sub(ov[k]).mul(iv[k]);
                let b = hi.sub(ov[k]).mul(iv[k]);
                let (a, b) = match lanes.sign[k] {
                    1 => (a, b),
                    MIXED => {
                        let pv = lanes.pos_v[k];
                        (V4::blend(pv, a, b), V4::blend(pv, b, a))
                    }
                    _ => (b, a),
                };
                tn = a.sub(pad(a)).max_sel(tn);
                tf = b.add(pad(b)).min_sel(tf);
            }
        }
        mask &= tn.not_gt(tf);
        let mut best: [Option<Hit>; PACKET] = [None; PACKET];
        let mut t_best = t_max;
        if mask == 0 {
            return best;
        }
        let t_min4 = V4::new(t_min);
        let mut t_best4 = V4::new(t_max);
        // Lanes finished (hit in the cell just left, or any hit found); lanes with a hit.
        let mut done = !mask & ALL;
        let mut hits = 0u8;
        let mut stack = [const { MaybeUninit::<Entry4>::uninit() }; STACK_SIZE];
        let mut sp = 0;
        let mut node = 0u32;
        'walk: loop {
            debug_assert!((node as usize) < self.nodes.len() && sp < STACK_SIZE && mask != 0);
            let n = self.load(node);
            let kind = n.bits & 3;
            // Leaving the block: pop the next cell (an any-hit packet's next cell is an empty
            // leaf, known from the flags: visiting it would change nothing).
            'pop: {
                if kind != LEAF {
                    // Step 2: per lane the single ray's choice; the packet goes near first when
                    // any lane does, the far cell pushed for the lanes that reach it.
                    let k = kind as usize;
                    let below = node + 1;
                    let above = n.bits >> 2;
                    let s = lanes.sign[k];
                    let split = V4::splat(n.split);
                    if s == 0 {
                        // Parallel lanes: one side each, both for a lane in the plane.
                        let mb = ov[k].not_gt(split) & mask;
                        let ma = ov[k].not_lt(split) & mask;
                        if mb != 0 {
                            if ma != 0 {
                                stack[sp & STACK_MASK].write(Entry4 {
                                    node: above,
                                    tn,
                                    tf,
                                    mask: ma,
                                });
                                sp += 1;
                            }
                            node = below;
                            mask = mb;
                        } else {
                            node = above;
                            mask = ma;
                        }
                        continue 'walk;
                    }
                    let tp = split.sub(ov[k]).mul(iv[k]);
                    let pd = pad(tp);
                    let (lo, hi) = (tp.sub(pd), tp.add(pd));
                    // `walk`: lo > tf near only, hi < tn far only, else both.
                    let gn = hi.not_lt(tn) & mask;
                    let gf = lo.not_gt(tf) & mask;
                    if ANY && s == MIXED {
                        // Any hit, lanes of both signs: each lane gets its own near and far cell
                        // (as alone), the packet visits below first. The order does not change
                        // an any-hit answer: without a hit a lane visits all its cells either way.
                        let pos = lanes.pos[k];
                        let pv = lanes.pos_v[k];
                        let (far_tn, near_tf) = (lo.max_sel(tn), hi.min_sel(tf));
                        let mb = (gn & pos) | (gf & !pos);
                        let ma = (gf & pos) | (gn & !pos);
                        let (b_tn, b_tf) = (V4::blend(pv, tn, far_tn), V4::blend(pv, near_tf, tf));
                        let (a_tn, a_tf) = (V4::blend(pv, far_tn, tn), V4::blend(pv, tf, near_tf));
                        // Empty leaves need no visit (any hit: nothing to test, no exit test).
                        let mb = if n.count & EMPTY_BELOW != 0 { 0 } else { mb };
                        let ma = if n.count & EMPTY_ABOVE != 0 { 0 } else { ma };
                        if mb != 0 {
                            if ma != 0 {
                                stack[sp & STACK_MASK].write(Entry4 {
                                    node: above,
                                    tn: a_tn,
                                    tf: a_tf,
                                    mask: ma,
                                });
                                sp += 1;
                            }
                            (node, tn, tf, mask) = (below, b_tn, b_tf, mb);
                        } else if ma != 0 {
                            (node, tn, tf, mask) = (above, a_tn, a_tf, ma);
                        } else {
                            break 'pop;
                        }
                        continue 'walk;
                    }
                    let (near, far, near_empty, far_empty) = if s == 1 {
                        (below, above, EMPTY_BELOW, EMPTY_ABOVE)
                    } else {
                        (above, below, EMPTY_ABOVE, EMPTY_BELOW)
                    };
                    // Any hit: an empty leaf is not visited (nothing to test, no exit test), so
                    // its lanes go on as after the visit; closest hit visits it for its exit test.
                    let (gn, gf) = if ANY {
                        (
                            if n.count & near_empty != 0 { 0 } else { gn },
                            if n.count & far_empty != 0 { 0 } else { gf },
                        )
                    } else {
                        (gn, gf)
                    };
                    if gn != 0 {
                        if gf != 0 {
                            stack[sp & STACK_MASK].write(Entry4 {
                                node: far,
                                tn: lo.max_sel(tn),
                                tf,
                                mask: gf,
                            });
                            sp += 1;
                        }
                        node = near;
                        tf = hi.min_sel(tf);
                        mask = gn;
                    } else if gf != 0 {
                        // Far only for every lane that goes on: the near cell is not reached or
                        // (any hit) empty, so take `lo.max_sel(tn)` (their `tn` in the first case).
                        node = far;
                        tn = lo.max_sel(tn);
                        mask = gf;
                    } else {
                        break 'pop;
                    }
                    continue 'walk;
                }
                // Step 3: leaf: each triangle against every active lane, in the leaf's order.
                let (tris, prims) = self.leaf_slices(n);
                let mut testing = mask;
                for (tri, &p) in tris.iter().zip(prims) {
                    let (m, t, u, v) = shear.hit::<KZ, ANY>(tri, t_min4, t_best4, testing);
                    if m == 0 {
                        continue;
                    }
                    let (ta, ua, va) = (t.to_array(), u.to_array(), v.to_array());
                    for i in 0..PACKET {
                        if m & (1 << i) != 0 {
                            t_best[i] = ta[i];
                            best[i] = Some(Hit {
                                t: ta[i],
                                tri: p,
                                u: ua[i],
                                v: va[i],
                            });
                        }
                    }
                    t_best4 = V4::new(t_best);
                    hits |= m;
                    if ANY {
                        testing &= !m;
                        if testing == 0 {
                            break;
                        }
                    }
                }
                // Step 4: a lane is done when its hit lies in this cell (any hit: when it has
                // one); pop the next cell that still has lanes to visit.
                if mask & hits != 0 {
                    if ANY {
                        done |= mask & hits;
                    } else {
                        let tfa = tf.to_array();
                        for i in 0..PACKET {
                            if mask & hits & (1 << i) != 0 && t_best[i] <= tfa[i] {
                                done |= 1 << i;
                            }
                        }
                    }
                }
            }
            loop {
                if done == ALL || sp == 0 {
                    return best;
                }
                sp -= 1;
                // SAFETY: every entry below the old `sp` was written by a push above.
                let e = unsafe { stack[sp & STACK_MASK].assume_init() };
                let mut m = e.mask & !done;
                if m & hits != 0 {
                    let a = e.tn.to_array();
                    for i in 0..PACKET {
                        if m & hits & (1 << i) != 0 && t_best[i] < a[i] {
                            done |= 1 << i;
                            m &= !(1 << i);
                        }
                    }
                }
                if m != 0 {
                    node = e.node;
                    tn = e.tn;
                    tf = e.tf;
                    mask = m;
                    break;
                }
            }
        }
    }

    /// Ordered front-to-back traversal; `ANY`: return the first hit found. Chooses the walk
    /// once per ray: with the test in space or not (the tree's size), then the dominant axis.
    #[inline]
    fn traverse<const ANY: bool>(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        let shear = tri::RayShear::new(ray.origin, ray.dir)?;
        if t_min.is_nan() || t_max.is_nan() || t_min >= t_max {
            return None;
        }
        if self.nodes.len() >= KD_SPACE_TEST_MIN_NODES {
            self.walk_on::<ANY, true>(&shear, ray, t_min, t_max)
        } else {
            self.walk_on::<ANY, false>(&shear, ray, t_min, t_max)
        }
    }

    /// [`KdTree::walk`] for the ray's dominant axis (`shear.kz`), so the triangle test has its
    /// axes as constants.
    #[inline(always)]
    fn walk_on<const ANY: bool, const SPACE: bool>(
        &self,
        shear: &tri::RayShear,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
    ) -> Option<Hit> {
        match shear.kz {
            0 => self.walk::<ANY, 0, SPACE>(shear, ray, t_min, t_max),
            1 => self.walk::<ANY, 1, SPACE>(shear, ray, t_min, t_max),
            _ => self.walk::<ANY, 2, SPACE>(shear, ray, t_min, t_max),
        }
    }

    /// The traversal of [`KdTree::traverse`] for a ray with dominant axis `KZ`; `SPACE`: with
    /// the test in space first (see [`KD_SPACE_TEST_MIN_NODES`]).
    fn walk<const ANY: bool, const KZ: usize, const SPACE: bool>(
        &self,
        shear: &tri::RayShear,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
    ) -> Option<Hit> {
        let o = ray.origin.to_array();
        // Direction components whose reciprocal overflows count as 0 (parallel to planes), so
        // no 0 * inf occurs; the triangle test still uses the true direction.
        let mut d = ray.dir.to_array();
        let mut inv = [0.0; 3];
        for k in 0..3 {
            inv[k] = 1.0 / d[k];
            if !inv[k].is_finite() {
                d[k] = 0.0;
                inv[k] = 0.0;
            }
        }
        // At most f64::MAX, so the padded bounds of an infinite parameter (a subnormal
        // direction component: finite reciprocal, overflowing product) stay infinite on the
        // right side instead of becoming inf - inf = NaN, which the comparisons read as
        // "both cells, whole interval" and the early exit then trusted.
        let pad = |t: f64| lesser(t.abs() * KD_TRAVERSAL_PAD_REL, f64::MAX);
        // Step 1: clip the ray to the root box (slabs; parallel axes test the origin). The
        // walk's segment starts `reach` before t_min and ends `reach` after t_max: a
        // triangle's `t` can be off by more than the relative pad when the triangle is far
        // from the origin compared with t (an origin close to a large face), and the cell
        // holding such a hit must not be dropped. The leaf tests keep the exact bounds.
        let reach = self.t_reach(o, inv[KZ]);
        let (mut tn, mut tf) = (t_min - reach, t_max + reach);
        for k in 0..3 {
            let (lo, hi) = (self.bounds.min[k], self.bounds.max[k]);
            if d[k] == 0.0 {
                if !(o[k] >= lo && o[k] <= hi) {
                    return None;
                }
            } else {
                let (a, b) = ((lo - o[k]) * inv[k], (hi - o[k]) * inv[k]);
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                tn = tn.max(a - pad(a));
                tf = tf.min(b + pad(b));
            }
        }
        if tn > tf {
            return None;
        }
        // `SPACE`: the segment [tn, tf] as a padded box in space (unused otherwise).
        let mut seg = SegmentBox::new::<SPACE>(o, d, tn, tf);
        // Far cells still to visit: (node, t_near, t_far). Left uninitialised: zeroing 1.5 KB
        // per ray costs as much as a small scene's whole traversal.
        let mut stack = [const { MaybeUninit::<(u32, f64, f64)>::uninit() }; STACK_SIZE];
        let mut sp = 0;
        let mut node = 0u32;
        let mut best: Option<Hit> = None;
        let mut t_best = t_max;
        'walk: loop {
            debug_assert!((node as usize) < self.nodes.len() && sp < STACK_SIZE);
            let n = self.load(node);
            let kind = n.bits & 3;
            // Leaving the block: the cell [tn, tf] is done (a leaf's triangles tested, or an
            // empty leaf, known from its parent's flags and never loaded); `continue`: `node`
            // is the next node to visit.
            'cell: {
                if kind == LEAF {
                    // Step 3: leaf: test its triangles against (t_min, t_best).
                    let (tris, prims) = self.leaf_slices(n);
                    for (tri, &p) in tris.iter().zip(prims) {
                        if let Some((t, u, v)) = shear.hit::<KZ, ANY>(tri, t_min, t_best) {
                            let h = Hit { t, tri: p, u, v };
                            if ANY {
                                return Some(h);
                            }
                            t_best = t;
                            best = Some(h);
                        }
                    }
                    break 'cell;
                }
                // Step 2: inner node: descend into the near child, push the far one if the
                // ray reaches it within [tn, tf]. A child that is an empty leaf
                // ([`EMPTY_BELOW`], [`EMPTY_ABOVE`]) is not entered: the walk goes on as
                // after visiting it (its cell's exit test, then the next cell).
                let k = kind as usize;
                let below = node + 1;
                let above = n.bits >> 2;
                // First in space: a plane beyond the segment's padded box on either side
                // leaves one child, decided straight from the node's split (no ray parameter
                // on the branch's dependency chain). Only a plane inside the box takes the
                // parameter tests below.
                if SPACE && n.split > seg.hi[k] {
                    if n.count & EMPTY_BELOW != 0 {
                        break 'cell;
                    }
                    node = below;
                    continue 'walk;
                }
                if SPACE && n.split < seg.lo[k] {
                    if n.count & EMPTY_ABOVE != 0 {
                        break 'cell;
                    }
                    node = above;
                    continue 'walk;
                }
                // The plane lies beyond [tn, tf]: near child only; before it: far child only;
                // else both, the far cell pushed and the near one ending at the plane. One
                // copy per direction sign: as branches (well predicted along a ray) they keep
                // the next node's address off the split computation's latency. `tn`, `tf`, `tp`
                // and its padded bounds are never NaN (`tp` may be infinite, its pad is at
                // most f64::MAX), so the selections below are one maxsd / minsd each.
                // Both cells with an empty near one: its exit test, then straight on to the
                // far cell, as a push, the empty leaf and the pop would (the pop's own test,
                // `t_best < far_tn`, is implied: `far_tn <= tf_near`).
                let dk = d[k];
                if dk > 0.0 {
                    let tp = (n.split - o[k]) * inv[k];
                    let (lo, hi) = (tp - pad(tp), tp + pad(tp));
                    if lo > tf {
                        if n.count & EMPTY_BELOW != 0 {
                            break 'cell;
                        }
                        node = below;
                    } else if hi < tn {
                        if n.count & EMPTY_ABOVE != 0 {
                            break 'cell;
                        }
                        node = above;
                    } else {
                        let far_tn = if lo > tn { lo } else { tn };
                        let tf_near = if hi < tf { hi } else { tf };
                        if n.count & EMPTY_BELOW != 0 {
                            debug_assert!(far_tn <= tf_near);
                            if best.is_some() && t_best <= tf_near {
                                return best;
                            }
                            node = above;
                            tn = far_tn;
                            if SPACE {
                                seg.set(tn, tf);
                            }
                            continue 'walk;
                        }
                        // Any hit: an empty far cell would only be popped (no exit test
                        // without a hit), so it is not pushed.
                        if !(ANY && n.count & EMPTY_ABOVE != 0) {
                            stack[sp & STACK_MASK].write((above, far_tn, tf));
                            sp += 1;
                        }
                        node = below;
                        tf = tf_near;
                        if SPACE {
                            seg.end_at(tf);
                        }
                    }
                } else if dk < 0.0 {
                    let tp = (n.split - o[k]) * inv[k];
                    let (lo, hi) = (tp - pad(tp), tp + pad(tp));
                    if lo > tf {
                        if n.count & EMPTY_ABOVE != 0 {
                            break 'cell;
                        }
                        node = above;
                    } else if hi < tn {
                        if n.count & EMPTY_BELOW != 0 {
                            break 'cell;
                        }
                        node = below;
                    } else {
                        let far_tn = if lo > tn { lo } else { tn };
                        let tf_near = if hi < tf { hi } else { tf };
                        if n.count & EMPTY_ABOVE != 0 {
                            debug_assert!(far_tn <= tf_near);
                            if best.is_some() && t_best <= tf_near {
                                return best;
                            }
                            node = below;
                            tn = far_tn;
                            if SPACE {
                                seg.set(tn, tf);
                            }
                            continue 'walk;
                        }
                        // Any hit: an empty far cell would only be popped (no exit test
                        // without a hit), so it is not pushed.
                        if !(ANY && n.count & EMPTY_BELOW != 0) {
                            stack[sp & STACK_MASK].write((below, far_tn, tf));
                            sp += 1;
                        }
                        node = above;
                        tf = tf_near;
                        if SPACE {
                            seg.end_at(tf);
                        }
                    }
                } else if o[k] < n.split {
                    // Parallel: one side, or both when the ray lies in the plane (empty
                    // children then visited as leaves).
                    node = below;
                } else if o[k] > n.split {
                    node = above;
                } else {
                    stack[sp & STACK_MASK].write((above, tn, tf));
                    sp += 1;
                    node = below;
                }
                continue 'walk;
            }
            // Step 4: early exit when the hit lies in this cell, else pop the next cell.
            if best.is_some() && t_best <= tf {
                return best;
            }
            if sp == 0 {
                return best;
            }
            sp -= 1;
            // SAFETY: every entry below the old `sp` was written by a push above.
            let (nd, a, b) = unsafe { stack[sp & STACK_MASK].assume_init() };
            if best.is_some() && t_best < a {
                return best;
            }
            node = nd;
            tn = a;
            tf = b;
            if SPACE {
                seg.set(tn, tf);
            }
        }
    }

    /// How far a walk's segment reaches beyond [t_min, t_max] (see `walk`): a bound on the
    /// triangle test's absolute rounding in t for a ray from `o` with `inv_kz` = 1 / (its
    /// dominant direction component), `KD_TRAVERSAL_REACH_REL` times a bound on every
    /// |p_k - o_k| of a corner p (the largest |o_k| plus the root box's largest |coordinate|)
    /// over |d_kz|. At most f64::MAX, so `t_min - reach` is never inf - inf.
    #[inline(always)]
    fn t_reach(&self, o: [f64; 3], inv_kz: f64) -> f64 {
        let l = greater(greater(o[0].abs(), o[1].abs()), o[2].abs()) + self.extent;
        lesser(l * inv_kz.abs() * KD_TRAVERSAL_REACH_REL, f64::MAX)
    }

    /// Node `node` of a traversal (the root or a child index read from the tree), without a
    /// bounds check.
    #[inline(always)]
    fn load(&self, node: u32) -> Node {
        debug_assert!((node as usize) < self.nodes.len());
        // SAFETY: `node` is the root (0, and `nodes` is never empty) or a child index stored
        // by the build, which are in range (checked by `validate`); the tree is immutable
        // after the build.
        unsafe { *self.nodes.get_unchecked(node as usize) }
    }

    /// The corners and the indices of leaf `n`'s triangles, without bounds checks.
    #[inline(always)]
    fn leaf_slices(&self, n: Node) -> (&[[DVec3; 3]], &[u32]) {
        debug_assert!(n.bits & 3 == LEAF);
        let first = (n.bits >> 2) as usize;
        let end = first + n.count as usize;
        debug_assert!(end <= self.prims.len() && self.leaf_tris.len() == self.prims.len());
        // SAFETY: the build stores leaf ranges inside `prims`, and `leaf_tris` has the same
        // length (both checked by `validate`); the tree is immutable after the build.
        unsafe {
            (
                self.leaf_tris.get_unchecked(first..end),
                self.prims.get_unchecked(first..end),
            )
        }
    }

    /// A copy of the tree whose inner nodes do not flag their empty-leaf children, so every
    /// walk visits the empty leaves (the walks before round 9; same answers). For
    /// benchmarking the flags against their absence in one run only; `validate` rejects it.
    #[doc(hidden)]
    pub fn without_empty_leaf_flags(&self) -> KdTree {
        let mut nodes = self.nodes.clone();
        for n in nodes.iter_mut().filter(|n| n.bits & 3 != LEAF) {
            n.count = 0;
        }
        KdTree {
            tris: self.tris.clone(),
            nodes,
            prims: self.prims.clone(),
            leaf_tris: self.leaf_tris.clone(),
            ..*self
        }
    }

    /// Checks every invariant of the tree: node and prim indices in range, children after
    /// their parent (so no cycles) and every node reached exactly once, split planes inside
    /// the parent box, depth within the limit, every leaf triangle touching the leaf box,
    /// and no triangle lost: each triangle is in every leaf its clipped part reaches (with
    /// the build's convention for triangles on a split plane).
    pub fn validate(&self) -> Result<(), String> {
        let nn = self.nodes.len();
        if nn == 0 {
            return Err("no nodes".into());
        }
        let mut seen = vec![false; nn];
        // Structure, with each node's box.
        let mut boxes = vec![Aabb::EMPTY; nn];
        let mut stack = vec![(0u32, self.bounds, 0usize)];
        while let Some((id, bx, depth)) = stack.pop() {
            let i = id as usize;
            if i >= nn {
                return Err(format!("node index {i} out of range ({nn} nodes)"));
            }
            if seen[i] {
                return Err(format!("node {i} reached twice"));
            }
            seen[i] = true;
            boxes[i] = bx;
            if depth > self.depth_limit {
                return Err(format!("node {i} at depth {depth} > {}", self.depth_limit));
            }
            let n = self.nodes[i];
            if n.bits & 3 == LEAF {
                let first = (n.bits >> 2) as usize;
                let end = first + n.count as usize;
                if end > self.prims.len() {
                    return Err(format!("leaf {i} prims {first}..{end} out of range"));
                }
                if self.leaf_tris.len() != self.prims.len() {
                    return Err("leaf triangle copies out of step with the prims".into());
                }
                for (j, &p) in (first..end).zip(&self.prims[first..end]) {
                    let Some(t) = self.tris.get(p as usize) else {
                        return Err(format!("leaf {i} has invalid triangle {p}"));
                    };
                    if self.leaf_tris[j] != *t {
                        return Err(format!("leaf {i}: copy of triangle {p} differs"));
                    }
                    let tb = Aabb::from_points(t);
                    if !(tb.min.cmple(bx.max).all() && bx.min.cmple(tb.max).all()) {
                        return Err(format!("leaf {i}: triangle {p} misses the leaf box"));
                    }
                }
                continue;
            }
            let NodeRef::Inner {
                axis,
                split,
                below,
                above,
            } = self.node(NodeId(id))
            else {
                unreachable!()
            };
            if !(bx.min[axis] <= split && split <= bx.max[axis]) {
                return Err(format!(
                    "node {i}: split {split} outside the box on axis {axis}"
                ));
            }
            if above.0 <= id || above.0 as usize >= nn || below.0 as usize >= nn {
                return Err(format!("node {i}: bad children {}, {}", below.0, above.0));
            }
            if n.count != empty_flags(&self.nodes, i) {
                return Err(format!("node {i}: empty-child flags {} wrong", n.count));
            }
            let (lb, rb) = bx.split(axis, split);
            stack.push((below.0, lb, depth + 1));
            stack.push((above.0, rb, depth + 1));
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(format!("node {i} unreachable"));
        }
        // No triangle lost: descend each triangle with its clipped bounds.
        for (t, corners) in self.tris.iter().enumerate() {
            if !corners.iter().all(|p| p.is_finite()) {
                continue;
            }
            let mut todo = vec![(0u32, build::clip_bounds(corners, &self.bounds))];
            while let Some((id, cb)) = todo.pop() {
                match self.node(NodeId(id)) {
                    NodeRef::Leaf { prims } => {
                        if prims.binary_search(&(t as u32)).is_err() {
                            return Err(format!("triangle {t} missing from leaf {id}"));
                        }
                    }
                    NodeRef::Inner {
                        axis,
                        split,
                        below,
                        above,
                    } => {
                        let (lo, hi) = (cb.min[axis], cb.max[axis]);
                        if lo == hi && lo == split {
                            // In the plane: one side must hold it.
                            let in_b = self.reaches_leaf_with(below, t as u32);
                            let in_a = self.reaches_leaf_with(above, t as u32);
                            match (in_b, in_a) {
                                (true, _) => todo.push((below.0, cb)),
                                (_, true) => todo.push((above.0, cb)),
                                _ => return Err(format!("planar triangle {t} lost at {id}")),
                            }
                        } else if hi <= split {
                            todo.push((below.0, cb));
                        } else if lo >= split {
                            todo.push((above.0, cb));
                        } else {
                            let (lb, rb) = boxes[id as usize].split(axis, split);
                            todo.push((below.0, build::clip_bounds(corners, &lb)));
                            todo.push((above.0, build::clip_bounds(corners, &rb)));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Whether some leaf under `id` holds `tri`.
    fn reaches_leaf_with(&self, id: NodeId, tri: u32) -> bool {
        match self.node(id) {
            NodeRef::Leaf { prims } => prims.binary_search(&tri).is_ok(),
            NodeRef::Inner { below, above, .. } => {
                self.reaches_leaf_with(below, tri) || self.reaches_leaf_with(above, tri)
            }
        }
    }
}

/// Sets every inner node's [`EMPTY_BELOW`] / [`EMPTY_ABOVE`] flags from its children.
fn mark_empty_children(nodes: &mut [Node]) {
    for i in 0..nodes.len() {
        if nodes[i].bits & 3 != LEAF {
            nodes[i].count = empty_flags(nodes, i);
        }
    }
}

/// The flags inner node `i` should carry (its children are in range: built or validated).
fn empty_flags(nodes: &[Node], i: usize) -> u32 {
    let empty = |c: usize| nodes[c].bits & 3 == LEAF && nodes[c].count == 0;
    let above = (nodes[i].bits >> 2) as usize;
    u32::from(empty(i + 1)) * EMPTY_BELOW + u32::from(empty(above)) * EMPTY_ABOVE
}

/// The test in space of the single-ray walk ([`KD_SPACE_TEST_MIN_NODES`]): the ray's segment
/// [tn, tf] in the current cell as a box, `lo[k]..hi[k]` per axis, that contains the exact
/// segment. Its end points `o + t d` ([`along`]) are widened on each side by `m[k]`:
/// `KD_TRAVERSAL_COORD_PAD_REL` times the largest |o_k| + |t d_k| on the root segment, plus
/// the smallest normal number. Every later cell's [tn, tf] lies inside the root's and |t d_k|
/// is convex in t, so that bound holds for every cell. Arrays of four so that an update is
/// one vector operation per step; the fourth lane (o = d = 0, slack the smallest normal
/// number) is never read.
struct SegmentBox {
    o: [f64; 4],
    d: [f64; 4],
    m: [f64; 4],
    /// The segment's point at tn (kept while the cell's far end moves).
    near: [f64; 4],
    lo: [f64; 4],
    hi: [f64; 4],
}

impl SegmentBox {
    /// The box of the root segment; all zeros (never read) when `!SPACE`.
    #[inline(always)]
    fn new<const SPACE: bool>(o: [f64; 3], d: [f64; 3], tn: f64, tf: f64) -> SegmentBox {
        let mut b = SegmentBox {
            o: [o[0], o[1], o[2], 0.0],
            d: [d[0], d[1], d[2], 0.0],
            m: [0.0; 4],
            near: [0.0; 4],
            lo: [0.0; 4],
            hi: [0.0; 4],
        };
        if SPACE {
            for k in 0..4 {
                let td = greater((tn * b.d[k]).abs(), (tf * b.d[k]).abs());
                b.m[k] = (b.o[k].abs() + td) * KD_TRAVERSAL_COORD_PAD_REL + f64::MIN_POSITIVE;
            }
            b.set(tn, tf);
        }
        b
    }

    /// The box of [tn, tf] (after a pop).
    #[inline(always)]
    fn set(&mut self, tn: f64, tf: f64) {
        for k in 0..4 {
            self.near[k] = along(self.o[k], tn, self.d[k]);
        }
        self.end_at(tf);
    }

    /// The box of [tn, tf] with the far end moved to `tf` (the near cell of a split plane).
    #[inline(always)]
    fn end_at(&mut self, tf: f64) {
        for k in 0..4 {
            let far = along(self.o[k], tf, self.d[k]);
            self.lo[k] = lesser(self.near[k], far) - self.m[k];
            self.hi[k] = greater(self.near[k], far) + self.m[k];
        }
    }
}

/// `o + t d`, fused where the CPU has FMA (one rounding), else a product and a sum (two); the
/// test in space's slack covers either (see `KD_TRAVERSAL_COORD_PAD_REL`). Without FMA,
/// `f64::mul_add` would be a library call.
#[inline(always)]
fn along(o: f64, t: f64, d: f64) -> f64 {
    if cfg!(target_feature = "fma") {
        t.mul_add(d, o)
    } else {
        t * d + o
    }
}

/// The smaller of two numbers that are not NaN (one `minsd`; `f64::min` adds a NaN check).
#[inline(always)]
fn lesser(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// The larger of two numbers that are not NaN (one `maxsd`).
#[inline(always)]
fn greater(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Appends the 12 triangles of the axis-aligned box `lo..hi` to `(p, t)`.
    pub(super) fn add_box(p: &mut Vec<DVec3>, t: &mut Vec<[u32; 3]>, lo: DVec3, hi: DVec3) {
        let b = p.len() as u32;
        p.extend((0..8).map(|c| {
            DVec3::new(
                if c & 1 != 0 { hi.x } else { lo.x },
                if c & 2 != 0 { hi.y } else { lo.y },
                if c & 4 != 0 { hi.z } else { lo.z },
            )
        }));
        for q in [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ] {
            t.push([b + q[0], b + q[1], b + q[2]]);
            t.push([b + q[0], b + q[2], b + q[3]]);
        }
    }

    /// 192 axis-aligned boxes (8 x 8 x 3) with faces in many shared planes.
    fn box_grid() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let (mut p, mut t) = (Vec::new(), Vec::new());
        for i in 0..8 {
            for j in 0..8 {
                for l in 0..3 {
                    let lo = DVec3::new(i as f64, j as f64, 1.5 * l as f64);
                    add_box(&mut p, &mut t, lo, lo + DVec3::new(0.5, 0.625, 0.75));
                }
            }
        }
        (p, t)
    }

    fn quad_box() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        // Unit cube, 12 triangles.
        let (mut p, mut t) = (Vec::new(), Vec::new());
        add_box(&mut p, &mut t, DVec3::ZERO, DVec3::ONE);
        (p, t)
    }

    /// Xorshift uniforms in [0, 1) for the tests below.
    fn uniforms(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A uniformly random point of triangle `c`, from the uniforms `f`.
    fn point_in(c: &[DVec3; 3], f: &mut impl FnMut() -> f64) -> DVec3 {
        let (a, b) = (f(), f());
        let (a, b) = if a + b > 1.0 {
            (1.0 - a, 1.0 - b)
        } else {
            (a, b)
        };
        c[0] + a * (c[1] - c[0]) + b * (c[2] - c[0])
    }

    /// Closest and any hit of the plain walk and of the walk with the test in space:
    /// `[plain closest, space closest, plain any, space any]`; `None` for a ray
    /// `RayShear::new` refuses.
    fn both_walks(kd: &KdTree, ray: &Ray, t_min: f64, t_max: f64) -> Option<[Option<Hit>; 4]> {
        let shear = tri::RayShear::new(ray.origin, ray.dir)?;
        Some([
            kd.walk_on::<false, false>(&shear, ray, t_min, t_max),
            kd.walk_on::<false, true>(&shear, ray, t_min, t_max),
            kd.walk_on::<true, false>(&shear, ray, t_min, t_max),
            kd.walk_on::<true, true>(&shear, ray, t_min, t_max),
        ])
    }

    /// The single-ray walk with and without the test in space give the same hits, bit for
    /// bit, on a tree large enough for either: a grid of tilted quads (planes of many nodes
    /// shared by many rays), rays from all directions, some nearly parallel to an axis.
    #[test]
    fn the_walk_in_space_gives_the_plain_walks_answers() {
        let n = 24;
        let mut p = Vec::new();
        let mut t = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f64, j as f64);
                let z = |a: f64, b: f64| 0.3 * (a * 0.7).sin() * (b * 0.4).cos();
                let base = p.len() as u32;
                for (a, b) in [(x, y), (x + 1.0, y), (x + 1.0, y + 1.0), (x, y + 1.0)] {
                    p.push(DVec3::new(a, b, z(a, b) + 0.1 * ((i + j) % 3) as f64));
                }
                t.push([base, base + 1, base + 2]);
                t.push([base, base + 2, base + 3]);
            }
        }
        let kd = KdTree::build(&p, &t);
        assert!(
            kd.nodes.len() >= KD_SPACE_TEST_MIN_NODES,
            "{} nodes",
            kd.nodes.len()
        );
        let mut f = uniforms(0x2545_f491_4f6c_dd1d);
        let (mut hits, mut differ) = (0, 0);
        for r in 0..20_000 {
            let origin = DVec3::new(f() * 30.0 - 3.0, f() * 30.0 - 3.0, f() * 4.0 - 2.0);
            let mut dir = DVec3::new(f() - 0.5, f() - 0.5, f() - 0.5);
            if r % 5 == 0 {
                dir[r % 3] = [0.0, 1e-308, -1e-20][r % 3];
            }
            let ray = Ray { origin, dir };
            let t_max = if r % 2 == 0 {
                f64::INFINITY
            } else {
                f() * 20.0
            };
            let Some([plain, space, plain_any, space_any]) = both_walks(&kd, &ray, 0.0, t_max)
            else {
                continue;
            };
            hits += plain.is_some() as usize;
            differ += (plain != space) as usize + (plain_any != space_any) as usize;
            assert_eq!(plain.is_some(), plain_any.is_some(), "ray {r}");
        }
        assert!(hits > 3000, "only {hits} hits");
        assert_eq!(differ, 0, "answers differ on {differ} queries");
    }

    /// The same where the two walks are most likely to part: segment ends a few ulps around
    /// the hit (t_max just short of it or just past it, t_min just before it), from origins
    /// 1 to 10^6 away, on axis-aligned boxes whose faces lie in the split planes. The slack
    /// of the test in space must cover the triangle test's rounding, which grows with the
    /// distance from the origin (a slack scaled by the coordinates alone missed hits here).
    #[test]
    fn the_walk_in_space_agrees_at_the_segment_ends() {
        let (p, t) = box_grid();
        let kd = KdTree::build(&p, &t);
        assert!(kd.nodes.len() >= KD_SPACE_TEST_MIN_NODES);
        let ulps = |x: f64, k: i64| f64::from_bits((x.to_bits() as i64 + k) as u64);
        let mut f = uniforms(0x9e37_79b9_7f4a_7c15);
        let (mut queries, mut differ) = (0, 0);
        for r in 0..6000 {
            // A random point of a random triangle, seen from a random direction.
            let c = t[(f() * t.len() as f64) as usize].map(|i| p[i as usize]);
            let target = point_in(&c, &mut f);
            let dir = DVec3::new(f() - 0.5, f() - 0.5, f() - 0.5).normalize_or_zero();
            let dist = 10f64.powi(r % 7);
            let ray = Ray {
                origin: target - dist * dir,
                dir,
            };
            let Some([Some(h), ..]) = both_walks(&kd, &ray, 0.0, f64::INFINITY) else {
                continue;
            };
            for k in -3..=3 {
                for (t_min, t_max) in [(0.0, ulps(h.t, k)), (ulps(h.t, k), f64::INFINITY)] {
                    if t_min >= t_max || t_min < 0.0 {
                        continue;
                    }
                    let Some([plain, space, plain_any, space_any]) =
                        both_walks(&kd, &ray, t_min, t_max)
                    else {
                        continue;
                    };
                    queries += 1;
                    differ += (plain != space) as usize + (plain_any != space_any) as usize;
                }
            }
        }
        assert!(queries > 40_000, "only {queries} queries");
        assert_eq!(differ, 0, "answers differ on {differ} of {queries} queries");
    }

    /// Every walk (plain, in space, packets; closest and any hit) against brute force with
    /// the same triangle test, where rounding parts them: `t_min` or `t_max` a few ulps
    /// around the hit, origins 1 to 10^-8 from a face (boxes up to 630 wide), half the rays
    /// grazing the face. The triangle's `t` is then off by far more than the traversal's
    /// relative pad (the triangle is far from the origin compared with t); before the walks'
    /// segments reached `t_reach` beyond [t_min, t_max], 17 499 answers of 108 000 such queries
    /// missed the hit (the cell holding it, padded, ended before t_min or began after t_max).
    #[test]
    fn walks_match_brute_force_at_ulps_from_the_segment_ends() {
        let (mut p, mut t) = box_grid();
        add_box(
            &mut p,
            &mut t,
            DVec3::splat(-300.0),
            DVec3::new(310.0, 320.0, 330.0),
        );
        let kd = KdTree::build(&p, &t);
        assert!(kd.nodes.len() >= KD_SPACE_TEST_MIN_NODES);
        let corners: Vec<[DVec3; 3]> = t.iter().map(|c| c.map(|i| p[i as usize])).collect();
        // The closest hit of all triangles with t_min < t < t_max, by `RayShear::intersect`.
        let brute = |ray: &Ray, t_min: f64, t_max: f64| -> Option<f64> {
            let shear = tri::RayShear::new(ray.origin, ray.dir)?;
            let mut best = None;
            for c in &corners {
                if let Some((th, _, _)) = shear.intersect(c, t_min, best.unwrap_or(t_max)) {
                    best = Some(th);
                }
            }
            best
        };
        let ulps = |x: f64, k: i64| f64::from_bits((x.to_bits() as i64 + k) as u64);
        let mut f = uniforms(0x1234_5678_9abc_def1);
        let (mut queries, mut differ) = (0, 0);
        for r in 0..6000 {
            let c = corners[(f() * corners.len() as f64) as usize];
            let on = point_in(&c, &mut f);
            let off = DVec3::new(f() - 0.5, f() - 0.5, f() - 0.5) * 10f64.powi(-(r % 9));
            let mut dir = DVec3::new(f() - 0.5, f() - 0.5, f() - 0.5).normalize_or_zero();
            if r % 2 == 0 {
                let nrm = (c[1] - c[0]).cross(c[2] - c[0]).normalize();
                let g = 10f64.powi(-((r / 2) % 8));
                dir = ((dir - dir.dot(nrm) * nrm).normalize() + g * (f() - 0.5) * nrm).normalize();
            }
            let ray = Ray {
                origin: on + off,
                dir,
            };
            let Some(h) = brute(&ray, 0.0, f64::INFINITY) else {
                continue;
            };
            let segments: Vec<(f64, f64)> = (-4..=4)
                .flat_map(|k| [(ulps(h, k), f64::INFINITY), (0.0, ulps(h, k))])
                .collect();
            for quad in segments.chunks(PACKET) {
                let mut lanes = [(0.0, -1.0); PACKET];
                lanes[..quad.len()].copy_from_slice(quad);
                let rays = [ray; PACKET];
                let packet = kd.intersect4(&rays, lanes.map(|l| l.0), lanes.map(|l| l.1));
                let packet_any = kd.occluded4(&rays, lanes.map(|l| l.0), lanes.map(|l| l.1));
                for (l, &(t_min, t_max)) in quad.iter().enumerate() {
                    let want = brute(&ray, t_min, t_max);
                    let Some(walks) = both_walks(&kd, &ray, t_min, t_max) else {
                        continue;
                    };
                    queries += 1;
                    let closest = [walks[0], walks[1], packet[l]];
                    differ += closest.iter().filter(|g| g.map(|g| g.t) != want).count();
                    let any = [walks[2].is_some(), walks[3].is_some(), packet_any[l]];
                    differ += any.iter().filter(|&&g| g != want.is_some()).count();
                }
            }
        }
        assert!(queries > 80_000, "only {queries} queries");
        assert_eq!(differ, 0, "{differ} answers of {queries} queries differ");
    }

    #[test]
    fn node_is_16_bytes() {
        assert_eq!(std::mem::size_of::<Node>(), 16);
    }

    #[test]
    fn cube_from_inside_always_hits_and_validates() {
        let (p, t) = quad_box();
        let kd = KdTree::build(&p, &t);
        kd.validate().unwrap();
        let c = DVec3::splat(0.5);
        for dir in [
            DVec3::X,
            -DVec3::X,
            DVec3::Y,
            -DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
            DVec3::ONE,
            -DVec3::ONE,
            DVec3::new(1.0, 1.0, 0.0),
        ] {
            let h = kd.intersect(&Ray { origin: c, dir }, 0.0, f64::INFINITY);
            let h = h.expect("ray from inside the cube must hit");
            let x = c + h.t * dir;
            assert!(x.abs().max_element() <= 1.0 + 1e-12);
            assert!(kd.occluded(&Ray { origin: c, dir }, 0.0, f64::INFINITY));
            assert!(!kd.occluded(&Ray { origin: c, dir }, 0.0, 0.49));
        }
    }

    #[test]
    fn empty_and_bad_input() {
        let kd = KdTree::build(&[], &[]);
        kd.validate().unwrap();
        let r = Ray {
            origin: DVec3::ZERO,
            dir: DVec3::X,
        };
        assert!(kd.intersect(&r, 0.0, f64::INFINITY).is_none());
        assert!(!kd.occluded(&r, 0.0, f64::INFINITY));
        // Out-of-range index and NaN corner: kept, never hit, tree valid.
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::NAN];
        let kd = KdTree::build(&p, &[[0, 1, 2], [0, 1, 9], [0, 1, 3]]);
        kd.validate().unwrap();
        assert_eq!(kd.triangle_count(), 3);
        let r = Ray {
            origin: DVec3::new(0.2, 0.2, -1.0),
            dir: DVec3::Z,
        };
        assert_eq!(kd.intersect(&r, 0.0, f64::INFINITY).unwrap().tri, 0);
        let bad = Ray {
            origin: DVec3::NAN,
            dir: DVec3::Z,
        };
        assert!(kd.intersect(&bad, 0.0, f64::INFINITY).is_none());
        assert!(kd.intersect(&r, f64::NAN, f64::INFINITY).is_none());
    }

    #[test]
    fn origin_in_split_plane_and_parallel_rays() {
        let (mut p, mut t) = quad_box();
        // A few small interior triangles so the tree has interior split planes.
        for i in 0..6 {
            let c = DVec3::new(
                0.15 + 0.12 * i as f64,
                0.2 + 0.1 * i as f64,
                0.7 - 0.09 * i as f64,
            );
            let b = p.len() as u32;
            p.extend([
                c,
                c + DVec3::new(0.05, 0.0, 0.01),
                c + DVec3::new(0.0, 0.04, 0.03),
            ]);
            t.push([b, b + 1, b + 2]);
        }
        let kd = KdTree::build(&p, &t);
        kd.validate().unwrap();
        // Origins in every interior split plane of the tree; every ray from inside hits.
        let mut planes = 0;
        for id in 0..kd.nodes.len() as u32 {
            let NodeRef::Inner { axis, split, .. } = kd.node(NodeId(id)) else {
                continue;
            };
            if !(split > 0.0 && split < 1.0) {
                continue;
            }
            planes += 1;
            for base in [0.5, 0.25, 0.0 + 1.0 / 3.0] {
                let mut o = DVec3::splat(base);
                o[axis] = split;
                for k in 0..3 {
                    for s in [1.0, -1.0] {
                        let mut dir = DVec3::ZERO;
                        dir[k] = s;
                        let h = kd.intersect(&Ray { origin: o, dir }, 0.0, f64::INFINITY);
                        assert!(h.is_some(), "axis {axis} split {split} o {o} dir {dir}");
                    }
                }
            }
        }
        assert!(planes > 0);
    }
}

#[cfg(test)]
mod empty_leaf_tests;
