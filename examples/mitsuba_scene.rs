//! Writes a svazek scene as a Mitsuba 3 scene, for an independent reference render.
//!
//! ```text
//! cargo run --release --example mitsuba_scene -- SCENE.toml OUT_DIR [--spp N] [--seed S]
//!     [--width W] [--height H]
//! ```
//!
//! `OUT_DIR/scene.xml` and one OBJ per material (`OUT_DIR/mesh_K.obj`) hold the scene as
//! svazek loaded it: svazek's own triangles (so concave and folded polygons are triangulated
//! the same way), each material's albedo as a two-sided diffuse BSDF, emissive polygons as
//! one-sided area emitters, point lights as point emitters, the pinhole camera and a box
//! pixel filter, rendered by Mitsuba's `direct` integrator (direct illumination only, as
//! svazek). Render it with `mitsuba -m scalar_rgb OUT_DIR/scene.xml -o ref.exr` (the pip
//! package `mitsuba`) and compare with `svazek compare`; README "An independent reference:
//! Mitsuba 3" gives the steps and what they measured.
//!
//! Sphere and distant lights are not exported (an error): svazek's are invisible to the
//! camera and cast no shadow of themselves, which no Mitsuba emitter reproduces exactly.
//! Mitsuba's stratified sampler rounds `--spp` up to a square number; give a square (the
//! default 1024 is one) so that both renderers use the same count.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use svazek::scene::{Light, Scene};

/// Writes a svazek scene as a Mitsuba 3 scene (module doc).
#[derive(clap::Parser)]
struct Args {
    /// The svazek scene file (TOML).
    scene: PathBuf,
    /// Folder for scene.xml and the meshes (created if missing).
    out: PathBuf,
    /// Samples per pixel of Mitsuba's stratified sampler (a square number).
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(1..))]
    spp: u32,
    /// Mitsuba's sampler seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Image width (default: the scene file's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    width: Option<u32>,
    /// Image height (default: the scene file's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    height: Option<u32>,
}

fn main() {
    let a = <Args as clap::Parser>::parse();
    if let Err(e) = run(&a) {
        eprintln!("mitsuba_scene: error: {e}");
        std::process::exit(1);
    }
}

fn run(a: &Args) -> Result<(), String> {
    let size = svazek::load::SizeOverride {
        width: a.width,
        height: a.height,
    };
    let s = svazek::load::load_scene_sized(&a.scene, size).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let xml = scene_xml(&s, &a.out, s.width, s.height, a.spp, a.seed)?;
    let path = a.out.join("scene.xml");
    std::fs::write(&path, xml).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!("mitsuba_scene: wrote {}", path.display());
    Ok(())
}

fn v3(v: glam::DVec3) -> String {
    format!("{:?}, {:?}, {:?}", v.x, v.y, v.z)
}

/// The XML, writing each material's triangles to `dir/mesh_K.obj` on the way.
fn scene_xml(s: &Scene, dir: &Path, w: u32, h: u32, spp: u32, seed: u64) -> Result<String, String> {
    let c = &s.camera;
    // Mitsuba clips at 0.01 and 1e4 by default, absolute lengths: take them from the scene
    // (everything from a millionth of its size to beyond its farthest point from the eye).
    let b = s.bounds();
    let reach = (b.min - c.eye).abs().max((b.max - c.eye).abs()).length();
    let (near, far) = (1e-6 * reach, 2.0 * reach);
    let mut x = String::new();
    let _ = writeln!(x, "<scene version=\"3.0.0\">");
    let _ = writeln!(x, "  <integrator type=\"direct\"/>");
    let _ = writeln!(
        x,
        "  <sensor type=\"perspective\">\n    <float name=\"fov\" value=\"{:?}\"/>\n    \
         <string name=\"fov_axis\" value=\"y\"/>\n    \
         <float name=\"near_clip\" value=\"{near:?}\"/>\n    \
         <float name=\"far_clip\" value=\"{far:?}\"/>\n    <transform name=\"to_world\">\n      \
         <lookat origin=\"{}\" target=\"{}\" up=\"{}\"/>\n    \
         </transform>\n    <sampler type=\"stratified\">\n      \
         <integer name=\"sample_count\" value=\"{spp}\"/>\n      \
         <integer name=\"seed\" value=\"{seed}\"/>\n    </sampler>\n    \
         <film type=\"hdrfilm\">\n      <integer name=\"width\" value=\"{w}\"/>\n      \
         <integer name=\"height\" value=\"{h}\"/>\n      <rfilter type=\"box\"/>\n      \
         <string name=\"pixel_format\" value=\"rgb\"/>\n      \
         <string name=\"component_format\" value=\"float32\"/>\n    </film>\n  </sensor>",
        c.fov_y_deg,
        v3(c.eye),
        v3(c.target),
        v3(c.up)
    );
    // Triangles by material.
    let mut by_mat: Vec<Vec<[u32; 3]>> = vec![Vec::new(); s.materials.len()];
    for (t, &p) in s.triangles.iter().zip(&s.tri_polygon) {
        by_mat[s.polygons[p as usize].material as usize].push(*t);
    }
    for (k, tris) in by_mat.iter().enumerate() {
        if tris.is_empty() {
            continue;
        }
        let m = &s.materials[k];
        let mut obj = String::new();
        for t in tris {
            for &i in t {
                let p = s.positions[i as usize];
                let _ = writeln!(obj, "v {:?} {:?} {:?}", p.x, p.y, p.z);
            }
        }
        for j in 0..tris.len() {
            let _ = writeln!(obj, "f {} {} {}", 3 * j + 1, 3 * j + 2, 3 * j + 3);
        }
        let file = dir.join(format!("mesh_{k}.obj"));
        std::fs::write(&file, obj).map_err(|e| format!("{}: {e}", file.display()))?;
        let emitter = if m.is_emissive() {
            format!(
                "\n    <emitter type=\"area\">\n      <rgb name=\"radiance\" value=\"{}\"/>\n    </emitter>",
                v3(m.emission)
            )
        } else {
            String::new()
        };
        let _ = writeln!(
            x,
            "  <!-- material {name} -->\n  <shape type=\"obj\">\n    \
             <string name=\"filename\" value=\"mesh_{k}.obj\"/>\n    \
             <boolean name=\"face_normals\" value=\"true\"/>\n    <bsdf type=\"twosided\">\n      \
             <bsdf type=\"diffuse\">\n        <rgb name=\"reflectance\" value=\"{}\"/>\n      \
             </bsdf>\n    </bsdf>{emitter}\n  </shape>",
            // svazek's emitters reflect nothing (CONVENTIONS: "it reflects nothing")
            v3(if m.is_emissive() {
                glam::DVec3::ZERO
            } else {
                m.albedo
            }),
            name = m.name.replace("--", "- -"),
        );
    }
    for l in &s.lights {
        match l {
            Light::Area { .. } => {} // its polygon is exported with its material above
            Light::Point {
                position,
                intensity,
            } => {
                let _ = writeln!(
                    x,
                    "  <emitter type=\"point\">\n    <point name=\"position\" value=\"{}\"/>\n    \
                     <rgb name=\"intensity\" value=\"{}\"/>\n  </emitter>",
                    v3(*position),
                    v3(*intensity)
                );
            }
            Light::Sphere { .. } | Light::Distant { .. } => {
                return Err(
                    "sphere and distant lights have no exact Mitsuba counterpart (see the doc)"
                        .into(),
                );
            }
        }
    }
    x.push_str("</scene>\n");
    Ok(x)
}
