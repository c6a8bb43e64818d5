//! Reading and writing camera files (TOML, CONVENTIONS.md) at the edge of the program.

use alight_geometry::Camera;
use anyhow::{Context, Result};
use std::path::Path;

/// Reads and validates a camera file; errors name the file.
pub fn read(path: &Path) -> Result<Camera> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read camera file", path.display()))?;
    Camera::from_toml_str(&text).with_context(|| format!("{}", path.display()))
}

/// Reads `--camera` when one is given.
pub fn read_opt(path: &Option<std::path::PathBuf>) -> Result<Option<Camera>> {
    path.as_ref().map(|p| read(p)).transpose()
}

/// Writes a camera file.
pub fn write(camera: &Camera, path: &Path) -> Result<()> {
    std::fs::write(path, camera.to_toml_string())
        .with_context(|| format!("{}: cannot write", path.display()))
}
