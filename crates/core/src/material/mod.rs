//! Materials (what the glTF file says) and BSDFs (what a hit point scatters).
//!
//! BSDFs work in the local shading frame: `+z` is the shading normal, `wo`
//! and `wi` point away from the surface. Opaque BSDFs assume the caller has
//! flipped the frame to the side `wo` is on; the dielectric uses the sign of
//! `wo.z` to tell entering from leaving.

mod conductor;
mod dielectric;
mod diffuse;
mod microfacet;
mod pbr;

pub use conductor::Mirror;
pub use dielectric::{Dielectric, fresnel_dielectric};
pub use diffuse::Lambertian;
pub use microfacet::Ggx;
pub use pbr::MetallicRoughness;

use crate::Rgb;
use glam::{Vec2, Vec3};

/// Below this GGX roughness (glTF `roughnessFactor`, α = roughness²) a
/// metal is treated as an ideal mirror: the lobe is narrower than anything
/// a pixel can resolve and an ideal lobe lets photon mapping treat it as `S`.
pub const IDEAL_SPECULAR_ROUGHNESS: f32 = 0.02;

/// Surface appearance as loaded from the scene, before texture lookup.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub base_color: Rgb,
    pub base_color_texture: Option<TextureRef>,
    pub metallic: f32,
    pub roughness: f32,
    /// glTF metallic-roughness texture: roughness in G, metallic in B.
    pub metallic_roughness_texture: Option<TextureRef>,
    /// `KHR_materials_transmission.transmissionFactor`.
    pub transmission: f32,
    /// `KHR_materials_ior.ior` (glTF default 1.5).
    pub ior: f32,
    /// `KHR_materials_specular.specularFactor` (default 1).
    pub specular: f32,
    /// `KHR_materials_specular.specularColorFactor` (default white).
    pub specular_color: Rgb,
    /// Emitted radiance: `emissiveFactor × emissiveStrength`.
    pub emission: Rgb,
    pub emissive_texture: Option<TextureRef>,
    pub double_sided: bool,
}

impl Default for Material {
    fn default() -> Self {
        // glTF's default material: white, fully metallic, fully rough.
        Material {
            name: "default".into(),
            base_color: Rgb::ONE,
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            transmission: 0.0,
            ior: 1.5,
            specular: 1.0,
            specular_color: Rgb::ONE,
            emission: Rgb::ZERO,
            emissive_texture: None,
            double_sided: false,
        }
    }
}

/// A texture slot: which scene texture and which UV set.
#[derive(Clone, Copy, Debug)]
pub struct TextureRef {
    pub texture: usize,
    pub tex_coord: u32,
}

/// Material parameters after texture lookup at one point.
#[derive(Clone, Copy, Debug)]
pub struct ShadingParams {
    pub base_color: Rgb,
    pub metallic: f32,
    pub roughness: f32,
}

impl Material {
    /// True when the material (ignoring textures) has an ideal specular lobe.
    pub fn is_ideal_specular(&self) -> bool {
        self.is_transmissive()
            || (self.metallic >= 1.0
                && self.roughness < IDEAL_SPECULAR_ROUGHNESS
                && self.metallic_roughness_texture.is_none())
    }

    /// Glass-like: rendered with the smooth dielectric (see `bsdf`).
    pub fn is_transmissive(&self) -> bool {
        self.transmission >= 0.5
    }

    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }

    /// The BSDF at a point with the given (texture-resolved) parameters.
    ///
    /// Transmission is a smooth dielectric (glass, exact Fresnel) when
    /// `transmission ≥ 0.5` and ignored below; rough and partial transmission
    /// are not modelled yet (the loader warns).
    pub fn bsdf(&self, p: ShadingParams) -> Bsdf {
        if self.is_transmissive() {
            return Bsdf::Dielectric(Dielectric::new(self.ior));
        }
        let metallic = p.metallic.clamp(0.0, 1.0);
        let roughness = p.roughness.clamp(0.0, 1.0);
        if metallic >= 1.0 && roughness < IDEAL_SPECULAR_ROUGHNESS {
            return Bsdf::Mirror(Mirror { f0: p.base_color });
        }
        if metallic <= 0.0 && self.specular <= 0.0 {
            return Bsdf::Lambertian(Lambertian { albedo: p.base_color });
        }
        Bsdf::MetallicRoughness(MetallicRoughness::new(
            p.base_color,
            metallic,
            roughness,
            self.ior,
            self.specular,
            self.specular_color,
        ))
    }
}

