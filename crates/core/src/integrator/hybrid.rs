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
use super::connections::{ConnectionMis, Connections};
use super::direct::environment_radiance;
use super::image_pass::LANES;
use super::pass_maps::PassMaps;
use super::path_tracer::{Contribution, PathEstimator, PathTracerSettings, light_sampling_weight, trace_paths};
use super::photon_mapper::Scratch;
use crate::Rgb;
use crate::codec::{decode_density, encode_density};
use crate::estimate::fixed_radius_estimate;
use crate::geometry::Ray;
use crate::photon::{PhotonPayload, caustic_emission_density};
use crate::rng::Rng;
use crate::scene::{LightSample, Scene, ShadedHit, SurfaceHit};
use glam::Vec3;
use std::f32::consts::PI;

/// The component of a contribution of `kind` made at path vertex `k` (the
/// camera's first hit is 0), given whether that first hit was specular.
fn component(first_specular: bool, k: u32, kind: Contribution) -> Component {
    match (k, kind) {
        (0, Contribution::Emission) => Component::Emitted,
        _ if first_specular => Component::SpecularChain,
        (1, Contribution::Emission) | (0, Contribution::LightSample) => Component::Direct,
        (0, Contribution::Caustic) => Component::Caustic,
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
            at.eval_photon(wi) * merge_weight(r)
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
        continue_weight(scene, hit, dir, from, self.area)
    }
}

/// [`Merging::continue_weight`] for merging area `π r² N` = `area`.
fn continue_weight(scene: &Scene, hit: &SurfaceHit, dir: Vec3, from: DiffuseVertex, area: f32) -> f32 {
    let Some(light) = hit.light else {
        return 1.0;
    };
    let n = scene.geometric_normal(hit.prim);
    let q = caustic_emission_density(scene, light as usize, hit.p, n, -dir);
    // Rounded as the photons record it, so both weights sum to one.
    let q = decode_density(encode_density(q));
    1.0 - merge_weight(merge_ratio(q, from.cos, from.pdf, area))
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

/// ptc's estimator on the path tracer's loop: contributions sorted by
/// component, caustic photons merged at non-specular vertices, emitters
/// reached through a specular chain weighed against them; for ptlc also
/// light-vertex connections (`connections.rs`) at non-specular vertices,
/// light samples and emitters weighed against them.
struct CausticMerging<'a> {
    c: Components,
    split: Split,
    merging: Merging<'a>,
    connecting: Option<Connecting<'a>>,
}

/// ptlc's connections and the path's side of their weights.
struct Connecting<'a> {
    scene: &'a Scene,
    connections: Connections<'a>,
    mis: ConnectionMis,
}

impl PathEstimator for CausticMerging<'_> {
    type Context = Scratch;

    fn add(&mut self, bounce: u32, kind: Contribution, l: Rgb) {
        *self.c.get_mut(component(self.split.first_specular, bounce, kind)) += l;
    }

    fn emitter_weight(&self, scene: &Scene, hit: &SurfaceHit, dir: Vec3, prev: Option<(Vec3, f32)>) -> f32 {
        // Environment caustics are the path tracer's alone (their photons
        // record no density, so they merge with weight 0): `trace_paths`
        // asks for emitters on surfaces only.
        match self.split.caustic_from() {
            Some(from) => self.merging.continue_weight(scene, hit, dir, from),
            None => self
                .connecting
                .as_ref()
                .and_then(|k| k.mis.emitter_weight(scene, hit, prev))
                .unwrap_or_else(|| light_sampling_weight(scene, hit, prev)),
        }
    }

    fn environment(&self, scene: &Scene, dir: Vec3, prev: Option<(Vec3, f32)>) -> Rgb {
        let weighted = self
            .connecting
            .as_ref()
            .and_then(|k| k.mis.environment_weight(scene, dir, prev));
        match (weighted, scene.light_sampler.environment()) {
            (Some(w), Some(env)) => env.radiance(dir) * w,
            _ => environment_radiance(scene, dir, prev.map(|(_, pdf)| pdf), 1.0),
        }
    }

    fn light_sample_competitor(&self, scene: &Scene, at: &ShadedHit, ls: &LightSample) -> f32 {
        self.connecting
            .as_ref()
            .map_or(0.0, |k| k.mis.light_sample_competitor(&k.connections, scene, at, ls))
    }

    fn at_vertex(&mut self, bounce: u32, at: &ShadedHit, beta: Rgb, scratch: &mut Scratch, rng: &mut Rng) {
        if let Some(k) = &mut self.connecting {
            k.mis.at_vertex(&k.connections, at, bounce);
            let l = beta * k.connections.connect(k.scene, at, bounce, rng);
            self.add(bounce, Contribution::Connection, l);
        }
        let specular = at.bsdf.is_delta();
        if bounce == 0 {
            self.split.first_specular = specular;
        }
        if specular {
            self.split.specular_since = true;
        } else {
            let l = self.merging.estimate(at, beta, scratch);
            self.add(bounce, Contribution::Caustic, l);
            self.split.specular_since = false;
        }
    }

    fn continued(&mut self, at: &ShadedHit, next: &Ray, mis: Option<(Vec3, f32)>) {
        if let Some(k) = &mut self.connecting {
            k.mis.continued(mis);
        }
        if let Some((_, pdf)) = mis {
            let cos = next.dir.dot(at.sp.n_geo).abs();
            self.split.diffuse_behind = Some(DiffuseVertex { pdf, cos });
        }
    }
}

