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
    /// `KHR_materials_specular.specularColorTexture` (sRGB; also a
    /// specular-glossiness material's specular colour).
    pub specular_color_texture: Option<TextureRef>,
    /// Emitted radiance: `emissiveFactor × emissiveStrength`.
    pub emission: Rgb,
    pub emissive_texture: Option<TextureRef>,
    pub double_sided: bool,
    /// `KHR_materials_unlit`: the surface shows its base colour (factor,
    /// texture, vertex colour) to camera paths — seen directly or through
    /// mirrors and glass — whatever lights it, reflects nothing (a black
    /// BSDF) and lights nothing; like any surface it blocks light.
    /// (Blender's importer makes it invisible to every other ray instead.)
    pub unlit: bool,
    /// `baseColorFactor`'s alpha (times the base colour texture's alpha:
    /// the surface's coverage).
    pub alpha: f32,
    pub alpha_mode: AlphaMode,
    /// Tangent-space normal map (MikkTSpace, linear RGB).
    pub normal_texture: Option<TextureRef>,
    /// `normalTexture.scale`: the map's x and y are scaled by it.
    pub normal_scale: f32,
    /// `KHR_materials_volume`: the absorption coefficient σ per unit length
    /// inside a glass solid (`−ln(attenuationColor) / attenuationDistance`
    /// per channel); `None` for clear glass.
    pub absorption: Option<Rgb>,
}

/// glTF `alphaMode`: what the coverage (alpha) of a surface means.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// Alpha ignored: the surface is there.
    Opaque,
    /// There where alpha ≥ `cutoff`, absent elsewhere (leaves, fences).
    Mask { cutoff: f32 },
    /// Partly there: each ray query finds it with probability alpha
    /// (stochastic transparency), so light through it averages to the
    /// alpha blend.
    Blend,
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
            specular_color_texture: None,
            emission: Rgb::ZERO,
            emissive_texture: None,
            double_sided: false,
            unlit: false,
            alpha: 1.0,
            alpha_mode: AlphaMode::Opaque,
            normal_texture: None,
            normal_scale: 1.0,
            absorption: None,
        }
    }
}

/// A texture slot: which scene texture, which UV set, and the slot's
/// `KHR_texture_transform`.
#[derive(Clone, Copy, Debug)]
pub struct TextureRef {
    pub texture: usize,
    pub tex_coord: u32,
    pub transform: UvTransform,
}

/// `KHR_texture_transform`: `uv' = T(offset) · R(rotation) · S(scale) · uv`,
/// an affine map stored as its two rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    rows: [[f32; 3]; 2],
}

impl Default for UvTransform {
    fn default() -> Self {
        UvTransform {
            rows: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        }
    }
}

impl UvTransform {
    /// The extension's transform. Its rotation turns the UVs
    /// counter-clockwise *as drawn with v down* (glTF's UV space), which is
    /// `u' = cos·u + sin·v, v' = −sin·u + cos·v`: the worked example of the
    /// extension's README and its sample model, not the README's GLSL,
    /// whose matrix is transposed (KhronosGroup/glTF issue 1563). `None`
    /// when a value is not finite.
    pub fn new(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Option<UvTransform> {
        let finite = offset.iter().chain(&scale).all(|v| v.is_finite()) && rotation.is_finite();
        if !finite {
            return None;
        }
        let (s, c) = rotation.sin_cos();
        Some(UvTransform {
            rows: [
                [c * scale[0], s * scale[1], offset[0]],
                [-s * scale[0], c * scale[1], offset[1]],
            ],
        })
    }

    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let [a, b] = self.rows;
        Vec2::new(a[0] * uv.x + a[1] * uv.y + a[2], b[0] * uv.x + b[1] * uv.y + b[2])
    }

    /// How the transform scales areas in UV space (|det| of its linear part).
    pub fn area_scale(&self) -> f32 {
        let [a, b] = self.rows;
        (a[0] * b[1] - a[1] * b[0]).abs()
    }
}

/// Material parameters after texture lookup at one point.
#[derive(Clone, Copy, Debug)]
pub struct ShadingParams {
    pub base_color: Rgb,
    pub metallic: f32,
    pub roughness: f32,
    pub specular_color: Rgb,
}

impl ShadingParams {
    /// Material `m`'s own parameters, before any texture.
    pub fn of(m: &Material) -> ShadingParams {
        ShadingParams {
            base_color: m.base_color,
            metallic: m.metallic,
            roughness: m.roughness,
            specular_color: m.specular_color,
        }
    }
}

/// σ = −ln(colour) / distance per channel: white light travelling
/// `distance` inside the medium comes out as `colour`. `None` where nothing
/// is absorbed (a white colour or an infinite distance) or a value is not
/// usable.
pub fn absorption_coefficient(color: Rgb, distance: f32) -> Option<Rgb> {
    if !(distance.is_finite() && distance > 0.0 && color.is_finite()) {
        return None;
    }
    let c = color.clamp(Rgb::splat(1e-6), Rgb::ONE);
    let sigma = -c.map(f32::ln) / distance;
    (sigma.max_element() > 0.0).then_some(sigma)
}

