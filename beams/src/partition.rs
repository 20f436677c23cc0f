//! Exact partition of a cross-section into visible regions.
//!
//! Given a cross-section (a polygon in a beam's 2D frame) and [`Facet`]s (projected outlines
//! with affine inverse depth), [`Partitioner::partition`] returns, for each distinct front-most
//! id (or `None` where nothing is seen), its exact area and triangles.
//!
//! Method:
//! 1. normalise: translate to the section's centroid and scale by its radius, so the section
//!    lies in the unit disk whatever the caller's offset and scale;
//! 2. fast paths (convex section): when no facet edge and no depth-flip line enters the
//!    section's interior, or one facet covers the section and is in front of all others over
//!    it, the answer is one region and nothing is triangulated;
//! 3. split path (convex section, at most [`SPLIT_MAX_LINES`] cutting segments): cut the
//!    section into convex cells along the lines of the clipped facet edges and depth-flip
//!    segments (each line cuts only the cells its segment's box overlaps), label every cell at
//!    one inner point as in step 5 and fan it into triangles; if its checks fail, step 4;
//! 4. otherwise build a segment arrangement ([`crate::arrangement`]) of the section's edges,
//!    the facets' edges clipped to the section (internal diagonals between coplanar facets of
//!    one id left out) and the lines where two facets' depth order flips, clipped to their
//!    overlap; insert it into a spade constrained Delaunay triangulation with
//!    `try_add_constraint` (refusals become `Err(Failed)`, never a panic);
//! 5. every triangle (or cell) lies wholly inside or outside each facet and has one depth
//!    order, so its centroid decides its front-most facet (point in polygon with an edge test
//!    that is bit-identical for two facets sharing an edge: no crack, no double cover);
//! 6. check that the regions' areas sum to the section's area.

// `!(x > y)` is used on purpose throughout: it is true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};
use spade::handles::FixedVertexHandle;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use crate::arrangement::{Arrangement, ArrangementError, PointKind};
use crate::tol;
use crate::types::{Facet, Partition, PartitionError, Region};

/// Default budget of segments (section edges + clipped facet edges + depth-flip segments).
pub const DEFAULT_MAX_SEGMENTS: usize = 2048;

/// Square of the merge tolerance (comparisons of squared lengths).
const MERGE2: f64 = tol::PARTITION_MERGE_REL * tol::PARTITION_MERGE_REL;

/// Arrangement points allowed per budgeted segment (crossings grow quadratically; this caps
/// memory and time at budget * 64 points).
const POINTS_PER_SEGMENT: usize = 64;

/// The split path is taken (convex sections, fast paths on) when at most this many segments
/// (clipped facet edges and depth-flip segments) cut the section. n lines in general position
/// make up to `1 + n + n (n - 1) / 2` cells and each line tests every cell its segment's box
/// overlaps, so its cost grows like n^3 against the triangulation's ~n^2 log n; but with 256
/// chords of a pixel (criterion `partition_*_edges_in_pixel/256`) it still takes 0.7 x the
/// triangulation's time (64 chords: 0.33 x), and on near-parallel pencils with depth flips
/// (hundreds of segments, few cells) it is cheap and far more robust: spade refuses
/// constraints there (`near_parallel_pencils_with_depth_flips`). 256 bounds its worst case
/// (about 33 k cells).
pub const SPLIT_MAX_LINES: usize = 256;

/// Which way the last call of [`Partitioner::partition`] went (for tests and statistics).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathTaken {
    /// No result yet, or the input was rejected before a path was chosen.
    None,
    /// No facet edge or depth flip inside the section: one region, no triangulation.
    NoEdge,
    /// One facet covers the section and is in front of all others over it.
    Cover,
    /// Convex section cut by the lines of at most [`SPLIT_MAX_LINES`] segments into convex
    /// cells, each labelled at its vertex average and fanned into triangles; no triangulation.
    Split,
    /// The arrangement and constrained triangulation.
    General,
}

/// Per-facet data in the normalised frame.
#[derive(Clone, Copy, Debug)]
struct FacetInfo {
    id: u32,
    /// Range of this facet's vertices in `Partitioner::fverts`.
    start: usize,
    len: usize,
    bmin: DVec2,
    bmax: DVec2,
    /// Inverse depth `A X + B Y + C` in the normalised frame.
    q: DVec3,
    /// Bound of the rounding of `q` over the unit-radius section: the caller's
    /// [`Facet::inv_depth_err`] carried to the normalised frame, plus
    /// [`tol::PARTITION_DEPTH_ROUNDING_REL`] of the terms' magnitudes (|A| + |B| + |C|, the
    /// bound of |q| over the unit-radius section, or more for a section far from the caller's
    /// origin) for the partition's own arithmetic.
    /// Two facets' depths within the sum of their `qtol` are a tie (see [`depth_tie`]).
    qtol: f64,
    /// Largest q over the section (at one of its vertices; q is affine); set by
    /// `sort_by_qmax` before the depth test, NaN before.
    qmax: f64,
    convex: bool,
    /// +1 counter-clockwise, -1 clockwise.
    orient: f64,
    /// Some edge (not an internal diagonal) of this facet's group enters the section's
    /// interior. A group is a set of coplanar facets of one id joined by internal diagonals;
    /// without a crossing edge it covers the whole section or none of it.
    crosses: bool,
    /// Group representative (a facet index; see `crosses`).
    group: u32,
}

/// A cutting line of the split path: signed distance `n . p + c` (`|n| = 1`), and the box of
/// its segment (inflated by the merge tolerance): only cells overlapping the box are cut.
#[derive(Clone, Copy, Debug)]
struct CutLine {
    n: DVec2,
    c: f64,
    bmin: DVec2,
    bmax: DVec2,
}

/// A convex cell of the split path: vertices `start..start + len` of `cell_verts`
/// (counter-clockwise) and their bounding box.
#[derive(Clone, Copy, Debug)]
struct Cell {
    start: u32,
    len: u32,
    bmin: DVec2,
    bmax: DVec2,
}

/// Reusable partition engine: keeps the triangulation and all scratch buffers between calls.
pub struct Partitioner {
    max_segments: usize,
    cdt: ConstrainedDelaunayTriangulation<Point2<f64>>,
    arr: Arrangement,
    section: Vec<DVec2>,
    fverts: Vec<DVec2>,
    /// Per vertex of `fverts`: the edge starting there is an internal diagonal.
    diagonal: Vec<bool>,
    finfo: Vec<FacetInfo>,
    /// (id, canonical end points' bits, facet index, vertex index) for diagonal detection.
    edge_keys: Vec<(u32, [u64; 4], u32, u32)>,
    /// Clipped facet edges: (a, b, kinds).
    clipped: Vec<(DVec2, DVec2, [PointKind; 2])>,
    /// Facet indices by decreasing `qmax`: the depth test scans them front to back.
    by_qmax: Vec<u32>,
    /// (insertion key, point index) for the triangulation's insertion order.
    morton: Vec<(u64, u32)>,
    /// Scratch of `front_most`: (q, facet index) of the facets covering a point.
    cover: Vec<(f64, u32)>,
    handles: Vec<FixedVertexHandle>,
    /// Depth-flip segments of overlapping facet pairs (normalised frame).
    flips: Vec<(DVec2, DVec2)>,
    /// Split path: the cutting lines, the current convex cells and their vertex pool.
    lines: Vec<CutLine>,
    cells: Vec<Cell>,
    cell_verts: Vec<DVec2>,
    /// Split path scratch: signed distances of one cell's vertices to a line, and the right
    /// part of a cut cell.
    side: Vec<f64>,
    right: Vec<DVec2>,
    /// Triangle buffers of recycled regions (see [`Partitioner::partition_into`]).
    spare: Vec<Vec<[DVec2; 3]>>,
    fast_paths: bool,
    last_path: PathTaken,
}

impl Default for Partitioner {
    fn default() -> Self {
        Partitioner::new()
    }
}

/// The similarity transform to the normalised frame: `X = (x - c) / s` (computed as
/// `(x - c) * (1 / s)`: one division per call, not two per point).
#[derive(Clone, Copy, Debug)]
struct Frame {
    c: DVec2,
    s: f64,
    inv_s: f64,
}

