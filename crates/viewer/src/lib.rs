//! photonmap-viewer: an interactive window on the photon mapper.
//!
//! The UI thread (egui via eframe, drawn with wgpu) only displays and takes
//! input; a named worker thread renders passes and streams them back
//! through a bounded channel (`worker`). Everything that is not drawing is
//! plain data and pure functions, tested without a window: the accumulated
//! films (`accumulation`), views and tone mapping (`view`), the orbit camera
//! (`camera_control`), overlay projection (`overlay`) and the settings with
//! their command line (`settings`).

pub mod accumulation;
pub mod app;
pub mod camera_control;
pub mod overlay;
pub mod settings;
pub mod view;
pub mod worker;

pub use app::{LoadedScene, Startup, ViewerApp};
