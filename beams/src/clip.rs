//! A 3D polygon seen from a beam's (or cone's) apex, as a [`Facet`] for the partition.
//!
//! Steps of [`project_polygon`]:
//! 1. reject bad input, zero-area polygons and polygons seen edge-on (plane through the apex,
//!    [`tol::EDGE_ON_REL`]);
//! 2. clip in world space by the caller's extra half-spaces (e.g. a receiver's tangent plane);
//! 3. change to the apex's homogeneous coordinates `(alpha, beta, gamma)` (see
//!    [`crate::beam`]: `t = gamma`, `(x, y) = (alpha, beta) / gamma`) and clip there by the
//!    near plane `t >= max(near, CLIP_T_MIN)`, the far plane `t <= far`, and the planes
//!    through the apex over an **enlarged** bounding rectangle of the section (three times its
//!    size). Polygons passing behind the apex are cut here, before any division, and the
//!    enlarged rectangle keeps the projected coordinates bounded;
//! 4. project (divide by `gamma`) and clip exactly in 2D to the convex section (the
//!    section's own edges, so neighbouring facets meet on bit-identical lines);
//! 5. drop a result of (numerically) zero area; compute the affine inverse depth from the
//!    polygon's plane and its rounding bound ([`Facet::inv_depth_err`], see
//!    [`inv_depth_rounding`]).
//!
//! Clipping by the enlarged rectangle first and the section second equals clipping by the
//! section alone, since the section lies inside the rectangle.

use glam::{DVec2, DVec3};

use crate::Facet;
use crate::beam::{Beam, Frame, Projector, polygon_extent, section_extent};
use crate::cone::Cone;
use crate::poly::{self, Plane};
use crate::tol;

/// Sides of the polygon circumscribing a cone's ellipse that [`project_polygon_cone`] clips
/// to. Clipping to any superset of the ellipse leaves `facet ∩ ellipse` unchanged; 16 sides
/// keep facets small (2.6 % more area than the ellipse) at little cost.
pub const CONE_CLIP_SIDES: usize = 16;

/// Reusable buffers for [`project_polygon_with`]: with them a projection allocates only the
/// returned facet's vertex list.
#[derive(Clone, Debug, Default)]
pub struct ClipScratch {
    a3: Vec<DVec3>,
    b3: Vec<DVec3>,
    a2: Vec<DVec2>,
    b2: Vec<DVec2>,
}

/// Project a polygon into a beam's frame (module doc). `None` when nothing of positive area
/// remains, for edge-on and degenerate polygons and for non-finite input. The facet's
/// vertices are counter-clockwise.
pub fn project_polygon(beam: &Beam, polygon: &[DVec3], extra: &[Plane], id: u32) -> Option<Facet> {
    project_polygon_with(&mut ClipScratch::default(), beam, polygon, extra, id)
}

/// [`project_polygon`] with caller-owned scratch buffers (for hot loops).
pub fn project_polygon_with(
    scratch: &mut ClipScratch,
    beam: &Beam,
    polygon: &[DVec3],
    extra: &[Plane],
    id: u32,
) -> Option<Facet> {
    project_polygon_to(
        scratch,
        &beam.projector(),
        &beam.frame,
        beam.near,
        beam.far,
        &beam.section,
        polygon,
        extra,
        id,
    )
}

/// Project a polygon into a cone's frame, clipped to the [`CONE_CLIP_SIDES`]-gon that
/// circumscribes the ellipse (so areas within the ellipse are exact). For many polygons of
/// one cone, [`ConeClip`] prepares the cone once.
pub fn project_polygon_cone(
    cone: &Cone,
    polygon: &[DVec3],
    extra: &[Plane],
    id: u32,
) -> Option<Facet> {
    ConeClip::new(cone).project(&mut ClipScratch::default(), polygon, extra, id)
}

/// A cone prepared for projecting many polygons ([`project_polygon_cone`] for each): its
/// projector and its [`CONE_CLIP_SIDES`]-gon, computed once. A round light's shadow cone
/// projects every occluder it gathers; per polygon, the 16-gon's sines and cosines and fresh
/// scratch buffers were about a fifth of a sphere-lit render's time.
#[derive(Clone, Debug)]
pub struct ConeClip<'a> {
    cone: &'a Cone,
    pr: Projector,
    section: Vec<DVec2>,
}