/// What [`Partitioner::load_section`] learns about the section.
#[derive(Clone, Copy, Debug)]
struct SectionInfo {
    frame: Frame,
    /// Area in the normalised frame (positive).
    area: f64,
    /// Bounding box in the normalised frame.
    smin: DVec2,
    smax: DVec2,
    /// The caller's section is clockwise (`self.section` is its reverse).
    reversed: bool,
}

impl Frame {
    fn to(&self, p: DVec2) -> DVec2 {
        (p - self.c) * self.inv_s
    }
    fn from(&self, p: DVec2) -> DVec2 {
        p * self.s + self.c
    }
}

impl Partitioner {
    pub fn new() -> Partitioner {
        Partitioner::with_budget(DEFAULT_MAX_SEGMENTS)
    }

    /// A partitioner that returns `Err(TooComplex)` beyond `max_segments` segments (section
    /// edges, clipped facet edges and depth-flip segments) or `64 * max_segments` arrangement
    /// points.
    pub fn with_budget(max_segments: usize) -> Partitioner {
        Partitioner {
            max_segments,
            cdt: ConstrainedDelaunayTriangulation::new(),
            arr: Arrangement::new(),
            section: Vec::new(),
            fverts: Vec::new(),
            diagonal: Vec::new(),
            finfo: Vec::new(),
            edge_keys: Vec::new(),
            clipped: Vec::new(),
            by_qmax: Vec::new(),
            morton: Vec::new(),
            cover: Vec::new(),
            handles: Vec::new(),
            flips: Vec::new(),
            lines: Vec::new(),
            cells: Vec::new(),
            cell_verts: Vec::new(),
            side: Vec::new(),
            right: Vec::new(),
            spare: Vec::new(),
            fast_paths: true,
            last_path: PathTaken::None,
        }
    }

    /// Enable or disable the fast paths (on by default). With them off every call takes the
    /// general path, which must give the same regions.
    pub fn set_fast_paths(&mut self, on: bool) {
        self.fast_paths = on;
    }

    /// Which path the last successful or failed call of [`Partitioner::partition`] took.
    pub fn last_path(&self) -> PathTaken {
        self.last_path
    }

    /// Partition `section` (a simple polygon, either orientation; convex sections take the
    /// fast paths) among `facets`. Regions are sorted `None` first, then by id; areas are in
    /// the caller's units.
    pub fn partition(
        &mut self,
        section: &[DVec2],
        facets: &[Facet],
    ) -> Result<Partition, PartitionError> {
        let mut out = Partition::default();
        self.partition_into(section, facets, &mut out)?;
        Ok(out)
    }

    /// [`Partitioner::partition`] into a caller-kept `out`, whose regions' triangle buffers
    /// are reused (keep one `Partition` per worker: no allocation once warm). On `Err`, `out`
    /// holds no region and a zero section area.
    pub fn partition_into(
        &mut self,
        section: &[DVec2],
        facets: &[Facet],
        out: &mut Partition,
    ) -> Result<(), PartitionError> {
        self.recycle(out);
        let r = self.partition_inner(section, facets, out);
        if r.is_err() {
            self.recycle(out);
        }
        r
    }

    /// Empty `out`, keeping its triangle buffers in the spare pool.
    fn recycle(&mut self, out: &mut Partition) {
        for mut r in out.regions.drain(..) {
            r.triangles.clear();
            self.spare.push(r.triangles);
        }
        out.section_area = 0.0;
    }

    fn partition_inner(
        &mut self,
        section: &[DVec2],
        facets: &[Facet],
        out: &mut Partition,
    ) -> Result<(), PartitionError> {
        self.last_path = PathTaken::None;
        let info = self.load_section(section)?;
        let (frame, smin, smax) = (info.frame, info.smin, info.smax);
        let section_area_n = info.area;
        let s2 = frame.s * frame.s;
        let section_area = section_area_n * s2;
        let convex = is_convex(&self.section);
        self.load_facets(facets, &frame, smin, smax)?;
        self.find_diagonals();
        let mtol = tol::PARTITION_MERGE_REL;

        // Clip every facet edge to the section (convex) or its bounding box.
        self.clipped.clear();
        self.lines.clear();
        for fi in 0..self.finfo.len() {
            let f = self.finfo[fi];
            let mut crosses = false;
            for k in 0..f.len {
                if self.diagonal.get(f.start + k) == Some(&true) {
                    continue;
                }
                let a = self.fverts[f.start + k];
                let b = self.fverts[f.start + next(k, f.len)];
                // box test first: an edge beyond the section's box (by more than the merge
                // tolerance) cannot leave a piece inside
                let (elo, ehi) = (a.min(b), a.max(b));
                if elo.x > smax.x + mtol
                    || elo.y > smax.y + mtol
                    || ehi.x < smin.x - mtol
                    || ehi.y < smin.y - mtol
                {
                    continue;
                }
                // canonical direction: facets sharing the edge clip it bit-identically
                let (a, b) = if (a.x, a.y) <= (b.x, b.y) {
                    (a, b)
                } else {
                    (b, a)
                };
                let range = if convex {
                    // the edge's line passing beside the section (the common case for the
                    // edges of a covering facet) is cheaper to see than to clip
                    if misses_unit_disk(a, b - a, mtol) {
                        continue;
                    }
                    clip_convex(a, b - a, 0.0, 1.0, &self.section, 1.0)
                } else {
                    clip_box(a, b - a, 0.0, 1.0, smin, smax)
                };
                let Some((t0, t1)) = range else { continue };
                let p0 = point_at(a, b, t0);
                let p1 = point_at(a, b, t1);
                if (p1 - p0).length_squared() <= mtol * mtol {
                    continue;
                }
                if convex && !crosses {
                    let mid = 0.5 * (p0 + p1);
                    crosses = inside_convex_by(mid, &self.section, mtol);
                }
                let kind = |t: f64| {
                    if t == 0.0 || t == 1.0 {
                        PointKind::FacetVertex
                    } else {
                        PointKind::Border
                    }
                };
                self.clipped.push((p0, p1, [kind(t0), kind(t1)]));
                // the split path cuts along the whole edge's line (a, b), not the clipped piece
                self.lines.push(cut_line(a, b, p0, p1));
            }
            self.finfo[fi].crosses = crosses || !convex;
        }
        // a group crosses if any member does (representatives have the lowest index)
        for fi in 0..self.finfo.len() {
            let g = self.group_of(fi) as usize;
            self.finfo[g].crosses |= self.finfo[fi].crosses;
        }
        for fi in 0..self.finfo.len() {
            let g = self.group_of(fi) as usize;
            self.finfo[fi].crosses = self.finfo[g].crosses;
        }

        if convex
            && self.fast_paths
            && let Some((id, path)) = self.fast_path()
        {
            self.last_path = path;
            let mut triangles = self.spare.pop().unwrap_or_default();
            fan_into(section, info.reversed, &mut triangles);
            out.regions.push(Region {
                id,
                area: section_area,
                triangles,
            });
            out.section_area = section_area;
            return Ok(());
        }
        self.collect_flips(convex, smin, smax);
        let nseg = self.section.len() + self.clipped.len() + self.flips.len();
        if nseg > self.max_segments {
            return Err(PartitionError::TooComplex { segments: nseg });
        }
        if convex && self.fast_paths && self.clipped.len() + self.flips.len() <= SPLIT_MAX_LINES {
            self.last_path = PathTaken::Split;
            match self.split_path(&frame, section_area_n, out) {
                Ok(()) => return Ok(()),
                // on any doubt the triangulation decides
                Err(_) => self.recycle(out),
            }
        }
        self.last_path = PathTaken::General;
        self.general_path(&frame, convex, section_area_n, out)
    }

    /// Depth-flip segments of overlapping facet pairs into `self.flips` (stops once the
    /// segment budget is exceeded).
    fn collect_flips(&mut self, convex: bool, smin: DVec2, smax: DVec2) {
        let mtol = tol::PARTITION_MERGE_REL;
        self.flips.clear();
        let base = self.section.len() + self.clipped.len();
        for i in 0..self.finfo.len() {
            for j in (i + 1)..self.finfo.len() {
                let (f, g) = (&self.finfo[i], &self.finfo[j]);
                let bmin = f.bmin.max(g.bmin);
                let bmax = f.bmax.min(g.bmax);
                if f.id == g.id
                    || bmin.x > bmax.x + mtol
                    || bmin.y > bmax.y + mtol
                    || coplanar(f, g)
                {
                    continue;
                }
                if let Some(seg) = self.flip_segment(f, g, convex, smin, smax) {
                    self.flips.push(seg);
                }
                if base + self.flips.len() > self.max_segments {
                    return;
                }
            }
        }
    }

