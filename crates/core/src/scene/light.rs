//! Lights and the power-proportional light sampler.

use super::{Environment, PunctualLight};
use crate::Rgb;
use crate::accel::{Accel, Triangle};
use crate::color::luminance;
use crate::geometry::Bounds;
use crate::sampling::{AliasTable, uniform_triangle};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Copy, Debug)]
pub enum Light {
    /// An emissive triangle: Lambertian emitter of radiance `le` from its
    /// front face (`prim` is its BVH slot). With an emissive texture
    /// (`textured`) `le` is the material's factor, which the texture scales
    /// point by point (`Scene::triangle_light_emission`); the light's power
    /// (its choice) uses the factor alone.
    Triangle {
        prim: u32,
        le: Rgb,
        area: f32,
        textured: bool,
    },
    Point {
        position: Vec3,
        intensity: Rgb,
    },
    Spot {
        position: Vec3,
        /// Unit axis the spot points along.
        direction: Vec3,
        intensity: Rgb,
        cos_inner: f32,
        cos_outer: f32,
    },
    /// Light travelling along `direction` (unit).
    Directional {
        direction: Vec3,
        irradiance: Rgb,
    },
    /// The environment map (one per scene, held by the [`LightSampler`]).
    Environment,
}

impl Light {
    pub fn from_punctual(p: PunctualLight) -> Light {
        match p {
            PunctualLight::Point { position, intensity } => Light::Point { position, intensity },
            PunctualLight::Spot {
                position,
                direction,
                intensity,
                inner_cone,
                outer_cone,
            } => {
                let outer = outer_cone.clamp(1e-4, PI / 2.0);
                let inner = inner_cone.clamp(0.0, outer);
                Light::Spot {
                    position,
                    direction: direction.try_normalize().unwrap_or(-Vec3::Z),
                    intensity,
                    cos_inner: inner.cos(),
                    cos_outer: outer.cos(),
                }
            }
            PunctualLight::Directional { direction, irradiance } => Light::Directional {
                direction: direction.try_normalize().unwrap_or(-Vec3::Y),
                irradiance,
            },
        }
    }

    /// True for lights with no area (point, spot, directional).
    pub fn is_delta(&self) -> bool {
        !matches!(self, Light::Triangle { .. } | Light::Environment)
    }

    /// Total emitted power (luminance), for choosing lights in proportion.
    pub fn power(&self, scene_bounds: &Bounds) -> f32 {
        match *self {
            Light::Triangle { le, area, .. } => PI * area * luminance(le),
            Light::Point { intensity, .. } => 4.0 * PI * luminance(intensity),
            Light::Spot {
                intensity,
                cos_inner,
                cos_outer,
                ..
            } => 2.0 * PI * (1.0 - 0.5 * (cos_inner + cos_outer)) * luminance(intensity),
            Light::Directional { irradiance, .. } => {
                let r = scene_bounds.radius();
                PI * r * r * luminance(irradiance)
            }
            // Weighed by the sampler, which holds the map.
            Light::Environment => 0.0,
        }
    }
}

/// glTF spot fall-off (the spec's reference implementation): a squared
/// linear ramp in cos θ between the outer and inner cone.
pub fn spot_falloff(cos_theta: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    let scale = 1.0 / (cos_inner - cos_outer).max(1e-3);
    let a = ((cos_theta - cos_outer) * scale).clamp(0.0, 1.0);
    a * a
}

/// Light sample for next-event estimation from a reference point.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Index of the chosen light.
    pub light: usize,
    /// Unit direction from the reference point towards the light.
    pub wi: Vec3,
    /// Point on the light (for the shadow ray); for directional lights a
    /// point beyond the scene.
    pub p_light: Vec3,
    /// Geometric normal at `p_light` (zero for punctual lights).
    pub n_light: Vec3,
    /// Incident radiance (area lights) or `intensity/d²` / irradiance
    /// (delta lights), *not* divided by the pdf; for a textured triangle
    /// light, the texel's at `bary` ([`crate::Scene::sample_li`]).
    pub li: Rgb,
    /// Barycentrics `(b1, b2)` of `p_light` on a triangle light (zero for
    /// the others).
    pub bary: Vec2,
    /// Solid-angle pdf including the light choice; for delta lights the
    /// probability of choosing the light.
    pub pdf: f32,
    pub is_delta: bool,
}

