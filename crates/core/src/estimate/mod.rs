//! Radiance estimates from photon maps: the fixed-radius range estimate the
//! renderer uses, and Jensen's k-nearest-neighbour estimate with filters.

mod fixed_radius;
mod kernel;
mod radiance;

pub use fixed_radius::fixed_radius_estimate;
pub use kernel::Filter;
pub use radiance::{Estimate, EstimateSettings, MIN_NORMAL_COS, MIN_PHOTONS, radiance_estimate};
