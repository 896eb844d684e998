//! The reference path tracer: unidirectional, next-event estimation with
//! multiple importance sampling (power heuristic) against BSDF sampling,
//! Russian roulette. Independent of the photon mapper so it can check it.

use super::direct::{bsdf_hit_weight, environment_radiance, sample_light};
use crate::Rgb;
use crate::geometry::Ray;
use crate::rng::Rng;
use crate::scene::{Scene, ShadedHit};

/// Path-tracer settings. The defaults follow the references (Mitsuba
/// `path`, `max_depth` 64 counting the camera segment).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTracerSettings {
    /// Most scattering events on a path.
    pub max_bounces: u32,
    /// Russian roulette starts at this many scattering events.
    pub rr_start: u32,
    /// Most samples per pixel in one pass of a sample budget (a cancelled
    /// render keeps every finished pass; an interactive view wants 1).
    pub max_spp_per_pass: u32,
}

impl Default for PathTracerSettings {
    fn default() -> Self {
        PathTracerSettings {
            max_bounces: 63,
            rr_start: 16,
            max_spp_per_pass: 64,
        }
    }
}

/// A path's throughput.
pub(super) struct Throughput {
    pub beta: Rgb,
    /// Product of η² crossed, so roulette sees flux-like throughput.
    eta_scale: f32,
}

impl Throughput {
    pub fn new() -> Throughput {
        Throughput {
            beta: Rgb::ONE,
            eta_scale: 1.0,
        }
    }
}

/// Samples the BSDF at `at` (the path's `bounce`-th scattering event) and
/// continues the path with Russian roulette from `settings.rr_start`: the
/// next ray and, for MIS of an emitter it hits, this vertex and the
/// sample's density (`None` after a delta lobe). `None` when the path ends.
pub(super) fn continue_path(
    at: &ShadedHit,
    t: &mut Throughput,
    bounce: u32,
    settings: &PathTracerSettings,
    rng: &mut Rng,
) -> Option<(Ray, Option<(crate::glam::Vec3, f32)>)> {
    let u_lobe = rng.uniform();
    let u = rng.uniform2();
    let s = at.bsdf.sample(at.wo_l, u_lobe, u)?;
    let wi = at.sp.frame.to_world(s.wi);
    // Opaque reflection below the geometric surface would leak light.
    if !at.bsdf.is_transmissive() && wi.dot(at.sp.n_geo) <= 0.0 {
        return None;
    }
    t.beta *= s.weight;
    if s.eta != 1.0 {
        // Radiance is scaled by (η_i/η_t)² crossing an interface.
        t.beta /= s.eta * s.eta;
        t.eta_scale *= s.eta * s.eta;
    }
    if !t.beta.is_finite() {
        super::note_nonfinite();
        return None;
    }
    if bounce + 1 >= settings.rr_start {
        let q = (t.beta * t.eta_scale).max_element().min(0.95);
        if rng.uniform() >= q {
            return None;
        }
        t.beta /= q;
    }
    let ray = if s.is_delta {
        at.spawn_specular(wi)
    } else {
        at.spawn(wi)
    };
    Some((ray, (!s.is_delta).then_some((at.hit.p, s.pdf))))
}

/// Radiance arriving along `ray`.
pub fn radiance(scene: &Scene, ray: Ray, settings: &PathTracerSettings, rng: &mut Rng) -> Rgb {
    let mut l = Rgb::ZERO;
    let mut throughput = Throughput::new();
    let mut ray = ray;
    // For MIS of emitters hit by BSDF sampling: the previous vertex.
    let mut prev: Option<(crate::glam::Vec3, f32)> = None;
    for bounce in 0..=settings.max_bounces {
        let Some(hit) = scene.intersect(&ray) else {
            l += throughput.beta * environment_radiance(scene, ray.dir, prev.map(|(_, pdf)| pdf), 1.0);
            break;
        };
        if let Some(t) = scene.volume_transmittance(&ray, &hit) {
            throughput.beta *= t;
        }
        if hit.light.is_some() {
            let le = scene.emitted(&hit, -ray.dir);
            if le.max_element() > 0.0 {
                let w = prev.map_or(1.0, |(p, pdf)| bsdf_hit_weight(scene, p, &hit, 1.0, pdf));
                l += throughput.beta * le * w;
            }
        }
        if bounce == settings.max_bounces {
            break;
        }
        let at = ShadedHit::new(scene, hit, -ray.dir);
        if !at.bsdf.is_delta() {
            l += sample_light(scene, &at, throughput.beta, 1.0, rng);
        }
        let Some((next, mis)) = continue_path(&at, &mut throughput, bounce, settings, rng) else {
            break;
        };
        prev = mis;
        ray = next;
    }
    if l.is_finite() {
        l
    } else {
        super::note_nonfinite();
        Rgb::ZERO
    }
}
