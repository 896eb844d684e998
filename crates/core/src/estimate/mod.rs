//! Radiance estimates from photon maps.

mod kernel;
mod radiance;

pub use kernel::Filter;
pub use radiance::{Estimate, EstimateSettings, MIN_NORMAL_COS, MIN_PHOTONS, radiance_estimate};
