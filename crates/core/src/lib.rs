//! photonmap: a physically based renderer built on photon mapping.
//!
//! The pipeline, and where each step lives:
//! 1. load a glTF scene into plain data — [`scene::load_gltf`] → [`SceneDescription`];
//! 2. build the BVH and light sampler — [`Scene::build`] ([`scene::Accel`] wraps `obvhs`);
//! 3. (photon mapper, coming) trace photons into the global and caustic maps;
//! 4. (coming) build the kd-trees and estimate radiance, final gathering;
//! 5. render passes into a [`Film`] — [`integrator::render`] (the reference
//!    path tracer is [`integrator::path_radiance`]);
//! 6. write EXR/PNG — [`image_io`]; measure error — [`metrics::compare`].

pub mod benchmark;
pub mod color;
pub mod error;
pub mod estimate;
pub mod film;
pub mod geometry;
pub mod image_io;
pub mod integrator;
pub mod material;
pub mod metrics;
pub mod photon;
pub mod rng;
pub mod sampling;
pub mod scene;
pub mod spatial;
pub mod sysinfo;

/// Linear RGB radiometric colour.
pub type Rgb = glam::Vec3;

pub use glam;

pub use color::luminance;
pub use error::{ImageError, LoadError};
pub use film::{Film, Image};
pub use integrator::{Budget, Method, RenderControl, RenderOutput, RenderSettings, render};
pub use scene::{Scene, SceneDescription};

/// Loads a scene file and builds it for rendering.
pub fn load_scene(path: &std::path::Path) -> Result<Scene, LoadError> {
    Ok(Scene::build(scene::load_gltf(path)?))
}
