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

/// The ray offset is at least this times the largest |coordinate| of the scene's box: a hit
/// point carries rounding of a few ulps of its coordinates, which exceeds `RAY_OFFSET_REL` of
/// the diagonal once the scene lies more than about 10^7 diagonals from the origin (a review
/// found self-shadowing "acne" at 10^8 and 10^9). The eye does not count: hit points are
/// computed in their triangle's plane (barycentric points, or snapped to the plane), not as
/// `eye + t dir`, whose rounding follows the eye (counted, a camera 1e13 away from a unit
/// scene pushed shadow rays past its occluder).
/// 256 * f64::EPSILON = 5.7e-14 is some 100 such ulps; for every scene within about 17 000
/// diagonals of the origin (all shipped ones) `RAY_OFFSET_REL` of the diagonal is larger and
/// stays the offset.
pub const RAY_OFFSET_COORD_REL: f64 = 256.0 * f64::EPSILON;

/// The ray offset of a point on a polygon is at most this times the polygon's own size (its
/// vertices' bounding-box diagonal), however large the rest of the scene: `RAY_OFFSET_REL` of
/// the diagonal alone let one huge triangle (1e150) push the shadow rays of a 4-unit floor
/// beside it 1e141 off, and the floor went black (an independent review). Shadow rays thus
/// skip at most a millionth of the polygon they leave; every polygon larger than 1e-3 of the
/// scene's diagonal (every one of the shipped scenes) keeps `RAY_OFFSET_REL` of the diagonal.
/// The offset stays at least `RAY_OFFSET_COORD_REL` of the polygon's largest coordinate (the
/// rounding of its points).
pub const RAY_OFFSET_POLYGON_MAX_REL: f64 = 1e-6;

// ---- Scene loading -------------------------------------------------------------------------

/// An area light given in the scene file must be planar: every vertex within this distance,
/// relative to the light's bounding-box diagonal, of the plane through its centroid normal to
/// its Newell normal. 1e-6 accepts vertices typed with about seven significant digits (the
/// rounding of a decimal literal) and rejects any visible fold; f64 rounding (1e-16) is far
/// below it. An emissive OBJ face beyond it is a warning and a *folded* light
/// (`svazek::shading::LightInfo::Area`): it emits from its triangles, each in its own plane
/// to its own front, sampled and exact; within it, a light is one polygon in its Newell
/// plane (an error of the order of its defect).
pub const AREA_LIGHT_PLANARITY_REL: f64 = 1e-6;

/// Scenes whose largest |coordinate| (vertices and the camera's eye) has a binary exponent
/// beyond +-this are rendered scaled by a power of two to a largest coordinate in [1, 2)
/// (`svazek::shading::RenderContext`): the renderers square areas and lengths, and rendered
/// the Cornell box black from a scale factor of about 2^250 up and 2^-290 down, but are
/// bit-for-bit equivariant under power-of-two scaling well inside that (every shipped scene
/// and method: the same bits from 2^-250 to 2^200, measured with the scaled copy switched
/// off; tests/scale.rs checks 2^-520 .. 2^480 with it). 64 keeps every ordinary scene (up to
/// about 1.8e19, down to about 5e-20) as it is, far inside the measured range.
pub const SCENE_EXPONENT_BAND: i32 = 64;
/// A scene scaled up (`SCENE_EXPONENT_BAND`) is scaled by at most what keeps its camera
/// target and its point and sphere lights below `2^SCENE_EXPONENT_CAP`: finite, with room for
/// the differences and squares the renderers take of them (2^500 squared is 2^1000, still
/// below the largest double, 2^1024).
pub const SCENE_EXPONENT_CAP: i32 = 500;
/// Dynamic range the renderers follow: a scene whose vertices' bounding-box diagonal is below
/// this fraction of its largest vertex or eye coordinate loads with a warning. Scaling cannot
/// help there: the geometry lies below the renderers' range (they rendered it black about
/// 2^-290 below it, tests/scale.rs) once the largest coordinate is brought to 1. 2^-250 (about
/// 5.5e-76) leaves a margin; such geometry is far below a pixel from the camera anyway unless
/// the eye is that close.
pub const SCENE_DYNAMIC_RANGE_MIN: f64 = 5.527147875260445e-76;
const _: () =
    assert!(SCENE_DYNAMIC_RANGE_MIN == 1.0 / (1u128 << 125) as f64 / (1u128 << 125) as f64);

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

