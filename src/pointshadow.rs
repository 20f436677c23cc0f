//! Exact hard shadows of point lights inside pixels (the beam renderer).
//!
//! A visible region of a pixel shows one planar polygon `P`. The points of `P` that a point
//! light `L` does not see are the central projections from `L` onto `P`'s plane of the
//! occluders lying between `L` and that plane. Seen from the eye, those shadow polygons are
//! polygons on the film again (two central projections), so the lit part of the region is
//! the region minus their film images: a partition of each region triangle
//! ([`beams::partition::Partitioner`]) with the shadow polygons as facets gives it exactly,
//! and the light's (smooth) irradiance is then integrated over the lit triangles only.
//!
//! Steps of [`PointShadows::prepare`], for one polygon, one light and a convex film patch
//! (a quadtree square or the hull of a region) that sees the polygon everywhere:
//! 1. the light must be on the viewer's side of the plane (else it adds nothing there);
//! 2. the patch's footprint on the plane (primary rays through its corners) and the beam from
//!    the light through that footprint gather the candidate occluders from the KD-tree
//!    ([`BeamCuller`]);
//! 3. each candidate is clipped to the slab between the plane and the light, both shrunk by
//!    the renderer's ray offset `ctx.offset` (the same offset the shadow rays of the point-ray
//!    renderer use, so surfaces touching or lying in the plane do not shadow it), projected
//!    from the light onto the plane, and projected from the eye into the film, clipped to the
//!    patch's bounding rectangle ([`beams::clip::project_polygon`]).
//!
//! [`PointShadows::lit_part`] then classifies a convex section (a pixel or a region
//! triangle): wholly lit (no shadow facet meets it), wholly dark (one facet contains it), or
//! partitioned into lit triangles. A polygon that is planar within
//! [`tol::POINT_SHADOW_PLANAR_REL`] is one [`Surface`]; a folded one is cut by its triangles'
//! film images and each piece uses its triangle's plane (the polygon's other triangles are
//! then real occluders, as for shadow rays). Failures (a partition, a patch whose corners
//! miss the plane) are reported so the caller falls back on shadow rays at its quadrature
//! points.

use crate::gather::Gather;
use crate::shading::RenderContext;
use beams::beam::Beam;
use beams::clip::{ClipScratch, project_polygon_with};
use beams::cull::BeamCuller;
use beams::partition::Partitioner;
use beams::poly::{Plane, clip_plane_3d, orient2d};
use beams::{Facet, Partition, PartitionError, tol};
use glam::{DVec2, DVec3};
use std::ops::Range;

/// Why the exact path does not apply; the caller shades with shadow rays instead.
#[derive(Clone, Debug, PartialEq)]
pub enum NotExact {
    /// A corner of the patch does not see the polygon's plane in front of the eye.
    Footprint,
    /// More shadow facets meet a section than the caller's budget.
    TooManyFacets,
    /// The partition of a section failed.
    Partition(PartitionError),
}

/// How much of a section one point light sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lit {
    /// All of it: no shadow facet meets the section.
    All,
    /// None of it (the light is behind the plane, or shadow facets cover the section).
    Nothing,
    /// Part of it: the lit triangles were appended to the caller's list.
    Part,
}

/// The shadow facets of one point light over the current patch.
#[derive(Clone, Debug, Default)]
struct LightSet {
    /// The light is on the viewer's side of the plane (otherwise nothing is lit).
    faces: bool,
    facets: Vec<Facet>,
    /// Each facet's bounding box (lower, upper corner), computed once per patch.
    boxes: Vec<(DVec2, DVec2)>,
}

/// Bounding box (lower, upper corner) of a 2D point set.
fn bbox(pts: &[DVec2]) -> (DVec2, DVec2) {
    pts.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    )
}

/// Per-worker state: the shadow facets of every point light over the current patch, and the
/// buffers of the gather, the clipping and the partition.
#[derive(Default)]
pub struct PointShadows {
    sets: Vec<LightSet>,
    gather: Gather,
    clip: ClipScratch,
    slab_a: Vec<DVec3>,
    slab_b: Vec<DVec3>,
    here: Vec<Facet>,
    partitioner: Partitioner,
    part: Partition,
    /// KD-tree gathers of light beams, shadow partitions (for the statistics).
    pub gathers: u64,
    pub partitions: u64,
}

/// A planar piece of surface that receives shadows: a point of its plane, its unit normal
/// (either orientation) and its own triangles (never its occluders).
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    pub q: DVec3,
    pub normal: DVec3,
    pub own: Range<u32>,
    /// The ray offset of its points ([`RenderContext::offset_at`] of its polygon).
    pub offset: f64,
}

