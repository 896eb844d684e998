//! The GGX (Trowbridge–Reitz) microfacet distribution with Smith shadowing
//! and visible-normal sampling.

use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Isotropic GGX with width `alpha` (glTF: α = roughness²).
#[derive(Clone, Copy, Debug)]
pub struct Ggx {
    pub alpha: f32,
}

impl Ggx {
    /// Smallest α used: below it the lobe's density overflows `f32`.
    pub const MIN_ALPHA: f32 = 1e-3;

    pub fn from_roughness(roughness: f32) -> Self {
        Ggx {
            alpha: (roughness * roughness).max(Self::MIN_ALPHA),
        }
    }

    /// Normal distribution `D(m)` for a microfacet normal `m` (local frame).
    pub fn d(&self, m: Vec3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let t = m.z * m.z * (a2 - 1.0) + 1.0;
        a2 / (PI * t * t)
    }

    /// Smith's Λ for direction `v`.
    fn lambda(&self, v: Vec3) -> f32 {
        let cos2 = v.z * v.z;
        if cos2 <= 0.0 {
            return f32::INFINITY;
        }
        let tan2 = ((1.0 - cos2) / cos2).max(0.0);
        0.5 * ((1.0 + self.alpha * self.alpha * tan2).sqrt() - 1.0)
    }

    /// Masking of one direction.
    pub fn g1(&self, v: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(v))
    }

    /// Height-correlated masking-shadowing.
    pub fn g2(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Samples a visible normal for `wo` (`wo.z > 0`): Heitz 2018's method in
    /// the spherical-cap form of Dupuy & Benyoub 2023.
    pub fn sample_visible_normal(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let wh = Vec3::new(self.alpha * wo.x, self.alpha * wo.y, wo.z).normalize();
        let (sin_phi, cos_phi) = crate::sampling::sin_cos_turn(u.x);
        let z = (1.0 - u.y) * (1.0 + wh.z) - wh.z;
        let sin_theta = (1.0 - z * z).clamp(0.0, 1.0).sqrt();
        let c = Vec3::new(sin_theta * cos_phi, sin_theta * sin_phi, z);
        let h = c + wh;
        Vec3::new(self.alpha * h.x, self.alpha * h.y, h.z.max(0.0)).normalize_or(Vec3::Z)
    }

    /// Density of the reflected direction `wi` when `m` is sampled with
    /// `sample_visible_normal`: `G1(wo) D(m) / (4 wo.z)` for `m = h(wo, wi)`.
    pub fn reflection_pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let Some(h) = (wo + wi).try_normalize() else {
            return 0.0;
        };
        self.g1(wo) * self.d(h) / (4.0 * wo.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn d_projected_area_integrates_to_one() {
        // ∫ D(m) cos θm dm = 1, by uniform hemisphere sampling.
        for alpha in [0.05f32, 0.3, 0.8] {
            let g = Ggx { alpha };
            let mut rng = Rng::for_key(11, 0, 0);
            let n = 400_000;
            let mut s = 0.0f64;
            for _ in 0..n {
                let u = rng.uniform2();
                let z = u.x;
                let r = (1.0 - z * z).sqrt();
                let phi = 2.0 * PI * u.y;
                let m = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                s += (g.d(m) * m.z) as f64 * 2.0 * PI as f64;
            }
            let i = s / n as f64;
            let tol = if alpha < 0.1 { 0.1 } else { 0.02 };
            assert!((i - 1.0).abs() < tol, "alpha {alpha}: {i}");
        }
    }
}
