//! The glTF metallic-roughness BSDF (glTF 2.0 spec, Appendix B, with
//! `KHR_materials_specular` and `KHR_materials_ior`):
//!
//! `f = m·F_metal·spec + (1−m)·(F_d·spec + T(θo)·T(θi)·ρ/π)`
//!
//! where `spec = D·G2 / (4 cos θo cos θi)` is the GGX lobe, `F_metal` is
//! Schlick with `f0 = baseColor`, and `F_d = s·Schlick(f0_d)` with
//! `f0_d = min(((ior−1)/(ior+1))²·specularColor, 1)`, `s = specularFactor`,
//! `T(θ) = 1 − s·F(cos θ)`: the spec's `fresnel_mix` uses `1 − F(v·h)` for
//! the diffuse base, which gains energy at grazing angles; `T(θo)·T(θi)` is
//! reciprocal and conserves it.
//! Sampling picks the GGX lobe (visible normals) or the cosine lobe with a
//! probability from their approximate albedos; the pdf is the mixture.

use super::microfacet::Ggx;
use super::{BsdfSample, fresnel_schlick, same_hemisphere};
use crate::Rgb;
use crate::color::luminance;
use crate::geometry::reflect;
use crate::sampling::{cosine_hemisphere, cosine_hemisphere_pdf};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

#[derive(Clone, Copy, Debug)]
pub struct MetallicRoughness {
    base: Rgb,
    metallic: f32,
    specular: f32,
    f0_dielectric: Rgb,
    ggx: Ggx,
    roughness: f32,
}

impl MetallicRoughness {
    pub fn new(base: Rgb, metallic: f32, roughness: f32, ior: f32, specular: f32, specular_color: Rgb) -> Self {
        let r = ((ior - 1.0) / (ior + 1.0)).powi(2);
        MetallicRoughness {
            base: base.clamp(Rgb::ZERO, Rgb::ONE),
            metallic: metallic.clamp(0.0, 1.0),
            specular: specular.clamp(0.0, 1.0),
            f0_dielectric: (r * specular_color).min(Rgb::ONE),
            ggx: Ggx::from_roughness(roughness.clamp(0.0, 1.0)),
            roughness: roughness.clamp(0.0, 1.0),
        }
    }

    /// glTF roughness (α = roughness²).
    pub fn roughness(&self) -> f32 {
        self.roughness
    }

    fn fresnel(&self, cos: f32) -> (Rgb, Rgb) {
        let f_metal = fresnel_schlick(self.base, cos);
        let f_diel = self.specular * fresnel_schlick(self.f0_dielectric, cos);
        (f_metal, f_diel)
    }

    /// Share of light the dielectric coat lets through to the diffuse base
    /// along a direction: `1 − s·F(cos θ)`. Applied for both directions,
    /// which keeps `f` reciprocal and, unlike the spec's `1 − F(v·h)`,
    /// keeps the albedo at or below one at grazing angles.
    fn diffuse_scale(&self, cos: f32) -> f32 {
        1.0 - (self.specular * fresnel_schlick(self.f0_dielectric, cos)).max_element()
    }

    /// Probability of sampling the GGX lobe, from the lobes' albedos at `wo`.
    fn specular_probability(&self, wo: Vec3) -> f32 {
        let (fm, fd) = self.fresnel(wo.z);
        let m = self.metallic;
        let w_spec = luminance(m * fm + (1.0 - m) * fd);
        let w_diff = luminance((1.0 - m) * (Rgb::ONE - fd) * self.base);
        if w_diff <= 0.0 {
            return 1.0;
        }
        if w_spec <= 0.0 {
            return 0.0;
        }
        (w_spec / (w_spec + w_diff)).clamp(0.1, 0.9)
    }

    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if wo.z <= 0.0 || !same_hemisphere(wo, wi) {
            return Rgb::ZERO;
        }
        let Some(h) = (wo + wi).try_normalize() else {
            return Rgb::ZERO;
        };
        let vh = wo.dot(h).max(0.0);
        let (fm, fd) = self.fresnel(vh);
        let spec = self.ggx.d(h) * self.ggx.g2(wo, wi) / (4.0 * wo.z * wi.z);
        let m = self.metallic;
        let diffuse = self.diffuse_scale(wo.z) * self.diffuse_scale(wi.z) * self.base * FRAC_1_PI;
        let f = m * fm * spec + (1.0 - m) * (fd * spec + diffuse);
        if f.is_finite() { f } else { Rgb::ZERO }
    }

    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || !same_hemisphere(wo, wi) {
            return 0.0;
        }
        let p = self.specular_probability(wo);
        p * self.ggx.reflection_pdf(wo, wi) + (1.0 - p) * cosine_hemisphere_pdf(wi.z)
    }

    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let p = self.specular_probability(wo);
        let wi = if u_lobe < p {
            let m = self.ggx.sample_visible_normal(wo, u);
            reflect(wo, m)
        } else {
            cosine_hemisphere(u)
        };
        if wi.z <= 0.0 {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        if pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wi,
            weight: self.eval(wo, wi) * wi.z / pdf,
            pdf,
            is_delta: false,
            eta: 1.0,
        })
    }
}
