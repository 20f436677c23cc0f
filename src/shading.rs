//! Render options and the radiance of visible surface points (direct light only).
//!
//! Surfaces are two-sided Lambertian (BRDF albedo / pi, the normal flipped to face the viewer);
//! point lights give I cos / r^2 with a hard shadow ray; area lights are integrated with
//! `light_samples` stratified area samples (geometry term cos_s cos_l / r^2, one-sided emission
//! from the light polygon's front; a folded light's from each triangle's own front, see
//! [`LightInfo::Area`]), each with a shadow ray that stops short of the light.
//! [`shade_hit`] is public: the beam renderer calls it for its quadrature points.
//! [`record_shade`] / [`record_irradiance`], [`Deferred::trace`] and [`finish_shade`] split it
//! in three so that the shadow rays of many points go through the KD-tree in packets (the
//! point-ray renderer: all samples of a pixel); the sums run in the same order, so the
//! results are the same bits as point by point.
//!
//! With [`Shadows::Exact`] area lights are not sampled: each shading point gets a shadow beam
//! to each area light and the exact irradiance of the light's visible part
//! ([`crate::shadow`]); a failed partition falls back on the sampled estimate for that light.

use crate::camera::CameraFrame;
use crate::error::Result;
use crate::kdtree::{Hit, KdTree, PACKET, Ray};
use crate::roundlight::{RoundLight, ShadowScratch as RoundScratch};
use crate::sampling::{AreaSample, AreaSampler, Rng};
use crate::scene::{Light, Scene};
use crate::shadow::{ShadowScratch, exact_area_light};
use beams::tol::{
    RAY_OFFSET_COORD_REL, RAY_OFFSET_MIN_SCALE, RAY_OFFSET_POLYGON_MAX_REL, RAY_OFFSET_REL,
    SCENE_EXPONENT_BAND, SCENE_EXPONENT_CAP,
};
use glam::{DVec2, DVec3};
use std::borrow::Cow;
use std::f64::consts::PI;

/// How surfaces are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Shading {
    /// Direct illumination (CONVENTIONS.md radiometry).
    #[default]
    Full,
    /// Unlit colour: albedo, emission for emitter fronts, 0 for background.
    Flat,
}

/// How area lights are shadowed (`--shadows`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Shadows {
    /// `light_samples` stratified area samples with a shadow ray each (Monte Carlo).
    #[default]
    Sampled,
    /// Shadow beams: the exact irradiance of the light's visible part.
    Exact,
}

/// The three renderers (`--method`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// Point rays with stratified jittered samples (the Monte Carlo reference).
    #[default]
    Ray,
    /// Pyramid beams, one per pixel (exact coverage).
    Beam,
    /// Cones.
    Cone,
}

/// The pixel filter (README: "Pixel filters").
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Filter {
    /// Uniform over the pixel square (CONVENTIONS.md; the default of `ray` and `beam`).
    #[default]
    Box,
    /// Uniform over the disk of `radius` pixels about the pixel centre (normalised: weights
    /// sum to 1). Always used by `cone` (radius 0.5 unless given).
    Disk { radius: f64 },
}

/// Default radius of the disk filter, in pixels (the disk inscribed in the pixel).
pub const DEFAULT_FILTER_RADIUS: f64 = 0.5;

impl Filter {
    /// The filter's name for the EXR header and the summary, e.g. `box` or `disk r=0.5`.
    pub fn describe(&self) -> String {
        match self {
            Filter::Box => "box".into(),
            Filter::Disk { radius } => format!("disk r={radius}"),
        }
    }
}

/// Light samples at least at a point where an exact shadow gives up and the light is sampled
/// (an area light's failed partition with `--shadows exact`; a round light's shadow cone
/// refused, or a sphere light that geometry enters, with `--method beam|cone`): the user
/// asked for an exact shadow, and at the default `--light-samples 1` such points were
/// one-sample noise (74 774 of 95 204 points of a 170-degree round light over a tessellated
/// mesh). 16 stratified samples cut the noise of a half-occluded point 4 x, at a cost
/// comparable with the exact shadow's own there. A higher `--light-samples` is used as given.
pub const EXACT_FALLBACK_MIN_LIGHT_SAMPLES: u32 = 16;

/// Everything a render needs besides the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    pub method: Method,
    /// Film samples per pixel (>= 1).
    pub spp: u32,
    /// Area-light samples per shaded point and per area light (>= 1); at least
    /// [`EXACT_FALLBACK_MIN_LIGHT_SAMPLES`] where an exact shadow falls back to sampling
    /// ([`RenderOptions::fallback_light_samples`]).
    pub light_samples: u32,
    pub shading: Shading,
    pub shadows: Shadows,
    pub seed: u64,
    /// Worker threads; 0 = all cores (rayon's global pool).
    pub threads: usize,
    /// Pixel filter of the point-ray renderer (the cone renderer always uses a disk).
    pub filter: Filter,
}

impl RenderOptions {
    /// Light samples at a point where an exact shadow fell back to sampling:
    /// `light_samples`, at least [`EXACT_FALLBACK_MIN_LIGHT_SAMPLES`].
    pub fn fallback_light_samples(&self) -> u32 {
        self.light_samples.max(EXACT_FALLBACK_MIN_LIGHT_SAMPLES)
    }
}

impl Default for RenderOptions {
    fn default() -> RenderOptions {
        RenderOptions {
            method: Method::Ray,
            spp: 16,
            light_samples: 1,
            shading: Shading::Full,
            shadows: Shadows::Sampled,
            seed: 0,
            threads: 0,
            filter: Filter::Box,
        }
    }
}

counters! {
    /// Rays traced, for the render summary.
    pub struct RayCounts {
        /// Camera rays (film samples and the depth ray of each pixel centre).
        pub primary: u64,
        /// Shadow rays toward point lights and area-light samples.
        pub shadow: u64,
        /// Exact shadows: shadow beams built (one per shading point and area light in front).
        pub shadow_beams: u64,
        /// Exact shadows: KD-tree gathers (per image tile: one per coarse coherence cell and
        /// light, plus fine-cell walks where a coarse list is long, plus re-gathers after
        /// cache evictions).
        pub shadow_gathers: u64,
        /// Exact shadows: beams that needed a partition (some occluder candidate overlapped).
        pub shadow_partitions: u64,
        /// Exact shadows: failed partitions that fell back on sampled shadow rays.
        pub shadow_fallbacks: u64,
    }
}