// ---- Beam and cone geometry (poly, beam, cone, cull, clip, area, irradiance) -------------

/// Slack of the convexity test of a section: a turn `orient2d(a, b, c)` (twice a signed
/// triangle area) counts as a right turn only below `-CONVEX_REL * extent^2`. Clipped
/// sections have collinear and near-duplicate vertices whose turns are rounding noise, a few
/// 2^-52 of extent^2 (the noise of a tiny edge's direction is large, but its triangle's area is
/// not); 1e-12 keeps those while any visible concavity is far larger.
pub const CONVEX_REL: f64 = 1e-12;

/// Relative slack of every culling half-space test: a box is rejected by a plane only when
/// its extreme corner is beyond it by more than `CULL_PLANE_REL * (|n| . |corner - apex|)`,
/// which bounds the rounding of the plane normal and of the dot product (a few 2^-52 of that
/// sum) with a factor of about 5e5 to spare. Culling must be conservative, so the slack is
/// generous; 1e-10 of the distance from the apex is still far below any modelled gap.
pub const CULL_PLANE_REL: f64 = 1e-10;

/// Coordinate-magnitude part of the culling slack. Points and planes of a beam far from the
/// origin carry rounding of a few 2^-52 of the coordinates' magnitude `M` (not of their
/// distance from the apex), and the beam's directions are only known to `~2^-52 M / |w|`
/// (`w` = frame origin - apex). The culler adds `CULL_COORD_REL * M * |n|_1` to each plane's
/// slack and `CULL_COORD_REL * M / |w|` to the relative one; 2e-14 is about 90 ulps.
pub const CULL_COORD_REL: f64 = 2e-14;

/// A polygon's plane counts as passing through the apex (seen edge-on, no facet) when the
/// apex's distance to it is below `EDGE_ON_REL` times the polygon's distance from the apex.
/// The inverse depth `q` divides by that distance, so below ~1e-12 it has fewer than 4
/// significant digits left; such a polygon covers no area in the frame anyway.
pub const EDGE_ON_REL: f64 = 1e-12;

/// Smallest ray parameter `t` (1 at the frame plane) kept by projection clipping when the
/// beam's `near` is smaller. Geometry closer to the apex than 1e-12 of the apex-frame distance
/// is treated as the apex itself; projection divides by `t`, and the clip against the enlarged
/// section (done first, homogeneously) keeps the quotient bounded, so a tiny value is safe.
pub const CLIP_T_MIN: f64 = 1e-12;

/// The beams' film plane (`svazek::camera::CameraFrame::film_distance`, `t = 1`) lies at
/// most this times the eye's distance to the nearest triangle, so that geometry stays at
/// `t >= 1e-6`, far above `CLIP_T_MIN`. The film plane follows the scene's size, and one huge
/// triangle (1e15 across, far behind a 4-unit scene) put it 1e15 away: the scene lay below
/// `CLIP_T_MIN` and beams and cones rendered it black. 1e6 leaves every ordinary scene's
/// plane where it was (its size is below a million times the eye's distance to it). The
/// plane never comes nearer than `BEAM_FILM_SCENE_MIN_REL` of the scene's size.
pub const BEAM_FILM_NEAREST_MAX: f64 = 1e6;

/// The beams' film plane never comes nearer the eye than this fraction of the scene's size,
/// so the scene stays at `t <= 1e12`: with the eye 1e-25 from a wall the nearest-triangle cap
/// alone put the plane at 1e-19 of the scene (the room at `t` 1e19) and the beams rendered
/// garbage. 1e-6 (first tried) clipped a small scene's near part beside a triangle 1e18
/// across (its plane then lay beyond the cap, the scene's near part below `CLIP_T_MIN`; an
/// independent review); 1e-12 keeps the cap's `t >= 1e-6` for every scene up to the 2^64
/// where scenes are rescaled (`SCENE_EXPONENT_BAND`), and `t` at most 1e12 (tested from an
/// eye 1e-12 .. 1e-150 above a floor).
pub const BEAM_FILM_SCENE_MIN_REL: f64 = 1e-12;

