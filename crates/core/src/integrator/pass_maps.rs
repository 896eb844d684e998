//! A photon-mapping pass's photons: tracing its global and caustic batches
//! (seeded per pass, so any pass range is reproducible), the first pass's
//! automatic radii, the radii of later passes by the shrinking schedule,
//! and Christensen's irradiance precomputed at a subset of the global
//! photons.

use super::photon_mapper::PhotonMapperSettings;
use super::progressive::radius2_scale;
use super::specular_chain::{self, ChainLimits};
use crate::Rgb;
use crate::estimate::MIN_NORMAL_COS;
use crate::geometry::Ray;
use crate::photon::{MapKind, PhotonMap, TraceSettings, trace_photons};
use crate::rng::{Rng, mix64};
use crate::scene::{Scene, SurfaceHit};
use crate::spatial::{BucketKdTree, KnnHeap, Neighbor};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;

/// Irradiance precomputed at a subset of the global photons.
pub(crate) struct IrradianceCache {
    pub tree: BucketKdTree,
    /// Per tree point: irradiance and the surface normal it was computed for.
    pub values: Vec<(Rgb, Vec3)>,
}

/// Everything a pass needs: its maps and radii.
pub struct PassMaps {
    pub global: PhotonMap,
    pub caustic: PhotonMap,
    pub global_radius: f32,
    pub caustic_radius: f32,
    pub(crate) irradiance: Option<IrradianceCache>,
    pub traced_global: u64,
    pub traced_caustic: u64,
}

impl PassMaps {
    /// Bytes held by the two maps.
    pub fn memory_bytes(&self) -> usize {
        self.global.memory_bytes() + self.caustic.memory_bytes()
    }
}

/// Seed of pass `pass`: independent batches, reproducible for any pass range.
pub fn pass_seed(seed: u64, pass: u32) -> u64 {
    mix64(seed ^ mix64(0x5eed_0000_0000 + pass as u64))
}

/// A pass's traced photons: global and caustic maps with the photon paths
/// emitted for each.
pub struct TracedMaps {
    global: PhotonMap,
    caustic: PhotonMap,
    traced_global: u64,
    traced_caustic: u64,
    /// Global photons stored after a non-specular bounce.
    indirect_photons: u64,
}

impl TracedMaps {
    /// True when no global photon reached a second non-specular surface:
    /// the scene has no indirect diffuse light to gather.
    pub fn no_indirect_light(&self) -> bool {
        self.traced_global > 0 && self.indirect_photons == 0
    }
}

/// Traces pass `pass`'s photon batches and builds the two maps.
pub fn trace_pass_maps(scene: &Scene, s: &PhotonMapperSettings, seed: u64, pass: u32) -> TracedMaps {
    let seed = pass_seed(seed, pass);
    let trace = |kind, emitted| {
        let settings = TraceSettings {
            emitted,
            max_bounces: s.photons.max_bounces,
            seed,
            glossy_threshold: s.glossy_threshold,
        };
        trace_photons(scene, kind, &settings)
    };
    let g = trace(MapKind::Global, s.photons.global_photons);
    let c = trace(MapKind::Caustic, s.photons.caustic_photons);
    TracedMaps {
        global: PhotonMap::build(&g.photons, g.emitted),
        caustic: PhotonMap::build(&c.photons, c.emitted),
        traced_global: g.emitted,
        traced_caustic: c.emitted,
        indirect_photons: g.indirect_photons,
    }
}

/// First non-specular hit along a camera ray and the direction back along
/// the ray (for radius estimation and the probe).
pub(crate) fn first_diffuse_hit(
    scene: &Scene,
    ray: Ray,
    rng: &mut Rng,
    s: &PhotonMapperSettings,
) -> Option<(SurfaceHit, Vec3)> {
    let end = specular_chain::follow(scene, ray, rng, s.chain_limits(), |_, _, _| {})?;
    Some((end.at.hit, end.at.wo))
}

/// Median distance to the k-th photon around the visible surfaces: the
/// radius that gathers about k photons where the camera looks.
fn median_knn_radius(
    scene: &Scene,
    map: &PhotonMap,
    k: usize,
    size: (u32, u32),
    seed: u64,
    s: &PhotonMapperSettings,
) -> Option<f32> {
    if map.len() < k {
        return None;
    }
    let mut heap = KnnHeap::new(k);
    let mut rng = Rng::for_key(seed, 0xa0_70, 0);
    let limit = scene.bounds.radius() * 0.1;
    let mut radii = Vec::new();
    for _ in 0..4000 {
        let film = Vec2::new(rng.uniform() * size.0 as f32, rng.uniform() * size.1 as f32);
        let ray = scene.camera.generate_ray(film, size);
        if let Some((hit, _)) = first_diffuse_hit(scene, ray, &mut rng, s) {
            map.tree.nearest_k(hit.p.to_array(), k, limit * limit, &mut heap);
            if heap.is_full() {
                radii.push(heap.max_dist2().sqrt());
            }
        }
    }
    if radii.len() < 20 {
        return None;
    }
    radii.sort_by(f32::total_cmp);
    Some(radii[radii.len() / 2])
}

