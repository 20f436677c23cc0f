//! Scene loading (TOML scene file, OBJ/MTL meshes, the embedded default scene).
//!
//! The scene file is read with serde + toml (`deny_unknown_fields`: an unknown key is an error
//! naming it); every error is an [`Error::Input`] with the file and, where known, the 1-based
//! line. Meshes go through `load::obj` (tobj with a pre-scan that finds error lines). Area lights
//! of the scene file become emissive polygons (albedo 0, emission = radiance) and
//! [`Light::Area`](crate::scene::Light); point lights [`Light::Point`](crate::scene::Light);
//! `type = "sphere"` (center, radius, radiance) [`Light::Sphere`](crate::scene::Light) and
//! `type = "distant"` (direction toward the light, full `angular_diameter` in degrees,
//! radiance) [`Light::Distant`](crate::scene::Light) (radians in the model).

mod obj;

use crate::error::{Error, Result};
use crate::scene::{Camera, Material, Scene};
use crate::triangulate::planarity_defect;
use beams::tol::{AREA_LIGHT_PLANARITY_REL, SCENE_DYNAMIC_RANGE_MIN};
use glam::DVec3;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// Image size when the scene file has no `[image]` table (or leaves a size out).
pub const DEFAULT_WIDTH: u32 = 512;
pub const DEFAULT_HEIGHT: u32 = 512;
/// Largest accepted image side, to refuse absurd allocations early.
pub const MAX_IMAGE_SIDE: u32 = 1 << 15;

/// A warning (`at` is "file:line") when a radiance has a channel above the largest f32: the
/// images are f32, so pixel values beyond it are clamped to it (`raytrace::sanitise`).
/// `seen`: the camera sees the emitter (an area light or an emissive face; round lights are
/// not geometry).
fn radiance_beyond_f32(at: &str, what: &str, radiance: DVec3, seen: bool) -> Option<String> {
    let max = radiance.max_element();
    (max > f64::from(f32::MAX)).then(|| {
        let who = if seen {
            "pixels that see it"
        } else {
            "pixels it lights beyond that"
        };
        format!(
            "{at}: {what} {max:e} is above the largest f32 ({:e}): {who} are clamped to the \
             largest f32 in the image",
            f32::MAX
        )
    })
}

/// Image sides that override the scene file's `[image]` (the command line's `--width` and
/// `--height`): an overridden side of the file is not used, so it is not checked either.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SizeOverride {
    pub width: Option<u32>,
    pub height: Option<u32>,
}

/// Loads a TOML scene file (CONVENTIONS.md) and the meshes it names (paths relative to the
/// scene file).
pub fn load_scene(path: &Path) -> Result<Scene> {
    load_scene_sized(path, SizeOverride::default())
}

/// [`load_scene`] with the image size overridden where `size` says (CONVENTIONS.md:
/// command-line flags override `[image]`).
pub fn load_scene_sized(path: &Path, size: SizeOverride) -> Result<Scene> {
    let files = Files::Disk;
    let text = files.read_limited(path, SCENE_FILE_MAX_BYTES)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    load_with(&text, path, &base, &files, size)
}

/// Loads a scene from TOML text; `name` stands for the file in error messages and mesh paths
/// are relative to `base_dir`.
pub fn load_scene_str(text: &str, base_dir: &Path, name: &str) -> Result<Scene> {
    load_with(
        text,
        Path::new(name),
        base_dir,
        &Files::Disk,
        SizeOverride::default(),
    )
}

const CORNELL_TOML: &str = include_str!("../scenes/cornell-box.toml");
const CORNELL_OBJ: &str = include_str!("../scenes/cornell-box.obj");
const CORNELL_MTL: &str = include_str!("../scenes/cornell-box.mtl");

