//! The reference path tracer: unidirectional, next-event estimation with
//! multiple importance sampling (power heuristic) against BSDF sampling,
//! Russian roulette. Independent of the photon mapper so it can check it.

use super::direct::{bsdf_hit_weight, environment_radiance, sample_light_against};
use super::image_pass::LANES;
use crate::Rgb;
use crate::geometry::Ray;
use crate::material::{Bsdf, Lambertian, carries_energy};
use crate::rng::Rng;
use crate::scene::{Scene, ShadedHit, SurfaceHit, spawn_origin_in_lanes};
use glam::{Vec2, Vec3};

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
#[derive(Clone, Copy)]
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
    let s = at.sample(u_lobe, u)?;
    let wi = s.wi;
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
    let q = survival(t);
    if !survives(&mut t.beta, q, bounce, settings, rng) {
        return None;
    }
    let ray = if s.is_delta {
        at.spawn_specular(wi)
    } else {
        at.spawn(wi)
    };
    Some((ray, (!s.is_delta).then_some((at.hit.p, s.pdf))))
}

/// Russian roulette's survival probability for throughput `t` (flux-like:
/// the η² crossed put back).
#[inline(always)]
fn survival(t: &Throughput) -> f32 {
    (t.beta * t.eta_scale).max_element().min(0.95)
}

/// Russian roulette from `settings.rr_start`, with survival probability
/// `q`: false when the path ends at its `bounce`-th scattering event; a
/// survivor's `beta` is divided by `q`.
fn survives(beta: &mut Rgb, q: f32, bounce: u32, settings: &PathTracerSettings, rng: &mut Rng) -> bool {
    if bounce + 1 >= settings.rr_start {
        if rng.uniform() >= q {
            return false;
        }
        *beta /= q;
    }
    true
}

/// What a contribution to a camera path's radiance is: the estimators that
/// share [`trace_paths`] sort contributions by it (`ptc`'s components).
#[derive(Clone, Copy, PartialEq, Debug)]
pub(super) enum Contribution {
    /// An emitter (or the environment) the path reached.
    Emission,
    /// A light sample's (next-event estimation's).
    LightSample,
    /// Caustic photons merged at a vertex.
    Caustic,
    /// A connection to a light vertex from a vertex (its light arrives
    /// one bounce later than a light sample's).
    Connection,
}

/// The path tracer's loop, with what an estimator built on it adds: the
/// path tracer only sums what [`trace_paths`] hands it; `ptc`
/// (`hybrid.rs`) also merges caustic photons at vertices and weighs
/// emitters reached through specular chains against them. One loop, so
/// the techniques sample the same paths with the same random numbers (ptc
/// without photons is the path tracer, bit for bit: `tests/hybrid.rs`).
pub(super) trait PathEstimator {
    /// What every lane's estimator shares, handed to [`Self::at_vertex`]
    /// (ptc's search scratch: one per thread, not one per path).
    type Context;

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

    /// The radiance of the environment along `dir`, reached from `prev`
    /// as for [`Self::emitter_weight`], MIS weight included.
    fn environment(&self, scene: &Scene, dir: Vec3, prev: Option<(Vec3, f32)>) -> Rgb {
        environment_radiance(scene, dir, prev.map(|(_, pdf)| pdf), 1.0)
    }

    /// A third technique's density for the light sample `ls` at `at`, in
    /// its measure and relative to the BSDF sample's (0: none; see
    /// `direct::sample_light_against`).
    fn light_sample_competitor(&self, _scene: &Scene, _at: &ShadedHit, _ls: &crate::scene::LightSample) -> f32 {
        0.0
    }