/// Median distance from a photon of `map` to its k-th nearest other
/// photon, over up to 2000 photons spread through the map: the radius that
/// gathers about k photons where the photons are.
fn median_photon_knn_radius(map: &PhotonMap, k: usize) -> Option<f32> {
    if map.len() <= k {
        return None;
    }
    let mut heap = KnnHeap::new(k + 1);
    let stride = (map.len() / 2000).max(1);
    let mut radii: Vec<f32> = (0..map.len())
        .step_by(stride)
        .filter_map(|i| {
            map.tree.nearest_k(map.tree.point(i), k + 1, f32::INFINITY, &mut heap);
            heap.is_full().then(|| heap.max_dist2().sqrt())
        })
        .collect();
    if radii.is_empty() {
        return None;
    }
    radii.sort_by(f32::total_cmp);
    Some(radii[radii.len() / 2])
}

/// The first-pass radii (global, caustic): the given ones, or from the
/// photon density of pass 0's maps (`pilot`) at the surfaces the scene's
/// camera sees at `size`.
pub fn initial_radii(
    scene: &Scene,
    s: &PhotonMapperSettings,
    seed: u64,
    size: (u32, u32),
    pilot: &TracedMaps,
) -> (f32, f32) {
    let fallback = scene.bounds.radius().max(1e-6) * 0.02;
    let auto = |map, k| median_knn_radius(scene, map, k, size, seed, s);
    let g = s
        .global_radius
        .or_else(|| auto(&pilot.global, s.k_global))
        .unwrap_or(fallback);
    let c = s
        .caustic_radius
        .or_else(|| match s.caustic_radius_at_photons {
            true => median_photon_knn_radius(&pilot.caustic, s.k_caustic),
            false => auto(&pilot.caustic, s.k_caustic),
        })
        .unwrap_or(fallback * 0.5);
    (g, c)
}

/// Pass `pass`'s maps, radii (scaled by the schedule) and irradiance cache.
/// `traced` must be `trace_pass_maps(…, pass)`.
pub fn build_pass(s: &PhotonMapperSettings, traced: TracedMaps, pass: u32, radii: (f32, f32)) -> PassMaps {
    let TracedMaps {
        global,
        caustic,
        traced_global,
        traced_caustic,
        ..
    } = traced;
    let scale = radius2_scale(pass, s.alpha).sqrt();
    let (global_radius, caustic_radius) = (radii.0 * scale, radii.1 * scale);
    let irradiance = (s.irradiance_stride > 0 && !global.is_empty())
        .then(|| irradiance_cache(&global, global_radius, s.irradiance_stride));
    PassMaps {
        global,
        caustic,
        global_radius,
        caustic_radius,
        irradiance,
        traced_global,
        traced_caustic,
    }
}

/// Irradiance `E = Σ Φ_p / (π r²)` over photons within `r` arriving on the
/// front of the surface, at every `stride`-th photon.
fn irradiance_cache(map: &PhotonMap, r: f32, stride: u32) -> IrradianceCache {
    let idx: Vec<u32> = (0..map.len() as u32).step_by(stride as usize).collect();
    let values: Vec<([f32; 3], Rgb, Vec3)> = idx
        .par_iter()
        .map_init(Vec::new, |buf: &mut Vec<Neighbor>, &i| {
            let p = map.tree.point(i as usize);
            let n = map.payload(i).normal();
            buf.clear();
            map.tree.within_radius_unsorted(p, r * r, buf);
            let mut e = Rgb::ZERO;
            for nb in buf.iter() {
                let ph = map.payload(nb.index);
                if ph.arrives_on(n, MIN_NORMAL_COS) {
                    e += ph.flux();
                }
            }
            (p, e / (PI * r * r), n)
        })
        .collect();
    let positions: Vec<[f32; 3]> = values.iter().map(|v| v.0).collect();
    let (tree, order) = BucketKdTree::build(&positions);
    IrradianceCache {
        tree,
        values: order
            .iter()
            .map(|&i| (values[i as usize].1, values[i as usize].2))
            .collect(),
    }
}

impl PhotonMapperSettings {
    /// The specular chains these settings follow.
    pub(crate) fn chain_limits(&self) -> ChainLimits {
        ChainLimits {
            max_depth: self.max_specular_depth,
            glossy_threshold: self.glossy_threshold,
        }
    }
}
