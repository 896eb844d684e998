//! A photon-mapping pass's photons: tracing its global and caustic batches
//! (seeded per pass, so any pass range is reproducible), the first pass's
//! automatic radii, the radii of later passes by the shrinking schedule,
//! and Christensen's irradiance precomputed at a subset of the global
//! photons.

use super::progressive::radius2_scale;
use super::settings::PhotonMapperSettings;
use super::specular_chain::{self, ChainLimits};
use crate::Rgb;
use crate::estimate::{MIN_NORMAL_COS, surface_disc_estimate};
use crate::geometry::Ray;
use crate::photon::{
    LightPaths, LightVertices, MapKind, PhotonMap, TraceSettings, trace_light_paths, trace_light_vertices,
    trace_photons,
};
use crate::rng::{Rng, mix64};
use crate::scene::{Scene, SurfaceHit};
use crate::spatial::{BucketKdTree, KnnHeap, Neighbor};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// Irradiance precomputed at a subset of the global photons.
pub(crate) struct IrradianceCache {
    pub tree: BucketKdTree,
    /// Per tree point: the surface normal its irradiance was computed for.
    /// Apart from the irradiance: a lookup reads the normal of every
    /// candidate nearer than the best so far and one irradiance, and the
    /// normals' first read was a third of the lookup's time (a cache miss).
    pub normals: Vec<Vec3>,
    /// Per tree point: the irradiance.
    pub irradiance: Vec<Rgb>,
}

/// A pass keeps its irradiance cache only while the median cache point's
/// disc holds at least this many photons (≈ 4 cache points per disc at
/// stride 4). Christensen's cache assumes dense discs (his k-nearest
/// estimate gathers ~50 photons); under progressive shrinking the photons
/// per disc fall as `r²` (cornell-diffuse: 60 in pass 0, ≈ 5 by pass 2000),
/// and a gather hit whose disc holds no cache point read zero: the image
/// darkened as passes went on and pm's error *rose* after 120 s. Measured
/// on a uniform Poisson field (a simulation; the tests below check the
/// fix), the nearest cache point within `r` (the point itself counted, as
/// Christensen does) has a mean within 1% of the field's from 30 photons a
/// disc up, while reading zero where none is near made it 16% low at 4
/// photons a disc and 38% low at 2; falling back to the estimate at the
/// gather hit alone still left up to +3% at 4–15 photons. Below the
/// threshold every gather hit reads the map directly, which costs little
/// there: the discs are nearly empty.
pub(crate) const MIN_PHOTONS_PER_CACHED_DISC: usize = 16;

impl IrradianceCache {
    /// The irradiance of the nearest cache point within `r` of `p` whose
    /// normal faces within [`MIN_NORMAL_COS`] of `n`.
    fn nearest(&self, p: Vec3, n: Vec3, r: f32) -> Option<Rgb> {
        let faces = |i: u32| self.normals[i as usize].dot(n) >= MIN_NORMAL_COS;
        self.tree
            .nearest_where(p.to_array(), r * r, faces)
            .map(|nb| self.irradiance[nb.index as usize])
    }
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
    /// ptlc's light vertices (none for the other methods).
    pub light_vertices: LightVertices,
    /// vcm's light paths (none for the other methods); they merge with
    /// `global_radius`.
    pub light_paths: LightPaths,
}

impl PassMaps {
    /// Bytes held by the two maps and the light vertices.
    pub fn memory_bytes(&self) -> usize {
        self.global.memory_bytes()
            + self.caustic.memory_bytes()
            + self.light_vertices.memory_bytes()
            + self.light_paths.memory_bytes()
    }

