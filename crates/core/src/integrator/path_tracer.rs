//! The reference path tracer: unidirectional, next-event estimation with
//! multiple importance sampling (power heuristic) against BSDF sampling,
//! Russian roulette. Independent of the photon mapper so it can check it.

use super::direct::{bsdf_hit_weight, environment_radiance, sample_light_at};
use super::image_pass::LANES;
use crate::Rgb;
use crate::geometry::Ray;
use crate::material::{Bsdf, Lambertian, carries_energy};
use crate::rng::Rng;
use crate::sampling::{power_heuristic, uniform_triangle};
use crate::scene::{Light, Scene, ShadedHit, SurfaceHit, Triangle, spawn_origin};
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

    /// At vertex `bounce`, after its light sample (if any) and before the
    /// path continues from it.
    fn at_vertex(&mut self, _bounce: u32, _at: &ShadedHit, _beta: Rgb, _ctx: &mut Self::Context) {}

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
/// Russian roulette. Each lane runs alone except at two stages, each one
/// loop over the lanes that the compiler vectorises: the light samples of
/// triangle lights at Lambertian vertices ([`light_steps`]), and the
/// continuations from Lambertian vertices ([`lambertian_steps`]). Every
/// lane draws the same random numbers in the same order and does the same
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
    // A lane's vertex stays here for the vector stages; empty and finished
    // lanes keep an old (or the placeholder) one, computed and ignored.
    let mut ats = [ShadedHit::placeholder(); LANES];
    let mut u = [Vec2::ZERO; LANES];
    for bounce in 0..=settings.max_bounces {
        let mut plans = [LightPlan::Ended; LANES];
        for i in 0..LANES {
            if !lanes[i].alive {
                continue;
            }
            plans[i] = arrive(
                scene,
                (&mut lanes[i], &mut ats[i]),
                bounce,
                settings,
                &mut rngs[i],
                &mut ests[i],
            );
        }
        let shadows = plans
            .iter()
            .any(|p| matches!(p, LightPlan::Together(_)))
            .then(|| light_steps(scene, &ats, &lanes, &plans));
        let mut lambertian = [false; LANES];
        for i in 0..LANES {
            let shadow = shadows.as_ref().map(|s| s.lane(i));
            let lane = (&mut lanes[i], &ats[i], &mut u[i]);
            lambertian[i] = leave(
                scene,
                lane,
                plans[i],
                shadow,
                bounce,
                settings,
                &mut rngs[i],
                &mut ests[i],
                ctx,
            );
        }
        if lambertian.contains(&true) {
            let steps = lambertian_steps(&ats, &lanes, &u);
            for i in (0..LANES).filter(|&i| lambertian[i]) {
                let next = steps.lane(i);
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

/// How a lane's vertex takes its light sample.
#[derive(Clone, Copy)]
enum LightPlan {
    /// The path ended at this vertex, or before it: nothing to do.
    Ended,
    /// A delta vertex: no light sample.
    None,
    /// [`sample_light_at`] with these numbers, on its own.
    Alone(f32, Vec2),
    /// A triangle light without a texture at a Lambertian vertex: the
    /// lanes' light stage.
    Together(TriangleSample),
}

/// A light sample's choice of an untextured triangle light, and the
/// numbers for its point.
#[derive(Clone, Copy, Default)]
struct TriangleSample {
    light: usize,
    pmf: f32,
    le: Rgb,
    area: f32,
    u: Vec2,
}

/// One lane's `bounce`-th vertex up to its light sample: its hit (the
/// environment if none), the emitter there, the shading point in `at`,
/// and the light sample's random numbers with how it will be taken.
#[inline(always)]
fn arrive<E: PathEstimator>(
    scene: &Scene,
    (lane, at): (&mut Lane, &mut ShadedHit),
    bounce: u32,
    settings: &PathTracerSettings,
    rng: &mut Rng,
    est: &mut E,
) -> LightPlan {
    let ray = lane.ray;
    let Some(hit) = scene.intersect(&ray) else {
        let le = environment_radiance(scene, ray.dir, lane.prev.map(|(_, pdf)| pdf), 1.0);
        est.add(bounce, Contribution::Emission, lane.t.beta * le);
        lane.alive = false;
        return LightPlan::Ended;
    };
    if let Some(t) = scene.volume_transmittance(&ray, &hit) {
        lane.t.beta *= t;
    }
    if hit.light.is_some() {
        let le = scene.emitted(&hit, -ray.dir);
        if le.max_element() > 0.0 {
            let w = est.emitter_weight(scene, &hit, ray.dir, lane.prev);
            est.add(bounce, Contribution::Emission, lane.t.beta * le * w);
        }
    }
    if bounce == settings.max_bounces {
        lane.alive = false;
        return LightPlan::Ended;
    }
    *at = ShadedHit::new(scene, hit, -ray.dir);
    if at.bsdf.is_delta() {
        return LightPlan::None;
    }
    // `sample_light`'s draws.
    let u_light = rng.uniform();
    let u = rng.uniform2();
    let Bsdf::Lambertian(_) = at.bsdf else {
        return LightPlan::Alone(u_light, u);
    };
    match scene.light_sampler.choose(u_light) {
        Some((light, pmf, _)) => match scene.lights[light] {
            Light::Triangle {
                le,
                area,
                textured: false,
                ..
            } => LightPlan::Together(TriangleSample {
                light,
                pmf,
                le,
                area,
                u,
            }),
            _ => LightPlan::Alone(u_light, u),
        },
        None => LightPlan::Alone(u_light, u),
    }
}

/// The rest of one lane's vertex: its light sample's contribution (the
/// shadow ray of a light stage's sample, `shadow`), the estimator's
/// vertex event, then its continuation — left to the lanes' vector stage
/// when the BSDF is Lambertian (true; its BSDF sample's random numbers
/// drawn into `u`, as [`continue_path`] draws them), otherwise
/// [`continue_path`]'s.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn leave<E: PathEstimator>(
    scene: &Scene,
    (lane, at, u): (&mut Lane, &ShadedHit, &mut Vec2),
    plan: LightPlan,
    shadow: Option<LightStep>,
    bounce: u32,
    settings: &PathTracerSettings,
    rng: &mut Rng,
    est: &mut E,
    ctx: &mut E::Context,
) -> bool {
    let l = match plan {
        LightPlan::Ended => return false,
        LightPlan::None => None,
        LightPlan::Alone(u_light, u) => Some(sample_light_at(scene, at, lane.t.beta, 1.0, (u_light, u))),
        LightPlan::Together(_) => {
            let s = shadow.expect("the light stage ran");
            // `visible`'s shadow ray.
            Some(if s.ok && !scene.occluded(s.origin, s.to_target, 1.0) {
                s.l
            } else {
                Rgb::ZERO
            })
        }
    };
    if let Some(l) = l {
        est.add(bounce, Contribution::LightSample, l);
    }
    est.at_vertex(bounce, at, lane.t.beta, ctx);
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

/// The lanes' light samples of untextured triangle lights at Lambertian
/// vertices, up to the shadow ray: one array per quantity.
#[derive(Default)]
struct LightSteps {
    /// A usable sample above the surface that the BSDF reflects.
    ok: [bool; LANES],
    /// The shadow ray: origin, and the offset target minus it.
    origin: [Vec3; LANES],
    to_target: [Vec3; LANES],
    /// The contribution if the light is visible.
    l: [Rgb; LANES],
}

/// One lane's entry of [`LightSteps`].
#[derive(Clone, Copy)]
struct LightStep {
    ok: bool,
    origin: Vec3,
    to_target: Vec3,
    l: Rgb,
}

impl LightSteps {
    fn lane(&self, i: usize) -> LightStep {
        LightStep {
            ok: self.ok[i],
            origin: self.origin[i],
            to_target: self.to_target[i],
            l: self.l[i],
        }
    }
}

/// [`sample_light_at`] for every lane whose plan is
/// [`LightPlan::Together`], up to the shadow ray (the others' entries are
/// computed on placeholders and ignored). Compiled with AVX2 where the
/// processor has it.
fn light_steps(
    scene: &Scene,
    at: &[ShadedHit; LANES],
    lanes: &[Lane; LANES],
    plans: &[LightPlan; LANES],
) -> LightSteps {
    let samples = plans.map(|p| match p {
        LightPlan::Together(s) => s,
        _ => TriangleSample::default(),
    });
    let shapes: [(Triangle, Vec3); LANES] = std::array::from_fn(|i| scene.light_sampler.shape(samples[i].light));
    let beta = lanes.map(|l| l.t.beta);
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked above).
        #[allow(unsafe_code)]
        return unsafe { light_steps_avx2(at, &beta, &shapes, &samples) };
    }
    light_steps_in(at, &beta, &shapes, &samples)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn light_steps_avx2(
    at: &[ShadedHit; LANES],
    beta: &[Rgb; LANES],
    shapes: &[(Triangle, Vec3); LANES],
    samples: &[TriangleSample; LANES],
) -> LightSteps {
    light_steps_in(at, beta, shapes, samples)
}

/// The loop itself: branch-free, each lane's operations those of
/// `LightSampler::sample_triangle`, `sample_light_at` and `visible` for a
/// Lambertian vertex, in their order (a test holds them equal bit for
/// bit).
#[inline(always)]
fn light_steps_in(
    at: &[ShadedHit; LANES],
    beta: &[Rgb; LANES],
    shapes: &[(Triangle, Vec3); LANES],
    samples: &[TriangleSample; LANES],
) -> LightSteps {
    let mut out = LightSteps::default();
    for i in 0..LANES {
        let (a, (tri, n), s) = (&at[i], shapes[i], samples[i]);
        let b = uniform_triangle(s.u);
        let q = tri.point(b.x, b.y);
        let d = q - a.hit.p;
        let dist2 = d.length_squared();
        let rcp = d.length_recip();
        let wi = d * rcp;
        let cos_l = -wi.dot(n);
        let pdf = s.pmf * dist2 / (cos_l * s.area);
        let sampled = rcp.is_finite()
            & (rcp > 0.0)
            & (cos_l > 0.0)
            & (s.area > 0.0)
            & (pdf > 0.0)
            & pdf.is_finite()
            & (s.le.max_element() > 0.0);
        let bsdf = Lambertian {
            albedo: match a.bsdf {
                Bsdf::Lambertian(l) => l.albedo,
                _ => Rgb::ZERO,
            },
        };
        let wi_l = a.sp.frame.to_local(wi);
        let f = bsdf.eval(a.wo_l, wi_l);
        out.ok[i] = sampled & (wi.dot(a.sp.n_geo) > 0.0) & (f.max_element() > 0.0);
        out.origin[i] = spawn_origin(a.hit.p, a.sp.n_geo, d, a.hit.offset_scale);
        out.to_target[i] = spawn_origin(q, n, -d, a.hit.offset_scale) - out.origin[i];
        let w = power_heuristic(pdf, 1.0 * bsdf.pdf(a.wo_l, wi_l));
        out.l[i] = beta[i] * f * wi_l.z.abs() * s.le * (w / pdf);
    }
    out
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
        let a = &at[i];
        let albedo = match a.bsdf {
            Bsdf::Lambertian(l) => l.albedo,
            _ => Rgb::ZERO,
        };
        let (s, sampled) = Lambertian { albedo }.sample_lane(a.wo_l, u[i]);
        let wi = a.sp.frame.to_world(s.wi);
        // Opaque reflection below the geometric surface would leak light.
        out.ok[i] = sampled & carries_energy(&s) & (wi.dot(a.sp.n_geo) > 0.0);
        let t = Throughput {
            beta: lanes[i].t.beta * s.weight,
            ..lanes[i].t
        };
        out.finite[i] = t.beta.is_finite();
        out.beta[i] = t.beta;
        out.q[i] = survival(&t);
        out.origin[i] = spawn_origin(a.hit.p, a.sp.n_geo, wi, a.hit.offset_scale);
        out.dir[i] = wi;
        out.pdf[i] = s.pdf;
    }
    out
}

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

    /// The lanes' light stage, with its shadow ray, gives each lane what
    /// [`sample_light_at`] gives it alone, bit for bit: real vertices of a
    /// kit scene (rays from inside the room in all directions), each
    /// lane's stream drawn as `arrive` draws it.
    #[test]
    fn light_steps_are_sample_light_bit_for_bit() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes");
        let scene = crate::load_scene(&dir.join("sds.gltf")).expect("kit scene loads");
        let settings = PathTracerSettings::default();
        let centre = scene.bounds.center();
        let mut data = Rng::for_key(23, 0, 0);
        let (mut together, mut lit) = (0, 0);
        for round in 0..500u64 {
            let mut lanes = [Lane {
                ray: Ray::new(centre, Vec3::Z),
                t: Throughput::new(),
                prev: None,
                alive: true,
            }; LANES];
            let mut ats = [ShadedHit::placeholder(); LANES];
            let mut plans = [LightPlan::Ended; LANES];
            let mut expected = [None; LANES];
            for i in 0..LANES {
                lanes[i].ray = Ray::new(centre, crate::sampling::uniform_sphere(data.uniform2()));
                lanes[i].t.beta = Rgb::new(data.uniform(), data.uniform(), data.uniform());
                let mut rng = Rng::for_key(round, i as u64, 2);
                let mut alone = rng.clone();
                let mut sum = RadianceSum(Rgb::ZERO);
                plans[i] = arrive(&scene, (&mut lanes[i], &mut ats[i]), 1, &settings, &mut rng, &mut sum);
                if matches!(plans[i], LightPlan::Together(_)) {
                    let u_light = alone.uniform();
                    let u = alone.uniform2();
                    expected[i] = Some(sample_light_at(&scene, &ats[i], lanes[i].t.beta, 1.0, (u_light, u)));
                }
            }
            if expected.iter().all(Option::is_none) {
                continue;
            }
            let steps = light_steps(&scene, &ats, &lanes, &plans);
            for (i, expected) in expected.iter().enumerate() {
                let Some(expected) = expected else { continue };
                let s = steps.lane(i);
                let got = if s.ok && !scene.occluded(s.origin, s.to_target, 1.0) {
                    s.l
                } else {
                    Rgb::ZERO
                };
                assert_eq!(
                    got.to_array().map(f32::to_bits),
                    expected.to_array().map(f32::to_bits),
                    "lane {i}, round {round}"
                );
                together += 1;
                lit += usize::from(got != Rgb::ZERO);
            }
        }
        // Most vertices are Lambertian under the one triangle light, and
        // both outcomes (lit, shadowed or facing away) occur.
        assert!(
            together > 2000 && lit > together / 4 && lit < together,
            "{lit} lit of {together}"
        );
    }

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