/// Chooses lights in proportion to their power (alias table).
#[derive(Clone, Debug, Default)]
pub struct LightSampler {
    table: AliasTable,
    scene_radius: f32,
    scene_center: Vec3,
    /// The environment map and its index in the light list.
    environment: Option<(usize, Environment)>,
    /// Per light: its triangle and unit normal (`Light::Triangle`; zero
    /// for the others), copied out of the BVH so that a light sample reads
    /// one small table instead of the BVH's slot tables and packs.
    shapes: Vec<(Triangle, Vec3)>,
}

impl LightSampler {
    pub fn new(lights: &[Light], accel: &Accel, bounds: &Bounds) -> Self {
        Self::with_environment(lights, accel, bounds, None)
    }

    /// A sampler whose `Light::Environment` (if listed) is `environment`,
    /// weighed by the power it sends into the scene's bounding sphere.
    pub fn with_environment(
        lights: &[Light],
        accel: &Accel,
        bounds: &Bounds,
        environment: Option<Environment>,
    ) -> Self {
        let shapes = lights
            .iter()
            .map(|l| match l {
                Light::Triangle { prim, .. } => {
                    let t = accel.triangle(*prim);
                    (t, t.normal())
                }
                _ => (Triangle::default(), Vec3::ZERO),
            })
            .collect();
        let scene_radius = bounds.radius().max(1e-3);
        let powers: Vec<f32> = lights
            .iter()
            .map(|l| match l {
                Light::Environment => environment.as_ref().map_or(0.0, |e| e.power(scene_radius)),
                l => l.power(bounds),
            })
            .collect();
        let index = lights.iter().position(|l| matches!(l, Light::Environment));
        LightSampler {
            table: AliasTable::new(&powers),
            scene_radius,
            scene_center: if bounds.is_empty() { Vec3::ZERO } else { bounds.center() },
            environment: index.zip(environment),
            shapes,
        }
    }

    /// The environment map, if the scene has one.
    pub fn environment(&self) -> Option<&Environment> {
        self.environment.as_ref().map(|(_, e)| e)
    }

    /// The environment's index in the light list, if the scene has one.
    pub fn environment_index(&self) -> Option<usize> {
        self.environment.as_ref().map(|(i, _)| *i)
    }

    /// Solid-angle density with which `sample_li` picks direction `d` on
    /// the environment (light choice included), for MIS of escaped rays.
    pub fn environment_pdf(&self, d: Vec3) -> f32 {
        self.environment.as_ref().map_or(0.0, |(i, e)| self.pmf(*i) * e.pdf(d))
    }

    /// A point beyond the scene from `p` along `wi` (for shadow rays
    /// towards lights at infinity).
    fn far_point(&self, p: Vec3, wi: Vec3) -> Vec3 {
        let far = (p - self.scene_center).length() + 2.0 * self.scene_radius;
        p + wi * far
    }

    pub fn is_empty(&self) -> bool {
        self.table.is_empty()
    }

    /// Probability of choosing light `i`.
    pub fn pmf(&self, i: usize) -> f32 {
        self.table.pmf(i)
    }

    /// Picks a light from `u`; returns its index, pmf and a leftover uniform.
    pub fn choose(&self, u: f32) -> Option<(usize, f32, f32)> {
        if self.table.is_empty() {
            return None;
        }
        let (i, rest) = self.table.sample(u);
        Some((i, self.table.pmf(i), rest))
    }