    /// At vertex `bounce`, after its light sample (if any) and before the
    /// path continues from it; `rng` is the path's stream.
    fn at_vertex(&mut self, _bounce: u32, _at: &ShadedHit, _beta: Rgb, _ctx: &mut Self::Context, _rng: &mut Rng) {}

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

/// One lane's camera path between vertices.
#[derive(Clone, Copy)]
struct Lane {
    ray: Ray,
    t: Throughput,
    /// For MIS of emitters hit by BSDF sampling: the previous vertex.
    prev: Option<(Vec3, f32)>,
    alive: bool,
}

/// Follows [`LANES`] camera paths side by side (`None`: an empty lane),
/// each with its own stream `rngs[i]` and estimator `ests[i]`: emitters
/// they reach, a light sample at each non-delta vertex, BSDF sampling with
/// Russian roulette. Each lane runs alone except at one stage: the
/// continuation of every lane at a Lambertian vertex is one loop over the
/// lanes ([`lambertian_steps`]), which the compiler vectorises. Every lane
/// draws the same random numbers in the same order and does the same
/// arithmetic as a path traced alone, so images do not depend on which
/// paths share a call.
pub(super) fn trace_paths<E: PathEstimator>(
    scene: &Scene,
    rays: [Option<Ray>; LANES],
    settings: &PathTracerSettings,
    rngs: &mut [Rng; LANES],
    ests: &mut [E; LANES],
    ctx: &mut E::Context,
) {
    let mut lanes = rays.map(|ray| Lane {
        ray: ray.unwrap_or(Ray::new(Vec3::ZERO, Vec3::Z)),
        t: Throughput::new(),
        prev: None,
        alive: ray.is_some(),
    });
    // A lane's vertex stays here for the vector stage; empty and finished
    // lanes keep an old (or the placeholder) one, computed and ignored
    // (one that ended at `max_bounces` holds its last hit with the
    // previous vertex's shading: finite all the same).
    let mut ats = [ShadedHit::placeholder(); LANES];
    let mut u = [Vec2::ZERO; LANES];
    for bounce in 0..=settings.max_bounces {
        let mut lambertian = [false; LANES];
        for i in 0..LANES {
            if lanes[i].alive {
                let lane = (&mut lanes[i], &mut ats[i], &mut u[i]);
                lambertian[i] = vertex(scene, lane, bounce, settings, &mut rngs[i], &mut ests[i], ctx);
            }
        }
        let waiting = lambertian.iter().filter(|&&l| l).count();
        if waiting > 0 {
            let steps = (waiting >= MIN_LANES).then(|| lambertian_steps(&ats, &lanes, &u));
            for i in (0..LANES).filter(|&i| lambertian[i]) {
                let next = match &steps {
                    Some(steps) => steps.lane(i),
                    None => lambertian_step(&ats[i], &lanes[i], u[i]),
                };
                finish_lambertian(
                    &mut lanes[i],
                    &ats[i],
                    next,
                    bounce,
                    settings,
                    &mut rngs[i],
                    &mut ests[i],
                );
            }
        }
        if !lanes.iter().any(|l| l.alive) {
            break;
        }
    }
}

/// One lane's `bounce`-th vertex: its hit (the environment if none), the
/// emitter there, its light sample, then its continuation — left to the
/// lanes' vector stage when the BSDF is Lambertian (true; its BSDF
/// sample's random numbers drawn into `u`, as [`continue_path`] draws
/// them), otherwise [`continue_path`]'s.
#[inline(always)]
fn vertex<E: PathEstimator>(
    scene: &Scene,
    (lane, at, u): (&mut Lane, &mut ShadedHit, &mut Vec2),
    bounce: u32,
    settings: &PathTracerSettings,
    rng: &mut Rng,
    est: &mut E,
    ctx: &mut E::Context,
) -> bool {
    // The lane's own ray, not a copy: a fresh copy's stores were read
    // back at once by traversal's wider loads, which could not be
    // forwarded from them. The hit is written in place for the same
    // reason (see `Scene::intersect_into`).
    let found = if bounce == 0 {
        scene.camera_hit(&mut lane.ray, &mut at.hit)
    } else {
        scene.intersect_into(&lane.ray, &mut at.hit)
    };
    let ray = &lane.ray;
    if !found {
        let le = est.environment(scene, ray.dir, lane.prev);
        est.add(bounce, Contribution::Emission, lane.t.beta * le);
        lane.alive = false;
        return false;
    }
    let hit = &at.hit;
    if let Some(t) = scene.volume_transmittance(ray, hit) {
        lane.t.beta *= t;
    }
    if let Some(c) = scene.unlit(hit) {
        // Seen by camera paths only: from the camera or after delta lobes.
        if lane.prev.is_none() {
            est.add(bounce, Contribution::Emission, lane.t.beta * c);
        }
        lane.alive = false;
        return false;
    }
    if hit.light.is_some() {
        let le = scene.emitted(hit, -ray.dir);
        if le.max_element() > 0.0 {
            let w = est.emitter_weight(scene, hit, ray.dir, lane.prev);
            est.add(bounce, Contribution::Emission, lane.t.beta * le * w);
        }
    }
    if bounce == settings.max_bounces {
        lane.alive = false;
        return false;
    }
    at.shade_in_place(scene, -ray.dir);
    if !at.bsdf.is_delta() {
        let l = sample_light_against(scene, at, lane.t.beta, 1.0, rng, |ls| {
            est.light_sample_competitor(scene, at, ls)
        });
        est.add(bounce, Contribution::LightSample, l);
    }
    est.at_vertex(bounce, at, lane.t.beta, ctx, rng);
    if matches!(at.bsdf, Bsdf::Lambertian(_)) {
        // The lobe choice a Lambertian does not read, drawn all the same.
        let _u_lobe = rng.uniform();
        *u = rng.uniform2();
        return true;
    }
    match continue_path(at, &mut lane.t, bounce, settings, rng) {
        Some((next, mis)) => {
            est.continued(at, &next, mis);
            lane.prev = mis;
            lane.ray = next;
        }
        None => lane.alive = false,
    }
    false
}

/// The lanes' Lambertian continuations up to Russian roulette, one array
/// per quantity (so that one loop over the lanes vectorises).
#[derive(Default)]
struct LambertianSteps {
    /// A usable sample above the geometric surface.
    ok: [bool; LANES],
    finite: [bool; LANES],
    beta: [Rgb; LANES],
    /// Russian roulette's survival probability.
    q: [f32; LANES],
    origin: [Vec3; LANES],
    dir: [Vec3; LANES],
    pdf: [f32; LANES],
}

/// One lane's entry of [`LambertianSteps`].
struct LambertianStep {
    ok: bool,
    finite: bool,
    beta: Rgb,
    q: f32,
    origin: Vec3,
    dir: Vec3,
    pdf: f32,
}

impl LambertianSteps {
    fn lane(&self, i: usize) -> LambertianStep {
        LambertianStep {
            ok: self.ok[i],
            finite: self.finite[i],
            beta: self.beta[i],
            q: self.q[i],
            origin: self.origin[i],
            dir: self.dir[i],
            pdf: self.pdf[i],
        }
    }
}

/// [`continue_path`] at a Lambertian vertex, for every lane at once, up
/// to Russian roulette: the BSDF sample and its checks, the throughput,
/// the survival probability and the next ray. Compiled with AVX2 where the
/// processor has it (eight lanes per instruction), else with SSE.
fn lambertian_steps(at: &[ShadedHit; LANES], lanes: &[Lane; LANES], u: &[Vec2; LANES]) -> LambertianSteps {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked above).
        #[allow(unsafe_code)]
        return unsafe { lambertian_steps_avx2(at, lanes, u) };
    }
    lambertian_steps_in(at, lanes, u)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn lambertian_steps_avx2(at: &[ShadedHit; LANES], lanes: &[Lane; LANES], u: &[Vec2; LANES]) -> LambertianSteps {
    lambertian_steps_in(at, lanes, u)
}