    /// Validate and normalise the section into `self.section` (CCW, no repeated vertices).
    fn load_section(&mut self, section: &[DVec2]) -> Result<SectionInfo, PartitionError> {
        if section.len() < 3 {
            return Err(PartitionError::BadInput(
                "section needs at least 3 vertices".into(),
            ));
        }
        // pass 1: validity and bounding box
        let (mut lo, mut hi) = (section[0], section[0]);
        let mut ok = true;
        for &p in section {
            ok &= finite_bounded(p);
            lo = lo.min(p);
            hi = hi.max(p);
        }
        if !ok {
            return Err(PartitionError::BadInput(
                "section has non-finite or huge coordinates".into(),
            ));
        }
        let c0 = 0.5 * (lo + hi);
        // pass 2: area centroid relative to the box centre
        let mut a2 = 0.0;
        let mut cen = DVec2::ZERO;
        let mut p = section[section.len() - 1] - c0;
        for &x in section {
            let q = x - c0;
            let w = p.perp_dot(q);
            a2 += w;
            cen += (p + q) * w;
            p = q;
        }
        if !(a2.abs() > 0.0) {
            return Err(PartitionError::BadInput("section has zero area".into()));
        }
        let c = c0 + cen / (3.0 * a2);
        let s = section
            .iter()
            .map(|p| (*p - c).length_squared())
            .fold(0.0, f64::max)
            .sqrt();
        let inv_s = 1.0 / s;
        if !(s > 0.0 && s.is_finite() && inv_s.is_finite() && finite_bounded(c)) {
            return Err(PartitionError::BadInput("section is degenerate".into()));
        }
        let frame = Frame { c, s, inv_s };
        self.section.clear();
        for p in section {
            let q = frame.to(*p);
            if self
                .section
                .last()
                .is_none_or(|l| (*l - q).length_squared() > MERGE2)
            {
                self.section.push(q);
            }
        }
        while self.section.len() > 1
            && (self.section[0] - *self.section.last().unwrap()).length_squared() <= MERGE2
        {
            self.section.pop();
        }
        if a2 < 0.0 {
            self.section.reverse();
        }
        if self.section.len() < 3 {
            return Err(PartitionError::BadInput("section has zero area".into()));
        }
        // area (fan from vertex 0, as `polygon_area`) and bounding box in one pass
        let o = self.section[0];
        let (mut smin, mut smax) = (o, o);
        let mut a2n = 0.0;
        for w in self.section[1..].windows(2) {
            a2n += (w[0] - o).perp_dot(w[1] - o);
            smin = smin.min(w[0]);
            smax = smax.max(w[0]);
        }
        let end = self.section[self.section.len() - 1];
        (smin, smax) = (smin.min(end), smax.max(end));
        let area = 0.5 * a2n;
        if !(area > tol::PARTITION_MERGE_REL) {
            return Err(PartitionError::BadInput("section has zero area".into()));
        }
        debug_assert_eq!(area, polygon_area(&self.section));
        Ok(SectionInfo {
            frame,
            area,
            smin,
            smax,
            reversed: a2 < 0.0,
        })
    }

    /// Validate all facets and normalise those that can touch the section.
    fn load_facets(
        &mut self,
        facets: &[Facet],
        frame: &Frame,
        smin: DVec2,
        smax: DVec2,
    ) -> Result<(), PartitionError> {
        self.fverts.clear();
        self.finfo.clear();
        let mtol = tol::PARTITION_MERGE_REL;
        let max = tol::PARTITION_MAX_COORD;
        for f in facets {
            let q = f.inv_depth;
            // one pass: validate, normalise and bound the vertices
            let mut ok = q.x.abs() <= max && q.y.abs() <= max && q.z.abs() <= max;
            let start = self.fverts.len();
            let mut bmin = DVec2::splat(f64::INFINITY);
            let mut bmax = DVec2::splat(f64::NEG_INFINITY);
            for &p in &f.verts {
                ok &= finite_bounded(p);
                let v = frame.to(p);
                bmin = bmin.min(v);
                bmax = bmax.max(v);
                self.fverts.push(v);
            }
            if !ok {
                return Err(PartitionError::BadInput(format!(
                    "facet {} has non-finite or huge values",
                    f.id
                )));
            }
            let len = f.verts.len();
            if len < 3 {
                self.fverts.truncate(start);
                continue;
            }
            let overlaps = bmin.x <= smax.x + mtol
                && bmin.y <= smax.y + mtol
                && bmax.x >= smin.x - mtol
                && bmax.y >= smin.y - mtol;
            let extent = (bmax - bmin).max_element();
            // normalised coordinates so large that products overflow (a tiny section far from
            // a huge facet): refuse instead of computing with infinities
            if !(bmin.is_finite() && bmax.is_finite() && (extent * extent).is_finite()) {
                return Err(PartitionError::BadInput(format!(
                    "facet {} too far from the section for its size",
                    f.id
                )));
            }
            let area = polygon_area(&self.fverts[start..]);
            if !overlaps || !(area.abs() > mtol * mtol * extent.max(1.0)) {
                self.fverts.truncate(start);
                continue;
            }
            let qn = DVec3::new(
                q.x * frame.s,
                q.y * frame.s,
                q.x * frame.c.x + q.y * frame.c.y + q.z,
            );
            let qscale = qn.abs().element_sum();
            // |error| <= ea |x| + eb |y| + ec at x = c + s X, |X|, |Y| <= 1; the
            // normalisation and evaluation round by some ulps of the terms' magnitudes
            let reach = DVec3::new(frame.s + frame.c.x.abs(), frame.s + frame.c.y.abs(), 1.0);
            let qtol = f.inv_depth_err.abs().dot(reach)
                + tol::PARTITION_DEPTH_ROUNDING_REL * q.abs().dot(reach);
            if !(qscale.is_finite() && qtol.is_finite()) {
                return Err(PartitionError::BadInput(format!(
                    "facet {} inverse depth overflows",
                    f.id
                )));
            }
            let orient = if area > 0.0 { 1.0 } else { -1.0 };
            // every turn of a triangle is twice its signed area: always convex
            let convex = len == 3 || is_convex_oriented(&self.fverts[start..], orient);
            self.finfo.push(FacetInfo {
                id: f.id,
                start,
                len,
                bmin,
                bmax,
                q: qn,
                qtol,
                qmax: f64::NAN, // set by `sort_by_qmax`: only the depth test needs it
                convex,
                orient,
                crosses: false,
                group: self.finfo.len() as u32,
            });
        }
        Ok(())
    }

    /// Mark edges shared by two coplanar facets of one id lying on opposite sides of it.
    /// `self.diagonal` stays empty when there can be none (read it with `get`).
    fn find_diagonals(&mut self) {
        self.diagonal.clear();
        if self.finfo.len() < 2 {
            return;
        }
        // no id shared by two facets: no diagonal (quick check for few facets)
        if self.finfo.len() <= 16
            && self
                .finfo
                .iter()
                .enumerate()
                .all(|(i, f)| self.finfo[i + 1..].iter().all(|g| g.id != f.id))
        {
            return;
        }
        self.diagonal.resize(self.fverts.len(), false);
        self.edge_keys.clear();
        for (fi, f) in self.finfo.iter().enumerate() {
            for k in 0..f.len {
                let a = self.fverts[f.start + k];
                let b = self.fverts[f.start + next(k, f.len)];
                let (lo, hi) = if (a.x, a.y) <= (b.x, b.y) {
                    (a, b)
                } else {
                    (b, a)
                };
                let key = [
                    lo.x.to_bits(),
                    lo.y.to_bits(),
                    hi.x.to_bits(),
                    hi.y.to_bits(),
                ];
                self.edge_keys.push((f.id, key, fi as u32, k as u32));
            }
        }
        self.edge_keys.sort_unstable();
        for w in 0..self.edge_keys.len().saturating_sub(1) {
            let (ida, ka, fa, va) = self.edge_keys[w];
            let (idb, kb, fb, vb) = self.edge_keys[w + 1];
            if ida != idb || ka != kb || fa == fb {
                continue;
            }
            let (f, g) = (self.finfo[fa as usize], self.finfo[fb as usize]);
            if !coplanar(&f, &g) {
                continue;
            }
            // effective (CCW) direction of the edge in each facet: opposite sides if reversed
            let dir = |fi: &FacetInfo, v: u32| {
                let a = self.fverts[fi.start + v as usize];
                let b = self.fverts[fi.start + next(v as usize, fi.len)];
                (b - a) * fi.orient
            };
            if dir(&f, va).dot(dir(&g, vb)) < 0.0 {
                self.diagonal[f.start + va as usize] = true;
                self.diagonal[g.start + vb as usize] = true;
                // join the groups (representative: lowest facet index)
                let (ra, rb) = (self.group_of(fa as usize), self.group_of(fb as usize));
                let (lo, hi) = (ra.min(rb), ra.max(rb));
                self.finfo[hi as usize].group = lo;
            }
        }
    }

