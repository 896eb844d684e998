//! The photon-map renderer's camera pass (pass 2 of photon mapping).
//!
//! With a pass's maps (`pass_maps.rs`), for each pixel sample follow the camera path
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

use super::components::Components;
use super::direct::{bsdf_hit_weight, environment_radiance, sample_light};
use super::image_pass::{RowsDone, each_lane, render_image};
use super::pass_maps::PassMaps;
use super::settings::PhotonMapperSettings;
use super::specular_chain::{self, ChainEnd};
use crate::Rgb;
use crate::estimate::{fixed_radius_estimate, surface_disc_estimate};
use crate::geometry::Ray;
use crate::material::Bsdf;
use crate::rng::Rng;
use crate::scene::{Camera, Scene, ShadedHit};
use crate::spatial::Neighbor;
use std::cell::Cell;
use std::f32::consts::PI;

/// Per-thread scratch of the density estimates.
pub(super) struct Scratch {
    pub(super) buf: Vec<Neighbor>,
}

impl Scratch {
    pub(super) fn new() -> Scratch {
        Scratch { buf: Vec::new() }
    }
}

/// `beta ×` the estimate of `map` with radius `r` at the diffuse hit `at`.
pub(super) fn map_estimate(
    map: &crate::photon::PhotonMap,
    r: f32,
    at: &ShadedHit,
    beta: Rgb,
    buf: &mut Vec<Neighbor>,
) -> Rgb {
    beta * fixed_radius_estimate(map, at.hit.p, at.sp.n_geo, r, |wi, _| at.eval_photon(wi), buf)
}

/// Reflected radiance at a gather hit from the global map: the irradiance
/// read through the pass's cache for Lambertian surfaces, else the full
/// estimate.
fn gather_radiance(maps: &PassMaps, at: &ShadedHit, scratch: &mut Scratch) -> Rgb {
    let n = at.sp.n_geo;
    if let Bsdf::Lambertian(l) = &at.bsdf {
        return l.albedo / PI * maps.irradiance_at(at.hit.p, n, &mut scratch.buf);
    }
    surface_disc_estimate(
        &maps.global,
        at.hit.p,
        n,
        maps.global_radius,
        |wi, _| at.eval_photon(wi),
        &mut scratch.buf,
    )
    .value
}

/// A gather ray that hits a surface nearer than this many global radii
/// (straight, no specular surface between) does not read the global map
/// there: it is traced one bounce further ([`Level::Secondary`]). Jensen's
/// remedy for the kernel's bias at short range (*Realistic Image
/// Synthesis Using Photon Mapping*, §9.3.2): where the gather hit lies
/// within a disc's reach of `x`'s own surface — corners, contact with
/// small objects — the disc at the hit straddles geometry (the ground
/// under a pebble holds no photons, the wall beside a floor's edge holds
/// others), and that blur is seen from `x` at full weight. Farther hits
/// see it spread over many gather rays.
const SHORT_GATHER_RADII: f32 = 2.0;

/// Which shading a diffuse surface gets: at the camera path's first diffuse
/// surface the full estimate, whose short gather rays go one bounce
/// further; at such a secondary surface the same estimate with one gather
/// ray that always reads the map.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Level {
    Primary,
    Secondary,
}

/// One gather ray from `x` (reached with throughput `beta`): the indirect
/// light it brings from the global map, and, when it hits an emitter
/// directly, that emitter's share of the direct-light MIS.
fn gather(
    scene: &Scene,
    maps: &PassMaps,
    s: &PhotonMapperSettings,
    (x, beta, level): (&ShadedHit, Rgb, Level),
    rng: &mut Rng,
    scratch: &mut Scratch,
) -> Option<(Rgb, Rgb)> {
    let smp = x.sample(rng.uniform(), rng.uniform2())?;
    let wi = smp.wi;
    if wi.dot(x.sp.n_geo) <= 0.0 {
        return None;
    }
    let n_gather = s.gather_rays as f32;
    let w = beta * smp.weight / n_gather;
    // The environment seen directly is the BSDF half of the direct-light
    // MIS, like an emitter hit; through a chain it is the caustic map's.
    let mut sky = Rgb::ZERO;
    let on_escape = |dir, _, depth| {
        if depth == 0 {
            sky = w * environment_radiance(scene, dir, Some(smp.pdf), n_gather);
        }
    };
    let end = specular_chain::follow_to_sky(scene, x.spawn(wi), rng, s.chain_limits(), |_, _, _| {}, on_escape);
    let Some(ChainEnd { at, beta: chain, depth }) = end else {
        return Some((Rgb::ZERO, sky));
    };
    let short = SHORT_GATHER_RADII * maps.global_radius;
    let indirect = if level == Level::Primary && depth == 0 && at.hit.p.distance_squared(x.hit.p) < short * short {
        let one = PhotonMapperSettings { gather_rays: 1, ..*s };
        shade_diffuse(scene, maps, &one, &at, w * chain, Level::Secondary, rng, scratch).reflected()
    } else {
        w * (chain * gather_radiance(maps, &at, scratch))
    };
    // Emitters reached through a specular chain are the caustic map's;
    // one hit directly is the BSDF half of the direct-light MIS.
    let mut direct = Rgb::ZERO;
    if depth == 0 && at.hit.light.is_some() {
        let le = scene.emitted(&at.hit, -wi);
        if le.max_element() > 0.0 {
            direct = w * le * bsdf_hit_weight(scene, x.hit.p, &at.hit, n_gather, smp.pdf);
        }
    }
    Some((indirect, direct))
}

