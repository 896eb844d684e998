//! The photon-map radiance estimate (Jensen):
//!
//! `L(x, ωo) ≈ Σ_p f(x, ωo, ω_p) Φ_p w(|x − x_p|)` over the k nearest
//! photons within a maximum radius, with `w` a filter normalised over the
//! disc (`kernel.rs`). The disc's radius is the distance to the k-th
//! photon, or the maximum radius when fewer were found. Fewer than
//! [`MIN_PHOTONS`] photons give zero (too little to estimate from).

use super::kernel::Filter;
use crate::Rgb;
use crate::photon::PhotonMap;
use crate::spatial::KnnHeap;
use glam::Vec3;

/// Default [`EstimateSettings::min_normal_cos`]: photons stored on surfaces
/// tilted more than ≈45° from the query surface belong to another surface.
pub const MIN_NORMAL_COS: f32 = 0.7;

/// Below this many photons the estimate is zero.
pub const MIN_PHOTONS: usize = 5;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimateSettings {
    /// Photons to gather (k).
    pub k: usize,
    /// Largest search radius (world units).
    pub max_radius: f32,
    pub filter: Filter,
    /// Reject photons whose stored surface normal has a cosine below this
    /// with the query normal (photons from another surface: thin walls,
    /// corners). `-1` disables the test.
    pub min_normal_cos: f32,
}

impl Default for EstimateSettings {
    fn default() -> Self {
        EstimateSettings {
            k: 100,
            max_radius: f32::INFINITY,
            filter: Filter::Box,
            min_normal_cos: MIN_NORMAL_COS,
        }
    }
}

/// Result of one estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub radiance: Rgb,
    /// Photons within the disc (before rejection).
    pub found: usize,
    /// Radius of the disc used.
    pub radius: f32,
}

/// Reflected radiance at `x` (normal `n`, on the side photons must arrive
/// from) towards the direction implied by `brdf`, which maps a photon's
/// incoming direction `wi` (world, pointing away from the surface) to
/// `f(x, ωo, wi)`.
pub fn radiance_estimate(
    map: &PhotonMap,
    x: Vec3,
    n: Vec3,
    brdf: impl Fn(Vec3) -> Rgb,
    settings: &EstimateSettings,
    heap: &mut KnnHeap,
) -> Estimate {
    let none = Estimate {
        radiance: Rgb::ZERO,
        found: 0,
        radius: 0.0,
    };
    if map.is_empty() {
        return none;
    }
    let max_r2 = settings.max_radius * settings.max_radius;
    map.tree.nearest_k(x.to_array(), settings.k, max_r2, heap);
    let found = heap.len();
    if found < MIN_PHOTONS {
        return Estimate { found, ..none };
    }
    let r2 = if heap.is_full() { heap.max_dist2() } else { max_r2 };
    if !(r2 > 0.0 && r2.is_finite()) {
        return Estimate { found, ..none };
    }
    let mut l = Rgb::ZERO;
    for nb in heap.as_slice_unsorted() {
        let p = map.payload(nb.index);
        if !p.arrives_on(n, settings.min_normal_cos) {
            continue;
        }
        let wi = p.wi();
        l += brdf(wi) * p.flux() * settings.filter.weight(nb.dist2, r2);
    }
    Estimate {
        radiance: if l.is_finite() { l } else { Rgb::ZERO },
        found,
        radius: r2.sqrt(),
    }
}