impl RayCounts {
    pub fn total(&self) -> u64 {
        self.primary + self.shadow
    }
}

/// A light prepared for shading.
#[derive(Clone, Debug, PartialEq)]
pub enum LightInfo {
    Point {
        position: DVec3,
        intensity: DVec3,
    },
    Area {
        polygon: u32,
        /// Unit normal of the emitting (front) side (the polygon's Newell normal; a folded
        /// light's triangles emit to their own fronts, [`AreaSampler::normals`]).
        normal: DVec3,
        radiance: DVec3,
        /// Its triangles (the scene's), with the normal each emits along.
        sampler: AreaSampler,
        /// Whether the light is folded: a vertex farther than
        /// [`beams::tol::AREA_LIGHT_PLANARITY_REL`] of its size from its plane (the loader
        /// warns). A folded light is its triangles, each emitting to its own front in its own
        /// plane, sampled and exact alike; a planar one is one polygon of normal `normal`.
        folded: bool,
    },
    /// A sphere or distant light ([`crate::roundlight`]). `exact`: its shadow cones may be
    /// used (false for a sphere light that geometry passes through, whose cones would count
    /// occluders inside the sphere: it is sampled, counted as a fallback).
    Round {
        light: RoundLight,
        exact: bool,
    },
}

/// What shading needs, built once per render: the scene, its KD-tree, the camera frame, the
/// lights prepared for sampling and the ray offset.
///
/// **Units.** A scene whose largest vertex or eye coordinate lies outside
/// `2^+-SCENE_EXPONENT_BAND` ([`beams::tol::SCENE_EXPONENT_BAND`]) is rendered as a copy
/// scaled by a power of two (exact) to a largest such coordinate in [1, 2): `scene` is then
/// that copy, and every position, length, `offset` and `scale` of the context is in its
/// units, `2^length_exponent` times the scene's own. The renderers are equivariant under such scalings within the band (the
/// same bits, tests/scale.rs), so the image is the one the scene would give if nothing
/// overflowed; only the depth layer is scaled back ([`RenderContext::world_length`]).
/// Ordinary scenes are used as they are (`length_exponent` 0). Points handed to functions
/// that take a context must be in the context's units ([`RenderContext::context_point`]).
/// What cannot be followed is dynamic range: geometry about 2^290 times smaller than the
/// largest vertex or eye coordinate renders black (it is scaled below the renderers' range).
/// The look-at point and the point and sphere lights do not set the scale (a far target or
/// light only gives a direction), but cap it when the scene is scaled up
/// ([`beams::tol::SCENE_EXPONENT_CAP`]).
pub struct RenderContext<'a> {
    pub scene: Cow<'a, Scene>,
    /// Positions and lengths in the context are the scene's times `2^length_exponent`.
    pub length_exponent: i32,
    pub kd: KdTree,
    pub frame: CameraFrame,
    pub opts: RenderOptions,
    pub lights: Vec<LightInfo>,
    /// Offset of secondary-ray origins off their surface (world units):
    /// `RAY_OFFSET_REL` times the scene's bounding-box diagonal, or `RAY_OFFSET_COORD_REL`
    /// times its largest |coordinate| when that is larger.
    pub offset: f64,
    /// Per polygon, the offset of shadow rays from its points ([`RenderContext::offset_at`]).
    pub polygon_offsets: Vec<f64>,
    /// The polygons of the folded area lights ([`LightInfo::Area`]), ascending: the camera
    /// sees each of their triangles lit from its own front, as it emits.
    pub folded_emitters: Vec<u32>,
    /// The scene's size: its bounding-box diagonal (`RAY_OFFSET_MIN_SCALE` when it has no
    /// extent), for lengths that must follow the scene's scale.
    pub scale: f64,
    /// Round lights (sphere, distant) by exact shadow cones instead of sampling; set for
    /// every method but `Ray` (which stays the Monte Carlo reference).
    pub round_shadows_exact: bool,
    /// The scene's closed meshes, for the exact shadows of area lights and round lights' shadow
    /// cones (empty unless `--shadows exact`, or round lights with shadow cones).
    pub solids: crate::shadow::Solids,
}

impl<'a> RenderContext<'a> {
    /// Builds the KD-tree and prepares the lights. Errors on a degenerate camera.
    pub fn new(scene: &'a Scene, opts: RenderOptions) -> Result<RenderContext<'a>> {
        let (scene, k) = normalized(scene);
        let kd = KdTree::build(&scene.positions, &scene.triangles);
        RenderContext::prepare(scene, k, kd, opts)
    }

    /// As [`RenderContext::new`] with a tree already built over `scene.triangles` (rebuilt
    /// when the scene is scaled, see the type's doc).
    pub fn with_kdtree(
        scene: &'a Scene,
        kd: KdTree,
        opts: RenderOptions,
    ) -> Result<RenderContext<'a>> {
        debug_assert_eq!(kd.triangle_count(), scene.triangles.len());
        let (scene, k) = normalized(scene);
        let kd = if k == 0 {
            kd
        } else {
            KdTree::build(&scene.positions, &scene.triangles)
        };
        RenderContext::prepare(scene, k, kd, opts)
    }

    /// The offset of shadow rays from a point on polygon `polygon` (and how far short of
    /// their light they stop): [`RenderContext::offset`], at most
    /// `RAY_OFFSET_POLYGON_MAX_REL` of the polygon's size but at least `RAY_OFFSET_COORD_REL`
    /// of its largest coordinate. `None` (a point on no polygon) takes `offset`.
    pub fn offset_at(&self, polygon: Option<u32>) -> f64 {
        polygon
            .and_then(|p| self.polygon_offsets.get(p as usize).copied())
            .unwrap_or(self.offset)
    }

    /// A length of the context's units in the scene's own (see the type's doc).
    pub fn world_length(&self, x: f64) -> f64 {
        beams::poly::scale_pow2_f64(x, -self.length_exponent)
    }

    /// A point of the scene's own units in the context's: what functions that take a
    /// context and a point ([`irradiance`], [`shade_hit`], [`record_irradiance`], ...) expect
    /// (the same point unless the scene was scaled, see the type's doc).
    pub fn context_point(&self, p: DVec3) -> DVec3 {
        beams::poly::scale_pow2(p, self.length_exponent)
    }

