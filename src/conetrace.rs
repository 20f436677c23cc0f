//! The cone renderer (`--method cone`): exact disk-filtered pixels.
//!
//! A pixel's value is the average of radiance over the disk (an ellipse with the anisotropy
//! option) of `radius` pixels about its centre on the film: the cone from the eye through that
//! disk. Steps, per 16 x 16 tile (rayon over tiles, one generator per pixel, so the image does
//! not depend on the thread count):
//! 1. the tile beam over the tile's rectangle of pixel centres dilated by the circumscribed
//!    radius of the pixel's 16-gon walks the KD-tree with beam-box culling and collects the
//!    triangles it may meet; each is projected into the film frame, clipped to that rectangle;
//! 2. per pixel, the cone's section is the [`CONE_CLIP_SIDES`]-gon circumscribing the ellipse;
//!    the tile facets whose bounding box meets the 16-gon's are its candidates (the cone's
//!    culling of the tile's facets by bounding box);
//! 3. the exact partition of the 16-gon gives the visible regions; each region triangle is
//!    measured exactly inside the ellipse ([`polygon_ellipse_area`]); a region's weight is that
//!    area over the ellipse's area (the normalised disk filter);
//! 4. shading as in the beam renderer: flat shading is exact (one point per region); full
//!    shading of a pixel inside one polygon takes `spp` points of a polar grid with exact
//!    cell weights ([`DiskGrid`]); otherwise it
//!    subdivides each region triangle (midpoint rule, about `spp` points per unit of pixel
//!    area) and weights every sub-triangle by its exact area inside the ellipse;
//! 5. fallback: a pixel with more than [`ConeParams::max_pixel_facets`] candidates or a failed
//!    partition is rendered with point rays under the same disk filter
//!    ([`render_pixel_filtered_with_shadow`]; with `aspect != 1` the fallback uses the disk of
//!    the larger semi-axis, since point rays have no elliptic filter).
//!
//! The `shadow` layer (the definition in [`crate::raytrace`], here with the disk filter): per
//! pixel, the unoccluded fraction of the area lights' area (`Scratch::lit_area /
//! Scratch::light_area`, reset before each shaded point) at every quadrature point, weighted
//! by the same exact areas inside the ellipse as the radiance and divided by the same ellipse
//! area. Background, points on an area light, flat shading and scenes without area lights
//! count 0; round lights do not enter it; fallback pixels take the point rays' value under the
//! same disk ([`render_pixel_filtered_with_shadow`]). Exact per point with `--shadows exact`,
//! the light samples' estimate otherwise.
//!
//! Round lights are shaded with exact shadow cones ([`crate::roundlight`]) because the render
//! context sets `round_shadows_exact` for every method but `ray`.

use crate::beamtrace::hit_polygon;
use crate::gather::Gather;
use crate::raytrace::{
    Rendered, TileLayers, assemble_layers, in_pool, pixel_depth, render_pixel_filtered_with_shadow,
    render_tiles, sanitise,
};
use crate::sampling::{Purpose, Rng};
use crate::shading::{
    DEFAULT_FILTER_RADIUS, Filter, RayCounts, RenderContext, Scratch, Shaded, Shading,
    finish_shade, record_shade, shade_hit,
};
use beams::Facet;
use beams::area::polygon_ellipse_area;
use beams::beam::Beam;
use beams::clip::{CONE_CLIP_SIDES, project_polygon};
use beams::cone::Ellipse;
use beams::cull::BeamCuller;
use beams::partition::Partitioner;
use glam::{DVec2, DVec3};

/// Side of the square tiles, in pixels.
pub const TILE: u32 = 16;

/// Most facets a pixel cone may meet before it falls back on point rays (a work budget, as
/// in the beam renderer).
pub const MAX_PIXEL_FACETS: usize = 48;

/// Most midpoint subdivision levels of a region triangle (4^6 points): a cap on work.
const MAX_SUBDIVISION: f64 = 6.0;

