//! The point-ray renderer (`--method ray`), the Monte Carlo reference of svazek.
//!
//! Per pixel: `spp` stratified jittered film samples over the pixel square (box filter, the
//! default) or over the disk about the pixel centre (`Filter::Disk`, the stratified square
//! through the concentric map), each traced and shaded ([`shade_hit`]); the pixel is their
//! plain average. A pixel traces its primary rays in packets of four, then the shadow rays
//! of all its samples together ([`Deferred`]), and shades in sample order, so the result is
//! bit for bit that of tracing and shading one sample at a time. Pixels are rendered in 16x16
//! tiles with rayon; each pixel has its own generator (seed, i, j), so images are bit-identical
//! for any thread count. Depth Z is the distance along forward of the hit of the pixel-centre
//! ray, 0 where that ray hits nothing (background).
//!
//! The `shadow` layer is the box-filtered unoccluded fraction of the area lights' area: per
//! film sample, the area of the area lights that the shaded point sees (above its horizon, in
//! front of the light, unblocked) over their total area, averaged like the radiance. Film
//! samples that hit nothing, flat shading and scenes without area lights count 0. Exact with
//! `--shadows exact`, a Monte Carlo estimate (the unblocked samples' weights) otherwise.

use crate::kdtree::{Hit, PACKET, Ray};
use crate::output::Image;
use crate::sampling::{Purpose, Rng, stratified_2d};
use crate::shading::{
    Deferred, Filter, RayCounts, RenderContext, Scratch, Shaded, finish_shade, record_shade,
    shade_hit,
};
use glam::{DVec2, DVec3};
use rayon::prelude::*;

/// Side of the square tiles handed to rayon workers.
pub const TILE: u32 = 16;

/// The result of a render: pixel-indexed (row-major, j down) linear radiance and depth.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[f32; 3]>,
    /// Depth along forward of the pixel-centre hit; 0 for background.
    pub depth: Vec<f32>,
    /// The `shadow` layer (module doc); empty when a renderer does not produce it.
    pub shadow: Vec<f32>,
    pub counts: RayCounts,
}

impl Rendered {
    /// A black `w` x `h` image with all three layers and no rays counted.
    fn blank(w: u32, h: u32) -> Self {
        let n = (w as usize) * (h as usize);
        Rendered {
            width: w,
            height: h,
            rgb: vec![[0.0; 3]; n],
            depth: vec![0.0; n],
            shadow: vec![0.0; n],
            counts: RayCounts::default(),
        }
    }

    /// Writes tile `t`'s row-major layers into the image and adds its ray counts.
    fn put(
        &mut self,
        t: &Tile,
        rgb: &[[f32; 3]],
        depth: &[f32],
        shadow: &[f32],
        counts: &RayCounts,
    ) {
        t.scatter(&mut self.rgb, self.width, rgb);
        t.scatter(&mut self.depth, self.width, depth);
        t.scatter(&mut self.shadow, self.width, shadow);
        self.counts.add(counts);
    }

    /// The image to write: RGB plus the depth as layer `Z` and, when present, the unoccluded
    /// fraction as layer `shadow` (EXR only).
    pub fn to_image(&self) -> Image {
        let mut layers = vec![("Z".into(), self.depth.clone())];
        if !self.shadow.is_empty() && self.shadow.len() == self.depth.len() {
            layers.push(("shadow".into(), self.shadow.clone()));
        }
        Image {
            width: self.width,
            height: self.height,
            rgb: self.rgb.clone(),
            layers,
        }
    }
}

/// Radiance along one primary ray through film point (x, y) (0 for background).
pub fn trace_film_point(
    ctx: &RenderContext,
    x: f64,
    y: f64,
    rng: &mut Rng,
    scratch: &mut Scratch,
    counts: &mut RayCounts,
) -> DVec3 {
    let ray = ctx.frame.primary_ray(x, y);
    counts.primary += 1;
    let Some(hit) = ctx.kd.intersect(&ray, 0.0, f64::INFINITY) else {
        return DVec3::ZERO;
    };
    let (point, normal) = surface(ctx, &hit);
    shade_hit(ctx, point, normal, hit.tri, -ray.dir, rng, scratch, counts)
}

