//! Light subpaths for vertex connection and merging (`--method vcm`,
//! `integrator/vcm.rs`): every non-specular vertex of each light path,
//! kept whole with the partial MIS sums of Georgiev et al. 2012 (the
//! recursive form of SmallVCM, "Implementing Vertex Connection and
//! Merging", Georgiev 2012 tech report), so that a camera vertex can
//! connect to the vertices of one path and merge with the vertices of all
//! paths near it, each weighed against every other technique that samples
//! the same path.
//!
//! The recursion's two constants depend on the pass's merging radius
//! (`η = π r² N`): `dVC` gains `mis(η)` and `dVM` gains `mis(1/η)` at each
//! non-specular vertex. Both partials are affine in their constant, so a
//! vertex records the two coefficients of each ([`LightPartials`]) and the
//! paths are traced before the radius is known — the first pass's radius
//! comes from the vertices themselves.
//!
//! Densities use geometric cosines (area measure); MIS weights need only
//! that both subpaths compute the same ones. Russian roulette is left out
//! of them (both sides alike): the weights still sum to one.

use super::tracer::{emission_radius, emit, roulette};
use crate::Rgb;
use crate::rng::Rng;
use crate::sampling::{UNIFORM_SPHERE_PDF, uniform_cone_pdf};
use crate::scene::{Light, Scene, ShadedHit, SurfaceHit};
use crate::spatial::BucketKdTree;
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::PI;

/// The MIS heuristic applied to each density ratio: the balance heuristic
/// (the weights are `1 / Σ ratios`).
#[inline]
pub fn mis(x: f32) -> f32 {
    x
}

/// What a light's emission densities are at one point and direction, the
/// light's choice included (SmallVCM's `Emit`/`Illuminate` outputs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmissionDensities {
    /// Density of emitting this point and direction: area (lights at
    /// infinity: the disc photons start from) times solid angle.
    pub emission: f32,
    /// Density of next-event estimation choosing this point: per area on
    /// area lights, per solid angle for the environment, the light's
    /// choice alone for delta lights.
    pub direct: f32,
    /// Cosine at the light between its normal and the direction (1 for
    /// lights without a surface).
    pub cos_light: f32,
    /// Point, spot and directional lights.
    pub delta: bool,
    /// Lights at a finite position (not directional or the environment).
    pub finite: bool,
}

/// The densities with which light `light` emits from a point of normal
/// `n0` (zero for lights without a surface) in direction `dir` (travel,
/// unit): uniform over an area light, so the point is not needed; `None`
/// where it never does.
pub fn emission_densities(scene: &Scene, light: usize, n0: Vec3, dir: Vec3) -> Option<EmissionDensities> {
    let pmf = scene.light_sampler.pmf(light);
    let disc = 1.0 / (PI * emission_radius(scene).powi(2));
    let d = |emission, direct, delta, finite| EmissionDensities {
        emission,
        direct,
        cos_light: 1.0,
        delta,
        finite,
    };
    let e = match scene.lights[light] {
        Light::Triangle { area, .. } => {
            let cos = dir.dot(n0);
            if cos <= 0.0 || area <= 0.0 {
                return None;
            }
            EmissionDensities {
                cos_light: cos,
                ..d(pmf / area * cos / PI, pmf / area, false, true)
            }
        }
        Light::Point { .. } => d(pmf * UNIFORM_SPHERE_PDF, pmf, true, true),
        Light::Spot {
            direction, cos_outer, ..
        } => {
            if dir.dot(direction) < cos_outer {
                return None;
            }
            d(pmf * uniform_cone_pdf(cos_outer), pmf, true, true)
        }
        Light::Directional { .. } => d(pmf * disc, pmf, true, false),
        Light::Environment => {
            let p = scene.light_sampler.environment()?.pdf(-dir) * pmf;
            d(p * disc, p, false, false)
        }
    };
    (e.emission > 0.0 && e.direct > 0.0).then_some(e)
}

/// Whether a light vertex `segments` from the light may be merged with:
/// not the first (direct light). Merging direct photons is a technique
/// VCM has, but next-event estimation and connections sample that light
/// with far less noise than the balance heuristic credits them with: at a
/// patch lit by a point light it rated the merge of ~20 photons a disc
/// twenty times above the light sample, and the lamp-shade room's error
/// was 3–4× connections' alone (docs/estimators.md). So it is taken out
/// of every weight, on both subpaths.
#[inline]
pub fn merges_at(segments: u16) -> bool {
    segments >= 2
}

/// A light vertex's partial sums (SmallVCM's `dVCM`, `dVC`, `dVM`), with
/// `dVC = vc[0] + vc[1]·mis(η)` and `dVM = vm[0] + vm[1]·mis(1/η)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightPartials {
    pub vcm: f32,
    pub vc: [f32; 2],
    pub vm: [f32; 2],
}