/// Knobs of the cone renderer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeParams {
    /// Radius of the disk filter in pixels (the ellipse's semi-axis along `angle`).
    pub radius: f64,
    /// Ratio of the second semi-axis to the first (1: a disk). Cheap anisotropy: an elliptic
    /// footprint `radius x radius * aspect` rotated by `angle`.
    pub aspect: f64,
    /// Rotation of the ellipse, radians counter-clockwise from the film's x axis (pixel
    /// columns; note the film's y points down).
    pub angle: f64,
    /// Side of the tiles in pixels (>= 1).
    pub tile: u32,
    /// Facets a pixel cone may meet before it falls back on point rays.
    pub max_pixel_facets: usize,
}

impl Default for ConeParams {
    fn default() -> ConeParams {
        ConeParams {
            radius: DEFAULT_FILTER_RADIUS,
            aspect: 1.0,
            angle: 0.0,
            tile: TILE,
            max_pixel_facets: MAX_PIXEL_FACETS,
        }
    }
}

impl ConeParams {
    /// Params with the radius of `filter` (a box filter gives the default radius).
    pub fn for_filter(filter: Filter) -> ConeParams {
        match filter {
            Filter::Disk { radius } => ConeParams {
                radius,
                ..ConeParams::default()
            },
            Filter::Box => ConeParams::default(),
        }
    }

    /// True when radius, aspect and angle are finite and positive (angle any finite).
    pub fn is_valid(&self) -> bool {
        self.radius > 0.0
            && self.radius.is_finite()
            && self.aspect > 0.0
            && self.aspect.is_finite()
            && self.angle.is_finite()
    }

    /// The footprint of pixel (i, j).
    pub fn ellipse(&self, i: u32, j: u32) -> Ellipse {
        Ellipse {
            center: DVec2::new(f64::from(i) + 0.5, f64::from(j) + 0.5),
            semi_axes: DVec2::new(self.radius, self.radius * self.aspect),
            angle: self.angle,
        }
    }
}

counters! {
    /// What the cone renderer did.
    pub struct ConeStats {
        pub tile_beams: u64,
        /// Pixel cones partitioned exactly.
        pub partitions: u64,
        /// Pixel cones that met no facet (background).
        pub empty: u64,
        pub regions: u64,
        /// Pixels rendered with point rays instead.
        pub fallbacks: u64,
        pub quad_points: u64,
        /// Shadow cones of round lights computed, and shaded points that fell back on sampling.
        pub shadow_cones: u64,
        pub shadow_fallbacks: u64,
    }
}

/// A cone render: the image (with its `shadow` layer), per pixel the fallback flag (0/1) and
/// the region count.
#[derive(Clone, Debug, PartialEq)]
pub struct ConeRendered {
    pub image: Rendered,
    pub fallback: Vec<f32>,
    pub regions: Vec<f32>,
    pub stats: ConeStats,
    /// The filter used, for the EXR header.
    pub filter: String,
}

struct Work<'a> {
    /// The whole-disk quadrature of `--spp` points (unit disk), laid out once per render.
    disk: &'a DiskGrid,
    gather: Gather,
    partitioner: Partitioner,
    scratch: Scratch,
    local: Vec<Facet>,
    /// Quadrature points of one region (film point, weight) and their shading, whose shadow
    /// rays are traced together.
    quad: Vec<(DVec2, f64)>,
    shaded: Vec<Shaded>,
}

/// Renders with cones and the disk filter of `ctx.opts.filter` (default radius for a box).
pub fn render(ctx: &RenderContext, progress: &(dyn Fn(u64) + Sync)) -> ConeRendered {
    render_with(ctx, &ConeParams::for_filter(ctx.opts.filter), progress)
}