/// The radiance leaving the first diffuse surface `x` seen through a chain
/// of throughput `beta`: direct light, caustics and final gathering.
#[allow(clippy::too_many_arguments)]
fn shade_diffuse(
    scene: &Scene,
    maps: &PassMaps,
    s: &PhotonMapperSettings,
    x: &ShadedHit,
    beta: Rgb,
    level: Level,
    rng: &mut Rng,
    scratch: &mut Scratch,
) -> Components {
    let mut c = Components::default();
    if s.visualize_global_map {
        let (p, n, r) = (x.hit.p, x.sp.n_geo, maps.global_radius);
        c.indirect =
            beta * surface_disc_estimate(&maps.global, p, n, r, |wi, _| x.eval_photon(wi), &mut scratch.buf).value;
        return c;
    }
    // With no gather rays (skipped), light sampling alone gets weight 1.
    let n_gather = s.gather_rays as f32;
    c.direct = sample_light(scene, x, beta, n_gather, rng);
    if !maps.caustic.is_empty() {
        c.caustic = map_estimate(&maps.caustic, maps.caustic_radius, x, beta, &mut scratch.buf);
    }
    for _ in 0..s.gather_rays {
        if let Some((indirect, direct)) = gather(scene, maps, s, (x, beta, level), rng, scratch) {
            c.indirect += indirect;
            c.direct += direct;
        }
    }
    c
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
    // Light seen directly (depth 0) and through mirrors and glass.
    let (seen, through_chain) = (Cell::new(Rgb::ZERO), Cell::new(Rgb::ZERO));
    let add = |le: Rgb, depth: u32| {
        let sum = if depth > 0 { &through_chain } else { &seen };
        sum.set(sum.get() + le);
    };
    let on_hit = |at: &ShadedHit, beta: Rgb, depth| {
        let unlit = scene.unlit(&at.hit).unwrap_or(Rgb::ZERO);
        add(beta * (scene.emitted(&at.hit, at.wo) + unlit), depth)
    };
    let on_escape = |dir, beta: Rgb, depth| add(beta * environment_radiance(scene, dir, None, 1.0), depth);
    let end = specular_chain::follow_to_sky(scene, ray, rng, s.camera_chain_limits(), on_hit, on_escape);
    (c.emitted, c.specular_chain) = (seen.get(), through_chain.get());
    if let Some(ChainEnd { at, beta, depth }) = end {
        let lit = shade_diffuse(scene, maps, s, &at, beta, Level::Primary, rng, scratch);
        if depth > 0 {
            c.specular_chain += lit.reflected();
        } else {
            (c.direct, c.caustic, c.indirect) = (lit.direct, lit.caustic, lit.indirect);
        }
    }
    c.zero_nonfinite();
    c
}

/// Renders one pass of the photon mapper with `maps` seen by `camera`:
/// per-pixel component sums of `spp_per_pass` samples (pass `pass`'s
/// sample indices). `None` when `stop()` turns true midway.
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
    rows: RowsDone<Components>,
) -> Option<Vec<Components>> {
    let spp = s.spp_per_pass as u64;
    let samples = pass as u64 * spp..(pass as u64 + 1) * spp;
    render_image(
        camera,
        size,
        seed ^ 0x0970_0000,
        samples,
        stop,
        rows,
        Scratch::new,
        |scratch, rays, rngs| each_lane(rays, rngs, |ray, rng| camera_sample(scene, maps, s, ray, rng, scratch)),
    )
}
