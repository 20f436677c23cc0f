//! The beam renderer (`--method beam`): exact box-filter coverage of every pixel.
//!
//! Steps, per 16 x 16 tile (rayon over tiles, one generator per pixel, so the image does not
//! depend on the thread count):
//! 1. the tile beam (apex at the eye, section = the tile's square on the film, in pixel units)
//!    walks the KD-tree with beam-box culling ([`beams::cull::BeamCuller`]) and collects the
//!    triangles of every leaf it may meet, each once (a generation-stamped mailbox);
//! 2. each candidate triangle is projected into the film frame and clipped to the tile
//!    ([`beams::clip::project_polygon`]): a [`Facet`] whose id is the triangle's polygon;
//! 3. quadtree: where one facet covers the square in front of all the others, or nothing
//!    does, its pixels are filled without further geometry; otherwise the square is split in
//!    four, down to single pixels;
//! 4. a pixel crossed by edges is partitioned exactly ([`beams::partition::Partitioner`]):
//!    visible regions with their exact areas;
//! 5. each region is shaded: flat shading is exact (piecewise constant); full shading
//!    integrates the region's radiance with deterministic quadrature points (midpoint rule on
//!    a regular subdivision of the region's triangles, about `spp` points per pixel area),
//!    each shaded like a point-ray hit ([`crate::shading::shade_hit`]: shadow rays, stratified
//!    light samples), the shadow rays of a region's points traced together in packets;
//! 6. fallback: a pixel with more candidate facets than [`MAX_PIXEL_FACETS`], or whose
//!    partition fails, is rendered with stratified point rays ([`crate::raytrace::render_pixel`]) and counted.

use crate::gather::Gather;
use crate::kdtree::Ray;
use crate::pointshadow::{Lit, PointShadows, Surface, convex_hull};
use crate::raytrace::{
    Rendered, TileLayers, assemble_layers, in_pool, pixel_depth, render_pixel_with_shadow,
    render_tiles, sanitise,
};
use crate::sampling::{Purpose, Rng, grid_dims};
use crate::shading::{
    Deferred, LightInfo, RayCounts, RenderContext, Scratch, Shaded, Shading, finish_shade,
    point_light_irradiance, record_shade,
};
use beams::beam::{Beam, Frame};
use beams::clip::project_polygon;
use beams::cull::BeamCuller;
use beams::partition::{Partitioner, depth_tie};
use beams::{Facet, Partition, poly, tol};
use glam::{DVec2, DVec3};

/// Side of the square tile beams, in pixels (default of [`BeamParams::tile`]).
pub const TILE: u32 = 16;

/// Most facets a pixel beam may meet before it falls back on point rays (default of
/// [`BeamParams::max_pixel_facets`]; a budget for sub-pixel geometry, not a tolerance: the
/// partition's cost grows with the square of the number of edges crossing the pixel).
pub const MAX_PIXEL_FACETS: usize = 48;

/// Knobs of the beam renderer that do not change its result (only where the work goes),
/// except that a smaller facet budget sends more pixels to the point-ray fallback.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BeamParams {
    /// Side of the tile beams in pixels (>= 1).
    pub tile: u32,
    /// Facets a pixel beam may meet before it falls back on point rays.
    pub max_pixel_facets: usize,
    /// Point lights' hard shadows cut the regions exactly ([`crate::pointshadow`]); when off,
    /// they are shadow rays at the quadrature points (a shadow edge inside a pixel is then
    /// resolved only to the quadrature's spacing).
    pub exact_point_shadows: bool,
}

impl Default for BeamParams {
    fn default() -> BeamParams {
        BeamParams {
            tile: TILE,
            max_pixel_facets: MAX_PIXEL_FACETS,
            exact_point_shadows: true,
        }
    }
}

counters! {
    /// What the beam renderer did, for the summary and the EXR layers.
    pub struct BeamStats {
        /// Tile beams traced through the KD-tree.
        pub tile_beams: u64,
        /// Squares (tiles or quadtree children) filled by one facet or background.
        pub filled_squares: u64,
        /// Quadtree splits of a square into four.
        pub splits: u64,
        /// Pixel beams partitioned exactly.
        pub partitions: u64,
        /// Visible regions shaded (over all pixels).
        pub regions: u64,
        /// Pixels rendered with point rays instead.
        pub fallbacks: u64,
        /// Quadrature points shaded.
        pub quad_points: u64,
        /// Light beams from point lights gathered through the KD-tree (exact hard shadows).
        pub light_beams: u64,
        /// Pixels or region triangles cut by a point light's shadow edge (partitioned).
        pub shadow_splits: u64,
        /// Squares or regions whose point lights fell back on shadow rays (non-planar polygon,
        /// failed partition, too many shadow facets).
        pub shadow_fallbacks: u64,
        /// Shadow cones of round lights computed, and shaded points whose round light fell
        /// back on sampling (see `roundlight::irradiance`).
        pub round_cones: u64,
        pub round_fallbacks: u64,
    }
}

/// A beam render: the image, and per pixel whether it fell back on point rays (0 or 1) and
/// how many visible regions it had.
#[derive(Clone, Debug, PartialEq)]
pub struct BeamRendered {
    pub image: Rendered,
    pub fallback: Vec<f32>,
    pub regions: Vec<f32>,
    pub stats: BeamStats,
}

/// Per-worker buffers, reused across tiles.
struct Work {
    gather: Gather,
    facets: Vec<Facet>,
    partitioner: Partitioner,
    part: Partition,
    scratch: Scratch,
    /// Exact point-light shadows: shadow facets, and per section the lights that see all of
    /// it (`mask`), the partly lit ones (`parts`: light, range of `lit`) and lit triangles.
    ps: PointShadows,
    mask: Vec<bool>,
    parts: Vec<(usize, usize, usize)>,
    lit: Vec<[DVec2; 3]>,
    hull_in: Vec<DVec2>,
    hull: Vec<DVec2>,
    /// Quadrature points of one region or pixel (film point, weight) and their shading,
    /// whose shadow rays are traced together ([`Square::shade_points`]).
    quad: Vec<(DVec2, f64)>,
    recs: Vec<Option<FilmRec>>,
    /// The tile's shared-edge index ([`group_covers`]).
    mates: EdgeMates,
    /// Per polygon id, its reference facet in the tile ([`one_plane_per_polygon`]).
    first_facet: std::collections::HashMap<u32, usize>,
}

impl Work {
    fn new(tris: usize) -> Work {
        Work {
            gather: Gather::new(tris),
            facets: Vec::new(),
            partitioner: Partitioner::new(),
            part: Partition::default(),
            scratch: Scratch::default(),
            ps: PointShadows::default(),
            mask: Vec::new(),
            parts: Vec::new(),
            lit: Vec::new(),
            hull_in: Vec::new(),
            hull: Vec::new(),
            quad: Vec::new(),
            recs: Vec::new(),
            mates: EdgeMates::default(),
            first_facet: std::collections::HashMap::new(),
        }
    }
}

/// The film frame of the camera as a beams frame (pixel units, j down), on the plane of
/// [`crate::camera::CameraFrame::beam_film`].
pub fn film_frame(ctx: &RenderContext) -> Frame {
    let (origin, u, v) = ctx.frame.beam_film();
    Frame { origin, u, v }
}

/// The beam from the eye through the film rectangle `[x0, x1] x [y0, y1]` (pixel units).
fn rect_beam(ctx: &RenderContext, x0: f64, y0: f64, x1: f64, y1: f64) -> Option<Beam> {
    let section = vec![
        DVec2::new(x0, y0),
        DVec2::new(x1, y0),
        DVec2::new(x1, y1),
        DVec2::new(x0, y1),
    ];
    Beam::new(ctx.frame.eye, film_frame(ctx), section, 0.0, f64::INFINITY)
}

/// Renders the whole image with beams on the current rayon pool; `progress` gets the pixel
/// count of each finished tile.
pub fn render(ctx: &RenderContext, progress: &(dyn Fn(u64) + Sync)) -> BeamRendered {
    render_with(ctx, &BeamParams::default(), progress)
}

/// [`render`] with explicit [`BeamParams`].
pub fn render_with(
    ctx: &RenderContext,
    params: &BeamParams,
    progress: &(dyn Fn(u64) + Sync),
) -> BeamRendered {
    let (w, h) = (ctx.frame.width, ctx.frame.height);
    let ntris = ctx.kd.triangle_count();
    let lights = PointLights::of(ctx);
    let tiles = render_tiles(
        w,
        h,
        params.tile,
        || Work::new(ntris),
        |work, t| render_tile(ctx, params, &lights, work, t.x0, t.y0, t.x1, t.y1),
        progress,
    );
    let (image, fallback, regions, stats) = assemble_layers(w, h, tiles, BeamStats::add);
    BeamRendered {
        image,
        fallback,
        regions,
        stats,
    }
}