/// The snapping distance where a self-crossing loop is partitioned (svazek's
/// `triangulate::winding_partition`), times the loop's largest coordinate magnitude:
/// coordinates within it of zero become zero (spade refuses magnitudes below about 2^-142),
/// vertices within it of each other one vertex (a lattice written in rounded thirds or tenths
/// repeats exactly), a vertex within it of another edge cuts that edge (touching, hair-thin
/// spikes), and crossing points within it of each other or of a loop vertex on one of their
/// edges one vertex. Several edges crossing at one point (a spike's two edges crossed by a
/// third, lattice loops) give crossings that differ by rounding only (a few ulps: the
/// crossing is `a + s (b - a)` with `s` a rounded quotient); kept apart, the pieces of the
/// edges between them zigzag and cross, and the partition is refused. 2^-46 is about 64 ulps;
/// snapping moves a vertex by less, a rounding-level change of the region. Before vertices
/// were snapped, 10-19 % of random self-crossing loops on decimal lattices were refused.
pub const WINDING_CROSSING_MERGE_REL: f64 = 1.0 / (1u64 << 46) as f64;

/// When the partition of a self-crossing loop snapped at `WINDING_CROSSING_MERGE_REL` is
/// refused (spade finds two rounded pieces of edges crossing, or the crossing or touch budget
/// is exceeded), it is tried once more snapped at `WINDING_SNAP_RETRY_REL` of the loop's
/// extent (its bounding box's largest side), or at `WINDING_SNAP_RETRY_FLOOR` times the first
/// distance if that is larger. The cases: two nearly parallel edges crossing at a tiny angle
/// (a lattice loop perturbed by 1e-12, float noise on collinear overlaps), whose rounded
/// crossing point lies far along them (its error is an ulp over the angle), out of order with
/// the other cuts; a hub of near-copies of one vertex 1e-11 apart, crossing each other beyond
/// the budget. 2^-30 (about 1e-9 of the loop's size) merges such features; the region moves
/// by at most that distance, and slivers thinner than it are dropped. Random loops on a
/// 1e-12-perturbed lattice: 57 of 915 refused before the retry.
pub const WINDING_SNAP_RETRY_REL: f64 = 1.0 / (1u64 << 30) as f64;

/// The retry's snapping distance is at least `WINDING_SNAP_RETRY_FLOOR` times the first one
/// (`WINDING_CROSSING_MERGE_REL` of the coordinates' magnitude), which for a loop far from the
/// origin is larger than `WINDING_SNAP_RETRY_REL` of its extent (beyond 2^16 times its size):
/// there the first distance is 64 ulps of its coordinates, and a retry must be coarser to
/// change anything. 256 is 2^-38 of the magnitude: for a face of size 2 at 1e8, 3.6e-4 (1.8e-4
/// of its size); a lattice loop with 1e-5 noise there was left to ear clipping's triangles,
/// 288 of 1560 samples wrong, without the floor.
pub const WINDING_SNAP_RETRY_FLOOR: f64 = 256.0;

/// The retry is not made when its snapping distance (`WINDING_SNAP_RETRY_FLOOR` times the
/// first, for a loop far from the origin) would exceed `WINDING_SNAP_RETRY_MAX_REL` of the
/// loop's extent: snapping then merges the loop's own features, and a partition of the
/// merged loop is wrong while it says it is right (a 97-vertex star of radius 1e-5 at 1e6,
/// beyond the crossing budget, snapped at 36 % of its radius, covered 0.38 r^2 of a
/// 1.05 r^2 region, reported partitioned; an independent review). Ear clipping's triangles
/// stay then, counted as unpartitioned. 2^-12 (2.4e-4) keeps the retry for a face of size 2
/// at 1e8 (1.8e-4 of its size) and bounds how far any partition moves the region.
pub const WINDING_SNAP_RETRY_MAX_REL: f64 = 1.0 / (1u64 << 12) as f64;

