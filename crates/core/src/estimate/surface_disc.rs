//! The global map's estimate: the fixed-radius estimate of
//! [`super::fixed_radius_estimate`], with the disc shrunk to end where
//! photons stored on a tilted surface begin.
//!
//! A fixed-radius estimate divides the flux of the photons it accepts by
//! `π r²`, the area of the disc — true where the surface fills the disc.
//! Where it does not, the accepted photons cover less than the disc and the
//! estimate is dark: on a sphere of radius `R ≈ r` the photons within `r`
//! (whose cap area is exactly `π r²`, Archimedes) are accepted only up to
//! the ≈ 45° normal test of [`super::MIN_NORMAL_COS`], a cap of `0.6 R²·π`
//! — 40–50 % too dark on pebbles as large as the radius; next to a wall the
//! floor's disc is cut by the wall. A photon on a tilted surface (its normal
//! neither along nor against the query's) marks where the query's own
//! surface has ended: the estimate uses the disc up to there,
//! `E = Σ Φ_p / (π r_c²)` over the accepted photons within `r_c`, with
//! `r_c` between the nearest tilted photon and the farthest accepted one
//! before it ([`surface_radius2`]), which keeps it nearly unbiased
//! on the query's surface. `r_c` is kept at least `r / 2` (a crease in a
//! coarse mesh must not make the disc empty), and photons on the back of a
//! thin surface (normal against the query's) are rejected without
//! shrinking the disc: they lie at the same places as the front's.
//!
//! Only the global map uses it: ptc's caustic merging weighs each photon
//! by `π r²` against the path tracer's density (`hybrid::merge_ratio`), so
//! the caustic estimate keeps the plain disc.

use super::MIN_NORMAL_COS;
use super::fixed_radius::{disc_sum, find_within};
use crate::Rgb;
use crate::photon::{PhotonMap, PhotonPayload};
use crate::spatial::Neighbor;
use glam::Vec3;
use std::f32::consts::PI;

/// Smallest disc, as a fraction of `r²`.
const MIN_DISC_FRACTION: f32 = 0.25;

/// A surface-disc estimate: the value, the photons it counted and the
/// squared radius of the disc it used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiscEstimate {
    pub value: Rgb,
    pub photons: usize,
    pub radius2: f32,
}

/// True when a photon stored with normal `photon_normal` lies on a surface
/// tilted against the query's normal `n`: neither within the normal test
/// nor facing the opposite way (the back of a thin surface).
#[inline]
fn on_tilted_surface(photon_normal: Vec3, n: Vec3) -> bool {
    photon_normal.dot(n).abs() < MIN_NORMAL_COS
}

/// The squared radius of the disc at a query with normal `n` and radius²
/// `r2`, given the photons `found` within `r` (unsorted): where the query's
/// surface ends — between the nearest photon on a tilted surface and the
/// farthest of the others nearer than it (the middle, by area: the edge
/// itself lies somewhere in that photon-free gap, and ending the disc at
/// the tilted photon would count the whole gap as surface) — and at least
/// `r2 / 4` (`MIN_DISC_FRACTION`).
pub fn surface_radius2(map: &PhotonMap, n: Vec3, r2: f32, found: &[Neighbor]) -> f32 {
    let tilted = |nb: &&Neighbor| on_tilted_surface(map.payload(nb.index).normal(), n);
    let nearest_tilted = found.iter().filter(tilted).map(|nb| nb.dist2).fold(r2, f32::min);
    if nearest_tilted >= r2 {
        return r2;
    }
    let farthest_before = found
        .iter()
        .filter(|nb| nb.dist2 < nearest_tilted && !tilted(nb))
        .map(|nb| nb.dist2)
        .fold(0.0, f32::max);
    (0.5 * (nearest_tilted + farthest_before)).max(r2 * MIN_DISC_FRACTION)
}

