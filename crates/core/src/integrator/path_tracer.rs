//! The reference path tracer: unidirectional, next-event estimation with
//! multiple importance sampling (power heuristic) against BSDF sampling,
//! Russian roulette. Independent of the photon mapper so it can check it.

use super::direct::{bsdf_hit_weight, sample_light};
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

/// Radiance arriving along `ray`.
pub fn radiance(scene: &Scene, ray: Ray, settings: &PathTracerSettings, rng: &mut Rng) -> Rgb {
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    let mut ray = ray;
    // For MIS of emitters hit by BSDF sampling: the previous vertex.
    let mut prev: Option<(crate::glam::Vec3, f32)> = None;
    // Product of η² crossed, so roulette sees flux-like throughput.
    let mut eta_scale = 1.0f32;
    for bounce in 0..=settings.max_bounces {
        let Some(hit) = scene.intersect(&ray) else {
            break;
        };
        if hit.light.is_some() {
            let le = scene.emitted(&hit, -ray.dir);
            if le.max_element() > 0.0 {
                let w = prev.map_or(1.0, |(p, pdf)| bsdf_hit_weight(scene, p, &hit, 1.0, pdf));
                l += beta * le * w;
            }
        }
        if bounce == settings.max_bounces {
            break;
        }
        let at = ShadedHit::new(scene, hit, -ray.dir);
        if !at.bsdf.is_delta() {
            l += sample_light(scene, &at, beta, 1.0, rng);
        }
        let u_lobe = rng.uniform();
        let u = rng.uniform2();
        let Some(s) = at.bsdf.sample(at.wo_l, u_lobe, u) else {
            break;
        };
        let wi = at.sp.frame.to_world(s.wi);
        // Opaque reflection below the geometric surface would leak light.
        if !at.bsdf.is_transmissive() && wi.dot(at.sp.n_geo) <= 0.0 {
            break;
        }
        beta *= s.weight;
        if s.eta != 1.0 {
            // Radiance is scaled by (η_i/η_t)² crossing an interface.
            beta /= s.eta * s.eta;
            eta_scale *= s.eta * s.eta;
        }
        if !beta.is_finite() {
            super::note_nonfinite();
            break;
        }
        if bounce + 1 >= settings.rr_start {
            let q = (beta * eta_scale).max_element().min(0.95);
            if rng.uniform() >= q {
                break;
            }
            beta /= q;
        }
        prev = (!s.is_delta).then_some((at.hit.p, s.pdf));
        ray = at.spawn(wi);
    }
    if l.is_finite() {
        l
    } else {
        super::note_nonfinite();
        Rgb::ZERO
    }
}
