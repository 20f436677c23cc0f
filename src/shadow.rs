//! Exact soft shadows: shadow beams from shading points to area lights through the KD-tree.
//!
//! For a shading point `p` (unit normal `n`) and an area light polygon, [`exact_area_light`]
//! gathers the triangles that may block some ray from `p` to the light and hands them to
//! [`beams::occlusion::Occlusion::visible_light`], which computes the visible part of the light
//! and its exact cosine-weighted solid angle. The irradiance is `radiance * cos_integral`.
//!
//! # Coherence
//! Gathering walks the KD-tree once per **coarse coherence cell**, not once per point: space
//! is cut into cubes of side [`CELL_REL`] times the scene's diagonal, grouped by
//! [`COARSE_CELLS`]^3 into coarse cells. The first point of a coarse cell (per light)
//! gathers, with the [`HullCuller`], every triangle that meets the convex hull of the coarse
//! cell and the light, which holds every segment from any point of the cell to any point of
//! the light. The first point of a (fine) cell filters that list by each triangle's box
//! against the fine cell's hull (or walks the KD-tree itself when the coarse list is longer
//! than [`COARSE_MAX_TRIS`]) and turns it into [`Occluders`]: convex planar scene polygons
//! whole, other polygons as triangles. Later points of the cell reuse that list from a small
//! cache (per worker, emptied at each image tile by [`ShadowScratch::forget_cells`]) and only
//! cull each listed polygon by its vertices against their own shadow pyramid ([`TriCuller`]).
//! A point whose pyramid keeps no candidate skips the occlusion (Lambert of the clipped
//! light). The cells of a point depend only on the point, so results
//! do not depend on the order of points or on the thread count. The shadow beam towards each
//! light is built once per worker and light ([`Beam::set_apex`] moves its apex per point).
//!
//! The light polygon itself and the receiver's own polygon are never occluders, except that
//! the triangles of a folded light (not planar, [`crate::shading::LightInfo::Area`]), which
//! are its pieces, occlude each other.
//!
//! # Closed meshes
//! A ray from a point outside a closed mesh (a solid) that meets the mesh meets it first where
//! it enters, through a facet facing the point; so the facets facing away from the point
//! block nothing that the facing ones do not, and the union of the occluders' projections is
//! the same without them. [`Solids`] finds the closed meshes of a scene (every edge shared
//! by exactly two triangles in opposite directions, a non-zero signed volume that tells
//! outward from inward winding); for a point outside a solid's bounding box by more than the
//! ray offset, and not on the solid itself, step 3 drops that solid's facets that certainly
//! face away ([`beams::poly::certainly_behind`], [`Solids::faces_away`]).
//! Half the facets of a tessellated solid go, and with them the overlaps of its front and back
//! halves in projection, which dominated the occlusion's cost (see README, "Exact soft
//! shadows"). A point in a solid's box keeps every facet. The argument needs the mesh not
//! to pass through itself in a way that makes it wind negatively around the light's end of a
//! segment; separate meshes may interpenetrate freely.

use crate::gather::Gather;
use crate::scene::Scene;
use crate::shading::{LightInfo, RayCounts, RenderContext};
use beams::beam::Beam;
use beams::cull::{BeamCuller, Cull};
use beams::irradiance::emitter_faces;
use beams::occlusion::{Occlusion, OcclusionPath};
use beams::{Aabb, PartitionError, tol};
use glam::{DVec2, DVec3};

/// Side of a coherence cell relative to the scene's bounding-box diagonal. Smaller cells give
/// tighter candidate lists (fewer per-point box tests), larger ones fewer KD walks; 1/64 of
/// the diagonal is a few pixels' footprint of a 512-pixel Cornell-box image, so a tile's
/// points fall in a handful of cells.
pub const CELL_REL: f64 = 1.0 / 64.0;

/// Slots of the per-worker candidate-list cache (direct mapped by cell and light).
pub const CACHE_SLOTS: usize = 64;

/// A coarse coherence cell is this many cells on a side. Its candidate list comes from one KD
/// walk and is filtered per (fine) cell by the triangles' boxes, so points far apart (a sparse
/// set of pixels, the first points of many cells) share KD walks: 8 cells are a few tens of
/// pixels of a 512-pixel Cornell-box image.
pub const COARSE_CELLS: i64 = 8;

/// Slots of the coarse-cell cache (direct mapped, as [`CACHE_SLOTS`]).
pub const COARSE_SLOTS: usize = 16;

/// A coarse list longer than this is not filtered (a fine cell then walks the KD-tree
/// itself): filtering costs a box test per listed triangle, a walk about one per visited node
/// plus its leaves, so past a few hundred triangles the walk is cheaper.
pub const COARSE_MAX_TRIS: usize = 256;

/// The exact contribution of one area light at one point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExactLight {
    /// Cosine-weighted solid angle of the visible part of the light (irradiance per unit
    /// radiance).
    pub cos_integral: f64,
    /// Area of the light that the point sees: above its horizon, on the light's emitting side,
    /// unblocked (0 when the point is behind the light).
    pub visible_area: f64,
}

/// The closed meshes (solids) of a scene, for dropping the facets that face away from a
/// shading point (module doc, "Closed meshes").
#[derive(Clone, Debug, Default)]
pub struct Solids {
    /// Per scene polygon, its solid (`u32::MAX`: none).
    of_polygon: Vec<u32>,
    /// Per solid, its bounding box and whether its winding faces out (positive volume).
    solids: Vec<(Aabb, bool)>,
}

impl Solids {
    /// No solids (every facet is kept).
    pub fn none() -> Solids {
        Solids::default()
    }