/// A self-crossing loop's partition is projected along its Newell normal while that normal's
/// rounding bound (svazek's `triangulate::newell_rounding`, about 4 ulps of its terms' sum)
/// is below `PARTITION_NEWELL_ROUNDING_REL` of its length, i.e. its direction is good to
/// about 1e-6; below, its lobes nearly cancel and the plane of three far-apart vertices is
/// taken. 2^-20: a tilted f32 loop of net area 1e-12 (ratio about 8) takes the plane, a
/// thin bent ribbon of net area 1e-6 (about 9e6) keeps Newell, as every ordinary face does.
pub const PARTITION_NEWELL_ROUNDING_REL: f64 = 1.0 / (1u64 << 20) as f64;

/// A polygon whose area is below `DEGENERATE_AREA_REL` times the square of its extent (3D
/// polygons: Newell normal; 2D facets: extent of the section) counts as zero-area. 1e-14 is
/// about 50 ulps of relative area: rounding noise of collinear vertices, nothing real.
pub const DEGENERATE_AREA_REL: f64 = 1e-14;

// ---- kdtree ----------------------------------------------------------------------------------

/// Relative slack on ray-parameter comparisons in the KD-tree traversal (root box clip, split
/// plane crossing). A slab parameter `(plane - o) * (1 / d)` carries at most 3 roundings
/// (`gamma(3) = 3u / (1 - 3u)`, u = 2^-53); comparing two of them needs `2 gamma(3)` ~ 6.7e-16
/// (Ize 2013, robust BVH traversal). 4 * f64::EPSILON = 8.9e-16 covers it, so a ray through a
/// box corner or along a cell face is never dropped by rounding; the cost is a cell visited
/// with an interval a few ulps long.
pub const KD_TRAVERSAL_PAD_REL: f64 = 4.0 * f64::EPSILON;

/// How far the KD-tree walks' segments reach beyond a query's [t_min, t_max], relative to a
/// bound on the triangles' distance from the origin: the reach is this times
/// (max |o_k| + the root box's largest |coordinate|) / |d_kz| (d_kz the dominant direction
/// component). The watertight test's `t` is a weighted mean of the corners' sheared depths
/// `(p_kz - o_kz) / d_kz`, each with a few roundings, so its absolute error scales with how
/// far the triangle is from the origin, not with t; near a large face (t small, corners far)
/// it exceeds the relative pad `KD_TRAVERSAL_PAD_REL |t|`, and a cell holding a hit just past
/// t_min (or just before t_max) could be dropped. The leaf tests keep the exact bounds, so the
/// reach only adds cells, never hits. In a probe of 360 000 queries at ulps from hits
/// (origins 1e-8..1 from faces up to 630 wide, half of them grazing), u (= f64::EPSILON / 2)
/// already removed every miss; 8 * f64::EPSILON leaves a factor 16. The unit test
/// `walks_match_brute_force_at_ulps_from_the_segment_ends` runs 108 000 of them (17 499
/// answers differ without the reach).
pub const KD_TRAVERSAL_REACH_REL: f64 = 8.0 * f64::EPSILON;

/// Relative slack of the KD-tree traversal's test in space: the ray's segment [tn, tf] in a
/// cell, as a box with corners `o + t d`, widened on each axis k by this times the largest
/// |o_k| + |t d_k| on the root segment (which bounds every later cell's, |t d_k| being convex
/// in t) plus the smallest normal number (for products that underflow). A split plane
/// outside that box leaves one child without computing its ray parameter. Two things need
/// covering. (1) The box must hold the exact segment: a corner computed as a product and a
/// sum is off by at most 2u (|o_k| + |t d_k|) (u = 2^-53; with FMA one rounding), and the
/// widening adds u (|corner| + slack), under 4u in all. (2) So that the walk gives the plain
/// walk's answers, the box must never rule out a cell that the plain walk's padded parameter
/// test keeps: that pad is `KD_TRAVERSAL_PAD_REL` |t| in t, i.e. 8u |t d_k| in space, and the
/// triangle test's rounding grows with the distance from the origin in the same way (a
/// slack scaled by the coordinates alone, 8u |o + t d|, missed hits at segment ends set a
/// few ulps around them; so did this slack at a quarter of its value). 4 * f64::EPSILON =
/// 8u, the same as `KD_TRAVERSAL_PAD_REL` (src/kdtree.rs asserts it is not smaller), covers
/// both; tests/kdtree.rs and the unit tests of src/kdtree.rs compare the two walks.
pub const KD_TRAVERSAL_COORD_PAD_REL: f64 = 4.0 * f64::EPSILON;