/// The loop itself: branch-free, so that it vectorises; each lane's
/// operations are [`continue_path`]'s for a Lambertian BSDF, in its order
/// (a test holds them equal bit for bit).
#[inline(always)]
fn lambertian_steps_in(at: &[ShadedHit; LANES], lanes: &[Lane; LANES], u: &[Vec2; LANES]) -> LambertianSteps {
    let mut out = LambertianSteps::default();
    for i in 0..LANES {
        let s = lambertian_step(&at[i], &lanes[i], u[i]);
        out.ok[i] = s.ok;
        out.finite[i] = s.finite;
        out.beta[i] = s.beta;
        out.q[i] = s.q;
        out.origin[i] = s.origin;
        out.dir[i] = s.dir;
        out.pdf[i] = s.pdf;
    }
    out
}

/// One lane's Lambertian continuation up to Russian roulette: the body of
/// the lanes' vector loop, and what a lane runs alone when too few lanes
/// are at Lambertian vertices for the loop to pay ([`MIN_LANES`]).
#[inline(always)]
fn lambertian_step(a: &ShadedHit, lane: &Lane, u: Vec2) -> LambertianStep {
    let albedo = match a.bsdf {
        Bsdf::Lambertian(l) => l.albedo,
        _ => Rgb::ZERO,
    };
    let (s, sampled) = Lambertian { albedo }.sample_lane(a.wo_l, u);
    let wi = a.sp.frame.to_world(s.wi);
    let t = Throughput {
        beta: lane.t.beta * s.weight * a.sp.bump.factor(wi),
        ..lane.t
    };
    LambertianStep {
        // Opaque reflection below the geometric surface would leak light.
        ok: sampled & carries_energy(&s) & (wi.dot(a.sp.n_geo) > 0.0),
        finite: t.beta.is_finite(),
        beta: t.beta,
        q: survival(&t),
        origin: spawn_origin_in_lanes(a.hit.p, a.sp.n_geo, wi, a.hit.offset_scale),
        dir: wi,
        pdf: s.pdf,
    }
}

