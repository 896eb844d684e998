//! The photon-map renderer (pass 2 of photon mapping), progressive.
//!
//! Per pass: trace a fresh batch of global and caustic photons (new seeds),
//! build the maps, then for each pixel sample follow the camera path
//! through ideal specular surfaces (Fresnel-sampled) to the first
//! non-specular hit `x`, where the outgoing radiance is split into
//! * **emitted** — an emitter seen directly or through the specular chain;
//! * **direct** — light sampling with shadow rays, MIS-combined with the
//!   gather rays that hit an emitter directly (multi-sample power heuristic);
//! * **caustic** — the caustic-map estimate at `x` (paths `L S+ x`);
//! * **indirect** — final gathering: BSDF-sampled gather rays, specular
//!   surfaces followed, and at the first non-specular gather hit `y` the
//!   reflected radiance from the global map, read from irradiance
//!   precomputed at a subset of the photons (Christensen 1999) for
//!   Lambertian `y`. Emitters found by gather rays through a specular chain
//!   are not counted (the caustic map holds those paths) and neither is
//!   direct emission except through MIS (direct light is counted once).
//!
//! Both estimates use a fixed radius per pass that shrinks by the
//! Knaus–Zwicker schedule (`progressive.rs`); the image is the running
//! average of the passes, so the error keeps falling instead of stalling
//! at a fixed radius's bias.

use super::path_tracer::{shading_point, spawn_origin, visible};
use super::progressive::radius2_scale;
use crate::Rgb;
use crate::estimate::MIN_NORMAL_COS;
use crate::geometry::Ray;
use crate::material::Bsdf;
use crate::photon::{MapKind, PhotonMap, PhotonSettings, TraceSettings, trace_photons};
use crate::rng::{Rng, mix64};
use crate::sampling::power_heuristic;
use crate::scene::{Camera, Light, Scene, SurfaceHit};
use crate::spatial::{BucketKdTree, KnnHeap, Neighbor};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;

/// Settings of the photon mapper. Radii in world units; `None` = automatic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhotonMapperSettings {
    /// Photons per pass (each pass traces a new batch).
    pub photons: PhotonSettings,
    /// First-pass caustic lookup radius; `None` picks it from the photon
    /// density at the visible surfaces.
    pub caustic_radius: Option<f32>,
    /// First-pass global-map lookup radius (gather hits); `None` = auto.
    pub global_radius: Option<f32>,
    /// Photons the automatic radii aim to gather in the first pass.
    pub k_caustic: usize,
    pub k_global: usize,
    /// Knaus–Zwicker α in `r²_{i+1} = r²_i (i+α)/(i+1)`.
    pub alpha: f32,
    /// Final-gather rays per camera sample.
    pub gather_rays: u32,
    /// Glossy lobes with roughness below this are followed like specular
    /// ones (sampled, no density estimate); rougher ones are treated as
    /// diffuse for photon storage and gathering.
    pub glossy_threshold: f32,
    /// Camera samples per pixel per pass.
    pub spp_per_pass: u32,
    /// Most specular bounces followed on camera and gather paths.
    pub max_specular_depth: u32,
    /// Read indirect light from irradiance precomputed at every
    /// `irradiance_stride`-th global photon (Christensen); 0 = full
    /// radiance estimate at every gather hit.
    pub irradiance_stride: u32,
    /// Index of the first pass to render: a render of passes `a..b` has
    /// their seeds and radii, so renders of disjoint ranges merge into the
    /// render of the union (`photonmap merge`).
    pub first_pass: u32,
    /// Show the global photon map itself: the raw radiance estimate at the
    /// first non-specular hit replaces direct light, caustics and final
    /// gathering (a diagnostic view; it is blotchy and biased by design).
    pub visualize_global_map: bool,
}

