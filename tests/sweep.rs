//! `svazek sweep` end to end at a tiny size: it writes the CSV and both charts, the CSV holds
//! one row per render with finite numbers, the reference is cached and reused.

use std::process::Command;

fn svazek() -> Command {
    Command::new(env!("CARGO_BIN_EXE_svazek"))
}

#[test]
fn sweep_writes_csv_and_charts_and_caches_the_reference() {
    let dir = std::env::temp_dir().join(format!("svazek-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = || {
        svazek()
            .args([
                "sweep",
                "--width",
                "16",
                "--height",
                "12",
                "--max-spp",
                "16",
            ])
            .args(["--reference-spp", "64", "--beam-spp", "1,4"])
            .args(["--max-light-samples", "16", "--out-dir"])
            .arg(&dir)
            .output()
            .unwrap()
    };
    let out = run();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "sweep failed: {err}");
    assert!(err.contains("reference: rendering 64 spp"), "{err}");
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows[0], svazek::chart::CSV_HEADER);
    // 1, 4, 16 spp point rays, two beam densities, the same with exact shadows.
    assert_eq!(rows.len(), 1 + 3 + 2 + 2, "{csv}");
    for r in &rows[1..] {
        let f: Vec<&str> = r.split(',').collect();
        assert_eq!(f.len(), 7, "{r}");
        for x in &f[3..6] {
            let v: f64 = x.parse().unwrap();
            assert!(v.is_finite() && v >= 0.0, "{r}");
        }
    }
    // Point-ray error falls from 1 to 16 spp.
    let rmse = |k: usize| rows[k].split(',').nth(4).unwrap().parse::<f64>().unwrap();
    assert!(rmse(3) < rmse(1), "{csv}");
    // The soft-shadow comparison: 1, 4, 16 light samples and exact, on shared film samples;
    // exact is closer to the many-sample reference than one light sample.
    let csv = std::fs::read_to_string(dir.join("sweep-shadows.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 1 + 3 + 1, "{csv}");
    // The method names hold a comma (quoted): read the numbers from the end of the row.
    let rmse = |k: usize| rows[k].rsplit(',').nth(2).unwrap().parse::<f64>().unwrap();
    assert!(rmse(4) < rmse(1), "{csv}");
    for f in [
        "sweep.svg",
        "sweep.png",
        "sweep-shadows.svg",
        "sweep-shadows.png",
    ] {
        assert!(std::fs::metadata(dir.join(f)).unwrap().len() > 1000, "{f}");
    }
    // A second sweep reuses the cached reference.
    let out = run();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("reference: cached"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_refuses_a_reference_of_the_wrong_size() {
    let dir = std::env::temp_dir().join(format!("svazek-sweep-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let reference = dir.join("ref.exr");
    let out = svazek()
        .args([
            "render", "--width", "8", "--height", "8", "--spp", "1", "-o",
        ])
        .arg(&reference)
        .output()
        .unwrap();
    assert!(out.status.success());
    let out = svazek()
        .args([
            "sweep",
            "--width",
            "16",
            "--height",
            "16",
            "--max-spp",
            "1",
            "--reference",
        ])
        .arg(&reference)
        .arg("--out-dir")
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("is 8x8"), "{err}");
    assert!(!err.contains("panicked"));
    let _ = std::fs::remove_dir_all(&dir);
}
