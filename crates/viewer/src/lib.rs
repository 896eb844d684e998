//! photonmap-viewer: an interactive window on the photon mapper.
//!
//! The UI thread (egui via eframe, drawn with wgpu) only displays and takes
//! input; a named worker thread renders passes with the core's
//! `ProgressiveRender` and streams them back through a bounded channel
//! (`worker`). The app (`app`) keeps its plain state (`state`: the scene,
//! the settings, the render on screen) apart from the panels (`panels`),
//! which draw it and return `command`s that the app applies in one place.
//! Everything that is not drawing is plain data and pure functions, tested
//! without a window: views and tone mapping (`view`, with the display
//! settings of `display`), the orbit camera
//! (`camera_control`), overlay projection (`overlay`), colours (`palette`)
//! and the settings with their command line (`settings`).

pub mod app;
pub mod camera_control;
pub mod command;
pub mod display;
pub mod overlay;
pub mod palette;
pub mod panels;
pub mod settings;
pub mod state;
pub mod view;
pub mod worker;

pub use app::{Startup, ViewerApp};
pub use state::LoadedScene;