impl PhotonMapperSettings {
    pub fn for_scene(scene: &Scene) -> Self {
        let mut photons = PhotonSettings::for_scene(scene);
        // Per pass: progressive passes add up; smaller batches give more
        // passes (the radius shrinks faster) for the same time. Caustic
        // batches of 100k measured best over the kit scenes at 30 s
        // (sds 2.9e-3 vs 4.0e-3 with 250k, cornell-glass equal,
        // point-caustic 1.23e-3 vs 1.37e-3; docs/benchmarks.md).
        photons.global_photons /= 2;
        photons.caustic_photons /= 5;
        PhotonMapperSettings {
            photons,
            caustic_radius: None,
            global_radius: None,
            k_caustic: 40,
            k_global: 60,
            alpha: 2.0 / 3.0,
            gather_rays: 8,
            glossy_threshold: 0.1,
            spp_per_pass: 1,
            max_specular_depth: 32,
            irradiance_stride: 4,
            first_pass: 0,
            visualize_global_map: false,
        }
    }
}

/// One pass's sums per pixel, by component. They add up to the beauty image.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Components {
    /// Emitters seen directly.
    pub emitted: Rgb,
    pub direct: Rgb,
    pub caustic: Rgb,
    pub indirect: Rgb,
    /// Everything seen through at least one camera-side specular bounce
    /// (mirror and glass reflections and refractions); the four components
    /// above count only surfaces seen directly, so the five sum to beauty.
    pub specular_chain: Rgb,
}

impl Components {
    pub fn total(&self) -> Rgb {
        self.emitted + self.direct + self.caustic + self.indirect + self.specular_chain
    }
}

/// Irradiance precomputed at a subset of the global photons.
struct IrradianceCache {
    tree: BucketKdTree,
    /// Per tree point: irradiance and the surface normal it was computed for.
    values: Vec<(Rgb, Vec3)>,
}

/// Everything a pass needs: its maps and radii.
pub struct PassMaps {
    pub global: PhotonMap,
    pub caustic: PhotonMap,
    pub global_radius: f32,
    pub caustic_radius: f32,
    irradiance: Option<IrradianceCache>,
    pub traced_global: u64,
    pub traced_caustic: u64,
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
    let (global, caustic, traced_global, traced_caustic, indirect_photons) =
        trace_maps(scene, s, pass_seed(seed, pass));
    TracedMaps {
        global,
        caustic,
        traced_global,
        traced_caustic,
        indirect_photons,
    }
}

fn trace_maps(scene: &Scene, s: &PhotonMapperSettings, seed: u64) -> (PhotonMap, PhotonMap, u64, u64, u64) {
    let g = trace_photons(
        scene,
        MapKind::Global,
        &TraceSettings {
            emitted: s.photons.global_photons,
            max_bounces: s.photons.max_bounces,
            seed,
            glossy_threshold: s.glossy_threshold,
        },
    );
    let c = trace_photons(
        scene,
        MapKind::Caustic,
        &TraceSettings {
            emitted: s.photons.caustic_photons,
            max_bounces: s.photons.max_bounces,
            seed,
            glossy_threshold: s.glossy_threshold,
        },
    );
    (
        PhotonMap::build(&g.photons, g.emitted),
        PhotonMap::build(&c.photons, c.emitted),
        g.emitted,
        c.emitted,
        g.indirect_photons,
    )
}

/// First non-specular hit along a camera ray (following mirrors and glass
/// with Fresnel sampling), for radius estimation.
/// Returns the hit and the direction back along the ray.
pub(super) fn first_diffuse_hit(
    scene: &Scene,
    mut ray: Ray,
    rng: &mut Rng,
    max_depth: u32,
    glossy_threshold: f32,
) -> Option<(SurfaceHit, Vec3)> {
    for _ in 0..=max_depth {
        let hit = scene.intersect(&ray)?;
        let bsdf = scene.bsdf(&hit);
        let wo = -ray.dir;
        if !bsdf.is_specular_for(glossy_threshold) {
            return Some((hit, wo));
        }
        let sp = shading_point(&hit, wo, bsdf.is_transmissive());
        let s = bsdf.sample(sp.frame.to_local(wo), rng.uniform(), rng.uniform2())?;
        let wi = sp.frame.to_world(s.wi);
        ray = Ray::new(spawn_origin(hit.p, sp.n_geo, wi, hit.offset_scale), wi);
    }
    None
}