/// Reflected radiance at `x` (normal `n`) with radius at most `r`, the disc
/// ending where the surface does (module doc); `brdf` as for
/// [`super::fixed_radius_estimate`]. `buf` is scratch.
pub fn surface_disc_estimate(
    map: &PhotonMap,
    x: Vec3,
    n: Vec3,
    r: f32,
    brdf: impl Fn(Vec3, &PhotonPayload) -> Rgb,
    buf: &mut Vec<Neighbor>,
) -> DiscEstimate {
    if !find_within(map, x, r, buf) {
        return DiscEstimate {
            value: Rgb::ZERO,
            photons: 0,
            radius2: r * r,
        };
    }
    let rc2 = surface_radius2(map, n, r * r, buf);
    let (sum, photons) = disc_sum(map, n, rc2, buf, brdf);
    DiscEstimate {
        value: sum / (PI * rc2),
        photons,
        radius2: rc2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::fixed_radius_estimate;
    use crate::photon::Photon;
    use crate::rng::Rng;
    use crate::sampling::uniform_sphere;

    /// `n` photons of equal flux spread uniformly (Poisson) over a surface
    /// of `area`, placed by `place`: irradiance `n·flux/area` everywhere.
    /// Each arrives straight along its normal.
    fn field(n: usize, flux: f32, place: impl Fn(&mut Rng) -> (Vec3, Vec3)) -> PhotonMap {
        let mut rng = Rng::for_key(7, 1, 2);
        let photons: Vec<Photon> = (0..n)
            .map(|_| {
                let (p, normal) = place(&mut rng);
                Photon::new(p, normal, normal, Rgb::splat(flux))
            })
            .collect();
        PhotonMap::build(&photons, 1)
    }

    fn mean_over(queries: &[(Vec3, Vec3)], mut f: impl FnMut(Vec3, Vec3) -> f32) -> f32 {
        queries.iter().map(|&(x, n)| f(x, n)).sum::<f32>() / queries.len() as f32
    }

    /// Irradiance on a sphere about as small as the radius (r = 0.9 R): the
    /// plain disc is ≈ 26 % dark (it counts the cap within the normal test,
    /// 0.6 πR², over πr²); the surface disc reads the field's value.
    #[test]
    fn a_sphere_as_small_as_the_radius_is_not_darkened() {
        let (big_r, count, flux) = (1.0f32, 200_000, 1e-3);
        let truth = count as f32 * flux / (4.0 * PI * big_r * big_r);
        let map = field(count, flux, |rng| {
            let d = uniform_sphere(rng.uniform2());
            (d * big_r, d)
        });
        let mut rng = Rng::for_key(9, 0, 0);
        let queries: Vec<(Vec3, Vec3)> = (0..400)
            .map(|_| {
                let d = uniform_sphere(rng.uniform2());
                (d * big_r, d)
            })
            .collect();
        let r = 0.9 * big_r;
        let mut buf = Vec::new();
        let plain = mean_over(&queries, |x, n| {
            fixed_radius_estimate(&map, x, n, r, |_, _| Rgb::ONE, &mut buf).x
        });
        let surface = mean_over(&queries, |x, n| {
            surface_disc_estimate(&map, x, n, r, |_, _| Rgb::ONE, &mut buf).value.x
        });
        assert!(plain < 0.8 * truth, "plain disc {plain} vs {truth}");
        assert!(
            (surface / truth - 1.0).abs() < 0.03,
            "surface disc {surface} vs {truth}"
        );
    }

    /// A floor meeting a wall at a right angle: at floor points closer to
    /// the wall than the radius the plain disc is cut by the wall; the
    /// surface disc ends at the wall's photons and reads the floor's value.
    /// On open floor both agree exactly.
    #[test]
    fn a_disc_next_to_a_wall_ends_at_the_wall() {
        // Floor y = 0 over x, z ∈ [0, 4]; wall x = 0 over y, z ∈ [0, 4].
        let (count, flux) = (200_000, 1e-3);
        let truth = (count / 2) as f32 * flux / 16.0;
        let map = field(count, flux, |rng| {
            let (a, b) = (4.0 * rng.uniform(), 4.0 * rng.uniform());
            match rng.uniform() < 0.5 {
                true => (Vec3::new(a, 0.0, b), Vec3::Y),
                false => (Vec3::new(0.0, a, b), Vec3::X),
            }
        });
        let r = 0.2;
        let mut rng = Rng::for_key(3, 0, 0);
        let near_wall: Vec<(Vec3, Vec3)> = (0..400)
            .map(|_| {
                (
                    Vec3::new(0.05 + 0.1 * rng.uniform(), 0.0, 1.0 + 2.0 * rng.uniform()),
                    Vec3::Y,
                )
            })
            .collect();
        let mut buf = Vec::new();
        let plain = mean_over(&near_wall, |x, n| {
            fixed_radius_estimate(&map, x, n, r, |_, _| Rgb::ONE, &mut buf).x
        });
        let surface = mean_over(&near_wall, |x, n| {
            surface_disc_estimate(&map, x, n, r, |_, _| Rgb::ONE, &mut buf).value.x
        });
        assert!(plain < 0.85 * truth, "plain disc {plain} vs {truth}");
        assert!(
            (surface / truth - 1.0).abs() < 0.05,
            "surface disc {surface} vs {truth}"
        );
        let open = Vec3::new(2.0, 0.0, 2.0);
        let a = fixed_radius_estimate(&map, open, Vec3::Y, r, |_, _| Rgb::ONE, &mut buf);
        let b = surface_disc_estimate(&map, open, Vec3::Y, r, |_, _| Rgb::ONE, &mut buf);
        assert_eq!(a, b.value);
        assert_eq!(b.radius2, r * r);
    }

    /// A thin two-sided sheet lit from both sides: photons on its back lie
    /// where the front's do and are rejected, but do not shrink the disc.
    #[test]
    fn the_back_of_a_thin_sheet_does_not_shrink_the_disc() {
        let map = field(50_000, 1e-3, |rng| {
            let p = Vec3::new(rng.uniform(), 0.0, rng.uniform());
            (p, if rng.uniform() < 0.5 { Vec3::Y } else { -Vec3::Y })
        });
        let mut buf = Vec::new();
        let e = surface_disc_estimate(&map, Vec3::new(0.5, 0.0, 0.5), Vec3::Y, 0.1, |_, _| Rgb::ONE, &mut buf);
        assert_eq!(e.radius2, 0.1 * 0.1);
        let plain = fixed_radius_estimate(&map, Vec3::new(0.5, 0.0, 0.5), Vec3::Y, 0.1, |_, _| Rgb::ONE, &mut buf);
        assert_eq!(e.value, plain);
    }
}
