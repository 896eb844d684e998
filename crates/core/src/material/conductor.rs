//! Ideal specular reflection (a perfect mirror / smooth conductor).

use super::{BsdfSample, fresnel_schlick};
use crate::Rgb;
use glam::Vec3;

/// Mirror with Schlick Fresnel from `f0` (glTF metal: `f0` = base colour;
/// `f0 = 1` is the kit's ideal mirror, reflectance exactly 1).
#[derive(Clone, Copy, Debug)]
pub struct Mirror {
    pub f0: Rgb,
}

impl Mirror {
    pub fn sample(&self, wo: Vec3) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wi: Vec3::new(-wo.x, -wo.y, wo.z),
            weight: fresnel_schlick(self.f0, wo.z),
            pdf: 1.0,
            is_delta: true,
            eta: 1.0,
        })
    }
}
