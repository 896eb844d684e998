//! The default light of a file without lights whose camera is enclosed.
//!
//! Such a file is lit by the uniform white environment
//! (`environment::light_scene`), which cannot enter a sky box or a closed
//! room around the camera: the image would be black. Web viewers show it
//! lit because their image light knows no occlusion (VC of the Khronos
//! samples: a city inside a textured sky box). Here a white point light
//! where the camera's view starts replaces that environment, and a warning
//! says so.

use super::build::add_punctual_lights;
use super::{DEFAULT_ENVIRONMENT, Light, LightSampler, PunctualLight, Scene};
use crate::geometry::Ray;
use glam::Vec3;

/// Directions [`Scene::encloses`] tries (a spherical Fibonacci set).
const ENCLOSURE_PROBES: u32 = 256;

/// The warning of a scene given the headlight.
pub const ENCLOSED_CAMERA: &str = "the camera is enclosed by the scene's geometry (a sky box or a closed room), \
which the default environment cannot enter: a point light where the camera's view starts lights it instead \
(give the file lights of its own, or --env none for none)";

impl Scene {
    /// Gives a scene lit by the default environment alone a headlight
    /// instead when its camera is enclosed: at the start of the camera's view (past the
    /// back faces camera rays do not see, `Scene::camera_hit`), as bright
    /// as the default environment where the camera looks — irradiance π
    /// on a surface facing it there, what a surface open to the uniform
    /// white sky receives.
    pub(super) fn light_an_enclosed_camera(&mut self) {
        if !matches!(self.lights.as_slice(), [Light::Environment]) {
            return;
        }
        let forward = -self.camera.world_from_camera.z_axis;
        let mut view = Ray::new(self.camera.position, forward);
        let first = self.camera_intersect(&mut view);
        if !self.encloses(view.origin) {
            return;
        }
        let d = first.map_or(1.0, |h| h.t * view.dir.length());
        let headlight = PunctualLight::Point {
            position: view.origin,
            intensity: DEFAULT_ENVIRONMENT * std::f32::consts::PI * d * d,
        };
        // It replaces the environment, which lights nothing the camera can
        // see, and whose power would have the light sampler all but never
        // pick the headlight.
        self.lights.clear();
        add_punctual_lights(&mut self.lights, vec![headlight], &mut self.stats);
        self.light_sampler = LightSampler::with_environment(&self.lights, &self.accel, &self.bounds, None);
        self.default_environment = false;
        self.warnings.push(ENCLOSED_CAMERA.to_string());
    }

    /// Whether every one of [`ENCLOSURE_PROBES`] directions from `p` meets
    /// geometry.
    fn encloses(&self, p: Vec3) -> bool {
        let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
        (0..ENCLOSURE_PROBES).all(|i| {
            let z = 1.0 - (2 * i + 1) as f32 / ENCLOSURE_PROBES as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f32;
            self.occluded(p, Vec3::new(r * phi.cos(), r * phi.sin(), z), f32::MAX)
        })
    }
}
