//! Pass 1 of photon mapping: emission from the lights and random walks
//! through the scene, storing photons on non-specular surfaces.
//!
//! * **Global map** (`L [S|D]* D`): photons emitted by each light's own
//!   distribution, stored at every non-specular hit (first hits included).
//! * **Caustic map** (`L S+ D`): photons *aimed* at the specular objects —
//!   emitted only into the cones (discs, for directional lights) that cover
//!   the specular objects' bounding spheres, Jensen's projection maps in
//!   their analytic form — and stored at the first non-specular hit after
//!   at least one specular bounce. The flux divides by the aimed direction
//!   density, so the estimate stays unbiased while no photon is spent on
//!   directions that cannot start a caustic.
//!
//! Flux: `Φ = L_e cos θ / (N · p_light · p(x) · p(ω))` at emission,
//! `Φ ← Φ · f |cos θ| / p(ω)` per bounce, then Russian roulette with
//! `q = max(Φ_new) / max(Φ_old)` (capped at 1), dividing by `q`: the
//! photon's largest channel never grows and stays constant while it lives,
//! except through absorbing glass, where it falls by the Beer–Lambert
//! transmittance of its way inside (`Scene::volume_transmittance`).
//! Refraction leaves flux unchanged (no η² factor: flux, not radiance).

use super::record::Photon;
use crate::Rgb;
use crate::geometry::{Frame, Ray};
use crate::rng::Rng;
use crate::sampling::{
    UNIFORM_SPHERE_PDF, concentric_disc, cosine_hemisphere, cosine_hemisphere_pdf, uniform_cone, uniform_cone_pdf,
    uniform_sphere, uniform_triangle,
};
use crate::scene::{Light, Scene, Sphere, SurfaceHit, shading_point, spawn_origin, spawn_ray};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;

/// Photon paths traced per parallel work item. The photons do not depend
/// on it (each path draws from its own index's stream, and the items'
/// photons are joined in path order), so it is sized for balance: the
/// last items to finish leave the other threads idle for up to one
/// item's time. At 4096 two threads were busy 96–97 % of a 200 000-path
/// trace on cornell-glass, at 1024 98–100 % (docs/performance.md,
/// "Photon tracing"); cornell-glass's pm pass of 125 000 global paths makes
/// 122 items, work for 16 threads.
const CHUNK: usize = 1024;

/// Which map a photon walk is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapKind {
    Global,
    Caustic,
}

/// Settings for tracing one map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceSettings {
    /// Photon paths emitted (not stored photons).
    pub emitted: u64,
    pub max_bounces: u32,
    pub seed: u64,
    /// Glossy lobes with roughness below this are treated as specular
    /// (see `Bsdf::is_specular_for`); 0 = only ideal specular ones.
    pub glossy_threshold: f32,
}

/// What tracing produced, with bookkeeping for tests and stats.
#[derive(Clone, Debug, Default)]
pub struct TraceOutput {
    pub photons: Vec<Photon>,
    pub emitted: u64,
    /// Sum of the flux of photons stored at their first hit (direct light):
    /// in a closed scene it equals the emitted power.
    pub direct_flux: Rgb,
    /// Caustic photons that hit a non-specular surface first (discarded).
    pub caustic_misses: u64,
    /// Photons whose flux grew through a bounce (must stay 0).
    pub flux_increases: u64,
    /// Photons stored after at least one non-specular bounce: zero means
    /// the scene has no indirect diffuse light (final gathering can go).
    pub indirect_photons: u64,
}

/// One emitted photon: origin, direction and flux (already divided by N).
#[derive(Clone, Copy, Debug)]
pub(super) struct Emission {
    pub origin: Vec3,
    /// Normal to offset the origin along (zero for punctual lights).
    pub n: Vec3,
    pub dir: Vec3,
    pub flux: Rgb,
    /// `p(x₀) p(ω₀) / cos θ₀` including the light's pmf (∞ for delta
    /// lights): what [`caustic_emission_density`] computes for the path.
    density: f32,
}

