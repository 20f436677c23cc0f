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

// ---- Exact partition (beams::partition, beams::arrangement) --------------------------------

/// Points of the 2D arrangement closer than this (relative to the cross-section's radius, i.e.
/// absolute in the partition's normalised frame) are merged, and end points this close to a
/// segment split it. 1e-10 (about 2^-33) is far above the rounding of normalised coordinates
/// (2^-52) even after the 1e3-1e5 amplification of a badly conditioned crossing, and far below
/// any feature worth resolving inside one pixel (the area it can move is < 1e-9 of the section).
pub const PARTITION_MERGE_REL: f64 = 1e-10;

/// Two segments whose directions have |sin(angle)| below this are treated as parallel: only
/// their end points are tested against each other, no crossing is computed (its position along
/// the lines would be meaningless). 1e-12 keeps crossings whose along-line error is < 1e-4 while
/// their distance error to both lines stays at rounding level.
pub const PARTITION_PARALLEL_SIN: f64 = 1e-12;

/// Two facets' inverse depths are "equal" (coplanar overlap, tie broken by lower id) when they
/// differ by less than this times the sum of their magnitudes |A|+|B|+|C| in the normalised
/// frame (the bound of |q| over the unit-radius section). 1e-9 is well above the rounding of
/// plane coefficients computed from f64 vertices (~1e-15) and small enough that a real depth
/// difference losing the tie moves less than 1e-9 of the section's area.
pub const PARTITION_DEPTH_TIE_REL: f64 = 1e-9;

/// The partition is rejected (Err(Failed)) when its regions' areas sum to the section's area
/// with a relative error above this. Merging moves points by at most PARTITION_MERGE_REL of the
/// radius and section vertices never move, so a correct partition is within ~1e-12; 1e-9 leaves
/// room for many merges and catches any missing or doubled triangle.
pub const PARTITION_AREA_REL: f64 = 1e-9;

/// Input coordinates and inverse-depth coefficients beyond this magnitude are rejected as bad
/// input: squares and cross products of them must stay finite (1e100^2 < f64::MAX = 1.8e308), and
/// spade refuses coordinates beyond about 3e60 anyway.
pub const PARTITION_MAX_COORD: f64 = 1e100;