    fn prepare(
        scene: Cow<'a, Scene>,
        length_exponent: i32,
        kd: KdTree,
        opts: RenderOptions,
    ) -> Result<RenderContext<'a>> {
        let mut frame = CameraFrame::new(&scene.camera, scene.width, scene.height)?;
        let b = kd.bounds();
        let diag = if b.is_empty() {
            0.0
        } else {
            b.extent().length()
        };
        let scale = if diag > 0.0 && diag.is_finite() {
            diag
        } else {
            RAY_OFFSET_MIN_SCALE
        };
        // The beams' film plane at the scene's size, not at the look-at point: a target far
        // beyond the scene would put it below the clipping's smallest parameter. And at least
        // as far as the scene from the eye: the frame's origin is a world point, rounded to
        // ulps of the eye's coordinates, and on a plane at the scene's size from an eye 1e9
        // away from a unit scene (a pixel there 1e-9 wide) that moved the film by some 80
        // pixels; the beams and cones missed the scene and rendered black (tests/scale.rs).
        // And at most `BEAM_FILM_NEAREST_MAX` times the eye's distance to the nearest
        // triangle, which the scene's size can exceed by far (one huge triangle far away).
        let eye = frame.eye;
        let to_scene = if b.is_empty() {
            0.0
        } else {
            (eye.clamp(b.min, b.max) - eye).length()
        };
        let nearest = (0..scene.triangles.len() as u32)
            .map(|t| beams::poly::point_triangle_distance_sq(eye, scene.triangle_positions(t)))
            .fold(f64::INFINITY, f64::min)
            .sqrt();
        // Never below `BEAM_FILM_SCENE_MIN_REL` of the scene's size, so the scene stays
        // within `t <= 1e12`: an eye 1e-25 from a wall of the Cornell box put the plane at
        // 1e-19 and the beams rendered garbage (an independent review).
        let cap = (beams::tol::BEAM_FILM_NEAREST_MAX * nearest)
            .max(scale * beams::tol::BEAM_FILM_SCENE_MIN_REL);
        let mut film = scale;
        if nearest > 0.0 && cap < film {
            film = cap;
        }
        if to_scene > film && to_scene.is_finite() {
            film = to_scene;
        }
        frame.film_distance = film;
        let mut lights = Vec::with_capacity(scene.lights.len());
        for l in &scene.lights {
            match *l {
                Light::Point {
                    position,
                    intensity,
                } => lights.push(LightInfo::Point {
                    position,
                    intensity,
                }),
                Light::Area { polygon } => {
                    let poly = &scene.polygons[polygon as usize];
                    let radiance = scene.materials[poly.material as usize].emission;
                    let tris = (poly.first_tri..poly.first_tri + poly.tri_count)
                        .map(|t| scene.triangle_positions(t))
                        .collect();
                    // A folded light emits from its triangles, each to its own front (README,
                    // "area light"); a planar one along its Newell normal, every triangle
                    // alike (its triangles' own normals differ from it by rounding only).
                    let verts: Vec<DVec3> = scene.polygon_positions(polygon).collect();
                    let folded = crate::triangulate::planarity_defect(&verts)
                        .is_some_and(|d| d > beams::tol::AREA_LIGHT_PLANARITY_REL);
                    let sampler = if folded {
                        AreaSampler::new(tris)
                    } else {
                        AreaSampler::planar(tris, poly.normal)
                    };
                    // A light without area emits nothing; skip it.
                    if let Some(sampler) = sampler {
                        lights.push(LightInfo::Area {
                            polygon,
                            normal: poly.normal,
                            radiance,
                            sampler,
                            folded,
                        });
                    }
                }
                Light::Sphere {
                    center,
                    radius,
                    radiance,
                } => lights.extend(RoundLight::sphere(center, radius, radiance).map(|light| {
                    LightInfo::Round {
                        light,
                        exact: !crate::roundlight::geometry_enters_ball(&scene, center, radius),
                    }
                })),
                Light::Distant {
                    direction,
                    angular_diameter,
                    radiance,
                } => lights.extend(
                    RoundLight::distant(direction, angular_diameter, radiance)
                        .map(|light| LightInfo::Round { light, exact: true }),
                ),
            }
        }
        let round_shadows_exact = opts.method != crate::shading::Method::Ray;
        let exact_round = round_shadows_exact
            && lights
                .iter()
                .any(|l| matches!(l, LightInfo::Round { exact: true, .. }));
        let solids = if opts.shadows == Shadows::Exact || exact_round {
            crate::shadow::Solids::of(&scene)
        } else {
            crate::shadow::Solids::none()
        };
        let mut folded_emitters: Vec<u32> = lights
            .iter()
            .filter_map(|l| match l {
                LightInfo::Area {
                    polygon,
                    folded: true,
                    ..
                } => Some(*polygon),
                _ => None,
            })
            .collect();
        folded_emitters.sort_unstable();
        let offset = ray_offset(scale, &b);
        let polygon_offsets = (0..scene.polygons.len() as u32)
            .map(|p| polygon_offset(&scene, p, scale, offset))
            .collect();
        Ok(RenderContext {
            offset,
            polygon_offsets,
            folded_emitters,
            scene,
            length_exponent,
            kd,
            frame,
            opts,
            lights,
            scale,
            round_shadows_exact,
            solids,
        })
    }
}

