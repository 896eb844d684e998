//! What the photon maps say at one pixel: the photons a density estimate
//! there uses, its radius and value (the viewer's gather-radius probe), and
//! the k-nearest-neighbour radius per pixel (its radius heat map).
//!
//! These are diagnostics: they reuse the estimators of the photon mapper
//! (`surface_disc_estimate` for the global map, `fixed_radius_estimate`
//! for the caustic map) so that what is shown is what is rendered.

use super::pass_maps::{PassMaps, first_diffuse_hit};
use super::settings::PhotonMapperSettings;
use crate::Rgb;
use crate::estimate::{MIN_NORMAL_COS, fixed_radius_estimate, surface_disc_estimate, surface_radius2};
use crate::photon::PhotonMap;
use crate::rng::Rng;
use crate::scene::shading_point;
use crate::scene::{Camera, Scene};
use crate::spatial::{KnnHeap, Neighbor};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// A photon found by a probe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbedPhoton {
    pub position: Vec3,
    pub flux: Rgb,
}

/// One map's answer at the probed point.
#[derive(Clone, Debug, PartialEq)]
pub struct MapProbe {
    /// The radius the estimate used here (world units): the pass's lookup
    /// radius, or for the global map less where another surface begins.
    pub radius: f32,
    /// Photons inside `radius` that arrive on the probed side of the surface
    /// (the ones the estimate sums).
    pub photons: Vec<ProbedPhoton>,
    /// Radiance towards the camera estimated from them.
    pub estimate: Rgb,
    /// Distance to the k-th nearest photon (k of the settings), `None` when
    /// the map has fewer photons.
    pub knn_radius: Option<f32>,
}

/// The probe at one pixel: the first non-specular surface seen there.
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    pub point: Vec3,
    pub normal: Vec3,
    pub global: MapProbe,
    pub caustic: MapProbe,
}

/// How a map's estimate bounds its disc.
#[derive(Clone, Copy, PartialEq)]
enum Disc {
    /// The pass's radius (the caustic map).
    Fixed,
    /// Ending where the surface does (the global map).
    Surface,
}

fn probe_map(
    map: &PhotonMap,
    p: Vec3,
    n: Vec3,
    (radius, disc): (f32, Disc),
    k: usize,
    brdf: impl Fn(Vec3) -> Rgb,
) -> MapProbe {
    let mut buf: Vec<Neighbor> = Vec::new();
    if !map.is_empty() && radius > 0.0 {
        map.tree.within_radius_unsorted(p.to_array(), radius * radius, &mut buf);
    }
    let used2 = match disc {
        Disc::Fixed => radius * radius,
        Disc::Surface => surface_radius2(map, n, radius * radius, &buf),
    };
    let photons = buf
        .iter()
        .filter(|nb| nb.dist2 <= used2 && map.payload(nb.index).arrives_on(n, MIN_NORMAL_COS))
        .map(|nb| ProbedPhoton {
            position: map.position(nb.index),
            flux: map.payload(nb.index).flux(),
        })
        .collect();
    let estimate = match disc {
        Disc::Fixed => fixed_radius_estimate(map, p, n, radius, |wi, _| brdf(wi), &mut buf),
        Disc::Surface => surface_disc_estimate(map, p, n, radius, |wi, _| brdf(wi), &mut buf).value,
    };
    let knn_radius = knn_radius(map, p, k);
    MapProbe {
        radius: used2.sqrt(),
        photons,
        estimate,
        knn_radius,
    }
}

fn knn_radius(map: &PhotonMap, p: Vec3, k: usize) -> Option<f32> {
    if k == 0 || map.len() < k {
        return None;
    }
    let mut heap = KnnHeap::new(k);
    map.tree.nearest_k(p.to_array(), k, f32::INFINITY, &mut heap);
    heap.is_full().then(|| heap.max_dist2().sqrt())
}

