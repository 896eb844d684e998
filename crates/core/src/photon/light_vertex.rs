//! Light vertices: where light paths first meet a non-specular surface,
//! kept whole (the hit, the flux, where on the light the path began) so
//! that a camera vertex can connect to them (`integrator/connections.rs`,
//! the light-vertex cache of Davidovič et al. 2014 restricted to a light
//! path's first vertex). A connection to such a vertex samples the same
//! paths as the path tracer's light sample one bounce later, and the MIS
//! weights of the three techniques need, for any path `x₀ y x₁ …`, the
//! density with which a light path reaches `y` from `x₀`:
//! [`light_vertex_density`], which the tracer records and the path tracer
//! recomputes.

use super::MapKind;
use super::tracer::{emission_radius, emit};
use crate::Rgb;
use crate::rng::Rng;
use crate::sampling::{UNIFORM_SPHERE_PDF, uniform_cone_pdf};
use crate::scene::{Light, Scene, SurfaceHit};
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::PI;

/// A light path's first non-specular hit.
#[derive(Clone, Copy, Debug)]
pub struct LightVertex {
    pub hit: SurfaceHit,
    /// Unit direction from the vertex back towards the light.
    pub wi: Vec3,
    /// The flux arriving (divided by the paths traced, as a photon's).
    pub flux: Rgb,
    /// The light's index.
    pub light: u32,
    /// The path's origin on the light (lights at infinity: a point
    /// towards the light from the vertex) and the light's normal there
    /// (zero for punctual lights and lights at infinity).
    pub x0: Vec3,
    pub n0: Vec3,
    /// [`light_vertex_density`] of the path.
    pub density: f32,
}

/// A pass's light vertices and the light paths traced for them.
#[derive(Clone, Debug, Default)]
pub struct LightVertices {
    pub vertices: Vec<LightVertex>,
    pub paths: u64,
}

impl LightVertices {
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    pub fn memory_bytes(&self) -> usize {
        self.vertices.capacity() * std::mem::size_of::<LightVertex>()
    }
}

/// The density with which one light path of the global tracer (each
/// light's own emission, chosen by power) arrives at `y` (geometric normal
/// `n_y`) from `x0` on light `light` (normal `n0`), per unit area at `y`
/// and per unit of the light's next-event measure: solid angle at `y` for
/// area lights and the environment, the light choice alone for delta
/// lights (whose position or direction both techniques share). The
/// light's own density per projected area `q = pmf · p(x₀) · p(ω₀) /
/// cos θ₀` times `|cos θ_y|`; for lights at infinity `x0` only gives the
/// direction, and the density of the disc photons start from is `1/(π R²)`.
pub fn light_vertex_density(scene: &Scene, light: usize, x0: Vec3, n0: Vec3, y: Vec3, n_y: Vec3) -> f32 {
    let d = x0 - y;
    let dist2 = d.length_squared();
    let Some(to_light) = d.try_normalize() else {
        return 0.0;
    };
    let cos_y = to_light.dot(n_y).abs();
    let pmf = scene.light_sampler.pmf(light);
    let disc = || 1.0 / (PI * emission_radius(scene).powi(2));
    match scene.lights[light] {
        Light::Triangle { area, .. } => {
            if -to_light.dot(n0) <= 0.0 || area <= 0.0 {
                return 0.0;
            }
            // Cosine emission: p(ω₀) / cos θ₀ = 1/π.
            pmf / (PI * area) * cos_y
        }
        Light::Point { .. } => pmf * UNIFORM_SPHERE_PDF * cos_y / dist2,
        Light::Spot {
            direction, cos_outer, ..
        } => {
            if (-to_light).dot(direction) < cos_outer {
                return 0.0;
            }
            pmf * uniform_cone_pdf(cos_outer) * cos_y / dist2
        }
        Light::Directional { .. } => pmf * disc() * cos_y,
        Light::Environment => match scene.light_sampler.environment() {
            Some(env) => pmf * env.pdf(to_light) * disc() * cos_y,
            None => 0.0,
        },
    }
}