/// The embedded default scene (the Cornell box, `scenes/cornell-box.*`), compiled into the
/// binary.
pub fn default_scene() -> Result<Scene> {
    let files = Files::Embedded(&[
        ("cornell-box.obj", CORNELL_OBJ),
        ("cornell-box.mtl", CORNELL_MTL),
    ]);
    load_with(
        CORNELL_TOML,
        Path::new("<embedded>/cornell-box.toml"),
        Path::new("<embedded>"),
        &files,
        SizeOverride::default(),
    )
}

/// The largest scene file read (TOML: a camera, an image size, mesh paths and lights; a
/// light polygon of 10^6 vertices is some 50 MB). The scene file may be a pipe, so it is
/// read up to this size and refused beyond it: `svazek render /dev/zero` filled 24 GB of
/// memory until the kernel killed it (found by a review).
pub const SCENE_FILE_MAX_BYTES: u64 = 256 << 20;

/// Where mesh and material files come from.
enum Files {
    Disk,
    /// (file name, contents) compiled in; looked up by file name.
    Embedded(&'static [(&'static str, &'static str)]),
}

impl Files {
    fn resolve(&self, dir: &Path, rel: &str) -> PathBuf {
        dir.join(rel)
    }

    /// Reads a file a scene file names (a mesh or a material library): only a regular file,
    /// since a device or a pipe there is a mistake that would never end (`/dev/zero`, a
    /// FIFO). The scene file itself may be a pipe (`svazek render <(...)`).
    fn read_named(&self, path: &Path) -> Result<String> {
        if let Files::Disk = self
            && let Ok(m) = std::fs::metadata(path)
            && !m.is_file()
            && !m.is_dir()
        {
            return Err(Error::input(
                path,
                None,
                "cannot read: not a regular file (a device or a pipe)",
            ));
        }
        self.read(path)
    }

    /// Whether `path` names something (a file, or anything else `read_named` then refuses).
    fn exists(&self, path: &Path) -> bool {
        match self {
            Files::Disk => std::fs::metadata(path).is_ok(),
            Files::Embedded(table) => {
                let name = path.file_name().and_then(|n| n.to_str());
                table.iter().any(|(n, _)| Some(*n) == name)
            }
        }
    }

    fn read(&self, path: &Path) -> Result<String> {
        self.read_limited(path, u64::MAX)
    }

    /// [`Files::read`], refusing more than `limit` bytes (before reading them all: a pipe or
    /// device may never end).
    fn read_limited(&self, path: &Path, limit: u64) -> Result<String> {
        match self {
            Files::Disk => {
                use std::io::Read;
                let cannot =
                    |e: std::io::Error| Error::input(path, None, format!("cannot read: {e}"));
                let mut bytes = Vec::new();
                std::fs::File::open(path)
                    .and_then(|f| f.take(limit.saturating_add(1)).read_to_end(&mut bytes))
                    .map_err(cannot)?;
                if bytes.len() as u64 > limit {
                    return Err(Error::input(
                        path,
                        None,
                        format!("cannot read: larger than {} MiB", limit >> 20),
                    ));
                }
                String::from_utf8(bytes).map_err(|e| {
                    let upto = e.utf8_error().valid_up_to();
                    let line = e.as_bytes()[..upto].iter().filter(|&&b| b == b'\n').count() + 1;
                    Error::input(path, Some(line), "not valid UTF-8 text")
                })
            }
            Files::Embedded(table) => {
                let name = path
                    .file_name()
                    .and_then(|n| n.to_str())
                    .unwrap_or_default();
                table
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, t)| (*t).to_owned())
                    .ok_or_else(|| Error::input(path, None, "cannot read: not an embedded file"))
            }
        }
    }
}

// ---- The scene file ----------------------------------------------------------------------

/// Three numbers (`[x, y, z]`, a colour), exactly three: toml's fixed-size arrays accept
/// extra elements and drop them silently (`eye = [0, 1, 2, 3]`, found by a review).
#[derive(Clone, Copy)]
struct Xyz([f64; 3]);

