//! Integrators and the one render loop that drives them.
//!
//! [`ProgressiveRender`] (`progressive_render.rs`) owns the pass loop for
//! every method; a method renders a pass of the image (`image_pass.rs`)
//! from per-sample radiance: the reference path tracer (`path_tracer.rs`)
//! or the photon mapper's camera paths (`photon_mapper.rs`) over a pass's
//! photon maps (`pass_maps.rs`), or path tracing with the caustic map
//! (`hybrid.rs`). They share next-event estimation
//! (`direct.rs`) and specular-chain following (`specular_chain.rs`).

mod components;
mod connections;
mod direct;
mod hybrid;
mod image_pass;
mod overrides;
mod pass_maps;
mod path_tracer;
mod photon_mapper;
mod probe;
mod progressive;
mod progressive_render;
mod settings;
mod specular_chain;
mod vcm;

pub use components::{Accumulation, Component, ComponentFilms, Components};
pub use overrides::Overrides;
pub use pass_maps::{PassMaps, TracedMaps, build_pass, initial_radii, pass_seed, trace_pass_maps};
pub use path_tracer::{PathTracerSettings, radiance as path_radiance};
pub use photon_mapper::render_pm_pass;
pub use probe::{MapProbe, Probe, ProbedPhoton, knn_radius_image, probe_pixel};
pub use progressive::radius2_scale;
pub use progressive_render::{
    Pass, PassRow, PassStats, PassSums, PhotonCache, PhotonMapperStats, PhotonPass, ProgressiveRender, RenderControl,
    RenderOutput, RowSink, render,
};
pub use settings::{
    ALPHA_RANGE, Budget, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE, Method, PhotonMapperSettings, Preset, RenderSettings,
    SettingsError, time_budget,
};

use std::sync::atomic::{AtomicU64, Ordering};

/// Non-finite values caught and zeroed by the integrators' guards since
/// the process started. Counted in debug builds only (tests run with debug
/// assertions), so a change that starts producing NaNs shows up as a
/// count in the robustness tests; release builds pay nothing.
static NONFINITE: AtomicU64 = AtomicU64::new(0);

/// Non-finite values the integrators caught and zeroed so far (counted in
/// debug-assertion builds only: always 0 in release builds).
pub fn nonfinite_count() -> u64 {
    NONFINITE.load(Ordering::Relaxed)
}

#[inline]
pub(crate) fn note_nonfinite() {
    if cfg!(debug_assertions) {
        NONFINITE.fetch_add(1, Ordering::Relaxed);
    }
}