/// Probes the pixel at film position `film` (pixels, top-left origin) of an
/// image of `size` seen by `camera`. Mirrors and glass on the way are
/// followed (Fresnel choice from a fixed random stream, so the answer is
/// repeatable). `None` when the ray leaves the scene.
pub fn probe_pixel(
    scene: &Scene,
    camera: &Camera,
    maps: &PassMaps,
    s: &PhotonMapperSettings,
    size: (u32, u32),
    film: Vec2,
) -> Option<Probe> {
    let ray = camera.generate_ray(film, size);
    let mut rng = Rng::for_key(0x9e0b_e000, film.x.to_bits() as u64, film.y.to_bits() as u64);
    let (hit, wo) = first_diffuse_hit(scene, ray, &mut rng, s)?;
    let bsdf = scene.bsdf(&hit);
    let sp = shading_point(&hit, wo, false);
    let wo_l = sp.frame.to_local(wo);
    let brdf = |wi: Vec3| bsdf.eval(wo_l, sp.frame.to_local(wi)) * sp.bump.factor(wi);
    Some(Probe {
        point: hit.p,
        normal: sp.n_geo,
        global: probe_map(
            &maps.global,
            hit.p,
            sp.n_geo,
            (maps.global_radius, Disc::Surface),
            s.k_global,
            brdf,
        ),
        caustic: probe_map(
            &maps.caustic,
            hit.p,
            sp.n_geo,
            (maps.caustic_radius, Disc::Fixed),
            s.k_caustic,
            brdf,
        ),
    })
}

/// Per pixel (row-major, `size.0 × size.1`): the distance to the k-th
/// nearest photon of `map` at the first non-specular surface seen through
/// the pixel centre — small where photons are dense. 0 where the ray
/// escapes or the map has fewer than `k` photons.
pub fn knn_radius_image(
    scene: &Scene,
    camera: &Camera,
    map: &PhotonMap,
    s: &PhotonMapperSettings,
    k: usize,
    size: (u32, u32),
) -> Vec<f32> {
    let (w, h) = size;
    let mut out = vec![0.0f32; w as usize * h as usize];
    if map.len() < k.max(1) {
        return out;
    }
    out.par_chunks_mut(w as usize).enumerate().for_each_init(
        || KnnHeap::new(k),
        |heap, (y, row)| {
            for (x, r) in row.iter_mut().enumerate() {
                let film = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let mut rng = Rng::for_key(0x4ad1_0000, (y * w as usize + x) as u64, 0);
                let ray = camera.generate_ray(film, size);
                if let Some((hit, _)) = first_diffuse_hit(scene, ray, &mut rng, s) {
                    map.tree.nearest_k(hit.p.to_array(), k, f32::INFINITY, heap);
                    if heap.is_full() {
                        *r = heap.max_dist2().sqrt();
                    }
                }
            }
        },
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrator::{build_pass, initial_radii, trace_pass_maps};
    use crate::scene::default_scene;

    #[test]
    fn probe_matches_the_maps_and_the_radius_image() {
        let scene = Scene::build(default_scene::description());
        let s = PhotonMapperSettings::for_scene(&scene);
        let size = (64, 48);
        let traced = trace_pass_maps(&scene, &s, 1, 0);
        let radii = initial_radii(&scene, &s, 1, size, &traced);
        let maps = build_pass(&s, traced, 0, radii);
        let probe = probe_pixel(&scene, &scene.camera, &maps, &s, size, Vec2::new(32.5, 40.5)).expect("floor hit");
        assert!((probe.global.radius - maps.global_radius).abs() < 1e-6);
        // Every reported photon is within the radius, and a brute-force count
        // over the whole map finds the same number.
        let r2 = maps.global_radius * maps.global_radius;
        assert!(
            probe
                .global
                .photons
                .iter()
                .all(|p| p.position.distance_squared(probe.point) <= r2 * 1.0001)
        );
        let brute = (0..maps.global.len() as u32)
            .filter(|&i| maps.global.position(i).distance_squared(probe.point) <= r2)
            .filter(|&i| maps.global.payload(i).arrives_on(probe.normal, MIN_NORMAL_COS))
            .count();
        assert_eq!(probe.global.photons.len(), brute);
        assert!(probe.global.estimate.is_finite() && probe.global.estimate.max_element() > 0.0);
        // The heat map's value at that pixel is the probe's k-NN radius.
        let img = knn_radius_image(&scene, &scene.camera, &maps.global, &s, s.k_global, size);
        let at = img[40 * 64 + 32];
        let knn = probe.global.knn_radius.expect("enough photons");
        assert!((at - knn).abs() <= 1e-3 * knn.max(1e-6), "{at} vs {knn}");
        assert!(img.iter().all(|r| r.is_finite() && *r >= 0.0));
    }
}
