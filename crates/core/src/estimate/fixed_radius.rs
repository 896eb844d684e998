//! The estimate the progressive renderer uses: a range query with the
//! pass's fixed radius, `L(x, ωo) ≈ Σ f(x, ωo, ω_p) Φ_p / (π r²)` over the
//! photons within `r` that arrive on the query's side of the surface.
//!
//! Progressive photon mapping (Knaus & Zwicker 2011) prescribes a radius
//! that does not depend on the photons found: the estimate is then a plain
//! average over independent passes, and its bias vanishes as `r` shrinks
//! by the schedule in `integrator/progressive.rs`. (Jensen's k-nearest
//! estimate, whose radius adapts to the photons, is [`super::radiance_estimate`].)

use super::MIN_NORMAL_COS;
use crate::Rgb;
use crate::photon::{PhotonMap, PhotonPayload};
use crate::spatial::Neighbor;
use glam::Vec3;
use std::f32::consts::PI;

/// Reflected radiance at `x` (normal `n`, on the side photons must arrive
/// from) with radius `r`; `brdf` maps a photon's incoming direction (world,
/// pointing away from the surface) and the photon to `f(x, ωo, wi)` —
/// times the photon's MIS weight, for an estimator that weights photons
/// against another technique. `buf` is scratch.
pub fn fixed_radius_estimate(
    map: &PhotonMap,
    x: Vec3,
    n: Vec3,
    r: f32,
    brdf: impl Fn(Vec3, &PhotonPayload) -> Rgb,
    buf: &mut Vec<Neighbor>,
) -> Rgb {
    if !find_within(map, x, r, buf) {
        return Rgb::ZERO;
    }
    disc_sum(map, n, r * r, buf, brdf).0 / (PI * r * r)
}

/// The photons within `r` of `x` (unsorted) into `buf`; false when there is
/// nothing to search (an empty map or no radius). Every disc estimate's
/// range query.
pub(super) fn find_within(map: &PhotonMap, x: Vec3, r: f32, buf: &mut Vec<Neighbor>) -> bool {
    if map.is_empty() || r <= 0.0 {
        return false;
    }
    buf.clear();
    map.tree.within_radius_unsorted(x.to_array(), r * r, buf);
    true
}

/// `Σ f · Φ_p` over the photons of `found` within squared radius `r2` that
/// arrive on `n`'s side ([`PhotonPayload::arrives_on`]), and how many: what
/// every disc estimate divides by its disc's area.
pub(super) fn disc_sum(
    map: &PhotonMap,
    n: Vec3,
    r2: f32,
    found: &[Neighbor],
    brdf: impl Fn(Vec3, &PhotonPayload) -> Rgb,
) -> (Rgb, usize) {
    let (mut sum, mut count) = (Rgb::ZERO, 0);
    for nb in found.iter().filter(|nb| nb.dist2 <= r2) {
        let p = map.payload(nb.index);
        if p.arrives_on(n, MIN_NORMAL_COS) {
            sum += brdf(p.wi(), p) * p.flux();
            count += 1;
        }
    }
    (sum, count)
}