/// Forward error bound coefficient of the 2x2 edge function `a*d - b*c` in the watertight
/// ray/triangle test: |fl(ad - bc) - (ad - bc)| <= (3u + 16u^2) (|ad| + |bc|) (Shewchuk's
/// `ccwerrboundA`, u = 2^-53). We use 2 * f64::EPSILON = 4u, above that bound. When the
/// computed value is within this bound of zero its sign is not trusted and the edge function
/// is re-evaluated exactly (two-product + expansion sign), so the sign is always exact for the
/// sheared vertex coordinates and neighbouring triangles never both reject a ray.
pub const KD_EDGE_ERRBOUND: f64 = 2.0 * f64::EPSILON;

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

/// Two facets' inverse depths are "equal" (a coplanar overlap, the tie broken by the lower
/// id) where they differ by no more than the sum of their rounding bounds: each facet's
/// [`crate::Facet::inv_depth_err`] (the rounding of its plane coefficients, bounded where they
/// are computed: `crate::clip`) carried to the normalised frame, plus this times the
/// magnitude of its terms over the section, `|a| (s + |c_x|) + |b| (s + |c_y|) + |c|` for the
/// section's centroid `c` and radius `s` (at least |A|+|B|+|C| of the normalised frame, the
/// bound of |q| over the unit-radius section), for the partition's own arithmetic:
/// normalising the coefficients (two products and two sums), evaluating `q` at a point (two
/// products, two sums) and differencing two facets' values, about 8 units of rounding
/// (2^-53) of that magnitude; 4 * f64::EPSILON is that. A fixed 1e-9 of |q| was the
/// tie before: a camera 10^9 times farther from the scene than two parallel planes are apart
/// saw them "coplanar" and the lower id won over a nearer surface (an independent review).
pub const PARTITION_DEPTH_ROUNDING_REL: f64 = 4.0 * f64::EPSILON;

/// Vertex coordinates are taken to carry this much rounding, times the polygon's largest
/// |coordinate|, when a polygon's plane (its inverse depth in a beam's frame) is given its
/// rounding bound (`crate::Facet::inv_depth_err`): polygons modelled in one plane but written
/// as rounded decimals (within half an ulp) or moved and scaled (a product and a sum per
/// coordinate, each within half an ulp) are coplanar only to about an ulp of their
/// coordinates, and their overlap is a tie (the lower id wins) as it was meant to be.
/// f64::EPSILON (2 units of rounding) is at least one ulp of the largest coordinate; surfaces
/// closer than that are not told apart by their coordinates either. The tie grows with it:
/// in a scene 1e10 from the origin seen from 3 away, up to 2e-5 of the inverse depth (the
/// planes' tilt, an ulp over the polygon's size, over the section), 4e-15 for one near the
/// origin seen from 1e9 away.
pub const PLANE_VERTEX_ROUNDING_REL: f64 = f64::EPSILON;

/// The partition is rejected (Err(Failed)) when its regions' areas sum to the section's area
/// with a relative error above this. Merging moves points by at most PARTITION_MERGE_REL of the
/// radius and section vertices never move, so a correct partition is within ~1e-12; 1e-9 leaves
/// room for many merges and catches any missing or doubled triangle.
pub const PARTITION_AREA_REL: f64 = 1e-9;

/// Input coordinates and inverse-depth coefficients beyond this magnitude are rejected as bad
/// input: squares and cross products of them must stay finite (1e100^2 < f64::MAX = 1.8e308), and
/// spade refuses coordinates beyond about 3e60 anyway.
pub const PARTITION_MAX_COORD: f64 = 1e100;

// ---- Exact soft shadows (beams::occlusion, svazek::shadow) --------------------------------

