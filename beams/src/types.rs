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
//! line `q_i = q_j`.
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

    pub fn new(min: DVec3, max: DVec3) -> Aabb {
        Aabb { min, max }
    }

    pub fn from_points(points: &[DVec3]) -> Aabb {
        points.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p))
    }

    pub fn grow(self, p: DVec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    pub fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }

    pub fn extent(&self) -> DVec3 {
        self.max - self.min
    }

    pub fn center(&self) -> DVec3 {
        0.5 * (self.min + self.max)
    }

    /// Surface area (0 for an empty or flat-in-two-axes box).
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
    pub fn split(&self, axis: usize, split: f64) -> (Aabb, Aabb) {
        let mut below = *self;
        let mut above = *self;
        below.max[axis] = split;
        above.min[axis] = split;
        (below, above)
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
