//! Photons: the compact record, tracing (pass 1) and the maps.

mod budget;
mod light_path;
mod light_vertex;
mod map;
mod record;
mod tracer;

pub use budget::PhotonSettings;
pub use light_path::{
    EmissionDensities, LightPartials, LightPaths, MisFactors, Partials, PathVertex, emission_densities, merges_at, mis,
    trace_light_paths,
};
pub use light_vertex::{LightVertex, LightVertices, light_vertex_density, trace_light_vertices};
pub use map::PhotonMap;
pub use record::{Photon, PhotonPayload};
pub use tracer::{MapKind, TraceOutput, TraceSettings, caustic_emission_density, trace_photons};