/// [`render`] with explicit [`ConeParams`]; invalid params fall back on the defaults.
pub fn render_with(
    ctx: &RenderContext,
    params: &ConeParams,
    progress: &(dyn Fn(u64) + Sync),
) -> ConeRendered {
    let params = if params.is_valid() {
        *params
    } else {
        ConeParams::default()
    };
    let (w, h) = (ctx.frame.width, ctx.frame.height);
    let ntris = ctx.kd.triangle_count();
    let disk = DiskGrid::new(ctx.opts.spp);
    let tiles = render_tiles(
        w,
        h,
        params.tile,
        || Work {
            disk: &disk,
            gather: Gather::new(ntris),
            partitioner: Partitioner::new(),
            scratch: Scratch::default(),
            local: Vec::new(),
            quad: Vec::new(),
            shaded: Vec::new(),
        },
        |work, t| render_tile(ctx, &params, work, t.x0, t.y0, t.x1, t.y1),
        progress,
    );
    let filter = if params.aspect == 1.0 {
        format!("disk r={}", params.radius)
    } else {
        format!(
            "ellipse a={} b={} angle={}",
            params.radius,
            params.radius * params.aspect,
            params.angle
        )
    };
    let (image, fallback, regions, stats) = assemble_layers(w, h, tiles, ConeStats::add);
    ConeRendered {
        image,
        fallback,
        regions,
        stats,
        filter,
    }
}