    /// Group representative of facet `i` (path halving; bounded by the number of facets).
    fn group_of(&mut self, mut i: usize) -> u32 {
        while self.finfo[i].group as usize != i {
            let g = self.finfo[self.finfo[i].group as usize].group;
            self.finfo[i].group = g;
            i = g as usize;
        }
        i as u32
    }

    /// The single visible id if a fast path applies (`Some(None)`: nothing seen).
    fn fast_path(&self) -> Option<(Option<u32>, PathTaken)> {
        let sec = &self.section;
        // facets not crossing the interior cover the whole section or none of it
        let covers = |f: &FacetInfo| {
            !f.crosses
                && DVec2::ZERO.cmpge(f.bmin).all()
                && DVec2::ZERO.cmple(f.bmax).all()
                && point_in_polygon(DVec2::ZERO, &self.fverts[f.start..f.start + f.len])
        };
        let all_clear = self.finfo.iter().all(|f| !f.crosses);
        if all_clear {
            // fast path 1: no edge inside; no depth flip between covering facets
            let mut best: Option<&FacetInfo> = None;
            for (i, f) in self.finfo.iter().enumerate() {
                if !covers(f) {
                    continue;
                }
                for g in self.finfo[i + 1..].iter() {
                    if g.id != f.id && covers(g) && !coplanar(f, g) && flips_on(f, g, sec) {
                        return None;
                    }
                }
                best = match best {
                    None => Some(f),
                    Some(b) if b.id == f.id => Some(b),
                    Some(b) if beats_everywhere(f, b, sec) => Some(f),
                    Some(b) if beats_everywhere(b, f, sec) => Some(b),
                    // a depth tie on part of the section only: let the general path decide
                    Some(_) => return None,
                };
            }
            return Some((best.map(|f| f.id), PathTaken::NoEdge));
        }
        // fast path 2: one covering facet in front of all others over the whole section
        for f in self.finfo.iter() {
            if covers(f)
                && self
                    .finfo
                    .iter()
                    .all(|g| g.id == f.id || beats_everywhere(f, g, sec))
            {
                return Some((Some(f.id), PathTaken::Cover));
            }
        }
        None
    }

    fn general_path(
        &mut self,
        frame: &Frame,
        convex: bool,
        section_area_n: f64,
        out: &mut Partition,
    ) -> Result<(), PartitionError> {
        let mtol = tol::PARTITION_MERGE_REL;
        self.arr.clear();
        let n = self.section.len();
        for k in 0..n {
            self.arr.add_segment(
                self.section[k],
                self.section[next(k, n)],
                [PointKind::SectionVertex; 2],
                true,
            );
        }
        for &(a, b, kinds) in &self.clipped {
            self.arr.add_segment(a, b, kinds, false);
        }
        for &(a, b) in &self.flips {
            self.arr.add_segment(a, b, [PointKind::Crossing; 2], false);
        }
        let nseg = self.arr.num_segments();
        let max_points = self.max_segments.saturating_mul(POINTS_PER_SEGMENT);
        self.arr.build(mtol, max_points).map_err(|e| match e {
            ArrangementError::TooManyPoints(_) => PartitionError::TooComplex { segments: nseg },
        })?;

        // Triangulate the arrangement.
        self.cdt.clear();
        self.handles.clear();
        let npts = self.arr.points.len();
        // insertion order: along a Morton curve so that spade's last-vertex hint keeps point
        // location walks short, section vertices last (a pixel's four corners are cocircular:
        // inserted first they send every incircle test to the slow exact path)
        self.morton.clear();
        for (k, p) in self.arr.points.iter().enumerate() {
            let key = if k < n {
                (1 << 48) + k as u64
            } else {
                morton(*p)
            };
            self.morton.push((key, k as u32));
        }
        self.morton.sort_unstable();
        let dummy = FixedVertexHandle::from_index(0);
        self.handles.resize(npts, dummy);
        for &(_, k) in &self.morton {
            let p = self.arr.points[k as usize];
            let h = self
                .cdt
                .insert(Point2::new(p.x, p.y))
                .map_err(|e| PartitionError::BadInput(format!("triangulation: {e:?}")))?;
            self.handles[k as usize] = h;
        }
        for (e, &border) in self.arr.edges.iter().zip(&self.arr.border_only) {
            // a convex section is the triangulation's hull: its border needs no constraints
            if convex && border {
                continue;
            }
            let (a, b) = (self.handles[e[0] as usize], self.handles[e[1] as usize]);
            if a == b {
                return Err(PartitionError::Failed("merged points coincide".into()));
            }
            if self.cdt.try_add_constraint(a, b).is_empty() {
                return Err(PartitionError::Failed(
                    "triangulation refused a constraint".into(),
                ));
            }
        }

        // Classify every triangle by its centroid; facets scanned front to back.
        self.sort_by_qmax();
        let regions = &mut out.regions;
        debug_assert!(regions.is_empty());
        let s2 = frame.s * frame.s;
        let mut total = 0.0;
        for face in self.cdt.inner_faces() {
            let [p0, p1, p2] = face.positions().map(|p| DVec2::new(p.x, p.y));
            let a2 = (p1 - p0).perp_dot(p2 - p0);
            if !(a2 > 0.0) {
                continue;
            }
            let cen = (p0 + p1 + p2) / 3.0;
            if !convex && !point_in_polygon(cen, &self.section) {
                continue;
            }
            let id = front_most(
                &self.finfo,
                &self.by_qmax,
                &self.fverts,
                &mut self.cover,
                cen,
            );
            let area = 0.5 * a2 * s2;
            total += 0.5 * a2;
            let tri = [frame.from(p0), frame.from(p1), frame.from(p2)];
            // a sliver (area at rounding level) can turn clockwise when mapped back to the
            // caller's coordinates: its area is counted, the triangle is not reported
            let keep = (tri[1] - tri[0]).perp_dot(tri[2] - tri[0]) > 0.0;
            let r = match regions.iter().position(|r| r.id == id) {
                Some(k) => &mut regions[k],
                None => {
                    regions.push(Region {
                        id,
                        area: 0.0,
                        triangles: self.spare.pop().unwrap_or_default(),
                    });
                    regions.last_mut().unwrap()
                }
            };
            r.area += area;
            if keep {
                r.triangles.push(tri);
            }
        }
        finish(out, total, section_area_n, s2)
    }

    /// Set every facet's `qmax` and list the facet indices by decreasing `qmax` in
    /// `self.by_qmax` (the depth test's scan order).
    fn sort_by_qmax(&mut self) {
        for f in self.finfo.iter_mut() {
            let q = f.q;
            f.qmax = self
                .section
                .iter()
                .map(|p| q.x * p.x + q.y * p.y + q.z)
                .fold(f64::NEG_INFINITY, f64::max);
        }
        self.by_qmax.clear();
        self.by_qmax.extend(0..self.finfo.len() as u32);
        let finfo = &self.finfo;
        self.by_qmax
            .sort_unstable_by(|&a, &b| finfo[b as usize].qmax.total_cmp(&finfo[a as usize].qmax));
    }