/// Directions towards the specular objects from `x`: cones about each
/// bounding sphere, chosen in proportion to solid angle. Computed from the
/// spheres on every use rather than collected: it runs once per caustic
/// photon emitted and once per emitter hit of ptc's caustic paths, and a
/// few square roots per sphere cost less than an allocation.
#[derive(Clone, Copy)]
struct AimCones<'a> {
    x: Vec3,
    spheres: &'a [Sphere],
    /// Sum of the cones' solid angles.
    total: f32,
}

/// One cone: axis, cosine of its half-angle, solid angle.
type Cone = (Vec3, f32, f32);

impl<'a> AimCones<'a> {
    /// `None` if `x` is inside a sphere (then the caller emits unaimed).
    fn new(x: Vec3, spheres: &'a [Sphere]) -> Option<AimCones<'a>> {
        if spheres
            .iter()
            .any(|s| (s.center - x).length_squared() <= s.radius * s.radius)
        {
            return None;
        }
        let mut cones = AimCones { x, spheres, total: 0.0 };
        cones.total = cones.iter().map(|c| c.2).sum();
        Some(cones)
    }

    fn iter(&self) -> impl Iterator<Item = Cone> + '_ {
        self.spheres.iter().map(|s| {
            let d = s.center - self.x;
            let dist2 = d.length_squared();
            let cos_max = (1.0 - s.radius * s.radius / dist2).max(0.0).sqrt();
            (d / dist2.sqrt(), cos_max, 2.0 * PI * (1.0 - cos_max))
        })
    }

    /// Samples a direction from the cone mixture; returns it with its density.
    fn sample(&self, u_pick: f32, u: Vec2) -> Option<(Vec3, f32)> {
        if self.total.is_nan() || self.total <= 0.0 {
            return None;
        }
        let mut acc = 0.0;
        let mut picked = None;
        for c in self.iter() {
            acc += c.2 / self.total;
            picked = Some(c);
            if u_pick < acc {
                break;
            }
        }
        let (axis, cos_max, _) = picked?;
        let dir = Frame::from_normal(axis)
            .to_world(uniform_cone(u, cos_max))
            .try_normalize()?;
        let pdf = self.pdf(dir);
        (pdf > 0.0).then_some((dir, pdf))
    }

    /// Density of the cone mixture at `dir`: every cone containing it
    /// contributes.
    fn pdf(&self, dir: Vec3) -> f32 {
        self.iter()
            .filter(|c| dir.dot(c.0) >= c.1)
            .map(|c| (c.2 / self.total) * uniform_cone_pdf(c.1))
            .sum()
    }
}

/// Density of a caustic photon's direction `dir` from `x` on an area light
/// of normal `n`: the aimed cones, or the cosine lobe when `x` is inside a
/// specular object's bounding sphere.
fn aimed_direction_pdf(spheres: &[Sphere], x: Vec3, n: Vec3, dir: Vec3) -> f32 {
    match AimCones::new(x, spheres) {
        Some(c) => c.pdf(dir),
        None => cosine_hemisphere_pdf(dir.dot(n)),
    }
}

/// The density, per unit area and projected solid angle, with which the
/// caustic tracer emits a photon from `x` (normal `n`) on light `light`
/// in direction `dir`: `pmf · p(x) · p(ω) / cos θ`; ∞ for delta lights
/// (no other technique samples their paths), 0 for a direction it never
/// emits. The path tracer's MIS weight of a caustic path it finds needs
/// this, and must compute it as the tracer does.
pub fn caustic_emission_density(scene: &Scene, light: usize, x: Vec3, n: Vec3, dir: Vec3) -> f32 {
    match scene.lights[light] {
        Light::Triangle { area, .. } => {
            let cos = dir.dot(n);
            if cos <= 0.0 {
                return 0.0;
            }
            let pdf_dir = aimed_direction_pdf(&scene.specular_bounds, x, n, dir);
            scene.light_sampler.pmf(light) * pdf_dir / (area * cos)
        }
        _ => f32::INFINITY,
    }
}

