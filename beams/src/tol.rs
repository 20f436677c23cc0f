//! Every numerical tolerance of svazek, in one place.
//!
//! Each constant says why it has its value. Code elsewhere (in `beams` and in `svazek`) refers
//! to these names; a bare epsilon anywhere else is a bug. Relative tolerances are relative to
//! the scale stated in their comment.

// ---- Ray / triangle and KD-tree ------------------------------------------------------------

/// Shadow and secondary rays start this far (relative to the scene's bounding-box diagonal)
/// off the surface, along its geometric normal, so that they do not hit the surface they
/// leave. 1e-9 of the diagonal is about 2^-30: well above f64 rounding of coordinates
/// (2^-52 relative), well below any feature a scene models.
pub const RAY_OFFSET_REL: f64 = 1e-9;

// ---- kdtree ----------------------------------------------------------------------------------

/// Relative slack on ray-parameter comparisons in the KD-tree traversal (root box clip, split
/// plane crossing). A slab parameter `(plane - o) * (1 / d)` carries at most 3 roundings
/// (`gamma(3) = 3u / (1 - 3u)`, u = 2^-53); comparing two of them needs `2 gamma(3)` ~ 6.7e-16
/// (Ize 2013, robust BVH traversal). 4 * f64::EPSILON = 8.9e-16 covers it, so a ray through a
/// box corner or along a cell face is never dropped by rounding; the cost is a cell visited
/// with an interval a few ulps long.
pub const KD_TRAVERSAL_PAD_REL: f64 = 4.0 * f64::EPSILON;

/// Forward error bound coefficient of the 2x2 edge function `a*d - b*c` in the watertight
/// ray/triangle test: |fl(ad - bc) - (ad - bc)| <= (3u + 16u^2) (|ad| + |bc|) (Shewchuk's
/// `ccwerrboundA`, u = 2^-53). We use 2 * f64::EPSILON = 4u, above that bound. When the
/// computed value is within this bound of zero its sign is not trusted and the edge function
/// is re-evaluated exactly (two-product + expansion sign), so the sign is always exact for the
/// sheared vertex coordinates and neighbouring triangles never both reject a ray.
pub const KD_EDGE_ERRBOUND: f64 = 2.0 * f64::EPSILON;