    /// Split path (convex section): cut the section into convex cells along the lines of the
    /// clipped facet edges (already in `self.lines`) and of the depth-flip segments, then label
    /// each cell at its vertex average and fan it into triangles.
    ///
    /// Why it is exact: a line only cuts the cells its segment's box overlaps, and afterwards no
    /// cell's interior meets that segment; so no facet edge and no depth-flip segment crosses a
    /// final cell, and each cell lies wholly inside or outside every facet with one depth order.
    fn split_path(
        &mut self,
        frame: &Frame,
        section_area_n: f64,
        out: &mut Partition,
    ) -> Result<(), PartitionError> {
        let ctol = tol::PARTITION_CUT_REL;
        for k in 0..self.flips.len() {
            let (a, b) = self.flips[k];
            self.lines.push(cut_line(a, b, a, b));
        }
        // step 1: one cell, the section
        self.cells.clear();
        self.cell_verts.clear();
        self.cell_verts.extend_from_slice(&self.section);
        let (bmin, bmax) = bounds(&self.section);
        self.cells.push(Cell {
            start: 0,
            len: self.section.len() as u32,
            bmin,
            bmax,
        });
        // step 2: every line cuts the cells its segment's box overlaps (cells made by this
        // line are not looked at again: they lie on one side of it). n lines make at most
        // 1 + n + n (n - 1) / 2 cells; rounding cannot make many more, so twice that is a hard
        // cap (on any doubt the triangulation decides)
        let nl = self.lines.len();
        let max_cells = 2 * (1 + nl + nl * nl.saturating_sub(1) / 2);
        for li in 0..nl {
            let line = self.lines[li];
            let m = self.cells.len();
            for ci in 0..m {
                let cell = self.cells[ci];
                if cell.bmax.x < line.bmin.x
                    || cell.bmin.x > line.bmax.x
                    || cell.bmax.y < line.bmin.y
                    || cell.bmin.y > line.bmax.y
                {
                    continue;
                }
                if let Some((a, b)) = cut_cell(
                    &mut self.cell_verts,
                    &mut self.side,
                    &mut self.right,
                    cell,
                    &line,
                    ctol,
                ) {
                    self.cells[ci] = a;
                    self.cells.push(b);
                }
            }
            if self.cells.len() > max_cells {
                return Err(PartitionError::Failed("split path: too many cells".into()));
            }
        }
        // step 3: label each cell, fan it into its region
        self.sort_by_qmax();
        let regions = &mut out.regions;
        debug_assert!(regions.is_empty());
        let s2 = frame.s * frame.s;
        let mut total = 0.0;
        for cell in &self.cells {
            let vs = &self.cell_verts[cell.start as usize..(cell.start + cell.len) as usize];
            let o = vs[0];
            let mut a2 = 0.0;
            let mut sum = o;
            for k in 1..vs.len() - 1 {
                a2 += (vs[k] - o).perp_dot(vs[k + 1] - o);
                sum += vs[k];
            }
            sum += vs[vs.len() - 1];
            if !(a2 > 0.0) {
                continue;
            }
            let cen = sum / vs.len() as f64;
            let id = front_most(
                &self.finfo,
                &self.by_qmax,
                &self.fverts,
                &mut self.cover,
                cen,
            );
            total += 0.5 * a2;
            let r = match regions.iter().position(|r| r.id == id) {
                Some(k) => &mut regions[k],
                None => {
                    regions.push(Region {
                        id,
                        area: 0.0,
                        triangles: self.spare.pop().unwrap_or_default(),
                    });
                    regions.last_mut().unwrap()
                }
            };
            r.area += 0.5 * a2 * s2;
            let t0 = frame.from(o);
            let mut prev = frame.from(vs[1]);
            for &p in &vs[2..] {
                let cur = frame.from(p);
                // collinear vertices give empty fan triangles; rounding slivers can turn
                // clockwise in the caller's coordinates: counted in the area, not reported
                if (prev - t0).perp_dot(cur - t0) > 0.0 {
                    r.triangles.push([t0, prev, cur]);
                }
                prev = cur;
            }
        }
        finish(out, total, section_area_n, s2)
    }

    /// The segment of the line `q_f = q_g` inside the section and both facets (facets that are
    /// not convex: their bounding boxes).
    fn flip_segment(
        &self,
        f: &FacetInfo,
        g: &FacetInfo,
        convex: bool,
        smin: DVec2,
        smax: DVec2,
    ) -> Option<(DVec2, DVec2)> {
        let dq = f.q - g.q;
        let nrm = DVec2::new(dq.x, dq.y);
        let len = nrm.length();
        if !(len > 0.0) {
            return None;
        }
        // closest point of the line to the origin and its direction
        let p0 = nrm * (-dq.z / (len * len));
        if p0.length() > 1.0 + tol::PARTITION_MERGE_REL {
            return None; // the section lies in the unit disk
        }
        let d = nrm.perp() / len;
        let (t0, t1) = (-2.0, 2.0);
        let (t0, t1) = if convex {
            clip_convex(p0, d, t0, t1, &self.section, 1.0)?
        } else {
            clip_box(p0, d, t0, t1, smin, smax)?
        };
        let mut range = (t0, t1);
        for h in [f, g] {
            range = if h.convex {
                let verts = &self.fverts[h.start..h.start + h.len];
                clip_convex(p0, d, range.0, range.1, verts, h.orient)?
            } else {
                clip_box(p0, d, range.0, range.1, h.bmin, h.bmax)?
            };
        }
        let (a, b) = (p0 + d * range.0, p0 + d * range.1);
        ((b - a).length() > tol::PARTITION_MERGE_REL).then_some((a, b))
    }
}

/// Morton (Z-order) key of a normalised point (the section lies in [-1, 1]^2), 2 x 24 bits.
fn morton(p: DVec2) -> u64 {
    let quant = |x: f64| (((x + 1.0) * 0.5).clamp(0.0, 1.0) * 16_777_215.0) as u64;
    let spread = |mut v: u64| {
        // interleave: bit i goes to bit 2i
        v &= 0xff_ffff;
        v = (v | (v << 16)) & 0x0000_ffff_0000_ffff;
        v = (v | (v << 8)) & 0x00ff_00ff_00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333_3333_3333;
        v = (v | (v << 1)) & 0x5555_5555_5555_5555;
        v
    };
    spread(quant(p.x)) | (spread(quant(p.y)) << 1)
}

/// Check the regions' areas (normalised `total` against the section's), sort them, set the
/// section area.
fn finish(
    out: &mut Partition,
    total: f64,
    section_area_n: f64,
    s2: f64,
) -> Result<(), PartitionError> {
    if !((total - section_area_n).abs() <= tol::PARTITION_AREA_REL * section_area_n) {
        return Err(PartitionError::Failed(format!(
            "area not conserved: {total} vs {section_area_n} (normalised)"
        )));
    }
    out.regions.sort_by_key(|r| r.id);
    out.section_area = section_area_n * s2;
    Ok(())
}

/// The cutting line through `a` and `b` (distinct), for the segment `p0 p1` on it.
fn cut_line(a: DVec2, b: DVec2, p0: DVec2, p1: DVec2) -> CutLine {
    let d = b - a;
    let n = d.perp() / d.length();
    let pad = DVec2::splat(tol::PARTITION_CUT_REL);
    CutLine {
        n,
        c: -n.dot(a),
        bmin: p0.min(p1) - pad,
        bmax: p0.max(p1) + pad,
    }
}