/// A photon from a light chosen by power, with the light's index.
pub(super) fn emit(scene: &Scene, kind: MapKind, n_emitted: u64, rng: &mut Rng) -> Option<(usize, Emission)> {
    let (li, pmf, _) = scene.light_sampler.choose(rng.uniform())?;
    let e = EmitFrom {
        scene,
        scale: 1.0 / (n_emitted as f32 * pmf),
        pmf,
        aim: kind == MapKind::Caustic,
    };
    let emission = match scene.lights[li] {
        Light::Triangle {
            prim,
            le,
            area,
            textured,
        } => e.triangle(prim, (le, textured), area, rng),
        Light::Point { position, intensity } => e.point(position, intensity, rng),
        Light::Spot {
            position,
            direction,
            intensity,
            cos_inner,
            cos_outer,
        } => e.spot(position, direction, intensity, (cos_inner, cos_outer), rng),
        Light::Directional { direction, irradiance } => e.directional(direction, irradiance, rng),
        Light::Environment => e.environment(rng),
    };
    emission.map(|em| (li, em))
}

impl Emission {
    /// The photon's first ray: from the light's surface, offset off it
    /// (punctual lights and lights at infinity start where they are).
    pub(super) fn ray(&self) -> Ray {
        let origin = if self.n == Vec3::ZERO {
            self.origin
        } else {
            spawn_origin(self.origin, self.n, self.dir, 0.0)
        };
        Ray::new(origin, self.dir)
    }
}

/// Russian roulette after a bounce took a photon path's flux from `old`
/// to `new`: it survives with `q = max(new) / max(old)` (at most 1) and
/// carries `new / q`, so its largest channel does not grow; `None` when
/// it ends. Every light-path tracer scatters by it.
pub(super) fn roulette(old: Rgb, new: Rgb, rng: &mut Rng) -> Option<Rgb> {
    let q = (new.max_element() / old.max_element()).min(1.0);
    if q.is_nan() || q <= 0.0 || rng.uniform() >= q {
        return None;
    }
    Some(new / q)
}

/// The radius of the disc photons from lights at infinity start from
/// (`EmitFrom::directional`; `light_vertex_density` reads it too).
pub(super) fn emission_radius(scene: &Scene) -> f32 {
    scene.bounds.radius().max(1e-6)
}

/// Emission from one chosen light: `scale` = 1 / (paths · light pmf);
/// `aim` restricts directions to the cones towards the specular objects.
struct EmitFrom<'a> {
    scene: &'a Scene,
    scale: f32,
    pmf: f32,
    aim: bool,
}