    /// Samples incident light at `p` (NEE). `None` when nothing can arrive.
    /// A triangle light's radiance at the sampled point is
    /// `triangle_li(prim, le, textured, bary)` of its [`Light::Triangle`]
    /// fields: the scene reads a texture there
    /// ([`crate::Scene::sample_li`]); known before the sample is built, so
    /// it is built once.
    pub(crate) fn sample_li(
        &self,
        lights: &[Light],
        p: Vec3,
        (u_light, u): (f32, Vec2),
        triangle_li: impl Fn(u32, Rgb, bool, Vec2) -> Rgb,
    ) -> Option<LightSample> {
        let (i, pmf, rest) = self.choose(u_light)?;
        // Checked in each arm (`usable`), as `Bsdf::sample` is: a check of
        // the arms' merged sample read it back through memory.
        match lights[i] {
            Light::Triangle {
                prim,
                le,
                area,
                textured,
            } => {
                let li = |b| triangle_li(prim, le, textured, b);
                self.sample_triangle((i, pmf), (li, area), p, u).filter(usable)
            }
            Light::Point { position, intensity } => {
                let d = position - p;
                let wi = d.try_normalize()?;
                Some(LightSample {
                    light: i,
                    wi,
                    p_light: position,
                    n_light: Vec3::ZERO,
                    bary: Vec2::ZERO,
                    li: intensity / d.length_squared(),
                    pdf: pmf,
                    is_delta: true,
                })
                .filter(usable)
            }
            Light::Spot {
                position,
                direction,
                intensity,
                cos_inner,
                cos_outer,
            } => {
                let d = position - p;
                let wi = d.try_normalize()?;
                let fall = spot_falloff(direction.dot(-wi), cos_inner, cos_outer);
                if fall <= 0.0 {
                    return None;
                }
                Some(LightSample {
                    light: i,
                    wi,
                    p_light: position,
                    n_light: Vec3::ZERO,
                    bary: Vec2::ZERO,
                    li: intensity * fall / d.length_squared(),
                    pdf: pmf,
                    is_delta: true,
                })
                .filter(usable)
            }
            Light::Directional { direction, irradiance } => {
                let wi = -direction;
                Some(LightSample {
                    light: i,
                    wi,
                    p_light: self.far_point(p, wi),
                    n_light: Vec3::ZERO,
                    bary: Vec2::ZERO,
                    li: irradiance,
                    pdf: pmf,
                    is_delta: true,
                })
                .filter(usable)
            }
            Light::Environment => {
                let env = &self.environment.as_ref()?.1;
                let (wi, pdf) = env.sample(rest, u)?;
                Some(LightSample {
                    light: i,
                    wi,
                    p_light: self.far_point(p, wi),
                    n_light: Vec3::ZERO,
                    bary: Vec2::ZERO,
                    li: env.radiance(wi),
                    pdf: pmf * pdf,
                    is_delta: false,
                })
                .filter(usable)
            }
        }
    }

    /// A uniform point on emissive triangle light `i` (chosen with
    /// probability `pmf`) seen from `p`.
    fn sample_triangle(
        &self,
        (i, pmf): (usize, f32),
        (li, area): (impl Fn(Vec2) -> Rgb, f32),
        p: Vec3,
        u: Vec2,
    ) -> Option<LightSample> {
        let b = uniform_triangle(u);
        let (tri, n) = &self.shapes[i];
        let (q, n) = (tri.point(b.x, b.y), *n);
        let d = q - p;
        let dist2 = d.length_squared();
        let wi = d.try_normalize()?;
        let cos_l = -wi.dot(n);
        if cos_l <= 0.0 || area <= 0.0 {
            return None;
        }
        Some(LightSample {
            light: i,
            wi,
            p_light: q,
            n_light: n,
            bary: b,
            li: li(b),
            pdf: pmf * dist2 / (cos_l * area),
            is_delta: false,
        })
    }

    /// Solid-angle pdf with which `sample_li` from `p` picks the point `q`
    /// (normal `n`) on emissive-triangle light `light` (for MIS).
    pub fn pdf_triangle(&self, light: usize, area: f32, p: Vec3, q: Vec3, n: Vec3) -> f32 {
        let d = q - p;
        let dist2 = d.length_squared();
        let Some(wi) = d.try_normalize() else {
            return 0.0;
        };
        let cos_l = -wi.dot(n);
        if cos_l <= 0.0 || area <= 0.0 {
            return 0.0;
        }
        self.pmf(light) * dist2 / (cos_l * area)
    }
}