/// The scene as the context uses it (see [`RenderContext`]'s doc): itself, or scaled by
/// `2^k` to a largest coordinate in [1, 2) when that coordinate's binary exponent lies
/// outside `+-SCENE_EXPONENT_BAND`. The largest coordinate is taken over the vertices and the
/// camera's eye only: the look-at point only gives a direction, and a far point or sphere
/// light only a direction and an irradiance, so counting them would shrink the geometry for
/// nothing (a target or a point light 1e100 away blacked the image out: an independent
/// review's find). When the scene is scaled up, `k` is capped so that the target and the
/// lights stay below `2^SCENE_EXPONENT_CAP` (finite, with room for their differences).
pub fn normalized(scene: &Scene) -> (Cow<'_, Scene>, i32) {
    let mut m = scene.camera.eye.abs().max_element();
    for p in scene.triangle_vertices() {
        m = m.max(p.abs().max_element());
    }
    if !(m > 0.0 && m.is_finite()) {
        return (Cow::Borrowed(scene), 0);
    }
    let e = beams::poly::binary_exponent(m);
    if e.abs() <= SCENE_EXPONENT_BAND {
        return (Cow::Borrowed(scene), 0);
    }
    let mut k = -e;
    if k > 0 {
        let mut far = scene.camera.target.abs().max_element();
        for l in &scene.lights {
            match *l {
                Light::Point { position, .. } => far = far.max(position.abs().max_element()),
                Light::Sphere { center, radius, .. } => {
                    far = far.max(center.abs().max_element()).max(radius.abs());
                }
                Light::Area { .. } | Light::Distant { .. } => {}
            }
        }
        if far > 0.0 && far.is_finite() {
            k = k.min(SCENE_EXPONENT_CAP - beams::poly::binary_exponent(far));
        }
        if k <= 0 {
            return (Cow::Borrowed(scene), 0);
        }
    }
    (Cow::Owned(scene.scaled_pow2(k)), k)
}

/// The ray offset: `RAY_OFFSET_REL` of the scene's diagonal `scale`, or more far from the
/// origin, where rounding of the coordinates outgrows it (`RAY_OFFSET_COORD_REL` of the
/// largest coordinate of the triangles' box `b`). The eye does not count: every shaded point
/// is computed in its triangle's plane (point rays from barycentrics, beams and cones snapped
/// to the plane, `beamtrace::hit_polygon`), so its rounding is the scene's coordinates'.
/// Counting the eye, a camera 1e13 away from a unit scene pushed shadow rays 0.57 off their
/// surface, and its shadows vanished (tests/scale.rs).
fn ray_offset(scale: f64, b: &beams::Aabb) -> f64 {
    let m = if b.is_empty() {
        0.0
    } else {
        b.min.abs().max(b.max.abs()).max_element()
    };
    let coord = RAY_OFFSET_COORD_REL * m;
    let rel = RAY_OFFSET_REL * scale;
    if coord.is_finite() && coord > rel {
        coord
    } else {
        rel
    }
}

/// [`RenderContext::offset_at`] of polygon `p`, from the scene's `offset` and size `scale`:
/// the same as `offset` unless `RAY_OFFSET_POLYGON_MAX_REL` of the polygon's size is below
/// `RAY_OFFSET_REL` of the scene's (a polygon under 1e-3 of the diagonal), then that share,
/// at least the rounding of its coordinates (`RAY_OFFSET_COORD_REL` of the largest).
fn polygon_offset(scene: &Scene, p: u32, scale: f64, offset: f64) -> f64 {
    let b = scene.polygon_bounds(p);
    let own = RAY_OFFSET_POLYGON_MAX_REL * b.extent().length();
    let coord = RAY_OFFSET_COORD_REL * b.min.abs().max(b.max.abs()).max_element();
    let rel = RAY_OFFSET_REL * scale;
    if !(own.is_finite() && coord.is_finite()) || own >= rel {
        return offset;
    }
    own.max(coord).min(offset)
}

/// Scratch buffers reused across shading calls of one worker (no allocation per sample).
#[derive(Default)]
pub struct Scratch {
    pub square: Vec<DVec2>,
    pub area: Vec<AreaSample>,
    /// Exact-shadow scratch (occlusion engine, KD gather, candidate cache).
    pub shadow: ShadowScratch,
    /// Accumulated by [`irradiance`]: the area of the area lights that the shaded points see
    /// unblocked (above the horizon, in front of the light; sampled: the weights of the
    /// unblocked samples) and the lights' total area. Callers reset them; their ratio is the
    /// `shadow` layer's unoccluded fraction.
    pub lit_area: f64,
    pub light_area: f64,
    /// Shadow-cone buffers of the round lights.
    pub round: RoundScratch,
    /// When set, [`irradiance`] leaves out the point lights (the beam renderer integrates
    /// them itself over the exactly lit part of a region, [`crate::pointshadow`]).
    pub skip_point_lights: bool,
    /// The primary rays of one pixel and their hits (the point-ray renderer traces them as
    /// packets before shading).
    pub primary: Vec<(Ray, Option<Hit>)>,
    /// Shaded points whose shadow rays wait to be traced together ([`record_irradiance`]).
    pub deferred: Deferred,
    /// The shaded samples of one pixel (point-ray renderer).
    pub shaded: Vec<Shaded>,
    /// The film points of one pixel (point-ray renderer).
    pub film_points: Vec<(f64, f64)>,
}

impl Scratch {
    /// Starts a new shaded point's `shadow` fraction ([`Scratch::lit_fraction`]).
    pub fn reset_lit(&mut self) {
        self.lit_area = 0.0;
        self.light_area = 0.0;
    }

    /// The unoccluded fraction of the area lights accumulated since [`Scratch::reset_lit`]
    /// (`lit_area / light_area`), clamped to [0, 1]; 0 without area lights (and for NaN).
    /// Every renderer's `shadow` layer is made of these.
    pub fn lit_fraction(&self) -> f64 {
        let f = self.lit_area / self.light_area;
        if self.light_area > 0.0 && f >= 0.0 {
            f.min(1.0)
        } else {
            0.0
        }
    }
}

/// No slot (a point light whose shadow ray does not fit between point and light).
const NO_SLOT: u32 = u32::MAX;

/// One light's part of a shaded point's irradiance, in light order ([`Deferred`]).
#[derive(Clone, Copy, Debug)]
enum Share {
    /// A point light: its unshadowed irradiance and the slot of its shadow ray's answer
    /// ([`NO_SLOT`]: never blocked).
    Point { e: DVec3, slot: u32 },
    /// Sampled area light of area `area`: its samples facing the point both ways are the
    /// slots `from..to` (geometry term times weight, weight, blocked).
    Area {
        radiance: DVec3,
        area: f64,
        from: u32,
        to: u32,
    },
    /// Known without shadow rays (exact shadows, round lights, the point's own light):
    /// irradiance, when any, and the lit and total light area to add.
    Known {
        e: Option<DVec3>,
        lit: f64,
        area: f64,
    },
}