/// Cut a convex cell by a line into the part on its left (`n . p + c >= 0`) and the part on
/// its right, appended to `verts`; `None` unless vertices lie farther than `tol` on both sides
/// (a vertex within `tol` of the line goes to both parts, so no sliver thinner than `tol` is
/// made). The crossing point of an edge is computed from its end points in a canonical order,
/// so the two cells sharing an edge get the same point. `side` and `right` are scratch.
fn cut_cell(
    verts: &mut Vec<DVec2>,
    side: &mut Vec<f64>,
    right: &mut Vec<DVec2>,
    cell: Cell,
    line: &CutLine,
    tol: f64,
) -> Option<(Cell, Cell)> {
    let (start, len) = (cell.start as usize, cell.len as usize);
    // step 1: signed distances
    side.clear();
    let (mut pos, mut neg) = (false, false);
    for p in &verts[start..start + len] {
        let s = line.n.dot(*p) + line.c;
        pos |= s > tol;
        neg |= s < -tol;
        side.push(s);
    }
    if !(pos && neg) {
        return None;
    }
    // step 2: one walk around the cell; the left part goes to `verts`, the right to `right`
    right.clear();
    let first = verts.len();
    let (mut llo, mut lhi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    let (mut rlo, mut rhi) = (llo, lhi);
    let mut p = verts[start];
    let mut s = side[0];
    for k in 0..len {
        let k1 = next(k, len);
        let (q, t) = (verts[start + k1], side[k1]);
        if s >= -tol {
            verts.push(p);
            (llo, lhi) = (llo.min(p), lhi.max(p));
        }
        if s <= tol {
            right.push(p);
            (rlo, rhi) = (rlo.min(p), rhi.max(p));
        }
        if (s > tol && t < -tol) || (s < -tol && t > tol) {
            let x = if (p.x, p.y) <= (q.x, q.y) {
                p + (q - p) * (s / (s - t))
            } else {
                q + (p - q) * (t / (t - s))
            };
            verts.push(x);
            right.push(x);
            (llo, lhi) = (llo.min(x), lhi.max(x));
            (rlo, rhi) = (rlo.min(x), rhi.max(x));
        }
        (p, s) = (q, t);
    }
    let mid = verts.len();
    verts.extend_from_slice(right);
    let left = Cell {
        start: first as u32,
        len: (mid - first) as u32,
        bmin: llo,
        bmax: lhi,
    };
    let right = Cell {
        start: mid as u32,
        len: (verts.len() - mid) as u32,
        bmin: rlo,
        bmax: rhi,
    };
    debug_assert!(left.len >= 3 && right.len >= 3);
    Some((left, right))
}

/// Front-most id at `p`: largest inverse depth; ties within the depth tolerance go to the
/// lowest id. `by_qmax` lists facet indices by decreasing `qmax`; `cover` is scratch.
fn front_most(
    finfo: &[FacetInfo],
    by_qmax: &[u32],
    fverts: &[DVec2],
    cover: &mut Vec<(f64, u32)>,
    p: DVec2,
) -> Option<u32> {
    // step 1: covering facets, scanned by decreasing qmax until none can reach the best q
    cover.clear();
    let mut best: Option<(f64, f64)> = None; // (q, qtol)
    for &fi in by_qmax {
        let f = &finfo[fi as usize];
        if let Some((bq, bt)) = best
            && f.qmax < bq - (bt + f.qtol)
        {
            break; // this and all later facets are behind the best everywhere
        }
        if covers_point(f, p, fverts) {
            let q = f.q.x * p.x + f.q.y * p.y + f.q.z;
            cover.push((q, fi));
            if best.is_none_or(|(bq, _)| q > bq) {
                best = Some((q, f.qtol));
            }
        }
    }
    let (bq, bt) = best?;
    // step 2: lowest id among those tied with the best
    let mut id = u32::MAX;
    for &(q, fi) in cover.iter() {
        let f = &finfo[fi as usize];
        if f.id < id && bq - q <= bt + f.qtol {
            id = f.id;
        }
    }
    Some(id)
}

fn covers_point(f: &FacetInfo, p: DVec2, fverts: &[DVec2]) -> bool {
    p.cmpge(f.bmin).all()
        && p.cmple(f.bmax).all()
        && point_in_polygon(p, &fverts[f.start..f.start + f.len])
}

/// Finite and within [`tol::PARTITION_MAX_COORD`] (false for NaN: comparisons with NaN fail).
fn finite_bounded(p: DVec2) -> bool {
    p.x.abs() <= tol::PARTITION_MAX_COORD && p.y.abs() <= tol::PARTITION_MAX_COORD
}

/// Two facets have equal inverse depth over the whole unit-radius section (within their
/// rounding).
fn coplanar(f: &FacetInfo, g: &FacetInfo) -> bool {
    (f.q - g.q).abs().element_sum() <= f.qtol + g.qtol
}

/// The depth order of `f` and `g` strictly changes between the section's vertices.
fn flips_on(f: &FacetInfo, g: &FacetInfo, sec: &[DVec2]) -> bool {
    let t = f.qtol + g.qtol;
    let (mut pos, mut neg) = (false, false);
    for p in sec {
        let d = (f.q.x - g.q.x) * p.x + (f.q.y - g.q.y) * p.y + (f.q.z - g.q.z);
        pos |= d > t;
        neg |= d < -t;
    }
    pos && neg
}

/// `f` wins over `g` at every point of the (convex) section, by the rule of `front_most`.
fn beats_everywhere(f: &FacetInfo, g: &FacetInfo, sec: &[DVec2]) -> bool {
    if coplanar(f, g) {
        return f.id <= g.id;
    }
    let t = f.qtol + g.qtol;
    // affine difference: its minimum over a convex polygon is at a vertex
    sec.iter().all(|p| {
        let d = (f.q.x - g.q.x) * p.x + (f.q.y - g.q.y) * p.y + (f.q.z - g.q.z);
        d > t || (d >= -t && f.id <= g.id)
    })
}

/// The depth tie of facets `f` and `g` at point `p` of the caller's frame: their inverse
/// depths there within this of each other are a coplanar overlap (the lower id wins), as in
/// [`Partitioner::partition`] (which bounds the same rounding over the whole section). The
/// sum of the facets' [`Facet::inv_depth_err`] at `p` and
/// [`tol::PARTITION_DEPTH_ROUNDING_REL`] of `|a x| + |b y| + |c|` of each (the evaluation).
pub fn depth_tie(f: &Facet, g: &Facet, p: DVec2) -> f64 {
    let at = |h: &Facet| {
        let a = DVec3::new(p.x.abs(), p.y.abs(), 1.0);
        h.inv_depth_err.abs().dot(a) + tol::PARTITION_DEPTH_ROUNDING_REL * h.inv_depth.abs().dot(a)
    };
    at(f) + at(g)
}

/// `a + t (b - a)`, returning the end points bit-exactly at t = 0 and t = 1.
fn point_at(a: DVec2, b: DVec2, t: f64) -> DVec2 {
    if t == 0.0 {
        a
    } else if t == 1.0 {
        b
    } else {
        a + (b - a) * t
    }
}

/// Index after `k` in a cycle of `n` (no integer division in the hot loops).
#[inline]
fn next(k: usize, n: usize) -> usize {
    if k + 1 == n { 0 } else { k + 1 }
}

/// Signed area (positive counter-clockwise).
fn polygon_area(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    let o = poly[0];
    let mut a2 = 0.0;
    for w in poly[1..].windows(2) {
        a2 += (w[0] - o).perp_dot(w[1] - o);
    }
    0.5 * a2
}

fn bounds(poly: &[DVec2]) -> (DVec2, DVec2) {
    poly.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    )
}

/// Convex with orientation `orient` (+1 CCW, -1 CW); collinear vertices allowed.
fn is_convex_oriented(poly: &[DVec2], orient: f64) -> bool {
    let n = poly.len();
    if n < 3 {
        return true;
    }
    // the turn at each vertex, from the edge into it to the edge out of it
    let mut b = poly[n - 1];
    let mut e0 = b - poly[n - 2];
    for &c in poly {
        let e1 = c - b;
        let turn = e0.perp_dot(e1) * orient;
        // turn < -tol |e0| |e1| without square roots
        if turn < 0.0 && turn * turn > MERGE2 * e0.length_squared() * e1.length_squared() {
            return false;
        }
        (b, e0) = (c, e1);
    }
    true
}

fn is_convex(poly: &[DVec2]) -> bool {
    is_convex_oriented(poly, 1.0)
}

/// The line `p + t d` (`d != 0`) passes farther than `1 + margin` from the origin, so it misses
/// the normalised section (which lies in the unit disk: the frame's scale is the largest
/// distance of a section vertex from the centre) by more than `margin`.
fn misses_unit_disk(p: DVec2, d: DVec2, margin: f64) -> bool {
    // distance |d x p| / |d| > 1 + margin, squared: no square root
    let w = d.perp_dot(p);
    let r = 1.0 + margin;
    w * w > r * r * d.length_squared()
}

/// Parameter range of `p + t d`, `t` in `[t0, t1]`, inside the convex polygon `poly` of
/// orientation `orient` (Cyrus-Beck); `None` if empty.
fn clip_convex(
    p: DVec2,
    d: DVec2,
    mut t0: f64,
    mut t1: f64,
    poly: &[DVec2],
    orient: f64,
) -> Option<(f64, f64)> {
    let mut e0 = *poly.last()?;
    for &e1 in poly {
        let edge = (e1 - e0) * orient;
        // inside: f(t) = edge x (p + t d - e0) = f0 + fd t >= 0
        let f0 = edge.perp_dot(p - e0);
        let fd = edge.perp_dot(d);
        // divide only where an end of the current range is outside (f is affine in t)
        let (g0, g1) = (f0 + fd * t0, f0 + fd * t1);
        if g0 < 0.0 && g1 < 0.0 {
            return None;
        }
        if g0 < 0.0 {
            t0 = t0.max(-f0 / fd); // fd > 0 here
        } else if g1 < 0.0 {
            t1 = t1.min(-f0 / fd); // fd < 0 here
        }
        if !(t0 <= t1) {
            return None;
        }
        e0 = e1;
    }
    Some((t0, t1))
}

