//! Radiance estimates from photon maps: the fixed-radius range estimate the
//! renderer uses (the caustic map's), its surface-bounded disc (the global
//! map's), and Jensen's k-nearest-neighbour estimate with filters.

mod fixed_radius;
mod kernel;
mod radiance;
mod surface_disc;

pub use fixed_radius::fixed_radius_estimate;
pub use kernel::Filter;
pub use radiance::{Estimate, EstimateSettings, MIN_NORMAL_COS, MIN_PHOTONS, radiance_estimate};
pub use surface_disc::{DiscEstimate, surface_disc_estimate, surface_radius2};