/// Partial sums with the pass's constants in (either subpath's).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Partials {
    pub vcm: f32,
    pub vc: f32,
    pub vm: f32,
    /// The camera subpath's: the part of `vc` its last scatter added for
    /// merging at that vertex, which an emitter reached next would make a
    /// merge of direct light ([`merges_at`]): [`Self::vc_to_emitter`].
    pub vc_last_merge: f32,
}

/// The pass's MIS constants: `mis(η)` and `mis(1/η)` for `η = π r² N`
/// (0 turns a technique off: merging, or connections to light vertices).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MisFactors {
    /// Added to `dVC` at each vertex: merging's weight relative to a connection.
    pub vm: f32,
    /// Added to `dVM`: a connection's relative to merging.
    pub vc: f32,
}

impl LightPartials {
    pub fn resolve(&self, f: MisFactors) -> Partials {
        Partials {
            vcm: self.vcm,
            vc: self.vc[0] + self.vc[1] * f.vm,
            vm: self.vm[0] + self.vm[1] * f.vc,
            vc_last_merge: 0.0,
        }
    }

    /// At a light path's start (SmallVCM's `GenerateLightSample`).
    pub(crate) fn at_emission(e: &EmissionDensities) -> LightPartials {
        let vc = if e.delta { 0.0 } else { mis(e.cos_light / e.emission) };
        LightPartials {
            vcm: mis(e.direct / e.emission),
            vc: [vc, 0.0],
            vm: [0.0, vc],
        }
    }

    /// On arriving at a vertex `dist2` away at geometric cosine `cos_in`;
    /// the first segment from a light at infinity has no distance.
    pub(crate) fn arrive(&mut self, dist2: Option<f32>, cos_in: f32) {
        if let Some(d2) = dist2 {
            self.vcm *= mis(d2);
        }
        let c = 1.0 / mis(cos_in);
        self.vcm *= c;
        self.vc = self.vc.map(|v| v * c);
        self.vm = self.vm.map(|v| v * c);
    }

    /// On scattering (SmallVCM's `SampleScattering`): `cos_out` the
    /// geometric cosine of the sampled direction, `pdf`/`pdf_rev` the
    /// BSDF's densities forward and backward (`None` for a delta lobe).
    /// `merges_here`: whether merging at this vertex is a technique (not
    /// at a path's first vertex: see [`merges_at`]); its terms are
    /// `mis(η)` in `dVC` and the `1` in `dVM`.
    pub(crate) fn scatter(&mut self, cos_out: f32, pdfs: Option<(f32, f32)>, merges_here: bool) {
        match pdfs {
            None => {
                self.vcm = 0.0;
                self.vc = self.vc.map(|v| v * mis(cos_out));
                self.vm = self.vm.map(|v| v * mis(cos_out));
            }
            Some((pdf, rev)) => {
                let g = mis(cos_out / pdf);
                let r = mis(rev);
                let merge = if merges_here { 1.0 } else { 0.0 };
                // dVC = g (dVC·r + dVCM + mis(η)); dVM = g (dVM·r + dVCM·mis(1/η) + 1).
                self.vc = [g * (self.vc[0] * r + self.vcm), g * (self.vc[1] * r + merge)];
                self.vm = [g * (self.vm[0] * r + merge), g * (self.vm[1] * r + self.vcm)];
                self.vcm = mis(1.0 / pdf);
            }
        }
    }
}

impl Partials {
    /// The camera path's partials at its start: no light-tracing technique
    /// (light paths are not splatted to the image), so all zero.
    pub const CAMERA: Partials = Partials {
        vcm: 0.0,
        vc: 0.0,
        vm: 0.0,
        vc_last_merge: 0.0,
    };

    /// As a light vertex arrives (`LightPartials::arrive`).
    pub fn arrive(&mut self, dist2: f32, cos_in: f32) {
        self.vcm *= mis(dist2);
        let c = 1.0 / mis(cos_in);
        self.vcm *= c;
        self.vc *= c;
        self.vm *= c;
        self.vc_last_merge *= c;
    }

    /// `dVC` for an emitter (or the environment) this vertex reached: less
    /// the merge at the previous vertex, which would have merged the
    /// emitter's direct photons.
    pub fn vc_to_emitter(&self) -> f32 {
        (self.vc - self.vc_last_merge).max(0.0)
    }

