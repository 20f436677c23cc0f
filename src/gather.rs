//! Gathering the triangles a beam or cone may meet: one KD-tree walk with box culling.
//!
//! Every generalized-ray query (primary tile beams, shadow beams, cones) uses
//! [`Gather::collect`]: a depth-first walk with a fixed stack of (node, box) pairs that skips
//! every subtree whose box the culler classifies `Outside`, and a generation-stamped mailbox
//! so that a triangle referenced by several leaves is collected once.

use crate::kdtree::{KdTree, NodeId, NodeRef};
use beams::Aabb;

/// Depth of the fixed traversal stack. The tree's depth limit is far below it (each level
/// pushes at most one pending sibling).
const STACK: usize = 128;

/// Reusable mailbox and output buffer of one worker.
#[derive(Clone, Debug, Default)]
pub struct Gather {
    /// `stamp[tri] == generation` when `tri` was already collected in this query.
    stamp: Vec<u32>,
    generation: u32,
    /// The triangles collected by the last query, in increasing order.
    pub tris: Vec<u32>,
    /// KD nodes visited by the last query (for statistics).
    pub nodes_visited: u64,
}

impl Gather {
    pub fn new(triangles: usize) -> Gather {
        Gather {
            stamp: vec![0; triangles],
            ..Gather::default()
        }
    }

    /// Collects into `self.tris` every triangle of every leaf whose box `outside` does not
    /// reject, each once, sorted. `outside` must be conservative: true only for boxes wholly
    /// outside the query's volume (the cullers' `is_outside`, see `beams::cull`).
    pub fn collect(&mut self, kd: &KdTree, outside: impl Fn(&Aabb) -> bool) {
        self.tris.clear();
        self.nodes_visited = 0;
        if self.stamp.len() < kd.triangle_count() {
            self.stamp.resize(kd.triangle_count(), 0);
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            // The stamps wrapped around: clear them so that no stale stamp matches.
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.generation = 1;
        }
        let root_box = kd.bounds();
        if root_box.is_empty() {
            return;
        }
        let mut stack = [(NodeId(0), Aabb::EMPTY); STACK];
        stack[0] = (kd.root(), root_box);
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (id, bx) = stack[top];
            self.nodes_visited += 1;
            // Step 1: cull the node's box.
            if outside(&bx) {
                continue;
            }
            match kd.node(id) {
                // Step 2: a leaf's triangles, each once per query.
                NodeRef::Leaf { prims } => {
                    for &p in prims {
                        let s = &mut self.stamp[p as usize];
                        if *s != self.generation {
                            *s = self.generation;
                            self.tris.push(p);
                        }
                    }
                }
                // Step 3: both children, with their halves of the box.
                NodeRef::Inner {
                    axis,
                    split,
                    below,
                    above,
                } => {
                    let (b, a) = bx.split(axis, split);
                    debug_assert!(top + 2 <= STACK, "KD traversal stack overflow");
                    if top + 2 > STACK {
                        // Unreachable with the tree's depth limit. Staying correct matters
                        // more than speed: fall back to every triangle.
                        self.tris = (0..kd.triangle_count() as u32).collect();
                        return;
                    }
                    stack[top] = (above, a);
                    stack[top + 1] = (below, b);
                    top += 2;
                }
            }
        }
        // The walk order depends on the tree, not on the query; keep the output canonical.
        self.tris.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use beams::beam::{Beam, Frame};
    use beams::cull::BeamCuller;
    use glam::{DVec2, DVec3};

    /// Every triangle whose sampled points lie inside the beam must be gathered (brute force
    /// over the triangles with rays through a grid of the section).
    #[test]
    fn gathers_every_triangle_a_beam_ray_hits() {
        let mut rng = 0x1234_5678_u64;
        let mut rnd = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut pos = Vec::new();
        let mut tris = Vec::new();
        for k in 0..2000u32 {
            let c = DVec3::new(rnd(), rnd(), rnd()) * 10.0;
            for _ in 0..3 {
                pos.push(c + DVec3::new(rnd(), rnd(), rnd()) * 0.5);
            }
            tris.push([3 * k, 3 * k + 1, 3 * k + 2]);
        }
        let kd = KdTree::build(&pos, &tris);
        let mut g = Gather::new(tris.len());
        for b in 0..20 {
            let apex = DVec3::new(-5.0, 5.0 + b as f64 * 0.1, 5.0);
            let frame = Frame {
                origin: DVec3::new(0.0, 4.0, 4.0),
                u: DVec3::new(0.0, 0.1, 0.0),
                v: DVec3::new(0.0, 0.0, 0.1),
            };
            let section = vec![
                DVec2::new(0.0, 0.0),
                DVec2::new(8.0, 0.0),
                DVec2::new(8.0, 8.0),
                DVec2::new(0.0, 8.0),
            ];
            let beam = Beam::new(apex, frame, section, 0.0, f64::INFINITY).unwrap();
            let culler = BeamCuller::new(&beam);
            g.collect(&kd, |bx| culler.is_outside(bx));
            assert!(
                g.tris.windows(2).all(|w| w[0] < w[1]),
                "sorted, no duplicates"
            );
            for x in 0..32 {
                for y in 0..32 {
                    let xy = DVec2::new((x as f64 + 0.5) / 4.0, (y as f64 + 0.5) / 4.0);
                    let (o, d) = beam.ray(xy);
                    let ray = crate::kdtree::Ray { origin: o, dir: d };
                    if let Some(h) = kd.intersect(&ray, 0.0, f64::INFINITY) {
                        assert!(g.tris.binary_search(&h.tri).is_ok(), "missed {}", h.tri);
                    }
                }
            }
            // Culling did something: a narrow beam does not gather everything.
            assert!(g.tris.len() < tris.len());
        }
    }
}
