//! Photons: the compact record, tracing (pass 1) and the maps.

mod budget;
mod map;
mod record;
mod tracer;

pub use budget::PhotonSettings;
pub use map::PhotonMap;
pub use record::{Photon, PhotonPayload};
pub use tracer::{MapKind, TraceOutput, TraceSettings, caustic_emission_density, trace_photons};