/// The irradiance of shaded points in three steps, so that the shadow rays of many points
/// (a pixel's samples) go through the KD-tree together in packets:
/// [`record_irradiance`] samples the lights and queues the shadow rays,
/// [`Deferred::trace`] answers them, [`Deferred::sum`] adds the unblocked parts up in the
/// same order as one point at a time (so the same bits).
#[derive(Default)]
pub struct Deferred {
    shares: Vec<Share>,
    /// Per slot: (geometry term times weight, weight, blocked); point lights use only the
    /// flag.
    slots: Vec<(f64, f64, bool)>,
    /// Queued shadow rays: (ray, t_max, slot of the answer).
    rays: Vec<(Ray, f64, u32)>,
    /// Rays before this index are answered.
    traced: usize,
}

/// The shares `from..to` of one shaded point in a [`Deferred`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shares {
    from: u32,
    to: u32,
}

/// A shaded point's radiance: known, or `albedo / pi` times an irradiance that waits for its
/// shadow rays ([`finish_shade`]).
#[derive(Clone, Copy, Debug)]
pub enum Shaded {
    Done(DVec3),
    Lit { albedo: DVec3, shares: Shares },
}

impl Deferred {
    /// Forgets everything recorded.
    pub fn clear(&mut self) {
        self.shares.clear();
        self.slots.clear();
        self.rays.clear();
        self.traced = 0;
    }

    fn slot(&mut self, v: (f64, f64, bool)) -> u32 {
        self.slots.push(v);
        (self.slots.len() - 1) as u32
    }

    /// Answers every queued shadow ray not answered yet: in packets of four, a lone last
    /// ray alone (it costs less than a packet). A packet's answers are those of its rays one
    /// by one, so the grouping does not change any result.
    pub fn trace(&mut self, kd: &KdTree) {
        let Deferred {
            slots,
            rays,
            traced,
            ..
        } = self;
        for c in rays[*traced..].chunks(PACKET) {
            if c.len() == 1 {
                let (ray, t_max, k) = c[0];
                slots[k as usize].2 = kd.occluded(&ray, 0.0, t_max);
                continue;
            }
            // A short last packet: its empty lanes get an empty interval.
            let r = std::array::from_fn(|l| c[l.min(c.len() - 1)].0);
            let t_max = std::array::from_fn(|l| c.get(l).map_or(0.0, |p| p.1));
            let occ = kd.occluded4(&r, [0.0; PACKET], t_max);
            for (l, &(_, _, k)) in c.iter().enumerate() {
                slots[k as usize].2 = occ[l];
            }
        }
        *traced = rays.len();
    }

    /// The irradiance of the point whose shares are `sh` (after [`Deferred::trace`]), adding
    /// its lit and total area-light area to `lit_area` and `light_area` (see [`Scratch`]).
    /// The sums run in light order and, per area light, in sample order: the same
    /// operations as shading the point on its own.
    pub fn sum(&self, sh: Shares, lit_area: &mut f64, light_area: &mut f64) -> DVec3 {
        debug_assert_eq!(self.traced, self.rays.len());
        let mut e = DVec3::ZERO;
        for share in &self.shares[sh.from as usize..sh.to as usize] {
            match *share {
                Share::Point { e: ep, slot } => {
                    if slot == NO_SLOT || !self.slots[slot as usize].2 {
                        e += ep;
                    }
                }
                Share::Area {
                    radiance,
                    area,
                    from,
                    to,
                } => {
                    *light_area += area;
                    let mut sum = 0.0;
                    let mut lit = 0.0;
                    for &(term, weight, dark) in &self.slots[from as usize..to as usize] {
                        if !dark {
                            sum += term;
                            lit += weight;
                        }
                    }
                    e += radiance * sum;
                    *lit_area += lit;
                }
                Share::Known { e: ek, lit, area } => {
                    *light_area += area;
                    if let Some(ek) = ek {
                        e += ek;
                        *lit_area += lit;
                    }
                }
            }
        }
        e
    }
}

/// Irradiance (per colour channel, W/m^2 times the lights' colours) at `point` on a surface
/// with unit normal `normal` (one-sided: light from behind `normal` counts zero), from every
/// light, with shadows. `skip_polygon` is the polygon the point lies on (it neither lights
/// nor shadows itself). Area lights use `ctx.opts.light_samples` stratified samples each, or
/// with [`Shadows::Exact`] the exact visible part of the light. Adds to `scratch.lit_area` and
/// `scratch.light_area` (see [`Scratch`]).
pub fn irradiance(
    ctx: &RenderContext,
    point: DVec3,
    normal: DVec3,
    skip_polygon: Option<u32>,
    rng: &mut Rng,
    scratch: &mut Scratch,
    counts: &mut RayCounts,
) -> DVec3 {
    let mut d = std::mem::take(&mut scratch.deferred);
    d.clear();
    let sh = record_irradiance(
        ctx,
        point,
        normal,
        skip_polygon,
        rng,
        scratch,
        &mut d,
        counts,
    );
    d.trace(&ctx.kd);
    let e = d.sum(sh, &mut scratch.lit_area, &mut scratch.light_area);
    scratch.deferred = d;
    e
}

