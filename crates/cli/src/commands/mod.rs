//! One module per subcommand.

pub mod bench;
pub mod compare;
pub mod convert;
pub mod info;
pub mod merge;
pub mod plot;
pub mod render;

use anyhow::{Context, Result};
use photonmap::Scene;
use std::path::Path;

/// Loads `path`, or the embedded default scene when `None`; prints the
/// loader's warnings to stderr.
pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    let desc = match path {
        Some(p) => photonmap::scene::load_gltf(p).with_context(|| format!("loading scene {}", p.display()))?,
        None => photonmap::scene::default_scene::description(),
    };
    let scene = Scene::build(desc);
    for w in &scene.warnings {
        eprintln!(
            "warning: {}: {w}",
            path.map_or("default scene".into(), |p| p.display().to_string())
        );
    }
    Ok(scene)
}

/// Writes `text` to stdout. A closed pipe (`photonmap info x | head`) is
/// not an error: the reader has what it wanted.
pub fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r.context("writing to stdout"),
    }
}
