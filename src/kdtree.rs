//! The KD-tree that serves every query (point rays, beams, cones).
//!
//! SKELETON: this version is a single leaf holding every triangle, with the public API the
//! renderers use. The KD-tree work replaces its insides (SAH build, ordered traversal,
//! watertight intersection) without changing the API.

use beams::Aabb;
use glam::DVec3;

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
    /// Children split by the plane `axis = split`: `below` holds `< split`, `above` `>= split`.
    Inner {
        axis: usize,
        split: f64,
        below: NodeId,
        above: NodeId,
    },
    /// Triangle indices (into the scene's `triangles`).
    Leaf { prims: &'a [u32] },
}

pub struct KdTree {
    tris: Vec<[DVec3; 3]>,
    prims: Vec<u32>,
    bounds: Aabb,
}

impl KdTree {
    /// Builds the tree over triangles `tris` (indices into `positions`).
    pub fn build(positions: &[DVec3], tris: &[[u32; 3]]) -> KdTree {
        let tris: Vec<[DVec3; 3]> = tris
            .iter()
            .map(|t| t.map(|i| positions[i as usize]))
            .collect();
        let bounds = tris
            .iter()
            .fold(Aabb::EMPTY, |b, t| b.grow(t[0]).grow(t[1]).grow(t[2]));
        KdTree {
            prims: (0..tris.len() as u32).collect(),
            tris,
            bounds,
        }
    }

    /// Bounds of all triangles (the root's box).
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    pub fn root(&self) -> NodeId {
        NodeId(0)
    }

    pub fn node(&self, _id: NodeId) -> NodeRef<'_> {
        NodeRef::Leaf { prims: &self.prims }
    }

    /// The corners of triangle `tri` as stored in the tree.
    pub fn triangle(&self, tri: u32) -> [DVec3; 3] {
        self.tris[tri as usize]
    }

    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Closest hit with `t_min < t < t_max`.
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_best = t_max;
        for &p in &self.prims {
            if let Some((t, u, v)) = moller_trumbore(ray, &self.tris[p as usize])
                && t > t_min
                && t < t_best
            {
                t_best = t;
                best = Some(Hit { t, tri: p, u, v });
            }
        }
        best
    }

    /// Whether anything is hit with `t_min < t < t_max`.
    pub fn occluded(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        self.prims.iter().any(|&p| {
            moller_trumbore(ray, &self.tris[p as usize]).is_some_and(|(t, _, _)| t > t_min && t < t_max)
        })
    }

    /// Checks every invariant of the tree.
    pub fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

fn moller_trumbore(ray: &Ray, tri: &[DVec3; 3]) -> Option<(f64, f64, f64)> {
    let e1 = tri[1] - tri[0];
    let e2 = tri[2] - tri[0];
    let p = ray.dir.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let s = ray.origin - tri[0];
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = ray.dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some((e2.dot(q) * inv, u, v))
}
