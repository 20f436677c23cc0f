//! The visible part of an area light seen from a receiver point past occluders.
//!
//! For a receiver point `p` with unit normal `n`, a convex planar light polygon and occluder
//! polygons, [`Occlusion::visible_light`] returns the part of the light that `p` sees, as
//! triangles in the light's frame, with its exact area and its exact cosine-weighted solid
//! angle (Lambert's formula). The irradiance from a light of uniform radiance `L` is
//! `E = L * cos_integral`.
//!
//! Steps:
//! 1. the beam from `p` towards the light ([`Beam::towards_polygon`]: frame in the light's
//!    plane, `far = 1` on the light);
//! 2. the light is clipped in its frame by `p`'s tangent plane (the half-plane where
//!    `n . (x - p) >= 0`): the part below the horizon contributes nothing to the irradiance;
//!    it is not "seen" either;
//! 3. each occluder is projected into the frame with [`crate::clip::project_polygon_with`], clipped by the
//!    tangent plane (occluders below the horizon cannot block a ray to the part above it) and
//!    by the far plane (only what lies between `p` and the light counts), and to the clipped
//!    light;
//! 4. fast path: no occluder facet left means the whole clipped light is visible, no
//!    partition;
//! 5. otherwise, by default ([`OcclusionMethod::Boundary`]), the boundary of the clipped light
//!    minus the union of the facets is found by [`Boundary::build`] (no triangulation), and
//!    the visible area is its shoelace sum and `cos_integral` the Lambert sum over its
//!    segments ([`lambert_segments_in_frame`]): both formulas are sums over boundary edges;
//! 6. when the boundary path doubts (a non-convex facet, an undecidable side test, a failed
//!    closure check), or with [`OcclusionMethod::Partition`], the [`Partitioner`] splits the
//!    clipped light, the region with id `None` (covered by no occluder) is the visible part
//!    and `cos_integral` is the sum of [`lambert_in_frame`] over its triangles.
//!
//! # The fraction
//! [`VisibleLight::fraction`] is the visible area divided by the area of the **whole** light
//! (not of its above-horizon part): the fraction of the light's area that `p` sees, above its
//! horizon and past every occluder. It is 1 only when the whole light is above the horizon and
//! unblocked, and exactly 0 in an umbra or when the light is entirely below the horizon.
//! Which side of the light emits is the caller's business (the geometry is two-sided here).

use glam::{DVec2, DVec3};

use crate::Facet;
use crate::Partition;
use crate::PartitionError;
use crate::beam::{Beam, Frame, section_extent};
use crate::boundary::Boundary;
use crate::clip::{ClipScratch, project_polygon_into};
use crate::irradiance::{lambert_in_frame, lambert_segments_in_frame};
use crate::partition::Partitioner;
use crate::poly::{self, Plane};
use crate::tol;

/// The one facet id every occluder gets. Only the region covered by no occluder matters, so
/// occluders need not be told apart: with one id the partition adds no depth-flip lines
/// between them (fewer constraints, none along the shared edges of a solid's faces), and
/// coplanar neighbours with a shared edge (a quad's two triangles, adjacent faces) have that
/// edge dropped as an internal diagonal, which is exact for their union.
const OCCLUDER_ID: u32 = 0;

/// How [`Occlusion::visible_light`] got its answer (for statistics and tests).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum OcclusionPath {
    /// Nothing of the light is seen: degenerate light, receiver in the light's plane, or the
    /// light wholly below the horizon. No occluder was projected.
    #[default]
    NoLight,
    /// No occluder facet overlaps the (clipped) light: Lambert of the whole clipped light.
    Unoccluded,
    /// The boundary of the visible part decided (no partition, no pieces).
    Boundary,
    /// The partition decided what is visible (by choice or as the boundary path's fallback).
    Partitioned,
}

/// The algorithm for lights that some occluder overlaps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum OcclusionMethod {
    /// The boundary path, with the partition as fallback on doubt (fast; no pieces).
    #[default]
    Boundary,
    /// Always the partition (fills [`VisibleLight::pieces`]; the reference of the tests).
    Partition,
}