    /// The scene's solids: the connected sets of triangles (joined by shared edges, by vertex
    /// index) in which every directed edge `a -> b` has exactly one partner `b -> a` and no
    /// twin, with a signed volume clearly away from zero ([`tol::SOLID_VOLUME_REL`]; a
    /// two-sided sheet, a closed mesh of no volume, is not a solid). Whole polygons only: a
    /// polygon whose triangles are not all in one solid belongs to none.
    pub fn of(scene: &Scene) -> Solids {
        let tris = &scene.triangles;
        let nt = tris.len();
        // Directed edges (min, max, forward?, triangle), sorted to find each edge's users.
        let mut e: Vec<(u32, u32, bool, u32)> = Vec::with_capacity(3 * nt);
        for (t, tri) in tris.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                e.push((a.min(b), a.max(b), a < b, t as u32));
            }
        }
        e.sort_unstable();
        // Union-find over triangles; a triangle with an unmatched edge spoils its set.
        let mut parent: Vec<u32> = (0..nt as u32).collect();
        fn find(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        let mut open = vec![false; nt];
        let mut i = 0;
        while i < e.len() {
            let mut j = i + 1;
            while j < e.len() && (e[j].0, e[j].1) == (e[i].0, e[i].1) {
                j += 1;
            }
            let matched = j - i == 2 && e[i].2 != e[i + 1].2 && e[i].0 != e[i].1;
            if matched {
                let (x, y) = (find(&mut parent, e[i].3), find(&mut parent, e[i + 1].3));
                parent[x as usize] = y;
            } else {
                for k in &e[i..j] {
                    open[k.3 as usize] = true;
                }
            }
            i = j;
        }
        // Per root: open?, box, signed volume (six times; about the box's centre, so that a
        // mesh far from the origin does not cancel it away).
        let mut spoiled = vec![false; nt];
        let mut volume = vec![0.0f64; nt];
        let mut boxes = vec![Aabb::EMPTY; nt];
        for (t, &o) in open.iter().enumerate() {
            let r = find(&mut parent, t as u32) as usize;
            spoiled[r] |= o;
            boxes[r] = boxes[r].union(Aabb::from_points(&scene.triangle_positions(t as u32)));
        }
        // The same sum with every product in absolute value, to tell a volume from rounding.
        let mut permanent = vec![0.0f64; nt];
        for t in 0..nt {
            let r = find(&mut parent, t as u32) as usize;
            let o = boxes[r].center();
            let [a, b, c] = scene.triangle_positions(t as u32).map(|v| v - o);
            volume[r] += a.dot(b.cross(c));
            let (a, b, c) = (a.abs(), b.abs(), c.abs());
            permanent[r] += a.x * (b.y * c.z + b.z * c.y)
                + a.y * (b.z * c.x + b.x * c.z)
                + a.z * (b.x * c.y + b.y * c.x);
        }
        let mut id_of_root = vec![u32::MAX; nt];
        let mut solids = Vec::new();
        for r in 0..nt {
            if find(&mut parent, r as u32) as usize == r
                && !spoiled[r]
                && volume[r].is_finite()
                && volume[r].abs() > tol::SOLID_VOLUME_REL * permanent[r]
            {
                id_of_root[r] = solids.len() as u32;
                solids.push((boxes[r], volume[r] > 0.0));
            }
        }
        let mut of_polygon = vec![u32::MAX; scene.polygons.len()];
        for (k, poly) in scene.polygons.iter().enumerate() {
            let ts = poly.first_tri..poly.first_tri + poly.tri_count;
            let mut id = None;
            for t in ts {
                let s = id_of_root[find(&mut parent, t) as usize];
                if s == u32::MAX || id.is_some_and(|i| i != s) {
                    id = Some(u32::MAX);
                    break;
                }
                id = Some(s);
            }
            of_polygon[k] = id.unwrap_or(u32::MAX);
        }
        Solids { of_polygon, solids }
    }

    /// The number of solids found.
    pub fn len(&self) -> usize {
        self.solids.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.solids.is_empty()
    }

    /// Whether facet `verts` (a triangle, or a convex planar polygon, of scene polygon
    /// `poly`) surely blocks nothing from `p` that the rest of its solid does not: `p` lies
    /// outside its solid's box by more than `margin` on some axis, the receiver's own polygon
    /// `skip` is not in that solid, and `p` lies certainly behind every fan triangle of the
    /// facet (behind for the solid's winding).
    ///
    /// The argument (module doc) needs every crossing of the solid by a shadow segment to be
    /// counted. Two kinds are not: the receiver's own polygon, which never occludes (a point
    /// on a closed room's floor, rounded a few ulps out of the room's box, saw a light outside
    /// through the ceiling once the ceiling faced away: an independent review's find), and
    /// facets within the ray offset of the point (clipped or edge-on). Hence the two
    /// conditions: the caller passes its ray offset as `margin`.
    pub fn faces_away(
        &self,
        poly: u32,
        verts: &[DVec3],
        p: DVec3,
        skip: Option<u32>,
        margin: f64,
    ) -> bool {
        let Some(&id) = self.of_polygon.get(poly as usize) else {
            return false;
        };
        let Some(&(b, outward)) = self.solids.get(id as usize) else {
            return false;
        };
        if skip.is_some_and(|q| self.of_polygon.get(q as usize) == Some(&id)) {
            return false;
        }
        let outside = (0..3).any(|k| p[k] < b.min[k] - margin || p[k] > b.max[k] + margin);
        if !outside || verts.len() < 3 {
            return false;
        }
        (1..verts.len() - 1).all(|k| {
            let (a, u, v) = (verts[0], verts[k], verts[k + 1]);
            if outward {
                beams::poly::certainly_behind(a, u, v, p)
            } else {
                beams::poly::certainly_behind(a, v, u, p)
            }
        })
    }
}

/// One cached candidate list: the occluders meeting the hull of a cell and a light, as
/// [`Occluders`].
#[derive(Clone, Debug, Default)]
struct Slot {
    key: Option<(u32, [i64; 3])>,
    occ: Occluders,
}

/// A list of occluder polygons, flat: `(scene polygon, start, end)` into `verts`. A scene
/// polygon that is convex and planar and has a triangle in the list appears once, whole (its
/// triangles' union, with no internal diagonals: fewer and larger occluders for the
/// occlusion); any other polygon appears as its listed triangles.
#[derive(Clone, Debug, Default)]
pub struct Occluders {
    pub items: Vec<(u32, u32, u32)>,
    pub verts: Vec<DVec3>,
    sorted: Vec<u32>,
    flat: Vec<glam::DVec2>,
}

impl Occluders {
    /// Build from triangle indices of `ctx`'s scene (KD-tree triangle numbering). Using a
    /// whole polygon where only some of its triangles are listed is exact: the parts not
    /// listed cannot block (they lie outside the region the list was gathered for).
    pub fn build(&mut self, ctx: &RenderContext, tris: &[u32], convex: &mut Vec<u8>) {
        let scene = &*ctx.scene;
        self.items.clear();
        self.verts.clear();
        self.sorted.clear();
        // one allocation each for a fresh list (triangles give at most 3 vertices each)
        self.items.reserve(tris.len());
        self.verts.reserve(3 * tris.len());
        self.sorted.reserve(tris.len());
        self.sorted.extend_from_slice(tris);
        // Triangles of one polygon are numbered contiguously: sorting groups them.
        self.sorted.sort_unstable();
        self.sorted.dedup();
        let mut i = 0;
        while i < self.sorted.len() {
            let t = self.sorted[i];
            let poly = scene.tri_polygon[t as usize];
            let mut j = i + 1;
            while j < self.sorted.len() && scene.tri_polygon[self.sorted[j] as usize] == poly {
                j += 1;
            }
            let start = self.verts.len() as u32;
            let merge = scene.polygons[poly as usize].tri_count > 1 && {
                if convex.len() < scene.polygons.len() {
                    convex.resize(scene.polygons.len(), 0);
                }
                let c = &mut convex[poly as usize];
                if *c == 0 {
                    *c = if self.convex_planar(ctx, poly) { 1 } else { 2 };
                }
                *c == 1
            };
            if merge {
                self.verts.extend(scene.polygon_positions(poly));
                self.items.push((poly, start, self.verts.len() as u32));
            } else {
                for &t in &self.sorted[i..j] {
                    let s = self.verts.len() as u32;
                    self.verts.extend_from_slice(&ctx.kd.triangle(t));
                    self.items.push((poly, s, self.verts.len() as u32));
                }
            }
            i = j;
        }
    }

    /// Whether scene polygon `poly` is planar (every vertex within
    /// [`tol::SHADOW_MERGE_PLANAR_REL`] of its extent off its plane) and convex in it.
    fn convex_planar(&mut self, ctx: &RenderContext, poly: u32) -> bool {
        let scene = &*ctx.scene;
        let nrm = scene.polygons[poly as usize].normal;
        let mut it = scene.polygon_positions(poly);
        let Some(o) = it.next() else {
            return false;
        };
        if !(nrm.is_finite() && nrm != DVec3::ZERO) {
            return false;
        }
        let (u, mut v) = nrm.any_orthonormal_pair();
        if u.cross(v).dot(nrm) < 0.0 {
            v = -v;
        }
        self.flat.clear();
        self.flat.push(glam::DVec2::ZERO);
        let (mut ext, mut off) = (0.0f64, 0.0f64);
        for x in it {
            let d = x - o;
            ext = ext.max(d.abs().max_element());
            off = off.max(nrm.dot(d).abs());
            self.flat.push(glam::DVec2::new(d.dot(u), d.dot(v)));
        }
        // (u, v, nrm) is right-handed, so a counter-clockwise polygon about nrm is CCW here.
        off <= tol::SHADOW_MERGE_PLANAR_REL * ext && beams::poly::is_convex_ccw(&self.flat)
    }
}

