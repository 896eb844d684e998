//! Path tracing with a caustic photon map (`--method ptc`): the path
//! tracer's estimator for everything a path tracer samples well (direct
//! light by next-event estimation with MIS, diffuse and glossy
//! interreflection, emitters seen through mirrors and glass), and the
//! progressive caustic map for the paths it samples badly: light reaching
//! a diffuse vertex through mirrors or glass (`L S+ D`).
//!
//! The split is exact, not weighted: at every non-specular vertex `x` of the
//! camera path the caustic estimate is added, and an emitter reached from
//! a non-specular vertex through one or more ideal specular bounces is not
//! counted (those paths are the caustic map's). "Specular" is ideal
//! specular here (the photon tracer runs with glossy threshold 0), so the
//! photons' classification and the camera path's agree. Everything but the
//! caustics converges like the path tracer (1/t); caustics at the
//! progressive photon-mapping rate. This is a simpler cousin of vertex
//! connection and merging (Georgiev et al. 2012) without MIS between
//! merging and the path tracer's own samples of caustic paths.

use super::components::{Component, Components};
use super::direct::{bsdf_hit_weight, sample_light};
use super::pass_maps::PassMaps;
use super::path_tracer::{PathTracerSettings, Throughput, continue_path};
use super::photon_mapper::{Scratch, map_estimate};
use crate::geometry::Ray;
use crate::rng::Rng;
use crate::scene::{Scene, ShadedHit};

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

/// Where the path is, for the caustic split.
#[derive(Clone, Copy, Default)]
struct Split {
    /// A non-specular vertex lies behind.
    diffuse_behind: bool,
    /// At least one specular bounce since the last non-specular vertex.
    specular_since: bool,
    first_specular: bool,
}

impl Split {
    /// True when an emitter hit now ends a caustic path (`L S+ D …`).
    fn caustic_path(&self) -> bool {
        self.diffuse_behind && self.specular_since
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
    for bounce in 0..=pt.max_bounces {
        let Some(hit) = scene.intersect(&ray) else {
            break;
        };
        if hit.light.is_some() && !split.caustic_path() {
            let le = scene.emitted(&hit, -ray.dir);
            if le.max_element() > 0.0 {
                let w = prev.map_or(1.0, |(p, pdf)| bsdf_hit_weight(scene, p, &hit, 1.0, pdf));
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
            let caustic = map_estimate(
                &maps.caustic,
                maps.caustic_radius,
                &at,
                throughput.beta,
                &mut scratch.buf,
            );
            *c.get_mut(slot(Kind::Caustic)) += caustic;
            split.diffuse_behind = true;
            split.specular_since = false;
        }
        let Some((next, mis)) = continue_path(&at, &mut throughput, bounce, pt, rng) else {
            break;
        };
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
