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
use crate::geometry::Frame;
use crate::photon::{MapKind, PhotonMap, TraceSettings, trace_photons};
use crate::scene::{Scene, ShadedHit};
use crate::spatial::{BucketKdTree, KnnHeap};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;

/// Photons a guide is built from.
pub const GUIDE_PHOTONS: usize = 64;

/// The share of continuations sampled from the BSDF.
pub const BSDF_SHARE_DEFAULT: f32 = 0.5;
#[allow(non_snake_case)]
fn BSDF_SHARE_get() -> f32 {
    static V: std::sync::OnceLock<f32> = std::sync::OnceLock::new();
    *V.get_or_init(|| {
        std::env::var("PM_BSDF_SHARE")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(BSDF_SHARE_DEFAULT)
    })
}

/// Camera vertices before this bounce are guided: guiding costs a
/// k-nearest search a vertex, and the first vertices carry most of a
/// path's variance (further bounces continue by the BSDF alone).
const GUIDED_BOUNCES: u32 = 2;

/// Cells of the hemisphere: bands of equal `cos θ` by sectors of `φ`.
const BANDS: usize = 8;
const SECTORS: usize = 16;
const CELL_SOLID_ANGLE: f32 = 2.0 * PI / (BANDS * SECTORS) as f32;

/// Fewest photons (in the hemisphere, with weight) a guide needs.
const MIN_PHOTONS: usize = 4;

/// Glossy lobes narrower than this roughness are not guided: their BSDF
/// sample already goes where their light comes from.
const MIN_ROUGHNESS: f32 = 0.2;

/// Guides precomputed at every [`GUIDE_STRIDE`]-th photon of the
/// render's indirect map, each in the frame of its photon's surface normal.
pub struct GuideMap {
    tree: BucketKdTree,
    /// Per tree point: its surface normal and guide.
    normals: Vec<Vec3>,
    guides: Vec<Guide>,
    /// A camera vertex takes the nearest guide within this distance.
    max_radius: f32,
}

/// Guides a camera vertex looks among for the nearest facing its way.
const LOOKUP_CANDIDATES: usize = 8;

/// One guide is precomputed per this many indirect photons.
const GUIDE_STRIDE: usize = 4;