impl Material {
    /// True when some ray queries may pass through the surface.
    pub fn is_alpha_tested(&self) -> bool {
        // Coverage may also come from vertex colours, so only a cutoff of
        // 0 (or opacity) is known to keep every hit.
        match self.alpha_mode {
            AlphaMode::Opaque => false,
            AlphaMode::Mask { cutoff } => cutoff > 0.0,
            AlphaMode::Blend => true,
        }
    }

    /// True when the material (ignoring textures) has an ideal specular lobe.
    pub fn is_ideal_specular(&self) -> bool {
        self.is_transmissive()
            || (self.metallic >= 1.0
                && self.roughness < IDEAL_SPECULAR_ROUGHNESS
                && self.metallic_roughness_texture.is_none())
    }

    /// Whether camera rays pass through the back faces of this material's
    /// triangles (`Scene::camera_hit`): single-sided (glTF's `doubleSided:
    /// false`, the default) and not glass, whose back face is the inside of
    /// its solid.
    pub fn culls_back_faces(&self) -> bool {
        !self.double_sided && !self.is_transmissive()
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
        if self.unlit {
            return Bsdf::Lambertian(Lambertian { albedo: Rgb::ZERO });
        }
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
            p.specular_color,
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
        // Checked in each arm: checking the arms' merged result made LLVM
        // keep it in memory and read it back wider than it was written (a
        // store-forwarding stall, 15 % of this function's time on sds).
        match self {
            Bsdf::Lambertian(b) => b.sample(wo, u).filter(carries_energy),
            Bsdf::Mirror(b) => b.sample(wo).filter(carries_energy),
            Bsdf::Dielectric(b) => b.sample(wo, u_lobe).filter(carries_energy),
            Bsdf::MetallicRoughness(b) => b.sample(wo, u_lobe, u).filter(carries_energy),
        }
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

/// A finite sample of positive density and some weight.
#[inline(always)]
pub(crate) fn carries_energy(s: &BsdfSample) -> bool {
    let ok = s.wi.is_finite() && s.weight.is_finite() && s.pdf > 0.0 && s.pdf.is_finite();
    ok && s.weight.max_element() > 0.0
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The extension README's example: "only the lower left quadrant of the
    /// source image, rotated clockwise 90°" (offset (0, 1), rotation π/2,
    /// scale ½); v points down, so the lower left quadrant is
    /// [0, ½] × [½, 1].
    #[test]
    fn texture_transform_follows_the_extensions_worked_example() {
        let t = UvTransform::new([0.0, 1.0], std::f32::consts::FRAC_PI_2, [0.5, 0.5]).unwrap();
        let close = |a: Vec2, b: Vec2| (a - b).length() < 1e-6;
        // The image's top-left corner (uv 0,0) samples the quadrant's
        // bottom-left (0, 1); its top-right (1, 0) samples the top-left
        // (0, ½) of the quadrant: the image turned clockwise.
        assert!(close(t.apply(Vec2::new(0.0, 0.0)), Vec2::new(0.0, 1.0)));
        assert!(close(t.apply(Vec2::new(1.0, 0.0)), Vec2::new(0.0, 0.5)));
        assert!(close(t.apply(Vec2::new(0.0, 1.0)), Vec2::new(0.5, 1.0)));
        assert!(close(t.apply(Vec2::new(1.0, 1.0)), Vec2::new(0.5, 0.5)));
        // The second example flips v; the default is the identity.
        let flip = UvTransform::new([0.0, 1.0], 0.0, [1.0, -1.0]).unwrap();
        assert!(close(flip.apply(Vec2::new(0.25, 0.2)), Vec2::new(0.25, 0.8)));
        assert!(close(
            UvTransform::default().apply(Vec2::new(0.3, 0.7)),
            Vec2::new(0.3, 0.7)
        ));
        assert!(UvTransform::new([f32::NAN, 0.0], 0.0, [1.0, 1.0]).is_none());
    }

    #[test]
    fn absorption_makes_white_light_the_attenuation_colour_at_the_attenuation_distance() {
        let c = Rgb::new(0.8, 0.5, 0.1);
        let sigma = absorption_coefficient(c, 2.0).unwrap();
        let through = (-sigma * 2.0).map(f32::exp);
        assert!((through - c).abs().max_element() < 1e-6, "{through}");
        assert_eq!(absorption_coefficient(Rgb::ONE, 2.0), None);
        assert_eq!(absorption_coefficient(c, f32::INFINITY), None);
        assert_eq!(absorption_coefficient(c, 0.0), None);
    }
}