/// A sample with a finite positive density that carries light.
#[inline(always)]
fn usable(s: &LightSample) -> bool {
    s.pdf > 0.0 && s.pdf.is_finite() && s.li.max_element() > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn quad_accel() -> (Accel, Vec<Light>, Bounds) {
        // A 1×1 emitter at y = 1 facing down, and a point light.
        let a = Vec3::new(0.0, 1.0, 0.0);
        let b = Vec3::new(1.0, 1.0, 0.0);
        let c = Vec3::new(1.0, 1.0, 1.0);
        let d = Vec3::new(0.0, 1.0, 1.0);
        let (accel, _) = Accel::build(vec![[a, b, c], [a, c, d]]);
        let mut lights: Vec<Light> = (0..2)
            .map(|prim| Light::Triangle {
                prim,
                le: Rgb::splat(2.0),
                area: accel.area(prim),
                textured: false,
            })
            .collect();
        lights.push(Light::Point {
            position: Vec3::new(0.5, 2.0, 0.5),
            intensity: Rgb::splat(1.0 / (4.0 * PI) * 2.0 * PI),
        });
        let mut bounds = Bounds::EMPTY;
        bounds.grow(Vec3::ZERO);
        bounds.grow(Vec3::ONE);
        (accel, lights, bounds)
    }

    #[test]
    fn light_choice_is_proportional_to_power() {
        let (accel, lights, bounds) = quad_accel();
        let s = LightSampler::new(&lights, &accel, &bounds);
        // Emitter power π·A·L = π·1·2 = 2π, split over two triangles; the
        // point light has 4π·I = 2π.
        assert!((s.pmf(0) - 0.25).abs() < 1e-5);
        assert!((s.pmf(1) - 0.25).abs() < 1e-5);
        assert!((s.pmf(2) - 0.5).abs() < 1e-5);
    }

    #[test]
    fn area_light_pdf_matches_sampling_and_integrates_irradiance() {
        let (accel, mut lights, bounds) = quad_accel();
        lights.pop();
        let sampler = LightSampler::new(&lights, &accel, &bounds);
        let p = Vec3::new(0.3, 0.0, 0.6);
        let mut rng = Rng::for_key(5, 0, 0);
        // Irradiance at p from the quad via light sampling, vs. by cosine
        // sampling the hemisphere and checking which rays hit the quad.
        let n = 200_000;
        let mut e_light = 0.0f64;
        for _ in 0..n {
            if let Some(s) = sampler.sample_li(&lights, p, (rng.uniform(), rng.uniform2()), |_, le, _, _| le) {
                // The returned pdf agrees with pdf_triangle for the same point.
                let Light::Triangle { area, .. } = lights[s.light] else {
                    panic!("not a triangle light")
                };
                let pdf = sampler.pdf_triangle(s.light, area, p, s.p_light, s.n_light);
                assert!((pdf - s.pdf).abs() < 1e-3 * pdf, "{pdf} vs {}", s.pdf);
                e_light += (s.li.x * s.wi.y.max(0.0) / s.pdf) as f64;
            }
        }
        e_light /= n as f64;
        let mut e_bsdf = 0.0f64;
        let frame = crate::geometry::Frame::from_normal(Vec3::Y);
        for _ in 0..n {
            let w = frame.to_world(crate::sampling::cosine_hemisphere(rng.uniform2()));
            if accel.intersect(&crate::geometry::Ray::new(p, w)).is_some() {
                e_bsdf += (2.0 * PI) as f64; // L·cos/pdf = L·π
            }
        }
        e_bsdf /= n as f64;
        assert!((e_light - e_bsdf).abs() < 0.01 * e_bsdf, "{e_light} vs {e_bsdf}");
    }

    #[test]
    fn spot_falloff_is_one_inside_zero_outside() {
        assert_eq!(spot_falloff(1.0, 0.9, 0.8), 1.0);
        assert_eq!(spot_falloff(0.7, 0.9, 0.8), 0.0);
        assert!((spot_falloff(0.85, 0.9, 0.8) - 0.25).abs() < 1e-5);
    }
}
