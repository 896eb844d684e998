//! Direct light by next-event estimation, combined with BSDF sampling by
//! multiple importance sampling (power heuristic, Veach 1997): the light
//! half (a light sample and its shadow ray) and the BSDF half's weight for
//! an emitter a BSDF-sampled ray hits. The path tracer and the photon
//! mapper's direct light both use these, so the two weights always match.

use crate::Rgb;
use crate::rng::Rng;
use crate::sampling::{power_heuristic, power3};
use crate::scene::{Light, LightSample, Scene, ShadedHit, SurfaceHit, visible};
use glam::Vec3;

/// One light sample at `hit`, times the path throughput `beta`, weighted against `bsdf_samples` BSDF samples
/// of the same lobe (1 for a path tracer; the gather-ray count for final
/// gathering, the multi-sample power heuristic). Light must arrive on the
/// geometric side of `wo` (reflection only).
pub(crate) fn sample_light(scene: &Scene, at: &ShadedHit, beta: Rgb, bsdf_samples: f32, rng: &mut Rng) -> Rgb {
    sample_light_against(scene, at, beta, bsdf_samples, rng, |_| 0.0)
}

/// [`sample_light`] with a third technique in the weight: `competitor`
/// gives its density for the sample, in the sample's measure and relative
/// to the BSDF's (`integrator/connections.rs`); 0 leaves the two-way
/// weight, bit for bit.
pub(crate) fn sample_light_against(
    scene: &Scene,
    at: &ShadedHit,
    beta: Rgb,
    bsdf_samples: f32,
    rng: &mut Rng,
    competitor: impl Fn(&LightSample) -> f32,
) -> Rgb {
    let ShadedHit {
        hit, bsdf, sp, wo_l, ..
    } = at;
    let u_light = rng.uniform();
    let u = rng.uniform2();
    let Some(ls) = scene.sample_li(hit.p, u_light, u) else {
        return Rgb::ZERO;
    };
    let wi_l = sp.frame.to_local(ls.wi);
    let f = bsdf.eval(*wo_l, wi_l) * sp.bump.factor(ls.wi);
    if !(ls.wi.dot(sp.n_geo) > 0.0
        && f.max_element() > 0.0
        && visible(scene, hit.p, sp.n_geo, hit.offset_scale, ls.p_light, ls.n_light))
    {
        return Rgb::ZERO;
    }
    let p_bsdf = || bsdf_samples * bsdf.pdf(*wo_l, wi_l);
    let w = light_sample_weight(&ls, p_bsdf, competitor(&ls));
    beta * f * wi_l.z.abs() * ls.li * (w / ls.pdf)
}

/// The MIS weight of the light sample `ls` against the continuation's
/// density `p_bsdf` (not read for delta lights) and a third technique's
/// density `third` (0: none).
pub(crate) fn light_sample_weight(ls: &LightSample, p_bsdf: impl Fn() -> f32, third: f32) -> f32 {
    match (ls.is_delta, third > 0.0) {
        (true, false) => 1.0,
        (false, false) => power_heuristic(ls.pdf, p_bsdf()),
        (true, true) => power3(ls.pdf, 0.0, third),
        (false, true) => power3(ls.pdf, p_bsdf(), third),
    }
}

/// Light-sampling density (solid angle at `p`) of the emitter point `hit`;
/// 0 when `hit` is not on an area light.
pub(crate) fn light_pdf(scene: &Scene, p: Vec3, hit: &SurfaceHit) -> f32 {
    let Some(l) = hit.light else {
        return 0.0;
    };
    match &scene.lights[l as usize] {
        Light::Triangle { area, .. } => scene.light_sampler.pdf_triangle(l as usize, *area, p, hit.p, hit.n_geo),
        _ => 0.0,
    }
}

/// The density with which a light sample from `p` picks the point `x0`
/// (normal `n0`) on light `light`: solid angle at `p` for area lights and
/// the environment (`x0` then a point towards it), the light's choice
/// alone for delta lights.
pub(crate) fn nee_density(scene: &Scene, light: usize, x0: Vec3, n0: Vec3, p: Vec3) -> f32 {
    let sampler = &scene.light_sampler;
    match &scene.lights[light] {
        Light::Triangle { area, .. } => sampler.pdf_triangle(light, *area, p, x0, n0),
        Light::Environment => (x0 - p).try_normalize().map_or(0.0, |d| sampler.environment_pdf(d)),
        _ => sampler.pmf(light),
    }
}

/// MIS weight of an emitter at `hit` found by `bsdf_samples` BSDF samples
/// of density `bsdf_pdf` from `p`, against one light sample.
pub(crate) fn bsdf_hit_weight(scene: &Scene, p: Vec3, hit: &SurfaceHit, bsdf_samples: f32, bsdf_pdf: f32) -> f32 {
    power_heuristic(bsdf_samples * bsdf_pdf, light_pdf(scene, p, hit))
}

/// Radiance from the environment along a ray that left the scene in
/// direction `dir`: weighted against light sampling when the ray was
/// sampled from a non-specular vertex (`bsdf_pdf`, `bsdf_samples` samples,
/// as for an emitter hit), weight 1 after a specular bounce or from the
/// camera (`None`). Zero without an environment.
pub(crate) fn environment_radiance(scene: &Scene, dir: Vec3, bsdf_pdf: Option<f32>, bsdf_samples: f32) -> Rgb {
    let Some(env) = scene.light_sampler.environment() else {
        return Rgb::ZERO;
    };
    let w = bsdf_pdf.map_or(1.0, |pdf| {
        power_heuristic(bsdf_samples * pdf, scene.light_sampler.environment_pdf(dir))
    });
    env.radiance(dir) * w
}