/// The primary rays through film points `film` and their closest hits, traced in packets
/// of four (the samples of one pixel are coherent); the same hits as ray by ray.
fn trace_film_points(
    ctx: &RenderContext,
    film: &[(f64, f64)],
    out: &mut Vec<(Ray, Option<Hit>)>,
    counts: &mut RayCounts,
) {
    out.clear();
    counts.primary += film.len() as u64;
    let mut chunks = film.chunks_exact(PACKET);
    for c in &mut chunks {
        let rays: [Ray; PACKET] = std::array::from_fn(|l| ctx.frame.primary_ray(c[l].0, c[l].1));
        let hits = ctx
            .kd
            .intersect4(&rays, [0.0; PACKET], [f64::INFINITY; PACKET]);
        out.extend(rays.into_iter().zip(hits));
    }
    for &(x, y) in chunks.remainder() {
        let ray = ctx.frame.primary_ray(x, y);
        out.push((ray, ctx.kd.intersect(&ray, 0.0, f64::INFINITY)));
    }
}

/// [`shade_hit`] along primary ray `ray` with closest hit `hit` up to its shadow rays,
/// which wait in `d` (0 for background).
fn record_traced(
    ctx: &RenderContext,
    ray: &Ray,
    hit: Option<Hit>,
    rng: &mut Rng,
    scratch: &mut Scratch,
    d: &mut Deferred,
    counts: &mut RayCounts,
) -> Shaded {
    let Some(hit) = hit else {
        return Shaded::Done(DVec3::ZERO);
    };
    let (point, normal) = surface(ctx, &hit);
    record_shade(
        ctx, point, normal, hit.tri, -ray.dir, rng, scratch, d, counts,
    )
}

/// The hit point, from the triangle's barycentrics (more accurate than origin + t dir), and
/// the triangle's (unnormalised) geometric normal.
fn surface(ctx: &RenderContext, hit: &Hit) -> (DVec3, DVec3) {
    let [a, b, c] = ctx.kd.triangle(hit.tri);
    let point = a * (1.0 - hit.u - hit.v) + b * hit.u + c * hit.v;
    (point, (b - a).cross(c - a))
}

/// The filtered radiance of pixel (i, j) with `ctx.opts.filter`: the mean of `spp`
/// stratified jittered samples over the pixel square (box) or the disk about the pixel centre
/// (disk, by the concentric map of the stratified square). Deterministic in (seed, i, j);
/// never NaN or infinite.
pub fn render_pixel(
    ctx: &RenderContext,
    i: u32,
    j: u32,
    scratch: &mut Scratch,
    counts: &mut RayCounts,
) -> DVec3 {
    render_pixel_with_shadow(ctx, i, j, scratch, counts).0
}

/// [`render_pixel`] and the pixel's `shadow` value (module doc), from the same samples.
pub fn render_pixel_with_shadow(
    ctx: &RenderContext,
    i: u32,
    j: u32,
    scratch: &mut Scratch,
    counts: &mut RayCounts,
) -> (DVec3, f64) {
    render_pixel_filtered_with_shadow(ctx, i, j, ctx.opts.filter, scratch, counts)
}

/// Shirley-Chiu concentric map of the unit square onto the unit disk (area-preserving up to
/// a constant, so stratification of the square carries over to the disk).
pub fn concentric_disk(s: DVec2) -> DVec2 {
    let (a, b) = (2.0 * s.x - 1.0, 2.0 * s.y - 1.0);
    if a == 0.0 && b == 0.0 {
        return DVec2::ZERO;
    }
    let q = std::f64::consts::FRAC_PI_4;
    let (r, phi) = if a.abs() > b.abs() {
        (a, q * (b / a))
    } else {
        (b, 2.0 * q - q * (a / b))
    };
    DVec2::new(phi.cos(), phi.sin()) * r
}

/// [`render_pixel`] with an explicit filter (the cone renderer's fallback uses its disk).
pub fn render_pixel_filtered(
    ctx: &RenderContext,
    i: u32,
    j: u32,
    filter: Filter,
    scratch: &mut Scratch,
    counts: &mut RayCounts,
) -> DVec3 {
    render_pixel_filtered_with_shadow(ctx, i, j, filter, scratch, counts).0
}

