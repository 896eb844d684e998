//! Path tracing with a caustic photon map (`--method ptc`): the path
//! tracer's estimator for everything a path tracer samples well (direct
//! light by next-event estimation with MIS, diffuse and glossy
//! interreflection, emitters seen through mirrors and glass), and the
//! progressive caustic map for the paths it samples badly: light reaching
//! a diffuse vertex through mirrors or glass (`L S+ D`).
//!
//! Caustic paths have two techniques, combined by multiple importance
//! sampling (balance heuristic) as in vertex connection and merging
//! (Georgiev et al. 2012), of which this is the subset without vertex
//! connections: at a non-specular camera vertex `x_k`, either *merge* with
//! the caustic photons within `r`, or *continue* the path (BSDF sample at
//! `x_k`, the specular chain, an emitter hit at `x_0`). The camera prefix
//! up to `x_k` and the specular chain's deltas are common to both, so the
//! ratio of the two path densities is local ([`merge_ratio`]):
//!
//! `R = p_merge / p_continue = q(x₀, ω₀) · cos θ_k · π r² N / p_σ(x_k, ω_k)`
//!
//! with `q = pmf · p(x₀) · p(ω₀) / cos θ₀` the photon's emission density
//! per projected area (recorded in each caustic photon; the path tracer
//! computes the same by `caustic_emission_density`), `N` the pass's
//! caustic photon paths and `θ_k` the angle at `x_k` to the geometric
//! normal. (The étendue through the chain is the same both ways when both
//! ends are in the same medium, which we assume.) A photon then weighs
//! `R/(1+R)` and the continued path `1/(1+R)`. Delta lights have `q = ∞`:
//! their caustics come from the photons alone. As `r` shrinks the merging
//! weight falls with `r²`: caustics of area lights converge like the path
//! tracer in the end, while the photons take over wherever the path
//! tracer's density is the smaller (small lights, long chains). Everything
//! else (direct light, diffuse and glossy interreflection) is the path
//! tracer's alone. "Specular" is ideal specular (the photon tracer runs
//! with glossy threshold 0), so photons and camera paths classify alike.

use super::components::{Component, Components};
use super::direct::{bsdf_hit_weight, sample_light};
use super::pass_maps::PassMaps;
use super::path_tracer::{PathTracerSettings, Throughput, continue_path};
use super::photon_mapper::Scratch;
use crate::Rgb;
use crate::estimate::fixed_radius_estimate;
use crate::geometry::Ray;
use crate::photon::{PhotonPayload, caustic_emission_density, decode_density, encode_density};
use crate::rng::Rng;
use crate::scene::{Scene, ShadedHit, SurfaceHit};
use glam::Vec3;
use std::f32::consts::PI;

/// What a contribution is, for the component it goes to.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Emission,
    LightSample,
    Caustic,
}

/// The component of a contribution of `kind` made at path vertex `k` (the
/// camera's first hit is 0), given whether that first hit was specular.
fn component(first_specular: bool, k: u32, kind: Kind) -> Component {
    match (k, kind) {
        (0, Kind::Emission) => Component::Emitted,
        _ if first_specular => Component::SpecularChain,
        (1, Kind::Emission) | (0, Kind::LightSample) => Component::Direct,
        (0, Kind::Caustic) => Component::Caustic,
        _ => Component::Indirect,
    }
}

/// `R = p_merge / p_continue` for a caustic path (module docs): `q` the
/// emission density per projected area, `cos_k` and `pdf_k` the geometric
/// cosine and BSDF sampling density at the merging vertex of the direction
/// towards the light, `merge_area` = `π r² N`. ∞ for delta lights.
pub(crate) fn merge_ratio(q: f32, cos_k: f32, pdf_k: f32, merge_area: f32) -> f32 {
    if q == f32::INFINITY {
        return f32::INFINITY;
    }
    let r = q * cos_k * merge_area / pdf_k;
    if r.is_nan() { 0.0 } else { r }
}

/// Balance-heuristic weight of merging, `R/(1+R)`, for ratio `r`.
pub(crate) fn merge_weight(r: f32) -> f32 {
    if r == f32::INFINITY { 1.0 } else { r / (1.0 + r) }
}

/// The pass's merging: its caustic map and `π r² N`.
struct Merging<'a> {
    maps: &'a PassMaps,
    area: f32,
}

impl<'a> Merging<'a> {
    fn new(maps: &'a PassMaps) -> Self {
        let r = maps.caustic_radius;
        let area = if maps.caustic.is_empty() {
            0.0
        } else {
            PI * r * r * maps.caustic.emitted as f32
        };
        Merging { maps, area }
    }