/// The first step of [`irradiance`]: samples the lights for `point` (drawing from `rng` as
/// [`irradiance`] does) and queues its shadow rays in `d`. Exact shadows and round lights are
/// computed here. The result is known once `d` is traced ([`Deferred::sum`]).
#[allow(clippy::too_many_arguments)]
pub fn record_irradiance(
    ctx: &RenderContext,
    point: DVec3,
    normal: DVec3,
    skip_polygon: Option<u32>,
    rng: &mut Rng,
    scratch: &mut Scratch,
    d: &mut Deferred,
    counts: &mut RayCounts,
) -> Shares {
    let off = ctx.offset_at(skip_polygon);
    let origin = point + normal * off;
    let from = d.shares.len() as u32;
    for (li, light) in ctx.lights.iter().enumerate() {
        match light {
            LightInfo::Point {
                position,
                intensity,
            } => {
                if scratch.skip_point_lights {
                    continue;
                }
                if let Some(ep) = point_light_irradiance(*position, *intensity, point, normal) {
                    // The shadow ray stops `off` short of the light.
                    let slot = match shadow_ray(off, origin, *position) {
                        Some((ray, t_max)) => {
                            counts.shadow += 1;
                            let k = d.slot((0.0, 0.0, false));
                            d.rays.push((ray, t_max, k));
                            k
                        }
                        None => NO_SLOT,
                    };
                    d.shares.push(Share::Point { e: ep, slot });
                }
            }
            LightInfo::Area {
                polygon,
                radiance,
                sampler,
                ..
            } => {
                let area = sampler.area;
                if skip_polygon == Some(*polygon) {
                    d.shares.push(Share::Known {
                        e: None,
                        lit: 0.0,
                        area,
                    });
                    continue;
                }
                // Exact shadows; when the partition fails (counted) this light is sampled.
                if ctx.opts.shadows == Shadows::Exact
                    && let Ok(x) = exact_area_light(
                        ctx,
                        li as u32,
                        *polygon,
                        point,
                        normal,
                        skip_polygon,
                        &mut scratch.shadow,
                        counts,
                    )
                {
                    d.shares.push(Share::Known {
                        e: Some(*radiance * x.cos_integral),
                        lit: x.visible_area.min(area),
                        area,
                    });
                    continue;
                }
                // Sampled: as asked, or, where the exact shadow failed, at least
                // `EXACT_FALLBACK_MIN_LIGHT_SAMPLES`.
                let n = if ctx.opts.shadows == Shadows::Exact {
                    ctx.opts.fallback_light_samples()
                } else {
                    ctx.opts.light_samples.max(1)
                };
                scratch.area.clear();
                sampler.sample(n, rng, &mut scratch.square, &mut scratch.area);
                // The samples facing both ways, with their geometry term cos_s cos_l / r^2
                // (one-sided emission to the front of the sample's triangle: the light's
                // normal, or for a folded light its triangle's) and shadow ray.
                let first = d.slots.len() as u32;
                for s in &scratch.area {
                    let v = s.point - point;
                    let r2 = v.length_squared();
                    let cos_s = normal.dot(v);
                    let cos_l = -s.normal.dot(v);
                    if !(cos_s > 0.0 && cos_l > 0.0 && r2 > 0.0) {
                        continue;
                    }
                    let term = s.weight * cos_s * cos_l / (r2 * r2);
                    let k = d.slot((term, s.weight, false));
                    if let Some((ray, t_max)) = shadow_ray(off, origin, s.point) {
                        counts.shadow += 1;
                        d.rays.push((ray, t_max, k));
                    }
                }
                d.shares.push(Share::Area {
                    radiance: *radiance,
                    area,
                    from: first,
                    to: d.slots.len() as u32,
                });
            }
            LightInfo::Round { light, exact } => {
                let e = crate::roundlight::irradiance(
                    ctx,
                    light,
                    *exact,
                    origin,
                    normal,
                    skip_polygon,
                    rng,
                    &mut scratch.square,
                    &mut scratch.round,
                    counts,
                );
                // Round lights add nothing to the lit and total area (0.0 added to these
                // nonnegative sums changes no bit).
                d.shares.push(Share::Known {
                    e: Some(e),
                    lit: 0.0,
                    area: 0.0,
                });
            }
        }
    }
    Shares {
        from,
        to: d.shares.len() as u32,
    }
}

/// Unshadowed irradiance `I cos / r^2` of a point light at `position` on a surface point with
/// unit normal `normal` (one-sided), measured from the point itself; `None` when the light is
/// behind the surface or at the point.
pub fn point_light_irradiance(
    position: DVec3,
    intensity: DVec3,
    point: DVec3,
    normal: DVec3,
) -> Option<DVec3> {
    let d = position - point;
    let r2 = d.length_squared();
    let cos = normal.dot(d);
    if !(cos > 0.0 && r2 > 0.0) {
        return None;
    }
    let r = r2.sqrt();
    Some(intensity * (cos / (r * r2)))
}

/// How far short of a light at `target` the shadow rays (and beams) of a point with ray
/// offset `off` ([`RenderContext::offset_at`]) stop: `off`, or `RAY_OFFSET_COORD_REL` of the
/// target's largest coordinate when larger (the rounding of points near the light).
pub(crate) fn stop_short(off: f64, target: DVec3) -> f64 {
    off.max(RAY_OFFSET_COORD_REL * target.abs().max_element())
}

/// The shadow ray from `origin` to `target`, stopping `off` (the offset of the point it
/// leaves, [`RenderContext::offset_at`]) short of the target, or `RAY_OFFSET_COORD_REL` of
/// the target's largest coordinate when larger (so the light polygon does not shadow its own
/// samples), and its `t_max`; `None` when the target is closer than that (nothing can fit
/// between).
fn shadow_ray(off: f64, origin: DVec3, target: DVec3) -> Option<(Ray, f64)> {
    let short = stop_short(off, target);
    let dir = target - origin;
    let len = dir.length();
    if len.is_nan() || len <= short {
        return None;
    }
    Some((Ray { origin, dir }, 1.0 - short / len))
}

/// Radiance leaving visible point `point` of triangle `tri` toward the viewer: `normal` is the
/// triangle's geometric normal (any orientation), `wo` points from the surface toward the
/// viewer. An emitter shows its emission from its front and black from its back, in both
/// modes (it reflects nothing). Other surfaces: full shading, albedo / pi times the
/// irradiance on the side facing `wo`; flat shading, the albedo.
#[allow(clippy::too_many_arguments)]
pub fn shade_hit(
    ctx: &RenderContext,
    point: DVec3,
    normal: DVec3,
    tri: u32,
    wo: DVec3,
    rng: &mut Rng,
    scratch: &mut Scratch,
    counts: &mut RayCounts,
) -> DVec3 {
    let mut d = std::mem::take(&mut scratch.deferred);
    d.clear();
    let s = record_shade(ctx, point, normal, tri, wo, rng, scratch, &mut d, counts);
    d.trace(&ctx.kd);
    let l = finish_shade(s, &d, scratch);
    scratch.deferred = d;
    l
}

