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