/// The visible part of a light (see the module doc).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VisibleLight {
    /// Visible area over the whole light's area, in [0, 1].
    pub fraction: f64,
    /// Cosine-weighted solid angle of the visible part; irradiance = radiance * this.
    pub cos_integral: f64,
    /// Visible area (world units squared: the frame is orthonormal).
    pub visible_area: f64,
    /// Area of the whole light polygon.
    pub light_area: f64,
    /// The visible part as disjoint triangles in the light's frame (`frame`), on the paths
    /// `Unoccluded` and `Partitioned`; empty on the path `Boundary`.
    pub pieces: Vec<[DVec2; 3]>,
    /// The light's frame from [`Beam::towards_polygon`] (`frame.point(xy)` is the 3D point).
    pub frame: Option<Frame>,
    pub path: OcclusionPath,
}

impl VisibleLight {
    fn reset(&mut self) {
        self.fraction = 0.0;
        self.cos_integral = 0.0;
        self.visible_area = 0.0;
        self.light_area = 0.0;
        self.pieces.clear();
        self.frame = None;
        self.path = OcclusionPath::NoLight;
    }
}

/// Reusable scratch for [`Occlusion::visible_light`]: the partitioner, clipping buffers, the
/// facet list and the result. Keep one per worker.
#[derive(Default)]
pub struct Occlusion {
    partitioner: Partitioner,
    /// The partition's result, kept to reuse its buffers.
    part: Partition,
    clip: ClipScratch,
    facets: Vec<Facet>,
    /// The projected occluders, flat: vertices, (start, end) per facet, inverse depths and
    /// their rounding bounds.
    fverts: Vec<DVec2>,
    franges: Vec<(u32, u32)>,
    finv: Vec<(DVec3, DVec3)>,
    boundary: Boundary,
    method: OcclusionMethod,
    section: Vec<DVec2>,
    out: VisibleLight,
}

impl Occlusion {
    pub fn new() -> Occlusion {
        Occlusion::default()
    }

    /// Number of occluder facets (projected, overlapping the clipped light) of the last call.
    pub fn last_facet_count(&self) -> usize {
        self.franges.len()
    }

    /// An engine that uses `method` for occluded lights.
    pub fn with_method(method: OcclusionMethod) -> Occlusion {
        Occlusion {
            method,
            ..Occlusion::default()
        }
    }

    /// The part of the convex planar `light` that `p` (unit normal `n`) sees past
    /// `occluders` (planar polygons, for example a mesh's triangles). The caller leaves out
    /// the light itself and the receiver's own polygon.
    ///
    /// Bad or degenerate input (non-finite values, a light with no area or not convex as seen
    /// from its own plane, `p` in the light's plane) gives a result with nothing visible.
    /// `Err` only when the partition fails; the caller then falls back on sampling. Never NaN.
    pub fn visible_light<I, P>(
        &mut self,
        p: DVec3,
        n: DVec3,
        light: &[DVec3],
        occluders: I,
    ) -> Result<&VisibleLight, PartitionError>
    where
        I: IntoIterator<Item = P>,
        P: AsRef<[DVec3]>,
    {
        self.out.reset();
        if !p.is_finite() || !n.is_finite() {
            return Ok(&self.out);
        }
        // Step 1: the beam towards the light.
        let Some(beam) = Beam::towards_polygon(p, light) else {
            return Ok(&self.out);
        };
        self.visible_through(&beam, n, occluders)
    }

