//! Scene loading (TOML scene file, OBJ/MTL meshes, the embedded default scene).
//!
//! SKELETON: the signatures the CLI and tests use; the scene-loading work fills them in.

use crate::error::{Error, Result};
use crate::scene::Scene;
use std::path::Path;

/// Loads a TOML scene file (CONVENTIONS.md) and the meshes it names.
pub fn load_scene(path: &Path) -> Result<Scene> {
    Err(Error::input(path, None, "scene loading is not written yet"))
}

/// The embedded default scene (the Cornell box), compiled into the binary.
pub fn default_scene() -> Result<Scene> {
    Err(Error::Scene("the embedded default scene is not written yet".into()))
}
