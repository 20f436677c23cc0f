//! ARCHITECTURE.md's tolerance table lists every constant of `beams/src/tol.rs` (the guide:
//! one module owns every tolerance, and the table says where each one lives and why).

#[test]
fn every_tolerance_is_in_the_architecture_table() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let tol = std::fs::read_to_string(root.join("beams/src/tol.rs")).unwrap();
    let doc = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let rows: Vec<&str> = doc.lines().filter(|l| l.starts_with("| ")).collect();
    let names: Vec<&str> = tol
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix("pub const "))
        .map(|l| l.split(':').next().unwrap().trim())
        .collect();
    assert!(names.len() >= 40, "only {} constants found", names.len());
    let missing: Vec<&&str> = names
        .iter()
        .filter(|n| !rows.iter().any(|r| r.contains(&format!("| `{n}` |"))))
        .collect();
    assert!(
        missing.is_empty(),
        "not in ARCHITECTURE.md's table: {missing:?}"
    );
}