/// The radiance along each lane's ray, by component (zero for an empty
/// lane).
pub(super) fn radiance(
    scene: &Scene,
    maps: &PassMaps,
    pt: &PathTracerSettings,
    rays: [Option<Ray>; LANES],
    rngs: &mut [Rng; LANES],
    scratch: &mut Scratch,
) -> [Components; LANES] {
    let connections = (maps.light_vertices.paths > 0).then(|| Connections::new(&maps.light_vertices, pt.max_bounces));
    let mut ests: [CausticMerging; LANES] = std::array::from_fn(|_| CausticMerging {
        c: Components::default(),
        split: Split::default(),
        merging: Merging::new(maps),
        connecting: connections.map(|connections| Connecting {
            scene,
            connections,
            mis: ConnectionMis::default(),
        }),
    });
    trace_paths(scene, rays, pt, rngs, &mut ests, scratch);
    ests.map(|mut est| {
        est.c.zero_nonfinite();
        est.c
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Follows the path tracer's continuation from the diffuse vertex `at`
    /// through ideal specular bounces: the emitter hit that ends a caustic
    /// path, its direction, the sampled direction at `at` with its density,
    /// and the number of specular bounces; `None` if the path ends
    /// elsewhere.
    fn caustic_path(scene: &Scene, at: &ShadedHit, rng: &mut Rng) -> Option<(SurfaceHit, Vec3, Vec3, f32, u32)> {
        let s = at.bsdf.sample(at.wo_l, rng.uniform(), rng.uniform2())?;
        let wk = at.sp.frame.to_world(s.wi);
        let mut ray = at.spawn(wk);
        for chain in 0..8 {
            let hit = scene.intersect(&ray)?;
            if hit.light.is_some() {
                return (chain > 0).then_some((hit, ray.dir, wk, s.pdf, chain));
            }
            let next = ShadedHit::new(scene, hit, -ray.dir);
            if !next.bsdf.is_delta() {
                return None;
            }
            let sd = next.bsdf.sample(next.wo_l, rng.uniform(), rng.uniform2())?;
            ray = next.spawn(next.sp.frame.to_world(sd.wi));
        }
        None
    }

    /// Each caustic path `x₀ … x_k` found by continuing from a diffuse
    /// camera vertex is also a photon path (emitted at `x₀` along the
    /// reversed chain, recording its emission density) that merges at
    /// `x_k`. The two weights, computed as `radiance` computes them (the
    /// continuation's sampled density, the photon's rounded density and the
    /// BSDF's density of its direction), must sum to one, for every length
    /// of the specular chain.
    #[test]
    fn the_two_techniques_weights_sum_to_one_per_path_length() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes/cornell-glass.gltf");
        let scene = crate::load_scene(&path).unwrap();
        let size = (64, 48);
        let mut per_length = [0u32; 9];
        // Balanced weights test more than saturated ones (0 + 1).
        let mut balanced = 0;
        for i in 0..400_000u64 {
            let mut rng = Rng::for_key(3, i, 0);
            let film = glam::Vec2::new(rng.uniform() * size.0 as f32, rng.uniform() * size.1 as f32);
            let Some(hit) = scene.intersect(&scene.camera.generate_ray(film, size)) else {
                continue;
            };
            let wo = -scene.camera.generate_ray(film, size).dir;
            let at = ShadedHit::new(&scene, hit, wo);
            if at.bsdf.is_delta() {
                continue;
            }
            let Some((light_hit, dir, wk, pdf, chain)) = caustic_path(&scene, &at, &mut rng) else {
                continue;
            };
            let cos = wk.dot(at.sp.n_geo).abs();
            // π r² N across radii from a tenth to ten times the kit's.
            let merging_area = PI * 1e-4 * 10f32.powi((i % 5) as i32 - 2) * 1e5;
            let w_continue = continue_weight(&scene, &light_hit, dir, DiffuseVertex { pdf, cos }, merging_area);
            // The photon: emitted at x₀ towards the chain, arriving along −wk.
            let light = light_hit.light.unwrap() as usize;
            let n0 = scene.geometric_normal(light_hit.prim);
            let q = decode_density(encode_density(caustic_emission_density(
                &scene,
                light,
                light_hit.p,
                n0,
                -dir,
            )));
            let pdf_merge = at.bsdf.pdf(at.wo_l, at.sp.frame.to_local(wk));
            let w_merge = merge_weight(merge_ratio(q, cos, pdf_merge, merging_area));
            assert!(
                (w_continue + w_merge - 1.0).abs() < 1e-4,
                "chain of {chain}: {w_continue} + {w_merge}"
            );
            per_length[chain as usize] += 1;
            balanced += u32::from((0.05..0.95).contains(&w_merge));
        }
        assert!(balanced > 20, "only {balanced} paths with both weights above 5%");
        // Reflection off the sphere (1), through it (2), with internal
        // reflections (3 and more) all occur and were checked.
        assert!(
            per_length[1] > 0 && per_length[2] > 20 && per_length[3..].iter().sum::<u32>() > 0,
            "{per_length:?}"
        );
    }

    #[test]
    fn contributions_land_in_the_component_the_photon_mapper_uses() {
        use Component::*;
        assert_eq!(component(false, 0, Contribution::Emission), Emitted);
        assert_eq!(component(true, 0, Contribution::Emission), Emitted);
        assert_eq!(component(false, 0, Contribution::LightSample), Direct);
        assert_eq!(component(false, 1, Contribution::Emission), Direct);
        assert_eq!(component(false, 0, Contribution::Caustic), Caustic);
        assert_eq!(component(false, 1, Contribution::LightSample), Indirect);
        assert_eq!(component(false, 3, Contribution::Caustic), Indirect);
        assert_eq!(component(true, 1, Contribution::LightSample), SpecularChain);
        assert_eq!(component(true, 2, Contribution::Emission), SpecularChain);
    }
}
