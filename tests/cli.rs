//! The `svazek` binary end to end: renders read back, compare output, and bad usage.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use svazek::compare::compare;
use svazek::output::Image;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_svazek"))
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("svazek-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    bin()
        .args(args)
        .output()
        .expect("cannot run the svazek binary")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A failure: non-zero exit, exactly one stderr line `svazek: error: ...`, no panic.
fn assert_clean_error(o: &Output, what: &str) -> String {
    let e = stderr(o);
    assert!(!o.status.success(), "{what}: exit code 0");
    assert!(!e.contains("panicked"), "{what}: panicked: {e}");
    let lines: Vec<&str> = e.lines().filter(|l| !l.trim().is_empty()).collect();
    let errors: Vec<&&str> = lines
        .iter()
        .filter(|l| l.starts_with("svazek: error: "))
        .collect();
    assert_eq!(errors.len(), 1, "{what}: want one error line, got {e:?}");
    assert!(
        lines.iter().all(|l| l.starts_with("svazek: ")),
        "{what}: stray stderr output {e:?}"
    );
    errors[0].to_string()
}

/// A small scene file per CONVENTIONS.md: an OBJ floor and block, one area light.
fn write_scene(dir: &Path) -> PathBuf {
    std::fs::write(
        dir.join("room.mtl"),
        "newmtl white\nKd 0.7 0.7 0.7\nnewmtl red\nKd 0.6 0.1 0.1\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("room.obj"),
        "mtllib room.mtl\n\
         v -5 0 -5\nv -5 0 5\nv 5 0 5\nv 5 0 -5\n\
         v -1 0 -1\nv -1 1 -1\nv 1 1 -1\nv 1 0 -1\n\
         usemtl white\nf 1 2 3 4\n\
         usemtl red\nf 5 6 7 8\n",
    )
    .unwrap();
    let scene = dir.join("room.toml");
    std::fs::write(
        &scene,
        "[camera]\n\
         eye = [0.0, 2.0, -8.0]\n\
         target = [0.0, 0.5, 0.0]\n\
         fov_y = 40.0\n\
         [image]\nwidth = 64\nheight = 64\n\
         [[mesh]]\npath = \"room.obj\"\n\
         [[light]]\ntype = \"area\"\n\
         vertices = [[-1.0, 3.0, -1.0], [1.0, 3.0, -1.0], [1.0, 3.0, 1.0], [-1.0, 3.0, 1.0]]\n\
         radiance = [10.0, 10.0, 10.0]\n",
    )
    .unwrap();
    scene
}

#[test]
fn render_exr_and_png_and_read_back() {
    let dir = tmp_dir("render");
    let scene = write_scene(&dir);
    for ext in ["exr", "png"] {
        let out = dir.join(format!("out.{ext}"));
        let o = run(&[
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            "12",
            "--height",
            "8",
            "--spp",
            "2",
            "--threads",
            "2",
        ]);
        assert!(o.status.success(), "render {ext} failed: {}", stderr(&o));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains("12x8") && stdout.contains("rays"),
            "{stdout}"
        );
        let img = Image::read(&out).unwrap();
        assert_eq!((img.width, img.height), (12, 8));
        assert!(img.rgb.iter().flatten().all(|c| c.is_finite() && *c >= 0.0));
        // The lit floor is visible: some pixel is not black.
        assert!(img.rgb.iter().flatten().any(|&c| c > 0.0));
        if ext == "exr" {
            let z = &img
                .layers
                .iter()
                .find(|(n, _)| n == "Z")
                .expect("Z layer")
                .1;
            assert!(z.iter().all(|d| d.is_finite() && *d >= 0.0));
            assert!(z.iter().any(|&d| d > 0.0));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_prints_the_four_metrics() {
    let dir = tmp_dir("compare");
    let a = Image {
        width: 3,
        height: 2,
        rgb: (0..6).map(|k| [k as f32 * 0.1, 0.5, 0.0]).collect(),
        layers: Vec::new(),
    };
    let mut b = a.clone();
    b.rgb[4] = [0.9, 0.1, 0.3];
    let (pa, pb) = (dir.join("a.exr"), dir.join("b.exr"));
    a.write(&pa).unwrap();
    b.write(&pb).unwrap();
    let o = run(&["compare", pa.to_str().unwrap(), pb.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let value = |name: &str| -> f64 {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("{name}: ")))
            .unwrap_or_else(|| panic!("no {name} in {text}"));
        line[name.len() + 2..]
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let m = compare(&a, &b).unwrap();
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-5 * y.abs();
    assert!(close(value("rmse"), m.rmse), "{text}");
    assert!(close(value("rel_mse"), m.rel_mse), "{text}");
    assert!((value("psnr") - m.psnr).abs() < 1e-3, "{text}");
    assert!(close(value("max_abs"), m.max_abs), "{text}");
    // The max_abs line names the pixel of the largest error: b differs from a only at
    // index 4 of a 3-wide image, pixel (1, 1).
    let max_line = text.lines().find(|l| l.starts_with("max_abs: ")).unwrap();
    assert_eq!(m.max_at, (1, 1));
    assert!(max_line.ends_with(" at pixel (1, 1)"), "{max_line}");
    assert_eq!(text.lines().count(), 4, "{text}");
    // PNG against EXR of a different size: a clean error.
    let small = Image {
        width: 1,
        height: 1,
        rgb: vec![[0.2; 3]],
        layers: Vec::new(),
    };
    let ps = dir.join("s.png");
    small.write(&ps).unwrap();
    let o = run(&["compare", ps.to_str().unwrap(), pb.to_str().unwrap()]);
    let e = assert_clean_error(&o, "size mismatch");
    assert!(e.contains("s.png") && e.contains("b.exr"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `compare --layer NAME`: the metrics of one EXR layer (here `shadow`, 0.25 off at one of
/// six pixels, while RGB are equal), and a clean error naming the file without the layer.
#[test]
fn compare_one_layer() {
    let dir = tmp_dir("compare-layer");
    let mut a = Image {
        width: 3,
        height: 2,
        rgb: vec![[0.5; 3]; 6],
        layers: vec![("shadow".into(), vec![0.0, 0.25, 0.5, 0.75, 1.0, 1.0])],
    };
    let b = a.clone();
    a.layers[0].1[2] = 0.75;
    let (pa, pb, pn) = (dir.join("a.exr"), dir.join("b.exr"), dir.join("n.exr"));
    a.write(&pa).unwrap();
    b.write(&pb).unwrap();
    Image {
        layers: Vec::new(),
        ..a.clone()
    }
    .write(&pn)
    .unwrap();
    let args = |x: &Path, y: &Path| {
        run(&[
            "compare",
            x.to_str().unwrap(),
            y.to_str().unwrap(),
            "--layer",
            "shadow",
        ])
    };
    let o = args(&pa, &pb);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let want = (0.25f64 * 0.25 / 6.0).sqrt();
    let rmse: f64 = text.lines().next().unwrap()["rmse: ".len()..]
        .parse()
        .unwrap();
    assert!((rmse - want).abs() <= 1e-6 * want, "{text}");
    assert!(
        text.contains("max_abs: 2.500000e-1 at pixel (2, 0)"),
        "{text}"
    );
    // Without --layer the same files compare equal (RGB).
    let o = run(&["compare", pa.to_str().unwrap(), pb.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("rmse: 0.000000e0"));
    // A file without the layer: one clean error naming it.
    let e = assert_clean_error(&args(&pa, &pn), "missing layer");
    assert!(
        e.contains("n.exr") && e.contains("reference B has no layer `shadow`"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_usage_is_one_clean_error_line() {
    let dir = tmp_dir("bad");
    let missing = dir.join("no-such-scene.toml");
    let missing = missing.to_str().unwrap();
    let jpg = dir.join("out.jpg");
    let exr = dir.join("out.exr");
    let no_folder = dir.join("no-such-folder").join("out.png");
    let folder = dir.join("folder.png");
    std::fs::create_dir_all(&folder).unwrap();
    let cases: Vec<(&str, Vec<&str>)> = vec![
        ("unknown flag", vec!["render", "--frobnicate"]),
        ("spp 0", vec!["render", "--spp", "0"]),
        ("width 0", vec!["render", "--width", "0"]),
        ("negative width", vec!["render", "--width", "-5"]),
        ("bad spp", vec!["render", "--spp", "lots"]),
        ("unknown method", vec!["render", "--method", "photon"]),
        (
            "missing scene",
            vec!["render", missing, "-o", exr.to_str().unwrap()],
        ),
        ("bad extension", vec!["render", "-o", jpg.to_str().unwrap()]),
        (
            "missing output folder",
            vec!["render", "-o", no_folder.to_str().unwrap()],
        ),
        (
            "output is a folder",
            vec!["render", "-o", folder.to_str().unwrap()],
        ),
        (
            "cone with box filter",
            vec![
                "render",
                "--method",
                "cone",
                "--filter",
                "box",
                "-o",
                exr.to_str().unwrap(),
            ],
        ),
        ("compare missing", vec!["compare", missing, missing]),
        ("unknown command", vec!["paint"]),
    ];
    for (what, args) in cases {
        let o = run(&args);
        let line = assert_clean_error(&o, what);
        match what {
            "missing scene" => assert!(line.contains("no-such-scene.toml"), "{line}"),
            "bad extension" => assert!(line.contains(".exr or .png"), "{line}"),
            "cone with box filter" => assert!(line.contains("filter"), "{line}"),
            // Refused before rendering (a render's write error would be the OS's message).
            "missing output folder" => {
                assert!(
                    line.contains("no-such-folder") && line.contains("does not exist"),
                    "{line}"
                )
            }
            "output is a folder" => assert!(line.contains("it is a folder"), "{line}"),
            // A value out of range, not an unknown flag `-5`.
            "negative width" => assert!(line.contains("-5 is not in"), "{line}"),
            _ => {}
        }
    }
    assert!(!jpg.exists() && !exr.exists());
    // Help is not an error.
    let o = run(&["--help"]);
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(
        help.contains("render") && help.contains("default scene"),
        "{help}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Writes `files` into a fresh directory for case `name` and returns it.
fn case_files(name: &str, files: &[(&str, &[u8])]) -> PathBuf {
    let dir = tmp_dir(&format!("malformed-{name}"));
    for (f, text) in files {
        std::fs::write(dir.join(f), text).unwrap();
    }
    dir
}

/// Camera lines 1-4 of the malformed scenes (as in tests/malformed_inputs.rs).
const CAM: &str = "[camera]\neye = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n";
/// Mesh lines 5-6.
const MESH: &str = "[[mesh]]\npath = \"m.obj\"\n";
const TRI: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

#[test]
fn malformed_inputs_exit_with_one_line_naming_file_and_line() {
    // A representative subset of tests/malformed_inputs.rs, run through the binary:
    // (name, files, scene to render, substrings the error line must contain).
    let scene = |extra: &str| format!("{CAM}{MESH}{extra}");
    let light = |body: &str| scene(&format!("[[light]]\n{body}"));
    type Case = (
        &'static str,
        Vec<(&'static str, String)>,
        &'static str,
        Vec<&'static str>,
    );
    let cases: Vec<Case> = vec![
        (
            "missing scene",
            vec![],
            "nope.toml",
            vec!["nope.toml", "cannot read"],
        ),
        (
            "bad toml",
            vec![
                ("scene.toml", "[camera\neye = 1\n".into()),
                ("m.obj", TRI.into()),
            ],
            "scene.toml",
            vec!["scene.toml:1"],
        ),
        (
            "unknown key",
            vec![
                ("scene.toml", format!("{CAM}focal = 3.0\n{MESH}")),
                ("m.obj", TRI.into()),
            ],
            "scene.toml",
            vec!["scene.toml:5", "focal"],
        ),
        (
            "missing mesh",
            vec![(
                "scene.toml",
                format!("{CAM}[[mesh]]\npath = \"absent.obj\"\n"),
            )],
            "scene.toml",
            vec!["scene.toml:6", "absent.obj"],
        ),
        (
            "empty scene",
            vec![("scene.toml", CAM.into())],
            "scene.toml",
            vec!["scene.toml", "mesh"],
        ),
        (
            "non-planar light",
            vec![
                (
                    "scene.toml",
                    light(
                        "type = \"area\"\nvertices = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], \
                         [1.0, 1.5, 1.0], [0.0, 1.0, 1.0]]\nradiance = [1.0, 1.0, 1.0]\n",
                    ),
                ),
                ("m.obj", TRI.into()),
            ],
            "scene.toml",
            vec!["scene.toml:9", "planar"],
        ),
        (
            "negative intensity",
            vec![
                (
                    "scene.toml",
                    light(
                        "type = \"point\"\nposition = [0.0, 1.0, 0.0]\n\
                         intensity = [-1.0, 1.0, 1.0]\n",
                    ),
                ),
                ("m.obj", TRI.into()),
            ],
            "scene.toml",
            vec!["scene.toml:10", "negative"],
        ),
        (
            "nan vertex",
            vec![
                ("scene.toml", scene("")),
                ("m.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n".into()),
            ],
            "scene.toml",
            vec!["m.obj:2", "finite"],
        ),
        (
            "out-of-range index",
            vec![
                ("scene.toml", scene("")),
                ("m.obj", format!("{TRI}f 1 2 4\n")),
            ],
            "scene.toml",
            vec!["m.obj:5", "out of range"],
        ),
        (
            "malformed face",
            vec![
                ("scene.toml", scene("")),
                ("m.obj", format!("{TRI}f 1 two 3\n")),
            ],
            "scene.toml",
            vec!["m.obj:5", "malformed"],
        ),
        (
            "empty obj",
            vec![("scene.toml", scene("")), ("m.obj", String::new())],
            "scene.toml",
            vec!["m.obj", "no faces"],
        ),
        (
            "missing mtl",
            vec![
                ("scene.toml", scene("")),
                ("m.obj", format!("mtllib absent.mtl\n{TRI}")),
            ],
            "scene.toml",
            vec!["m.obj:1", "absent.mtl"],
        ),
        (
            "negative albedo",
            vec![
                ("scene.toml", scene("")),
                ("m.obj", format!("mtllib m.mtl\nusemtl a\n{TRI}")),
                ("m.mtl", "newmtl a\nKd 0.5 -0.5 0.5\n".into()),
            ],
            "scene.toml",
            vec!["m.mtl:2", "negative"],
        ),
    ];
    for (name, files, load, want) in &cases {
        let bytes: Vec<(&str, &[u8])> = files.iter().map(|(f, t)| (*f, t.as_bytes())).collect();
        let dir = case_files(&name.replace(' ', "-"), &bytes);
        let out = dir.join("out.exr");
        let o = run(&[
            "render",
            dir.join(load).to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            "4",
            "--height",
            "4",
        ]);
        let line = assert_clean_error(&o, name);
        for w in want {
            assert!(line.contains(w), "{name}: `{line}` lacks `{w}`");
        }
        assert!(!out.exists(), "{name}: wrote an image");
        let _ = std::fs::remove_dir_all(&dir);
    }
    // Errors found after loading, without the image size flags the table passes: the error
    // line of rendering `toml` (with the mesh `m.obj`), which must fail and write nothing.
    let render_error = |tag: &str, toml: &str| {
        let dir = case_files(
            tag,
            &[("scene.toml", toml.as_bytes()), ("m.obj", TRI.as_bytes())],
        );
        let out = dir.join("out.png");
        let o = run(&[
            "render",
            dir.join("scene.toml").to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        let line = assert_clean_error(&o, tag);
        assert!(!out.exists(), "{tag}: wrote an image");
        let _ = std::fs::remove_dir_all(&dir);
        line
    };
    // An image size out of range that the scene file's [image] set: the error names the file.
    let line = render_error(
        "image-size",
        &scene("[image]\nwidth = 32768\nheight = 32768\n"),
    );
    for w in [
        "scene.toml",
        "image size 32768x32768 out of range",
        "[image]",
    ] {
        assert!(line.contains(w), "image size: `{line}` lacks `{w}`");
    }
    // A camera that loads but that the render cannot use (its view direction parallel to
    // `up` in f64): the error names the scene file.
    let far = "[camera]\neye = [0.0, 1e308, -4.5]\ntarget = [0.0, 0.2, 0.0]\nfov_y = 45.0\n\
               [[mesh]]\npath = \"m.obj\"\n";
    let line = render_error("far-eye", far);
    assert!(line.contains("scene.toml: camera"), "far eye: `{line}`");
    // A scene without lights is not an error: a warning on stderr and a black image.
    let dir = case_files(
        "no-lights",
        &[
            ("scene.toml", scene("").as_bytes()),
            ("m.obj", TRI.as_bytes()),
        ],
    );
    let out = dir.join("out.exr");
    let o = run(&[
        "render",
        dir.join("scene.toml").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "8",
        "--height",
        "8",
    ]);
    assert!(o.status.success(), "no lights: {}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.lines()
            .any(|l| l.starts_with("svazek: warning: ") && l.contains("no lights")),
        "{e}"
    );
    let img = Image::read(&out).unwrap();
    assert!(img.rgb.iter().flatten().all(|&c| c == 0.0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn default_scene_renders_without_a_scene_argument() {
    // `svazek render` without SCENE renders the embedded Cornell box; -o defaults to
    // render.png in the working directory.
    let dir = tmp_dir("default-small");
    let o = bin()
        .args(["render", "--width", "32", "--height", "32", "--spp", "4"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let img = Image::read(&dir.join("render.png")).unwrap();
    assert_eq!((img.width, img.height), (32, 32));
    // The red wall (x ~ 555) is on the left, the green wall on the right: middle row.
    let px = |i: u32, j: u32| img.rgb[(j * 32 + i) as usize];
    let (left, right) = (px(1, 16), px(30, 16));
    assert!(left[0] > 2.0 * left[1] && left[0] > 0.05, "left {left:?}");
    assert!(
        right[1] > 2.0 * right[0] && right[1] > 0.05,
        "right {right:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `svazek render ... | head -1`: stdout closed before the summary is written. The render
/// still succeeds and writes its image; nothing panics.
#[test]
fn a_closed_stdout_is_not_a_panic() {
    let dir = tmp_dir("closed-stdout");
    for args in [
        &[
            "render", "--width", "16", "--height", "16", "--spp", "1", "-o", "a.png",
        ][..],
        &[
            "render", "--method", "beam", "--width", "16", "--height", "16", "-o", "b.exr",
        ],
        &["--help"],
    ] {
        let mut child = bin()
            .args(args)
            .current_dir(&dir)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Close the read end at once: every write to stdout then fails (EPIPE).
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let e = stderr(&o);
        assert!(!e.contains("panicked"), "{args:?}: {e}");
        assert!(o.status.success(), "{args:?}: {:?} {e}", o.status);
    }
    assert!(dir.join("a.png").is_file() && dir.join("b.exr").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bare_svazek_renders_the_default_scene_to_render_png() {
    // The full default: 512 x 512, 16 spp (a few seconds on two cores; no flag shrinks it).
    let dir = tmp_dir("bare");
    let o = bin().current_dir(&dir).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("512x512") && stdout.contains("render.png"),
        "{stdout}"
    );
    let img = Image::read(&dir.join("render.png")).unwrap();
    assert_eq!((img.width, img.height), (512, 512));
    // Lit, not saturated everywhere, and the light itself is white (radiance [17, 12, 4]).
    let lit = img.rgb.iter().filter(|p| p[0] > 0.02).count();
    assert!(lit > 512 * 512 / 2, "{lit}");
    assert_eq!(img.rgb[60 * 512 + 256], [1.0; 3], "light pixel");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn beam_render_to_exr_has_all_layers_and_matches_point_rays() {
    let dir = tmp_dir("beam");
    let (beam, ray) = (dir.join("beam.exr"), dir.join("ray.exr"));
    let size = ["--width", "32", "--height", "32", "--shading", "flat"];
    let o = run(&[
        &["render", "--method", "beam", "-o", beam.to_str().unwrap()][..],
        &size,
    ]
    .concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("method beam"), "{stdout}");
    let img = Image::read(&beam).unwrap();
    assert_eq!((img.width, img.height), (32, 32));
    let mut names: Vec<&str> = img.layers.iter().map(|(n, _)| n.as_str()).collect();
    names.sort_unstable();
    assert_eq!(names, ["Z", "fallback", "regions", "shadow"]);
    let layer = |n: &str| &img.layers.iter().find(|(m, _)| m == n).unwrap().1;
    assert!(layer("fallback").iter().all(|&f| f == 0.0 || f == 1.0));
    assert!(
        layer("regions")
            .iter()
            .all(|&r| r >= 0.0 && r.fract() == 0.0)
    );
    assert!(
        layer("regions").iter().any(|&r| r >= 2.0),
        "no pixel with an edge"
    );
    assert!(layer("Z").iter().all(|d| d.is_finite() && *d >= 0.0));
    assert!(img.rgb.iter().flatten().all(|c| c.is_finite() && *c >= 0.0));
    // Flat shading is piecewise constant: the exact coverage agrees with a 256-spp point-ray
    // render (whose own RMSE against 1024 spp measures about 0.01; light pixels are 17 high).
    let o = run(&[
        &["render", "--spp", "256", "-o", ray.to_str().unwrap()][..],
        &size,
    ]
    .concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let m = compare(&img, &Image::read(&ray).unwrap()).unwrap();
    assert!(m.rmse < 0.03, "beam vs ray RMSE {}", m.rmse);
    let _ = std::fs::remove_dir_all(&dir);
}

/// CONVENTIONS.md: command-line flags override `[image]`, so a 0 there that `--width`
/// replaces is not an error; without the flag it is, naming the key's line.
#[test]
fn size_flags_override_an_invalid_image_table() {
    let dir = tmp_dir("override");
    let scene = write_scene(&dir);
    let text = std::fs::read_to_string(&scene)
        .unwrap()
        .replace("width = 64", "width = 0");
    std::fs::write(&scene, text).unwrap();
    let out = dir.join("out.png");
    let (s, o) = (scene.to_str().unwrap(), out.to_str().unwrap());
    let ok = run(&["render", s, "-o", o, "--width", "6", "--spp", "1"]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    let img = Image::read(&out).unwrap();
    assert_eq!((img.width, img.height), (6, 64));
    let bad = run(&["render", s, "-o", o, "--height", "6", "--spp", "1"]);
    let line = assert_clean_error(&bad, "width = 0 without --width");
    assert!(
        line.contains("room.toml:6") && line.contains("width"),
        "{line}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The beam and cone summaries count the quadrature points they shaded: with the cone's
/// `--spp` points in a pixel inside one polygon, a cone render of the embedded box shades at
/// least `spp` per covered pixel, and fewer than 3 x that (edge pixels take more).
#[test]
fn beam_and_cone_summaries_count_quadrature_points() {
    let dir = tmp_dir("quad-points");
    for method in ["beam", "cone"] {
        let out = dir.join(format!("{method}.png"));
        let o = run(&[
            "render",
            "--method",
            method,
            "--width",
            "24",
            "--height",
            "24",
            "--spp",
            "4",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        // The summary is on stdout.
        let e = String::from_utf8_lossy(&o.stdout).into_owned();
        let count = |name: &str| -> u64 {
            let at = e.find(name).unwrap_or_else(|| panic!("no {name}: {e}"));
            let before = e[..at].trim_end();
            let digits = before.rsplit(' ').next().unwrap();
            digits.parse().unwrap_or_else(|_| panic!("{name}: {e}"))
        };
        let points = count(" quadrature points");
        assert!(points >= 24 * 24 * 4 / 2, "{method}: {points} points: {e}");
        if method == "cone" {
            // Every pixel of the box sees a polygon; most lie inside one.
            assert!((24 * 24 * 4..3 * 24 * 24 * 4).contains(&points), "{e}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