/// Median distance to the k-th photon around the visible surfaces: the
/// radius that gathers about k photons where the camera looks.
fn median_knn_radius(
    scene: &Scene,
    map: &PhotonMap,
    k: usize,
    size: (u32, u32),
    seed: u64,
    (max_depth, glossy_threshold): (u32, f32),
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
        if let Some((hit, _)) = first_diffuse_hit(scene, ray, &mut rng, max_depth, glossy_threshold) {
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

/// The first-pass radii: the given ones, or from the photon density of
/// pass 0's maps at the visible surfaces (`pilot`).
pub fn initial_radii(
    scene: &Scene,
    s: &PhotonMapperSettings,
    seed: u64,
    size: (u32, u32),
    pilot: &TracedMaps,
) -> (f32, f32) {
    let fallback = scene.bounds.radius().max(1e-6) * 0.02;
    let g = s
        .global_radius
        .or_else(|| {
            median_knn_radius(
                scene,
                &pilot.global,
                s.k_global,
                size,
                seed,
                (s.max_specular_depth, s.glossy_threshold),
            )
        })
        .unwrap_or(fallback);
    let c = s
        .caustic_radius
        .or_else(|| {
            median_knn_radius(
                scene,
                &pilot.caustic,
                s.k_caustic,
                size,
                seed,
                (s.max_specular_depth, s.glossy_threshold),
            )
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

/// Per-thread scratch.
pub(super) struct Scratch {
    pub(super) heap: KnnHeap,
    pub(super) buf: Vec<Neighbor>,
}

/// Photon-map density estimate at `x` with a fixed radius `r` (a range
/// query, as progressive photon mapping prescribes): `Σ f Φ / (π r²)`.
pub(super) fn fixed_radius_estimate(
    map: &PhotonMap,
    x: Vec3,
    n: Vec3,
    r: f32,
    brdf: impl Fn(Vec3) -> Rgb,
    buf: &mut Vec<Neighbor>,
) -> Rgb {
    if map.is_empty() || r <= 0.0 {
        return Rgb::ZERO;
    }
    buf.clear();
    map.tree.within_radius_unsorted(x.to_array(), r * r, buf);
    let mut l = Rgb::ZERO;
    for nb in buf.iter() {
        let p = map.payload(nb.index);
        if !p.arrives_on(n, MIN_NORMAL_COS) {
            continue;
        }
        let wi = p.wi();
        l += brdf(wi) * p.flux();
    }
    l / (PI * r * r)
}

/// Reflected radiance at a gather hit from the global map.
fn gather_radiance(
    scene: &Scene,
    maps: &PassMaps,
    hit: &SurfaceHit,
    bsdf: &Bsdf,
    wo: Vec3,
    scratch: &mut Scratch,
) -> Rgb {
    let sp = shading_point(hit, wo, false);
    let n = sp.n_geo;
    if let (Bsdf::Lambertian(l), Some(cache)) = (bsdf, &maps.irradiance) {
        let r = maps.global_radius;
        cache.tree.nearest_k(hit.p.to_array(), 4, r * r, &mut scratch.heap);
        let best = scratch
            .heap
            .as_slice_unsorted()
            .iter()
            .filter(|nb| cache.values[nb.index as usize].1.dot(n) >= MIN_NORMAL_COS)
            .min_by(|a, b| a.dist2.total_cmp(&b.dist2));
        return match best {
            Some(nb) => l.albedo / PI * cache.values[nb.index as usize].0,
            None => Rgb::ZERO,
        };
    }
    let _ = scene;
    let wo_l = sp.frame.to_local(wo);
    fixed_radius_estimate(
        &maps.global,
        hit.p,
        n,
        maps.global_radius,
        |wi| bsdf.eval(wo_l, sp.frame.to_local(wi)),
        &mut scratch.buf,
    )
}

/// Follows a gather ray to its first non-specular hit and returns the
/// reflected radiance there (emitters on the way count zero).
fn trace_gather(
    scene: &Scene,
    maps: &PassMaps,
    s: &PhotonMapperSettings,
    mut ray: Ray,
    rng: &mut Rng,
    scratch: &mut Scratch,
) -> (Rgb, Option<SurfaceHit>) {
    let mut beta = Rgb::ONE;
    for depth in 0..=s.max_specular_depth {
        let Some(hit) = scene.intersect(&ray) else {
            return (Rgb::ZERO, None);
        };
        let bsdf = scene.bsdf(&hit);
        let wo = -ray.dir;
        if !bsdf.is_specular_for(s.glossy_threshold) {
            let first = (depth == 0).then_some(hit);
            return (beta * gather_radiance(scene, maps, &hit, &bsdf, wo, scratch), first);
        }
        let sp = shading_point(&hit, wo, bsdf.is_transmissive());
        let Some(smp) = bsdf.sample(sp.frame.to_local(wo), rng.uniform(), rng.uniform2()) else {
            return (Rgb::ZERO, None);
        };
        beta *= smp.weight / (smp.eta * smp.eta);
        let wi = sp.frame.to_world(smp.wi);
        ray = Ray::new(spawn_origin(hit.p, sp.n_geo, wi, hit.offset_scale), wi);
    }
    (Rgb::ZERO, None)
}

/// Light-sampling pdf of the emitter point `hit` as seen from `p`.
fn light_pdf(scene: &Scene, p: Vec3, hit: &SurfaceHit) -> f32 {
    match hit.light.map(|l| (l, scene.lights[l as usize])) {
        Some((l, Light::Triangle { area, .. })) => {
            scene.light_sampler.pdf_triangle(l as usize, area, p, hit.p, hit.n_geo)
        }
        _ => 0.0,
    }
}

/// One camera sample: the radiance along `ray`, by component.
fn camera_sample(
    scene: &Scene,
    maps: &PassMaps,
    s: &PhotonMapperSettings,
    ray: Ray,
    rng: &mut Rng,
    scratch: &mut Scratch,
) -> Components {
    let mut c = Components::default();
    let mut beta = Rgb::ONE;
    let mut ray = ray;
    let mut via_specular = false;
    for depth in 0..=s.max_specular_depth {
        let Some(hit) = scene.intersect(&ray) else {
            break;
        };
        let wo = -ray.dir;
        via_specular = depth > 0;
        let le = beta * scene.emitted(&hit, wo);
        if via_specular {
            c.specular_chain += le;
        } else {
            c.emitted += le;
        }
        let bsdf = scene.bsdf(&hit);
        let sp = shading_point(&hit, wo, bsdf.is_transmissive());
        let wo_l = sp.frame.to_local(wo);
        if bsdf.is_specular_for(s.glossy_threshold) {
            let Some(smp) = bsdf.sample(wo_l, rng.uniform(), rng.uniform2()) else {
                break;
            };
            beta *= smp.weight / (smp.eta * smp.eta);
            let wi = sp.frame.to_world(smp.wi);
            ray = Ray::new(spawn_origin(hit.p, sp.n_geo, wi, hit.offset_scale), wi);
            continue;
        }
        if s.visualize_global_map {
            c.indirect += beta
                * fixed_radius_estimate(
                    &maps.global,
                    hit.p,
                    sp.n_geo,
                    maps.global_radius,
                    |wi| bsdf.eval(wo_l, sp.frame.to_local(wi)),
                    &mut scratch.buf,
                );
            break;
        }
        // With no gather rays (skipped), light sampling alone gets weight 1.
        let n_gather = s.gather_rays as f32;
        // Direct light: one light sample, MIS against the gather rays.
        if let Some(ls) =
            scene
                .light_sampler
                .sample_li(&scene.lights, &scene.accel, hit.p, rng.uniform(), rng.uniform2())
        {
            let wi_l = sp.frame.to_local(ls.wi);
            let f = bsdf.eval(wo_l, wi_l);
            if ls.wi.dot(sp.n_geo) > 0.0
                && f.max_element() > 0.0
                && visible(scene, hit.p, sp.n_geo, hit.offset_scale, ls.p_light, ls.n_light)
            {
                let w = if ls.is_delta {
                    1.0
                } else {
                    power_heuristic(ls.pdf, n_gather * bsdf.pdf(wo_l, wi_l))
                };
                c.direct += beta * f * wi_l.z.abs() * ls.li * (w / ls.pdf);
            }
        }
        // Caustics from the caustic map.
        if !maps.caustic.is_empty() {
            c.caustic += beta
                * fixed_radius_estimate(
                    &maps.caustic,
                    hit.p,
                    sp.n_geo,
                    maps.caustic_radius,
                    |wi| bsdf.eval(wo_l, sp.frame.to_local(wi)),
                    &mut scratch.buf,
                );
        }
        // Final gathering.
        for _ in 0..s.gather_rays {
            let Some(smp) = bsdf.sample(wo_l, rng.uniform(), rng.uniform2()) else {
                continue;
            };
            let wi = sp.frame.to_world(smp.wi);
            if wi.dot(sp.n_geo) <= 0.0 {
                continue;
            }
            let gray = Ray::new(spawn_origin(hit.p, sp.n_geo, wi, hit.offset_scale), wi);
            let (l, first) = trace_gather(scene, maps, s, gray, rng, scratch);
            let w = beta * smp.weight / n_gather;
            c.indirect += w * l;
            // A gather ray that hits an emitter directly is the BSDF half of
            // the direct-light MIS.
            if let Some(h) = first
                && h.light.is_some()
            {
                let le = scene.emitted(&h, -wi);
                if le.max_element() > 0.0 {
                    let mis = power_heuristic(n_gather * smp.pdf, light_pdf(scene, hit.p, &h));
                    c.direct += w * le * mis;
                }
            }
        }
        break;
    }
    if via_specular {
        c.specular_chain += c.direct + c.caustic + c.indirect;
        (c.direct, c.caustic, c.indirect) = (Rgb::ZERO, Rgb::ZERO, Rgb::ZERO);
    }
    for v in [
        &mut c.emitted,
        &mut c.direct,
        &mut c.caustic,
        &mut c.indirect,
        &mut c.specular_chain,
    ] {
        if !v.is_finite() {
            super::note_nonfinite();
            *v = Rgb::ZERO;
        }
    }
    c
}

/// Renders one pass of the photon mapper: per-pixel component sums of
/// `spp_per_pass` samples. `None` when `stop()` turns true midway.
#[allow(clippy::too_many_arguments)]
pub fn render_pm_pass(
    scene: &Scene,
    camera: &Camera,
    maps: &PassMaps,
    s: &PhotonMapperSettings,
    size: (u32, u32),
    seed: u64,
    pass: u32,
    stop: &(dyn Fn() -> bool + Sync),
) -> Option<Vec<Components>> {
    let (w, h) = size;
    let mut sums = vec![Components::default(); w as usize * h as usize];
    let stopped = std::sync::atomic::AtomicBool::new(false);
    sums.par_chunks_mut(w as usize).enumerate().for_each_init(
        || Scratch {
            heap: KnnHeap::new(4),
            buf: Vec::new(),
        },
        |scratch, (y, row)| {
            if stopped.load(std::sync::atomic::Ordering::Relaxed) || stop() {
                stopped.store(true, std::sync::atomic::Ordering::Relaxed);
                return;
            }
            for (x, sum) in row.iter_mut().enumerate() {
                let pixel = y as u64 * w as u64 + x as u64;
                for k in 0..s.spp_per_pass {
                    let sample = pass as u64 * s.spp_per_pass as u64 + k as u64;
                    let mut rng = Rng::for_key(seed ^ 0x0970_0000, pixel, sample);
                    let film = Vec2::new(x as f32, y as f32) + rng.uniform2();
                    let ray = camera.generate_ray(film, size);
                    let c = camera_sample(scene, maps, s, ray, &mut rng, scratch);
                    sum.emitted += c.emitted;
                    sum.direct += c.direct;
                    sum.caustic += c.caustic;
                    sum.indirect += c.indirect;
                    sum.specular_chain += c.specular_chain;
                }
            }
        },
    );
    (!stopped.load(std::sync::atomic::Ordering::Relaxed)).then_some(sums)
}
