//! Smooth dielectric interface (glass) with exact unpolarised Fresnel.

use super::BsdfSample;
use crate::Rgb;
use glam::Vec3;

/// Exact Fresnel reflectance for unpolarised light at a smooth interface.
/// `cos_i` is the cosine on the incident side (sign tells the side: positive
/// = outside, where the IOR is 1), `ior` the interior IOR. Returns
/// `(F, cos_t, eta)` with `eta = η_t/η_i` and `cos_t ≥ 0`; `F = 1` under
/// total internal reflection.
pub fn fresnel_dielectric(cos_i: f32, ior: f32) -> (f32, f32, f32) {
    let (eta, cos_i) = if cos_i >= 0.0 {
        (ior, cos_i)
    } else {
        (1.0 / ior, -cos_i)
    };
    let cos_i = cos_i.min(1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return (1.0, 0.0, eta);
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    (0.5 * (rs * rs + rp * rp), cos_t, eta)
}

#[derive(Clone, Copy, Debug)]
pub struct Dielectric {
    pub ior: f32,
}

impl Dielectric {
    pub fn new(ior: f32) -> Self {
        // An IOR of exactly 1 is an invisible interface; keep it well defined.
        let ior = if ior.is_finite() && ior > 0.0 { ior } else { 1.5 };
        Dielectric { ior }
    }

    /// Chooses reflection with probability F, refraction otherwise, so the
    /// weight is 1 either way (before the η² radiance scale, which the caller
    /// applies to radiance but not to photon flux).
    pub fn sample(&self, wo: Vec3, u_lobe: f32) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let (f, cos_t, eta) = fresnel_dielectric(wo.z, self.ior);
        if u_lobe < f {
            return Some(BsdfSample {
                wi: Vec3::new(-wo.x, -wo.y, wo.z),
                weight: Rgb::ONE,
                pdf: f,
                is_delta: true,
                eta: 1.0,
            });
        }
        // Refraction: tangential part scales by 1/eta, normal flips side.
        let wi = Vec3::new(-wo.x / eta, -wo.y / eta, -cos_t.copysign(wo.z));
        Some(BsdfSample {
            wi: wi.normalize_or_zero(),
            weight: Rgb::ONE,
            pdf: 1.0 - f,
            is_delta: true,
            eta,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_known_values() {
        // Normal incidence: ((n-1)/(n+1))^2 = 0.04 for n = 1.5, from either side.
        assert!((fresnel_dielectric(1.0, 1.5).0 - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(-1.0, 1.5).0 - 0.04).abs() < 1e-6);
        // Total internal reflection beyond the critical angle (41.8° inside glass).
        let c = (50.0f32).to_radians().cos();
        assert_eq!(fresnel_dielectric(-c, 1.5).0, 1.0);
        // Brewster angle: p-polarised reflectance vanishes, F = rs²/2.
        let tb = 1.5f32.atan();
        let (f, _, _) = fresnel_dielectric(tb.cos(), 1.5);
        assert!(f > 0.0 && f < 0.1);
    }

    #[test]
    fn refraction_obeys_snell() {
        let d = Dielectric::new(1.5);
        let theta = 0.6f32;
        let wo = Vec3::new(theta.sin(), 0.0, theta.cos());
        // u_lobe = 0.999 picks refraction.
        let s = d.sample(wo, 0.999).unwrap();
        assert!(s.wi.z < 0.0);
        let sin_t = (s.wi.x * s.wi.x + s.wi.y * s.wi.y).sqrt();
        assert!((theta.sin() - 1.5 * sin_t).abs() < 1e-5);
        assert!((s.wi.length() - 1.0).abs() < 1e-5);
        assert!((s.eta - 1.5).abs() < 1e-6);
    }
}
