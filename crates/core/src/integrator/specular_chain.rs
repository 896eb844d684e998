//! Following a ray through mirrors and glass (and glossy lobes smoother
//! than the threshold) to the first surface that photon mapping treats as
//! diffuse. Camera paths, gather rays, the automatic radii and the probe
//! all walk chains this one way (Fresnel-sampled, radiance scaled by 1/η²
//! across interfaces).

use crate::Rgb;
use crate::geometry::Ray;
use crate::rng::Rng;
use crate::scene::{Scene, ShadedHit};
use glam::Vec3;

/// How far chains go and what counts as specular.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ChainLimits {
    /// Most specular bounces.
    pub max_depth: u32,
    /// Glossy lobes with roughness below this are followed.
    pub glossy_threshold: f32,
    /// The chain starts at the camera: its first hit is a camera ray's,
    /// past the back faces camera rays do not see (`Scene::camera_hit`).
    pub from_camera: bool,
}

/// The first non-specular hit of a chain.
pub(crate) struct ChainEnd {
    pub at: ShadedHit,
    /// Throughput of the specular bounces before it.
    pub beta: Rgb,
    /// Specular bounces before it (0: seen directly).
    pub depth: u32,
}

/// Follows `ray` to its first non-specular hit; `on_hit(hit, beta, depth)`
/// sees every hit on the way, the last one included (the camera uses it
/// to add emission). `None` when the ray escapes, a sample fails or the
/// chain is longer than `limits.max_depth`.
pub(crate) fn follow(
    scene: &Scene,
    ray: Ray,
    rng: &mut Rng,
    limits: ChainLimits,
    on_hit: impl FnMut(&ShadedHit, Rgb, u32),
) -> Option<ChainEnd> {
    follow_to_sky(scene, ray, rng, limits, on_hit, |_, _, _| {})
}

/// [`follow`], and `on_escape(dir, beta, depth)` when the ray leaves the
/// scene along `dir` after `depth` specular bounces (the environment).
pub(crate) fn follow_to_sky(
    scene: &Scene,
    mut ray: Ray,
    rng: &mut Rng,
    limits: ChainLimits,
    mut on_hit: impl FnMut(&ShadedHit, Rgb, u32),
    mut on_escape: impl FnMut(Vec3, Rgb, u32),
) -> Option<ChainEnd> {
    let mut beta = Rgb::ONE;
    for depth in 0..=limits.max_depth {
        let found = if depth == 0 && limits.from_camera {
            scene.camera_intersect(&mut ray)
        } else {
            scene.intersect(&ray)
        };
        let Some(hit) = found else {
            on_escape(ray.dir, beta, depth);
            return None;
        };
        if let Some(t) = scene.volume_transmittance(&ray, &hit) {
            beta *= t;
        }
        let at = ShadedHit::new(scene, hit, -ray.dir);
        on_hit(&at, beta, depth);
        if !at.bsdf.is_specular_for(limits.glossy_threshold) {
            return Some(ChainEnd { at, beta, depth });
        }
        let s = at.sample(rng.uniform(), rng.uniform2())?;
        let wi = s.wi;
        beta *= s.weight / (s.eta * s.eta);
        ray = if s.is_delta {
            at.spawn_specular(wi)
        } else {
            at.spawn(wi)
        };
    }
    None
}