impl<'de> Deserialize<'de> for Xyz {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Xyz, D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        <[f64; 3]>::try_from(v.as_slice())
            .map(Xyz)
            .map_err(|_| serde::de::Error::invalid_length(v.len(), &"an array of 3 numbers"))
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    camera: Spanned<CameraToml>,
    image: Option<ImageToml>,
    #[serde(default)]
    mesh: Vec<MeshToml>,
    #[serde(default)]
    light: Vec<Spanned<LightToml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraToml {
    eye: Spanned<Xyz>,
    target: Spanned<Xyz>,
    up: Option<Spanned<Xyz>>,
    fov_y: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ImageToml {
    /// Signed, so that a negative side overridden on the command line is not an error.
    width: Option<Spanned<i64>>,
    height: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshToml {
    path: Spanned<String>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum LightKind {
    Area,
    Point,
    Sphere,
    Distant,
}

/// One `[[light]]` table: the keys of both kinds; which are allowed depends on `type`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LightToml {
    #[serde(rename = "type")]
    kind: Spanned<LightKind>,
    vertices: Option<Spanned<Vec<Xyz>>>,
    radiance: Option<Spanned<Xyz>>,
    position: Option<Spanned<Xyz>>,
    intensity: Option<Spanned<Xyz>>,
    /// Sphere light: centre and radius.
    center: Option<Spanned<Xyz>>,
    radius: Option<Spanned<f64>>,
    /// Distant light: direction toward the light and full angular diameter in degrees.
    direction: Option<Spanned<Xyz>>,
    angular_diameter: Option<Spanned<f64>>,
}

impl LightToml {
    /// The keys present besides `type`, with their spans (for "not allowed" errors).
    fn present(&self) -> Vec<(&'static str, std::ops::Range<usize>)> {
        let mut v = Vec::new();
        let mut push = |k: &'static str, sp: Option<std::ops::Range<usize>>| {
            if let Some(sp) = sp {
                v.push((k, sp));
            }
        };
        push("vertices", self.vertices.as_ref().map(Spanned::span));
        push("radiance", self.radiance.as_ref().map(Spanned::span));
        push("position", self.position.as_ref().map(Spanned::span));
        push("intensity", self.intensity.as_ref().map(Spanned::span));
        push("center", self.center.as_ref().map(Spanned::span));
        push("radius", self.radius.as_ref().map(Spanned::span));
        push("direction", self.direction.as_ref().map(Spanned::span));
        push(
            "angular_diameter",
            self.angular_diameter.as_ref().map(Spanned::span),
        );
        v
    }
}

/// 1-based line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Context for errors about the scene file.
struct Ctx<'a> {
    text: &'a str,
    path: &'a Path,
}

impl Ctx<'_> {
    fn err(&self, span: std::ops::Range<usize>, msg: impl Into<String>) -> Error {
        Error::input(self.path, Some(line_of(self.text, span.start)), msg)
    }

    fn vec3(&self, v: &Spanned<Xyz>, what: &str) -> Result<DVec3> {
        let d = DVec3::from_array(v.get_ref().0);
        if !d.is_finite() {
            return Err(self.err(
                v.span(),
                format!("{what} must be finite, got {}", crate::error::vec3(d)),
            ));
        }
        Ok(d)
    }

    /// A light's radiance: a colour, with a warning when it is beyond the f32 images.
    fn radiance(
        &self,
        v: &Spanned<Xyz>,
        what: &str,
        seen: bool,
        warnings: &mut Vec<String>,
    ) -> Result<DVec3> {
        let d = self.colour(v, what)?;
        let at = format!(
            "{}:{}",
            self.path.display(),
            line_of(self.text, v.span().start)
        );
        warnings.extend(radiance_beyond_f32(&at, what, d, seen));
        Ok(d)
    }