    /// Irradiance arriving at `p` (normal `n`) from the global map with the
    /// pass's radius: the nearest cached value (Christensen), or where no
    /// cache point is near (or the pass has no cache) the estimate at `p`
    /// itself — never the zero of an empty lookup.
    pub(crate) fn irradiance_at(&self, p: Vec3, n: Vec3, buf: &mut Vec<Neighbor>) -> Rgb {
        let r = self.global_radius;
        let cached = self.irradiance.as_ref().and_then(|c| c.nearest(p, n, r));
        cached.unwrap_or_else(|| surface_disc_estimate(&self.global, p, n, r, |_, _| Rgb::ONE, buf).value)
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
    light_vertices: LightVertices,
    light_paths: LightPaths,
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
        light_vertices: match s.photons.whole_light_paths {
            false => trace_light_vertices(scene, s.photons.light_vertex_paths, seed),
            true => LightVertices::default(),
        },
        light_paths: match s.photons.whole_light_paths {
            true => trace_light_paths(scene, s.photons.light_vertex_paths, s.photons.max_bounces, seed),
            false => LightPaths::default(),
        },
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
    let end = specular_chain::follow(scene, ray, rng, s.camera_chain_limits(), |_, _, _| {})?;
    Some((end.at.hit, end.at.wo))
}

/// How the first-pass radius summarises the k-th-photon distances measured
/// at the visible surfaces.
#[derive(Clone, Copy, Debug, PartialEq)]
enum RadiusSummary {
    /// Their median: the radius that gathers about k photons where the
    /// camera looks (the global map, which lights everything).
    Median,
    /// Their median weighted by photon density (`1/r²`): the radius that
    /// gathers about k photons where the map's light is — for a caustic
    /// that covers a small part of the image, not the sparse fringe around
    /// it that most of the visible surfaces see. Measured with pm at 64
    /// passes against the references: the first caustic radius
    /// fell 2–8× (cornell-glass 0.087 → 0.049, sds 0.116 → 0.033,
    /// point-caustic 0.071 → 0.009) and relMSE with it (1.70e-3 → 1.03e-3,
    /// 2.66e-3 → 0.84e-3, 1.09e-3 → 1.01e-3); on the scale scene the plain
    /// median (0.17) spread the sun's caustic over the ground.
    DensityWeighted,
}

/// Distance to the k-th photon around the visible surfaces, summarised by
/// `summary`.
fn visible_knn_radius(
    scene: &Scene,
    tree: &BucketKdTree,
    (k, summary): (usize, RadiusSummary),
    size: (u32, u32),
    seed: u64,
    s: &PhotonMapperSettings,
) -> Option<f32> {
    if tree.len() < k {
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
            tree.nearest_k(hit.p.to_array(), k, limit * limit, &mut heap);
            if heap.is_full() {
                radii.push(heap.max_dist2().sqrt());
            }
        }
    }
    if radii.len() < 20 {
        return None;
    }
    radii.sort_by(f32::total_cmp);
    match summary {
        RadiusSummary::Median => Some(radii[radii.len() / 2]),
        RadiusSummary::DensityWeighted => weighted_median(&radii, |r| 1.0 / (r * r).max(f32::MIN_POSITIVE)),
    }
}

