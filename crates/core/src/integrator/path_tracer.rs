//! The reference path tracer: unidirectional, next-event estimation with
//! multiple importance sampling (power heuristic) against BSDF sampling,
//! Russian roulette. Independent of the photon mapper so it can check it.

use super::direct::{bsdf_hit_weight, environment_radiance, sample_light};
use crate::Rgb;
use crate::geometry::Ray;
use crate::rng::Rng;
use crate::scene::{Scene, ShadedHit, SurfaceHit};
use glam::Vec3;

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
) -> Option<(Ray, Option<(Vec3, f32)>)> {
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

/// What a contribution to a camera path's radiance is: the estimators that
/// share [`trace_path`] sort contributions by it (`ptc`'s components).
#[derive(Clone, Copy, PartialEq, Debug)]
pub(super) enum Contribution {
    /// An emitter (or the environment) the path reached.
    Emission,
    /// A light sample's (next-event estimation's).
    LightSample,
    /// Caustic photons merged at a vertex.
    Caustic,
}

/// The path tracer's loop, with what an estimator built on it adds: the
/// path tracer only sums what [`trace_path`] hands it; `ptc`
/// (`hybrid.rs`) also merges caustic photons at vertices and weighs
/// emitters reached through specular chains against them. One loop, so
/// the techniques sample the same paths with the same random numbers (ptc
/// without photons is the path tracer, bit for bit: `tests/hybrid.rs`).
pub(super) trait PathEstimator {
    /// `l` (throughput included) reaches the camera from the path's vertex
    /// `bounce` (0: the camera ray's hit; an emission at `bounce` was
    /// reached from vertex `bounce − 1`).
    fn add(&mut self, bounce: u32, kind: Contribution, l: Rgb);

    /// The MIS weight of the emitter at `hit`, reached along `dir` by a
    /// BSDF sample from `prev` (its point and density; `None` after a
    /// delta lobe or from the camera).
    fn emitter_weight(&self, scene: &Scene, hit: &SurfaceHit, _dir: Vec3, prev: Option<(Vec3, f32)>) -> f32 {
        light_sampling_weight(scene, hit, prev)
    }

    /// At vertex `bounce`, after its light sample (if any) and before the
    /// path continues from it.
    fn at_vertex(&mut self, _bounce: u32, _at: &ShadedHit, _beta: Rgb) {}

    /// The path continued from `at` along `next`, with the sample's MIS
    /// data as [`continue_path`] returned it.
    fn continued(&mut self, _at: &ShadedHit, _next: &Ray, _mis: Option<(Vec3, f32)>) {}
}

/// The path tracer's MIS weight of the emitter at `hit` reached by a BSDF
/// sample from `prev` (point and density), against one light sample; 1
/// after a delta lobe or from the camera (`None`).
pub(super) fn light_sampling_weight(scene: &Scene, hit: &SurfaceHit, prev: Option<(Vec3, f32)>) -> f32 {
    prev.map_or(1.0, |(p, pdf)| bsdf_hit_weight(scene, p, hit, 1.0, pdf))
}

/// Follows the camera path from `ray`: emitters it reaches, a light
/// sample at each non-delta vertex, BSDF sampling with Russian roulette;
/// every contribution goes to `est`.
pub(super) fn trace_path<E: PathEstimator>(
    scene: &Scene,
    ray: Ray,
    settings: &PathTracerSettings,
    rng: &mut Rng,
    est: &mut E,
) {
    let mut throughput = Throughput::new();
    let mut ray = ray;
    // For MIS of emitters hit by BSDF sampling: the previous vertex.
    let mut prev: Option<(Vec3, f32)> = None;
    for bounce in 0..=settings.max_bounces {
        let Some(hit) = scene.intersect(&ray) else {
            let le = environment_radiance(scene, ray.dir, prev.map(|(_, pdf)| pdf), 1.0);
            est.add(bounce, Contribution::Emission, throughput.beta * le);
            break;
        };
        if let Some(t) = scene.volume_transmittance(&ray, &hit) {
            throughput.beta *= t;
        }
        if hit.light.is_some() {
            let le = scene.emitted(&hit, -ray.dir);
            if le.max_element() > 0.0 {
                let w = est.emitter_weight(scene, &hit, ray.dir, prev);
                est.add(bounce, Contribution::Emission, throughput.beta * le * w);
            }
        }
        if bounce == settings.max_bounces {
            break;
        }
        let at = ShadedHit::new(scene, hit, -ray.dir);
        if !at.bsdf.is_delta() {
            let l = sample_light(scene, &at, throughput.beta, 1.0, rng);
            est.add(bounce, Contribution::LightSample, l);
        }
        est.at_vertex(bounce, &at, throughput.beta);
        let Some((next, mis)) = continue_path(&at, &mut throughput, bounce, settings, rng) else {
            break;
        };
        est.continued(&at, &next, mis);
        prev = mis;
        ray = next;
    }
}

/// The path tracer's estimator: the sum of everything.
struct RadianceSum(Rgb);

impl PathEstimator for RadianceSum {
    #[inline]
    fn add(&mut self, _bounce: u32, _kind: Contribution, l: Rgb) {
        self.0 += l;
    }
}

/// Radiance arriving along `ray`.
pub fn radiance(scene: &Scene, ray: Ray, settings: &PathTracerSettings, rng: &mut Rng) -> Rgb {
    let mut sum = RadianceSum(Rgb::ZERO);
    trace_path(scene, ray, settings, rng, &mut sum);
    if sum.0.is_finite() {
        sum.0
    } else {
        super::note_nonfinite();
        Rgb::ZERO
    }
}