    fn colour(&self, v: &Spanned<Xyz>, what: &str) -> Result<DVec3> {
        let d = self.vec3(v, what)?;
        if d.min_element() < 0.0 {
            return Err(self.err(
                v.span(),
                format!("{what} must not be negative, got {}", crate::error::vec3(d)),
            ));
        }
        Ok(d)
    }
}

fn load_with(
    text: &str,
    path: &Path,
    base_dir: &Path,
    files: &Files,
    over: SizeOverride,
) -> Result<Scene> {
    let file: SceneFile = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start));
        let mut msg = e.message().trim().to_owned();
        // Name what the error points at when the message does not (toml's "duplicate key"
        // names no key): the spanned text, if it is short and on one line.
        if let Some(at) = e.span().and_then(|s| text.get(s)).map(str::trim)
            && !at.is_empty()
            && at.len() <= 40
            && !at.contains('\n')
            && !msg.contains(at.trim_matches('"'))
        {
            msg = format!("{msg} `{at}`");
        }
        Error::input(path, line, msg)
    })?;
    let cx = Ctx { text, path };

    // Camera: eye, target and fov_y are required; up defaults to +y.
    let cam = file.camera.get_ref();
    let eye = cx.vec3(&cam.eye, "camera eye")?;
    let target = cx.vec3(&cam.target, "camera target")?;
    let up = match &cam.up {
        Some(u) => cx.vec3(u, "camera up")?,
        None => DVec3::Y,
    };
    // Directions scaled by powers of two first, as `CameraFrame::new` does: squared
    // lengths and cross products of directions near 1e308 or 1e-320 overflow or underflow
    // (a valid `up = [0, 1e308, 1e308]` read as "zero or parallel").
    let forward = target - eye;
    if forward == DVec3::ZERO {
        return Err(cx.err(cam.target.span(), "camera target equals its eye"));
    }
    if !forward.is_finite() {
        return Err(cx.err(
            cam.target.span(),
            "camera target is too far from its eye (their difference overflows)",
        ));
    }
    let right = crate::camera::pow2_unit_scale(forward).cross(crate::camera::pow2_unit_scale(up));
    if right == DVec3::ZERO || !right.is_finite() {
        return Err(cx.err(
            cam.up.as_ref().map_or(file.camera.span(), |u| u.span()),
            "camera up is zero or parallel to the viewing direction",
        ));
    }
    let fov = *cam.fov_y.get_ref();
    if !(fov > 0.0 && fov < 180.0) {
        return Err(cx.err(
            cam.fov_y.span(),
            format!(
                "fov_y must be between 0 and 180 degrees (exclusive), got {}",
                crate::error::num(fov)
            ),
        ));
    }
    let camera = Camera {
        eye,
        target,
        up,
        fov_y_deg: fov,
    };

    // Image size: [image] and each side are optional (512 x 512); an overridden side is
    // checked as given, the file's value is then not used.
    let size = |s: &Option<Spanned<i64>>, default: u32, what: &str| -> Result<u32> {
        let over = if what == "width" {
            over.width
        } else {
            over.height
        };
        match (over, s) {
            (Some(v), _) if (1..=MAX_IMAGE_SIDE).contains(&v) => Ok(v),
            (Some(v), _) => Err(Error::Usage(format!(
                "image {what} must be 1..={MAX_IMAGE_SIDE}, got {v}"
            ))),
            (None, s) => match s {
                None => Ok(default),
                Some(v) if (1..=i64::from(MAX_IMAGE_SIDE)).contains(v.get_ref()) => {
                    Ok(*v.get_ref() as u32)
                }
                Some(v) => Err(cx.err(
                    v.span(),
                    format!(
                        "image {what} must be 1..={MAX_IMAGE_SIDE}, got {}",
                        v.get_ref()
                    ),
                )),
            },
        }
    };
    let (iw, ih) = match &file.image {
        Some(im) => (&im.width, &im.height),
        None => (&None, &None),
    };
    let (width, height) = (
        size(iw, DEFAULT_WIDTH, "width")?,
        size(ih, DEFAULT_HEIGHT, "height")?,
    );
    let mut scene = Scene::new(camera, width, height);

    // Meshes, relative to the scene file.
    if file.mesh.is_empty() {
        return Err(Error::input(
            path,
            None,
            "the scene has no [[mesh]] (at least one OBJ file is needed)",
        ));
    }
    let mut mctx = obj::MeshCtx::default();
    for m in &file.mesh {
        let rel = m.path.get_ref();
        if rel.trim().is_empty() {
            return Err(cx.err(m.path.span(), "mesh path is empty"));
        }
        let obj_path = files.resolve(base_dir, rel);
        obj::load_obj(&mut scene, &mut mctx, files, &obj_path).map_err(|e| match e {
            // A missing mesh: name the mesh and the scene line that asks for it.
            Error::Input {
                path: p,
                line: None,
                msg,
            } if p == obj_path && msg.starts_with("cannot read") => Error::input(
                path,
                Some(line_of(text, m.path.span().start)),
                format!("mesh {}: {msg}", obj_path.display()),
            ),
            other => other,
        })?;
    }

    // Lights.
    for (k, l) in file.light.iter().enumerate() {
        let span = l.span();
        let l = l.get_ref();
        // A key of the other light kind: name it, at its own line.
        let not_for = |key: &str, sp: Option<std::ops::Range<usize>>, kind: &str| -> Result<()> {
            match sp {
                Some(sp) => Err(cx.err(sp, format!("key `{key}` is not allowed in {kind} light"))),
                None => Ok(()),
            }
        };
        // Keys of the round lights are not allowed in area and point lights, and vice versa.
        let allowed: &[&str] = match *l.kind.get_ref() {
            LightKind::Area => &["vertices", "radiance", "position", "intensity"],
            LightKind::Point => &["vertices", "radiance", "position", "intensity"],
            LightKind::Sphere => &["center", "radius", "radiance"],
            LightKind::Distant => &["direction", "angular_diameter", "radiance"],
        };
        let kind_name = match *l.kind.get_ref() {
            LightKind::Area => "an area",
            LightKind::Point => "a point",
            LightKind::Sphere => "a sphere",
            LightKind::Distant => "a distant",
        };
        for (key, sp) in l.present() {
            if !allowed.contains(&key) {
                not_for(key, Some(sp), kind_name)?;
            }
        }
        match *l.kind.get_ref() {
            LightKind::Sphere => {
                let (Some(c), Some(r), Some(rad)) = (&l.center, &l.radius, &l.radiance) else {
                    return Err(cx.err(
                        span,
                        "a sphere light needs `center`, `radius` and `radiance`",
                    ));
                };
                let center = cx.vec3(c, "sphere light center")?;
                let radius = *r.get_ref();
                if !(radius > 0.0 && radius.is_finite()) {
                    return Err(cx.err(
                        r.span(),
                        format!(
                            "sphere light radius must be positive and finite, got {}",
                            crate::error::num(radius)
                        ),
                    ));
                }
                let radiance = cx.radiance(
                    rad,
                    "sphere light radiance",
                    false,
                    &mut scene.stats.warnings,
                )?;
                scene.add_sphere_light(center, radius, radiance);
            }
            LightKind::Distant => {
                let (Some(d), Some(a), Some(rad)) =
                    (&l.direction, &l.angular_diameter, &l.radiance)
                else {
                    return Err(cx.err(
                        span,
                        "a distant light needs `direction`, `angular_diameter` and `radiance`",
                    ));
                };
                let direction = cx.vec3(d, "distant light direction")?;
                if direction == DVec3::ZERO {
                    return Err(cx.err(d.span(), "distant light direction must not be zero"));
                }
                let len = direction.length();
                if !(len.is_finite() && len >= f64::MIN_POSITIVE) {
                    return Err(cx.err(
                        d.span(),
                        format!(
                            "distant light direction {} is out of range: its length {} the \
                             f64 range (give a direction of moderate length)",
                            crate::error::vec3(direction),
                            if len.is_finite() {
                                "underflows"
                            } else {
                                "overflows"
                            }
                        ),
                    ));
                }
                let deg = *a.get_ref();
                if !(deg > 0.0 && deg < 180.0) {
                    return Err(cx.err(
                        a.span(),
                        format!(
                            "distant light angular_diameter (degrees) must be in (0, 180), got {}",
                            crate::error::num(deg)
                        ),
                    ));
                }
                let radiance = cx.radiance(
                    rad,
                    "distant light radiance",
                    false,
                    &mut scene.stats.warnings,
                )?;
                scene.add_distant_light(direction, deg.to_radians(), radiance);
            }
            LightKind::Area => {
                not_for(
                    "position",
                    l.position.as_ref().map(Spanned::span),
                    "an area",
                )?;
                not_for(
                    "intensity",
                    l.intensity.as_ref().map(Spanned::span),
                    "an area",
                )?;
                let (Some(vs), Some(rad)) = (&l.vertices, &l.radiance) else {
                    return Err(cx.err(span, "an area light needs `vertices` and `radiance`"));
                };
                let radiance =
                    cx.radiance(rad, "area light radiance", true, &mut scene.stats.warnings)?;
                let verts = area_light_vertices(&cx, vs)?;
                let mat = scene.add_material(Material {
                    name: format!("light {}", k + 1),
                    albedo: DVec3::ZERO,
                    emission: radiance,
                });
                let before = scene.lights.len();
                let far_before = scene.stats.out_of_range_faces;
                if scene.add_polygon(&verts, mat).is_none() {
                    // Counted by add_polygon; for a light it is an error.
                    let msg = if scene.stats.out_of_range_faces > far_before {
                        "area light polygon is out of range: its area is beyond the f64 range \
                         (sides beyond about 1e+-154)"
                    } else {
                        "area light polygon is degenerate"
                    };
                    return Err(cx.err(vs.span(), msg));
                }
                if scene.lights.len() == before {
                    // Zero radiance: a black polygon, no light.
                    scene.stats.warnings.push(format!(
                        "{}:{}: area light {} has zero radiance",
                        path.display(),
                        line_of(text, rad.span().start),
                        k + 1
                    ));
                }
            }
            LightKind::Point => {
                not_for(
                    "vertices",
                    l.vertices.as_ref().map(Spanned::span),
                    "a point",
                )?;
                not_for(
                    "radiance",
                    l.radiance.as_ref().map(Spanned::span),
                    "a point",
                )?;
                let (Some(pos), Some(int)) = (&l.position, &l.intensity) else {
                    return Err(cx.err(span, "a point light needs `position` and `intensity`"));
                };
                let position = cx.vec3(pos, "point light position")?;
                let intensity = cx.colour(int, "point light intensity")?;
                scene.add_point_light(position, intensity);
            }
        }
    }

    if scene.polygons.is_empty() {
        return Err(Error::input(path, None, "the scene has no polygons"));
    }
    // Scaling brings any size into the renderers' range, but not a scene's dynamic range.
    let b = scene.bounds();
    if !b.is_empty() {
        let diag = (0.5 * b.max - 0.5 * b.min).length() * 2.0;
        let far = b
            .min
            .abs()
            .max(b.max.abs())
            .max(scene.camera.eye.abs())
            .max_element();
        if diag < SCENE_DYNAMIC_RANGE_MIN * far {
            scene.stats.warnings.push(format!(
                "{}: the scene's geometry (bounding-box diagonal {diag:.1e}) is too small \
                 beside its largest vertex or eye coordinate ({far:.1e}): the renderers \
                 follow a range of about {:.0e} and may render it black",
                path.display(),
                1.0 / SCENE_DYNAMIC_RANGE_MIN
            ));
        } else {
            // The whole fits, but single faces may not: one face at 1e150 beside a 4-unit
            // floor scales the floor below the range (an independent review: black, and no
            // word of why).
            let (mut small, mut least) = (0usize, f64::INFINITY);
            for p in 0..scene.polygons.len() as u32 {
                let pb = scene.polygon_bounds(p);
                let d = (0.5 * pb.max - 0.5 * pb.min).length() * 2.0;
                if d < SCENE_DYNAMIC_RANGE_MIN * far {
                    small += 1;
                    least = least.min(d);
                }
            }
            if small > 0 {
                scene.stats.warnings.push(format!(
                    "{}: {small} face(s) are too small beside the scene's largest vertex or eye \
                     coordinate ({far:.1e}; the smallest face's diagonal {least:.1e}): the \
                     renderers follow a range of about {:.0e} and may render them black",
                    path.display(),
                    1.0 / SCENE_DYNAMIC_RANGE_MIN
                ));
            }
        }
    }
    if scene.lights.is_empty() {
        scene.stats.warnings.push(format!(
            "{}: the scene has no lights (full shading renders black; flat shading works)",
            path.display()
        ));
    }
    if scene.stats.non_simple_faces > 0 {
        scene.stats.warnings.push(format!(
            "{} face(s) are not simple polygons (self-crossing, winding round twice, or folded); \
             they are filled by the nonzero winding rule{}",
            scene.stats.non_simple_faces,
            if scene.stats.non_simple_lights > 0 {
                format!(
                    " ({} of them emissive, emitting from that region to the side of the \
                     face's net normal)",
                    scene.stats.non_simple_lights
                )
            } else {
                String::new()
            }
        ));
    }
    if scene.stats.unpartitioned_faces > 0 {
        scene.stats.warnings.push(format!(
            "{} of them could not be partitioned (more than {} vertices, {} crossings or {} \
             touching edge pairs, or crossings too close to resolve in doubles): their \
             triangles may overlap and stray outside the face{}; split them into simple faces",
            scene.stats.unpartitioned_faces,
            crate::triangulate::WINDING_MAX_VERTICES,
            crate::triangulate::WINDING_MAX_CROSSINGS,
            crate::triangulate::WINDING_MAX_TOUCHES,
            if scene.stats.unpartitioned_lights > 0 {
                format!(
                    " ({} emissive: their light is wrong there)",
                    scene.stats.unpartitioned_lights
                )
            } else {
                String::new()
            }
        ));
    }
    Ok(scene)
}

/// Checks an area light's vertex list: at least 3 finite vertices in one plane.
fn area_light_vertices(cx: &Ctx, vs: &Spanned<Vec<Xyz>>) -> Result<Vec<DVec3>> {
    let verts: Vec<DVec3> = vs
        .get_ref()
        .iter()
        .map(|v| DVec3::from_array(v.0))
        .collect();
    if verts.len() < 3 {
        return Err(cx.err(vs.span(), "an area light needs at least 3 vertices"));
    }
    if verts.iter().any(|v| !v.is_finite()) {
        return Err(cx.err(vs.span(), "area light vertices must be finite"));
    }
    let Some(defect) = planarity_defect(&verts) else {
        return Err(cx.err(
            vs.span(),
            "area light polygon is degenerate: zero net area (collinear vertices, or a loop \
             crossing itself whose lobes cancel: they face opposite ways, so it has no front side)",
        ));
    };
    if defect > AREA_LIGHT_PLANARITY_REL {
        return Err(cx.err(
            vs.span(),
            format!(
                "area light is not planar: a vertex is {defect:.3e} of its size off its plane \
                 (allowed {AREA_LIGHT_PLANARITY_REL:.1e})"
            ),
        ));
    }
    Ok(verts)
}