/// [`render_pixel_filtered`] and the pixel's `shadow` value, from the same samples.
pub fn render_pixel_filtered_with_shadow(
    ctx: &RenderContext,
    i: u32,
    j: u32,
    filter: Filter,
    scratch: &mut Scratch,
    counts: &mut RayCounts,
) -> (DVec3, f64) {
    let mut rng = Rng::for_pixel(ctx.opts.seed, i, j, Purpose::Pixel);
    let spp = ctx.opts.spp.max(1);
    let mut film = Vec::with_capacity(spp as usize);
    stratified_2d(spp, &mut rng, &mut film);
    let mut points = std::mem::take(&mut scratch.film_points);
    points.clear();
    points.extend(film.iter().map(|s| match filter {
        Filter::Box => (f64::from(i) + s.x, f64::from(j) + s.y),
        Filter::Disk { radius } => {
            let d = concentric_disk(*s) * radius;
            (f64::from(i) + 0.5 + d.x, f64::from(j) + 0.5 + d.y)
        }
    }));
    // Step 1: all primary rays of the pixel (tracing draws no random numbers, so the
    // shading below sees the generator exactly as sample by sample).
    let mut traced = std::mem::take(&mut scratch.primary);
    trace_film_points(ctx, &points, &mut traced, counts);
    // Step 2: shade in sample order up to the shadow rays, which wait in `d` (the same
    // random numbers in the same order as sample by sample).
    let mut d = std::mem::take(&mut scratch.deferred);
    let mut shaded = std::mem::take(&mut scratch.shaded);
    d.clear();
    shaded.clear();
    for (ray, hit) in &traced {
        shaded.push(record_traced(
            ctx, ray, *hit, &mut rng, scratch, &mut d, counts,
        ));
    }
    // Step 3: the shadow rays of all samples together, in packets.
    d.trace(&ctx.kd);
    // Step 4: the radiance of each sample, in sample order. Running mean: exact when all
    // samples are equal (flat shading inside one polygon).
    let mut mean = DVec3::ZERO;
    let mut shadow = 0.0;
    for (k, &s) in shaded.iter().enumerate() {
        scratch.reset_lit();
        let l = finish_shade(s, &d, scratch);
        debug_assert!(l.is_finite(), "non-finite radiance at {:?}", points[k]);
        mean += (l - mean) / (k + 1) as f64;
        let f = scratch.lit_fraction();
        shadow += (f - shadow) / (k + 1) as f64;
    }
    scratch.primary = traced;
    scratch.film_points = points;
    scratch.deferred = d;
    scratch.shaded = shaded;
    (sanitise(mean), fix(shadow, 1.0))
}

/// Depth along forward of the pixel-centre hit of pixel (i, j), in the scene's units (clamped
/// to the positive f32 range); 0 for background.
pub fn pixel_depth(ctx: &RenderContext, i: u32, j: u32, counts: &mut RayCounts) -> f64 {
    let ray = ctx
        .frame
        .primary_ray(f64::from(i) + 0.5, f64::from(j) + 0.5);
    counts.primary += 1;
    // The ray's forward component is 1, so t is the depth.
    match ctx.kd.intersect(&ray, 0.0, f64::INFINITY) {
        // Clamped to the f32 range: the depth layer is f32 (an EXR channel), and a scene
        // beyond 3.4e38 would otherwise write infinities, one below 1.4e-45 zeros (which
        // read as background).
        Some(h) if h.t.is_finite() => ctx
            .world_length(h.t)
            .clamp(f64::from(f32::from_bits(1)), f64::from(f32::MAX)),
        _ => 0.0,
    }
}

/// Zero for NaN, infinities clamped to the largest f32 (so the f32 image is finite too).
pub fn sanitise(v: DVec3) -> DVec3 {
    let m = f64::from(f32::MAX);
    DVec3::new(fix(v.x, m), fix(v.y, m), fix(v.z, m))
}

fn fix(x: f64, m: f64) -> f64 {
    if x.is_nan() { 0.0 } else { x.clamp(-m, m) }
}

/// Renders the whole image with point rays on the current rayon pool. `progress` is called
/// with the number of pixels of each finished tile.
pub fn render(ctx: &RenderContext, progress: &(dyn Fn(u64) + Sync)) -> Rendered {
    let (w, h) = (ctx.frame.width, ctx.frame.height);
    // Each tile renders into its own buffers (with a fresh scratch), put back in tile order.
    let tiles = render_tiles(
        w,
        h,
        TILE,
        || (),
        |_, t| {
            let mut scratch = Scratch::default();
            let mut counts = RayCounts::default();
            let n = t.len();
            let (mut rgb, mut depth) = (Vec::with_capacity(n), Vec::with_capacity(n));
            let mut shadow = Vec::with_capacity(n);
            for j in t.y0..t.y1 {
                for i in t.x0..t.x1 {
                    let (l, f) = render_pixel_with_shadow(ctx, i, j, &mut scratch, &mut counts);
                    rgb.push([l.x as f32, l.y as f32, l.z as f32]);
                    shadow.push(f as f32);
                    let z = pixel_depth(ctx, i, j, &mut counts);
                    depth.push(fix(z, f64::from(f32::MAX)) as f32);
                }
            }
            (rgb, depth, shadow, counts)
        },
        progress,
    );
    let mut out = Rendered::blank(w, h);
    for (t, (rgb, depth, shadow, counts)) in tiles {
        out.put(&t, &rgb, &depth, &shadow, &counts);
    }
    out
}