impl Surface {
    /// Polygon `poly` as one surface when it is planar within
    /// [`tol::POINT_SHADOW_PLANAR_REL`] of the scene's size `scale` (every vertex within that
    /// distance of the plane through its first vertex with its Newell normal).
    pub fn of_polygon(ctx: &RenderContext, poly: u32, scale: f64) -> Option<Surface> {
        let pg = &ctx.scene.polygons[poly as usize];
        let n = pg.normal;
        let mut it = ctx.scene.polygon_positions(poly);
        let q = it.next()?;
        let limit = tol::POINT_SHADOW_PLANAR_REL * scale;
        (n.is_finite() && n != DVec3::ZERO && it.all(|p| n.dot(p - q).abs() <= limit)).then(|| {
            Surface {
                q,
                normal: n,
                own: pg.first_tri..pg.first_tri + pg.tri_count,
                offset: ctx.offset_at(Some(poly)),
            }
        })
    }

    /// Triangle `t` as a surface (one triangle of a folded polygon); `None` when degenerate.
    pub fn of_triangle(ctx: &RenderContext, t: u32) -> Option<Surface> {
        let [a, b, c] = ctx.kd.triangle(t);
        let n = (b - a).cross(c - a).normalize_or_zero();
        (n != DVec3::ZERO && a.is_finite()).then_some(Surface {
            q: a,
            normal: n,
            own: t..t + 1,
            offset: ctx.offset_at(Some(ctx.scene.tri_polygon[t as usize])),
        })
    }
}

impl PointShadows {
    /// Prepares the shadow facets of every point light of `lights` (positions) on the plane
    /// of `surf`, over the convex film patch `patch` (pixel units, counter-clockwise or
    /// clockwise) through which the surface is seen.
    pub fn prepare(
        &mut self,
        ctx: &RenderContext,
        surf: &Surface,
        lights: &[DVec3],
        patch: &[DVec2],
    ) -> Result<(), NotExact> {
        let q = surf.q;
        let eye = ctx.frame.eye;
        // The plane's normal on the viewer's side.
        let n = if surf.normal.dot(eye - q) >= 0.0 {
            surf.normal
        } else {
            -surf.normal
        };
        // Step 2a: the patch's footprint on the plane.
        let mut foot = Vec::with_capacity(patch.len());
        for p in patch {
            let ray = ctx.frame.primary_ray(p.x, p.y);
            let denom = n.dot(ray.dir);
            let s = n.dot(q - ray.origin) / denom;
            if !(s > 0.0 && s.is_finite()) {
                return Err(NotExact::Footprint);
            }
            foot.push(ray.origin + ray.dir * s);
        }
        // The eye beam over the patch's bounding rectangle (film frame, pixel units).
        let (lo, hi) = bbox(patch);
        let rect = vec![
            DVec2::new(lo.x, lo.y),
            DVec2::new(hi.x, lo.y),
            DVec2::new(hi.x, hi.y),
            DVec2::new(lo.x, hi.y),
        ];
        let film = crate::beamtrace::film_frame(ctx);
        let Some(eye_beam) = Beam::new(eye, film, rect, 0.0, f64::INFINITY) else {
            return Err(NotExact::Footprint);
        };
        let off = surf.offset;
        self.sets.resize_with(lights.len(), LightSet::default);
        for (k, &l) in lights.iter().enumerate() {
            let set = &mut self.sets[k];
            set.facets.clear();
            set.boxes.clear();
            // Step 1: the light must be on the viewer's side. Within the offsets of both the
            // surface and the light nothing fits between them: lit, as the point rays' shadow
            // rays, which are not traced then (a point light 5 units over a triangle 1e12
            // across, whose offset is 1e-9 of it, was black with beams and lit with rays).
            let dl = n.dot(l - q);
            let short = crate::shading::stop_short(off, l);
            set.faces = dl > 0.0;
            if !set.faces || dl <= off + short {
                continue;
            }
            // Step 2b: the occluders between the light and the footprint.
            let Some(light_beam) = Beam::towards_polygon(l, &foot) else {
                return Err(NotExact::Footprint);
            };
            let culler = BeamCuller::new(&light_beam);
            self.gather.collect(&ctx.kd, |b| culler.is_outside(b));
            self.gathers += 1;
            let sides = light_beam.side_planes();
            // Step 3: clip to the slab, project from the light, then from the eye.
            let near = Plane::through(q + n * off, n);
            let far = Plane::through(l - n * short, -n);
            for &t in &self.gather.tris {
                // The surface does not shadow itself (planar within the tolerance).
                if surf.own.contains(&t) {
                    continue;
                }
                let tri = ctx.kd.triangle(t);
                // Cheap rejection: all corners beyond one side plane of the light beam
                // (the slack of the area lights' triangle culler, same reasoning).
                if sides.iter().any(|p| {
                    tri.iter().all(|&x| {
                        let d = x - l;
                        let slack = tol::SHADOW_TRI_SLACK_REL
                            * p.n.abs().element_sum()
                            * d.abs().element_sum();
                        p.n.dot(d) < -slack
                    })
                }) {
                    continue;
                }
                clip_plane_3d(&tri, &near, &mut self.slab_a);
                if self.slab_a.len() < 3 {
                    continue;
                }
                clip_plane_3d(&self.slab_a, &far, &mut self.slab_b);
                if self.slab_b.len() < 3 {
                    continue;
                }
                for y in self.slab_b.iter_mut() {
                    // dl - d >= short > 0 in the slab: a finite, positive stretch. Stepped from
                    // the vertex, not from the light: l + (y - l) dl / (dl - d) is the same
                    // point, but for a far light it cancels to the light's ulps (a light 1e15
                    // above a 4-unit scene put the shadow 0.125 off the plane and moved it by
                    // 1-3 pixels); from y the error is relative to |p - y| <= |p - l|.
                    let d = n.dot(*y - q);
                    *y += (*y - l) * (d / (dl - d));
                }
                if let Some(mut f) =
                    project_polygon_with(&mut self.clip, &eye_beam, &self.slab_b, &[], 0)
                {
                    // All shadow facets lie on one plane and share one id: one constant
                    // depth, so the partition never sees a depth flip between them.
                    f.inv_depth = DVec3::Z;
                    f.inv_depth_err = DVec3::ZERO;
                    set.boxes.push(bbox(&f.verts));
                    set.facets.push(f);
                }
            }
        }
        Ok(())
    }