/// Per-worker scratch of [`exact_area_light`]: the occlusion engine, the KD gather mailbox,
/// the candidate cache and vertex buffers.
#[derive(Default)]
pub struct ShadowScratch {
    occ: Occlusion,
    gather: Gather,
    slots: Vec<Slot>,
    cand: Vec<(u32, u32)>,
    direct: Occluders,
    tri_culler: TriCuller,
    /// One per light index.
    light_cache: Vec<LightCache>,
    /// A folded light's own triangles that may block the current piece (indices into
    /// [`LightCache::tris`]).
    cand_self: Vec<u32>,
    /// Per scene polygon: 0 not yet known, 1 convex and planar, 2 not (see [`Occluders`]).
    convex: Vec<u8>,
    hull: HullCuller,
    pts: Vec<DVec3>,
    coarse: Vec<CoarseSlot>,
    fine: Vec<u32>,
}

impl ShadowScratch {
    /// Forgets the cached cell lists (their buffers are kept). Renderers call this at the
    /// start of every tile, so what is gathered, and the `shadow gathers` count, depend on
    /// the tile alone and not on which worker rendered which tiles before (the lists are
    /// the same either way; only the count would vary with the thread count).
    pub fn forget_cells(&mut self) {
        for s in &mut self.slots {
            s.key = None;
        }
        for c in &mut self.coarse {
            c.key = None;
        }
    }
}

/// One cached coarse-cell list: the triangles (KD numbering) meeting the hull of a coarse
/// cell and a light.
#[derive(Clone, Debug, Default)]
struct CoarseSlot {
    key: Option<(u32, [i64; 3])>,
    tris: Vec<u32>,
}

/// The hull culler of `cell` and `light` into `hull` (`pts` is scratch).
fn hull_of_cell(
    hull: &mut HullCuller,
    pts: &mut Vec<DVec3>,
    root: Aabb,
    cell: Aabb,
    light: &[DVec3],
    outline: &[DVec3],
) {
    pts.clear();
    pts.extend_from_slice(&cell.corners());
    pts.extend_from_slice(light);
    let scale = root
        .min
        .abs()
        .max(root.max.abs())
        .max(cell.min.abs())
        .max(cell.max.abs())
        .max_element();
    hull.reset(pts, outline, cell.center(), scale);
}

/// Lights with more vertices than this get a coarse outline for the coherence culler's side
/// axes ([`light_outline`]): the culler's cost per KD node and its set-up grow with the
/// number of axes (a 256-gon light spent half its render time there).
const OUTLINE_MAX_VERTICES: usize = 8;

