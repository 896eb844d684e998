//! What a panel asks for. Panels read the state and return commands; the
//! app applies them in one place (`ViewerApp::apply`), so every change of
//! scene, settings, camera or view goes through the same code.

use crate::camera_control::OrbitCamera;
use crate::display::DisplayConfig;
use crate::settings::RenderConfig;
use crate::view::View;
use photonmap::glam::Vec2;
use photonmap::scene::EnvironmentChoice;
use std::path::PathBuf;

/// Panels return these instead of changing the state; one left unapplied
/// is a lost user action, hence `must_use`.
#[must_use = "a command does nothing until the app applies it"]
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Load a scene file in the background (the current one stays until it has).
    OpenScene(PathBuf),
    OpenDefaultScene,
    /// Light the scene with this environment (the scene is loaded again).
    SetEnvironment(EnvironmentChoice),
    /// Load a reference image: the render switches to its size and the
    /// scene camera, and relMSE is plotted against time.
    LoadReference(PathBuf),
    SaveImage(PathBuf),
    CopyCommandLine,
    Quit,
    SetPaused(bool),
    SetView(View),
    /// New render settings (applied only when valid; otherwise the error is shown).
    SetConfig(Box<RenderConfig>),
    /// The scene's default render settings.
    ResetConfig,
    SetDisplay(DisplayConfig),
    SetCamera(OrbitCamera),
    /// Probe the render pixel at this film position.
    Probe(Vec2),
    DismissError,
}

impl Command {
    /// Lights the scene by the environment map at `path`, at its own
    /// radiance, unturned.
    pub fn environment_map(path: PathBuf) -> Command {
        Command::SetEnvironment(EnvironmentChoice::Map {
            path,
            strength: 1.0,
            rotation_deg: 0.0,
        })
    }
}
