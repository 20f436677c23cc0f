//! A table of malformed scene, OBJ and MTL files: each must give a typed `Error::Input` whose
//! message names the file (and the line where the cause is known), never a panic.

use std::path::PathBuf;
use svazek::error::Error;
use svazek::load::{SizeOverride, load_scene, load_scene_sized};
use svazek::scene::Scene;

/// Camera lines 1-4 of every scene below.
const CAM: &str = "[camera]\neye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n";
/// Mesh lines 5-6.
const MESH: &str = "[[mesh]]\npath = \"m.obj\"\n";
const TRI: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

struct Case {
    name: &'static str,
    /// Files written to the case's directory: (name, contents).
    files: Vec<(&'static str, Vec<u8>)>,
    /// The file given to `load_scene`.
    load: &'static str,
    /// Substrings the error message must contain (file[:line], and a word of the cause).
    want: Vec<&'static str>,
}

fn s(t: &str) -> Vec<u8> {
    t.as_bytes().to_vec()
}

fn scene(extra: &str) -> Vec<u8> {
    s(&format!("{CAM}{MESH}{extra}"))
}

/// A scene with the standard camera and mesh and the OBJ `obj`.
fn obj_case(name: &'static str, obj: &str, want: Vec<&'static str>) -> Case {
    Case {
        name,
        files: vec![("scene.toml", scene("")), ("m.obj", s(obj))],
        load: "scene.toml",
        want,
    }
}

/// A scene whose text is `text`, with a good mesh.
fn toml_case(name: &'static str, text: &str, want: Vec<&'static str>) -> Case {
    Case {
        name,
        files: vec![("scene.toml", s(text)), ("m.obj", s(TRI))],
        load: "scene.toml",
        want,
    }
}

fn cases() -> Vec<Case> {
    let light = |body: &str| format!("{CAM}{MESH}[[light]]\n{body}");
    vec![
        Case {
            name: "missing scene",
            files: vec![],
            load: "nope.toml",
            want: vec!["nope.toml", "cannot read"],
        },
        // A scene file may be a pipe, so it is read up to a size; /dev/zero once filled 24 GB
        // until the kernel killed the process.
        Case {
            name: "scene file is a device without end",
            files: vec![],
            load: "/dev/zero",
            want: vec!["/dev/zero", "larger than 256 MiB"],
        },
        toml_case(
            "missing mesh",
            &format!("{CAM}[[mesh]]\npath = \"absent.obj\"\n"),
            vec!["scene.toml:6", "absent.obj"],
        ),
        toml_case(
            "mesh path is a directory",
            &format!("{CAM}[[mesh]]\npath = \".\"\n"),
            vec!["scene.toml:6", "cannot read"],
        ),
        toml_case(
            "mesh path is a device",
            &format!("{CAM}[[mesh]]\npath = \"/dev/zero\"\n"),
            vec!["scene.toml:6", "not a regular file"],
        ),
        obj_case(
            "material library is a device",
            &format!("mtllib /dev/zero\n{TRI}"),
            vec!["m.obj:1", "not a regular file"],
        ),
        obj_case(
            "missing mtl",
            &format!("mtllib absent.mtl\n{TRI}"),
            vec!["m.obj:1", "absent.mtl"],
        ),
        Case {
            name: "missing mtl among several on one line",
            files: vec![
                ("scene.toml", scene("")),
                (
                    "m.obj",
                    s(&format!("# two libraries\nmtllib a.mtl absent.mtl\n{TRI}")),
                ),
                ("a.mtl", s("newmtl a\nKd 0.5 0.5 0.5\n")),
            ],
            load: "scene.toml",
            want: vec!["m.obj:2", "absent.mtl", "name 2 of 2"],
        },
        toml_case(
            "duplicate key",
            &light(
                "type = \"point\"\nposition = [0.0, 1.0, 0.0]\nposition = [0.0, 1.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:10", "duplicate key `position`"],
        ),
        toml_case(
            "toml syntax error",
            "[camera\neye = 1\n",
            vec!["scene.toml:1"],
        ),
        toml_case(
            "toml syntax error later",
            &format!("{CAM}{MESH}[[light]]\ntype = = \"area\"\n"),
            vec!["scene.toml:8"],
        ),
        // toml's fixed-size arrays dropped extra elements silently (found by a review).
        toml_case(
            "camera eye with four components",
            &format!(
                "[camera]\neye = [0.0, 0.9, 1.0, 2.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n{MESH}"
            ),
            vec!["scene.toml:2", "invalid length 4", "3 numbers"],
        ),
        toml_case(
            "camera eye with a fourth component that is a string",
            &format!(
                "[camera]\neye = [0.0, 0.9, 1.0, \"x\"]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n{MESH}"
            ),
            vec!["scene.toml:2", "string"],
        ),
        toml_case(
            "light vertex with four components",
            &light(
                "type = \"area\"\nvertices = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 1.0, 7.0]]\nradiance = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:9", "invalid length 4"],
        ),
        toml_case(
            "radiance with four components",
            &light(
                "type = \"area\"\nvertices = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 1.0]]\nradiance = [1.0, 1.0, 1.0, 5.0]\n",
            ),
            vec!["scene.toml:10", "invalid length 4"],
        ),
        toml_case(
            "point light position with two components",
            &light("type = \"point\"\nposition = [0.0, 1.0]\nintensity = [1.0, 1.0, 1.0]\n"),
            vec!["scene.toml:9", "invalid length 2"],
        ),
        toml_case(
            "unknown key",
            &format!("{CAM}focal = 3.0\n{MESH}"),
            vec!["scene.toml:5", "focal"],
        ),
        toml_case(
            "unknown table",
            &format!("{CAM}{MESH}[render]\nspp = 4\n"),
            vec!["scene.toml:7", "render"],
        ),
        toml_case(
            "unknown light key",
            &light(
                "type = \"point\"\nposition = [0.0, 1.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\ncolour = 3\n",
            ),
            vec!["scene.toml:11", "colour"],
        ),
        toml_case(
            "wrong type",
            "[camera]\neye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = \"wide\"\n[[mesh]]\npath = \"m.obj\"\n",
            vec!["scene.toml:4"],
        ),
        toml_case(
            "vector too short",
            "[camera]\neye = [0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n[[mesh]]\npath = \"m.obj\"\n",
            vec!["scene.toml:2"],
        ),
        toml_case("missing camera", MESH, vec!["scene.toml", "camera"]),
        toml_case(
            "missing fov",
            "[camera]\neye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\n[[mesh]]\npath = \"m.obj\"\n",
            vec!["scene.toml", "fov_y"],
        ),
        toml_case(
            "zero fov",
            "[camera]\neye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 0.0\n[[mesh]]\npath = \"m.obj\"\n",
            vec!["scene.toml:4", "fov_y"],
        ),
        toml_case(
            "eye equals target",
            "[camera]\neye = [1.0, 0.0, 0.0]\ntarget = [1.0, 0.0, 0.0]\nfov_y = 40.0\n[[mesh]]\npath = \"m.obj\"\n",
            vec!["scene.toml:3", "target"],
        ),
        toml_case(
            "up parallel to view",
            &format!("{CAM}up = [0.0, 0.0, 2.0]\n{MESH}"),
            vec!["scene.toml:5", "up"],
        ),
        toml_case(
            "nan camera",
            "[camera]\neye = [nan, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n[[mesh]]\npath = \"m.obj\"\n",
            vec!["scene.toml:2", "finite"],
        ),
        toml_case(
            "zero width",
            &format!("{CAM}{MESH}[image]\nwidth = 0\n"),
            vec!["scene.toml:8", "width"],
        ),
        toml_case(
            "distant light direction whose length overflows",
            &light(
                "type = \"distant\"\ndirection = [1e308, 1e308, 0.0]\nangular_diameter = 0.5\nradiance = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:9", "out of range", "overflows"],
        ),
        toml_case(
            "distant light direction whose length underflows",
            &light(
                "type = \"distant\"\ndirection = [1e-200, 0.0, 0.0]\nangular_diameter = 0.5\nradiance = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:9", "out of range", "underflows"],
        ),
        toml_case(
            "zero distant light direction",
            &light(
                "type = \"distant\"\ndirection = [0.0, -0.0, 0.0]\nangular_diameter = 0.5\nradiance = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:9", "must not be zero"],
        ),
        toml_case(
            "negative height",
            &format!("{CAM}{MESH}[image]\nheight = -3\n"),
            vec!["scene.toml:8"],
        ),
        toml_case("scene with no meshes", CAM, vec!["scene.toml", "mesh"]),
        toml_case(
            "non-planar area light",
            &light(
                "type = \"area\"\nvertices = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.5, 1.0], [0.0, 1.0, 1.0]]\nradiance = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:9", "planar"],
        ),
        toml_case(
            "degenerate area light",
            &light(
                "type = \"area\"\nvertices = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [2.0, 1.0, 0.0]]\nradiance = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:9", "degenerate"],
        ),
        toml_case(
            "area light bow tie whose lobes cancel",
            &light(
                "type = \"area\"\nvertices = [[-0.5, 1.0, -0.5], [0.9, 1.0, 0.5], [0.5, 1.0, -0.5], [-0.5, 1.0, 0.5]]\nradiance = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:9", "degenerate", "lobes"],
        ),
        toml_case(
            "area light beyond the f64 range of areas",
            &light(
                "type = \"area\"\nvertices = [[0.0, 1e200, 0.0], [1e200, 1e200, 0.0], [1e200, 1e200, 1e200]]\nradiance = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:9", "out of range"],
        ),
        toml_case(
            "area light with two vertices",
            &light(
                "type = \"area\"\nvertices = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]\nradiance = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:9", "3 vertices"],
        ),
        toml_case(
            "nan light position",
            &light("type = \"point\"\nposition = [nan, 1.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\n"),
            vec!["scene.toml:9", "finite"],
        ),
        toml_case(
            "inf area light vertex",
            &light(
                "type = \"area\"\nvertices = [[0.0, 1.0, 0.0], [inf, 1.0, 0.0], [1.0, 1.0, 1.0]]\nradiance = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:9", "finite"],
        ),
        toml_case(
            "negative radiance",
            &light(
                "type = \"area\"\nvertices = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0]]\nradiance = [1.0, -1.0, 1.0]\n",
            ),
            vec!["scene.toml:10", "negative"],
        ),
        toml_case(
            "negative intensity",
            &light("type = \"point\"\nposition = [0.0, 1.0, 0.0]\nintensity = [-1.0, 1.0, 1.0]\n"),
            vec!["scene.toml:10", "negative"],
        ),
        toml_case(
            "unknown light type",
            &light("type = \"spot\"\nposition = [0.0, 1.0, 0.0]\n"),
            vec!["scene.toml:8", "spot"],
        ),
        toml_case(
            "point light keys in an area light",
            &light(
                "type = \"area\"\nvertices = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0]]\nradiance = [1.0, 1.0, 1.0]\nintensity = [1.0, 1.0, 1.0]\n",
            ),
            vec!["scene.toml:11", "intensity"],
        ),
        toml_case(
            "point light without intensity",
            &light("type = \"point\"\nposition = [0.0, 1.0, 0.0]\n"),
            vec!["scene.toml:7", "intensity"],
        ),
        obj_case(
            "nan vertex",
            "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n",
            vec!["m.obj:2", "finite"],
        ),
        obj_case(
            "inf vertex",
            "v 0 0 0\nv 1 0 0\nv 0 -inf 0\nf 1 2 3\n",
            vec!["m.obj:3", "finite"],
        ),
        obj_case(
            "zero vertex weight",
            "v 0 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            vec!["m.obj:1", "weight"],
        ),
        obj_case(
            "huge vertex overflows",
            "v 1e308 0 0 1e-10\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            vec!["m.obj:1", "finite"],
        ),
        obj_case(
            "out-of-range index",
            &format!("{TRI}f 1 2 4\n"),
            vec!["m.obj:5", "out of range"],
        ),
        obj_case(
            "forward reference",
            "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n",
            vec!["m.obj:3", "out of range"],
        ),
        obj_case(
            "negative index out of range",
            &format!("{TRI}f -1 -2 -4\n"),
            vec!["m.obj:5", "out of range"],
        ),
        obj_case(
            "zero index",
            &format!("{TRI}f 0 1 2\n"),
            vec!["m.obj:5", "index 0"],
        ),
        obj_case(
            "texture index out of range",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/-9 3/1\n",
            vec!["m.obj:5", "texture"],
        ),
        obj_case(
            "normal index out of range",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//2 3//1\n",
            vec!["m.obj:5", "normal"],
        ),
        obj_case(
            "malformed face line",
            &format!("{TRI}f 1 two 3\n"),
            vec!["m.obj:5", "malformed"],
        ),
        obj_case(
            "face with four slashes",
            &format!("{TRI}f 1/1/1/1 2 3\n"),
            vec!["m.obj:5", "malformed"],
        ),
        obj_case(
            "face without vertices",
            &format!("{TRI}f\n"),
            vec!["m.obj:5", "malformed"],
        ),
        obj_case(
            "face vertex without position",
            &format!("{TRI}f /1 2 3\n"),
            vec!["m.obj:5", "malformed"],
        ),
        obj_case(
            "empty texture index after a slash",
            &format!("{TRI}f 1/ 2 3\n"),
            vec!["m.obj:5", "malformed face vertex `1/`"],
        ),
        obj_case(
            "empty normal index after two slashes",
            &format!("{TRI}f 1 2// 3\n"),
            vec!["m.obj:5", "malformed face vertex `2//`"],
        ),
        obj_case(
            "empty normal index after v/vt/",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1/ 2/1 3/1\n",
            vec!["m.obj:5", "malformed face vertex `1/1/`"],
        ),
        obj_case(
            "vertex colour that is not a number",
            "v 0 0 0 1 0 0\nv 1 0 0 0 x 0\nv 0 1 0 0 0 1\nf 1 2 3\n",
            vec!["m.obj:2", "colour"],
        ),
        obj_case(
            "vertex colours on some vertices only",
            "v 0 0 0\nv 1 0 0 1 0 0\nv 0 1 0\nf 1 2 3\n",
            vec!["m.obj:2", "every vertex or none"],
        ),
        obj_case(
            "vertex colours missing after coloured vertices",
            "v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            vec!["m.obj:2", "every vertex or none"],
        ),
        obj_case(
            "malformed vertex",
            "v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            vec!["m.obj:1", "malformed"],
        ),
        obj_case("empty OBJ", "", vec!["m.obj", "no faces"]),
        obj_case(
            "OBJ with vertices only",
            "v 0 0 0\nv 1 0 0\n",
            vec!["m.obj", "no faces"],
        ),
        obj_case(
            "OBJ with only degenerate faces",
            "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 1\n",
            vec!["m.obj", "degenerate"],
        ),
        obj_case(
            "usemtl without a name",
            &format!("usemtl\n{TRI}"),
            vec!["m.obj:1", "usemtl"],
        ),
        Case {
            name: "OBJ not UTF-8",
            files: vec![
                ("scene.toml", scene("")),
                (
                    "m.obj",
                    b"v 0 0 0\nv 1 0 0\n# \xff\xfe\nv 0 1 0\nf 1 2 3\n".to_vec(),
                ),
            ],
            load: "scene.toml",
            want: vec!["m.obj:3", "UTF-8"],
        },
        Case {
            name: "negative albedo",
            files: vec![
                ("scene.toml", scene("")),
                ("m.obj", s(&format!("mtllib m.mtl\nusemtl a\n{TRI}"))),
                ("m.mtl", s("newmtl a\nKd 0.5 -0.5 0.5\n")),
            ],
            load: "scene.toml",
            want: vec!["m.mtl:2", "negative"],
        },
        Case {
            name: "colour with too few numbers",
            files: vec![
                ("scene.toml", scene("")),
                ("m.obj", s(&format!("mtllib m.mtl\nusemtl a\n{TRI}"))),
                ("m.mtl", s("newmtl a\nKd 0.5 0.5\n")),
            ],
            load: "scene.toml",
            want: vec!["m.mtl:2", "one number (grey) or three numbers"],
        },
        Case {
            name: "albedo with four numbers",
            files: vec![
                ("scene.toml", scene("")),
                ("m.obj", s(&format!("mtllib m.mtl\nusemtl a\n{TRI}"))),
                ("m.mtl", s("newmtl a\nKd 0.5 0. 5 0.5\n")),
            ],
            load: "scene.toml",
            want: vec!["m.mtl:2", "three numbers", "4 values"],
        },
        Case {
            name: "emission before the first newmtl",
            files: vec![
                ("scene.toml", scene("")),
                ("m.obj", s(&format!("mtllib m.mtl\nusemtl a\n{TRI}"))),
                ("m.mtl", s("Ke 5 5 5\nnewmtl a\nKd 0.5 0.5 0.5\n")),
            ],
            load: "scene.toml",
            want: vec!["m.mtl:1", "before the first `newmtl`"],
        },
        Case {
            name: "nan emission",
            files: vec![
                ("scene.toml", scene("")),
                ("m.obj", s(&format!("mtllib m.mtl\nusemtl a\n{TRI}"))),
                ("m.mtl", s("newmtl a\nKd 0.5 0.5 0.5\nKe 1 NaN 1\n")),
            ],
            load: "scene.toml",
            want: vec!["m.mtl:3", "finite"],
        },
        Case {
            name: "scene not UTF-8",
            files: vec![("scene.toml", b"[camera]\n\xc3\x28\n".to_vec())],
            load: "scene.toml",
            want: vec!["scene.toml:2", "UTF-8"],
        },
    ]
}

fn case_dir(i: usize) -> PathBuf {
    std::env::temp_dir().join(format!("svazek-malformed-{}-{i}", std::process::id()))
}

#[test]
fn every_malformed_input_is_a_typed_error_naming_file_and_line() {
    let mut failures = Vec::new();
    for (i, c) in cases().into_iter().enumerate() {
        let dir = case_dir(i);
        std::fs::create_dir_all(&dir).unwrap();
        for (name, text) in &c.files {
            std::fs::write(dir.join(name), text).unwrap();
        }
        let r = load_scene(&dir.join(c.load));
        match r {
            Ok(_) => failures.push(format!("{}: loaded without error", c.name)),
            Err(e) => {
                let msg = e.to_string();
                if !matches!(e, Error::Input { .. }) {
                    failures.push(format!("{}: not an Input error: {msg}", c.name));
                }
                for w in &c.want {
                    if !msg.contains(w) {
                        failures.push(format!("{}: `{msg}` lacks `{w}`", c.name));
                    }
                }
                if msg.contains('\n') {
                    failures.push(format!("{}: message is not one line: {msg:?}", c.name));
                }
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn well_formed_variants_load() {
    // The table's counterparts that must NOT be errors: defaults, warnings, skipped faces.
    let dir = case_dir(10_000);
    std::fs::create_dir_all(&dir).unwrap();
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\n\
               usemtl nosuch\nf 1 2 3\nf 1 2 4\nf 1 2\nusemtl a\nf -4 -3 -2\n";
    std::fs::write(dir.join("m.obj"), obj).unwrap();
    std::fs::write(dir.join("m.mtl"), "newmtl a\nKd 0.25 0.5 0.75\n").unwrap();
    std::fs::write(dir.join("scene.toml"), format!("{CAM}{MESH}")).unwrap();
    let s = load_scene(&dir.join("scene.toml")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    // No [image]: 512 x 512; no up: +y.
    assert_eq!((s.width, s.height), (512, 512));
    assert_eq!(s.camera.up, glam::DVec3::Y);
    // One good face per material; the collinear face and the two-vertex face are degenerate.
    assert_eq!(s.polygons.len(), 2);
    assert_eq!(s.stats.degenerate_faces, 2);
    let names: Vec<&str> = s
        .polygons
        .iter()
        .map(|p| s.materials[p.material as usize].name.as_str())
        .collect();
    assert_eq!(names, ["default", "a"]);
    assert_eq!(
        s.materials[s.polygons[0].material as usize].albedo,
        glam::DVec3::splat(0.8)
    );
    // Warnings: the unknown material (with its line) and no lights.
    assert!(
        s.stats
            .warnings
            .iter()
            .any(|w| w.contains("m.obj:6") && w.contains("nosuch"))
    );
    assert!(s.stats.warnings.iter().any(|w| w.contains("no lights")));
}

/// The message of loading `scene.toml` = `toml` with `m.obj` = `obj`, which must fail.
fn load_error(tag: usize, toml: &str, obj: &str) -> String {
    match load_files(
        tag,
        &[("scene.toml", toml), ("m.obj", obj)],
        SizeOverride::default(),
    ) {
        Ok(_) => panic!("case {tag} loaded"),
        Err(e) => e.to_string(),
    }
}

/// Camera directions at the ends of the f64 range load (the checks scale them by powers of two
/// first; `up = [0, 1e308, 1e308]` once read as "zero or parallel", a target 1e300 away as
/// "equals its eye"), and the same scenes render.
#[test]
fn cameras_at_the_ends_of_the_f64_range_load() {
    let obj = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";
    for (k, cam) in [
        "eye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1e308, 1e308]\n",
        "eye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1e-320, 0.0]\n",
        "eye = [0.0, 1e299, -1e300]\ntarget = [0.0, 0.0, 0.0]\n",
    ]
    .iter()
    .enumerate()
    {
        let toml = format!("[camera]\n{cam}fov_y = 40.0\n[image]\nwidth = 4\nheight = 4\n{MESH}");
        let s = load_files(
            100 + k,
            &[("scene.toml", &toml), ("m.obj", obj)],
            SizeOverride::default(),
        )
        .unwrap_or_else(|e| panic!("camera {k}: {e}"));
        svazek::camera::CameraFrame::new(&s.camera, 4, 4)
            .unwrap_or_else(|e| panic!("camera {k}: {e}"));
    }
    // Still errors: parallel up, coincident eye and target, a difference that overflows.
    for (k, (cam, says)) in [
        (
            "eye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, 1e308]\n",
            "parallel",
        ),
        (
            "eye = [1.0, 2.0, 3.0]\ntarget = [1.0, 2.0, 3.0]\n",
            "equals its eye",
        ),
        (
            "eye = [0.0, 0.0, -1e308]\ntarget = [0.0, 0.0, 1e308]\n",
            "too far",
        ),
    ]
    .iter()
    .enumerate()
    {
        let toml = format!("[camera]\n{cam}fov_y = 40.0\n{MESH}");
        let msg = load_error(110 + k, &toml, obj);
        assert!(
            msg.contains(says) && msg.contains("scene.toml:"),
            "case {k}: {msg}"
        );
    }
}

/// A mesh whose faces are all out of range says so, and counts degenerate faces only when
/// there are some (it once ended "...; the others degenerate" with no others).
#[test]
fn a_mesh_of_out_of_range_faces_counts_what_it_has() {
    let toml = format!("{CAM}{MESH}");
    for (k, (obj, says, not)) in [
        (
            "v 0 0 0\nv 1e200 0 0\nv 0 1e200 0\nv 0 0 1e200\nf 1 2 3\nf 1 3 4\n",
            "2 out of range",
            Some("degenerate"),
        ),
        (
            "v 0 0 0\nv 1e200 0 0\nv 0 1e200 0\nv 2e200 0 0\nf 1 2 3\nf 1 2 4\n",
            "1 out of range",
            None,
        ),
    ]
    .iter()
    .enumerate()
    {
        let msg = load_error(120 + k, &toml, obj);
        assert!(
            msg.contains(says) && msg.contains("m.obj"),
            "case {k}: {msg}"
        );
        match not {
            Some(w) => assert!(!msg.contains(w), "case {k}: {msg}"),
            None => assert!(msg.contains("1 degenerate"), "case {k}: {msg}"),
        }
    }
}

/// Writes `files` to a fresh directory and loads `scene.toml` from it with `size`.
fn load_files(
    tag: usize,
    files: &[(&str, &str)],
    size: SizeOverride,
) -> svazek::error::Result<Scene> {
    let dir = case_dir(20_000 + tag);
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let r = load_scene_sized(&dir.join("scene.toml"), size);
    let _ = std::fs::remove_dir_all(&dir);
    r
}

/// The first polygon's albedo is `albedo` (grey) and a warning names `at` and says `says`.
fn albedo_and_warning(s: &Scene, albedo: f64, at: &str, says: &str) {
    let got = s.materials[s.polygons[0].material as usize].albedo;
    assert_eq!(got, glam::DVec3::splat(albedo));
    assert!(
        s.stats
            .warnings
            .iter()
            .any(|w| w.contains(at) && w.contains(says)),
        "{:?}",
        s.stats.warnings
    );
}

/// Inputs that load but that tobj read wrongly or silently (found by fuzzing the loader).
#[test]
fn quietly_misread_inputs_load_right_or_warn() {
    let scene = format!("{CAM}{MESH}");
    // A polyline of three vertices is not a face (tobj 4.0.5 made it a triangle).
    let s = load_files(
        0,
        &[
            ("scene.toml", &scene),
            (
                "m.obj",
                "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nl 2 3 4\nl 1 4\n",
            ),
        ],
        SizeOverride::default(),
    )
    .unwrap();
    assert_eq!(s.polygons.len(), 1);
    assert_eq!(s.stats.degenerate_faces, 0);
    // A material used before the library that defines it: tobj leaves it grey; say so.
    let s = load_files(
        1,
        &[
            ("scene.toml", &scene),
            ("m.obj", &format!("usemtl a\nmtllib m.mtl\n{TRI}")),
            ("m.mtl", "newmtl a\nKd 0.25 0.5 0.75\n"),
        ],
        SizeOverride::default(),
    )
    .unwrap();
    albedo_and_warning(&s, 0.8, "m.obj:1", "before the `mtllib`");
    // A material defined twice: the later definition wins; say so.
    let s = load_files(
        2,
        &[
            ("scene.toml", &scene),
            ("m.obj", &format!("mtllib m.mtl\nusemtl a\n{TRI}")),
            (
                "m.mtl",
                "newmtl a\nKd 0.25 0.5 0.75\nnewmtl a\nKd 0.5 0.5 0.5\n",
            ),
        ],
        SizeOverride::default(),
    )
    .unwrap();
    albedo_and_warning(&s, 0.5, "m.mtl:3", "defined again");
}

/// `mtllib a.mtl b.mtl` loads both libraries, in order (a later definition wins); a name with
/// spaces that names a file is one name.
#[test]
fn mtllib_loads_every_library_named() {
    let scene = format!("{CAM}{MESH}");
    let faces = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 2 4 3\n";
    let s = load_files(
        4,
        &[
            ("scene.toml", &scene),
            ("m.obj", &format!("mtllib  a.mtl\tb.mtl \n{faces}")),
            (
                "a.mtl",
                "newmtl a\nKd 0.25 0.25 0.25\nnewmtl b\nKd 0.1 0.1 0.1\n",
            ),
            ("b.mtl", "newmtl b\nKd 0.5 0.5 0.5\n"),
        ],
        SizeOverride::default(),
    )
    .unwrap();
    let albedo = |p: usize| s.materials[s.polygons[p].material as usize].albedo.x;
    assert_eq!((albedo(0), albedo(1)), (0.25, 0.5));
    assert!(
        !s.stats.warnings.iter().any(|w| w.contains("not defined")),
        "{:?}",
        s.stats.warnings
    );
    // `b` is in both libraries: a warning naming both, once.
    let twice: Vec<&String> = s
        .stats
        .warnings
        .iter()
        .filter(|w| w.contains("`b`") && w.contains("defined in"))
        .collect();
    assert!(
        twice.len() == 1 && twice[0].contains("m.obj:1") && twice[0].contains("a.mtl"),
        "{:?}",
        s.stats.warnings
    );
    // A library named twice is read for tobj twice but checked once: its warning (an albedo
    // above 1) appears once, and no material counts as defined in two libraries.
    let s = load_files(
        40,
        &[
            ("scene.toml", &scene),
            ("m.obj", &format!("mtllib a.mtl\nmtllib a.mtl\n{faces}")),
            ("a.mtl", "newmtl a\nKd 2 2 2\nnewmtl b\nKd 0.1 0.1 0.1\n"),
        ],
        SizeOverride::default(),
    )
    .unwrap();
    let above: Vec<&String> = s
        .stats
        .warnings
        .iter()
        .filter(|w| w.contains("above 1"))
        .collect();
    assert_eq!(above.len(), 1, "{:?}", s.stats.warnings);
    assert!(
        !s.stats.warnings.iter().any(|w| w.contains("defined in")),
        "{:?}",
        s.stats.warnings
    );
    // A file whose name has a space is still one name.
    let s = load_files(
        5,
        &[
            ("scene.toml", &scene),
            ("m.obj", &format!("mtllib my lib.mtl\n{faces}")),
            (
                "my lib.mtl",
                "newmtl a\nKd 0.25 0.25 0.25\nnewmtl b\nKd 0.5 0.5 0.5\n",
            ),
        ],
        SizeOverride::default(),
    )
    .unwrap();
    assert_eq!(s.materials[s.polygons[1].material as usize].albedo.x, 0.5);
}

/// A radiance above the largest f32 (an MTL `Ke`, a scene light's `radiance`) loads with a
/// warning naming its file and line: the f32 image clamps pixels that see it. Up to f32::MAX
/// there is none; non-finite values stay errors (the table above).
#[test]
fn radiance_beyond_f32_is_a_warning() {
    let big = |s: &Scene, at: &str| {
        s.stats
            .warnings
            .iter()
            .any(|w| w.contains(at) && w.contains("above the largest f32") && w.contains("clamped"))
    };
    // Facing the camera (at -z).
    let obj = "mtllib m.mtl\nusemtl a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 3 2\n";
    let mtl = |ke: &str| format!("newmtl a\nKd 0.5 0.5 0.5\nKe {ke}\n");
    let s = load_files(
        6,
        &[
            ("scene.toml", &format!("{CAM}{MESH}")),
            ("m.obj", obj),
            ("m.mtl", &mtl("1 1e39 1")),
        ],
        SizeOverride {
            width: Some(16),
            height: Some(16),
        },
    )
    .unwrap();
    assert!(big(&s, "m.mtl:3"), "{:?}", s.stats.warnings);
    // The camera sees the emitter: its pixels hold the largest f32.
    let ctx = svazek::shading::RenderContext::new(
        &s,
        svazek::shading::RenderOptions {
            shading: svazek::shading::Shading::Flat,
            ..Default::default()
        },
    )
    .unwrap();
    let r = svazek::render(&ctx, &|_| {});
    assert!(r.rgb.iter().any(|p| p[1] == f32::MAX), "no clamped pixel");
    let f32_max = format!("{:?}", f64::from(f32::MAX));
    let s = load_files(
        7,
        &[
            ("scene.toml", &format!("{CAM}{MESH}")),
            ("m.obj", obj),
            ("m.mtl", &mtl(&format!("{f32_max} 1 1"))),
        ],
        SizeOverride::default(),
    )
    .unwrap();
    assert!(!big(&s, "m.mtl"), "{:?}", s.stats.warnings);
    // Scene-file lights, area and round.
    let lights = "[[light]]\ntype = \"area\"\nvertices = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]\n\
                  radiance = [1e300, 0.0, 0.0]\n\
                  [[light]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 3.0]\nradius = 1.0\n\
                  radiance = [1.0, 1.0, 3.5e38]\n";
    let s = load_files(
        8,
        &[
            ("scene.toml", &format!("{CAM}{MESH}{lights}")),
            ("m.obj", TRI),
        ],
        SizeOverride::default(),
    )
    .unwrap();
    assert!(big(&s, "scene.toml:10"), "{:?}", s.stats.warnings);
    assert!(big(&s, "scene.toml:15"), "{:?}", s.stats.warnings);
}

/// `Kd r [g b]` (the MTL format): one number is grey, for every colour statement (tobj
/// panicked on it).
#[test]
fn one_number_colours_load_as_grey() {
    let s = load_files(
        3,
        &[
            ("scene.toml", &format!("{CAM}{MESH}")),
            ("m.obj", &format!("mtllib m.mtl\nusemtl a\n{TRI}")),
            ("m.mtl", "newmtl a\nKa 0.1\nKd 0.25\nKs 0.5\nKe 3\n"),
        ],
        SizeOverride::default(),
    )
    .unwrap();
    let m = &s.materials[s.polygons[0].material as usize];
    assert_eq!(m.albedo, glam::DVec3::splat(0.25));
    assert_eq!(m.emission, glam::DVec3::splat(3.0));
    assert_eq!(s.lights.len(), 1);
}

/// `Ka` / `Ks` in the `spectral` or `xyz` forms (colours svazek does not use) are ignored with
/// a warning naming the line; `Kd` / `Ke` in those forms are errors naming the line (they were
/// all errors, so real-world MTL files with spectral ambient colours did not load).
#[test]
fn spectral_and_xyz_colours() {
    let mtl = "newmtl a\nKa spectral ka.rfl 1.0\nKd 0.25 0.5 0.75\nKs xyz 0.1 0.2 0.3\n";
    let s = load_files(
        14,
        &[
            ("scene.toml", &format!("{CAM}{MESH}")),
            ("m.obj", &format!("mtllib m.mtl\nusemtl a\n{TRI}")),
            ("m.mtl", mtl),
        ],
        SizeOverride::default(),
    )
    .unwrap();
    let m = &s.materials[s.polygons[0].material as usize];
    assert_eq!(m.albedo, glam::DVec3::new(0.25, 0.5, 0.75));
    for line in ["m.mtl:2", "m.mtl:4"] {
        assert!(
            s.stats
                .warnings
                .iter()
                .any(|w| w.contains(line) && w.contains("ignored")),
            "{line}: {:?}",
            s.stats.warnings
        );
    }
    for (k, bad) in ["Kd spectral kd.rfl", "Ke xyz 1 1 1"]
        .into_iter()
        .enumerate()
    {
        let e = load_files(
            15 + k,
            &[
                ("scene.toml", &format!("{CAM}{MESH}")),
                ("m.obj", &format!("mtllib m.mtl\nusemtl a\n{TRI}")),
                ("m.mtl", &format!("newmtl a\n{bad}\n")),
            ],
            SizeOverride::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("m.mtl:2") && e.contains("not supported"), "{e}");
    }
}

/// `--width` / `--height` override `[image]` (CONVENTIONS.md): an overridden 0 or negative
/// side is not an error; one that is not overridden is, naming the key and its line.
#[test]
fn size_overrides_win_over_the_image_table() {
    let text = format!("{CAM}{MESH}[image]\nwidth = 0\nheight = -4\n");
    let files = [("scene.toml", text.as_str()), ("m.obj", TRI)];
    let both = SizeOverride {
        width: Some(32),
        height: Some(16),
    };
    let s = load_files(10, &files, both).unwrap();
    assert_eq!((s.width, s.height), (32, 16));
    let e = load_files(
        11,
        &files,
        SizeOverride {
            width: Some(32),
            height: None,
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("scene.toml:9") && e.contains("height"), "{e}");
    let e = load_files(
        12,
        &files,
        SizeOverride {
            width: None,
            height: Some(8),
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("scene.toml:8") && e.contains("width"), "{e}");
    let e = load_files(
        13,
        &files,
        SizeOverride {
            width: Some(0),
            height: Some(8),
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("width") && e.contains("got 0"), "{e}");
}

/// Meshes far beyond 1e+-75 load (their areas once left the f64 range while squared and the
/// faces were dropped as "degenerate"), without a warning (the renderers follow them: see
/// tests/scale.rs) unless they are tiny beside the camera's distance (below 1e-75 of it: a
/// "too small" warning, beyond the renderers' dynamic range); beyond 1e+-154, where their
/// areas leave the f64 range, the error says "out of range".
#[test]
fn huge_and_tiny_meshes_load_or_are_out_of_range() {
    for (e, ok) in [
        (-150, true),
        (-100, true),
        (-80, true),
        (-70, true),
        (0, true),
        (70, true),
        (80, true),
        (100, true),
        (150, true),
        (-170, false),
        (200, false),
    ] {
        let obj = format!("v 0 0 0\nv 1e{e} 0 0\nv 0 1e{e} 0\nv 1e{e} 1e{e} 0\nf 1 2 4 3\n");
        let r = load_files(
            30,
            &[("scene.toml", &format!("{CAM}{MESH}")), ("m.obj", &obj)],
            SizeOverride::default(),
        );
        match (r, ok) {
            (Ok(s), true) => {
                assert_eq!(s.polygons.len(), 1, "1e{e}");
                let want = 10f64.powi(2 * e);
                assert!(
                    (s.polygons[0].area - want).abs() <= 1e-12 * want,
                    "1e{e}: {}",
                    s.polygons[0].area
                );
                assert_eq!(s.polygons[0].normal, glam::DVec3::Z);
                // The scene has no lights (a warning); a mesh below 1e-75 seen from 5 units
                // away is beyond the renderers' dynamic range (a warning: see tests/scale.rs).
                let range = s.stats.warnings.iter().any(|w| w.contains("too small"));
                assert_eq!(range, e < -75, "1e{e}: {:?}", s.stats.warnings);
                assert!(
                    s.stats
                        .warnings
                        .iter()
                        .all(|w| w.contains("no lights") || w.contains("too small")),
                    "1e{e}: {:?}",
                    s.stats.warnings
                );
            }
            (Err(err), false) => {
                let m = err.to_string();
                assert!(
                    m.contains("m.obj") && m.contains("out of range"),
                    "1e{e}: {m}"
                );
            }
            (r, _) => panic!("1e{e}: {:?}", r.map(|s| s.polygons.len())),
        }
    }
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    fn num() -> impl Strategy<Value = &'static str> {
        prop::sample::select(vec![
            "0", "1", "-1", "0.5", "2.5", "-0", "nan", "inf", "-inf", "1e308", "1e-320", "x", "",
        ])
    }

    fn idx() -> impl Strategy<Value = String> {
        let i = prop::sample::select(vec![
            "1",
            "2",
            "3",
            "4",
            "-1",
            "-2",
            "-5",
            "0",
            "99",
            "-99",
            "a",
            "",
            "99999999999999999999",
        ]);
        (i.clone(), prop::option::of(i.clone()), prop::option::of(i)).prop_map(|(v, t, n)| {
            match (t, n) {
                (None, None) => v.to_string(),
                (Some(t), None) => format!("{v}/{t}"),
                (t, Some(n)) => format!("{v}/{}/{n}", t.unwrap_or("")),
            }
        })
    }

    /// One OBJ line from a small grammar of valid and invalid pieces.
    fn obj_line() -> impl Strategy<Value = String> {
        prop_oneof![
            4 => (num(), num(), num()).prop_map(|(a, b, c)| format!("v {a} {b} {c}")),
            1 => (num(), num(), num(), num()).prop_map(|(a, b, c, w)| format!("v {a} {b} {c} {w}")),
            1 => (num(), num()).prop_map(|(a, b)| format!("vt {a} {b}")),
            1 => (num(), num(), num()).prop_map(|(a, b, c)| format!("vn {a} {b} {c}")),
            4 => prop::collection::vec(idx(), 0..6).prop_map(|v| format!("f {}", v.join(" "))),
            1 => prop::collection::vec(idx(), 0..3).prop_map(|v| format!("l {}", v.join(" "))),
            1 => prop::sample::select(vec![
                "usemtl a", "usemtl b", "usemtl", "mtllib m.mtl", "mtllib", "mtllib none.mtl",
                "o thing", "g", "o", "# comment", "", "s off", "\u{a0}v 1 2 3", "f\t1\t2\t3",
            ])
            .prop_map(str::to_string),
        ]
    }

    fn mtl_line() -> impl Strategy<Value = String> {
        prop_oneof![
            2 => prop::sample::select(vec!["newmtl a", "newmtl b", "newmtl", "illum", "illum 300",
                "map_Kd", "map_Kd tex.png", "Ns", "d 0.5", "bump"]).prop_map(str::to_string),
            3 => (prop::sample::select(vec!["Kd", "Ke", "Ka", "Ks"]),
                  prop::collection::vec(num(), 0..5))
                .prop_map(|(k, v)| format!("{k} {}", v.join(" "))),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Random OBJ/MTL text never panics; a successful load has only finite, non-degenerate
        /// geometry; a failure is an Input error naming one of the files.
        #[test]
        fn random_obj_and_mtl_never_panic(
            obj in prop::collection::vec(obj_line(), 0..24),
            mtl in prop::collection::vec(mtl_line(), 0..8),
            case in 0u32..1_000_000,
        ) {
            let dir = std::env::temp_dir()
                .join(format!("svazek-fuzz-{}-{case}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(dir.join("scene.toml"), format!("{CAM}{MESH}")).unwrap();
            std::fs::write(dir.join("m.obj"), obj.join("\n")).unwrap();
            std::fs::write(dir.join("m.mtl"), mtl.join("\n")).unwrap();
            let r = load_scene(&dir.join("scene.toml"));
            let _ = std::fs::remove_dir_all(&dir);
            match r {
                Ok(s) => {
                    prop_assert!(!s.polygons.is_empty());
                    prop_assert!(s.positions.iter().all(|p| p.is_finite()));
                    for p in &s.polygons {
                        prop_assert!(p.area > 0.0 && p.area.is_finite() && p.normal.is_finite());
                    }
                    for m in &s.materials {
                        prop_assert!(m.albedo.is_finite() && m.albedo.min_element() >= 0.0);
                        prop_assert!(m.emission.is_finite() && m.emission.min_element() >= 0.0);
                    }
                }
                Err(e) => {
                    let msg = e.to_string();
                    prop_assert!(matches!(e, Error::Input { .. }), "{}", msg);
                    prop_assert!(
                        msg.contains("m.obj") || msg.contains("m.mtl"),
                        "{}", msg
                    );
                }
            }
        }
    }
}
