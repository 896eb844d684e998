//! Photon-guided path sampling (Jensen 1995, "Importance Driven Path
//! Tracing using the Photon Map"): at a diffuse or rough camera vertex the
//! photons nearby tell where its indirect light comes from, and the path
//! continues by a mixture of the BSDF's sample and a sample of those
//! directions. Where a room is lit through a small bright region — a lamp
//! shade's opening, a sunlit patch — BSDF sampling alone finds it rarely
//! and brings its light back as fireflies; the photons that reached the
//! vertex came through it, so the guided half of the samples goes there.
//! The estimator stays unbiased: every weight divides by the mixture's
//! density, and every MIS weight that reads the continuation's density
//! (the light sample's, the emitter hit's, ptc's caustic merging) reads
//! the mixture's.
//!
//! The guide at a vertex: the [`GUIDE_PHOTONS`] nearest photons of the
//! render's *indirect* map (photons that arrived from another
//! non-specular surface: direct light is the light sample's to find),
//! each weighted by the light it sends towards the camera
//! (`f(ωo, ωi) Φ`, the product with the BSDF), binned into equal-area
//! cells of the hemisphere about the shading normal; a guided direction
//! picks a photon by weight and is uniform in its cell, so the density is
//! the cell's share of the weight over the cell's solid angle (Jensen's
//! hemisphere grid, with the cells' weights read off the photons instead
//! of stored). The BSDF keeps half the samples ([`BSDF_SHARE`], as
//! Cycles' guiding), so a poor guide costs at most half the samples.

use crate::Rgb;
use crate::color::luminance;
use crate::estimate::MIN_NORMAL_COS;
use crate::photon::{MapKind, PhotonMap, TraceSettings, trace_photons};
use crate::scene::{Scene, ShadedHit};
use crate::spatial::KnnHeap;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Photons a guide is built from.
pub const GUIDE_PHOTONS: usize = 32;

/// The share of continuations sampled from the BSDF.
pub const BSDF_SHARE: f32 = 0.5;

/// Camera vertices before this bounce are guided: guiding costs a
/// k-nearest search a vertex, and the first vertices carry most of a
/// path's variance (further bounces continue by the BSDF alone).
const GUIDED_BOUNCES: u32 = 2;

/// Cells of the hemisphere: bands of equal `cos θ` by sectors of `φ`.
const BANDS: usize = 16;
const SECTORS: usize = 32;
const CELL_SOLID_ANGLE: f32 = 2.0 * PI / (BANDS * SECTORS) as f32;

/// Fewest photons (in the hemisphere, with weight) a guide needs.
const MIN_PHOTONS: usize = 4;

/// Glossy lobes narrower than this roughness are not guided: their BSDF
/// sample already goes where their light comes from.
const MIN_ROUGHNESS: f32 = 0.2;

/// The render's indirect photons, for guides.
pub struct GuideMap {
    map: PhotonMap,
    /// Photons farther than this do not guide.
    max_radius: f32,
}

impl GuideMap {
    /// Traces `paths` photon paths and keeps their indirect photons.
    pub fn trace(scene: &Scene, paths: u64, max_bounces: u32, seed: u64) -> GuideMap {
        let settings = TraceSettings {
            emitted: paths,
            max_bounces,
            seed,
            glossy_threshold: 0.0,
        };
        let traced = trace_photons(scene, MapKind::Indirect, &settings);
        GuideMap {
            map: PhotonMap::build(&traced.photons, traced.emitted),
            max_radius: scene.bounds.radius() * 0.1,
        }
    }

    pub fn len(&self) -> usize {
        self.map.len()
    }

    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }

    pub fn memory_bytes(&self) -> usize {
        self.map.memory_bytes()
    }

    /// The guide at the camera vertex `at`, or `None` where it would not
    /// help: specular or near-specular lobes, too few photons near.
    pub fn guide(&self, bounce: u32, at: &ShadedHit, heap: &mut KnnHeap) -> Option<Guide> {
        if bounce >= GUIDED_BOUNCES
            || self.map.is_empty()
            || at.bsdf.is_specular_for(MIN_ROUGHNESS)
            || at.bsdf.is_transmissive()
        {
            return None;
        }
        let r = self.max_radius;
        self.map.tree.nearest_k(at.hit.p.to_array(), GUIDE_PHOTONS, r * r, heap);
        let mut g = Guide::default();
        for nb in heap.as_slice_unsorted() {
            let photon = self.map.payload(nb.index);
            if !photon.arrives_on(at.sp.n_geo, MIN_NORMAL_COS) {
                continue;
            }
            let wi = photon.wi();
            let wi_l = at.sp.frame.to_local(wi);
            let w = luminance(at.eval_photon(wi) * photon.flux());
            if wi_l.z > 0.0 && w > 0.0 && w.is_finite() {
                g.push(cell_of(wi_l), w);
            }
        }
        (g.n >= MIN_PHOTONS).then_some(g)
    }
}

/// A vertex's guide: its photons' cells and their cumulative weights.
#[derive(Clone, Copy)]
pub struct Guide {
    cells: [u16; GUIDE_PHOTONS],
    cdf: [f32; GUIDE_PHOTONS],
    n: usize,
}

impl Default for Guide {
    fn default() -> Self {
        Guide {
            cells: [0; GUIDE_PHOTONS],
            cdf: [0.0; GUIDE_PHOTONS],
            n: 0,
        }
    }
}

impl Guide {
    fn push(&mut self, cell: u16, w: f32) {
        let before = if self.n == 0 { 0.0 } else { self.cdf[self.n - 1] };
        self.cells[self.n] = cell;
        self.cdf[self.n] = before + w;
        self.n += 1;
    }