/// The fewest lanes at Lambertian vertices for which the vector loop
/// runs: it costs as much for one lane as for eight, and on
/// cornell-diffuse, whose paths are short, a batch averaged 3.2 live lanes
/// (pt there: 577.1 M instructions with the loop always, 564.2 M with
/// this threshold; sds unchanged; 2 instead of 4 was no faster on sds in
/// the PGO build).
const MIN_LANES: usize = 4;

/// The rest of a Lambertian lane's continuation (as [`continue_path`]
/// ends): the checks, Russian roulette, the next ray.
fn finish_lambertian<E: PathEstimator>(
    lane: &mut Lane,
    at: &ShadedHit,
    step: LambertianStep,
    bounce: u32,
    settings: &PathTracerSettings,
    rng: &mut Rng,
    est: &mut E,
) {
    lane.alive = false;
    if !step.ok {
        return;
    }
    if !step.finite {
        super::note_nonfinite();
        return;
    }
    let mut beta = step.beta;
    if !survives(&mut beta, step.q, bounce, settings, rng) {
        return;
    }
    let next = Ray::new(step.origin, step.dir);
    let mis = Some((at.hit.p, step.pdf));
    est.continued(at, &next, mis);
    *lane = Lane {
        ray: next,
        t: Throughput { beta, ..lane.t },
        prev: mis,
        alive: true,
    };
}

/// The path tracer's estimator: the sum of everything.
#[derive(Clone, Copy)]
struct RadianceSum(Rgb);

impl PathEstimator for RadianceSum {
    type Context = ();

    #[inline]
    fn add(&mut self, _bounce: u32, _kind: Contribution, l: Rgb) {
        self.0 += l;
    }
}

/// Radiance arriving along each lane's ray (zero for an empty lane).
pub(super) fn radiance_lanes(
    scene: &Scene,
    rays: [Option<Ray>; LANES],
    settings: &PathTracerSettings,
    rngs: &mut [Rng; LANES],
) -> [Rgb; LANES] {
    let mut sums = [RadianceSum(Rgb::ZERO); LANES];
    trace_paths(scene, rays, settings, rngs, &mut sums, &mut ());
    sums.map(|RadianceSum(l)| {
        if l.is_finite() {
            l
        } else {
            super::note_nonfinite();
            Rgb::ZERO
        }
    })
}

