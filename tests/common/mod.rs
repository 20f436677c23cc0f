//! Helpers shared by integration tests (`mod common;`).

use std::path::{Path, PathBuf};
use svazek::scene::Scene;

/// Every scene file in `scenes/` (sorted by name, at least the eight documented ones),
/// loaded and resized to `side` x `side`, with its file name.
pub fn shipped_scenes(side: u32) -> Vec<(String, Scene)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    assert!(paths.len() >= 8, "only {} scenes", paths.len());
    paths
        .into_iter()
        .map(|p| {
            let mut s = svazek::load::load_scene(&p).unwrap();
            s.width = side;
            s.height = side;
            (p.file_name().unwrap().to_string_lossy().into_owned(), s)
        })
        .collect()
}