    /// [`Occlusion::visible_light`] with the beam already built by
    /// [`Beam::towards_polygon`]`(p, light)` (its apex is `p`; callers that also cull with
    /// the beam build it once).
    pub fn visible_through<I, P>(
        &mut self,
        beam: &Beam,
        n: DVec3,
        occluders: I,
    ) -> Result<&VisibleLight, PartitionError>
    where
        I: IntoIterator<Item = P>,
        P: AsRef<[DVec3]>,
    {
        self.out.reset();
        let p = beam.apex;
        if !p.is_finite() || !n.is_finite() || beam.section.len() < 3 {
            return Ok(&self.out);
        }
        let light_area = beam.section_area();
        self.out.light_area = light_area;
        self.out.frame = Some(beam.frame);
        // Step 2: clip the light by the tangent plane, n . (origin + x u + y v - p) >= 0.
        let f = &beam.frame;
        let hn = DVec2::new(n.dot(f.u), n.dot(f.v));
        let hd = n.dot(f.origin - p);
        self.section.clear();
        poly::clip_half_plane(&beam.section, hn, hd, &mut self.section);
        poly::dedup_closed(&mut self.section);
        let ext = section_extent(&beam.section);
        let clipped_area = poly::signed_area(&self.section);
        if self.section.len() < 3
            || poly::not_above(clipped_area, tol::DEGENERATE_AREA_REL * ext * ext)
        {
            return Ok(&self.out);
        }
        let whole = clipped_area >= light_area;
        // Only what lies between the beam's near and far planes occludes (a caller may end
        // the beam short of the light); an empty slab lets nothing occlude.
        let slab = beam.far > beam.near;
        let (near, far) = if slab {
            (beam.near, beam.far)
        } else {
            (0.0, 1.0)
        };
        let clipped;
        let beam = if whole {
            beam
        } else {
            // The clipped light is convex (a convex polygon cut by a line); rounding that
            // Beam::new's convexity test refuses is a failure the caller falls back on. It
            // keeps the beam's near and far planes.
            clipped = Beam::new(p, beam.frame, self.section.clone(), near, far)
                .ok_or_else(|| PartitionError::Failed("light clipped by the horizon".into()))?;
            &clipped
        };
        // Step 3: project the occluders (tangent plane as the extra half-space), flat.
        let extra = [Plane::through(p, n)];
        let pr = beam.projector();
        self.fverts.clear();
        self.franges.clear();
        self.finv.clear();
        for poly3 in occluders.into_iter().filter(|_| slab) {
            let start = self.fverts.len() as u32;
            if let Some(q) = project_polygon_into(
                &mut self.clip,
                beam,
                &pr,
                poly3.as_ref(),
                &extra,
                &mut self.fverts,
            ) {
                self.franges.push((start, self.fverts.len() as u32));
                self.finv.push(q);
            }
        }
        let visible_area;
        if self.franges.is_empty() {
            // Step 4: nothing in the way: the whole clipped light, as a fan (it is convex).
            self.out.path = OcclusionPath::Unoccluded;
            visible_area = poly::signed_area(&beam.section).max(0.0);
            let s = &beam.section;
            for k in 1..s.len() - 1 {
                self.out.pieces.push([s[0], s[k], s[k + 1]]);
            }
            self.out.cos_integral = lambert_in_frame(p, n, &beam.frame, &beam.section);
        } else if let Some(a) = (self.method == OcclusionMethod::Boundary)
            .then(|| self.boundary_area(&beam.section, ext))
            .flatten()
        {
            // Step 5: the boundary of the visible part: shoelace and Lambert over it.
            self.out.path = OcclusionPath::Boundary;
            visible_area = a.clamp(0.0, clipped_area);
            self.out.cos_integral =
                lambert_segments_in_frame(p, n, &beam.frame, &self.boundary.segments);
        } else {
            // Step 6: partition; the region with id None is the visible part.
            self.out.path = OcclusionPath::Partitioned;
            self.facets.clear();
            for (&(a, b), &(q, e)) in self.franges.iter().zip(&self.finv) {
                self.facets.push(Facet {
                    id: OCCLUDER_ID,
                    verts: self.fverts[a as usize..b as usize].to_vec(),
                    inv_depth: q,
                    inv_depth_err: e,
                });
            }
            self.partitioner
                .partition_into(&beam.section, &self.facets, &mut self.part)?;
            let mut area = 0.0;
            if let Some(r) = self.part.regions.iter().find(|r| r.id.is_none()) {
                area = r.area;
                self.out.pieces.extend_from_slice(&r.triangles);
            }
            visible_area = area.max(0.0);
            // Lambert of the visible pieces.
            let mut c = 0.0;
            for t in &self.out.pieces {
                c += lambert_in_frame(p, n, &beam.frame, t);
            }
            self.out.cos_integral = c;
        }
        self.out.visible_area = visible_area.min(light_area);
        self.out.fraction = (self.out.visible_area / light_area).clamp(0.0, 1.0);
        if !self.out.cos_integral.is_finite() {
            self.out.cos_integral = 0.0;
        }
        self.out.cos_integral = self.out.cos_integral.clamp(0.0, std::f64::consts::PI);
        debug_assert!(self.out.fraction.is_finite());
        Ok(&self.out)
    }
}

impl Occlusion {
    /// The visible area of `section` minus the projected facets by the boundary path
    /// (segments left in `self.boundary`), `None` on doubt.
    fn boundary_area(&mut self, section: &[DVec2], ext: f64) -> Option<f64> {
        let b = &mut self.boundary;
        b.clear();
        b.push_polygon(section).ok()?;
        for &(s, e) in &self.franges {
            b.push_polygon(&self.fverts[s as usize..e as usize]).ok()?;
        }
        b.build(tol::SHADOW_BOUNDARY_TOL_REL * ext).ok()?;
        Some(b.area())
    }
}