    /// How much of the convex `section` (film, pixel units, counter-clockwise) the `k`-th
    /// light of the last [`PointShadows::prepare`] sees; the lit triangles of a partly lit
    /// section are appended to `out`. `budget` caps the shadow facets one partition takes.
    pub fn lit_part(
        &mut self,
        k: usize,
        section: &[DVec2],
        budget: usize,
        out: &mut Vec<[DVec2; 3]>,
    ) -> Result<Lit, NotExact> {
        let set = &self.sets[k];
        if !set.faces {
            return Ok(Lit::Nothing);
        }
        let (lo, hi) = bbox(section);
        self.here.clear();
        for (f, &(flo, fhi)) in set.facets.iter().zip(&set.boxes) {
            if flo.x >= hi.x || flo.y >= hi.y || fhi.x <= lo.x || fhi.y <= lo.y {
                continue;
            }
            // One shadow facet (convex, counter-clockwise) holding the whole section.
            if section.iter().all(|&p| {
                (0..f.verts.len())
                    .all(|i| orient2d(f.verts[i], f.verts[(i + 1) % f.verts.len()], p) >= 0.0)
            }) {
                return Ok(Lit::Nothing);
            }
            self.here.push(f.clone());
        }
        if self.here.is_empty() {
            return Ok(Lit::All);
        }
        if self.here.len() > budget {
            return Err(NotExact::TooManyFacets);
        }
        self.partitions += 1;
        self.partitioner
            .partition_into(section, &self.here, &mut self.part)
            .map_err(NotExact::Partition)?;
        let before = out.len();
        for r in &self.part.regions {
            if r.id.is_none() {
                out.extend_from_slice(&r.triangles);
            }
        }
        Ok(if out.len() == before {
            Lit::Nothing
        } else {
            Lit::Part
        })
    }
}

/// The convex hull of `pts` (counter-clockwise, no collinear points), by the monotone chain.
pub fn convex_hull(pts: &mut Vec<DVec2>, out: &mut Vec<DVec2>) {
    out.clear();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        out.extend_from_slice(pts);
        return;
    }
    // Lower chain left to right, then upper chain right to left.
    let n = pts.len();
    for pass in 0..2 {
        let start = out.len();
        for k in 0..n {
            let p = pts[if pass == 0 { k } else { n - 1 - k }];
            while out.len() >= start + 2
                && orient2d(out[out.len() - 2], out[out.len() - 1], p) <= 0.0
            {
                out.pop();
            }
            out.push(p);
        }
        out.pop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_and_collinear_points() {
        let mut pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(0.5, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.3, 0.4),
            DVec2::new(0.0, 1.0),
            DVec2::new(1.0, 1.0),
        ];
        let mut h = Vec::new();
        convex_hull(&mut pts, &mut h);
        assert_eq!(h.len(), 4, "{h:?}");
        assert!(beams::poly::signed_area(&h) == 1.0, "{h:?}");
    }
}
