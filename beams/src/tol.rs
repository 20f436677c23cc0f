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

// ---- Scene loading -------------------------------------------------------------------------

/// An area light given in the scene file must be planar: every vertex within this distance,
/// relative to the light's bounding-box diagonal, of the plane through its centroid normal to
/// its Newell normal. 1e-6 accepts vertices typed with about seven significant digits (the
/// rounding of a decimal literal) and rejects any visible fold; f64 rounding (1e-16) is far
/// below it.
pub const AREA_LIGHT_PLANARITY_REL: f64 = 1e-6;

// ---- Point-ray renderer, output, compare ----------------------------------------------------

/// Added to the reference value squared in the relative MSE, mean of (a-b)^2 / (b^2 + this):
/// keeps dark reference pixels (b = 0) from dominating; 1e-2 means errors in pixels darker than
/// about 0.1 are weighed as absolute errors. This is the usual value of the metric in the
/// rendering literature, so our numbers compare with published ones.
pub const REL_MSE_EPS: f64 = 1e-2;

/// Scale of the ray offset when a scene has no extent (no triangles, or all in one point):
/// the offset is then `RAY_OFFSET_REL * RAY_OFFSET_MIN_SCALE`, an absolute length, so shadow
/// rays are still pushed off their surface. 1.0 is the natural unit of a scene file.
pub const RAY_OFFSET_MIN_SCALE: f64 = 1.0;

// ---- Sweep chart (svazek::chart) -------------------------------------------------------------

/// A zero time or RMSE cannot go on a log axis; it is drawn at the axis floor, this factor
/// times the smallest positive value on that axis: one decade below every real measurement, so
/// a clamped point is visibly "lower than anything measured" without stretching the axis.
pub const CHART_FLOOR_FACTOR: f64 = 0.1;

/// Axis floor when an axis has no positive finite value at all (every point zero or skipped):
/// any positive value gives a valid empty log axis; 1e-3 keeps its tick labels short.
pub const CHART_FALLBACK_FLOOR: f64 = 1e-3;

/// Multiplicative margin around the data before the log-axis range is widened to whole
/// decades: 1.25 (about a tenth of a decade) keeps markers and their labels off the frame.
pub const CHART_RANGE_PAD: f64 = 1.25;

/// Log-axis ends sit this far (relative) outside their powers of ten: plotters finds its first
/// tick as 10^ceil(ln(start)/ln(10)), which f64 rounding can push one decade too high for an
/// exact power of ten (the end labels went missing). 1e-9 is far above that rounding (~1e-16)
/// and far below a pixel.
pub const CHART_DECADE_SLACK: f64 = 1e-9;
