//! Types shared by the modules of `beams` and by the renderers.
//!
//! # 2D conventions
//! A beam or a cone has a projection plane with a 2D frame: the plane point with coordinates
//! `(x, y)` is `origin + x * u + y * v` (see the beam module). Polygons seen through the beam are
//! projected from the apex to that plane. For the ray from the apex through plane point
//! `P(x, y)`, `apex + t * (P(x, y) - apex)`, the **inverse depth** of a planar polygon is
//! `q(x, y) = 1 / t` where the ray meets the polygon's plane. `q` is an affine function of
//! `(x, y)`, stored as [`Facet::inv_depth`] `= (a, b, c)` with `q = a x + b y + c`. Larger `q`
//! means nearer to the apex; `q > 0` in front of the apex. Two facets' depth order flips on the
//! line `q_i = q_j`. Two facets whose `q` differ by no more than their rounding
//! ([`Facet::inv_depth_err`]) are coplanar there: the lower id is in front.
//!
//! All 2D polygons are simple; their orientation is counter-clockwise in the (x, y) frame
//! unless a function says otherwise.

use glam::{DVec2, DVec3};

/// Axis-aligned box. `min <= max` componentwise for a non-empty box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: DVec3,
    pub max: DVec3,
}

impl Aabb {
    /// The empty box: growing it by a point gives that point.
    pub const EMPTY: Aabb = Aabb {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    #[inline]
    pub fn new(min: DVec3, max: DVec3) -> Aabb {
        Aabb { min, max }
    }

    #[inline]
    pub fn from_points(points: &[DVec3]) -> Aabb {
        points.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p))
    }

    #[inline]
    pub fn grow(self, p: DVec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    #[inline]
    pub fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }

    #[inline]
    pub fn extent(&self) -> DVec3 {
        self.max - self.min
    }

    #[inline]
    pub fn center(&self) -> DVec3 {
        0.5 * (self.min + self.max)
    }

    /// Surface area (0 for an empty or flat-in-two-axes box).
    #[inline]
    pub fn surface_area(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// The eight corners; bit 0 of the index picks x max, bit 1 y max, bit 2 z max.
    pub fn corners(&self) -> [DVec3; 8] {
        let mut c = [DVec3::ZERO; 8];
        for (i, ci) in c.iter_mut().enumerate() {
            *ci = DVec3::new(
                if i & 1 != 0 { self.max.x } else { self.min.x },
                if i & 2 != 0 { self.max.y } else { self.min.y },
                if i & 4 != 0 { self.max.z } else { self.min.z },
            );
        }
        c
    }

    /// The two halves of the box split by the plane `axis = split` (below, above).
    /// (`#[inline]`, and arrays rather than `DVec3`'s indexing, a `match` on the axis: the
    /// KD-tree build calls it once per node, and an out-of-line call returned the boxes
    /// through memory, whose reload stalled.)
    #[inline]
    pub fn split(&self, axis: usize, split: f64) -> (Aabb, Aabb) {
        let (mut hi, mut lo) = (self.max.to_array(), self.min.to_array());
        hi[axis] = split;
        lo[axis] = split;
        (
            Aabb {
                min: self.min,
                max: DVec3::from_array(hi),
            },
            Aabb {
                min: DVec3::from_array(lo),
                max: self.max,
            },
        )
    }
}

/// A planar polygon projected into a beam's 2D frame, as the partition takes it.
#[derive(Clone, Debug, PartialEq)]
pub struct Facet {
    /// What the caller wants back for regions where this facet is the front-most (for
    /// example a polygon index). Several facets may share an id (the triangles of one polygon).
    pub id: u32,
    /// The projected outline: a simple polygon, either orientation.
    pub verts: Vec<DVec2>,
    /// Inverse depth `q = a x + b y + c` over the frame (see the module doc).
    pub inv_depth: DVec3,
    /// Rounding bound of `inv_depth`, `(ea, eb, ec) >= 0`: the computed `q` is within
    /// `ea |x| + eb |y| + ec` of the inverse depth of the polygon's plane at `(x, y)`, so two
    /// facets closer than their bounds together are a coplanar overlap (the lower id wins) and
    /// farther ones are depth-ordered however far the apex is. [`crate::clip`] computes it
    /// from the polygon's coordinates; zero for exact planes (the partition adds the rounding
    /// of its own arithmetic, [`crate::tol::PARTITION_DEPTH_ROUNDING_REL`]).
    pub inv_depth_err: DVec3,
}

/// One visible region of a partition: where `id` is front-most (`None`: nothing is seen).
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    pub id: Option<u32>,
    /// Exact area of the region (sum of its triangles' areas).
    pub area: f64,
    /// The region as a set of disjoint triangles, counter-clockwise.
    pub triangles: Vec<[DVec2; 3]>,
}

/// The result of partitioning a cross-section: at most one region per distinct id (and one
/// for `None`), sorted with `None` first and then by id.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Partition {
    pub regions: Vec<Region>,
    /// Area of the cross-section, for the caller's conservation check.
    pub section_area: f64,
}

/// Why a partition could not be computed; the caller falls back on point sampling.
#[derive(Clone, Debug, PartialEq)]
pub enum PartitionError {
    /// The input contains NaN or infinite coordinates, or coordinates spade refuses.
    BadInput(String),
    /// More segments or intersections than the configured budget.
    TooComplex { segments: usize },
    /// The triangulation refused a constraint or the result failed its area check.
    Failed(String),
}

impl std::fmt::Display for PartitionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PartitionError::BadInput(s) => write!(f, "bad partition input: {s}"),
            PartitionError::TooComplex { segments } => {
                write!(f, "partition too complex: {segments} segments")
            }
            PartitionError::Failed(s) => write!(f, "partition failed: {s}"),
        }
    }
}

impl std::error::Error for PartitionError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aabb_split_area_and_bounds_by_hand() {
        let b = Aabb::from_points(&[
            DVec3::new(1.0, -2.0, 0.5),
            DVec3::new(-1.0, 3.0, 0.0),
            DVec3::new(0.0, 0.0, 2.0),
        ]);
        assert_eq!(b.min, DVec3::new(-1.0, -2.0, 0.0));
        assert_eq!(b.max, DVec3::new(1.0, 3.0, 2.0));
        // Extents 2, 5, 2: 2 (10 + 10 + 4).
        assert_eq!(b.surface_area(), 48.0);
        for (axis, p) in [(0, 0.25), (1, -2.0), (2, 1.5)] {
            let (lo, hi) = b.split(axis, p);
            for k in 0..3 {
                let want_lo_max = if k == axis { p } else { b.max[k] };
                let want_hi_min = if k == axis { p } else { b.min[k] };
                assert_eq!(
                    (lo.min[k], lo.max[k]),
                    (b.min[k], want_lo_max),
                    "axis {axis}"
                );
                assert_eq!(
                    (hi.min[k], hi.max[k]),
                    (want_hi_min, b.max[k]),
                    "axis {axis}"
                );
            }
        }
        assert_eq!(Aabb::EMPTY.surface_area(), 0.0);
        assert!(Aabb::from_points(&[]).is_empty());
        // Flat in one axis: the area of its two faces.
        let flat = Aabb::new(DVec3::ZERO, DVec3::new(2.0, 3.0, 0.0));
        assert_eq!(flat.surface_area(), 12.0);
    }
}