/// [`render`] on a rayon pool of `threads` workers (0: the global pool). This is the entry
/// point for the sweep: the image and the stats.
pub fn render_with_threads(
    ctx: &RenderContext,
    threads: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<ConeRendered, String> {
    in_pool(threads, || render(ctx, progress))
}

/// Bounding box of a point list.
fn bbox(pts: &[DVec2]) -> (DVec2, DVec2) {
    pts.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

fn render_tile(
    ctx: &RenderContext,
    params: &ConeParams,
    work: &mut Work,
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
) -> TileLayers<ConeStats> {
    let n = ((x1 - x0) * (y1 - y0)) as usize;
    let mut rgb = Vec::with_capacity(n);
    let mut depth = Vec::with_capacity(n);
    let mut shadow = Vec::with_capacity(n);
    let mut fallback = Vec::with_capacity(n);
    let mut regions = Vec::with_capacity(n);
    // Exact shadows' cell lists start empty in every tile (the gather count then does not
    // depend on the thread count).
    work.scratch.shadow.forget_cells();
    let mut counts = RayCounts::default();
    let mut stats = ConeStats::default();
    let (sc0, sf0) = (work.scratch.round.cones, work.scratch.round.fallbacks);
    // Step 1: the tile beam over the union of the pixels' 16-gons (their bounding boxes).
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for (i, j) in [(x0, y0), (x1 - 1, y1 - 1)] {
        let (a, b) = bbox(&params.ellipse(i, j).polygon(CONE_CLIP_SIDES, true));
        lo = lo.min(a);
        hi = hi.max(b);
    }
    // A little margin so that the 16-gons lie strictly inside the tile section.
    let pad = (hi - lo).max_element() * beams::tol::CONE_TILE_PAD_REL;
    let (lo, hi) = (lo - DVec2::splat(pad), hi + DVec2::splat(pad));
    let section = vec![lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
    let eye = ctx.frame.eye;
    let film = crate::beamtrace::film_frame(ctx);
    let mut facets: Vec<Facet> = Vec::new();
    let tile_ok = match Beam::new(eye, film, section, 0.0, f64::INFINITY) {
        Some(beam) => {
            stats.tile_beams += 1;
            let culler = BeamCuller::new(&beam);
            work.gather.collect(&ctx.kd, |b| culler.is_outside(b));
            for &t in &work.gather.tris {
                let id = ctx.scene.tri_polygon[t as usize];
                if let Some(f) = project_polygon(&beam, &ctx.kd.triangle(t), &[], id) {
                    facets.push(f);
                }
            }
            true
        }
        None => false,
    };
    let boxes: Vec<(DVec2, DVec2)> = facets.iter().map(|f| bbox(&f.verts)).collect();
    let disk = Filter::Disk {
        radius: params.radius * params.aspect.max(1.0),
    };
    for j in y0..y1 {
        for i in x0..x1 {
            let ell = params.ellipse(i, j);
            let sec = ell.polygon(CONE_CLIP_SIDES, true);
            let (slo, shi) = bbox(&sec);
            // Step 2: candidates by bounding box.
            work.local.clear();
            for (f, (flo, fhi)) in facets.iter().zip(&boxes) {
                if flo.x < shi.x && fhi.x > slo.x && flo.y < shi.y && fhi.y > slo.y {
                    work.local.push(f.clone());
                }
            }
            let mut value = None;
            let mut nreg = 1.0;
            if !tile_ok || work.local.len() > params.max_pixel_facets {
                // fall back below
            } else if work.local.is_empty() {
                stats.empty += 1;
                value = Some((DVec3::ZERO, 0.0));
            } else {
                // Step 3: exact partition of the 16-gon; weights inside the ellipse.
                stats.partitions += 1;
                let local = std::mem::take(&mut work.local);
                if let Ok(part) = work.partitioner.partition(&sec, &local) {
                    let inv_area = 1.0 / ell.area();
                    let (mut l, mut f) = (DVec3::ZERO, 0.0);
                    // One region: its polygon covers the whole section, so the disk.
                    let whole = part.regions.len() == 1;
                    for r in &part.regions {
                        stats.regions += 1;
                        if let Some(id) = r.id {
                            let (rl, rf) = shade_region(
                                ctx,
                                work,
                                &mut stats,
                                &mut counts,
                                id,
                                i,
                                j,
                                r,
                                whole,
                                &ell,
                            );
                            l += rl * inv_area;
                            f += rf * inv_area;
                        }
                    }
                    nreg = part.regions.len() as f32;
                    value = Some((l, f));
                }
                work.local = local;
            }
            let (l, f) = match value {
                Some(lf) => lf,
                None => {
                    // Step 5: point rays with the same disk filter.
                    stats.fallbacks += 1;
                    fallback.push(1.0);
                    render_pixel_filtered_with_shadow(
                        ctx,
                        i,
                        j,
                        disk,
                        &mut work.scratch,
                        &mut counts,
                    )
                }
            };
            if value.is_some() {
                fallback.push(0.0);
            }
            let l = sanitise(l);
            rgb.push([l.x as f32, l.y as f32, l.z as f32]);
            shadow.push(unit_fraction(f) as f32);
            regions.push(nreg);
            depth.push(pixel_depth(ctx, i, j, &mut counts) as f32);
        }
    }
    stats.shadow_cones = work.scratch.round.cones - sc0;
    stats.shadow_fallbacks = work.scratch.round.fallbacks - sf0;
    TileLayers {
        rgb,
        depth,
        shadow,
        fallback,
        regions,
        counts,
        stats,
    }
}

/// A fraction clamped to [0, 1], NaN as 0.
fn unit_fraction(f: f64) -> f64 {
    if f.is_nan() { 0.0 } else { f.clamp(0.0, 1.0) }
}

/// The integrals over (region ∩ ellipse) of the radiance of polygon `poly` and of its points'
/// unoccluded fraction of the area lights (film area units; the same weights). `whole`: the
/// region is the pixel's only one, so it covers the whole ellipse.
#[allow(clippy::too_many_arguments)]
fn shade_region(
    ctx: &RenderContext,
    work: &mut Work,
    stats: &mut ConeStats,
    counts: &mut RayCounts,
    poly: u32,
    i: u32,
    j: u32,
    region: &beams::Region,
    whole: bool,
    ell: &Ellipse,
) -> (DVec3, f64) {
    let flat = ctx.opts.shading == Shading::Flat;
    let mut rng = Rng::for_pixel(ctx.opts.seed, i, j, Purpose::Other);
    let (mut sum, mut fsum) = (DVec3::ZERO, 0.0);
    if flat {
        // Constant over the polygon: weight = exact area inside the ellipse, one point.
        let w: f64 = region
            .triangles
            .iter()
            .map(|t| polygon_ellipse_area(t, ell))
            .sum();
        if w > 0.0
            && let Some(t) = region
                .triangles
                .iter()
                .find(|t| polygon_ellipse_area(*t, ell) > 0.0)
        {
            let c = (t[0] + t[1] + t[2]) / 3.0;
            stats.quad_points += 1;
            work.scratch.reset_lit();
            sum = w * shade_film_point(ctx, poly, c, &mut rng, &mut work.scratch, counts);
            fsum = w * work.scratch.lit_fraction();
        }
        return (sum, fsum);
    }
    let density = f64::from(ctx.opts.spp.max(1));
    let mut quad = std::mem::take(&mut work.quad);
    quad.clear();
    // A covered pixel: the disk's polar grid; else the region's triangles, subdivided.
    let tris: &[[DVec2; 3]] = if whole {
        work.disk.place(ell, &mut quad);
        &[]
    } else {
        &region.triangles
    };
    for t in tris {
        let ta = 0.5 * (t[1] - t[0]).perp_dot(t[2] - t[0]).abs();
        if ta.is_nan() || ta <= 0.0 || polygon_ellipse_area(t, ell) <= 0.0 {
            continue;
        }
        // 4^m congruent sub-triangles; each weighted by its exact area inside the ellipse,
        // shaded at its centroid.
        let want = (density * ta / ell.area()).ceil().max(1.0);
        let m = (want.log2() / 2.0).ceil().clamp(0.0, MAX_SUBDIVISION) as u32;
        let k = 1u32 << m;
        let (e1, e2) = ((t[1] - t[0]) / f64::from(k), (t[2] - t[0]) / f64::from(k));
        for a in 0..k {
            for b in 0..k - a {
                let (fa, fb) = (f64::from(a), f64::from(b));
                let p0 = t[0] + e1 * fa + e2 * fb;
                let up = [p0, p0 + e1, p0 + e2];
                let mut one = |tri: [DVec2; 3]| {
                    let w = polygon_ellipse_area(&tri, ell);
                    if w > 0.0 {
                        quad.push(((tri[0] + tri[1] + tri[2]) / 3.0, w));
                    }
                };
                one(up);
                if a + b + 1 < k {
                    one([p0 + e1, p0 + e1 + e2, p0 + e2]);
                }
            }
        }
    }
    // Shade the points in order up to their shadow rays, trace those together, then sum in
    // order: the same bits as shading point by point.
    let mut shaded = std::mem::take(&mut work.shaded);
    let mut d = std::mem::take(&mut work.scratch.deferred);
    shaded.clear();
    d.clear();
    for &(c, _) in &quad {
        stats.quad_points += 1;
        let ray = ctx.frame.primary_ray(c.x, c.y);
        shaded.push(match hit_polygon(ctx, poly, &ray) {
            Some((x, n, t)) => record_shade(
                ctx,
                x,
                n,
                t,
                -ray.dir,
                &mut rng,
                &mut work.scratch,
                &mut d,
                counts,
            ),
            None => Shaded::Done(DVec3::ZERO),
        });
    }
    d.trace(&ctx.kd);
    for (&(_, w), &sh) in quad.iter().zip(&shaded) {
        work.scratch.reset_lit();
        sum += w * finish_shade(sh, &d, &mut work.scratch);
        fsum += w * work.scratch.lit_fraction();
    }
    work.scratch.deferred = d;
    work.quad = quad;
    work.shaded = shaded;
    (sum, fsum)
}

/// The quadrature of a whole ellipse with `spp` points and exact cell weights: a polar grid
/// of `M = round(sqrt(spp))` rings of equal width on the unit disk (ring `m`, from 1, the
/// annulus `(m - 1) / M .. m / M`), ring `m` holding about `(2m - 1) spp / M^2` points (so
/// the cells have about equal areas; at least one per ring), each point at the middle angle
/// of its annular sector and at the radius of the ring's mean `r^2`, weighted by the sector's
/// exact area (the ellipse's area times its share); a ring holding one point is the centre
/// disk, its point the centre. Exact for linear radiance (every ring's points are centred,
/// the centre is the centre), and for quadratic radiance wherever each ring holds at least 3
/// points (square counts, and most others; a ring of 2 centres linear radiance only). Rings
/// are turned against each other by the golden ratio, so the points do not line up
/// radially. (A square grid under the concentric map, tried first, put prime counts on one
/// diameter and 2 x 2 points all at half the radius.)
struct DiskGrid {
    /// Per point: its place in the unit disk, and its weight as `area * num / den`.
    points: Vec<(DVec2, f64, f64)>,
}

impl DiskGrid {
    /// The layout for `spp` points (computed once per render: the ring counts, sines and
    /// cosines are the same for every pixel).
    fn new(spp: u32) -> DiskGrid {
        let n = spp.max(1) as usize;
        let rings = ((n as f64).sqrt().round() as usize).max(1);
        let m2 = (rings * rings) as f64;
        let ideal = |m: usize| (2 * m - 1) as f64 * n as f64 / m2;
        let mut count: Vec<usize> = (1..=rings)
            .map(|m| (ideal(m).round() as usize).max(1))
            .collect();
        // Move the total to n: take from the ring most over its share (keeping one), give to
        // the ring most under it; ties to the outer ring. (Rounding up rings of 2 to 3
        // points, for exact quadratic radiance, made cells unequal and the images worse: 7
        // points, a point-lit box, RMSE 7.9e-4 -> 1.7e-3.)
        loop {
            let total: usize = count.iter().sum();
            if total == n {
                break;
            }
            let excess = |k: usize| count[k] as f64 - ideal(k + 1);
            let pick = if total > n {
                (0..rings)
                    .filter(|&k| count[k] > 1)
                    .max_by(|&a, &b| excess(a).total_cmp(&excess(b)).then(a.cmp(&b)))
            } else {
                (0..rings).min_by(|&a, &b| excess(a).total_cmp(&excess(b)).then(b.cmp(&a)))
            };
            match pick {
                Some(k) if total > n => count[k] -= 1,
                Some(k) => count[k] += 1,
                None => break,
            }
        }
        let golden = 0.5 * (5f64.sqrt() - 1.0);
        let mut points = Vec::with_capacity(n);
        for (k, &c) in count.iter().enumerate() {
            let m = (k + 1) as f64;
            let (num, den) = (2.0 * m - 1.0, m2 * c as f64);
            if c == 1 && k == 0 {
                points.push((DVec2::ZERO, num, den));
                continue;
            }
            let r = (((m - 1.0) * (m - 1.0) + m * m) / (2.0 * m2)).sqrt();
            let turn = (m * golden).fract();
            for j in 0..c {
                let a = std::f64::consts::TAU * (j as f64 + 0.5 + turn) / c as f64;
                points.push((DVec2::new(a.cos(), a.sin()) * r, num, den));
            }
        }
        DiskGrid { points }
    }

    /// Appends the points on ellipse `ell` (film point, weight).
    fn place(&self, ell: &Ellipse, out: &mut Vec<(DVec2, f64)>) {
        let to_film = ell.from_unit_disk();
        let area = ell.area();
        out.extend(
            self.points
                .iter()
                .map(|&(u, num, den)| (to_film.transform_point2(u), area * num / den)),
        );
    }
}

/// Radiance of polygon `poly` seen through film point `p` (the region says the ray sees
/// this polygon; the triangle whose plane the ray meets inside, or nearest to inside, is
/// shaded: [`hit_polygon`]).
fn shade_film_point(
    ctx: &RenderContext,
    poly: u32,
    p: DVec2,
    rng: &mut Rng,
    scratch: &mut Scratch,
    counts: &mut RayCounts,
) -> DVec3 {
    let ray = ctx.frame.primary_ray(p.x, p.y);
    match hit_polygon(ctx, poly, &ray) {
        Some((x, n, t)) => shade_hit(ctx, x, n, t, -ray.dir, rng, scratch, counts),
        None => DVec3::ZERO,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raytrace::concentric_disk;

    #[test]
    fn params_and_filter_names() {
        let p = ConeParams::default();
        assert!(p.is_valid());
        let e = p.ellipse(3, 4);
        assert_eq!(e.center, DVec2::new(3.5, 4.5));
        assert_eq!(e.semi_axes, DVec2::splat(DEFAULT_FILTER_RADIUS));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(!ConeParams { radius: bad, ..p }.is_valid());
            assert!(!ConeParams { aspect: bad, ..p }.is_valid());
        }
        assert_eq!(
            ConeParams::for_filter(Filter::Disk { radius: 2.0 }).radius,
            2.0
        );
        assert_eq!(ConeParams::for_filter(Filter::Box), p);
    }

    /// The whole-disk quadrature: `spp` points inside the ellipse, weights summing to its
    /// area, exact for linear radiance (the first moments), and second moments off only by
    /// the centre point's share of the innermost ring (relative `1 / M^4`, `M` rings), for
    /// every count from 1 to 300 and tilted, elongated ellipses. Independent closed forms:
    /// the first moment of an ellipse is area x centre, its central second moment
    /// `area / 4 R diag(a^2, b^2) R^T`.
    #[test]
    fn the_disk_grid_is_a_quadrature_of_the_ellipse() {
        let ells = [
            Ellipse::circle(DVec2::new(3.5, 4.5), 0.5),
            Ellipse {
                center: DVec2::new(-2.0, 7.25),
                semi_axes: DVec2::new(2.0, 0.5),
                angle: 0.7,
            },
        ];
        let mut pts = Vec::new();
        for ell in &ells {
            let (s, c) = ell.angle.sin_cos();
            let rot = glam::DMat2::from_cols(DVec2::new(c, s), DVec2::new(-s, c));
            let d = glam::DMat2::from_diagonal(ell.semi_axes * ell.semi_axes);
            let want2 = (rot * d * rot.transpose()) * (ell.area() / 4.0);
            for spp in 1..=300u32 {
                pts.clear();
                DiskGrid::new(spp).place(ell, &mut pts);
                assert_eq!(pts.len(), spp as usize);
                let area: f64 = pts.iter().map(|p| p.1).sum();
                assert!((area - ell.area()).abs() <= 1e-13 * ell.area(), "spp {spp}");
                assert!(pts.iter().all(|&(p, w)| w > 0.0 && ell.contains(p)));
                let first: DVec2 = pts.iter().map(|&(p, w)| (p - ell.center) * w).sum();
                assert!(first.length() <= 1e-12 * ell.area(), "spp {spp}: {first}");
                let mut second = glam::DMat2::ZERO;
                for &(p, w) in &pts {
                    let q = p - ell.center;
                    second += glam::DMat2::from_cols(q * q.x, q * q.y) * w;
                }
                let rings = (f64::from(spp).sqrt().round()).max(1.0);
                let err = (second - want2).to_cols_array().map(f64::abs);
                let scale = want2
                    .to_cols_array()
                    .map(f64::abs)
                    .into_iter()
                    .fold(0.0, f64::max);
                let worst = err.into_iter().fold(0.0, f64::max);
                // Square counts (rings of 1, 3, 5, ... points): off by the centre's share
                // only; others (a ring may hold 2): within 3 / spp (2.8 at spp 3, below 0.6 from 20 on).
                let bound = if rings * rings == f64::from(spp) {
                    2.0 / rings.powi(4)
                } else {
                    3.0 / f64::from(spp)
                };
                assert!(
                    worst <= bound * scale + 1e-12 * scale,
                    "spp {spp}: second moment off by {worst:e} of {scale:e}"
                );
            }
        }
    }

    #[test]
    fn unit_fraction_clamps_and_drops_nan() {
        for (x, want) in [(f64::NAN, 0.0), (-0.5, 0.0), (0.3, 0.3), (1.5, 1.0)] {
            assert_eq!(unit_fraction(x), want);
        }
    }

    #[test]
    fn concentric_map_is_uniform_on_the_disk() {
        // A fine grid of the square maps into the unit disk with the moments of the uniform
        // distribution: mean 0, E|x|^2 = 1/2, E x^2 = E y^2 = 1/4; and a quarter of the
        // points in each quadrant-sized sector.
        let n = 400;
        let (mut m, mut r2, mut xx, mut q) = (DVec2::ZERO, 0.0, 0.0, 0usize);
        for a in 0..n {
            for b in 0..n {
                let s = DVec2::new((a as f64 + 0.5) / n as f64, (b as f64 + 0.5) / n as f64);
                let d = concentric_disk(s);
                assert!(d.length() <= 1.0 + 1e-15);
                m += d;
                r2 += d.length_squared();
                xx += d.x * d.x;
                q += usize::from(d.x > d.y.abs());
            }
        }
        let k = (n * n) as f64;
        assert!((m / k).length() < 1e-12);
        assert!((r2 / k - 0.5).abs() < 1e-4);
        assert!((xx / k - 0.25).abs() < 1e-4);
        assert!((q as f64 / k - 0.25).abs() < 1e-3);
        assert_eq!(concentric_disk(DVec2::splat(0.5)), DVec2::ZERO);
    }
}