/// [`render`] on a rayon pool of `threads` workers (0: the global pool).
pub fn render_with_threads(
    ctx: &RenderContext,
    threads: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<BeamRendered, String> {
    in_pool(threads, || render(ctx, progress))
}

/// Pixel values of one tile being rendered.
struct TileBuf {
    x0: u32,
    y0: u32,
    row: u32,
    rgb: Vec<DVec3>,
    /// The `shadow` layer: area-weighted mean unoccluded fraction of the area lights.
    shadow: Vec<f64>,
    fallback: Vec<f32>,
    regions: Vec<f32>,
}

impl TileBuf {
    fn at(&self, i: u32, j: u32) -> usize {
        ((j - self.y0) * self.row + (i - self.x0)) as usize
    }
}

/// The point lights of a render (positions and intensities) and the scene's size.
struct PointLights {
    position: Vec<DVec3>,
    intensity: Vec<DVec3>,
    scale: f64,
}

impl PointLights {
    fn of(ctx: &RenderContext) -> PointLights {
        let (mut position, mut intensity) = (Vec::new(), Vec::new());
        for l in &ctx.lights {
            if let LightInfo::Point {
                position: p,
                intensity: i,
            } = l
            {
                position.push(*p);
                intensity.push(*i);
            }
        }
        let b = ctx.kd.bounds();
        let scale = if b.is_empty() {
            0.0
        } else {
            b.extent().length()
        };
        PointLights {
            position,
            intensity,
            scale,
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn render_tile(
    ctx: &RenderContext,
    params: &BeamParams,
    lights: &PointLights,
    work: &mut Work,
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
) -> TileLayers<BeamStats> {
    let n = ((x1 - x0) * (y1 - y0)) as usize;
    let mut buf = TileBuf {
        x0,
        y0,
        row: x1 - x0,
        rgb: vec![DVec3::ZERO; n],
        shadow: vec![0.0; n],
        fallback: vec![0.0; n],
        regions: vec![0.0; n],
    };
    let mut counts = RayCounts::default();
    let mut stats = BeamStats::default();
    let (rc0, rf0) = (work.scratch.round.cones, work.scratch.round.fallbacks);
    // Exact shadows' cell lists start empty in every tile (the gather count then does not
    // depend on the thread count).
    work.scratch.shadow.forget_cells();
    let (fx0, fy0, fx1, fy1) = (f64::from(x0), f64::from(y0), f64::from(x1), f64::from(y1));
    // The beam reaches a little past the tile, so facets covering the tile are not clipped
    // to its border (tol::BEAM_TILE_MARGIN_PX).
    let m = tol::BEAM_TILE_MARGIN_PX;
    match rect_beam(ctx, fx0 - m, fy0 - m, fx1 + m, fy1 + m) {
        Some(beam) => {
            stats.tile_beams += 1;
            let culler = BeamCuller::new(&beam);
            work.gather.collect(&ctx.kd, |b| culler.is_outside(b));
            // Project every candidate into the film frame, clipped to the grown tile.
            work.facets.clear();
            for &t in &work.gather.tris {
                let tri = ctx.kd.triangle(t);
                let id = ctx.scene.tri_polygon[t as usize];
                if let Some(f) = project_polygon(&beam, &tri, &[], id) {
                    work.facets.push(f);
                }
            }
            let corner = DVec2::new(fx0.abs().max(fx1.abs()), fy0.abs().max(fy1.abs())) + m;
            one_plane_per_polygon(&mut work.facets, &mut work.first_facet, corner);
            let facets = std::mem::take(&mut work.facets);
            work.mates.reset();
            let all: Vec<u32> = (0..facets.len() as u32).collect();
            let mut sq = Square {
                ctx,
                params,
                lights,
                work,
                facets: &facets,
                buf: &mut buf,
                counts: &mut counts,
                stats: &mut stats,
            };
            sq.square(&all, x0, y0, x1, y1);
            work.facets = facets;
            stats.light_beams += std::mem::take(&mut work.ps.gathers);
            stats.shadow_splits += std::mem::take(&mut work.ps.partitions);
        }
        None => {
            // A degenerate tile beam cannot happen for a valid camera; render with rays.
            for j in y0..y1 {
                for i in x0..x1 {
                    let at = buf.at(i, j);
                    (buf.rgb[at], buf.shadow[at]) =
                        render_pixel_with_shadow(ctx, i, j, &mut work.scratch, &mut counts);
                    buf.fallback[at] = 1.0;
                    stats.fallbacks += 1;
                }
            }
        }
    }
    stats.round_cones = work.scratch.round.cones - rc0;
    stats.round_fallbacks = work.scratch.round.fallbacks - rf0;
    let mut depth = Vec::with_capacity(n);
    for j in y0..y1 {
        for i in x0..x1 {
            depth.push(pixel_depth(ctx, i, j, &mut counts) as f32);
        }
    }
    TileLayers {
        rgb: buf
            .rgb
            .iter()
            .map(|&l| {
                let l = sanitise(l);
                [l.x as f32, l.y as f32, l.z as f32]
            })
            .collect(),
        depth,
        shadow: buf
            .shadow
            .iter()
            .map(|&f| {
                if f.is_nan() {
                    0.0
                } else {
                    f.clamp(0.0, 1.0) as f32
                }
            })
            .collect(),
        fallback: buf.fallback,
        regions: buf.regions,
        counts,
        stats,
    }
}

/// Whether facet `f`'s bounding box overlaps the open rectangle.
fn overlaps(f: &Facet, x0: f64, y0: f64, x1: f64, y1: f64) -> bool {
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for &p in &f.verts {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    lo.x < x1 && hi.x > x0 && lo.y < y1 && hi.y > y0
}

/// Inverse depth of facet `f` at film point `p`.
fn q_at(f: &Facet, p: DVec2) -> f64 {
    f.inv_depth.x * p.x + f.inv_depth.y * p.y + f.inv_depth.z
}

/// Whether the convex facet `f` contains the point `p` (either orientation).
fn convex_contains(f: &Facet, p: DVec2) -> bool {
    let n = f.verts.len();
    let (mut pos, mut neg) = (false, false);
    for k in 0..n {
        let a = f.verts[k];
        let b = f.verts[(k + 1) % n];
        let c = (b - a).perp_dot(p - a);
        pos |= c > 0.0;
        neg |= c < 0.0;
    }
    !(pos && neg)
}

/// Whether the convex facet `f` contains `p` or comes within distance `e` of it (film
/// pixels): every edge's signed distance, on the inside's sign, is at least `-e`.
fn convex_contains_within(f: &Facet, p: DVec2, e: f64) -> bool {
    let n = f.verts.len();
    let side = poly::signed_area(&f.verts).signum();
    if n < 3 || side == 0.0 || side.is_nan() {
        return false;
    }
    (0..n).all(|k| {
        let (a, b) = (f.verts[k], f.verts[(k + 1) % n]);
        side * (b - a).perp_dot(p - a) >= -e * (b - a).length()
    })
}

/// The facet that covers the whole rectangle in front of every other facet meeting it, if
/// one does (decided conservatively at the rectangle's corners: inverse depth is affine, so
/// a plane in front at the four corners is in front over the whole rectangle). The covering
/// may be shared by a group of coplanar facets of one id (the triangles of one polygon, see
/// [`group_covers`]); the facet returned is then one of the group (the caller needs its id).
///
/// `mates` is the tile's shared-edge index, built on the first group test of the tile.
fn covering_facet(
    facets: &[Facet],
    live: &[u32],
    corners: &[DVec2; 4],
    mates: &mut EdgeMates,
) -> Option<u32> {
    // Groups whose cover failed here: the answer depends only on the group (id and plane),
    // so the other members containing the first corner need not ask again (a self-crossing
    // face's overlapping triangles: hundreds of members at a point).
    let mut failed: Vec<(u32, DVec3)> = Vec::new();
    'cand: for &c in live {
        let f = &facets[c as usize];
        if !corners.iter().all(|&p| convex_contains(f, p)) {
            // A group is tried by its members containing the first corner (within the
            // group's edge tolerance: the corner may lie on a shared edge, in the rounding
            // gap between the two members' copies of it).
            let e = tol::BEAM_GROUP_EDGE_PX;
            if !convex_contains_within(f, corners[0], e) || failed.contains(&(f.id, f.inv_depth)) {
                continue;
            }
            if !group_covers(facets, live, c, corners, mates) {
                failed.push((f.id, f.inv_depth));
                continue;
            }
        }
        for &o in live {
            if o == c {
                continue;
            }
            let g = &facets[o as usize];
            let same_plane = g.id == f.id && g.inv_depth == f.inv_depth;
            if same_plane {
                continue;
            }
            // Strictly in front at every corner, with the partition's depth tie as margin.
            let front = corners
                .iter()
                .all(|&p| q_at(f, p) > q_at(g, p) + depth_tie(f, g, p));
            if !front {
                continue 'cand;
            }
        }
        return Some(c);
    }
    None
}

/// Whether the facets of `live` coplanar with facet `c` and of its id (its group) together
/// cover the rectangle with corners `corners`: every corner lies in some member, and no edge
/// of the group's outline (an edge that no other member has, up to [`tol::BEAM_GROUP_EDGE_PX`])
/// comes within [`tol::BEAM_GROUP_EDGE_PX`] of the rectangle. The rectangle is connected, so
/// it then lies wholly inside the union (its border cannot meet the union's boundary).
/// Conservative: a shared edge that does not match is taken as outline, so the answer is
/// then "no" and the quadtree splits as before.
///
/// The shared-edge search uses the tile's [`EdgeMates`] (built once per tile), so a call
/// costs one pass over the group's members; the search over every member's edges per edge
/// made a 20 000-triangle face's group O(n^2) per square (seconds at 32 x 32).
fn group_covers(
    facets: &[Facet],
    live: &[u32],
    c: u32,
    corners: &[DVec2; 4],
    mates: &mut EdgeMates,
) -> bool {
    let f = &facets[c as usize];
    let group = |k: &u32| {
        let g = &facets[*k as usize];
        g.id == f.id && g.inv_depth == f.inv_depth
    };
    // Step 1: every corner inside some member, or within `e` of one: then it is within `e` of
    // a member's edge, which step 2 requires to be shared, so it lies in a gap no wider than
    // the shared edges' rounding, which the group treats as closed.
    let e = tol::BEAM_GROUP_EDGE_PX;
    if !corners.iter().all(|&p| {
        live.iter()
            .filter(|k| group(k))
            .any(|&k| convex_contains_within(&facets[k as usize], p, e))
    }) {
        return false;
    }
    let (lo, hi) = (
        corners[0].min(corners[2]) - e,
        corners[0].max(corners[2]) + e,
    );
    // Step 2: every member edge meeting the (grown) rectangle must be shared with another
    // member here (`live` is ascending: the tile's facets filtered in order).
    mates.build(facets);
    for &m in live.iter().filter(|k| group(k)) {
        let mv = &facets[m as usize].verts;
        for i in 0..mv.len() {
            let (a, b) = (mv[i], mv[(i + 1) % mv.len()]);
            if !segment_meets_box(a, b, lo, hi) {
                continue;
            }
            let shared = mates.of(m, i).iter().any(|o| live.binary_search(o).is_ok());
            if !shared {
                return false;
            }
        }
    }
    true
}

/// Whether edges `ab` and `pq` are one edge up to [`tol::BEAM_GROUP_EDGE_PX`] (each end within
/// it, max norm), in either direction.
fn same_edge(a: DVec2, b: DVec2, p: DVec2, q: DVec2) -> bool {
    let e = tol::BEAM_GROUP_EDGE_PX;
    let near = |x: DVec2, y: DVec2| (x - y).abs().max_element() <= e;
    (near(a, q) && near(b, p)) || (near(a, p) && near(b, q))
}

/// The tile's shared-edge index for [`group_covers`]: for every edge of every facet, the
/// other facets of its group (same id, same plane) that have the same edge ([`same_edge`]).
/// Built on first use in a tile ([`EdgeMates::build`]; [`EdgeMates::reset`] at each tile).
/// Each edge is entered in both directions under the cells (of `4 BEAM_GROUP_EDGE_PX`) of its
/// two ends, sorted; an edge's mates are looked up under the cells its ends' neighbourhoods
/// of twice the tolerance meet (at most two per axis), so the lookup finds every pair the
/// brute-force search over all edges finds, and [`same_edge`] keeps the same ones. Keying on
/// both ends matters: one vertex of a 20 000-point face's ear clipping starts thousands of
/// edges.
#[derive(Default)]
struct EdgeMates {
    built: bool,
    /// Facet k's edge i is edge `first[k] + i`.
    first: Vec<u32>,
    /// Edge g's mates are `mates[start[g] as usize..start[g + 1] as usize]`.
    start: Vec<u32>,
    mates: Vec<u32>,
    /// (cell of one end, cell of the other, facet, edge index in the facet), sorted.
    cells: Vec<(Cell, Cell, u32, u32)>,
}

/// A cell of [`EdgeMates`]: `(x, y)` indices.
type Cell = (i64, i64);

impl EdgeMates {
    /// Cell side: four times the tolerance, so a point's neighbourhood of twice it meets at
    /// most two cells per axis.
    const CELL: f64 = 4.0 * tol::BEAM_GROUP_EDGE_PX;

    /// The cell of `p` (a saturating cast: far or huge coordinates share the end cells,
    /// which only adds candidates, each checked with [`same_edge`]).
    fn cell(p: DVec2) -> Cell {
        (
            (p.x / Self::CELL).floor() as i64,
            (p.y / Self::CELL).floor() as i64,
        )
    }

    /// The cells of the points within twice the tolerance of `p` (twice: `same_edge`
    /// compares rounded differences), as the corner cells of their range.
    fn reach(p: DVec2) -> (Cell, Cell) {
        let r = DVec2::splat(2.0 * tol::BEAM_GROUP_EDGE_PX);
        (Self::cell(p - r), Self::cell(p + r))
    }

    /// Forget the last tile's index.
    fn reset(&mut self) {
        self.built = false;
    }

    /// The other facets of facet `k`'s group sharing its edge `i` (after [`EdgeMates::build`]).
    fn of(&self, k: u32, i: usize) -> &[u32] {
        let g = self.first[k as usize] as usize + i;
        &self.mates[self.start[g] as usize..self.start[g + 1] as usize]
    }

    /// Builds the index of `facets` unless built since the last reset.
    fn build(&mut self, facets: &[Facet]) {
        if self.built {
            return;
        }
        self.built = true;
        self.first.clear();
        self.cells.clear();
        let mut edges = 0u32;
        for (k, f) in facets.iter().enumerate() {
            self.first.push(edges);
            let n = f.verts.len();
            for i in 0..n {
                let (ca, cb) = (Self::cell(f.verts[i]), Self::cell(f.verts[(i + 1) % n]));
                self.cells.push((ca, cb, k as u32, i as u32));
                self.cells.push((cb, ca, k as u32, i as u32));
            }
            edges += n as u32;
        }
        self.cells.sort_unstable();
        self.start.clear();
        self.mates.clear();
        for (k, f) in facets.iter().enumerate() {
            let n = f.verts.len();
            for i in 0..n {
                self.start.push(self.mates.len() as u32);
                let (a, b) = (f.verts[i], f.verts[(i + 1) % n]);
                let from = self.mates.len();
                let (alo, ahi) = Self::reach(a);
                let (blo, bhi) = Self::reach(b);
                for sx in alo.0..=ahi.0 {
                    for sy in alo.1..=ahi.1 {
                        for ex in blo.0..=bhi.0 {
                            let lo = ((sx, sy), (ex, blo.1));
                            let hi = ((sx, sy), (ex, bhi.1));
                            let at = self.cells.partition_point(|c| (c.0, c.1) < lo);
                            for &(ca, cb, o, j) in &self.cells[at..] {
                                if (ca, cb) > hi {
                                    break;
                                }
                                let g = &facets[o as usize];
                                if o as usize == k || g.id != f.id || g.inv_depth != f.inv_depth {
                                    continue;
                                }
                                let j = j as usize;
                                let (p, q) = (g.verts[j], g.verts[(j + 1) % g.verts.len()]);
                                if same_edge(a, b, p, q) && !self.mates[from..].contains(&o) {
                                    self.mates.push(o);
                                }
                            }
                        }
                    }
                }
            }
        }
        self.start.push(self.mates.len() as u32);
    }
}

/// Gives the facets of one polygon one plane where their planes agree within their rounding
/// bounds: each triangle's plane is computed from its own Newell normal, so the two triangles
/// of a slanted quad differ in the last bits, are no coplanar group ([`group_covers`] wants
/// equal planes) and their diagonal split the quadtree down to partitioned pixels. The
/// polygon's reference is its facet with the least bound at `corner` (the tile's farthest
/// film point, `(|x|, |y|)`): a sliver's plane is poorly determined, and taken as the
/// reference it widened every other facet's bound to its own error, so that surfaces 1e-9
/// behind tied with the polygon and showed through (an independent review). A facet whose
/// plane (all three coefficients) lies within the sum of its and the reference's bounds
/// takes the reference's plane, its bound grown by the difference (so the depth ties stay
/// conservative). Folded polygons' triangles differ by far more and keep their own.
fn one_plane_per_polygon(
    facets: &mut [Facet],
    best: &mut std::collections::HashMap<u32, usize>,
    corner: DVec2,
) {
    let size = |f: &Facet| f.inv_depth_err.dot(corner.abs().extend(1.0));
    best.clear();
    for (i, f) in facets.iter().enumerate() {
        let e = size(f);
        best.entry(f.id)
            .and_modify(|j| {
                // NaN bounds (never from a finite projection) are never preferred
                if e < size(&facets[*j]) {
                    *j = i;
                }
            })
            .or_insert(i);
    }
    for i in 0..facets.len() {
        let j = best[&facets[i].id];
        if j == i {
            continue;
        }
        let (q, e) = (facets[j].inv_depth, facets[j].inv_depth_err);
        let f = &mut facets[i];
        let diff = (f.inv_depth - q).abs();
        if f.inv_depth != q && diff.cmple(e + f.inv_depth_err).all() {
            f.inv_depth_err += diff;
            f.inv_depth = q;
        }
    }
}

/// Whether the segment `ab` meets the closed box `[lo, hi]` (Liang-Barsky clipping).
fn segment_meets_box(a: DVec2, b: DVec2, lo: DVec2, hi: DVec2) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d.x, a.x - lo.x),
        (d.x, hi.x - a.x),
        (-d.y, a.y - lo.y),
        (d.y, hi.y - a.y),
    ] {
        if p == 0.0 {
            // Parallel to this side: inside its slab or not at all.
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    t0 <= t1
}

/// The state of one tile's quadtree walk.
struct Square<'a, 'c> {
    ctx: &'a RenderContext<'c>,
    params: &'a BeamParams,
    lights: &'a PointLights,
    work: &'a mut Work,
    /// The tile's facets, in the film frame, clipped to the tile grown by the margin.
    facets: &'a [Facet],
    buf: &'a mut TileBuf,
    counts: &'a mut RayCounts,
    stats: &'a mut BeamStats,
}

impl Square<'_, '_> {
    /// Renders the pixels of the square `[x0, x1) x [y0, y1)` (pixel indices) seen through the
    /// facets `live` (indices into `self.facets`).
    fn square(&mut self, live: &[u32], x0: u32, y0: u32, x1: u32, y1: u32) {
        let (fx0, fy0, fx1, fy1) = (f64::from(x0), f64::from(y0), f64::from(x1), f64::from(y1));
        let here: Vec<u32> = live
            .iter()
            .copied()
            .filter(|&k| overlaps(&self.facets[k as usize], fx0, fy0, fx1, fy1))
            .collect();
        // Step 1: nothing here: background (0) in every pixel, one region each.
        if here.is_empty() {
            self.stats.filled_squares += 1;
            for j in y0..y1 {
                for i in x0..x1 {
                    let at = self.buf.at(i, j);
                    self.buf.regions[at] = 1.0;
                }
            }
            return;
        }
        // Step 2: one facet covers the square in front of the others: fill without geometry.
        let corners = [
            DVec2::new(fx0, fy0),
            DVec2::new(fx1, fy0),
            DVec2::new(fx1, fy1),
            DVec2::new(fx0, fy1),
        ];
        if let Some(c) = covering_facet(self.facets, &here, &corners, &mut self.work.mates) {
            self.stats.filled_squares += 1;
            let id = self.facets[c as usize].id;
            // Point lights: one light beam per square, then each pixel cut by shadow edges;
            // a folded polygon pixel by pixel, by its triangles.
            let exact = self.exact_points(id);
            let surf = exact
                .then(|| Surface::of_polygon(self.ctx, id, self.lights.scale))
                .flatten();
            let folded = exact && surf.is_none();
            let prepared = surf.is_some_and(|s| self.prepare_points(&s, &corners));
            for j in y0..y1 {
                for i in x0..x1 {
                    let (l, f) = if folded {
                        let (x, y) = (f64::from(i), f64::from(j));
                        let (a, b, c, d) = (
                            DVec2::new(x, y),
                            DVec2::new(x + 1.0, y),
                            DVec2::new(x + 1.0, y + 1.0),
                            DVec2::new(x, y + 1.0),
                        );
                        let mut rng = Rng::for_pixel(self.ctx.opts.seed, i, j, Purpose::Other);
                        self.shade_folded(id, &[[a, b, c], [a, c, d]], &mut rng)
                    } else {
                        self.shade_pixel(id, i, j, prepared)
                    };
                    let at = self.buf.at(i, j);
                    self.buf.rgb[at] = l;
                    self.buf.shadow[at] = f;
                    self.buf.regions[at] = 1.0;
                }
            }
            return;
        }
        // Step 3: split in four (in whole pixels) until single pixels remain.
        if x1 - x0 > 1 || y1 - y0 > 1 {
            self.stats.splits += 1;
            let xm = x0 + (x1 - x0).div_ceil(2);
            let ym = y0 + (y1 - y0).div_ceil(2);
            for (a0, a1) in [(x0, xm), (xm, x1)] {
                for (b0, b1) in [(y0, ym), (ym, y1)] {
                    if a1 > a0 && b1 > b0 {
                        self.square(&here, a0, b0, a1, b1);
                    }
                }
            }
            return;
        }
        // Step 4: one pixel crossed by edges.
        self.pixel(&here, x0, y0);
    }

    /// One pixel beam: partition it exactly and shade its regions, or fall back on point rays.
    fn pixel(&mut self, here: &[u32], i: u32, j: u32) {
        let at = self.buf.at(i, j);
        let mut fall_back = here.len() > self.params.max_pixel_facets;
        if !fall_back {
            let (x, y) = (f64::from(i), f64::from(j));
            let section = [
                DVec2::new(x, y),
                DVec2::new(x + 1.0, y),
                DVec2::new(x + 1.0, y + 1.0),
                DVec2::new(x, y + 1.0),
            ];
            let local: Vec<Facet> = here
                .iter()
                .map(|&k| self.facets[k as usize].clone())
                .collect();
            self.stats.partitions += 1;
            // The kept result buffers (no allocation once warm); put back below.
            let mut part = std::mem::take(&mut self.work.part);
            let res = self
                .work
                .partitioner
                .partition_into(&section, &local, &mut part);
            match res {
                Ok(()) => {
                    let (mut l, mut f) = (DVec3::ZERO, 0.0);
                    // One generator for the pixel: its regions draw independent light samples.
                    let mut rng = Rng::for_pixel(self.ctx.opts.seed, i, j, Purpose::Other);
                    for r in &part.regions {
                        self.stats.regions += 1;
                        if let Some(id) = r.id {
                            let (rl, rf) = self.shade_region(id, &r.triangles, r.area, &mut rng);
                            l += rl;
                            f += rf;
                        }
                    }
                    self.buf.rgb[at] = l;
                    self.buf.shadow[at] = f;
                    self.buf.regions[at] = part.regions.len() as f32;
                }
                Err(_) => fall_back = true,
            }
            self.work.part = part;
        }
        if fall_back {
            self.stats.fallbacks += 1;
            (self.buf.rgb[at], self.buf.shadow[at]) =
                render_pixel_with_shadow(self.ctx, i, j, &mut self.work.scratch, self.counts);
            self.buf.fallback[at] = 1.0;
        }
    }

    /// The box-filtered radiance of pixel (i, j) wholly covered by polygon `poly`: the
    /// midpoint rule on the `spp` cells of the point renderer's stratification grid
    /// ([`grid_dims`]), so a covered pixel costs as many shaded points as a point-ray pixel;
    /// one point (the centre) with flat shading, which is constant over the polygon. With
    /// `exact` (shadow facets prepared for this polygon) the point lights are cut exactly:
    /// lights that see the whole pixel are shaded at the grid points without shadow rays,
    /// partly lit ones are integrated over their lit triangles.
    fn shade_pixel(&mut self, poly: u32, i: u32, j: u32, exact: bool) -> (DVec3, f64) {
        let ctx = self.ctx;
        let n = if ctx.opts.shading == Shading::Flat {
            1
        } else {
            ctx.opts.spp.max(1)
        };
        let (x, y) = (f64::from(i), f64::from(j));
        let pixel = [
            DVec2::new(x, y),
            DVec2::new(x + 1.0, y),
            DVec2::new(x + 1.0, y + 1.0),
            DVec2::new(x, y + 1.0),
        ];
        let exact = exact && self.classify_points(&[&pixel]);
        let mask = std::mem::take(&mut self.work.mask);
        let (nx, ny) = grid_dims(n);
        let mut rng = Rng::for_pixel(ctx.opts.seed, i, j, Purpose::Other);
        self.work.quad.clear();
        for cy in 0..ny {
            for cx in 0..nx {
                let p = DVec2::new(
                    x + (f64::from(cx) + 0.5) / f64::from(nx),
                    y + (f64::from(cy) + 0.5) / f64::from(ny),
                );
                // Weight 1: `1.0 * l` is `l`, so this is the plain sum.
                self.work.quad.push((p, 1.0));
            }
        }
        let (sum, fsum, _) = self.shade_points(poly, &mut rng, exact.then_some(&mask[..]));
        self.work.mask = mask;
        let n = f64::from(nx * ny);
        let mut l = sum / n;
        if exact {
            l += self.partly_lit(poly);
        }
        (l, fsum / n)
    }

    /// The integral over a region (film triangles `tris` of total area `area`, pixel units)
    /// of the radiance of polygon `poly` seen through it; the pixel's area is 1, so this is
    /// the region's contribution to the box-filtered value of its pixel. `rng` is the
    /// pixel's generator (light samples). Point lights are cut exactly where
    /// [`Square::exact_points`] allows.
    fn shade_region(
        &mut self,
        poly: u32,
        tris: &[[DVec2; 3]],
        area: f64,
        rng: &mut Rng,
    ) -> (DVec3, f64) {
        if !self.exact_points(poly) {
            return self.shade_region_on(poly, None, tris, area, rng);
        }
        match Surface::of_polygon(self.ctx, poly, self.lights.scale) {
            Some(surf) => self.shade_region_on(poly, Some(&surf), tris, area, rng),
            None => self.shade_folded(poly, tris, rng),
        }
    }

    /// [`Square::shade_region`] for a folded (non-planar) polygon: the region is cut by the
    /// film images of the polygon's triangles (convex clips), and each piece is shaded on its
    /// triangle's plane.
    fn shade_folded(&mut self, poly: u32, tris: &[[DVec2; 3]], rng: &mut Rng) -> (DVec3, f64) {
        let ctx = self.ctx;
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for p in tris.iter().flatten() {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let area: f64 = tris
            .iter()
            .map(|t| 0.5 * (t[1] - t[0]).perp_dot(t[2] - t[0]).abs())
            .sum();
        let Some(beam) = rect_beam(ctx, lo.x, lo.y, hi.x, hi.y) else {
            return self.shade_region_on(poly, None, tris, area, rng);
        };
        let pg = &ctx.scene.polygons[poly as usize];
        let (mut l, mut f) = (DVec3::ZERO, 0.0);
        let mut pieces = Vec::new();
        for t in pg.first_tri..pg.first_tri + pg.tri_count {
            let Some(surf) = Surface::of_triangle(ctx, t) else {
                continue;
            };
            let Some(img) = project_polygon(&beam, &ctx.kd.triangle(t), &[], 0) else {
                continue;
            };
            pieces.clear();
            let mut piece_area = 0.0;
            for tri in tris {
                let piece = beams::poly::clip_convex(tri, &img.verts);
                for m in 1..piece.len().saturating_sub(1) {
                    let pt = [piece[0], piece[m], piece[m + 1]];
                    piece_area += 0.5 * (pt[1] - pt[0]).perp_dot(pt[2] - pt[0]).abs();
                    pieces.push(pt);
                }
            }
            if !pieces.is_empty() {
                let (pl, pf) = self.shade_region_on(poly, Some(&surf), &pieces, piece_area, rng);
                l += pl;
                f += pf;
            }
        }
        (l, f)
    }

    /// [`Square::shade_region`] on one planar `surf` of the polygon (`None`: point lights by
    /// shadow rays).
    fn shade_region_on(
        &mut self,
        poly: u32,
        surf: Option<&Surface>,
        tris: &[[DVec2; 3]],
        area: f64,
        rng: &mut Rng,
    ) -> (DVec3, f64) {
        let ctx = self.ctx;
        let flat = ctx.opts.shading == Shading::Flat;
        let exact = surf.is_some_and(|surf| {
            // One light beam over the convex hull of the region.
            let mut pts = std::mem::take(&mut self.work.hull_in);
            let mut hull = std::mem::take(&mut self.work.hull);
            pts.clear();
            pts.extend(tris.iter().flatten().copied());
            convex_hull(&mut pts, &mut hull);
            let ok = hull.len() >= 3 && self.prepare_points(surf, &hull) && {
                let secs: Vec<&[DVec2]> = tris.iter().map(|t| &t[..]).collect();
                self.classify_points(&secs)
            };
            self.work.hull_in = pts;
            self.work.hull = hull;
            ok
        });
        let kept = std::mem::take(&mut self.work.mask);
        let mask = exact.then_some(&kept[..]);
        // Flat shading is constant over a polygon's visible side: one point per triangle.
        let density = if flat {
            0.0
        } else {
            f64::from(ctx.opts.spp.max(1))
        };
        let mut quad = std::mem::take(&mut self.work.quad);
        quad.clear();
        for t in tris {
            midpoints(t, density, |p, w| quad.push((p, w)));
        }
        self.work.quad = quad;
        let (sum, fsum, wsum) = self.shade_points(poly, rng, mask);
        self.work.mask = kept;
        let (mut l, mut f) = (DVec3::ZERO, 0.0);
        if wsum > 0.0 {
            // Scale to the region's exact area (the weights sum to it up to rounding, and
            // slivers the partition left out of `tris` still count in `area`).
            (l, f) = (sum * (area / wsum), fsum * (area / wsum));
        }
        if exact {
            l += self.partly_lit(poly);
        }
        (l, f)
    }

    /// Whether the point lights on polygon `poly` take the exact path: asked for, point
    /// lights present, full shading, and a reflector (an emitter shows only its emission).
    fn exact_points(&self, poly: u32) -> bool {
        let ctx = self.ctx;
        let mat = ctx.scene.polygons[poly as usize].material;
        self.params.exact_point_shadows
            && !self.lights.position.is_empty()
            && ctx.opts.shading == Shading::Full
            && !ctx.scene.materials[mat as usize].is_emissive()
    }

    /// Shadow facets of every point light on `surf` over the convex film `patch`; `false`
    /// (counted) when the exact path does not apply there.
    fn prepare_points(&mut self, surf: &Surface, patch: &[DVec2]) -> bool {
        let ok = self
            .work
            .ps
            .prepare(self.ctx, surf, &self.lights.position, patch)
            .is_ok();
        if !ok {
            self.stats.shadow_fallbacks += 1;
        }
        ok
    }

    /// For the union of the convex `sections`, sets per point light whether it sees all of
    /// it (`work.mask`) and lists the partly lit lights with their lit triangles
    /// (`work.parts`, `work.lit`); `false` (counted) when a section cannot be classified.
    fn classify_points(&mut self, sections: &[&[DVec2]]) -> bool {
        let w = &mut *self.work;
        let nl = self.lights.position.len();
        w.mask.clear();
        w.mask.resize(nl, false);
        w.parts.clear();
        w.lit.clear();
        for k in 0..nl {
            let start = w.lit.len();
            let (mut all, mut none) = (true, true);
            for sec in sections {
                // A section of no area adds nothing (and the partition refuses it).
                let a2: f64 = (0..sec.len())
                    .map(|m| sec[m].perp_dot(sec[(m + 1) % sec.len()]))
                    .sum();
                let ext = sec
                    .iter()
                    .fold(0.0f64, |m, p| m.max((*p - sec[0]).abs().max_element()));
                if beams::poly::not_above(a2, 2.0 * tol::DEGENERATE_AREA_REL * ext * ext) {
                    continue;
                }
                match w
                    .ps
                    .lit_part(k, sec, self.params.max_pixel_facets, &mut w.lit)
                {
                    Ok(Lit::All) => {
                        none = false;
                        for m in 1..sec.len() - 1 {
                            w.lit.push([sec[0], sec[m], sec[m + 1]]);
                        }
                    }
                    Ok(Lit::Nothing) => all = false,
                    Ok(Lit::Part) => (all, none) = (false, false),
                    Err(_) => {
                        self.stats.shadow_fallbacks += 1;
                        return false;
                    }
                }
            }
            if all || none {
                w.lit.truncate(start);
                w.mask[k] = all;
            } else {
                w.parts.push((k, start, w.lit.len()));
            }
        }
        true
    }

    /// The radiance of `poly` from the partly lit point lights of the last
    /// [`Square::classify_points`], integrated over their lit triangles (film, pixel units):
    /// midpoint rule at `spp` points per pixel area, no shadow rays.
    fn partly_lit(&mut self, poly: u32) -> DVec3 {
        let ctx = self.ctx;
        let albedo =
            ctx.scene.materials[ctx.scene.polygons[poly as usize].material as usize].albedo;
        let density = f64::from(ctx.opts.spp.max(1));
        let mut e = DVec3::ZERO;
        let mut points = 0;
        for &(k, a, b) in &self.work.parts {
            let (pos, int) = (self.lights.position[k], self.lights.intensity[k]);
            for t in &self.work.lit[a..b] {
                midpoints(t, density, |p, w| {
                    points += 1;
                    let ray = ctx.frame.primary_ray(p.x, p.y);
                    if let Some((x, n, _)) = hit_polygon(ctx, poly, &ray) {
                        let n = n.normalize_or_zero();
                        let n = if n.dot(ray.dir) > 0.0 { -n } else { n };
                        if let Some(ep) = point_light_irradiance(pos, int, x, n) {
                            e += w * ep;
                        }
                    }
                });
            }
        }
        self.stats.quad_points += points;
        albedo * (1.0 / std::f64::consts::PI) * e
    }

    /// The quadrature points `work.quad` (film point, weight) on polygon `poly`: the
    /// weighted sums of their radiance and unoccluded fraction, and of the weights. Each
    /// point is shaded as [`shade_film_point`] would (in order, the same random numbers), but
    /// the shadow rays of all points are traced together in packets, so the sums are the
    /// same bits as point by point.
    fn shade_points(
        &mut self,
        poly: u32,
        rng: &mut Rng,
        lit: Option<&[bool]>,
    ) -> (DVec3, f64, f64) {
        let ctx = self.ctx;
        let w = &mut *self.work;
        let mut d = std::mem::take(&mut w.scratch.deferred);
        d.clear();
        w.recs.clear();
        // Step 1: shade each point up to its shadow rays.
        for &(p, _) in &w.quad {
            self.stats.quad_points += 1;
            let rec = record_film_point(
                ctx,
                poly,
                p,
                rng,
                lit.is_some(),
                &mut w.scratch,
                &mut d,
                self.counts,
            );
            w.recs.push(rec);
        }
        // Step 2: all their shadow rays; step 3: the sums, in point order.
        d.trace(&ctx.kd);
        let lights = lit.map(|m| (m, self.lights));
        let (mut sum, mut fsum, mut wsum) = (DVec3::ZERO, 0.0, 0.0);
        for (&(_, wt), rec) in w.quad.iter().zip(&w.recs) {
            let (l, f) = finish_film_point(ctx, poly, rec.as_ref(), lights, &d, &mut w.scratch);
            sum += wt * l;
            fsum += wt * f;
            wsum += wt;
        }
        w.scratch.deferred = d;
        (sum, fsum, wsum)
    }
}

/// Calls `f(point, weight)` for the midpoint rule on triangle `t` (film, pixel units) at
/// about `density` points per unit area (at least one): 4^m congruent sub-triangles by
/// midpoint subdivision, each shaded at its centroid with weight = its area.
fn midpoints(t: &[DVec2; 3], density: f64, mut f: impl FnMut(DVec2, f64)) {
    let ta = 0.5 * (t[1] - t[0]).perp_dot(t[2] - t[0]).abs();
    if ta.is_nan() || ta <= 0.0 {
        return;
    }
    let want = (density * ta).ceil().max(1.0);
    let m = (want.log2() / 2.0).ceil().clamp(0.0, MAX_SUBDIVISION) as u32;
    let k = 1u32 << m;
    let (e1, e2) = ((t[1] - t[0]) / f64::from(k), (t[2] - t[0]) / f64::from(k));
    let sub = ta / f64::from(k * k);
    for a in 0..k {
        for b in 0..k - a {
            let (fa, fb) = (f64::from(a), f64::from(b));
            // The upward sub-triangle (a, b) and, where it exists, the downward one.
            f(t[0] + e1 * (fa + 1.0 / 3.0) + e2 * (fb + 1.0 / 3.0), sub);
            if a + b + 1 < k {
                f(t[0] + e1 * (fa + 2.0 / 3.0) + e2 * (fb + 2.0 / 3.0), sub);
            }
        }
    }
}

/// Most midpoint subdivision levels of a region triangle (4^6 = 4096 points per triangle):
/// a cap on work, reached only with very large `spp`.
const MAX_SUBDIVISION: f64 = 6.0;

/// A film point's shading up to its shadow rays ([`record_film_point`]): the shading, the
/// surface point and its unit normal on the viewer's side.
#[derive(Clone, Copy, Debug)]
struct FilmRec {
    shaded: Shaded,
    point: DVec3,
    /// The triangle's geometric normal (any orientation) and the primary ray's direction:
    /// the exact point-light path orients the normal toward the viewer.
    normal: DVec3,
    dir: DVec3,
}

/// The first half of shading polygon `poly` seen through film point `p`: `None` when the ray
/// misses the polygon; else its shading with the shadow rays queued in `d`. With
/// `skip_point_lights` the point lights are left out (their exact path, see
/// [`finish_film_point`]).
#[allow(clippy::too_many_arguments)]
fn record_film_point(
    ctx: &RenderContext,
    poly: u32,
    p: DVec2,
    rng: &mut Rng,
    skip_point_lights: bool,
    scratch: &mut Scratch,
    d: &mut Deferred,
    counts: &mut RayCounts,
) -> Option<FilmRec> {
    let ray = ctx.frame.primary_ray(p.x, p.y);
    let (point, normal, tri) = hit_polygon(ctx, poly, &ray)?;
    scratch.skip_point_lights = skip_point_lights;
    let shaded = record_shade(ctx, point, normal, tri, -ray.dir, rng, scratch, d, counts);
    scratch.skip_point_lights = false;
    Some(FilmRec {
        shaded,
        point,
        normal,
        dir: ray.dir,
    })
}

/// Radiance of polygon `poly` seen through a film point recorded as `rec` (`d` traced), and
/// the point's unoccluded fraction of the area lights (`lit_area / light_area`, 0 without
/// area lights; the `shadow` layer's definition in [`crate::raytrace`]).
/// With `lit` (per point light: whether it sees this point's whole section, and the lights)
/// the point lights were not traced: those marked lit add their unshadowed irradiance, the
/// others nothing here (the caller integrates partly lit ones over their lit part).
fn finish_film_point(
    ctx: &RenderContext,
    poly: u32,
    rec: Option<&FilmRec>,
    lit: Option<(&[bool], &PointLights)>,
    d: &Deferred,
    scratch: &mut Scratch,
) -> (DVec3, f64) {
    let Some(rec) = rec else {
        return (DVec3::ZERO, 0.0);
    };
    scratch.reset_lit();
    let mut l = finish_shade(rec.shaded, d, scratch);
    if let Some((mask, lights)) = lit {
        // The exact path is only taken for full shading of reflectors (Square::exact_points).
        let n = rec.normal.normalize_or_zero();
        let n = if n.dot(rec.dir) > 0.0 { -n } else { n };
        let mut e = DVec3::ZERO;
        for (k, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
            if let Some(ep) =
                point_light_irradiance(lights.position[k], lights.intensity[k], rec.point, n)
            {
                e += ep;
            }
        }
        let mat = ctx.scene.polygons[poly as usize].material;
        l += ctx.scene.materials[mat as usize].albedo * (1.0 / std::f64::consts::PI) * e;
    }
    (l, scratch.lit_fraction())
}

/// Polygons of at least this many triangles are looked up in the KD-tree by
/// [`hit_polygon`] first: looping over every triangle of the polygon costs O(n) per
/// quadrature point, and a star of 32 000 vertices as one face took 49 s to render with
/// beams at 256 x 256 (point rays: 1.8 s). Below it, the loop (and its bits) stay.
pub const HIT_POLYGON_KD_MIN_TRIS: u32 = 64;

/// Where `ray` meets polygon `poly`: the point, the geometric normal and the triangle.
/// The region says the ray sees this polygon, so the triangle whose plane the ray meets
/// inside (or, at a triangle border, nearest to inside) is taken. For polygons of
/// [`HIT_POLYGON_KD_MIN_TRIS`] triangles or more, the KD-tree's closest hit along the ray is
/// taken when it lies on the polygon (the same triangle but where the ray meets a border
/// between two, or a fold of a non-planar polygon), and the loop runs only when it does not.
pub(crate) fn hit_polygon(
    ctx: &RenderContext,
    poly: u32,
    ray: &Ray,
) -> Option<(DVec3, DVec3, u32)> {
    let pg = &ctx.scene.polygons[poly as usize];
    if pg.tri_count >= HIT_POLYGON_KD_MIN_TRIS
        && let Some(h) = ctx.kd.intersect(ray, 0.0, f64::INFINITY)
        && ctx.scene.tri_polygon[h.tri as usize] == poly
    {
        let [a, b, c] = ctx.kd.triangle(h.tri);
        let n = (b - a).cross(c - a);
        return Some((onto_plane(ray.origin + ray.dir * h.t, a, n), n, h.tri));
    }
    hit_polygon_loop(ctx, poly, ray)
        .map(|(x, n, t)| (onto_plane(x, ctx.kd.triangle(t)[0], n), n, t))
}

/// `x` moved along `n` into the plane through `a` normal to `n`. A point `origin + s dir`
/// carries rounding of some ulps of the ray's origin, the eye, along the ray; far from the
/// scene (an eye 1e13 away from a unit scene: 2e-3) that puts it off its surface by more than
/// the ray offset, which follows the scene's coordinates (`shading::ray_offset`). In the
/// plane it is off by ulps of the scene's coordinates, as a point-ray hit from barycentrics.
fn onto_plane(x: DVec3, a: DVec3, n: DVec3) -> DVec3 {
    let n2 = n.length_squared();
    let off = n.dot(x - a) / n2;
    if off.is_finite() { x - n * off } else { x }
}

/// [`hit_polygon`] by looping over the polygon's triangles: the nearest triangle the ray
/// meets inside (a folded polygon's ray can pass through two; the farther one is hidden), or
/// when it meets none inside (a border between two, by rounding), the one nearest to inside.
fn hit_polygon_loop(ctx: &RenderContext, poly: u32, ray: &Ray) -> Option<(DVec3, DVec3, u32)> {
    let pg = &ctx.scene.polygons[poly as usize];
    let mut best: Option<(f64, DVec3, DVec3, u32)> = None;
    let mut nearest: Option<(f64, DVec3, DVec3, u32)> = None;
    for t in pg.first_tri..pg.first_tri + pg.tri_count {
        let [a, b, c] = ctx.kd.triangle(t);
        let n = (b - a).cross(c - a);
        let denom = n.dot(ray.dir);
        if denom == 0.0 || !denom.is_finite() {
            continue;
        }
        let s = n.dot(a - ray.origin) / denom;
        if !(s > 0.0 && s.is_finite()) {
            continue;
        }
        let x = ray.origin + ray.dir * s;
        // Smallest barycentric coordinate: >= 0 inside the triangle.
        let n2 = n.length_squared();
        let w0 = (c - b).cross(x - b).dot(n) / n2;
        let w1 = (a - c).cross(x - c).dot(n) / n2;
        let w2 = (b - a).cross(x - a).dot(n) / n2;
        let inside = w0.min(w1).min(w2);
        if inside >= 0.0 && nearest.is_none_or(|(ns, ..)| s < ns) {
            nearest = Some((s, x, n, t));
        }
        if best.is_none_or(|(bi, ..)| inside > bi) {
            best = Some((inside, x, n, t));
        }
    }
    nearest.or(best).map(|(_, x, n, t)| (x, n, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn facet(id: u32, verts: &[[f64; 2]], inv_depth: DVec3) -> Facet {
        Facet {
            id,
            verts: verts.iter().map(|&[x, y]| DVec2::new(x, y)).collect(),
            inv_depth,
            inv_depth_err: DVec3::ZERO,
        }
    }

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> [DVec2; 4] {
        [
            DVec2::new(x0, y0),
            DVec2::new(x1, y0),
            DVec2::new(x1, y1),
            DVec2::new(x0, y1),
        ]
    }

    const Q: DVec3 = DVec3::new(0.0, 0.0, 1.0);

    /// The KD-tree lookup of large polygons finds what the loop over their triangles finds:
    /// on a star of 400 vertices (398 triangles), flat and folded out of its plane (a fold of
    /// 1e-3 of its size along a wave), the same triangle wherever the ray meets a triangle's
    /// plane inside it by a margin, and the same point; near triangle borders (rays through
    /// random points of the star's box) the triangle may differ, but only where the loop's
    /// best triangle is itself on the border (its smallest barycentric coordinate about 0).
    #[test]
    fn large_polygons_are_hit_as_by_the_loop() {
        use crate::scene::{Camera, Material, Scene};
        use crate::shading::RenderOptions;
        for fold in [0.0, 1e-3] {
            let cam = Camera {
                eye: DVec3::new(0.1, 0.2, -3.0),
                target: DVec3::ZERO,
                up: DVec3::Y,
                fov_y_deg: 50.0,
            };
            let mut s = Scene::new(cam, 16, 16);
            let m = s.add_material(Material::default_grey());
            let star: Vec<DVec3> = (0..400)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / 400.0;
                    let r = if k % 2 == 0 { 1.0 } else { 0.6 };
                    DVec3::new(r * a.cos(), r * a.sin(), fold * (7.0 * a).sin())
                })
                .collect();
            let poly = s.add_polygon(&star, m).unwrap();
            assert!(s.polygons[poly as usize].tri_count >= HIT_POLYGON_KD_MIN_TRIS);
            let ctx = RenderContext::new(&s, RenderOptions::default()).unwrap();
            let mut rng = Rng::new(3, 9);
            let (mut same, mut border) = (0, 0);
            for k in 0..20_000 {
                let target = if k % 2 == 0 {
                    // A point well inside a random triangle.
                    let t = (rng.next_f64() * s.triangles.len() as f64) as u32;
                    let [a, b, c] = s.triangle_positions(t);
                    let (u, v) = (0.05 + 0.9 * rng.next_f64(), 0.05 + 0.9 * rng.next_f64());
                    let (u, v) = if u + v > 0.95 {
                        (0.95 - v, 0.95 - u)
                    } else {
                        (u, v)
                    };
                    a + (b - a) * u + (c - a) * v
                } else {
                    DVec3::new(2.0 * rng.next_f64() - 1.0, 2.0 * rng.next_f64() - 1.0, 0.0)
                };
                let ray = Ray {
                    origin: s.camera.eye,
                    dir: target - s.camera.eye,
                };
                let (kd, lp) = (
                    hit_polygon(&ctx, poly, &ray),
                    hit_polygon_loop(&ctx, poly, &ray),
                );
                let (Some((x, n, t)), Some((lx, ln, lt))) = (kd, lp) else {
                    // Both miss (outside the star) or the KD-tree misses where the loop
                    // (which extrapolates to the nearest triangle) does not.
                    assert!(kd.is_none() || k % 2 == 1, "ray {k}: {kd:?} vs {lp:?}");
                    continue;
                };
                if t == lt {
                    same += 1;
                    assert!((x - lx).length() <= 1e-12, "ray {k}: {x} vs {lx}");
                    assert_eq!(n, ln);
                } else {
                    // The loop's own choice is on a border.
                    let [a, b, c] = s.triangle_positions(lt);
                    let w =
                        |p: DVec3, q: DVec3| (q - p).cross(lx - p).dot(ln) / ln.length_squared();
                    let inside = w(b, c).min(w(c, a)).min(w(a, b));
                    assert!(
                        k % 2 == 1 && inside.abs() <= 1e-9,
                        "ray {k}: {t} vs {lt} ({inside})"
                    );
                    border += 1;
                }
            }
            assert!(
                same >= 15_000 && border <= 100,
                "fold {fold}: {same} same, {border} border"
            );
        }
    }

    /// [`covering_facet`] with a fresh shared-edge index.
    fn covers(facets: &[Facet], live: &[u32], c: &[DVec2; 4]) -> Option<u32> {
        covering_facet(facets, live, c, &mut EdgeMates::default())
    }

    /// Brute-force reference: every point of a fine grid over the rectangle (borders
    /// included) lies inside some facet of `facets`.
    fn grid_covered(facets: &[Facet], c: &[DVec2; 4]) -> bool {
        let n = 64;
        (0..=n).all(|a| {
            (0..=n).all(|b| {
                let p = c[0] + (c[2] - c[0]) * DVec2::new(f64::from(a), f64::from(b)) / 64.0;
                facets.iter().any(|f| convex_contains(f, p))
            })
        })
    }

    #[test]
    fn two_triangles_of_a_quad_cover_a_square_their_diagonal_crosses() {
        let fs = vec![
            facet(3, &[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]], Q),
            facet(3, &[[0.0, 0.0], [4.0, 4.0], [0.0, 4.0]], Q),
        ];
        let c = rect(1.0, 1.0, 3.0, 3.0);
        // Neither triangle alone covers it.
        assert!(!c.iter().all(|&p| convex_contains(&fs[0], p)));
        assert!(!c.iter().all(|&p| convex_contains(&fs[1], p)));
        assert!(grid_covered(&fs, &c));
        assert!(covers(&fs, &[0, 1], &c).is_some());
        // The clip of the shared diagonal may round differently in each triangle.
        let fs2 = vec![
            facet(3, &[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0 + 1e-13]], Q),
            facet(3, &[[0.0, 0.0], [4.0, 4.0], [0.0, 4.0]], Q),
        ];
        assert!(covers(&fs2, &[0, 1], &c).is_some());
        // A square whose first corner lies on the diagonal, in the rounding gap between the
        // two copies of it (each triangle's diagonal 1e-15 off the true one, on its own
        // side): neither triangle contains that corner, yet the group covers the square (a
        // full-view quad was partitioned for nothing at one tile corner).
        let fs3 = vec![
            facet(3, &[[4.0, 1e-15], [4.0, 4.0], [0.0, 4.0 + 1e-15]], Q),
            facet(3, &[[0.0, 0.0], [4.0, -1e-15], [0.0, 4.0 - 1e-15]], Q),
        ];
        let c3 = rect(2.0, 2.0, 3.0, 3.0);
        assert!(!fs3.iter().any(|f| convex_contains(f, c3[0])));
        assert!(covers(&fs3, &[0, 1], &c3).is_some());
    }

    #[test]
    fn groups_with_a_gap_a_notch_another_id_or_a_plane_in_front_do_not_cover() {
        let c = rect(1.0, 1.0, 3.0, 3.0);
        // A gap along the diagonal.
        let gap = vec![
            facet(3, &[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]], Q),
            facet(3, &[[0.0, 0.1], [3.9, 4.0], [0.0, 4.0]], Q),
        ];
        assert!(!grid_covered(&gap, &c));
        assert_eq!(covers(&gap, &[0, 1], &c), None);
        // Different ids (two polygons): not one group.
        let ids = vec![
            facet(3, &[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]], Q),
            facet(4, &[[0.0, 0.0], [4.0, 4.0], [0.0, 4.0]], Q),
        ];
        assert_eq!(covers(&ids, &[0, 1], &c), None);
        // An L-shaped polygon whose notch reaches into the square.
        let l = vec![
            facet(3, &[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]], Q),
            facet(3, &[[0.0, 2.0], [2.0, 2.0], [2.0, 4.0], [0.0, 4.0]], Q),
        ];
        let c_l = rect(1.0, 1.0, 3.0, 3.0);
        assert!(!grid_covered(&l, &c_l));
        assert_eq!(covers(&l, &[0, 1], &c_l), None);
        // A quad covered by a group, with another facet in front over part of it.
        let front = vec![
            facet(3, &[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]], Q),
            facet(3, &[[0.0, 0.0], [4.0, 4.0], [0.0, 4.0]], Q),
            facet(5, &[[1.5, 1.5], [2.5, 1.5], [2.0, 2.5]], 2.0 * Q),
        ];
        assert_eq!(covers(&front, &[0, 1, 2], &c), None);
        // The same facet behind the quad: the group covers, in front.
        let behind = vec![front[0].clone(), front[1].clone(), {
            let mut f = front[2].clone();
            f.inv_depth = 0.5 * Q;
            f
        }];
        assert!(matches!(covers(&behind, &[0, 1, 2], &c), Some(0 | 1)));
    }

    /// The shared-edge index finds exactly the mates of the brute-force search over every
    /// pair of edges: triangles over a few base points on cell borders (multiples of the
    /// cell side), each vertex moved by 0, a fraction of the tolerance, just within it or
    /// just beyond it, in two planes and two ids.
    #[test]
    fn edge_mates_are_the_brute_force_mates() {
        let e = tol::BEAM_GROUP_EDGE_PX;
        let mut rng = Rng::for_pixel(5, 0, 0, Purpose::Other);
        let steps = [
            0.0, 0.3, -0.7, 0.999, -0.999, 1.001, -1.001, 1.7, 2.0, -2.0, 2.5,
        ];
        let (mut pairs, mut near_misses) = (0, 0);
        for round in 0..40 {
            let base: Vec<DVec2> = (0..6)
                .map(|_| {
                    let c = |r: &mut Rng| (r.next_f64() * 8.0).floor() * EdgeMates::CELL;
                    DVec2::new(c(&mut rng), c(&mut rng)) + DVec2::splat(100.0 * f64::from(round))
                })
                .collect();
            let pick = |r: &mut Rng| {
                let b = base[(r.next_f64() * 6.0) as usize];
                let mut d = || steps[(r.next_f64() * steps.len() as f64) as usize] * e;
                b + DVec2::new(d(), d())
            };
            let fs: Vec<Facet> = (0..60)
                .map(|_| {
                    let verts = vec![pick(&mut rng), pick(&mut rng), pick(&mut rng)];
                    let id = 1 + (rng.next_f64() * 2.0) as u32;
                    let q = if rng.next_f64() < 0.8 { Q } else { 2.0 * Q };
                    Facet {
                        id,
                        verts,
                        inv_depth: q,
                        inv_depth_err: DVec3::ZERO,
                    }
                })
                .collect();
            let mut mates = EdgeMates::default();
            mates.build(&fs);
            for (k, f) in fs.iter().enumerate() {
                for i in 0..3 {
                    let (a, b) = (f.verts[i], f.verts[(i + 1) % 3]);
                    let want: Vec<u32> = (0..fs.len() as u32)
                        .filter(|&o| {
                            let g = &fs[o as usize];
                            o as usize != k
                                && g.id == f.id
                                && g.inv_depth == f.inv_depth
                                && (0..3).any(|j| same_edge(a, b, g.verts[j], g.verts[(j + 1) % 3]))
                        })
                        .collect();
                    let mut got = mates.of(k as u32, i).to_vec();
                    got.sort_unstable();
                    assert_eq!(got, want, "round {round}, facet {k} edge {i}");
                    pairs += want.len();
                    // pairs of one group whose ends all lie in one base point's
                    // neighbourhood but that are not mates (the test's near misses)
                    near_misses += fs
                        .iter()
                        .enumerate()
                        .filter(|&(o, g)| {
                            o != k
                                && g.id == f.id
                                && !want.contains(&(o as u32))
                                && (0..3).any(|j| {
                                    let (p, q) = (g.verts[j], g.verts[(j + 1) % 3]);
                                    (a - q).length() < 3.0 * e && (b - p).length() < 3.0 * e
                                })
                        })
                        .count();
                }
            }
        }
        // Both outcomes must be exercised.
        assert!(
            pairs > 200 && near_misses > 200,
            "{pairs} mates, {near_misses} near misses"
        );
    }

    #[test]
    fn group_cover_is_sound_on_random_fans() {
        // Fan triangulations of random convex polygons (one id, one plane) and random
        // rectangles: whenever the group is said to cover, the brute-force grid agrees.
        let mut rng = Rng::for_pixel(11, 0, 0, Purpose::Other);
        let (mut said, mut by_group, mut tried) = (0, 0, 0);
        for _ in 0..400 {
            let n = 3 + (rng.next_f64() * 6.0) as usize;
            let centre = DVec2::new(8.0, 8.0);
            let mut ang: Vec<f64> = (0..n)
                .map(|_| rng.next_f64() * std::f64::consts::TAU)
                .collect();
            ang.sort_by(f64::total_cmp);
            let r = 3.0 + rng.next_f64() * 4.0;
            let poly: Vec<DVec2> = ang
                .iter()
                .map(|&a| centre + DVec2::new(a.cos(), a.sin()) * r)
                .collect();
            let fs: Vec<Facet> = (1..n - 1)
                .map(|k| Facet {
                    id: 1,
                    verts: vec![poly[0], poly[k], poly[k + 1]],
                    inv_depth: Q,
                    inv_depth_err: DVec3::ZERO,
                })
                .collect();
            let live: Vec<u32> = (0..fs.len() as u32).collect();
            let p0 = DVec2::new(rng.next_f64(), rng.next_f64()) * 12.0 + 2.0;
            let s = 0.25 + rng.next_f64() * 3.0;
            let c = rect(p0.x, p0.y, p0.x + s, p0.y + s);
            tried += 1;
            if covers(&fs, &live, &c).is_some() {
                said += 1;
                assert!(grid_covered(&fs, &c), "{poly:?} {c:?}");
                if !fs.iter().any(|f| c.iter().all(|&p| convex_contains(f, p))) {
                    by_group += 1;
                }
            }
        }
        // The test must exercise the covering case (and not only the refusals).
        assert!(said > tried / 20, "{said} of {tried}");
        assert!(
            by_group > 0,
            "no rectangle covered only by a group ({said} of {tried})"
        );
    }
}