/// Relative slack of the coherence culler's separating-axis test (the convex hull of a
/// coherence cell and a light against KD node boxes): a box is rejected on an axis `a` only
/// when it is beyond the hull's interval by more than `SHADOW_HULL_SLACK_REL * |a|_1 * M`,
/// `M` the largest coordinate magnitude of the scene and the hull. The dot products carry a
/// few 2^-52 of `|a|_1 M`; 1e-10 is the culling slack of `CULL_PLANE_REL`: generous (culling
/// must be conservative) and still far below any modelled gap.
pub const SHADOW_HULL_SLACK_REL: f64 = 1e-10;

/// A coherence cell `[k h, (k + 1) h]` (k = floor(p / h)) is padded by this times
/// `h + |k h|` on every side, so the points assigned to it lie inside it despite the
/// rounding of `p / h` and `k h` (a few 2^-52 of `|p|`). 1e-9 is far above that and a
/// negligible enlargement of the cell.
pub const SHADOW_CELL_PAD_REL: f64 = 1e-9;

// ---- cones and round lights ----

/// A receiver closer to a sphere light's centre than `radius * (1 + this)` counts as inside
/// (or on) the light and gets nothing from it: there the cap's half-angle tends to 90 degrees
/// and `tan` of it overflows. 1e-9 is far above the rounding of `|c - p|` (1e-16 relative) and
/// far below any meaningful gap between a receiver and a light.
pub const ROUND_LIGHT_INSIDE_REL: f64 = 1e-9;

/// A round light's shadow cone is exact only while the cap's `tan(alpha)` (the radius of its
/// disk in the gnomonic frame) is at most this; wider caps (a distant light wider than
/// 179.9885 degrees, a receiver closer to a sphere light's surface than 5e-9 of its radius)
/// are sampled, counted as fallbacks. The cone's culling, clipping and partition work in frame
/// coordinates up to `tan(alpha)`, against which the occluders shrink: in a probe (the
/// half-plane scene of tests/cones.rs, 42 points, 65 536 samples each, so resolving about 1 %
/// of the hemisphere) the exact value agreed with sampling up to tan(alpha) = 1e6 and was off
/// by 0.5 from 1e7 on; 1e4 keeps a margin of 100. Small occluders matter before that: the
/// projection drops facets below `DEGENERATE_AREA_REL` of the squared section size, which
/// `ROUND_LIGHT_DROPPED_REL` accounts for.
pub const ROUND_LIGHT_MAX_TAN: f64 = 1e4;

/// A round light's shadow cone refuses (the point is sampled, counted) when the occluders its
/// projection dropped as too small (area below `DEGENERATE_AREA_REL` of the squared section
/// size) could hide more than this fraction of the cap's solid angle (their summed frame
/// areas bound what they hide). Under wide caps the section is large and a finely tessellated
/// occluder fell below that size whole: it cast no shadow (an independent review: 80 000
/// triangles hiding 2.8 % of the hemisphere). 1e-9 matches the exactness the tests demand.
pub const ROUND_LIGHT_DROPPED_REL: f64 = 1e-9;

/// The cone renderer's tile beam is the bounding rectangle of its pixels' 16-gons enlarged by
/// this fraction of its size, so that every pixel's 16-gon lies strictly inside the rectangle
/// the tile's facets are clipped to (a facet edge on the section boundary is legal but pointless
/// work). 1e-6 of a tile is far above rounding and adds < 1e-5 of the tile area.
pub const CONE_TILE_PAD_REL: f64 = 1e-6;

// ---- beam renderer (src/beamtrace.rs) ----

/// Margin (pixels) by which a tile beam's section extends past its tile when its facets are
/// projected and clipped. Without it a facet covering the tile is clipped exactly to the tile's
/// border, and the rounding of that clip leaves the border corners a few ulps outside it: every
/// square on the tile border fails the "one facet covers it" test and is split down to pixels
/// that are partitioned for nothing. Any margin well above rounding (~1e-12 px) works; half a
/// pixel keeps the extra candidates few (facets are still culled against the beam).
pub const BEAM_TILE_MARGIN_PX: f64 = 0.5;

// ---- beam renderer: coplanar facet groups (src/beamtrace.rs) ----