/// The median of `sorted` (ascending) with each value weighted by
/// `weight(value)`.
fn weighted_median(sorted: &[f32], weight: impl Fn(f32) -> f32) -> Option<f32> {
    let total: f64 = sorted.iter().map(|&r| weight(r) as f64).sum();
    let mut acc = 0.0;
    sorted.iter().copied().find(|&r| {
        acc += weight(r) as f64;
        acc >= 0.5 * total
    })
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
    let auto = |map: &PhotonMap, k| visible_knn_radius(scene, &map.tree, k, size, seed, s);
    // vcm merges with its light paths' vertices, as pm gathers from the global map.
    let g = s
        .global_radius
        .or_else(|| match pilot.light_paths.is_empty() {
            true => auto(&pilot.global, (s.k_global, RadiusSummary::Median)),
            false => visible_knn_radius(
                scene,
                &pilot.light_paths.tree,
                (s.k_global, RadiusSummary::Median),
                size,
                seed,
                s,
            ),
        })
        .unwrap_or(fallback);
    let c = s
        .caustic_radius
        .or_else(|| match s.caustic_radius_at_photons {
            true => median_photon_knn_radius(&pilot.caustic, s.k_caustic),
            false => auto(&pilot.caustic, (s.k_caustic, RadiusSummary::DensityWeighted)),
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
        light_vertices,
        light_paths,
        ..
    } = traced;
    let scale = radius2_scale(pass, s.alpha).sqrt();
    let (global_radius, caustic_radius) = (radii.0 * scale, radii.1 * scale);
    let irradiance = (s.irradiance_stride > 0 && !global.is_empty())
        .then(|| irradiance_cache(&global, global_radius, s.irradiance_stride))
        .flatten();
    PassMaps {
        global,
        caustic,
        global_radius,
        caustic_radius,
        irradiance,
        traced_global,
        traced_caustic,
        light_vertices,
        light_paths,
    }
}

/// How many of a cache's points are estimated first to decide whether the
/// cache is kept: late passes (discs of few photons) drop it, and computing
/// every point's estimate only to drop it cost ~5 % of such a pass.
const CACHE_DECISION_SAMPLE: usize = 1024;

/// The most photons a cache point's disc gathers: where photons crowd
/// (the inside of a lamp shade holds most of a point light's photons,
/// many times over) the disc shrinks to the distance of this many, as
/// Jensen's k-nearest estimate does. Without the cap the pass's radius,
/// sized for the surfaces the camera sees, gathered thousands of photons
/// per point there: 29 s of photon work a pass on such a room
/// (`scripts/hard_indirect.py`'s lamp-shade) instead of a fraction of a
/// second. The kit scenes' discs hold ≈ 60 photons in pass 0, far below.
const MAX_CACHED_DISC_PHOTONS: usize = 256;

/// The radius of the cache point at `p`'s disc: `r`, or the distance to
/// its [`MAX_CACHED_DISC_PHOTONS`]-th photon where that is nearer.
fn cached_disc_radius(map: &PhotonMap, p: [f32; 3], r: f32, heap: &mut KnnHeap) -> f32 {
    map.tree.nearest_k(p, MAX_CACHED_DISC_PHOTONS, r * r, heap);
    if heap.is_full() { heap.max_dist2().sqrt() } else { r }
}

/// Irradiance `E = Σ Φ_p / (π r_c²)` over photons within the surface disc
/// (`estimate::surface_disc_estimate`: `r`, or less where another surface
/// begins) arriving on the front of the surface, at every `stride`-th
/// photon; `None` when the median disc holds fewer than
/// [`MIN_PHOTONS_PER_CACHED_DISC`] photons — judged on an evenly strided
/// sample of [`CACHE_DECISION_SAMPLE`] points first, then on all.
fn irradiance_cache(map: &PhotonMap, r: f32, stride: u32) -> Option<IrradianceCache> {
    let idx: Vec<u32> = (0..map.len() as u32).step_by(stride as usize).collect();
    let estimates = |points: &[u32]| -> Vec<([f32; 3], Rgb, Vec3, usize)> {
        points
            .par_iter()
            .map_init(
                || (Vec::new(), KnnHeap::new(MAX_CACHED_DISC_PHOTONS)),
                |(buf, heap): &mut (Vec<Neighbor>, KnnHeap), &i| {
                    let p = map.tree.point(i as usize);
                    let n = map.payload(i).normal();
                    let r = cached_disc_radius(map, p, r, heap);
                    let e = surface_disc_estimate(map, Vec3::from_array(p), n, r, |_, _| Rgb::ONE, buf);
                    (p, e.value, n, e.photons)
                },
            )
            .collect()
    };
    let dense_enough = |values: &[([f32; 3], Rgb, Vec3, usize)]| {
        let mut counts: Vec<usize> = values.iter().map(|v| v.3).collect();
        !counts.is_empty() && *counts.select_nth_unstable(values.len() / 2).1 >= MIN_PHOTONS_PER_CACHED_DISC
    };
    if idx.len() > 2 * CACHE_DECISION_SAMPLE {
        let sample: Vec<u32> = idx.iter().step_by(idx.len() / CACHE_DECISION_SAMPLE).copied().collect();
        if !dense_enough(&estimates(&sample)) {
            return None;
        }
    }
    let values = estimates(&idx);
    if !dense_enough(&values) {
        return None;
    }
    let positions: Vec<[f32; 3]> = values.iter().map(|v| v.0).collect();
    let (tree, order) = BucketKdTree::build(&positions);
    Some(IrradianceCache {
        tree,
        normals: order.iter().map(|&i| values[i as usize].2).collect(),
        irradiance: order.iter().map(|&i| values[i as usize].1).collect(),
    })
}

impl PhotonMapperSettings {
    /// The specular chains these settings follow from a surface (gather
    /// rays).
    pub(crate) fn chain_limits(&self) -> ChainLimits {
        ChainLimits {
            max_depth: self.max_specular_depth,
            glossy_threshold: self.glossy_threshold,
            from_camera: false,
        }
    }

    /// [`Self::chain_limits`] for a chain that starts at the camera.
    pub(crate) fn camera_chain_limits(&self) -> ChainLimits {
        ChainLimits {
            from_camera: true,
            ..self.chain_limits()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::photon::Photon;
    use crate::rng::Rng;
    use std::f32::consts::PI;

    /// The weighted median is the value where half the weight lies below:
    /// with weights 1/r² one dense sample outweighs many sparse ones.
    #[test]
    fn the_density_weighted_median_follows_the_dense_samples() {
        let sorted = [0.01, 0.1, 0.1, 0.1, 0.1];
        assert_eq!(weighted_median(&sorted, |_| 1.0), Some(0.1));
        assert_eq!(weighted_median(&sorted, |r| 1.0 / (r * r)), Some(0.01));
        assert_eq!(weighted_median(&[0.5, 1.0, 2.0], |_| 1.0), Some(1.0));
        assert_eq!(weighted_median(&[], |_| 1.0), None);
    }

    /// Photons of flux 1 spread uniformly over the square [0, side]² of the
    /// plane z = 0, lit from above: irradiance `count / side²` everywhere.
    fn uniform_field(count: usize, side: f32, seed: u64) -> PhotonMap {
        let mut rng = Rng::for_key(seed, 1, 0);
        let photons: Vec<Photon> = (0..count)
            .map(|_| {
                let p = Vec3::new(rng.uniform() * side, rng.uniform() * side, 0.0);
                Photon::new(p, Vec3::Z, Vec3::Z, Rgb::ONE)
            })
            .collect();
        PhotonMap::build(&photons, count as u64)
    }

    /// The mean over random points of the irradiance a gather hit reads,
    /// relative to the field's, with `per_disc` photons expected per disc.
    fn relative_mean_read(per_disc: f32, stride: u32) -> f32 {
        let (count, side) = (200_000, 400.0f32);
        let r = (per_disc * side * side / (count as f32 * PI)).sqrt();
        let maps = PassMaps {
            global: uniform_field(count, side, 7),
            caustic: PhotonMap::default(),
            global_radius: r,
            caustic_radius: r,
            irradiance: None,
            traced_global: count as u64,
            traced_caustic: 0,
            light_vertices: LightVertices::default(),
            light_paths: LightPaths::default(),
        };
        let maps = PassMaps {
            irradiance: (stride > 0)
                .then(|| irradiance_cache(&maps.global, r, stride))
                .flatten(),
            ..maps
        };
        let (mut buf, mut rng) = (Vec::new(), Rng::for_key(3, 2, 0));
        let queries = 40_000;
        let inner = side - 4.0 * r;
        let sum: f64 = (0..queries)
            .map(|_| {
                let p = Vec3::new(2.0 * r + rng.uniform() * inner, 2.0 * r + rng.uniform() * inner, 0.0);
                maps.irradiance_at(p, Vec3::Z, &mut buf).x as f64
            })
            .sum();
        (sum / queries as f64 * (side * side) as f64 / count as f64) as f32
    }

    #[test]
    fn gather_hits_read_the_fields_irradiance_from_dense_to_nearly_empty_discs() {
        // Noise: 4·10⁴ reads of discs holding n photons, ≈ 1/√(4·10⁴·n)
        // relative, plus the field's own 1/√(2·10⁵): ≤ 0.6% at n = 2.
        // The tolerance (2%) is over 3σ there; reading zero where no cache
        // point is near was 16% low at 4 photons and 38% low at 2.
        for per_disc in [60.0, 30.0, 5.0, 2.0] {
            for stride in [0, 4] {
                let m = relative_mean_read(per_disc, stride);
                assert!(
                    (m - 1.0).abs() < 0.02,
                    "{per_disc} photons a disc, stride {stride}: {m}"
                );
            }
        }
    }

    #[test]
    fn a_pass_drops_its_cache_when_discs_hold_few_photons() {
        let map = uniform_field(20_000, 100.0, 1);
        let r_for = |n: f32| (n * 100.0 * 100.0 / (20_000.0 * PI)).sqrt();
        assert!(irradiance_cache(&map, r_for(60.0), 4).is_some());
        assert!(irradiance_cache(&map, r_for(8.0), 4).is_none());
        // Past 2 × CACHE_DECISION_SAMPLE points the sample decides first:
        // the same answers.
        let map = uniform_field(40_000, 100.0, 2);
        let r_for = |n: f32| (n * 100.0 * 100.0 / (40_000.0 * PI)).sqrt();
        const { assert!(40_000 / 4 > 2 * CACHE_DECISION_SAMPLE) };
        assert!(irradiance_cache(&map, r_for(60.0), 4).is_some());
        assert!(irradiance_cache(&map, r_for(8.0), 4).is_none());
    }
}
