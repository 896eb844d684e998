//! photonmap: a physically based renderer built on photon mapping.
//!
//! The pipeline, and where each step lives:
//! 1. load a glTF scene into plain data — [`scene::load_gltf`] → [`SceneDescription`];
//! 2. build the BVH and light sampler — [`Scene::build`] ([`accel::Accel`]: obvhs builds, our 8-wide BVH traverses);
//! 3. resolve the settings — [`RenderSettings::resolve`]: a preset, the front end's
//!    [`integrator::Overrides`] (CLI flags, viewer controls), validated once;
//! 4. render passes — [`integrator::ProgressiveRender`], the one render loop:
//!    per pass, for the photon mapper, trace the global and caustic photons
//!    ([`photon::trace_photons`]) into [`photon::PhotonMap`]s (kd-tree
//!    [`spatial::BucketKdTree`]), with radii from pass 0's photons shrinking
//!    by [`integrator::radius2_scale`]; then per pixel sample follow the
//!    camera path through mirrors and glass and add direct light, the
//!    caustic estimate ([`estimate::fixed_radius_estimate`]) and final
//!    gathering; the reference path tracer is [`integrator::path_radiance`];
//! 5. add the passes up — [`integrator::Accumulation`] (beauty and the
//!    [`integrator::Component`]s that sum to it) into [`Film`]s;
//! 6. write EXR/PNG — [`image_io`]; measure error — [`metrics::compare`];
//!    error against time — [`benchmark::timed_run`].

pub mod accel;
pub mod benchmark;
pub mod codec;
pub mod color;
pub mod estimate;
pub mod film;
pub mod geometry;
pub mod image_io;
pub mod integrator;
pub mod material;
pub mod metrics;
pub mod photon;
pub mod progress;
pub mod rng;
pub mod sampling;
pub mod scene;
pub mod spatial;
pub mod sysinfo;

/// Linear RGB radiometric colour.
pub type Rgb = glam::Vec3;

pub use glam;

pub use color::luminance;
pub use film::{Film, Image};
pub use image_io::ImageError;
pub use integrator::{Budget, Method, RenderControl, RenderOutput, RenderSettings, SettingsError, render};
pub use scene::LoadError;
pub use scene::{Scene, SceneDescription};

/// Loads a scene file and builds it for rendering; a file without lights
/// is lit by the white default environment ([`scene::light_scene`]).
pub fn load_scene(path: &std::path::Path) -> Result<Scene, LoadError> {
    load_scene_lit(path, &scene::EnvironmentChoice::Automatic)
}

/// [`load_scene`] with the environment `choice` (`--env`).
pub fn load_scene_lit(path: &std::path::Path, choice: &scene::EnvironmentChoice) -> Result<Scene, LoadError> {
    load_scene_reporting(path, choice, &progress::LoadProgress::new())
}

/// [`load_scene_lit`], reporting to `progress` as it goes (a viewer's
/// progress bar).
pub fn load_scene_reporting(
    path: &std::path::Path,
    choice: &scene::EnvironmentChoice,
    progress: &progress::LoadProgress,
) -> Result<Scene, LoadError> {
    let mut desc = scene::load_gltf_with_progress(path, progress)?;
    scene::light_scene(&mut desc, choice)?;
    Ok(Scene::build_reporting(desc, progress))
}