/// Two facet edges of one polygon's triangles count as the same (shared, internal) edge when
/// their endpoints agree to this many pixels, an outline edge counts as crossing a square
/// when it comes this close to it, and a square's corner this close to a member counts as
/// inside the group (it may lie in the gap between two copies of a shared edge). Shared
/// diagonals are projected from the same 3D vertices,
/// but where the tile clip cuts them each triangle computes the cut point itself, so they can
/// differ by rounding (~1e-12 px at film coordinates of 1e4 px). 1e-9 px is far above that;
/// treating a gap that thin as closed changes a pixel's coverage by under 1e-9 of its area.
pub const BEAM_GROUP_EDGE_PX: f64 = 1e-9;

// ---- shadowperf ----

/// Slack of the per-point triangle culler of exact soft shadows (`svazek::shadow::TriCuller`):
/// a vertex `x` is outside a plane `(nrm, o)` only when `nrm . (x - o) < -slack` with
/// `slack = SHADOW_TRI_SLACK_REL * |nrm|_1 * |x - o|_1`. The dot product's rounding error is
/// below `3 eps |nrm|_1 |x - o|_1` (~7e-16 of that product), so 1e-9 never rejects a triangle
/// that touches a plane, and it is far below any geometric gap that matters. (Since round 3
/// the area lights' culler uses `SHADOW_TRI_SLACK_SCENE_REL`; this one serves the light beams
/// of point lights in `svazek::pointshadow`, same reasoning.)
pub const SHADOW_TRI_SLACK_REL: f64 = 1e-9;

// ---- exact point-light shadows in the beam renderer (src/pointshadow.rs) ----

/// A polygon counts as planar for the exact point-light shadow path when every vertex lies
/// within this fraction of the scene's bounding-box diagonal of the plane through its first
/// vertex with its Newell normal; other polygons are shaded with shadow rays at their
/// quadrature points. Its own triangles are then not occluders of the polygon: a fold of
/// 1e-6 of the scene would cast a shadow sliver of that width (over a pixel of a 512-pixel
/// image of the scene, under 1e-3 of the pixel), while quads that are planar to their file's
/// printed digits deviate by ~1e-17 of it. (The Cornell box's left wall is folded by 1.7e-3
/// of the diagonal in the published data: it is shaded with shadow rays.)
pub const POINT_SHADOW_PLANAR_REL: f64 = 1e-6;

// ---- shadow cost round 3 ----

/// Distance (relative to the light's extent, in the light's frame) below which the boundary
/// path of the occlusion ([`crate::boundary`]) treats a point as on a line: end points this
/// close to an edge split it, sub-segments shorter than this are dropped, and a midpoint this
/// close to an edge line has its sides decided by that edge's direction. The same value as
/// `PARTITION_MERGE_REL` (far above the rounding of clipped coordinates, ~1e-15 of the
/// extent, even after the amplification of a shallow crossing; a dropped sub-segment moves
/// less than 1e-10 of the light's area per segment).
pub const SHADOW_BOUNDARY_TOL_REL: f64 = 1e-10;

/// An edge line through a midpoint (within the tolerance) decides the side test by the sign of
/// `cos` of its inward normal against the side's direction only when `|cos|` is at least this;
/// below, the edge is nearly perpendicular to the segment and passes through its midpoint,
/// which only a crossing missed by the splitting can cause: a doubt, the partition decides.
/// 1e-3 is far from both the parallel edges of shared or clipped lines (|cos| = 1) and from
/// rounding, and such near-perpendicular incidences are rare enough that the fallback costs
/// nothing measurable.
pub const SHADOW_BOUNDARY_SIDE_MIN: f64 = 1e-3;

/// Edges whose inward normals have `|cos| >=` this against a segment's normal are collinear
/// with it (the segment lies on them, within the tolerance): the earlier polygon owns the
/// segment. 1 - 1e-6 is an angle below 1.5e-3 rad; over the tolerance band of an edge this
/// only matters for lines that coincide up to rounding (shared triangle edges, lines clipped
/// to the same light edge).
pub const SHADOW_BOUNDARY_PARALLEL_COS: f64 = 1.0 - 1e-6;