impl EmitFrom<'_> {
    /// The aimed cones from `x`, when aiming and there are any.
    fn cones(&self, x: Vec3) -> Option<AimCones<'_>> {
        if self.aim {
            AimCones::new(x, &self.scene.specular_bounds)
        } else {
            None
        }
    }

    fn triangle(&self, prim: u32, (le, textured): (Rgb, bool), area: f32, rng: &mut Rng) -> Option<Emission> {
        let scene = self.scene;
        let b = uniform_triangle(rng.uniform2());
        let x = scene.accel.point(prim, b.x, b.y);
        let n = scene.geometric_normal(prim);
        // None from a black texel of a textured light.
        let le = scene.triangle_light_emission(prim, le, textured, b).max(Rgb::ZERO);
        if le.max_element() <= 0.0 {
            return None;
        }
        let (u_pick, u) = (rng.uniform(), rng.uniform2());
        let (dir, pdf_dir) = match self.cones(x) {
            Some(c) => c.sample(u_pick, u)?,
            None => {
                let d = Frame::from_normal(n).to_world(cosine_hemisphere(u));
                (d, cosine_hemisphere_pdf(d.dot(n)))
            }
        };
        let cos = dir.dot(n);
        if cos <= 0.0 || pdf_dir <= 0.0 {
            return None;
        }
        Some(Emission {
            origin: x,
            n,
            dir,
            flux: le * (cos * area / pdf_dir * self.scale),
            density: self.pmf * pdf_dir / (area * cos),
        })
    }

    fn point(&self, position: Vec3, intensity: Rgb, rng: &mut Rng) -> Option<Emission> {
        let (u_pick, u) = (rng.uniform(), rng.uniform2());
        let (dir, pdf) = match self.cones(position) {
            Some(c) => c.sample(u_pick, u)?,
            None => (uniform_sphere(u), UNIFORM_SPHERE_PDF),
        };
        Some(Emission {
            origin: position,
            n: Vec3::ZERO,
            dir,
            flux: intensity * (self.scale / pdf),
            density: f32::INFINITY,
        })
    }

    fn spot(
        &self,
        position: Vec3,
        direction: Vec3,
        intensity: Rgb,
        cos: (f32, f32),
        rng: &mut Rng,
    ) -> Option<Emission> {
        let (cos_inner, cos_outer) = cos;
        let (u_pick, u) = (rng.uniform(), rng.uniform2());
        let (dir, pdf) = match self.cones(position) {
            Some(c) => c.sample(u_pick, u)?,
            None => (
                Frame::from_normal(direction).to_world(uniform_cone(u, cos_outer)),
                uniform_cone_pdf(cos_outer),
            ),
        };
        let fall = crate::scene::spot_falloff(dir.dot(direction), cos_inner, cos_outer);
        (fall > 0.0).then_some(Emission {
            origin: position,
            n: Vec3::ZERO,
            dir,
            flux: intensity * (fall * self.scale / pdf),
            density: f32::INFINITY,
        })
    }

    /// A disc perpendicular to the light, covering the scene (or, aimed,
    /// the specular objects' projected discs), placed before it.
    fn directional(&self, direction: Vec3, irradiance: Rgb, rng: &mut Rng) -> Option<Emission> {
        let scene = self.scene;
        let spheres = &scene.specular_bounds;
        let frame = Frame::from_normal(direction);
        let r_scene = emission_radius(scene);
        let c_scene = scene.bounds.center();
        let start = c_scene - direction * (2.0 * r_scene);
        let (u_pick, u) = (rng.uniform(), rng.uniform2());
        let (offset, pdf_area) = if self.aim && !spheres.is_empty() {
            aimed_disc_point(spheres, &frame, c_scene, u_pick, u)
        } else {
            (concentric_disc(u) * r_scene, 1.0 / (PI * r_scene * r_scene))
        };
        (pdf_area > 0.0).then_some(Emission {
            origin: start + frame.s * offset.x + frame.t * offset.y,
            n: Vec3::ZERO,
            dir: direction,
            flux: irradiance * (self.scale / pdf_area),
            density: f32::INFINITY,
        })
    }
}

impl EmitFrom<'_> {
    /// A direction from the environment by its sampling density, then a
    /// directional light of irradiance `L(ω)/p(ω)` along it: a disc over
    /// the scene (aimed: over the specular objects). The photons record
    /// no emission density (0): ptc leaves environment caustics to the
    /// path tracer, which finds them with weight 1.
    fn environment(&self, rng: &mut Rng) -> Option<Emission> {
        let env = self.scene.light_sampler.environment()?;
        let (d, pdf) = env.sample(rng.uniform(), rng.uniform2())?;
        let e = self.directional(-d, env.radiance(d) / pdf, rng)?;
        Some(Emission { density: 0.0, ..e })
    }
}

/// A point on the specular objects' discs projected along a directional
/// light (in `frame`'s plane through `centre`), picked by disc area, with
/// its mixture density: (πr²/total)·1/(πr²) for every disc containing it.
fn aimed_disc_point(spheres: &[Sphere], frame: &Frame, centre: Vec3, u_pick: f32, u: Vec2) -> (Vec2, f32) {
    let total: f32 = spheres.iter().map(|s| PI * s.radius * s.radius).sum();
    let mut acc = 0.0;
    let mut pick = spheres.len() - 1;
    for (i, s) in spheres.iter().enumerate() {
        acc += PI * s.radius * s.radius / total;
        if u_pick < acc {
            pick = i;
            break;
        }
    }
    let project = |p: Vec3| {
        let r = p - centre;
        Vec2::new(r.dot(frame.s), r.dot(frame.t))
    };
    let s = spheres[pick];
    let q = project(s.center) + concentric_disc(u) * s.radius;
    let covering = spheres
        .iter()
        .filter(|t| (project(t.center) - q).length_squared() <= t.radius * t.radius)
        .count();
    (q, covering as f32 / total)
}

