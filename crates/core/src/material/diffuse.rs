//! Lambertian reflection, `f = ρ/π`.

use super::{BsdfSample, same_hemisphere};
use crate::Rgb;
use crate::sampling::{cosine_hemisphere, cosine_hemisphere_pdf};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

#[derive(Clone, Copy, Debug)]
pub struct Lambertian {
    pub albedo: Rgb,
}

impl Lambertian {
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if wo.z <= 0.0 || !same_hemisphere(wo, wi) {
            return Rgb::ZERO;
        }
        self.albedo * FRAC_1_PI
    }

    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || !same_hemisphere(wo, wi) {
            return 0.0;
        }
        cosine_hemisphere_pdf(wi.z)
    }

    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        let (s, usable) = self.sample_lane(wo, u);
        usable.then_some(s)
    }

    /// [`Self::sample`] without a branch: the sample, and whether it is
    /// one (`wo` above the surface, a positive density). The path
    /// tracer's lanes continue eight Lambertian vertices with it in one
    /// vectorised loop.
    #[inline(always)]
    pub(crate) fn sample_lane(&self, wo: Vec3, u: Vec2) -> (BsdfSample, bool) {
        let wi = cosine_hemisphere(u);
        let pdf = cosine_hemisphere_pdf(wi.z);
        let s = BsdfSample {
            wi,
            weight: self.albedo,
            pdf,
            is_delta: false,
            eta: 1.0,
        };
        (s, (wo.z > 0.0) & (pdf > 0.0))
    }
}