/// What a BSDF sample returns.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// Sampled direction (local frame).
    pub wi: Vec3,
    /// `f · |cos θi| / pdf`: the throughput multiplier.
    pub weight: Rgb,
    /// Solid-angle pdf; for ideal specular lobes the discrete probability of
    /// the chosen lobe (not a density) and `is_delta` is set.
    pub pdf: f32,
    pub is_delta: bool,
    /// Relative IOR `η_t/η_i` crossed by a refraction, 1 otherwise.
    pub eta: f32,
}

/// A BSDF instance at a hit point.
#[derive(Clone, Copy, Debug)]
pub enum Bsdf {
    Lambertian(Lambertian),
    Mirror(Mirror),
    Dielectric(Dielectric),
    MetallicRoughness(MetallicRoughness),
}

impl Bsdf {
    /// `f(wo, wi)` (without the cosine). Zero for ideal specular lobes.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        match self {
            Bsdf::Lambertian(b) => b.eval(wo, wi),
            Bsdf::Mirror(_) | Bsdf::Dielectric(_) => Rgb::ZERO,
            Bsdf::MetallicRoughness(b) => b.eval(wo, wi),
        }
    }

    /// Solid-angle density of `sample` producing `wi`. Zero for ideal lobes.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            Bsdf::Lambertian(b) => b.pdf(wo, wi),
            Bsdf::Mirror(_) | Bsdf::Dielectric(_) => 0.0,
            Bsdf::MetallicRoughness(b) => b.pdf(wo, wi),
        }
    }

    /// Importance-samples `wi` from `u_lobe` (lobe choice) and `u` (direction).
    /// `None` when the sample carries no energy.
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        let s = match self {
            Bsdf::Lambertian(b) => b.sample(wo, u),
            Bsdf::Mirror(b) => b.sample(wo),
            Bsdf::Dielectric(b) => b.sample(wo, u_lobe),
            Bsdf::MetallicRoughness(b) => b.sample(wo, u_lobe, u),
        }?;
        let ok = s.wi.is_finite() && s.weight.is_finite() && s.pdf > 0.0 && s.pdf.is_finite();
        (ok && s.weight.max_element() > 0.0).then_some(s)
    }

    /// True when every lobe is ideal specular (no light sampling possible).
    pub fn is_delta(&self) -> bool {
        matches!(self, Bsdf::Mirror(_) | Bsdf::Dielectric(_))
    }

    /// True when photon mapping follows this BSDF like a specular one (by
    /// sampling, no photon stored, no density estimate): ideal specular
    /// lobes, and glossy ones with roughness below `glossy_threshold`.
    pub fn is_specular_for(&self, glossy_threshold: f32) -> bool {
        match self {
            Bsdf::Mirror(_) | Bsdf::Dielectric(_) => true,
            Bsdf::MetallicRoughness(m) => m.roughness() < glossy_threshold,
            Bsdf::Lambertian(_) => false,
        }
    }

    /// True for BSDFs that transmit: the caller must keep the geometric side
    /// of `wo` (no flipping to the incident side).
    pub fn is_transmissive(&self) -> bool {
        matches!(self, Bsdf::Dielectric(_))
    }
}

#[inline]
pub(crate) fn same_hemisphere(a: Vec3, b: Vec3) -> bool {
    a.z * b.z > 0.0
}

/// Schlick's approximation of conductor/dielectric Fresnel for a colour `f0`.
#[inline]
pub fn fresnel_schlick(f0: Rgb, cos_theta: f32) -> Rgb {
    let m = (1.0 - cos_theta.clamp(0.0, 1.0)).powi(5);
    f0 + (Rgb::ONE - f0) * m
}

#[cfg(test)]
pub(crate) mod test_util;
