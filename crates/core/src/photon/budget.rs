//! How many photons to trace, chosen from what the scene contains.

use crate::scene::Scene;

/// Photon budgets per map (emitted paths, not stored photons).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhotonSettings {
    /// Photon paths for the global map (`L [S|D]* D`).
    pub global_photons: u64,
    /// Photon paths for the caustic map (`L S+ D`), aimed at the specular
    /// objects; 0 when the scene cannot have caustics.
    pub caustic_photons: u64,
    /// Light paths for connections: traced to their first hit
    /// (`--method ptlc`) or, with `whole_light_paths`, kept whole for
    /// connections and merging (`--method vcm`); 0 for the other methods.
    pub light_vertex_paths: u64,
    /// Keep every non-specular vertex of the light paths (vcm).
    pub whole_light_paths: bool,
    /// Most bounces per photon path.
    pub max_bounces: u32,
}

impl PhotonSettings {
    /// Budgets for `scene` at the default quality: a caustic map only when
    /// a light can reach a specular surface, with more photons than the
    /// global map because caustics are sharp (Jensen).
    pub fn for_scene(scene: &Scene) -> Self {
        let global = if scene.light_sampler.is_empty() { 0 } else { 250_000 };
        let caustic = if scene.caustics_possible() { 500_000 } else { 0 };
        PhotonSettings {
            global_photons: global,
            caustic_photons: caustic,
            light_vertex_paths: 0,
            whole_light_paths: false,
            max_bounces: 64,
        }
    }

    /// Rough peak memory of one pass's photon maps (bytes): about four
    /// stored photons per emitted path (a closed room), each 24 B as traced
    /// plus 22 B in the map and 12 B of build scratch, and at most one
    /// light vertex per light path (whole light paths: the same four
    /// vertices a path, each with its tree point and index). Used to refuse budgets that cannot fit
    /// before tracing starts.
    pub fn memory_estimate(&self) -> u64 {
        const STORED_PER_PATH: u64 = 4;
        const BYTES_PER_PHOTON: u64 = 24 + 22 + 12;
        let vertex = if self.whole_light_paths {
            STORED_PER_PATH * (std::mem::size_of::<super::PathVertex>() as u64 + 12 + 4)
        } else {
            std::mem::size_of::<super::LightVertex>() as u64
        };
        self.global_photons
            .saturating_add(self.caustic_photons)
            .saturating_mul(STORED_PER_PATH * BYTES_PER_PHOTON)
            .saturating_add(self.light_vertex_paths.saturating_mul(vertex))
    }
}