/// Factor of the boundary's consistency checks: the vector sum of the boundary segments must
/// be below this times the tolerance times (segments + 1) (each dropped or merged piece moves
/// an end point by at most about twice the tolerance), and the area within this times the
/// tolerance times the light's perimeter of [0, light area]. A missing or doubled segment
/// longer than a few tolerances fails the first check.
pub const SHADOW_BOUNDARY_CLOSURE: f64 = 8.0;

/// Slack of the per-point triangle culler of exact soft shadows (`svazek::shadow::TriCuller`)
/// in its cheap form: a vertex `x` is outside a plane `(nrm, o)` only when
/// `nrm . x < nrm . o - slack` with `slack = SHADOW_TRI_SLACK_SCENE_REL * |nrm|_1 * S`, `S`
/// six times the largest coordinate magnitude of the scene and the point (so `S` bounds
/// `|x|_1 + |o|_1`). The rounding of the two dot products is below `4 eps |nrm|_1 S`; 1e-9
/// never rejects a triangle that touches a plane and is far below any modelled gap. One
/// threshold per plane, no per-vertex slack. The same slack widens a folded light's slab and
/// pads the boxes of its grid of self-occluders (`svazek::shadow`, `FoldOccluders`).
pub const SHADOW_TRI_SLACK_SCENE_REL: f64 = 1e-9;

/// A scene polygon is handed to the exact-shadow occlusion whole (instead of its triangles)
/// only when every vertex lies within this times its extent of its Newell plane: then the
/// polygon and the union of its triangles differ by at most that distance, which moves the
/// visible light's area by less than 1e-12 of it. Exactly planar faces (quads of boxes) pass
/// at rounding level (~1e-16).
pub const SHADOW_MERGE_PLANAR_REL: f64 = 1e-12;
/// Forward error bound coefficient of the 3x3 orientation determinant `[a-p, b-p, c-p]`
/// computed from raw coordinates: |fl(det) - det| <= (7u + 56u^2) * permanent (Shewchuk's
/// `o3derrboundA`, u = 2^-53; the permanent is the determinant's expansion with every
/// product in absolute value). [`crate::poly::certainly_behind`] uses 8u, above that bound:
/// it says "behind" only when the computed value exceeds this times the permanent, so the
/// sign it reports is the exact one. The exact shadows drop a closed mesh's facet only on
/// that answer (svazek::shadow, `Solids`).
pub const ORIENT3D_ERRBOUND: f64 = 4.0 * f64::EPSILON;
/// Smallest permanent (of the differences scaled to a largest magnitude in [1, 2)) for
/// which [`crate::poly::certainly_behind`] trusts [`ORIENT3D_ERRBOUND`]: products that
/// underflow err by up to 2^-1074 each, which Shewchuk's relative bound does not cover; above
/// 2^-900 the few of them are far below one ulp of the permanent. Below, the configuration is
/// degenerate (the point nearly on an edge line) and the answer is "cannot tell".
pub const ORIENT3D_MIN_PERMANENT: f64 = 1.1830521861667747e-271;
/// A closed mesh counts as a solid (svazek::shadow, `Solids`) only when its signed volume
/// (a sum of triple products about its box's centre) exceeds this fraction of the same sum
/// taken in absolute values: the volume's sign then tells its winding (outward or inward)
/// beyond any rounding (the sum's error is below (3n + 16) u times that sum, u = 2^-53, far
/// below 1e-6 for any n below 10^9 triangles). A convex solid has ratio 1; a two-sided
/// sheet (two coincident faces of opposite winding) has a volume of zero and is no solid.
pub const SOLID_VOLUME_REL: f64 = 1e-6;

// ---- partition round 3 ----

/// Split path of the partition (convex cells cut along segment lines): a cell vertex closer
/// than this (relative to the section's radius, absolute in the normalised frame) to a cutting
/// line counts as on it and goes to both parts, and a cell is cut only when vertices lie
/// farther than this on both sides. So no cell thinner than this is made (the slivers that
/// rounding would otherwise produce around pencils and near-coincident edges), and a skipped
/// cut moves less than this times the section's diameter of area (< 1e-9 of it). The same
/// value as `PARTITION_MERGE_REL`, so both paths resolve features down to the same size.
pub const PARTITION_CUT_REL: f64 = PARTITION_MERGE_REL;