/// [`shade_hit`] up to its shadow rays, which wait in `d` ([`record_irradiance`]); the
/// radiance is [`finish_shade`] once `d` is traced.
#[allow(clippy::too_many_arguments)]
pub fn record_shade(
    ctx: &RenderContext,
    point: DVec3,
    normal: DVec3,
    tri: u32,
    wo: DVec3,
    rng: &mut Rng,
    scratch: &mut Scratch,
    d: &mut Deferred,
    counts: &mut RayCounts,
) -> Shaded {
    let scene = &*ctx.scene;
    let polygon = scene.tri_polygon[tri as usize];
    let poly = &scene.polygons[polygon as usize];
    let mat = &scene.materials[poly.material as usize];
    // CONVENTIONS.md: an emitter is seen as its radiance from its front (the side its normal
    // points to) and black from its back, in both shading modes; it reflects nothing. A
    // folded light's front is its triangle's (`normal`, the triangle's winding normal), as
    // it emits; a planar one's the polygon's.
    if mat.is_emissive() {
        let front = if ctx.folded_emitters.binary_search(&polygon).is_ok() {
            normal
        } else {
            poly.normal
        };
        return Shaded::Done(if front.dot(wo) > 0.0 {
            mat.emission
        } else {
            DVec3::ZERO
        });
    }
    match ctx.opts.shading {
        Shading::Flat => Shaded::Done(mat.albedo),
        Shading::Full => {
            // Two-sided Lambertian: use the normal on the viewer's side.
            let n = normal.normalize_or_zero();
            let n = if n.dot(wo) < 0.0 { -n } else { n };
            if n == DVec3::ZERO {
                return Shaded::Done(DVec3::ZERO);
            }
            let shares = record_irradiance(ctx, point, n, Some(polygon), rng, scratch, d, counts);
            Shaded::Lit {
                albedo: mat.albedo,
                shares,
            }
        }
    }
}