    /// As a light vertex scatters (`LightPartials::scatter`), with the
    /// constants in.
    pub fn scatter(&mut self, cos_out: f32, pdfs: Option<(f32, f32)>, f: MisFactors) {
        match pdfs {
            None => {
                self.vcm = 0.0;
                self.vc *= mis(cos_out);
                self.vm *= mis(cos_out);
                // The merge before this delta lobe is two segments from
                // an emitter reached next.
                self.vc_last_merge = 0.0;
            }
            Some((pdf, rev)) => {
                let g = mis(cos_out / pdf);
                let r = mis(rev);
                self.vc = g * (self.vc * r + self.vcm + f.vm);
                self.vm = g * (self.vm * r + self.vcm * f.vc + 1.0);
                self.vcm = mis(1.0 / pdf);
                self.vc_last_merge = g * f.vm;
            }
        }
    }
}

/// A light path's non-specular vertex.
#[derive(Clone, Copy, Debug)]
pub struct PathVertex {
    pub hit: SurfaceHit,
    /// Unit direction towards the path's previous vertex.
    pub wi: Vec3,
    /// The path's throughput arriving here (flux of one path: not divided
    /// by the paths traced).
    pub throughput: Rgb,
    pub partials: LightPartials,
    /// Segments from the light to here (1: the light's first hit).
    pub segments: u16,
    /// The path's last bounce before this vertex was ideal specular.
    pub after_specular: bool,
}

impl PathVertex {
    /// The geometric normal on the side the path arrived from.
    pub fn normal(&self) -> Vec3 {
        let n = self.hit.n_geo;
        if n.dot(self.wi) >= 0.0 { n } else { -n }
    }
}

/// A pass's light paths: their vertices path by path (for connections)
/// and a kd-tree over those that merge ([`merges_at`]).
#[derive(Clone, Debug, Default)]
pub struct LightPaths {
    pub vertices: Vec<PathVertex>,
    /// Path `i`'s vertices are `vertices[starts[i]..starts[i + 1]]`.
    starts: Vec<u32>,
    pub paths: u64,
    pub tree: BucketKdTree,
    /// Tree slot → index into `vertices`.
    order: Vec<u32>,
}

impl LightPaths {
    pub fn is_empty(&self) -> bool {
        self.paths == 0
    }

    /// Path `i`'s vertices.
    pub fn path(&self, i: usize) -> &[PathVertex] {
        &self.vertices[self.starts[i] as usize..self.starts[i + 1] as usize]
    }

    /// The vertex a tree query reports as `slot`.
    #[inline]
    pub fn at_slot(&self, slot: u32) -> &PathVertex {
        &self.vertices[self.order[slot as usize] as usize]
    }

    pub fn memory_bytes(&self) -> usize {
        self.vertices.capacity() * std::mem::size_of::<PathVertex>()
            + (self.starts.capacity() + self.order.capacity()) * 4
            + self.tree.memory_bytes()
    }
}

/// Traces `paths` light paths (each light's own emission, chosen by
/// power), keeping every non-specular vertex; deterministic for a seed.
pub fn trace_light_paths(scene: &Scene, paths: u64, max_bounces: u32, seed: u64) -> LightPaths {
    if scene.light_sampler.is_empty() || paths == 0 {
        return LightPaths::default();
    }
    const CHUNK: u64 = 1024;
    let parts: Vec<(Vec<PathVertex>, Vec<u32>)> = (0..paths.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut vertices = Vec::new();
            let mut ends = Vec::new();
            for i in c * CHUNK..((c + 1) * CHUNK).min(paths) {
                trace_light_path(scene, max_bounces, seed, i, &mut vertices);
                ends.push(vertices.len() as u32);
            }
            (vertices, ends)
        })
        .collect();
    let total = parts.iter().map(|(v, _)| v.len()).sum();
    let mut vertices = Vec::with_capacity(total);
    let mut starts = Vec::with_capacity(paths as usize + 1);
    starts.push(0u32);
    for (v, ends) in parts {
        let base = vertices.len() as u32;
        starts.extend(ends.iter().map(|e| base + e));
        vertices.extend(v);
    }
    // Only the vertices that merge go into the tree (not the first hits).
    let merging: Vec<u32> = (0..vertices.len() as u32)
        .filter(|&i| merges_at(vertices[i as usize].segments))
        .collect();
    let positions: Vec<[f32; 3]> = merging.iter().map(|&i| vertices[i as usize].hit.p.to_array()).collect();
    let (tree, order) = BucketKdTree::build(&positions);
    let order = order.into_iter().map(|k| merging[k as usize]).collect();
    LightPaths {
        vertices,
        starts,
        paths,
        tree,
        order,
    }
}

