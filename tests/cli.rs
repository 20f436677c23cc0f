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
    assert_clean_error(&o, "size mismatch");
}

#[test]
fn bad_usage_is_one_clean_error_line() {
    let dir = tmp_dir("bad");
    let missing = dir.join("no-such-scene.toml");
    let missing = missing.to_str().unwrap();
    let jpg = dir.join("out.jpg");
    let exr = dir.join("out.exr");
    let cases: Vec<(&str, Vec<&str>)> = vec![
        ("unknown flag", vec!["render", "--frobnicate"]),
        ("spp 0", vec!["render", "--spp", "0"]),
        ("width 0", vec!["render", "--width", "0"]),
        ("bad spp", vec!["render", "--spp", "lots"]),
        ("unknown method", vec!["render", "--method", "photon"]),
        (
            "missing scene",
            vec!["render", missing, "-o", exr.to_str().unwrap()],
        ),
        ("bad extension", vec!["render", "-o", jpg.to_str().unwrap()]),
        (
            "beam",
            vec!["render", "--method", "beam", "-o", exr.to_str().unwrap()],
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
            "beam" => assert!(line.contains("not yet implemented"), "{line}"),
            _ => {}
        }
    }
    assert!(!jpg.exists() && !exr.exists());
    // Help is not an error.
    let o = run(&["--help"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("render"));
}