/// Radiance arriving along `ray` (one path; a render pass traces eight
/// side by side).
pub fn radiance(scene: &Scene, ray: Ray, settings: &PathTracerSettings, rng: &mut Rng) -> Rgb {
    let mut rngs: [Rng; LANES] = std::array::from_fn(|_| rng.clone());
    let mut rays = [None; LANES];
    rays[0] = Some(ray);
    let [l, ..] = radiance_lanes(scene, rays, settings, &mut rngs);
    *rng = rngs[0].clone();
    l
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lanes' vector stage continues a Lambertian vertex exactly as
    /// [`continue_path`] does: the same next ray, throughput and MIS
    /// density, bit for bit, and the same verdict — over random frames,
    /// incident directions on both sides, throughputs, and each lane's own
    /// stream drawn as `continue_path` draws it (roulette from the first
    /// bounce, so it decides too).
    #[test]
    fn lambertian_steps_are_continue_path_bit_for_bit() {
        let settings = PathTracerSettings {
            rr_start: 0,
            ..PathTracerSettings::default()
        };
        let mut data = Rng::for_key(17, 0, 0);
        let unit = |rng: &mut Rng| crate::sampling::uniform_sphere(rng.uniform2());
        let (mut compared, mut continued) = (0, 0);
        for round in 0..2000u64 {
            let mut ats = [ShadedHit::placeholder(); LANES];
            let mut lanes = [Lane {
                ray: Ray::new(Vec3::ZERO, Vec3::Z),
                t: Throughput::new(),
                prev: None,
                alive: true,
            }; LANES];
            let mut u = [Vec2::ZERO; LANES];
            let mut streams: [Rng; LANES] = std::array::from_fn(|i| Rng::for_key(round, i as u64, 1));
            let scalar_streams = streams.clone();
            for i in 0..LANES {
                let n = unit(&mut data);
                let at = &mut ats[i];
                at.hit.p = unit(&mut data) * (1.0 + 100.0 * data.uniform());
                at.hit.offset_scale = 1.0;
                at.bsdf = Bsdf::Lambertian(Lambertian {
                    albedo: Rgb::new(data.uniform(), data.uniform(), data.uniform()),
                });
                at.sp.frame = crate::geometry::Frame::from_normal(n);
                at.sp.n_geo = (n + 0.2 * unit(&mut data)).normalize();
                at.wo = unit(&mut data);
                at.wo_l = at.sp.frame.to_local(at.wo);
                lanes[i].t.beta = Rgb::new(data.uniform(), data.uniform(), 2.0 * data.uniform());
                lanes[i].t.eta_scale = 0.5 + data.uniform();
                let _u_lobe = streams[i].uniform();
                u[i] = streams[i].uniform2();
            }
            let steps = lambertian_steps(&ats, &lanes, &u);
            for (i, mut scalar_rng) in scalar_streams.into_iter().enumerate() {
                let mut t = lanes[i].t;
                let expected = continue_path(&ats[i], &mut t, 3, &settings, &mut scalar_rng);
                let mut lane = lanes[i];
                let mut sum = RadianceSum(Rgb::ZERO);
                finish_lambertian(
                    &mut lane,
                    &ats[i],
                    steps.lane(i),
                    3,
                    &settings,
                    &mut streams[i],
                    &mut sum,
                );
                let bits = |v: Vec3| v.to_array().map(f32::to_bits);
                match expected {
                    Some((ray, mis)) => {
                        assert!(lane.alive, "lane {i} of round {round} ended");
                        assert_eq!(bits(lane.ray.origin), bits(ray.origin));
                        assert_eq!(bits(lane.ray.dir), bits(ray.dir));
                        assert_eq!(bits(lane.t.beta), bits(t.beta));
                        let key = |m: Option<(Vec3, f32)>| m.map(|(p, pdf)| (bits(p), pdf.to_bits()));
                        assert_eq!(key(lane.prev), key(mis));
                        continued += 1;
                    }
                    None => assert!(!lane.alive, "lane {i} of round {round} continued"),
                }
                compared += 1;
            }
        }
        // Both verdicts occur (wo below the surface half the time, roulette).
        assert!(
            continued > compared / 5 && continued < compared * 4 / 5,
            "{continued} of {compared}"
        );
    }
}