impl<'a> ConeClip<'a> {
    pub fn new(cone: &'a Cone) -> ConeClip<'a> {
        ConeClip {
            cone,
            pr: cone.projector(),
            section: cone.ellipse.polygon(CONE_CLIP_SIDES, true),
        }
    }

    /// The cone's projector.
    pub fn projector(&self) -> &Projector {
        &self.pr
    }

    /// The [`CONE_CLIP_SIDES`]-gon circumscribing the cone's ellipse (counter-clockwise).
    pub fn section(&self) -> &[DVec2] {
        &self.section
    }

    /// [`project_polygon_cone`] with caller-owned scratch buffers.
    pub fn project(
        &self,
        scratch: &mut ClipScratch,
        polygon: &[DVec3],
        extra: &[Plane],
        id: u32,
    ) -> Option<Facet> {
        let c = self.cone;
        project_polygon_to(
            scratch,
            &self.pr,
            &c.frame,
            c.near,
            c.far,
            &self.section,
            polygon,
            extra,
            id,
        )
    }
}

/// [`project_polygon_with`] that appends the facet's vertices (counter-clockwise) to `out`
/// instead of allocating a [`Facet`], and returns its inverse depth and the inverse depth's
/// rounding bound ([`Facet::inv_depth_err`]); `pr` must be
/// `beam.projector()` (computed once per beam by the caller). `None` (and `out` unchanged)
/// when nothing of positive area remains.
pub fn project_polygon_into(
    scratch: &mut ClipScratch,
    beam: &Beam,
    pr: &Projector,
    polygon: &[DVec3],
    extra: &[Plane],
    out: &mut Vec<DVec2>,
) -> Option<(DVec3, DVec3)> {
    let q = project_core(
        scratch,
        pr,
        &beam.frame,
        beam.near,
        beam.far,
        &beam.section,
        polygon,
        extra,
    )?;
    out.extend_from_slice(&scratch.a2);
    Some(q)
}

#[allow(clippy::too_many_arguments)]
fn project_polygon_to(
    scratch: &mut ClipScratch,
    pr: &Projector,
    f: &Frame,
    near: f64,
    far: f64,
    section: &[DVec2],
    polygon: &[DVec3],
    extra: &[Plane],
    id: u32,
) -> Option<Facet> {
    let (inv_depth, inv_depth_err) =
        project_core(scratch, pr, f, near, far, section, polygon, extra)?;
    Some(Facet {
        id,
        verts: scratch.a2.clone(),
        inv_depth,
        inv_depth_err,
    })
}

/// Steps 1-5 of the module doc; the facet's vertices are left in `scratch.a2`, the inverse
/// depth and its rounding bound are returned.
#[allow(clippy::too_many_arguments)]
fn project_core(
    scratch: &mut ClipScratch,
    pr: &Projector,
    f: &Frame,
    near: f64,
    far: f64,
    section: &[DVec2],
    polygon: &[DVec3],
    extra: &[Plane],
) -> Option<(DVec3, DVec3)> {
    let apex = pr.apex;
    if pr.is_degenerate() || section.len() < 3 || !poly::all_finite2(section) {
        return None;
    }
    // Step 1: bad, degenerate and edge-on polygons.
    if polygon.len() < 3 || !poly::all_finite3(polygon) {
        return None;
    }
    let nrm = poly::newell_normal(polygon);
    let ext = polygon_extent(polygon);
    if poly::not_above(nrm.length(), tol::DEGENERATE_AREA_REL * ext * ext) {
        return None;
    }
    let x0 = polygon[0];
    let k = nrm.dot(x0 - apex);
    let reach = polygon
        .iter()
        .map(|&x| (x - apex).length_squared())
        .fold(0.0, f64::max)
        .sqrt();
    if poly::not_above(k.abs(), tol::EDGE_ON_REL * nrm.length() * reach) {
        return None;
    }
    // Step 2: the caller's world-space half-spaces.
    let ClipScratch {
        a3: a,
        b3: b,
        a2,
        b2,
    } = scratch;
    a.clear();
    a.extend_from_slice(polygon);
    for pl in extra {
        if a.iter().all(|&x| pl.eval(x) >= 0.0) {
            continue;
        }
        poly::clip_plane_3d(a, pl, b);
        std::mem::swap(a, b);
        if a.len() < 3 {
            return None;
        }
    }
    // Step 3: homogeneous clip (near, far, enlarged rectangle).
    for v in a.iter_mut() {
        *v = pr.homogeneous(*v);
    }
    let t0 = near.max(tol::CLIP_T_MIN);
    let mut planes: [Plane; 6] = [Plane {
        n: DVec3::ZERO,
        d: 0.0,
    }; 6];
    let mut np = 0;
    planes[np] = Plane {
        n: DVec3::Z,
        d: -t0,
    };
    np += 1;
    if far.is_finite() {
        planes[np] = Plane {
            n: -DVec3::Z,
            d: far,
        };
        np += 1;
    }
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for &q in section {
        lo = lo.min(q);
        hi = hi.max(q);
    }
    let m = (hi - lo).max_element();
    let (lo, hi) = (lo - DVec2::splat(m), hi + DVec2::splat(m));
    for n in [
        DVec3::new(1.0, 0.0, -lo.x),
        DVec3::new(-1.0, 0.0, hi.x),
        DVec3::new(0.0, 1.0, -lo.y),
        DVec3::new(0.0, -1.0, hi.y),
    ] {
        planes[np] = Plane { n, d: 0.0 };
        np += 1;
    }
    for pl in &planes[..np] {
        // a plane with every vertex inside changes nothing (Sutherland-Hodgman would copy)
        if a.iter().all(|&x| pl.eval(x) >= 0.0) {
            continue;
        }
        poly::clip_plane_3d(a, pl, b);
        std::mem::swap(a, b);
        if a.len() < 3 {
            return None;
        }
    }
    // Step 4: project and clip exactly to the section.
    a2.clear();
    a2.extend(a.iter().map(|h| DVec2::new(h.x / h.z, h.y / h.z)));
    if !poly::all_finite2(a2) {
        return None;
    }
    poly::make_ccw(a2);
    poly::clip_convex_in_place(a2, section, b2);
    let verts = &mut *a2;
    // Step 5: zero area out; inverse depth q = N . (w + x u + y v) / k.
    let sext = section_extent(section);
    if poly::not_above(
        poly::signed_area(verts),
        tol::DEGENERATE_AREA_REL * sext * sext,
    ) {
        return None;
    }
    poly::make_ccw(verts);
    let w = f.origin - apex;
    let inv_depth = DVec3::new(nrm.dot(f.u) / k, nrm.dot(f.v) / k, nrm.dot(w) / k);
    if !inv_depth.is_finite() {
        return None;
    }
    let err = inv_depth_rounding(polygon, nrm, x0 - apex, k, [f.u, f.v, w], inv_depth);
    err.is_finite().then_some((inv_depth, err))
}

/// Rounding bound `(ea, eb, ec)` of the inverse depth `q = (N.u, N.v, N.w) / k` that
/// [`project_core`] computed for `polygon` ([`crate::Facet::inv_depth_err`]): `N` is the Newell
/// normal (a fan of cross products of vertex differences), `r = x0 - apex` the rounded
/// difference of its first vertex and the apex, `k = N . r`, `axes = [u, v, w]` the frame's
/// vectors (`w` = frame origin - apex, the same rounded vector for every facet of a beam: a
/// common change of the ray, which changes no depth order). First-order bounds, with
/// `gamma(n) = n u / (1 - n u)` (`u` = 2^-53, Higham's notation); second-order terms are
/// some 2^-53 of these and below the rounding of this sum itself:
/// - the coordinates carry [`tol::PLANE_VERTEX_ROUNDING_REL`] `M` each (`M` the largest
///   |coordinate|): the plane moves by `eps |N|_1` along `N` (`k` changes by that), and `N`
///   by `sqrt 3 eps sum_j |p_(j+1) - p_(j-1)|` (its derivative in the vertices);
/// - the fan rounds `N` by `gamma(n + 1) sum_i |e_i| |e_(i+1)|` per component (`e_i` the
///   rounded vertex differences: each is within `u` of its own value, not of `M`);
/// - an error `dN` of the normal turns the plane about `x0`: `q` changes by
///   `dN . (d - q r) / k` along the ray `d = w + x u + y v`, i.e. by `dN . (w - C r) / k`,
///   `dN . (u - A r) / k`, `dN . (v - B r) / k` per coefficient, small when the polygon is
///   far (then `d - q r`, `q` times the in-plane offset of the hit from `x0`, is small);
/// - `r` and `k` round by `gamma(4) sum_i |N_i r_i|`, which changes every coefficient by the
///   same relative amount; the numerators by `gamma(3) sum_i |N_i a_i|` each, the quotients
///   by `u` of themselves.
fn inv_depth_rounding(
    polygon: &[DVec3],
    nrm: DVec3,
    r: DVec3,
    k: f64,
    axes: [DVec3; 3],
    q: DVec3,
) -> DVec3 {
    let u = 0.5 * f64::EPSILON;
    let gamma = |n: usize| n as f64 * u / (1.0 - n as f64 * u);
    let n = polygon.len();
    let o = polygon[0];
    let (mut m, mut chords, mut fan) = (0.0f64, 0.0, 0.0);
    for (j, &p) in polygon.iter().enumerate() {
        m = m.max(p.abs().max_element());
        chords += (polygon[(j + 1) % n] - polygon[(j + n - 1) % n]).length();
        if (1..n - 1).contains(&j) {
            fan += (p - o).length() * (polygon[j + 1] - o).length();
        }
    }
    let eps = tol::PLANE_VERTEX_ROUNDING_REL * m;
    let sqrt3 = 3f64.sqrt();
    let dn = sqrt3 * (eps * chords + gamma(n + 1) * fan);
    let ak = k.abs();
    let rel = (gamma(4) * nrm.abs().dot(r.abs()) + eps * nrm.abs().element_sum()) / ak + u;
    let na = nrm.abs();
    let coef = |a: DVec3, qa: f64| {
        gamma(3) * na.dot(a.abs()) / ak + qa.abs() * rel + dn * (a - qa * r).length() / ak
    };
    DVec3::new(coef(axes[0], q.x), coef(axes[1], q.y), coef(axes[2], q.z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::Frame;

    fn camera_beam() -> Beam {
        // Apex at origin looking down +z; the frame plane z = 1, section [-1, 1]^2.
        let frame = Frame {
            origin: DVec3::new(0.0, 0.0, 1.0),
            u: DVec3::X,
            v: DVec3::Y,
        };
        let sec = vec![
            DVec2::new(-1.0, -1.0),
            DVec2::new(1.0, -1.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(-1.0, 1.0),
        ];
        Beam::new(DVec3::ZERO, frame, sec, 0.0, f64::INFINITY).unwrap()
    }

    #[test]
    fn fronto_parallel_square() {
        let b = camera_beam();
        // Square at z = 2 covering x, y in [0, 1]: projects to [0, 0.5]^2, q = 1/2.
        let sq = [
            DVec3::new(0.0, 0.0, 2.0),
            DVec3::new(1.0, 0.0, 2.0),
            DVec3::new(1.0, 1.0, 2.0),
            DVec3::new(0.0, 1.0, 2.0),
        ];
        let f = project_polygon(&b, &sq, &[], 7).unwrap();
        assert_eq!(f.id, 7);
        assert!((poly::signed_area(&f.verts) - 0.25).abs() < 1e-15);
        assert!((f.inv_depth - DVec3::new(0.0, 0.0, 0.5)).length() < 1e-15);
    }

    #[test]
    fn ground_plane_passing_behind_the_apex() {
        // The plane y = -1 for z in [-10, 10], x in [-10, 10]. The ray (x, y, 1) meets it at
        // t = -1/y (y < 0) with z = t <= 10, i.e. y <= -0.1, and |x t| <= 10, i.e.
        // |x| <= 10 |y| (true in the whole section). Half of the polygon is behind the apex.
        let b = camera_beam();
        let g = [
            DVec3::new(-10.0, -1.0, -10.0),
            DVec3::new(10.0, -1.0, -10.0),
            DVec3::new(10.0, -1.0, 10.0),
            DVec3::new(-10.0, -1.0, 10.0),
        ];
        let f = project_polygon(&b, &g, &[], 0).unwrap();
        // Region: y in [-1, -0.1], x in [-1, 1]: area 2 * 0.9; q = 1/t = -y.
        assert!((f.inv_depth - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-15);
        let a = poly::signed_area(&f.verts);
        assert!((a - 1.8).abs() < 1e-12, "{a}");
        // Entirely behind: nothing.
        let behind: Vec<DVec3> = g.iter().map(|&p| p - DVec3::Z * 20.0).collect();
        assert!(project_polygon(&b, &behind, &[], 0).is_none());
    }

    /// `inv_depth_err` (with the partition's `depth_tie`) is a sound and tight tie: two
    /// triangles drawn in one tilted plane (vertices rounded, the plane up to 1e10 from the
    /// origin, the apex 3 .. 1e13 away) tie at every point of the section (their difference
    /// is at most 0.11 of the tie, measured), the same triangle moved along the normal by 1e-11
    /// of the coordinates' size and the distance does not; with the apex far (1e9, 1e13) the
    /// tie is below 1e-14 of the inverse depth (measured 3.6e-15; a fixed 1e-9 of it was the
    /// tie before, and tied these).
    #[test]
    fn inv_depth_err_ties_coplanar_polygons_and_orders_parallel_ones() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let sec = vec![
            DVec2::new(-1.0, -1.0),
            DVec2::new(1.0, -1.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(-1.0, 1.0),
        ];
        let (mut tied, mut ordered) = (0, 0);
        let mut rel = 0.0f64;
        for (off, dist) in [(0.0, 3.0), (1e6, 3.0), (1e10, 3.0), (0.0, 1e9), (1e3, 1e13)] {
            for _ in 0..100 {
                let o = DVec3::new(off, -0.5 * off, 0.25 * off) + DVec3::new(rnd(), rnd(), rnd());
                let n = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
                let e1 = n.any_orthonormal_vector();
                let e2 = n.cross(e1);
                let apex = o + (n * 0.8 + e1 * (rnd() - 0.5) * 0.6) * dist;
                let fwd = (o - apex).normalize();
                let fu = fwd.any_orthonormal_vector();
                let frame = Frame {
                    origin: apex + fwd * dist,
                    u: fu * 0.5,
                    v: fwd.cross(fu) * 0.5,
                };
                let b = Beam::new(apex, frame, sec.clone(), 0.0, f64::INFINITY).unwrap();
                let mut tri = || {
                    [0.0, 2.1, 4.2].map(|a: f64| {
                        let r = 1.0 + rnd();
                        o + e1 * (r * (a + rnd()).cos()) + e2 * (r * (a + rnd()).sin())
                    })
                };
                let (t1, t2) = (tri(), tri());
                let delta = 1e-11 * (dist + o.abs().max_element());
                let t3 = t2.map(|x| x + n * delta);
                let (Some(f1), Some(f2), Some(f3)) = (
                    project_polygon(&b, &t1, &[], 1),
                    project_polygon(&b, &t2, &[], 2),
                    project_polygon(&b, &t3, &[], 3),
                ) else {
                    continue;
                };
                let q = |f: &Facet, p: DVec2| f.inv_depth.dot(p.extend(1.0));
                for i in 0..=4 {
                    for j in 0..=4 {
                        let p = DVec2::new(f64::from(i) * 0.5 - 1.0, f64::from(j) * 0.5 - 1.0);
                        let tie = crate::partition::depth_tie(&f1, &f2, p);
                        let d = (q(&f1, p) - q(&f2, p)).abs();
                        assert!(d <= tie, "off {off:e}, dist {dist:e}: {d:e} > tie {tie:e}");
                        let tie3 = crate::partition::depth_tie(&f2, &f3, p);
                        let d3 = (q(&f2, p) - q(&f3, p)).abs();
                        assert!(
                            d3 > tie3,
                            "off {off:e}, dist {dist:e}: {d3:e} <= tie {tie3:e}"
                        );
                        if dist >= 1e9 {
                            rel = rel.max(tie3 / q(&f2, p).abs());
                        }
                    }
                }
                tied += 1;
                ordered += 1;
            }
        }
        assert!(tied >= 250 && ordered >= 250, "{tied} {ordered}");
        assert!(rel < 1e-14, "relative tie {rel:e} with a far apex");
    }

    #[test]
    fn edge_on_and_degenerate() {
        let b = camera_beam();
        let edge_on = [
            DVec3::new(0.0, -1.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
            DVec3::new(0.0, 1.0, 3.0),
        ];
        assert!(project_polygon(&b, &edge_on, &[], 0).is_none());
        let line = [DVec3::Z, DVec3::Z * 2.0, DVec3::Z * 3.0];
        assert!(project_polygon(&b, &line, &[], 0).is_none());
        let nan = [DVec3::Z, DVec3::NAN, DVec3::X];
        assert!(project_polygon(&b, &nan, &[], 0).is_none());
        assert!(project_polygon(&b, &[], &[], 0).is_none());
    }

    #[test]
    fn sub_beams_sharing_an_edge_cover_exactly_once() {
        // A pixel-like beam split along an irrational-ish diagonal; a tilted polygon covering
        // it gives facets whose areas sum to the section's area (no crack, no overlap).
        let frame = Frame {
            origin: DVec3::new(-0.3, 0.2, 1.0),
            u: DVec3::new(0.0013, 0.0001, 0.0),
            v: DVec3::new(0.0, -0.0013, 0.0002),
        };
        let sec = vec![
            DVec2::new(200.0, 300.0),
            DVec2::new(201.0, 300.0),
            DVec2::new(201.0, 301.0),
            DVec2::new(200.0, 301.0),
        ];
        let b = Beam::new(DVec3::new(0.1, -0.2, 0.05), frame, sec, 0.0, f64::INFINITY).unwrap();
        let (p, q) = (DVec2::new(200.0, 300.3), DVec2::new(201.0, 300.71));
        let pieces = vec![
            vec![DVec2::new(200.0, 300.0), DVec2::new(201.0, 300.0), q, p],
            vec![p, q, DVec2::new(201.0, 301.0), DVec2::new(200.0, 301.0)],
        ];
        let subs = b.split(&pieces);
        assert_eq!(subs.len(), 2);
        let (o, d) = b.ray(DVec2::new(200.5, 300.5));
        let c = o + 7.0 * d;
        let big = [
            c + DVec3::new(-1.0, -1.0, 0.3),
            c + DVec3::new(1.0, -1.0, -0.2),
            c + DVec3::new(1.0, 1.0, 0.1),
            c + DVec3::new(-1.0, 1.0, 0.6),
        ];
        let whole = project_polygon(&b, &big, &[], 0).unwrap();
        let parts: f64 = subs
            .iter()
            .map(|s| poly::signed_area(&project_polygon(s, &big, &[], 0).unwrap().verts))
            .sum();
        assert!((poly::signed_area(&whole.verts) - 1.0).abs() < 1e-13);
        assert!((parts - 1.0).abs() < 1e-13, "{parts}");
        // Same inverse depth in both sub-beams (same plane, same frame).
        let f0 = project_polygon(&subs[0], &big, &[], 0).unwrap();
        let f1 = project_polygon(&subs[1], &big, &[], 0).unwrap();
        assert_eq!(f0.inv_depth, f1.inv_depth);
    }

    #[test]
    fn extra_planes_cut() {
        let b = camera_beam();
        let sq = [
            DVec3::new(-5.0, -5.0, 2.0),
            DVec3::new(5.0, -5.0, 2.0),
            DVec3::new(5.0, 5.0, 2.0),
            DVec3::new(-5.0, 5.0, 2.0),
        ];
        // Keep x >= 0 in world space: the right half of the section.
        let f = project_polygon(&b, &sq, &[Plane::through(DVec3::ZERO, DVec3::X)], 0).unwrap();
        assert!((poly::signed_area(&f.verts) - 2.0).abs() < 1e-14);
        // Keep x >= 100: nothing.
        let far = Plane::through(DVec3::new(100.0, 0.0, 0.0), DVec3::X);
        assert!(project_polygon(&b, &sq, &[far], 0).is_none());
    }
}