    /// The MIS-weighted caustic estimate at the camera vertex `at`.
    fn estimate(&self, at: &ShadedHit, beta: Rgb, scratch: &mut Scratch) -> Rgb {
        if self.area == 0.0 {
            return Rgb::ZERO;
        }
        let n = at.sp.n_geo;
        let weighted = |wi: Vec3, photon: &PhotonPayload| {
            let wi_l = at.sp.frame.to_local(wi);
            let pdf = at.bsdf.pdf(at.wo_l, wi_l);
            let r = merge_ratio(photon.emission_density(), wi.dot(n).abs(), pdf, self.area);
            at.eval(wi) * merge_weight(r)
        };
        beta * fixed_radius_estimate(
            &self.maps.caustic,
            at.hit.p,
            n,
            self.maps.caustic_radius,
            weighted,
            &mut scratch.buf,
        )
    }

    /// The MIS weight of the path tracer's caustic path ending at the
    /// emitter `hit` (reached along `dir`) from the non-specular vertex
    /// `from`, `1/(1+R)`.
    fn continue_weight(&self, scene: &Scene, hit: &SurfaceHit, dir: Vec3, from: DiffuseVertex) -> f32 {
        let Some(light) = hit.light else {
            return 1.0;
        };
        let n = scene.accel.geometric_normal(hit.prim);
        let q = caustic_emission_density(scene, light as usize, hit.p, n, -dir);
        // Rounded as the photons record it, so both weights sum to one.
        let q = decode_density(encode_density(q));
        1.0 - merge_weight(merge_ratio(q, from.cos, from.pdf, self.area))
    }
}

/// The last non-specular vertex's sampled direction: its density and
/// geometric cosine, for the weight of a caustic path found from it.
#[derive(Clone, Copy)]
struct DiffuseVertex {
    pdf: f32,
    cos: f32,
}

/// Where the path is, for the caustic MIS.
#[derive(Clone, Copy, Default)]
struct Split {
    /// The last non-specular vertex, when at least one lies behind.
    diffuse_behind: Option<DiffuseVertex>,
    /// At least one specular bounce since the last non-specular vertex.
    specular_since: bool,
    first_specular: bool,
}

impl Split {
    /// The vertex a caustic path (`L S+ D …`) ends at, when an emitter hit
    /// now would end one.
    fn caustic_from(&self) -> Option<DiffuseVertex> {
        self.diffuse_behind.filter(|_| self.specular_since)
    }
}

/// The radiance along `ray`, by component.
pub(super) fn radiance(
    scene: &Scene,
    maps: &PassMaps,
    pt: &PathTracerSettings,
    ray: Ray,
    rng: &mut Rng,
    scratch: &mut Scratch,
) -> Components {
    let mut c = Components::default();
    let mut throughput = Throughput::new();
    let mut ray = ray;
    let mut prev: Option<(crate::glam::Vec3, f32)> = None;
    let mut split = Split::default();
    let merging = Merging::new(maps);
    for bounce in 0..=pt.max_bounces {
        let Some(hit) = scene.intersect(&ray) else {
            break;
        };
        if hit.light.is_some() {
            let le = scene.emitted(&hit, -ray.dir);
            if le.max_element() > 0.0 {
                let w = match split.caustic_from() {
                    Some(from) => merging.continue_weight(scene, &hit, ray.dir, from),
                    None => prev.map_or(1.0, |(p, pdf)| bsdf_hit_weight(scene, p, &hit, 1.0, pdf)),
                };
                *c.get_mut(component(split.first_specular, bounce, Kind::Emission)) += throughput.beta * le * w;
            }
        }
        if bounce == pt.max_bounces {
            break;
        }
        let at = ShadedHit::new(scene, hit, -ray.dir);
        let specular = at.bsdf.is_delta();
        if bounce == 0 {
            split.first_specular = specular;
        }
        if specular {
            split.specular_since = true;
        } else {
            let slot = |kind| component(split.first_specular, bounce, kind);
            *c.get_mut(slot(Kind::LightSample)) += sample_light(scene, &at, throughput.beta, 1.0, rng);
            *c.get_mut(slot(Kind::Caustic)) += merging.estimate(&at, throughput.beta, scratch);
            split.specular_since = false;
        }
        let Some((next, mis)) = continue_path(&at, &mut throughput, bounce, pt, rng) else {
            break;
        };
        if let Some((_, pdf)) = mis {
            let cos = next.dir.dot(at.sp.n_geo).abs();
            split.diffuse_behind = Some(DiffuseVertex { pdf, cos });
        }
        prev = mis;
        ray = next;
    }
    c.zero_nonfinite();
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contributions_land_in_the_component_the_photon_mapper_uses() {
        use Component::*;
        assert_eq!(component(false, 0, Kind::Emission), Emitted);
        assert_eq!(component(true, 0, Kind::Emission), Emitted);
        assert_eq!(component(false, 0, Kind::LightSample), Direct);
        assert_eq!(component(false, 1, Kind::Emission), Direct);
        assert_eq!(component(false, 0, Kind::Caustic), Caustic);
        assert_eq!(component(false, 1, Kind::LightSample), Indirect);
        assert_eq!(component(false, 3, Kind::Caustic), Indirect);
        assert_eq!(component(true, 1, Kind::LightSample), SpecularChain);
        assert_eq!(component(true, 2, Kind::Emission), SpecularChain);
    }
}