/// One tile's layers as the beam and cone renderers make them (row-major within the tile),
/// with the renderer's own statistics `S`.
pub(crate) struct TileLayers<S> {
    pub rgb: Vec<[f32; 3]>,
    pub depth: Vec<f32>,
    pub shadow: Vec<f32>,
    pub fallback: Vec<f32>,
    pub regions: Vec<f32>,
    pub counts: RayCounts,
    pub stats: S,
}

/// The tiles of a `w` x `h` render put together in image order: the image, its `fallback`
/// and `regions` layers, and the tiles' statistics summed with `add` (in tile order, so the
/// sums do not depend on the thread count).
pub(crate) fn assemble_layers<S: Default>(
    w: u32,
    h: u32,
    tiles: Vec<(Tile, TileLayers<S>)>,
    add: impl Fn(&mut S, &S),
) -> (Rendered, Vec<f32>, Vec<f32>, S) {
    let n = (w as usize) * (h as usize);
    let mut image = Rendered::blank(w, h);
    let (mut fallback, mut regions) = (vec![0.0; n], vec![0.0; n]);
    let mut stats = S::default();
    for (t, o) in tiles {
        image.put(&t, &o.rgb, &o.depth, &o.shadow, &o.counts);
        t.scatter(&mut fallback, w, &o.fallback);
        t.scatter(&mut regions, w, &o.regions);
        add(&mut stats, &o.stats);
    }
    (image, fallback, regions, stats)
}

/// One tile of a render: the pixels `[x0, x1) x [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Tile {
    /// Number of pixels.
    pub fn len(&self) -> usize {
        ((self.x1 - self.x0) as usize) * ((self.y1 - self.y0) as usize)
    }

    /// True for a tile without pixels (never made by [`render_tiles`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Copies the tile's row-major values `src` into the row-major image `dst` of width `w`.
    pub fn scatter<T: Copy>(&self, dst: &mut [T], w: u32, src: &[T]) {
        debug_assert_eq!(src.len(), self.len());
        scatter_tile(dst, w, self.x0, self.y0, (self.x1 - self.x0) as usize, src);
    }
}

/// Renders the tiles of a `w` x `h` image (squares of `size` pixels in row-major order, the
/// last column and row cut to the image) on the current rayon pool. `f` renders one tile
/// with a per-worker state made by `init`; `progress` gets each finished tile's pixel count.
/// The results come back in tile order, whatever the thread count. Every renderer's tile
/// loop is this one.
pub fn render_tiles<S, O: Send>(
    w: u32,
    h: u32,
    size: u32,
    init: impl Fn() -> S + Sync + Send,
    f: impl Fn(&mut S, Tile) -> O + Sync + Send,
    progress: &(dyn Fn(u64) + Sync),
) -> Vec<(Tile, O)> {
    let size = size.max(1);
    let (tx, ty) = (w.div_ceil(size), h.div_ceil(size));
    (0..tx * ty)
        .into_par_iter()
        .map_init(init, |state, t| {
            let (x0, y0) = ((t % tx) * size, (t / tx) * size);
            let tile = Tile {
                x0,
                y0,
                x1: (x0 + size).min(w),
                y1: (y0 + size).min(h),
            };
            let out = f(state, tile);
            progress(tile.len() as u64);
            (tile, out)
        })
        .collect()
}