/// Parameter range of `p + t d`, `t` in `[t0, t1]`, inside the box (Liang-Barsky).
fn clip_box(
    p: DVec2,
    d: DVec2,
    mut t0: f64,
    mut t1: f64,
    lo: DVec2,
    hi: DVec2,
) -> Option<(f64, f64)> {
    for axis in 0..2 {
        let (pa, da) = (p[axis], d[axis]);
        if da == 0.0 {
            if pa < lo[axis] || pa > hi[axis] {
                return None;
            }
        } else {
            let (ta, tb) = ((lo[axis] - pa) / da, (hi[axis] - pa) / da);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        if !(t0 <= t1) {
            return None;
        }
    }
    Some((t0, t1))
}

/// `p` is inside the CCW convex polygon by more than `margin` from every edge line.
fn inside_convex_by(p: DVec2, poly: &[DVec2], margin: f64) -> bool {
    let Some(&last) = poly.last() else {
        return false;
    };
    let mut e0 = last;
    for &e1 in poly {
        let edge = e1 - e0;
        let c = edge.perp_dot(p - e0);
        // c > margin |edge| without a square root
        if !(c > 0.0 && c * c > margin * margin * edge.length_squared()) {
            return false;
        }
        e0 = e1;
    }
    true
}

/// Even-odd point in polygon. The edge test orders each edge's end points by y before
/// computing, so two polygons sharing an edge (in either direction) decide it identically.
fn point_in_polygon(p: DVec2, poly: &[DVec2]) -> bool {
    let Some(&last) = poly.last() else {
        return false;
    };
    let mut inside = false;
    // edges (a, b) walked with a rolling end point: no index arithmetic, no bounds checks
    let mut a = last;
    for &b in poly {
        if (a.y > p.y) != (b.y > p.y) {
            let (lo, hi) = if a.y < b.y { (a, b) } else { (b, a) };
            // p left of the upward edge: the ray to +x crosses it
            if (hi - lo).perp_dot(p - lo) > 0.0 {
                inside = !inside;
            }
        }
        a = b;
    }
    inside
}

/// Fan triangulation of a convex section in the caller's coordinates, counter-clockwise
/// (`rev`: the section is clockwise).
fn fan_into(section: &[DVec2], rev: bool, tris: &mut Vec<[DVec2; 3]>) {
    let n = section.len();
    let at = |k: usize| if rev { section[n - 1 - k] } else { section[k] };
    tris.clear();
    for k in 1..n.saturating_sub(1) {
        let t = [at(0), at(k), at(k + 1)];
        if (t[1] - t[0]).perp_dot(t[2] - t[0]) > 0.0 {
            tris.push(t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    fn facet(id: u32, verts: &[DVec2], q: DVec3) -> Facet {
        Facet {
            id,
            verts: verts.to_vec(),
            inv_depth: q,
            inv_depth_err: DVec3::ZERO,
        }
    }

    fn unit_square() -> Vec<DVec2> {
        vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)]
    }

    fn areas(p: &Partition) -> Vec<(Option<u32>, f64)> {
        p.regions.iter().map(|r| (r.id, r.area)).collect()
    }

    /// Run with and without fast paths; both must agree.
    fn both(section: &[DVec2], facets: &[Facet]) -> (Partition, PathTaken) {
        let mut fast = Partitioner::new();
        let a = fast.partition(section, facets).unwrap();
        let path = fast.last_path();
        let mut slow = Partitioner::new();
        slow.set_fast_paths(false);
        let b = slow.partition(section, facets).unwrap();
        assert_eq!(slow.last_path(), PathTaken::General);
        let (aa, bb) = (areas(&a), areas(&b));
        assert_eq!(aa.len(), bb.len(), "{aa:?} vs {bb:?}");
        for (x, y) in aa.iter().zip(&bb) {
            assert_eq!(x.0, y.0);
            assert!((x.1 - y.1).abs() <= 1e-12, "{aa:?} vs {bb:?}");
        }
        (a, path)
    }

    /// One reused `Partition` through a sequence of general, fast-path and failing calls
    /// gives exactly what fresh `partition` calls give; a failure leaves it empty.
    #[test]
    fn partition_into_reuses_buffers_and_matches_partition() {
        let sq = unit_square();
        let q = DVec3::new(0.0, 0.0, 1.0);
        let cases: Vec<Vec<Facet>> = vec![
            // two crossing triangles, different ids and depths (general path, 3 regions)
            vec![
                facet(1, &[v(-1.0, 0.3), v(2.0, 0.3), v(0.5, 2.0)], q),
                facet(2, &[v(0.4, -1.0), v(0.4, 2.0), v(-1.0, 0.5)], q * 2.0),
            ],
            // one covering triangle (fast path)
            vec![facet(3, &[v(-5.0, -5.0), v(5.0, -5.0), v(0.0, 5.0)], q)],
            // nothing
            vec![],
            // NaN: Err
            vec![facet(4, &[v(f64::NAN, 0.0), v(1.0, 0.0), v(0.0, 1.0)], q)],
            // one edge through the square
            vec![facet(5, &[v(-1.0, -1.0), v(2.0, 2.0), v(-1.0, 2.0)], q)],
        ];
        let mut reused = Partitioner::new();
        let mut out = Partition::default();
        for round in 0..2 {
            for (k, f) in cases.iter().enumerate() {
                let want = Partitioner::new().partition(&sq, f);
                let got = reused.partition_into(&sq, f, &mut out);
                match want {
                    Ok(w) => {
                        got.unwrap();
                        assert_eq!(out, w, "round {round} case {k}");
                    }
                    Err(e) => {
                        assert_eq!(got, Err(e));
                        assert!(out.regions.is_empty() && out.section_area == 0.0);
                    }
                }
            }
        }
    }

    #[test]
    fn point_in_polygon_is_exactly_once_across_a_shared_edge() {
        // two triangles sharing the edge (0,0)-(1,0.3), given in opposite directions
        let t1 = [v(0.0, 0.0), v(1.0, 0.3), v(0.2, 1.0)];
        let t2 = [v(1.0, 0.3), v(0.0, 0.0), v(0.7, -1.0)];
        let mut s = 12345u64;
        for _ in 0..20000 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = (s >> 11) as f64 / (1u64 << 53) as f64;
            // points on or within rounding of the shared edge
            let p = v(x, 0.3 * x + ((s & 7) as f64 - 3.5) * 1e-17);
            let a = point_in_polygon(p, &t1);
            let b = point_in_polygon(p, &t2);
            if x > 1e-9 && x < 1.0 - 1e-9 {
                assert!(a != b, "point {p:?} in both or neither");
            }
        }
    }

    #[test]
    fn clip_convex_and_box_agree_on_a_square() {
        let sq = unit_square();
        let (p, d) = (v(-1.0, 0.25), v(3.0, 0.5));
        let a = clip_convex(p, d, 0.0, 1.0, &sq, 1.0).unwrap();
        let b = clip_box(p, d, 0.0, 1.0, v(0.0, 0.0), v(1.0, 1.0)).unwrap();
        assert!((a.0 - 1.0 / 3.0).abs() < 1e-15 && (a.1 - 2.0 / 3.0).abs() < 1e-15);
        assert!((a.0 - b.0).abs() < 1e-15 && (a.1 - b.1).abs() < 1e-15);
        assert!(clip_convex(v(-1.0, 2.0), v(3.0, 0.0), 0.0, 1.0, &sq, 1.0).is_none());
    }

    fn cell_of(verts: &[DVec2], c: Cell) -> Vec<DVec2> {
        verts[c.start as usize..(c.start + c.len) as usize].to_vec()
    }

    #[test]
    fn cut_cell_splits_a_square_exactly_and_leaves_touching_lines_alone() {
        let sq = unit_square();
        let (lo, hi) = bounds(&sq);
        let whole = Cell {
            start: 0,
            len: 4,
            bmin: lo,
            bmax: hi,
        };
        let tol = tol::PARTITION_CUT_REL;
        let (mut side, mut right) = (Vec::new(), Vec::new());
        // the line y = 0.25 + 0.5 x (left of it: above)
        let line = cut_line(v(0.0, 0.25), v(1.0, 0.75), v(0.0, 0.25), v(1.0, 0.75));
        let mut verts = sq.clone();
        let (a, b) = cut_cell(&mut verts, &mut side, &mut right, whole, &line, tol).unwrap();
        let (pa, pb) = (cell_of(&verts, a), cell_of(&verts, b));
        assert!((polygon_area(&pa) - 0.5).abs() < 1e-15, "{pa:?}");
        assert!((polygon_area(&pb) - 0.5).abs() < 1e-15, "{pb:?}");
        assert!(pa.iter().all(|p| p.y >= 0.25 + 0.5 * p.x - 1e-15));
        assert!(pb.iter().all(|p| p.y <= 0.25 + 0.5 * p.x + 1e-15));
        assert_eq!((a.bmin, a.bmax), bounds(&pa));
        // through two opposite corners: both parts are triangles sharing the corners
        let diag = cut_line(v(0.0, 0.0), v(1.0, 1.0), v(0.0, 0.0), v(1.0, 1.0));
        let mut verts = sq.clone();
        let (a, b) = cut_cell(&mut verts, &mut side, &mut right, whole, &diag, tol).unwrap();
        assert_eq!((a.len, b.len), (3, 3));
        // along an edge, through one corner only, or within tol of a corner: no cut
        for (p, q) in [
            (v(0.0, 0.0), v(1.0, 0.0)),
            (v(1.0, 0.0), v(2.0, 1.0)),
            (v(-1.0, 1.0 - 0.5 * tol), v(1.0, -1.0 - 0.5 * tol)),
        ] {
            let l = cut_line(p, q, p, q);
            let mut verts = sq.clone();
            assert!(cut_cell(&mut verts, &mut side, &mut right, whole, &l, tol).is_none());
            assert_eq!(verts.len(), 4);
        }
    }

    #[test]
    fn misses_unit_disk_only_when_the_line_clears_the_disk() {
        let m = 1e-10;
        // tangent lines (distance 1) and lines within the margin of tangent do not miss
        assert!(!misses_unit_disk(v(1.0, -5.0), v(0.0, 2.0), m));
        assert!(!misses_unit_disk(v(-5.0, -1.0 - 5e-11), v(3.0, 0.0), m));
        assert!(!misses_unit_disk(v(0.3, 0.2), v(1.0, 1.0), m));
        assert!(misses_unit_disk(v(-5.0, 1.0 + 2e-10), v(3.0, 0.0), m));
        assert!(misses_unit_disk(v(30.0, -20.0), v(-1.0, 2.5), m));
        // it agrees with the clip against a polygon inscribed in the unit disk
        let oct: Vec<DVec2> = (0..8)
            .map(|k| {
                let a = k as f64 * std::f64::consts::FRAC_PI_4 + 0.1;
                v(a.cos(), a.sin())
            })
            .collect();
        let mut rnd = crate::testutil::uniforms(99, -2.0, 2.0);
        let mut missed = 0;
        for _ in 0..4000 {
            let (p, d) = (v(rnd(), rnd()), v(rnd(), rnd()));
            if misses_unit_disk(p, d, m) {
                missed += 1;
                assert!(
                    clip_convex(p, d, -1e3, 1e3, &oct, 1.0).is_none(),
                    "{p:?} {d:?}"
                );
            }
        }
        assert!(missed > 100, "{missed}");
    }

    #[test]
    fn morton_interleaves_bits() {
        assert_eq!(morton(v(-1.0, -1.0)), 0);
        assert_eq!(morton(v(1.0, -1.0)), 0x5555_5555_5555 & ((1 << 48) - 1));
        assert_eq!(morton(v(-1.0, 1.0)), 0xaaaa_aaaa_aaaa & ((1 << 48) - 1));
        // the lower-left quadrant comes before the lower-right, then the upper ones
        let (a, b, c) = (
            morton(v(-0.5, -0.5)),
            morton(v(0.5, -0.5)),
            morton(v(-0.5, 0.5)),
        );
        assert!(a < b && b < c);
    }

    #[test]
    fn no_facets_is_one_empty_region() {
        let (p, path) = both(&unit_square(), &[]);
        assert_eq!(path, PathTaken::NoEdge);
        assert_eq!(areas(&p), vec![(None, 1.0)]);
        assert_eq!(p.regions[0].triangles.len(), 2);
    }

    #[test]
    fn covering_facet_takes_the_no_edge_path() {
        let big = facet(
            7,
            &[v(-5.0, -5.0), v(5.0, -5.0), v(0.0, 9.0)],
            DVec3::new(0.0, 0.0, 1.0),
        );
        let (p, path) = both(&unit_square(), &[big]);
        assert_eq!(path, PathTaken::NoEdge);
        assert_eq!(areas(&p), vec![(Some(7), 1.0)]);
    }

    #[test]
    fn front_covering_facet_takes_the_cover_path() {
        let big = facet(
            7,
            &[v(-5.0, -5.0), v(5.0, -5.0), v(0.0, 9.0)],
            DVec3::new(0.0, 0.0, 2.0),
        );
        let small = facet(
            3,
            &[v(0.2, 0.2), v(0.8, 0.2), v(0.5, 0.9)],
            DVec3::new(0.0, 0.0, 1.0),
        );
        let (p, path) = both(&unit_square(), &[small, big]);
        assert_eq!(path, PathTaken::Cover);
        assert_eq!(areas(&p), vec![(Some(7), 1.0)]);
    }

    #[test]
    fn depth_flip_of_covering_facets_takes_the_split_path() {
        let cover = [v(-5.0, -5.0), v(5.0, -5.0), v(0.0, 9.0)];
        let a = facet(1, &cover, DVec3::new(1.0, 0.0, 1.0)); // q = x + 1
        let b = facet(2, &cover, DVec3::new(-1.0, 0.0, 2.0)); // q = 2 - x
        let (p, path) = both(&unit_square(), &[a, b]);
        assert_eq!(path, PathTaken::Split);
        let ar = areas(&p);
        assert_eq!(ar.len(), 2);
        assert!(
            (ar[0].1 - 0.5).abs() < 1e-14 && (ar[1].1 - 0.5).abs() < 1e-14,
            "{ar:?}"
        );
    }

    #[test]
    fn inner_triangle_with_only_diagonal_edges_does_not_cover_the_section() {
        // a hexagon of id 1 fanned around a small inner triangle (all of whose edges are
        // internal diagonals), the section larger than the hexagon, a far facet of id 2 behind
        let q = DVec3::new(0.0, 0.0, 2.0);
        let (a, b, c) = (v(0.45, 0.45), v(0.55, 0.45), v(0.5, 0.55));
        let (pa, pb, pc) = (v(0.3, 0.3), v(0.7, 0.3), v(0.5, 0.75));
        let f = vec![
            facet(1, &[a, b, c], q),
            facet(1, &[a, pa, pb, b], q),
            facet(1, &[b, pb, pc, c], q),
            facet(1, &[c, pc, pa, a], q),
            facet(
                2,
                &[v(-5.0, -5.0), v(5.0, -5.0), v(0.0, 9.0)],
                DVec3::new(0.0, 0.0, 1.0),
            ),
        ];
        let (p, path) = both(&unit_square(), &f);
        assert_eq!(path, PathTaken::Split);
        let hex = polygon_area(&[pa, pb, pc]);
        let ar = areas(&p);
        assert!(
            (ar[0].1 - hex).abs() < 1e-14 && (ar[1].1 - (1.0 - hex)).abs() < 1e-14,
            "{ar:?}"
        );
    }

    #[test]
    fn quad_of_two_triangles_with_one_id_keeps_the_fast_path() {
        // the diagonal crosses the section but is internal: not inserted
        let q = DVec3::new(0.1, 0.2, 1.0);
        let t1 = facet(4, &[v(-3.0, -3.0), v(4.0, -3.0), v(4.0, 4.0)], q);
        let t2 = facet(4, &[v(-3.0, -3.0), v(4.0, 4.0), v(-3.0, 4.0)], q);
        let (p, path) = both(&unit_square(), &[t1, t2]);
        assert_eq!(path, PathTaken::NoEdge);
        assert_eq!(areas(&p), vec![(Some(4), 1.0)]);
    }
}