/// The polygon whose edges give the coherence culler its side axes: the light itself when it
/// has at most [`OUTLINE_MAX_VERTICES`] vertices, else the octagon bounding the light's
/// vertices in its plane (support lines in eight directions, 45 degrees apart, about the
/// centroid `c`, normal `n`). Any axes keep the culler conservative, since the hull's
/// extent along each is measured on the light's own vertices; these only need to be tight.
fn light_outline(verts: &[DVec3], c: DVec3, n: DVec3) -> Vec<DVec3> {
    let nn = n.normalize_or_zero();
    if verts.len() <= OUTLINE_MAX_VERTICES || nn == DVec3::ZERO {
        return verts.to_vec();
    }
    let (u, v) = nn.any_orthonormal_pair();
    let dirs: Vec<glam::DVec2> = (0..8)
        .map(|j| {
            let (s, c) = (std::f64::consts::FRAC_PI_4 * f64::from(j)).sin_cos();
            glam::DVec2::new(c, s)
        })
        .collect();
    let support: Vec<f64> = dirs
        .iter()
        .map(|d| {
            verts
                .iter()
                .map(|&x| d.x * u.dot(x - c) + d.y * v.dot(x - c))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    // Corner j: where the support lines of directions j and j + 1 meet (45 degrees apart:
    // the 2x2 system has determinant sin 45).
    (0..8)
        .map(|j| {
            let k = (j + 1) % 8;
            let (a, b) = (dirs[j], dirs[k]);
            let det = a.x * b.y - a.y * b.x;
            let x = (support[j] * b.y - support[k] * a.y) / det;
            let y = (a.x * support[k] - b.x * support[j]) / det;
            c + u * x + v * y
        })
        .collect()
}

/// The last light polygon met: its vertices, centroid and Newell normal, and its convex
/// pieces with their shadow beams (whose frame and section depend on the light only; each
/// point moves the apex).
#[derive(Default)]
struct LightCache {
    polygon: Option<u32>,
    verts: Vec<DVec3>,
    centroid: DVec3,
    normal: DVec3,
    /// A shadow beam's section must be convex: a convex light is its one piece; a concave
    /// (simple) one is split into convex pieces ([`crate::triangulate::convex_pieces`]) whose
    /// exact values add up; a self-crossing light has none and is sampled (counted as a
    /// fallback). A folded light ([`crate::shading::LightInfo::Area`]'s `folded`) is its
    /// scene triangles, each in its own plane.
    pieces: Vec<LightPiece>,
    /// Whether the light is folded: then each piece emits to its own front, and the light's
    /// other triangles may shadow it.
    folded: bool,
    /// A folded light's pieces, as occluders of its other pieces (empty when not folded).
    folds: FoldOccluders,
    /// The coherence culler's outline of the light ([`light_outline`]).
    outline: Vec<DVec3>,
}

/// A convex piece of an area light and the cached shadow beam towards it.
struct LightPiece {
    verts: Vec<DVec3>,
    centroid: DVec3,
    normal: DVec3,
    beam: Option<Beam>,
}

impl LightPiece {
    fn new(verts: Vec<DVec3>) -> LightPiece {
        let centroid = verts.iter().copied().sum::<DVec3>() / verts.len().max(1) as f64;
        let normal = beams::poly::newell_normal(&verts);
        LightPiece {
            verts,
            centroid,
            normal,
            beam: None,
        }
    }

    /// Whether a shadow beam can take the piece as its section: built from a point off the
    /// piece's plane (by the light's size `size`, along its normal); `towards_polygon` refuses
    /// non-convex or degenerate sections.
    fn takes_a_beam(&self, size: f64) -> bool {
        let off = self.centroid + self.normal.normalize_or_zero() * size;
        Beam::towards_polygon(off, &self.verts).is_some()
    }
}

/// The convex pieces of the light polygon `verts` (centroid `c`): for a folded light
/// (`folded`: its scene triangles, those the sampler draws from) those triangles; else itself
/// when convex, else its split into convex pieces ([`crate::triangulate::convex_pieces`]),
/// else its triangles; none when it cannot be split (not partitioned, degenerate) or a
/// triangle is refused as a beam's section.
///
/// A folded light is not flattened: each triangle keeps its own plane and normal, as in
/// sampling. (Before, the whole folded light, or its merged convex pieces, passed as a
/// beam's section, which projects it onto one plane: a quad folded by 0.3 of its side gave
/// the flat square's light, 6 % low, and a fully lit point read 0.92 in the `shadow` layer;
/// an independent review.)
///
/// The triangles of a planar light are for a light a little off planar: a merged piece's
/// corner that is straight to rounding (a pentagram's outline has collinear vertices) can
/// turn reflex in the piece's own plane by the noise, and the beam refuses the piece; a
/// triangle is always planar and convex. (Before, every point of such a light was sampled: an
/// independent review found it for f32-like noise of 1e-7 of the light's size.)
fn light_pieces(verts: &[DVec3], c: DVec3, folded: Option<&[[DVec3; 3]]>) -> Vec<LightPiece> {
    let size = verts.iter().map(|v| (*v - c).length()).fold(0.0, f64::max);
    if let Some(tris) = folded {
        return triangle_pieces(tris.iter().map(|t| t.to_vec()), size);
    }
    let whole = LightPiece::new(verts.to_vec());
    if whole.takes_a_beam(size) {
        return vec![whole];
    }
    let Some(split) = crate::triangulate::convex_pieces(verts) else {
        return Vec::new();
    };
    let pieces: Vec<LightPiece> = split.into_iter().map(LightPiece::new).collect();
    if pieces.iter().all(|p| p.takes_a_beam(size)) {
        return pieces;
    }
    let Some(t) = crate::triangulate::triangulate(verts).filter(|t| t.simple || t.partition) else {
        return Vec::new();
    };
    let tris = t
        .tris
        .iter()
        .map(|tri| tri.iter().map(|&i| t.corner(verts, i)).collect());
    triangle_pieces(tris, size)
}

/// The triangles `tris` of a light of size `size` as pieces: none when one is refused as a
/// beam's section although not degenerate; a degenerate one (area below
/// `DEGENERATE_AREA_REL` of the size squared) emits nothing worth a beam and is left out.
fn triangle_pieces(tris: impl Iterator<Item = Vec<DVec3>>, size: f64) -> Vec<LightPiece> {
    let mut out = Vec::new();
    for tri in tris {
        let piece = LightPiece::new(tri);
        if piece.takes_a_beam(size) {
            out.push(piece);
        } else if !beams::poly::not_above(
            piece.normal.length(),
            beams::tol::DEGENERATE_AREA_REL * size * size,
        ) {
            return Vec::new();
        }
    }
    out
}

/// The fold grid has at most this many cells on a side ([`FoldOccluders`]): about the square
/// root of the light's triangle count, so that a cell holds a few triangles.
const FOLD_GRID_MAX_SIDE: usize = 64;

/// A folded light's triangles as occluders of each other, with a grid over the light's
/// (Newell) plane to find those that may block a segment from a point to one of them: such a
/// blocker lies in the light's slab (the heights of its vertices along the normal), so it
/// meets the part of the segments' pyramid inside the slab, whose outline in the plane is
/// bounded by the triangle's vertices and the points where the segments from them to the
/// point leave the slab. (Testing every triangle against every other costs n^2 per point;
/// the grid keeps the few near each piece. Not benchmarked: no criterion figure.)
#[derive(Default)]
struct FoldOccluders {
    tris: Vec<[DVec3; 3]>,
    /// The light's frame: centroid, unit normal, in-plane axes.
    c: DVec3,
    n: DVec3,
    u: DVec3,
    v: DVec3,
    /// The slab: lowest and highest vertex height along `n` (from `c`).
    low: f64,
    high: f64,
    /// The grid over the triangles' boxes in (u, v): origin, cell size, cells per side.
    origin: DVec2,
    cell: DVec2,
    side: usize,
    /// Per cell `k`, its triangles: `items[start[k]..start[k + 1]]`.
    start: Vec<u32>,
    items: Vec<u32>,
}

impl FoldOccluders {
    fn new(tris: Vec<[DVec3; 3]>, c: DVec3, normal: DVec3) -> FoldOccluders {
        let n = normal.normalize_or_zero();
        let (u, v) = n.any_orthonormal_pair();
        let mut f = FoldOccluders {
            c,
            n,
            u,
            v,
            low: f64::INFINITY,
            high: f64::NEG_INFINITY,
            origin: DVec2::splat(f64::INFINITY),
            side: ((tris.len() as f64).sqrt().ceil() as usize).clamp(1, FOLD_GRID_MAX_SIDE),
            ..FoldOccluders::default()
        };
        let mut top = DVec2::splat(f64::NEG_INFINITY);
        for &x in tris.iter().flatten() {
            let (q, h) = (f.flat(x), n.dot(x - c));
            f.origin = f.origin.min(q);
            top = top.max(q);
            f.low = f.low.min(h);
            f.high = f.high.max(h);
        }
        f.cell = ((top - f.origin) / f.side as f64).max(DVec2::splat(f64::MIN_POSITIVE));
        // Counting sort of the triangles into the cells their boxes meet.
        let boxes: Vec<_> = tris
            .iter()
            .map(|t| f.cells_of(t.iter().copied(), 0.0))
            .collect();
        let mut start = vec![0u32; f.side * f.side + 1];
        for &(x0, x1, y0, y1) in boxes.iter().flatten() {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    start[y * f.side + x + 1] += 1;
                }
            }
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut next = start.clone();
        let mut items = vec![0u32; start[start.len() - 1] as usize];
        for (j, b) in boxes.iter().enumerate() {
            let Some((x0, x1, y0, y1)) = *b else {
                continue;
            };
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let k = y * f.side + x;
                    items[next[k] as usize] = j as u32;
                    next[k] += 1;
                }
            }
        }
        (f.start, f.items, f.tris) = (start, items, tris);
        f
    }

    fn flat(&self, x: DVec3) -> DVec2 {
        DVec2::new(self.u.dot(x - self.c), self.v.dot(x - self.c))
    }

    /// The range of cells (x0, x1, y0, y1) that the (u, v) box of `pts`, padded by `pad`,
    /// meets; `None` when it misses the grid; every cell when it cannot be told (not finite).
    fn cells_of(
        &self,
        pts: impl Iterator<Item = DVec3>,
        pad: f64,
    ) -> Option<(usize, usize, usize, usize)> {
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for x in pts {
            let q = self.flat(x);
            lo = lo.min(q);
            hi = hi.max(q);
        }
        let s = (self.side - 1) as f64;
        let a = ((lo - DVec2::splat(pad) - self.origin) / self.cell).floor();
        let b = ((hi + DVec2::splat(pad) - self.origin) / self.cell).floor();
        if !(a.is_finite() && b.is_finite()) {
            return Some((0, self.side - 1, 0, self.side - 1));
        }
        if b.x < 0.0 || b.y < 0.0 || a.x > s || a.y > s {
            return None;
        }
        let (a, b) = (
            a.clamp(DVec2::ZERO, DVec2::splat(s)),
            b.min(DVec2::splat(s)),
        );
        Some((a.x as usize, b.x as usize, a.y as usize, b.y as usize))
    }

    /// Sets `out` to the triangles other than `skip` that may meet a segment from `p` to
    /// triangle `skip` (`piece`, its vertices), sorted. `slack` bounds the rounding of
    /// heights and (u, v) coordinates (the per-point culler's); the slab is widened by it, so
    /// that the rounded points where the segments leave it lie beyond the true ones.
    fn near(&self, p: DVec3, piece: &[DVec3], skip: usize, slack: f64, out: &mut Vec<u32>) {
        out.clear();
        if self.tris.len() < 2 {
            return;
        }
        let hp = self.n.dot(p - self.c);
        let (low, high) = (self.low - slack, self.high + slack);
        let exits = piece.iter().map(|&a| {
            let ha = self.n.dot(a - self.c);
            let t = if hp > high {
                (high - ha) / (hp - ha)
            } else if hp < low {
                (low - ha) / (hp - ha)
            } else {
                1.0
            };
            let t = if t.is_finite() {
                t.clamp(0.0, 1.0)
            } else {
                1.0
            };
            a + (p - a) * t
        });
        let Some((x0, x1, y0, y1)) = self.cells_of(piece.iter().copied().chain(exits), slack)
        else {
            return;
        };
        for y in y0..=y1 {
            for x in x0..=x1 {
                let k = y * self.side + x;
                let cell = &self.items[self.start[k] as usize..self.start[k + 1] as usize];
                out.extend(cell.iter().filter(|&&j| j as usize != skip));
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

/// Per-point culler of candidate triangles by their vertices: a triangle cannot block any
/// ray from the point to the part of the light above its horizon when all three vertices lie
/// strictly outside one of the half-spaces that hold every such ray: the shadow pyramid's
/// side planes (through the point and one light edge), the light's plane (the point's side)
/// and the point's tangent plane. Tighter than testing the triangle's box and far cheaper to
/// build than a [`BeamCuller`].
#[derive(Clone, Debug, Default)]
pub struct TriCuller {
    /// (normal, threshold); a vertex `x` is outside when `normal . x < threshold`, the
    /// threshold being `normal . point - slack`.
    planes: Vec<(DVec3, f64)>,
}

impl TriCuller {
    /// Build for the point `p` (unit normal `n`) and the convex light polygon `light`;
    /// `scale` bounds every coordinate magnitude of the points tested, of `p` and of the light
    /// (the slack of each plane is [`tol::SHADOW_TRI_SLACK_SCENE_REL`] times `|normal|_1`
    /// times `scale`). Planes whose orientation cannot be decided (degenerate edges, `p` in
    /// the light's plane) are left out, which only makes the culler keep more.
    pub fn reset(&mut self, p: DVec3, n: DVec3, light: &[DVec3], scale: f64) {
        let m = light.len().max(1);
        let c = light.iter().copied().sum::<DVec3>() / m as f64;
        let nl = beams::poly::newell_normal(light);
        self.reset_with(p, n, light, c, nl, scale);
    }

    /// [`TriCuller::reset`] with the light's centroid `c` (mean of its vertices) and Newell
    /// normal `nl` already known.
    pub fn reset_with(
        &mut self,
        p: DVec3,
        n: DVec3,
        light: &[DVec3],
        c: DVec3,
        nl: DVec3,
        scale: f64,
    ) {
        self.planes.clear();
        let m = light.len();
        if m < 3 || !(scale.is_finite() && scale >= 0.0) {
            return;
        }
        let mut push = |nrm: DVec3, o: DVec3| {
            if nrm.is_finite() && nrm != DVec3::ZERO {
                let slack = tol::SHADOW_TRI_SLACK_SCENE_REL * nrm.abs().element_sum() * scale;
                self.planes.push((nrm, nrm.dot(o) - slack));
            }
        };
        // Step 1: side planes through p and each light edge, oriented towards the centroid.
        for i in 0..m {
            let (a, b) = (light[i], light[(i + 1) % m]);
            let nrm = (a - p).cross(b - p);
            let side = nrm.dot(c - p);
            if side > 0.0 {
                push(nrm, p);
            } else if side < 0.0 {
                push(-nrm, p);
            }
        }
        // Step 2: the light's plane, p's side inside.
        let side = nl.dot(p - c);
        if side > 0.0 {
            push(nl, c);
        } else if side < 0.0 {
            push(-nl, c);
        }
        // Step 3: the tangent plane.
        push(n, p);
    }

    /// `true` when the triangle surely misses every ray the culler stands for.
    #[inline]
    pub fn rejects(&self, tri: &[DVec3; 3]) -> bool {
        self.planes
            .iter()
            .any(|&(nrm, t)| nrm.dot(tri[0]) < t && nrm.dot(tri[1]) < t && nrm.dot(tri[2]) < t)
    }

    /// [`TriCuller::rejects`] for a convex polygon (all its vertices outside one plane).
    #[inline]
    pub fn rejects_polygon(&self, poly: &[DVec3]) -> bool {
        self.planes
            .iter()
            .any(|&(nrm, t)| poly.iter().all(|&x| nrm.dot(x) < t))
    }
}

/// Conservative culler of the convex hull of a point set (a cell's corners and a light's
/// vertices) by separating axes: the coordinate axes, the light's normal, and the side-plane
/// normals of the beam from the cell's centre to the light. A box is `Outside` only when its
/// projection on one of these axes misses the hull's projection (with slack
/// [`tol::SHADOW_HULL_SLACK_REL`]), so it never rejects a box that meets the hull.
#[derive(Clone, Debug, Default)]
pub struct HullCuller {
    /// (axis, |axis|, lowest projection of the hull minus slack, highest plus slack).
    axes: Vec<(DVec3, DVec3, f64, f64)>,
}

impl HullCuller {
    /// The culler of `conv(points)`; `light` supplies the extra axes (`centre` = the apex of
    /// the beam whose side planes are used); `scale` bounds every coordinate magnitude met.
    pub fn new(points: &[DVec3], light: &[DVec3], centre: DVec3, scale: f64) -> HullCuller {
        let mut h = HullCuller::default();
        h.reset(points, light, centre, scale);
        h
    }

    /// [`HullCuller::new`] into an existing culler (no allocation once grown).
    pub fn reset(&mut self, points: &[DVec3], light: &[DVec3], centre: DVec3, scale: f64) {
        self.axes.clear();
        let mut push = |a: DVec3| {
            if !(a.is_finite() && a != DVec3::ZERO) {
                return;
            }
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for &p in points {
                let d = a.dot(p);
                lo = if d < lo { d } else { lo };
                hi = if d > hi { d } else { hi };
            }
            let slack = tol::SHADOW_HULL_SLACK_REL * a.abs().element_sum() * scale;
            self.axes.push((a, a.abs(), lo - slack, hi + slack));
        };
        push(DVec3::X);
        push(DVec3::Y);
        push(DVec3::Z);
        let m = light.len();
        if m >= 3 {
            push(beams::poly::newell_normal(light));
            for i in 0..m {
                let (a, b) = (light[i], light[(i + 1) % m]);
                push((b - a).cross(a - centre));
            }
        }
    }

    /// `Outside` when a separating axis is found, otherwise `Intersects`.
    pub fn classify(&self, b: &Aabb) -> Cull {
        if self.is_outside(b) {
            Cull::Outside
        } else {
            Cull::Intersects
        }
    }

    /// True when a separating axis is found ([`HullCuller::classify`] gives `Outside`).
    pub fn is_outside(&self, b: &Aabb) -> bool {
        if b.is_empty() {
            return true;
        }
        let c = b.center();
        let e = 0.5 * b.extent();
        self.axes.iter().any(|&(a, a_abs, lo, hi)| {
            // Projection of the box on a: centre . a +- extent . |a|.
            let mid = a.dot(c);
            let r = e.dot(a_abs);
            mid + r < lo || mid - r > hi
        })
    }
}

/// The exact irradiance contribution (per unit radiance) and visible area of the area light
/// `light_polygon` (the `light_index`-th light of `ctx`, a key of the cache) at `point` with unit
/// normal `normal`, on polygon `skip_polygon`. `Err` when the partition fails (counted in
/// `counts.shadow_fallbacks`); the caller then samples the light. Never NaN.
#[allow(clippy::too_many_arguments)]
pub fn exact_area_light(
    ctx: &RenderContext,
    light_index: u32,
    light_polygon: u32,
    point: DVec3,
    normal: DVec3,
    skip_polygon: Option<u32>,
    s: &mut ShadowScratch,
    counts: &mut RayCounts,
) -> Result<ExactLight, PartitionError> {
    let scene = &*ctx.scene;
    let li = light_index as usize;
    if s.light_cache.len() <= li {
        s.light_cache.resize_with(li + 1, LightCache::default);
    }
    let lc = &mut s.light_cache[li];
    if lc.polygon != Some(light_polygon) {
        lc.verts.clear();
        lc.verts.extend(scene.polygon_positions(light_polygon));
        lc.polygon = Some(light_polygon);
        lc.centroid = lc.verts.iter().copied().sum::<DVec3>() / lc.verts.len().max(1) as f64;
        lc.normal = beams::poly::newell_normal(&lc.verts);
        let folded = match ctx.lights.get(li) {
            Some(LightInfo::Area {
                polygon,
                sampler,
                folded: true,
                ..
            }) if *polygon == light_polygon => Some(&sampler.tris[..]),
            _ => None,
        };
        lc.folded = folded.is_some();
        lc.pieces = light_pieces(&lc.verts, lc.centroid, folded);
        lc.folds = FoldOccluders::default();
        if lc.folded {
            // every piece is a triangle: `tris[k]` is piece `k`
            let tri = |p: &LightPiece| <[DVec3; 3]>::try_from(&p.verts[..]).ok();
            let tris: Vec<[DVec3; 3]> = lc.pieces.iter().filter_map(tri).collect();
            debug_assert_eq!(tris.len(), lc.pieces.len());
            lc.folds = FoldOccluders::new(tris, lc.centroid, lc.normal);
        }
        lc.outline = light_outline(&lc.verts, lc.centroid, lc.normal);
    }
    let light: &[DVec3] = &lc.verts;
    let outline: &[DVec3] = &lc.outline;
    // Step 1: one-sided emission (as `emitter_faces`, with the cached centroid and normal;
    // a folded light's pieces each to their own front, step 3).
    if light.len() < 3
        || !beams::poly::all_finite3(light)
        || !point.is_finite()
        || (!lc.folded
            && lc.normal.dot(point - lc.centroid).partial_cmp(&0.0)
                != Some(std::cmp::Ordering::Greater))
        || !normal.is_finite()
    {
        return Ok(ExactLight::default());
    }
    if lc.pieces.is_empty() {
        // No convex pieces (a self-crossing light): sampled by the caller, as after a failed
        // partition. (Before 2026-12-13 a concave light was sampled too, and before that it
        // gave no light at all with exact shadows, found by an adversarial probe.)
        counts.shadow_fallbacks += 1;
        return Err(PartitionError::BadInput(
            "the area light cannot be split into convex pieces (self-crossing)".into(),
        ));
    }
    debug_assert!(lc.folded || emitter_faces(light, point));
    // Step 2: the cell's candidate list (cached; gathered for the whole light, so it holds
    // every piece's), or a direct gather per piece when no cell applies.
    let root = ctx.kd.bounds();
    let diag = if root.is_empty() {
        0.0
    } else {
        root.extent().length()
    };
    let h = CELL_REL * diag;
    let ShadowScratch {
        occ,
        gather,
        slots,
        cand,
        direct,
        tri_culler,
        light_cache: _,
        cand_self,
        convex,
        hull,
        pts,
        coarse,
        fine,
    } = s;
    let cell = cell_of(point, h);
    // The light's own triangles never occlude it: the lists leave them out (a light of many
    // vertices has many, and they made the lists long).
    let not_light = |t: &&u32| scene.tri_polygon[**t as usize] != light_polygon;
    let shared: Option<&Occluders> = match cell {
        Some(k) => {
            if slots.is_empty() {
                slots.resize(CACHE_SLOTS, Slot::default());
            }
            if coarse.is_empty() {
                coarse.resize(COARSE_SLOTS, CoarseSlot::default());
            }
            let slot = &mut slots[slot_of(light_index, k)];
            if slot.key != Some((light_index, k)) {
                // Step 2a: the coarse cell's list (cached): a KD walk with the hull of the
                // coarse cell and the light, which holds the fine cell's hull.
                let kc = k.map(|c| c.div_euclid(COARSE_CELLS));
                let cslot = &mut coarse[slot_of(light_index, kc) % COARSE_SLOTS];
                if cslot.key != Some((light_index, kc)) {
                    counts.shadow_gathers += 1;
                    hull_of_cell(
                        hull,
                        pts,
                        root,
                        cell_box(kc, COARSE_CELLS as f64 * h),
                        light,
                        outline,
                    );
                    gather.collect(&ctx.kd, |b| hull.is_outside(b));
                    cslot.key = Some((light_index, kc));
                    cslot.tris.clear();
                    cslot.tris.extend(gather.tris.iter().filter(not_light));
                }
                // Step 2b: the fine cell's list: the coarse list filtered by each triangle's
                // box against the fine hull, or its own KD walk when the coarse list is long.
                hull_of_cell(hull, pts, root, cell_box(k, h), light, outline);
                fine.clear();
                if cslot.tris.len() <= COARSE_MAX_TRIS {
                    for &t in &cslot.tris {
                        let b = Aabb::from_points(&ctx.kd.triangle(t));
                        if !hull.is_outside(&b) {
                            fine.push(t);
                        }
                    }
                } else {
                    counts.shadow_gathers += 1;
                    gather.collect(&ctx.kd, |b| hull.is_outside(b));
                    fine.extend(gather.tris.iter().filter(not_light));
                }
                let tris: &[u32] = fine;
                slot.key = Some((light_index, k));
                slot.occ.build(ctx, tris, convex);
            }
            Some(&slot.occ)
        }
        None => None,
    };
    // every tested vertex, the point and the light lie in the KD root's box
    let scale = root
        .min
        .abs()
        .max(root.max.abs())
        .max(point.abs())
        .max_element()
        * 6.0;
    let mut out = ExactLight::default();
    let off = ctx.offset_at(skip_polygon);
    let (folded, folds) = (lc.folded, &lc.folds);
    // the per-point culler's slack, also the fold grid's
    let slack = tol::SHADOW_TRI_SLACK_SCENE_REL * scale;
    for (k, piece) in lc.pieces.iter_mut().enumerate() {
        // A folded light's piece emits to its own front only.
        if folded
            && piece.normal.dot(point - piece.centroid).partial_cmp(&0.0)
                != Some(std::cmp::Ordering::Greater)
        {
            continue;
        }
        // The beam from the point to the piece (the cached one with its apex moved).
        let beam = match &mut piece.beam {
            Some(b) => {
                if !b.set_apex(point) {
                    continue;
                }
                b
            }
            slot @ None => match Beam::towards_polygon(point, &piece.verts) {
                Some(b) => slot.insert(b),
                None => continue,
            },
        };
        // Only what lies between the point and the light, short of the light by the ray
        // offset, occludes (the beam's far plane; t = 1 on the light): the sampled path's
        // shadow rays stop the offset before the light, so a surface in the light's plane
        // (a ceiling around a light set into it) or touching it shadows neither way.
        let dist = piece.normal.dot(point - piece.centroid) / piece.normal.length();
        beam.far = (1.0 - crate::shading::stop_short(off, piece.centroid) / dist).max(0.0);
        counts.shadow_beams += 1;
        let list: &Occluders = match shared {
            Some(l) => l,
            None => {
                counts.shadow_gathers += 1;
                let c = BeamCuller::new(beam);
                gather.collect(&ctx.kd, |b| c.is_outside(b));
                direct.build(ctx, &gather.tris, convex);
                direct
            }
        };
        // Step 3: this point's candidates: not the light, not the receiver, not off the
        // piece's pyramid.
        cand.clear();
        cand_self.clear();
        if folded {
            folds.near(point, &piece.verts, k, slack, cand_self);
        }
        if !list.items.is_empty() || !cand_self.is_empty() {
            tri_culler.reset_with(
                point,
                normal,
                &piece.verts,
                piece.centroid,
                piece.normal,
                scale,
            );
        }
        for &(poly, a, b) in &list.items {
            if poly == light_polygon || Some(poly) == skip_polygon {
                continue;
            }
            let verts = &list.verts[a as usize..b as usize];
            if tri_culler.rejects_polygon(verts)
                || ctx.solids.faces_away(poly, verts, point, skip_polygon, off)
            {
                continue;
            }
            cand.push((a, b));
        }
        // A folded light's other triangles may hide this one (the light's triangles are
        // left out of the lists above; the sampled path's shadow rays meet them too).
        // A neighbour across an edge that the point also sees from the front hides nothing
        // of it: the open segments from the point to the piece lie in front of the piece's
        // plane and, where the fold is concave, in front of the neighbour's too.
        cand_self.retain(|&j| {
            let t = &folds.tris[j as usize];
            let across = t.iter().filter(|x| piece.verts.contains(x)).count() == 2;
            let seen_front = (t[1] - t[0]).cross(t[2] - t[0]).dot(point - t[0]) > 0.0;
            let harmless = across && seen_front;
            !harmless && !tri_culler.rejects(t)
        });
        // Step 4: the visible part (no candidate: Lambert of the clipped piece, no
        // partition).
        let verts = &list.verts;
        let polys = cand
            .iter()
            .map(|&(a, b)| &verts[a as usize..b as usize])
            .chain(cand_self.iter().map(|&j| &folds.tris[j as usize][..]));
        let v = match occ.visible_through(beam, normal, polys) {
            Ok(v) => v,
            Err(e) => {
                counts.shadow_fallbacks += 1;
                return Err(e);
            }
        };
        // "partitions" counts beams with some occluder over the light, whichever path
        // decided
        if matches!(v.path, OcclusionPath::Partitioned | OcclusionPath::Boundary) {
            counts.shadow_partitions += 1;
        }
        out.cos_integral += v.cos_integral;
        out.visible_area += v.visible_area;
    }
    Ok(out)
}

/// The coherence cell of `p` for cell side `h`, `None` when `h` is not a usable side or the
/// cell index would not fit (then the caller gathers per point).
fn cell_of(p: DVec3, h: f64) -> Option<[i64; 3]> {
    if !(h > 0.0 && h.is_finite()) {
        return None;
    }
    let q = (p / h).floor();
    // Beyond 2^52 cells floor(p / h) is no longer a distinct integer per cell.
    const LIMIT: f64 = 4.0e15;
    if !q.is_finite() || q.abs().max_element() >= LIMIT {
        return None;
    }
    Some([q.x as i64, q.y as i64, q.z as i64])
}

/// The cell's box, padded so that every point assigned to it lies inside (see
/// [`tol::SHADOW_CELL_PAD_REL`]).
fn cell_box(k: [i64; 3], h: f64) -> Aabb {
    let lo = DVec3::new(k[0] as f64, k[1] as f64, k[2] as f64) * h;
    let hi = lo + DVec3::splat(h);
    let pad = tol::SHADOW_CELL_PAD_REL * (h + lo.abs().max(hi.abs()).max_element());
    Aabb::new(lo - DVec3::splat(pad), hi + DVec3::splat(pad))
}

fn slot_of(light: u32, k: [i64; 3]) -> usize {
    let mut z = u64::from(light);
    for c in k {
        z = crate::sampling::mix64(z ^ (c as u64));
    }
    (z % CACHE_SLOTS as u64) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whole convex polygons replace their triangles with the same area per polygon, in an
    /// order that does not depend on the order of the input list; a polygon given only in
    /// part is still whole.
    #[test]
    fn occluders_merge_convex_polygons_and_keep_their_area() {
        use crate::shading::{RenderContext, RenderOptions};
        let scene = crate::load::default_scene().unwrap();
        let ctx = RenderContext::new(&scene, RenderOptions::default()).unwrap();
        let all: Vec<u32> = (0..scene.triangles.len() as u32).collect();
        let (mut o, mut convex) = (Occluders::default(), Vec::new());
        o.build(&ctx, &all, &mut convex);
        assert!(o.items.len() < all.len(), "{} {}", o.items.len(), all.len());
        let mut area = vec![0.0; scene.polygons.len()];
        for &(p, a, b) in &o.items {
            let v = &o.verts[a as usize..b as usize];
            area[p as usize] += 0.5 * beams::poly::newell_normal(v).length();
        }
        for (p, poly) in scene.polygons.iter().enumerate() {
            let want = poly.area;
            assert!(
                (area[p] - want).abs() <= 1e-12 * want.max(1.0),
                "{p}: {} {want}",
                area[p]
            );
        }
        let mut rev = all.clone();
        rev.reverse();
        let mut r = Occluders::default();
        r.build(&ctx, &rev, &mut convex);
        assert_eq!((&r.items, &r.verts), (&o.items, &o.verts));
        // One triangle of a merged quad brings the whole quad.
        let (p, a, b) = *o.items.iter().find(|it| it.2 - it.1 == 4).unwrap();
        let t = scene.polygons[p as usize].first_tri;
        r.build(&ctx, &[t], &mut convex);
        assert_eq!(r.items.len(), 1);
        assert_eq!(&r.verts[..], &o.verts[a as usize..b as usize]);
    }

    /// The fold grid keeps every triangle of a folded light that a segment from a point to
    /// one of its triangles passes through (brute force over random points above, below and
    /// inside the light's slab, on a bumpy height field of 288 triangles), and drops most.
    #[test]
    fn fold_grid_keeps_every_triangle_a_segment_meets() {
        let g = 12;
        let mut rng = crate::sampling::Rng::new(3, 9);
        let heights: Vec<f64> = (0..(g + 1) * (g + 1))
            .map(|_| 0.1 * rng.next_f64())
            .collect();
        let at = |i: usize, j: usize| {
            DVec3::new(
                i as f64 / g as f64,
                heights[i * (g + 1) + j],
                j as f64 / g as f64,
            )
        };
        let mut tris = Vec::new();
        for i in 0..g {
            for j in 0..g {
                tris.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                tris.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        let f = FoldOccluders::new(tris.clone(), DVec3::new(0.5, 0.05, 0.5), DVec3::Y);
        // segment p -> a meets triangle t inside both (Moller-Trumbore)
        let meets = |p: DVec3, a: DVec3, t: &[DVec3; 3]| {
            let (d, e1, e2) = (a - p, t[1] - t[0], t[2] - t[0]);
            let h = d.cross(e2);
            let det = e1.dot(h);
            if det.abs() < 1e-12 {
                return false;
            }
            let s = p - t[0];
            let u = s.dot(h) / det;
            let q = s.cross(e1);
            let v = d.dot(q) / det;
            let w = e2.dot(q) / det;
            u > 1e-9 && v > 1e-9 && u + v < 1.0 - 1e-9 && w > 1e-9 && w < 1.0 - 1e-9
        };
        let (mut out, mut hits, mut kept, mut tested) = (Vec::new(), 0, 0, 0);
        for _ in 0..3000 {
            let mut r = || rng.next_f64();
            let p = DVec3::new(3.0 * r() - 1.0, 0.6 * r() - 0.25, 3.0 * r() - 1.0);
            let k = (r() * tris.len() as f64) as usize % tris.len();
            let t = &tris[k];
            f.near(p, t, k, 1e-9, &mut out);
            kept += out.len();
            tested += tris.len() - 1;
            for _ in 0..8 {
                let (mut u, mut v) = (r(), r());
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                let a = t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v;
                for (j, b) in tris.iter().enumerate() {
                    if j != k && meets(p, a, b) {
                        hits += 1;
                        assert!(out.binary_search(&(j as u32)).is_ok(), "{p} {k} {j}");
                    }
                }
            }
        }
        assert!(hits > 1000, "{hits}");
        assert!(kept * 4 < tested, "{kept} of {tested}");
    }

    #[test]
    fn cells_hold_their_points() {
        let h = 0.37;
        for &p in &[
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(-1e-300, 5.55, -3.7),
            DVec3::new(1234.5678, -0.37, 0.74),
            DVec3::new(3.7e6, -2.2e7, 1.0),
        ] {
            let k = cell_of(p, h).unwrap();
            let b = cell_box(k, h);
            assert!(
                p.cmpge(b.min).all() && p.cmple(b.max).all(),
                "{p} not in {b:?}"
            );
        }
        assert_eq!(cell_of(DVec3::NAN, h), None);
        assert_eq!(cell_of(DVec3::ONE, 0.0), None);
        assert_eq!(cell_of(DVec3::splat(1e300), h), None);
    }

    /// The triangle culler never rejects a triangle that a segment from the point to a light
    /// point above its horizon passes through (brute force over sampled segments and small
    /// triangles around their points), and rejects triangles off the shadow pyramid.
    #[test]
    fn tri_culler_is_conservative_and_culls() {
        let light = [
            DVec3::new(0.0, 5.0, 0.0),
            DVec3::new(1.0, 5.0, 0.0),
            DVec3::new(1.0, 5.0, 1.0),
            DVec3::new(0.0, 5.0, 1.0),
        ];
        let p = DVec3::new(2.0, 0.0, 2.0);
        let n = DVec3::new(-0.6, 0.8, 0.0);
        let mut tc = TriCuller::default();
        tc.reset(p, n, &light, 30.0);
        assert_eq!(tc.planes.len(), 6);
        let mut rng = crate::sampling::Rng::new(11, 5);
        let mut r = || rng.next_f64();
        let mut kept = 0;
        for _ in 0..20000 {
            let y = DVec3::new(r(), 5.0, r());
            if n.dot(y - p) < 0.0 {
                continue;
            }
            let x = p + r() * (y - p);
            let e = 0.01;
            let tri = [
                x + DVec3::new(r(), r(), r()) * e,
                x - DVec3::new(r(), 0.0, r()) * e,
                x + DVec3::new(-r(), -r(), r()) * e,
            ];
            // x lies in the triangle's neighbourhood but maybe not on it: use a triangle that
            // surely contains x (a vertex at x)
            let tri = [x, tri[1], tri[2]];
            assert!(!tc.rejects(&tri), "{x}");
            kept += 1;
        }
        assert!(kept > 1000);
        let off = |c: DVec3| [c, c + DVec3::X * 0.1, c + DVec3::Z * 0.1];
        for c in [
            DVec3::new(-2.0, 2.0, 3.0), // beside the pyramid
            DVec3::new(0.5, 6.0, 0.5),  // beyond the light
            DVec3::new(2.0, -1.0, 2.0), // behind the point
            DVec3::new(3.0, 0.2, 2.0),  // below the tangent plane
        ] {
            assert!(tc.rejects(&off(c)), "{c}");
        }
    }

    /// The hull culler never rejects a box that a segment from a cell point to a light point
    /// passes through (brute force over sampled segments and small boxes around their points).
    #[test]
    fn hull_culler_is_conservative_and_culls() {
        let light = [
            DVec3::new(0.0, 5.0, 0.0),
            DVec3::new(1.0, 5.0, 0.0),
            DVec3::new(1.0, 5.0, 1.0),
            DVec3::new(0.0, 5.0, 1.0),
        ];
        let cell = Aabb::new(DVec3::new(2.0, 0.0, 2.0), DVec3::new(2.5, 0.5, 2.5));
        let mut pts = cell.corners().to_vec();
        pts.extend_from_slice(&light);
        let hull = HullCuller::new(&pts, &light, cell.center(), 10.0);
        let mut rng = crate::sampling::Rng::new(7, 3);
        let mut r = || rng.next_f64();
        for _ in 0..20000 {
            let a = cell.min + DVec3::new(r(), r(), r()) * cell.extent();
            let b = DVec3::new(r(), 5.0, r());
            let x = a + r() * (b - a);
            let half = DVec3::new(r(), r(), r()) * 0.01;
            let bx = Aabb::new(x - half, x + half);
            assert_ne!(hull.classify(&bx), Cull::Outside, "{x}");
        }
        // Boxes clearly off the hull are rejected: beside it, above the light, under the cell.
        for c in [
            DVec3::new(-2.0, 2.0, 3.0),
            DVec3::new(0.5, 6.0, 0.5),
            DVec3::new(2.2, -1.0, 2.2),
            DVec3::new(2.0, 2.5, -1.0),
        ] {
            let bx = Aabb::new(c - DVec3::splat(0.1), c + DVec3::splat(0.1));
            assert_eq!(hull.classify(&bx), Cull::Outside, "{c}");
        }
    }
}

#[cfg(test)]
mod solid_tests {
    use super::*;
    use crate::scene::tests::scene;

    /// A unit cube at `o` from 8 shared corners, as 6 quads (outward unless `flip`); `drop`
    /// leaves one face out, `twice` adds one face a second time.
    fn cube(s: &mut Scene, o: DVec3, flip: bool, drop: bool, twice: bool) {
        let base = s.positions.len() as u32;
        for k in 0..8 {
            let c = |b: u32| f64::from((k >> b) & 1);
            s.positions.push(o + DVec3::new(c(0), c(1), c(2)));
        }
        // corner index bits: x = 1, y = 2, z = 4; loops wound outward
        let faces: [[u32; 4]; 6] = [
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 2, 3, 1], // z = 0
            [4, 5, 7, 6], // z = 1
        ];
        for (i, f) in faces.iter().enumerate() {
            if drop && i == 3 {
                continue;
            }
            let mut l = f.map(|v| v + base);
            if flip {
                l.reverse();
            }
            s.add_polygon_indexed(&l, 0).unwrap();
            if twice && i == 0 {
                s.add_polygon_indexed(&l, 0).unwrap();
            }
        }
    }

    #[test]
    fn closed_meshes_are_found_and_their_far_facets_face_away() {
        let mut s = scene();
        cube(&mut s, DVec3::ZERO, false, false, false);
        cube(&mut s, DVec3::new(3.0, 0.0, 0.0), true, false, false);
        cube(&mut s, DVec3::new(6.0, 0.0, 0.0), false, true, false);
        cube(&mut s, DVec3::new(9.0, 0.0, 0.0), false, false, true);
        let sol = Solids::of(&s);
        // the outward and the inward cube; the open one and the one with a doubled face
        // (an edge used three times) are not closed
        assert_eq!(sol.len(), 2);
        assert!(sol.solids[0].1);
        assert!(!sol.solids[1].1);
        assert!(sol.of_polygon[..6].iter().all(|&i| i == 0));
        assert!(sol.of_polygon[6..12].iter().all(|&i| i == 1));
        assert!(sol.of_polygon[12..].iter().all(|&i| i == u32::MAX));
        let verts = |poly: u32| s.polygon_positions(poly).collect::<Vec<_>>();
        // From below the first cube: its bottom (y = 0, polygon 2) faces the point, its top
        // (polygon 3) faces away.
        let below = DVec3::new(0.5, -1.0, 0.5);
        assert!(!sol.faces_away(2, &verts(2), below, None, 0.0));
        assert!(sol.faces_away(3, &verts(3), below, None, 0.0));
        // Inside the cube's box nothing faces away.
        let inside = DVec3::new(0.5, 0.5, 0.5);
        assert!((0..6).all(|f| !sol.faces_away(f, &verts(f), inside, None, 0.0)));
        // The inward cube: from below, its bottom's loop faces up (into the cube), so the
        // bottom is the one that faces the point and the top the one that faces away.
        let below2 = DVec3::new(3.5, -1.0, 0.5);
        assert!(!sol.faces_away(8, &verts(8), below2, None, 0.0));
        assert!(sol.faces_away(9, &verts(9), below2, None, 0.0));
        // A point on the cube (its receiver polygon in the solid) or within the margin of its
        // box culls nothing.
        assert!(!sol.faces_away(3, &verts(3), below, Some(2), 0.0));
        assert!(!sol.faces_away(3, &verts(3), below, None, 1.5));
        // A two-sided sheet (a quad and its reverse on the same vertices) is closed but has
        // no volume: no solid.
        let mut t = scene();
        for k in 0..4 {
            t.positions
                .push(DVec3::new(f64::from(k & 1), f64::from(k >> 1), 0.3));
        }
        t.add_polygon_indexed(&[0, 1, 3, 2], 0).unwrap();
        t.add_polygon_indexed(&[2, 3, 1, 0], 0).unwrap();
        assert_eq!(Solids::of(&t).len(), 0);
        // Open and broken cubes keep everything.
        let below3 = DVec3::new(6.5, -1.0, 0.5);
        assert!((12..s.polygons.len() as u32).all(|f| !sol.faces_away(
            f,
            &verts(f),
            below3,
            None,
            0.0
        )));
    }
}