/// [`render`] on a rayon pool of `threads` workers (0: the global pool, all cores).
pub fn render_with_threads(
    ctx: &RenderContext,
    threads: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Rendered, String> {
    in_pool(threads, || render(ctx, progress))
}

/// Runs `f` on a rayon pool of `threads` workers (0: the global pool, all cores). Every
/// renderer's `render_with_threads` goes through here.
pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> Result<T, String> {
    if threads == 0 {
        return Ok(f());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("cannot start {threads} threads: {e}"))?;
    Ok(pool.install(f))
}

/// Copies a tile's values `src` (row-major, rows of `row` values) into the row-major image
/// `dst` of width `w`, with the tile's top-left pixel at (x0, y0).
fn scatter_tile<T: Copy>(dst: &mut [T], w: u32, x0: u32, y0: u32, row: usize, src: &[T]) {
    for (r, line) in src.chunks(row).enumerate() {
        let at = (y0 as usize + r) * w as usize + x0 as usize;
        dst[at..at + row].copy_from_slice(line);
    }
}

/// Synthetic scenes built in code, for tests and benchmarks (the real Cornell box comes from
/// the scene loader).
pub mod test_scenes {
    use crate::scene::{Camera, Material, Scene};
    use glam::DVec3;

    /// Adds the axis-aligned box [lo, hi] as 5 or 6 quads (`skip_bottom` leaves the face at
    /// y = lo.y out, for blocks standing on a floor), normals pointing outwards.
    pub fn add_box(s: &mut Scene, lo: DVec3, hi: DVec3, m: u32, skip_bottom: bool) {
        let c = |x: bool, y: bool, z: bool| {
            DVec3::new(
                if x { hi.x } else { lo.x },
                if y { hi.y } else { lo.y },
                if z { hi.z } else { lo.z },
            )
        };
        let (f, t) = (false, true);
        let mut faces = vec![
            [c(t, f, f), c(t, t, f), c(t, t, t), c(t, f, t)], // +x
            [c(f, f, f), c(f, f, t), c(f, t, t), c(f, t, f)], // -x
            [c(f, t, f), c(f, t, t), c(t, t, t), c(t, t, f)], // +y
            [c(f, f, t), c(t, f, t), c(t, t, t), c(f, t, t)], // +z
            [c(f, f, f), c(f, t, f), c(t, t, f), c(t, f, f)], // -z
        ];
        if !skip_bottom {
            faces.push([c(f, f, f), c(t, f, f), c(t, f, t), c(f, f, t)]); // -y
        }
        for q in faces {
            s.add_polygon(&q, m);
        }
    }

    /// A Cornell-like box: the 555-unit room open at z = 0 toward the camera at z = -800, red
    /// wall at x = 555 (image left), green at x = 0, a ceiling light (radiance [17, 12, 4]
    /// emitting downwards, 0.5 units below the ceiling) and two blocks.
    pub fn cornell_like(width: u32, height: u32) -> Scene {
        let cam = Camera {
            eye: DVec3::new(278.0, 273.0, -800.0),
            target: DVec3::new(278.0, 273.0, 0.0),
            up: DVec3::Y,
            fov_y_deg: 37.0,
        };
        let mut s = Scene::new(cam, width, height);
        let mat = |s: &mut Scene, name: &str, albedo: DVec3| {
            s.add_material(Material {
                name: name.into(),
                albedo,
                emission: DVec3::ZERO,
            })
        };
        let white = mat(&mut s, "white", DVec3::new(0.73, 0.73, 0.73));
        let red = mat(&mut s, "red", DVec3::new(0.63, 0.065, 0.05));
        let green = mat(&mut s, "green", DVec3::new(0.14, 0.45, 0.09));
        let light = s.add_material(Material {
            name: "light".into(),
            albedo: DVec3::splat(0.78),
            emission: DVec3::new(17.0, 12.0, 4.0),
        });
        let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
        let (w, h, d) = (555.0, 548.8, 559.2);
        // Inward-facing walls (normals point into the room).
        s.add_polygon(
            &[p(0., 0., 0.), p(0., 0., d), p(w, 0., d), p(w, 0., 0.)],
            white,
        ); // floor
        s.add_polygon(&[p(0., h, 0.), p(w, h, 0.), p(w, h, d), p(0., h, d)], white); // ceiling
        s.add_polygon(&[p(0., 0., d), p(0., h, d), p(w, h, d), p(w, 0., d)], white); // back
        s.add_polygon(&[p(w, 0., 0.), p(w, 0., d), p(w, h, d), p(w, h, 0.)], red); // x = 555
        s.add_polygon(
            &[p(0., 0., 0.), p(0., h, 0.), p(0., h, d), p(0., 0., d)],
            green,
        ); // x = 0
        // Light facing down (-y).
        let ly = h - 0.5;
        s.add_polygon(
            &[
                p(213., ly, 227.),
                p(343., ly, 227.),
                p(343., ly, 332.),
                p(213., ly, 332.),
            ],
            light,
        );
        add_box(&mut s, p(290., 0., 250.), p(450., 330., 420.), white, true);
        add_box(&mut s, p(90., 0., 70.), p(250., 165., 230.), white, true);
        s
    }
}