/// The photon stored at `hit`, arriving from `wo` with `flux`, on the
/// side of normal `n` (the hit's geometric normal, turned to `wo`).
#[inline]
fn photon_at(scene: &Scene, hit: &SurfaceHit, wo: Vec3, n: Vec3, flux: Rgb) -> Photon {
    Photon::with_normal_code(hit.p, wo, scene.encoded_normal(hit, n), flux)
}

/// Traces one photon path; stored photons go to `out`.
fn trace_photon(scene: &Scene, kind: MapKind, settings: &TraceSettings, index: u64, out: &mut TraceOutput) {
    let tag = match kind {
        MapKind::Global => 0x009a_0ba1,
        MapKind::Caustic => 0x0ca0_571c,
    };
    let mut rng = Rng::for_key(settings.seed ^ tag, index, 0);
    let Some((_, e)) = emit(scene, kind, settings.emitted, &mut rng) else {
        return;
    };
    let mut ray = e.ray();
    let mut flux = e.flux;
    let mut specular_bounces = 0u32;
    let mut diffuse_bounces = 0u32;
    for bounce in 0..=settings.max_bounces {
        let Some(hit) = scene.intersect(&ray) else {
            return;
        };
        if let Some(t) = scene.volume_transmittance(&ray, &hit) {
            // Absorbed on the way through glass: the flux only falls.
            flux *= t;
        }
        let wo = -ray.dir;
        let bsdf = scene.bsdf(&hit);
        let sp = shading_point(&hit, wo, bsdf.is_transmissive());
        if !bsdf.is_specular_for(settings.glossy_threshold) {
            match kind {
                MapKind::Global => {
                    out.photons.push(photon_at(scene, &hit, wo, sp.n_geo, flux));
                    if bounce == 0 {
                        out.direct_flux += flux;
                    }
                    if diffuse_bounces > 0 {
                        out.indirect_photons += 1;
                    }
                    diffuse_bounces += 1;
                }
                MapKind::Caustic => {
                    if specular_bounces > 0 {
                        let photon = photon_at(scene, &hit, wo, sp.n_geo, flux);
                        out.photons.push(photon.with_emission_density(e.density));
                    } else {
                        out.caustic_misses += 1;
                    }
                    return;
                }
            }
        } else {
            specular_bounces += 1;
        }
        if bounce == settings.max_bounces {
            return;
        }
        let wo_l = sp.frame.to_local(wo);
        let Some(s) = bsdf.sample(wo_l, rng.uniform(), rng.uniform2()) else {
            return;
        };
        let wi = sp.frame.to_world(s.wi);
        if !bsdf.is_transmissive() && wi.dot(sp.n_geo) <= 0.0 {
            return;
        }
        // The light side of this vertex is `wo` (see `BumpShadowing`).
        let old_max = flux.max_element();
        let Some(survived) = roulette(flux, flux * s.weight * sp.bump.factor(wo), &mut rng) else {
            return;
        };
        flux = survived;
        if flux.max_element() > old_max * (1.0 + 1e-5) {
            out.flux_increases += 1;
        }
        ray = spawn_ray(&hit, sp.n_geo, wi);
    }
}

