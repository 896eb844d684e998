//! The reference path tracer: unidirectional, next-event estimation with
//! multiple importance sampling (power heuristic) against BSDF sampling,
//! Russian roulette. Independent of the photon mapper so it can check it.

use crate::Rgb;
use crate::geometry::{Frame, Ray, offset_ray_origin};
use crate::rng::Rng;
use crate::sampling::power_heuristic;
use crate::scene::{Light, Scene, SurfaceHit};
use glam::Vec3;

/// Path-tracer settings. The defaults follow the references (Mitsuba
/// `path`, `max_depth` 64 counting the camera segment).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTracerSettings {
    /// Most scattering events on a path.
    pub max_bounces: u32,
    /// Russian roulette starts at this many scattering events.
    pub rr_start: u32,
}

impl Default for PathTracerSettings {
    fn default() -> Self {
        PathTracerSettings {
            max_bounces: 63,
            rr_start: 16,
        }
    }
}

/// Shading frame at a hit, with the geometric normal for ray offsets.
pub(crate) struct ShadingPoint {
    pub frame: Frame,
    /// Geometric normal on the side of `frame.n`.
    pub n_geo: Vec3,
}

/// Builds the frame: opaque BSDFs see the shading normal flipped to the
/// side of `wo` (two-sided); transmissive ones keep the surface's own side
/// so `wo.z < 0` means "inside".
pub(crate) fn shading_point(hit: &SurfaceHit, wo: Vec3, transmissive: bool) -> ShadingPoint {
    let (mut ns, mut ng) = (hit.n_shading, hit.n_geo);
    if !transmissive && wo.dot(ns) < 0.0 {
        ns = -ns;
        ng = -ng;
    }
    ShadingPoint {
        frame: Frame::from_normal(ns),
        n_geo: ng,
    }
}

/// Offsets `p` to the side of the geometric normal that `dir` leaves on.
#[inline]
/// `scale`: see [`offset_ray_origin`].
pub(crate) fn spawn_origin(p: Vec3, n_geo: Vec3, dir: Vec3, scale: f32) -> Vec3 {
    offset_ray_origin(p, if dir.dot(n_geo) >= 0.0 { n_geo } else { -n_geo }, scale)
}

/// Unoccluded test between a surface point and a light sample point.
/// `scale` is the surface hit's [`crate::scene::SurfaceHit::offset_scale`].
pub(crate) fn visible(scene: &Scene, p: Vec3, n_geo: Vec3, scale: f32, q: Vec3, n_light: Vec3) -> bool {
    let d = q - p;
    let origin = spawn_origin(p, n_geo, d, scale);
    let target = if n_light == Vec3::ZERO {
        q
    } else {
        spawn_origin(q, n_light, -d, scale)
    };
    !scene.occluded(origin, target - origin, 1.0)
}

/// Radiance arriving along `ray`.
pub fn radiance(scene: &Scene, ray: Ray, settings: &PathTracerSettings, rng: &mut Rng) -> Rgb {
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    let mut ray = ray;
    // For MIS of emitters hit by BSDF sampling.
    let mut prev_delta = true;
    let mut prev_pdf = 0.0f32;
    let mut prev_p = ray.origin;
    // Product of η² crossed, so roulette sees flux-like throughput.
    let mut eta_scale = 1.0f32;
    for bounce in 0..=settings.max_bounces {
        let Some(hit) = scene.intersect(&ray) else {
            break;
        };
        let wo = -ray.dir;
        if let Some(light) = hit.light {
            let le = scene.emitted(&hit, wo);
            if le.max_element() > 0.0 {
                let w = if prev_delta {
                    1.0
                } else {
                    let area = match scene.lights[light as usize] {
                        Light::Triangle { area, .. } => area,
                        _ => 0.0,
                    };
                    let light_pdf = scene
                        .light_sampler
                        .pdf_triangle(light as usize, area, prev_p, hit.p, hit.n_geo);
                    power_heuristic(prev_pdf, light_pdf)
                };
                l += beta * le * w;
            }
        }
        if bounce == settings.max_bounces {
            break;
        }
        let bsdf = scene.bsdf(&hit);
        let sp = shading_point(&hit, wo, bsdf.is_transmissive());
        let wo_l = sp.frame.to_local(wo);

        if !bsdf.is_delta() {
            let u_light = rng.uniform();
            let u = rng.uniform2();
            if let Some(ls) = scene
                .light_sampler
                .sample_li(&scene.lights, &scene.accel, hit.p, u_light, u)
            {
                let wi_l = sp.frame.to_local(ls.wi);
                // Reflection only: light must arrive on wo's geometric side.
                let same_side = ls.wi.dot(sp.n_geo) > 0.0;
                let f = bsdf.eval(wo_l, wi_l);
                if same_side
                    && f.max_element() > 0.0
                    && visible(scene, hit.p, sp.n_geo, hit.offset_scale, ls.p_light, ls.n_light)
                {
                    let w = if ls.is_delta {
                        1.0
                    } else {
                        power_heuristic(ls.pdf, bsdf.pdf(wo_l, wi_l))
                    };
                    l += beta * f * wi_l.z.abs() * ls.li * (w / ls.pdf);
                }
            }
        }

        let u_lobe = rng.uniform();
        let u = rng.uniform2();
        let Some(s) = bsdf.sample(wo_l, u_lobe, u) else {
            break;
        };
        let wi = sp.frame.to_world(s.wi);
        // Opaque reflection below the geometric surface would leak light.
        if !bsdf.is_transmissive() && wi.dot(sp.n_geo) <= 0.0 {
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
        prev_delta = s.is_delta;
        prev_pdf = s.pdf;
        prev_p = hit.p;
        ray = Ray::new(spawn_origin(hit.p, sp.n_geo, wi, hit.offset_scale), wi);
    }
    if l.is_finite() {
        l
    } else {
        super::note_nonfinite();
        Rgb::ZERO
    }
}