/// The radiance of a [`record_shade`] result once `d` is traced; adds to `scratch.lit_area`
/// and `scratch.light_area` as [`irradiance`] does.
pub fn finish_shade(s: Shaded, d: &Deferred, scratch: &mut Scratch) -> DVec3 {
    match s {
        Shaded::Done(l) => l,
        Shaded::Lit { albedo, shares } => {
            let e = d.sum(shares, &mut scratch.lit_area, &mut scratch.light_area);
            albedo * (1.0 / PI) * e
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lit_fraction_is_the_ratio_clamped_and_zero_without_area_lights() {
        let mut s = Scratch::default();
        assert_eq!(s.lit_fraction(), 0.0, "no area lights: 0 / 0");
        (s.lit_area, s.light_area) = (0.5, 2.0);
        assert_eq!(s.lit_fraction(), 0.25);
        (s.lit_area, s.light_area) = (2.0 + 1e-12, 2.0);
        assert_eq!(s.lit_fraction(), 1.0);
        (s.lit_area, s.light_area) = (f64::NAN, 2.0);
        assert_eq!(s.lit_fraction(), 0.0);
        (s.lit_area, s.light_area) = (0.5, 0.0);
        assert_eq!(s.lit_fraction(), 0.0, "no light area");
        s.reset_lit();
        assert_eq!((s.lit_area, s.light_area), (0.0, 0.0));
    }
    use crate::scene::{Camera, Material};

    fn scene() -> Scene {
        let cam = Camera {
            eye: DVec3::new(0.0, 1.0, -5.0),
            target: DVec3::new(0.0, 0.0, 0.0),
            up: DVec3::Y,
            fov_y_deg: 40.0,
        };
        let mut s = Scene::new(cam, 8, 8);
        let m = s.add_material(Material::default_grey());
        s.add_polygon(
            &[
                DVec3::new(-1.0, 0.0, -1.0),
                DVec3::new(-1.0, 0.0, 1.0),
                DVec3::new(1.0, 0.0, 1.0),
                DVec3::new(1.0, 0.0, -1.0),
            ],
            m,
        )
        .unwrap();
        s
    }

    #[test]
    fn point_light_behind_surface_gives_nothing_and_blocker_shadows() {
        let mut s = scene();
        s.add_point_light(DVec3::new(0.0, -2.0, 0.0), DVec3::ONE);
        let ctx = RenderContext::new(&s, RenderOptions::default()).unwrap();
        let (mut rng, mut sc, mut c) = (Rng::new(1, 1), Scratch::default(), RayCounts::default());
        let p = DVec3::new(0.2, 0.0, 0.1);
        // Lit from below but the normal is +y: zero, and no ray is traced for it.
        let e = irradiance(&ctx, p, DVec3::Y, Some(0), &mut rng, &mut sc, &mut c);
        assert_eq!(e, DVec3::ZERO);
        assert_eq!(c.shadow, 0);
        // Seen from below (normal -y), the floor itself must not shadow the point.
        let e = irradiance(&ctx, p, -DVec3::Y, Some(0), &mut rng, &mut sc, &mut c);
        let d = DVec3::new(0.0, -2.0, 0.0) - p;
        let want = d.y.abs() / d.length().powi(3);
        assert!((e.x - want).abs() <= 1e-12 * want, "{e} vs {want}");
        // A point above the floor, lit from below, is in the floor's shadow.
        let q = DVec3::new(0.0, 1.0, 0.0);
        let e = irradiance(&ctx, q, -DVec3::Y, None, &mut rng, &mut sc, &mut c);
        assert_eq!(e, DVec3::ZERO);
        assert_eq!(c.shadow, 2);
    }

    #[test]
    fn emitter_front_emits_and_back_is_black() {
        let mut s = scene();
        let mut lm = Material::default_grey();
        lm.albedo = DVec3::new(0.1, 0.2, 0.3);
        lm.emission = DVec3::new(5.0, 6.0, 7.0);
        let lm = s.add_material(lm);
        // Light at y = 2 facing down (-y): vertex order clockwise seen from above.
        let p = s
            .add_polygon(
                &[
                    DVec3::new(-0.5, 2.0, -0.5),
                    DVec3::new(0.5, 2.0, -0.5),
                    DVec3::new(0.5, 2.0, 0.5),
                    DVec3::new(-0.5, 2.0, 0.5),
                ],
                lm,
            )
            .unwrap();
        assert!(s.polygons[p as usize].normal.y < 0.0);
        let tri = s.polygons[p as usize].first_tri;
        // Point lights on both sides: a reflecting emitter would show more than its
        // emission in front and more than black behind.
        s.add_point_light(DVec3::new(0.1, 3.0, 0.0), DVec3::ONE);
        s.add_point_light(DVec3::new(0.1, 1.5, 0.0), DVec3::ONE);
        let (mut rng, mut sc, mut c) = (Rng::new(1, 1), Scratch::default(), RayCounts::default());
        let at = DVec3::new(0.0, 2.0, 0.0);
        for shading in [Shading::Full, Shading::Flat] {
            let opts = RenderOptions {
                shading,
                ..RenderOptions::default()
            };
            let ctx = RenderContext::new(&s, opts).unwrap();
            let n = DVec3::Y;
            let below = shade_hit(&ctx, at, n, tri, -DVec3::Y, &mut rng, &mut sc, &mut c);
            assert_eq!(below, DVec3::new(5.0, 6.0, 7.0));
            let above = shade_hit(&ctx, at, n, tri, DVec3::Y, &mut rng, &mut sc, &mut c);
            // An emitter's back is black in both modes, even with an albedo and a point
            // light shining on it (CONVENTIONS.md).
            let want = DVec3::ZERO;
            assert_eq!(above, want);
        }
    }

    /// The irradiance of the test below written out plainly: every light in order, each
    /// area light's samples in order, every shadow ray traced alone. Returns (irradiance,
    /// lit area, light area).
    fn plain_irradiance(
        ctx: &RenderContext,
        point: DVec3,
        normal: DVec3,
        skip: Option<u32>,
        rng: &mut Rng,
    ) -> (DVec3, f64, f64) {
        let off = ctx.offset_at(skip);
        let origin = point + normal * off;
        let blocked = |target: DVec3| {
            shadow_ray(off, origin, target).is_some_and(|(r, t)| ctx.kd.occluded(&r, 0.0, t))
        };
        let (mut e, mut lit_area, mut light_area) = (DVec3::ZERO, 0.0, 0.0);
        let (mut square, mut samples) = (Vec::new(), Vec::new());
        for light in &ctx.lights {
            match light {
                LightInfo::Point {
                    position,
                    intensity,
                } => {
                    if let Some(ep) = point_light_irradiance(*position, *intensity, point, normal)
                        && !blocked(*position)
                    {
                        e += ep;
                    }
                }
                LightInfo::Area {
                    polygon,
                    radiance,
                    sampler,
                    ..
                } => {
                    light_area += sampler.area;
                    if skip == Some(*polygon) {
                        continue;
                    }
                    samples.clear();
                    sampler.sample(ctx.opts.light_samples, rng, &mut square, &mut samples);
                    let (mut sum, mut lit) = (0.0, 0.0);
                    for s in &samples {
                        let v = s.point - point;
                        let r2 = v.length_squared();
                        let (cos_s, cos_l) = (normal.dot(v), -s.normal.dot(v));
                        if cos_s > 0.0 && cos_l > 0.0 && r2 > 0.0 && !blocked(s.point) {
                            sum += s.weight * cos_s * cos_l / (r2 * r2);
                            lit += s.weight;
                        }
                    }
                    e += *radiance * sum;
                    lit_area += lit;
                }
                LightInfo::Round { .. } => unreachable!("no round light in this test"),
            }
        }
        (e, lit_area, light_area)
    }

    #[test]
    fn deferred_irradiance_is_the_plain_sum_over_lights_and_samples() {
        // The Cornell box with two point lights (one above the blocks, one low behind the
        // tall block): points seen by the camera, shaded one by one (`irradiance`) and all
        // together in one `Deferred` (packets across points), against `plain_irradiance`.
        let mut s = crate::load::default_scene().unwrap();
        s.add_point_light(DVec3::new(400.0, 500.0, 100.0), DVec3::splat(2.0e4));
        s.add_point_light(DVec3::new(300.0, 40.0, 500.0), DVec3::splat(1.0e4));
        for light_samples in [1, 3, 8] {
            let opts = RenderOptions {
                light_samples,
                ..RenderOptions::default()
            };
            let ctx = RenderContext::new(&s, opts).unwrap();
            let mut points = Vec::new();
            for k in 0..61u32 {
                let (x, y) = (f64::from(k * 37 % 97) / 97.0, f64::from(k * 53 % 89) / 89.0);
                let ray = ctx.frame.primary_ray(x * 512.0, y * 512.0);
                if let Some(h) = ctx.kd.intersect(&ray, 0.0, f64::INFINITY) {
                    let [a, b, c] = ctx.kd.triangle(h.tri);
                    let p = a * (1.0 - h.u - h.v) + b * h.u + c * h.v;
                    let n = (b - a).cross(c - a).normalize();
                    let n = if n.dot(ray.dir) > 0.0 { -n } else { n };
                    points.push((p, n, Some(s.tri_polygon[h.tri as usize])));
                }
            }
            assert!(points.len() > 50);
            let (mut sc, mut c) = (Scratch::default(), RayCounts::default());
            let mut d = Deferred::default();
            let mut shares = Vec::new();
            let mut want = Vec::new();
            let mut rng_batch = Rng::new(7, light_samples.into());
            for (k, &(p, n, skip)) in points.iter().enumerate() {
                let mut rng = Rng::new(k as u64, 1);
                let plain = plain_irradiance(&ctx, p, n, skip, &mut rng.clone());
                sc.lit_area = 0.0;
                sc.light_area = 0.0;
                let e = irradiance(&ctx, p, n, skip, &mut rng, &mut sc, &mut c);
                assert_eq!((e, sc.lit_area, sc.light_area), plain, "point {k}");
                want.push(plain_irradiance(&ctx, p, n, skip, &mut rng_batch.clone()));
                shares.push(record_irradiance(
                    &ctx,
                    p,
                    n,
                    skip,
                    &mut rng_batch,
                    &mut sc,
                    &mut d,
                    &mut c,
                ));
            }
            d.trace(&ctx.kd);
            let mut lit_points = 0;
            for (k, (&sh, &w)) in shares.iter().zip(&want).enumerate() {
                let (mut lit, mut total) = (0.0, 0.0);
                let e = d.sum(sh, &mut lit, &mut total);
                assert_eq!((e, lit, total), w, "batched point {k}");
                lit_points += (e.max_element() > 0.0) as u32;
            }
            // Lit and shadowed points both occur.
            assert!(
                lit_points > 10 && lit_points < shares.len() as u32,
                "{lit_points}"
            );
        }
    }
}