    fn total(&self) -> f32 {
        self.cdf[self.n - 1]
    }

    /// A direction (shading frame) from `u_pick` and `u`.
    pub fn sample(&self, u_pick: f32, u: Vec2) -> Vec3 {
        let target = u_pick * self.total();
        let j = self.cdf[..self.n]
            .iter()
            .position(|&c| c > target)
            .unwrap_or(self.n - 1);
        let cell = self.cells[j] as usize;
        let (band, sector) = (cell / SECTORS, cell % SECTORS);
        let z = (band as f32 + u.x) / BANDS as f32;
        let phi = 2.0 * PI * (sector as f32 + u.y) / SECTORS as f32;
        let s = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(s * phi.cos(), s * phi.sin(), z)
    }

    /// The density (solid angle) of [`Self::sample`] at `wi_l`.
    pub fn pdf(&self, wi_l: Vec3) -> f32 {
        if wi_l.z <= 0.0 {
            return 0.0;
        }
        let cell = cell_of(wi_l);
        let mut w = 0.0;
        let mut before = 0.0;
        for j in 0..self.n {
            if self.cells[j] == cell {
                w += self.cdf[j] - before;
            }
            before = self.cdf[j];
        }
        w / (self.total() * CELL_SOLID_ANGLE)
    }
}

/// The cell of a direction in the upper hemisphere (shading frame).
fn cell_of(wi_l: Vec3) -> u16 {
    let band = ((wi_l.z * BANDS as f32) as usize).min(BANDS - 1);
    let phi = wi_l.y.atan2(wi_l.x);
    let phi = if phi < 0.0 { phi + 2.0 * PI } else { phi };
    let sector = ((phi / (2.0 * PI) * SECTORS as f32) as usize).min(SECTORS - 1);
    (band * SECTORS + sector) as u16
}

/// The continuation's density at `wi_l` with `guide` mixed in.
#[inline]
pub fn mixture_pdf(bsdf_pdf: f32, guide: Option<&Guide>, wi_l: Vec3) -> f32 {
    match guide {
        Some(g) => BSDF_SHARE * bsdf_pdf + (1.0 - BSDF_SHARE) * g.pdf(wi_l),
        None => bsdf_pdf,
    }
}

/// A guided continuation's direction (shading frame), the BSDF's value
/// times the cosine there over the mixture's density, and that density;
/// `None` when the sample carries nothing.
pub fn sample_guided(at: &ShadedHit, guide: &Guide, u_choice: f32, u_lobe: f32, u: Vec2) -> Option<(Vec3, Rgb, f32)> {
    let wi_l = if u_choice < BSDF_SHARE {
        at.bsdf.sample(at.wo_l, u_lobe, u)?.wi
    } else {
        guide.sample(u_lobe, u)
    };
    let pdf = mixture_pdf(at.bsdf.pdf(at.wo_l, wi_l), Some(guide), wi_l);
    let wi = at.sp.frame.to_world(wi_l);
    let f = at.eval(wi) * wi_l.z.abs();
    (pdf > 0.0 && pdf.is_finite() && f.max_element() > 0.0).then(|| (wi_l, f / pdf, pdf))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn guide_of(cells_weights: &[(u16, f32)]) -> Guide {
        let mut g = Guide::default();
        for &(c, w) in cells_weights {
            g.push(c, w);
        }
        g
    }

    /// The guide's density is the density of its sampler, and integrates
    /// to one over the hemisphere (uniform directions measure it).
    #[test]
    fn a_guides_density_is_its_samplers() {
        let g = guide_of(&[(3, 1.0), (40, 2.5), (3, 0.5), (71, 0.25)]);
        let mut rng = Rng::for_key(1, 2, 3);
        let n = 200_000;
        let mut mean_inv = 0.0f64;
        for _ in 0..n {
            let d = g.sample(rng.uniform(), rng.uniform2());
            assert!((d.length() - 1.0).abs() < 1e-4 && d.z >= 0.0);
            let p = g.pdf(d);
            assert!(p > 0.0, "a sampled direction has density");
            mean_inv += 1.0 / p as f64;
        }
        // E[1/p] over the sampler is the solid angle of its support: the
        // three cells used.
        let support = 3.0 * CELL_SOLID_ANGLE as f64;
        assert!((mean_inv / n as f64 / support - 1.0).abs() < 0.01);
        let mut integral = 0.0f64;
        for _ in 0..n {
            let z = rng.uniform();
            let phi = 2.0 * PI * rng.uniform();
            let s = (1.0 - z * z).sqrt();
            integral += g.pdf(Vec3::new(s * phi.cos(), s * phi.sin(), z)) as f64 * 2.0 * std::f64::consts::PI;
        }
        assert!((integral / n as f64 - 1.0).abs() < 0.01, "{}", integral / n as f64);
        assert_eq!(g.pdf(Vec3::new(0.0, 0.6, -0.8)), 0.0);
    }

    #[test]
    fn cells_cover_the_hemisphere_once() {
        let mut rng = Rng::for_key(4, 5, 6);
        let mut counts = [0u32; BANDS * SECTORS];
        let n = 5_120_000;
        for _ in 0..n {
            let z = rng.uniform();
            let phi = 2.0 * PI * rng.uniform();
            let s = (1.0 - z * z).sqrt();
            counts[cell_of(Vec3::new(s * phi.cos(), s * phi.sin(), z)) as usize] += 1;
        }
        let expect = n as f32 / counts.len() as f32;
        // Equal areas: each cell gets its share of uniform directions.
        assert!(
            counts.iter().all(|&c| (c as f32 / expect - 1.0).abs() < 0.05),
            "{counts:?}"
        );
    }
}