/// Traces `paths` light paths to their first hit and keeps those on
/// non-specular surfaces; deterministic for a seed.
pub fn trace_light_vertices(scene: &Scene, paths: u64, seed: u64) -> LightVertices {
    if scene.light_sampler.is_empty() || paths == 0 {
        return LightVertices::default();
    }
    const CHUNK: u64 = 4096;
    let parts: Vec<Vec<LightVertex>> = (0..paths.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            (c * CHUNK..((c + 1) * CHUNK).min(paths))
                .filter_map(|i| light_vertex(scene, paths, seed, i))
                .collect()
        })
        .collect();
    LightVertices {
        vertices: parts.concat(),
        paths,
    }
}

/// Light path `index` of `paths`: its first hit when that is not specular.
fn light_vertex(scene: &Scene, paths: u64, seed: u64, index: u64) -> Option<LightVertex> {
    let mut rng = Rng::for_key(seed ^ 0x1a_7e_7e_c5, index, 0);
    let (light, e) = emit(scene, MapKind::Global, paths, &mut rng)?;
    let ray = e.ray();
    let hit = scene.intersect(&ray)?;
    if scene.bsdf(&hit).is_specular_for(0.0) {
        return None;
    }
    let flux = match scene.volume_transmittance(&ray, &hit) {
        Some(t) => e.flux * t,
        None => e.flux,
    };
    let density = light_vertex_density(scene, light, e.origin, e.n, hit.p, hit.n_geo);
    (density > 0.0 && flux.max_element() > 0.0).then_some(LightVertex {
        hit,
        wi: -e.dir,
        flux,
        light: light as u32,
        x0: e.origin,
        n0: e.n,
        density,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Σ flux · g(y) / N over the vertices estimates the light arriving
    /// first at the surfaces, and each vertex's recorded density is the
    /// one its path was sampled with: `flux = L_e-part / (N · density ·
    /// NEE measure)` is checked through the identity that, for a point
    /// light, `flux · density` is the light's intensity times
    /// `|cos θ_y| / d²` over the paths, independent of the direction drawn.
    #[test]
    fn a_point_lights_vertices_carry_intensity_over_density() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes/point-caustic.gltf");
        let scene = crate::load_scene(&path).unwrap();
        let n = 20_000;
        let lv = trace_light_vertices(&scene, n, 3);
        assert!(lv.vertices.len() > 1000, "{}", lv.vertices.len());
        for v in &lv.vertices {
            let Light::Point { intensity, .. } = scene.lights[v.light as usize] else {
                panic!("point-caustic has one point light");
            };
            let d2 = (v.x0 - v.hit.p).length_squared();
            let cos_y = v.wi.dot(v.hit.n_geo).abs();
            // flux = I / (N · pmf · p(ω)); density = pmf · p(ω) · cos/d².
            let expect = intensity.max_element() * cos_y / d2 / n as f32;
            let got = v.flux.max_element() * v.density;
            assert!((got / expect - 1.0).abs() < 1e-3, "{got} vs {expect}");
        }
    }

    /// An area light's vertex density, recomputed from the vertex as the
    /// path tracer will, equals the recorded one; the density is
    /// positive exactly where the light faces `y`.
    #[test]
    fn an_area_lights_density_is_recomputed_from_the_vertex() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes/cornell-diffuse.gltf");
        let scene = crate::load_scene(&path).unwrap();
        let lv = trace_light_vertices(&scene, 5000, 9);
        assert!(lv.vertices.len() > 3000, "{}", lv.vertices.len());
        for v in &lv.vertices {
            let again = light_vertex_density(&scene, v.light as usize, v.x0, v.n0, v.hit.p, v.hit.n_geo);
            assert!((again / v.density - 1.0).abs() < 1e-4, "{again} vs {}", v.density);
            // Behind the light: no path arrives.
            let behind = v.x0 + (v.x0 - v.hit.p);
            assert_eq!(
                light_vertex_density(&scene, v.light as usize, v.x0, v.n0, behind, v.hit.n_geo),
                0.0
            );
        }
    }
}