impl GuideMap {
    /// Traces `paths` photon paths and precomputes guides at their
    /// indirect photons.
    pub fn trace(scene: &Scene, paths: u64, max_bounces: u32, seed: u64) -> GuideMap {
        let settings = TraceSettings {
            emitted: paths,
            max_bounces,
            seed,
            glossy_threshold: 0.0,
        };
        let traced = trace_photons(scene, MapKind::Indirect, &settings);
        let map = PhotonMap::build(&traced.photons, traced.emitted);
        let max_radius = scene.bounds.radius() * 0.1;
        let at: Vec<u32> = (0..map.len() as u32).step_by(GUIDE_STRIDE).collect();
        let built: Vec<([f32; 3], Vec3, Guide)> = at
            .par_iter()
            .map_init(
                || KnnHeap::new(GUIDE_PHOTONS),
                |heap, &i| {
                    let p = map.tree.point(i as usize);
                    let n = map.payload(i).normal();
                    (p, n, guide_at(&map, p, n, max_radius, heap))
                },
            )
            .filter(|(_, _, g)| g.n >= MIN_PHOTONS)
            .collect();
        let positions: Vec<[f32; 3]> = built.iter().map(|b| b.0).collect();
        let (tree, order) = BucketKdTree::build(&positions);
        GuideMap {
            tree,
            normals: order.iter().map(|&i| built[i as usize].1).collect(),
            guides: order.iter().map(|&i| built[i as usize].2).collect(),
            max_radius,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.guides.is_empty()
    }

    /// The guide for the camera vertex `at` (its `bounce`): the nearest
    /// precomputed one on a surface facing the same way, or `None` where
    /// guiding would not help — specular or near-specular lobes, later
    /// bounces, no guide near.
    pub fn guide(&self, bounce: u32, at: &ShadedHit, heap: &mut KnnHeap) -> Option<Guide> {
        if bounce >= GUIDED_BOUNCES || self.is_empty() || at.bsdf.is_specular_for(MIN_ROUGHNESS) {
            return None;
        }
        let n = at.sp.n_geo;
        let r = self.max_radius;
        // Of the few nearest: a search for the nearest facing guide would
        // scan every guide near a thin surface's other side.
        self.tree.nearest_k(at.hit.p.to_array(), LOOKUP_CANDIDATES, r * r, heap);
        let nb = heap
            .as_slice_unsorted()
            .iter()
            .filter(|nb| self.normals[nb.index as usize].dot(n) >= MIN_NORMAL_COS)
            .min_by(|a, b| a.dist2.total_cmp(&b.dist2))?;
        Some(self.guides[nb.index as usize])
    }
}

/// The guide at `p` (normal `n`) from the [`GUIDE_PHOTONS`] nearest photons
/// of `map` within `r` that arrived on `n`'s side, each weighted by its
/// flux, in the frame of `n`.
fn guide_at(map: &PhotonMap, p: [f32; 3], n: Vec3, r: f32, heap: &mut KnnHeap) -> Guide {
    map.tree.nearest_k(p, GUIDE_PHOTONS, r * r, heap);
    let mut g = Guide {
        frame: Frame::from_normal(n),
        ..Guide::default()
    };
    for nb in heap.as_slice_unsorted() {
        let photon = map.payload(nb.index);
        if !photon.arrives_on(n, MIN_NORMAL_COS) {
            continue;
        }
        let wi_l = g.frame.to_local(photon.wi());
        let w = luminance(photon.flux());
        if wi_l.z > 0.0 && w > 0.0 && w.is_finite() {
            g.push(cell_of(wi_l), w);
        }
    }
    g
}

/// A guide: its frame, its photons' cells and their cumulative weights.
#[derive(Clone, Copy)]
pub struct Guide {
    frame: Frame,
    cells: [u16; GUIDE_PHOTONS],
    cdf: [f32; GUIDE_PHOTONS],
    n: usize,
}

impl Default for Guide {
    fn default() -> Self {
        Guide {
            frame: Frame::from_normal(Vec3::Z),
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

    /// A direction (world) from `u_pick` and `u`.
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
        self.frame.to_world(Vec3::new(s * phi.cos(), s * phi.sin(), z))
    }

    /// The density (solid angle) of [`Self::sample`] at the world direction `wi`.
    pub fn pdf(&self, wi: Vec3) -> f32 {
        let wi_l = self.frame.to_local(wi);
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

/// The continuation's density towards `wi` (world) with `guide` mixed in.
#[inline]
pub fn mixture_pdf(bsdf_pdf: f32, guide: Option<&Guide>, wi: Vec3) -> f32 {
    match guide {
        Some(g) => BSDF_SHARE_get() * bsdf_pdf + (1.0 - BSDF_SHARE_get()) * g.pdf(wi),
        None => bsdf_pdf,
    }
}

/// A guided continuation's direction (world), the BSDF's value
/// times the cosine there over the mixture's density, and that density;
/// `None` when the sample carries nothing.
pub fn sample_guided(at: &ShadedHit, guide: &Guide, u_choice: f32, u_lobe: f32, u: Vec2) -> Option<(Vec3, Rgb, f32)> {
    let (wi, wi_l) = if u_choice < BSDF_SHARE_get() {
        let wi_l = at.bsdf.sample(at.wo_l, u_lobe, u)?.wi;
        (at.sp.frame.to_world(wi_l), wi_l)
    } else {
        let wi = guide.sample(u_lobe, u);
        (wi, at.sp.frame.to_local(wi))
    };
    let pdf = mixture_pdf(at.bsdf.pdf(at.wo_l, wi_l), Some(guide), wi);
    let f = at.eval(wi) * wi_l.z.abs();
    (pdf > 0.0 && pdf.is_finite() && f.max_element() > 0.0).then(|| (wi, f / pdf, pdf))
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