/// Traces `settings.emitted` photon paths for one map, in parallel;
/// deterministic for a seed.
pub fn trace_photons(scene: &Scene, kind: MapKind, settings: &TraceSettings) -> TraceOutput {
    if scene.light_sampler.is_empty()
        || settings.emitted == 0
        || (kind == MapKind::Caustic && scene.specular_bounds.is_empty())
    {
        return TraceOutput::default();
    }
    let chunks = settings.emitted.div_ceil(CHUNK as u64);
    let parts: Vec<TraceOutput> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut out = TraceOutput::default();
            let start = c * CHUNK as u64;
            let end = (start + CHUNK as u64).min(settings.emitted);
            for i in start..end {
                trace_photon(scene, kind, settings, i, &mut out);
            }
            out
        })
        .collect();
    let mut all = TraceOutput {
        photons: Vec::with_capacity(parts.iter().map(|p| p.photons.len()).sum()),
        emitted: settings.emitted,
        ..TraceOutput::default()
    };
    for p in parts {
        all.photons.extend_from_slice(&p.photons);
        all.direct_flux += p.direct_flux;
        all.caustic_misses += p.caustic_misses;
        all.flux_increases += p.flux_increases;
        all.indirect_photons += p.indirect_photons;
    }
    all
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The aimed cones' density is the one their sampler draws from, sums
    /// over cones that overlap, and covers their union exactly once:
    /// `E[1/p(ω)]` over the sampler's directions is the solid angle of the
    /// cones' union, which uniform directions on the sphere measure
    /// independently. Two spheres overlap as seen from `x` (a direction
    /// there has both cones' density), a third stands apart. ptc's MIS
    /// weight of a caustic photon reads this density; a wrong sum where
    /// cones overlap would bias the merged caustics without failing the
    /// emission-consistency test below.
    #[test]
    fn aimed_cones_density_integrates_to_the_solid_angle_they_cover() {
        let sphere = |center: Vec3, radius| Sphere { center, radius };
        let spheres = [
            sphere(Vec3::new(3.0, 0.0, 0.0), 1.0),
            sphere(Vec3::new(3.0, 0.9, 0.3), 0.7),
            sphere(Vec3::new(0.0, -0.5, -4.0), 0.6),
        ];
        let cones = AimCones::new(Vec3::ZERO, &spheres).expect("x is outside every sphere");
        let mut rng = Rng::for_key(5, 0, 0);
        let n = 400_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let (dir, pdf) = cones.sample(rng.uniform(), rng.uniform2()).expect("cones sample");
            assert!(
                (pdf / cones.pdf(dir) - 1.0).abs() < 1e-5,
                "returned density is the density at dir"
            );
            sum += 1.0 / pdf as f64;
        }
        let by_cones = sum / n as f64;
        let m = 4_000_000;
        let inside = (0..m)
            .filter(|_| {
                let d = uniform_sphere(rng.uniform2());
                cones.iter().any(|(axis, cos_max, _)| d.dot(axis) >= cos_max)
            })
            .count();
        let by_sphere = 4.0 * std::f64::consts::PI * inside as f64 / m as f64;
        // Standard errors: ≈ 0.1 % for the cones' estimate, ≈ 0.4 % for
        // the sphere's count (a union of ≈ 4 % of the sphere).
        assert!(
            (by_cones / by_sphere - 1.0).abs() < 0.02,
            "cones {by_cones} sr, sphere {by_sphere} sr"
        );
        // The overlap is real: the union is less than the cones' sum.
        let sum_of_cones: f64 = cones.iter().map(|c| c.2 as f64).sum();
        assert!(by_sphere < 0.95 * sum_of_cones, "{by_sphere} vs {sum_of_cones}");
    }

    /// The path tracer's MIS weight of a caustic path is only right if
    /// `caustic_emission_density` gives, for the emission's point and
    /// direction, the density the tracer sampled it with.
    #[test]
    fn caustic_emission_density_is_the_density_photons_are_emitted_with() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes");
        for name in ["cornell-glass", "sds", "point-caustic"] {
            let scene = crate::load_scene(&dir.join(format!("{name}.gltf"))).unwrap();
            let mut checked = 0;
            for i in 0..2000 {
                let mut rng = Rng::for_key(11, i, 0);
                let (light, _, _) = scene.light_sampler.choose(rng.clone().uniform()).unwrap();
                let Some((_, e)) = emit(&scene, MapKind::Caustic, 1000, &mut rng) else {
                    continue;
                };
                let q = caustic_emission_density(&scene, light, e.origin, e.n, e.dir);
                if scene.lights[light].is_delta() {
                    assert_eq!((q, e.density), (f32::INFINITY, f32::INFINITY), "{name}");
                } else {
                    assert!(
                        q > 0.0 && (q / e.density - 1.0).abs() < 1e-5,
                        "{name}: {q} vs {}",
                        e.density
                    );
                }
                checked += 1;
            }
            assert!(checked > 1000, "{name}: only {checked} emissions");
        }
    }
}