/// [`Occlusion::visible_light`] with a fresh scratch (allocates; for tests and one-off use).
pub fn visible_light<I, P>(
    p: DVec3,
    n: DVec3,
    light: &[DVec3],
    occluders: I,
) -> Result<VisibleLight, PartitionError>
where
    I: IntoIterator<Item = P>,
    P: AsRef<[DVec3]>,
{
    Occlusion::new()
        .visible_light(p, n, light, occluders)
        .cloned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::irradiance::lambert;

    fn square(c: DVec3, h: f64) -> Vec<DVec3> {
        vec![
            c + DVec3::new(-h, 0.0, -h),
            c + DVec3::new(h, 0.0, -h),
            c + DVec3::new(h, 0.0, h),
            c + DVec3::new(-h, 0.0, h),
        ]
    }

    const NONE: [[DVec3; 3]; 0] = [];

    #[test]
    fn no_occluder_is_lambert_of_whole_light() {
        let light = square(DVec3::new(0.0, 2.0, 0.0), 0.5);
        let p = DVec3::new(0.3, 0.0, -0.2);
        let v = visible_light(p, DVec3::Y, &light, NONE).unwrap();
        assert_eq!(v.path, OcclusionPath::Unoccluded);
        assert_eq!(v.fraction, 1.0);
        let want = lambert(p, DVec3::Y, &light);
        assert!((v.cos_integral - want).abs() <= 1e-14 * want);
        assert!((v.light_area - 1.0).abs() < 1e-14);
    }

    #[test]
    fn light_below_horizon_and_bad_input_see_nothing() {
        let light = square(DVec3::new(0.0, 2.0, 0.0), 0.5);
        let v = visible_light(DVec3::ZERO, -DVec3::Y, &light, NONE).unwrap();
        assert_eq!((v.fraction, v.cos_integral), (0.0, 0.0));
        assert_eq!(v.path, OcclusionPath::NoLight);
        let v = visible_light(DVec3::NAN, DVec3::Y, &light, NONE).unwrap();
        assert_eq!((v.fraction, v.cos_integral), (0.0, 0.0));
        // Receiver in the light's plane.
        let v = visible_light(DVec3::new(3.0, 2.0, 0.0), DVec3::Y, &light, NONE).unwrap();
        assert_eq!((v.fraction, v.cos_integral), (0.0, 0.0));
        // Degenerate light.
        let line = [DVec3::ZERO, DVec3::X, DVec3::X * 2.0];
        let v = visible_light(DVec3::new(0.0, -1.0, 0.0), DVec3::Y, &line, NONE).unwrap();
        assert_eq!((v.fraction, v.cos_integral), (0.0, 0.0));
    }

    #[test]
    fn pieces_match_area_and_lambert() {
        // An occluder covering part of the light: the pieces' area is the visible area and
        // their Lambert sum is the cos integral.
        let light = square(DVec3::new(0.0, 2.0, 0.0), 0.5);
        let occ = square(DVec3::new(0.3, 1.0, 0.1), 0.2);
        let p = DVec3::ZERO;
        let mut engine = Occlusion::with_method(OcclusionMethod::Partition);
        let v = engine
            .visible_light(p, DVec3::Y, &light, [&occ])
            .unwrap()
            .clone();
        assert_eq!(v.path, OcclusionPath::Partitioned);
        // The default (boundary) path agrees and has no pieces.
        let b = visible_light(p, DVec3::Y, &light, [&occ]).unwrap();
        assert_eq!(b.path, OcclusionPath::Boundary);
        assert!(b.pieces.is_empty());
        assert!((b.visible_area - 0.79).abs() < 1e-12, "{}", b.visible_area);
        assert!((b.cos_integral - v.cos_integral).abs() < 1e-13 * v.cos_integral);
        let f = v.frame.unwrap();
        let a: f64 = v.pieces.iter().map(|t| poly::signed_area(t)).sum();
        assert!((a - v.visible_area).abs() < 1e-12);
        // The occluder at half height casts x in [0.2, 1.0], z in [-0.2, 0.6] on the light's
        // plane: it covers 0.3 x 0.7 of the light.
        assert!((v.visible_area - 0.79).abs() < 1e-12, "{}", v.visible_area);
        assert!((v.fraction - 0.79).abs() < 1e-12);
        let c: f64 = v
            .pieces
            .iter()
            .map(|t| lambert_in_frame(p, DVec3::Y, &f, t))
            .sum();
        assert_eq!(c, v.cos_integral);
        assert!(v.cos_integral < lambert(p, DVec3::Y, &light));
    }
}