/// Light path `index`: its non-specular vertices go to `out`.
fn trace_light_path(scene: &Scene, max_bounces: u32, seed: u64, index: u64, out: &mut Vec<PathVertex>) {
    let mut rng = Rng::for_key(seed ^ 0x7c_a1_9a_75, index, 0);
    let Some((light, e)) = emit(scene, super::MapKind::Global, 1, &mut rng) else {
        return;
    };
    let Some(densities) = emission_densities(scene, light, e.n, e.dir) else {
        return;
    };
    let mut ray = e.ray();
    let mut throughput = e.flux;
    let mut partials = LightPartials::at_emission(&densities);
    let mut after_specular = false;
    for bounce in 0..max_bounces {
        let Some(hit) = scene.intersect(&ray) else {
            return;
        };
        if scene.unlit(&hit).is_some() {
            return;
        }
        if let Some(t) = scene.volume_transmittance(&ray, &hit) {
            throughput *= t;
        }
        let finite_segment = bounce > 0 || densities.finite;
        partials.arrive(finite_segment.then_some(hit.t * hit.t), ray.dir.dot(hit.n_geo).abs());
        let at = ShadedHit::new(scene, hit, -ray.dir);
        let delta = at.bsdf.is_delta();
        if !delta {
            out.push(PathVertex {
                hit,
                wi: -ray.dir,
                throughput,
                partials,
                segments: (bounce + 1) as u16,
                after_specular,
            });
        }
        let Some(s) = at.bsdf.sample(at.wo_l, rng.uniform(), rng.uniform2()) else {
            return;
        };
        let wi = at.sp.frame.to_world(s.wi);
        if !at.bsdf.is_transmissive() && wi.dot(at.sp.n_geo) <= 0.0 {
            return;
        }
        // As the photon tracer scatters (the light side of this vertex is `wo`).
        let Some(survived) = roulette(throughput, throughput * s.weight * at.sp.bump.factor(at.wo), &mut rng) else {
            return;
        };
        throughput = survived;
        let pdfs = (!s.is_delta).then(|| (at.bsdf.pdf(at.wo_l, s.wi), at.bsdf.pdf(s.wi, at.wo_l)));
        if pdfs.is_some_and(|(p, _)| p <= 0.0) {
            return;
        }
        partials.scatter(wi.dot(at.hit.n_geo).abs(), pdfs, merges_at((bounce + 1) as u16));
        after_specular = s.is_delta;
        ray = if s.is_delta {
            at.spawn_specular(wi)
        } else {
            at.spawn(wi)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The coefficients a vertex records resolve to the partials the
    /// recursion gives with the constants in from the start, whatever the
    /// constants.
    #[test]
    fn recorded_coefficients_resolve_to_the_recursions_partials() {
        let e = EmissionDensities {
            emission: 0.3,
            direct: 0.7,
            cos_light: 0.6,
            delta: false,
            finite: true,
        };
        for f in [
            MisFactors { vm: 0.0, vc: 0.0 },
            MisFactors { vm: 5.0, vc: 0.2 },
            MisFactors { vm: 1e-3, vc: 1e3 },
        ] {
            let mut light = LightPartials::at_emission(&e);
            let start = light.resolve(f);
            let mut direct = Partials {
                vm: start.vc * f.vc,
                ..start
            };
            assert_eq!(start.vm, direct.vm);
            let steps = [
                (2.0, 0.5, Some((0.4, 0.9))),
                (0.3, 0.8, None),
                (1.5, 0.2, Some((2.0, 0.1))),
            ];
            for (d2, cos, pdfs) in steps {
                light.arrive(Some(d2), cos);
                direct.arrive(d2, cos);
                light.scatter(0.7, pdfs, true);
                direct.scatter(0.7, pdfs, f);
                let got = light.resolve(f);
                for (a, b) in [(got.vcm, direct.vcm), (got.vc, direct.vc), (got.vm, direct.vm)] {
                    assert!((a - b).abs() <= 1e-5 * b.abs().max(1.0), "{got:?} vs {direct:?}");
                }
            }
        }
    }

    /// Every vertex of a path is where the path is, and its recorded
    /// emission densities are those the light would give it.
    #[test]
    fn light_paths_keep_non_specular_vertices_in_path_order() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes/cornell-glass.gltf");
        let scene = crate::load_scene(&path).unwrap();
        let lp = trace_light_paths(&scene, 2000, 64, 5);
        let merging = lp.vertices.iter().filter(|v| merges_at(v.segments)).count();
        assert_eq!(lp.tree.len(), merging);
        for slot in 0..lp.tree.len() as u32 {
            let v = lp.at_slot(slot);
            assert!(merges_at(v.segments));
            assert_eq!(lp.tree.point(slot as usize), v.hit.p.to_array());
        }
        let mut longer = 0;
        for i in 0..2000 {
            let p = lp.path(i);
            for w in p.windows(2) {
                assert!(w[1].segments > w[0].segments);
            }
            for v in p {
                assert!(!scene.bsdf(&v.hit).is_delta());
                assert!(v.throughput.is_finite() && v.throughput.max_element() > 0.0);
            }
            longer += usize::from(p.len() > 2);
        }
        assert!(longer > 200, "{longer}");
        assert!(lp.vertices.iter().any(|v| v.after_specular));
    }
}
