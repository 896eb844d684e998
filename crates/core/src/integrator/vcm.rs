//! Vertex connection and merging (`--method vcm`; Georgiev et al. 2012,
//! "Light Transport Simulation with Vertex Connection and Merging", and
//! Hachisuka et al. 2012's UPS): each pass traces one light path per
//! camera sample of a pixel (`photon/light_path.rs`), then every camera
//! path, at each non-specular vertex,
//! - samples a light (next-event estimation),
//! - connects to every vertex of one light path (a shadow ray each),
//! - merges with the vertices of all light paths within `r` (the photons
//!   of a global map, stored at every non-specular hit),
//!
//! and counts the emitters it reaches. Every technique that can sample a
//! path is weighed against all others by the balance heuristic, from the
//! recursive partial sums both subpaths carry (SmallVCM's `dVCM`, `dVC`,
//! `dVM`), so the image is consistent (unbiased but for the merges'
//! kernel, whose radius shrinks with the passes as in progressive photon
//! mapping) and each path goes to whichever technique samples it best:
//! light arriving through a small bright patch to merging, direct light
//! to light sampling, glossy reflection of lights to BSDF sampling.
//!
//! Left out, with their techniques taken out of every weight: light
//! tracing to the camera (the camera subpath starts with zero partials)
//! and the first camera vertex's delta-lobe chains are followed like any
//! other. The η² of refraction is the path tracer's (`continue_path`).

use super::components::{Component, Components};
use super::image_pass::LANES;
use super::path_tracer::{PathTracerSettings, Throughput, continue_path};
use super::photon_mapper::Scratch;
use crate::Rgb;
use crate::estimate::MIN_NORMAL_COS;
use crate::geometry::Ray;
use crate::photon::{LightPaths, MisFactors, Partials, PathVertex, emission_densities, merges_at, mis};
use crate::rng::Rng;
use crate::scene::{LightSample, Scene, ShadedHit, SurfaceHit, visible};
use glam::Vec3;
use std::f32::consts::PI;

/// A pass's merging and connecting: its light paths and the constants of
/// its radius.
#[derive(Clone, Copy)]
pub(super) struct Vcm<'a> {
    scene: &'a Scene,
    paths: &'a LightPaths,
    radius: f32,
    factors: MisFactors,
    /// `1 / (π r² N)`: a merged vertex's kernel and the paths' count.
    merge_norm: f32,
    max_bounces: u32,
}

impl<'a> Vcm<'a> {
    /// `merging` off leaves connections and light sampling: a
    /// bidirectional path tracer without light tracing, equal to the path
    /// tracer in expectation.
    pub fn new(scene: &'a Scene, paths: &'a LightPaths, radius: f32, merging: bool, max_bounces: u32) -> Self {
        let eta = PI * radius * radius * paths.paths as f32;
        let merging = merging && eta > 0.0 && !paths.tree.is_empty();
        Vcm {
            scene,
            paths,
            radius,
            factors: MisFactors {
                vm: if merging { mis(eta) } else { 0.0 },
                vc: if eta > 0.0 { mis(1.0 / eta) } else { 0.0 },
            },
            merge_norm: if merging { 1.0 / eta } else { 0.0 },
            max_bounces,
        }
    }

    /// The light path a camera sample connects to: any of the pass's,
    /// uniformly (each is an independent sample of the light's paths).
    fn pick_path(&self, rng: &mut Rng) -> Option<&'a [PathVertex]> {
        if self.paths.is_empty() {
            return None;
        }
        let i = (rng.next_u32() as u64 * self.paths.paths) >> 32;
        Some(self.paths.path(i as usize))
    }

    /// The weight of an emitter at `hit` reached along `dir` by a camera
    /// path with partials `d` (1 from the camera: no other technique).
    fn emitter_weight(&self, hit: &SurfaceHit, dir: Vec3, d: &Partials) -> f32 {
        let Some(light) = hit.light else {
            return 1.0;
        };
        match emission_densities(self.scene, light as usize, hit.n_geo, -dir) {
            Some(e) => 1.0 / (1.0 + mis(e.direct) * d.vcm + mis(e.emission) * d.vc_to_emitter()),
            None => 1.0,
        }
    }

    /// The environment's radiance along `dir`, weighted.
    fn environment(&self, dir: Vec3, d: &Partials) -> Rgb {
        let sampler = &self.scene.light_sampler;
        let (Some(env), Some(i)) = (sampler.environment(), sampler.environment_index()) else {
            return Rgb::ZERO;
        };
        let w = match emission_densities(self.scene, i, Vec3::ZERO, -dir) {
            Some(e) => 1.0 / (1.0 + mis(e.direct) * d.vcm + mis(e.emission) * d.vc_to_emitter()),
            None => 1.0,
        };
        env.radiance(dir) * w
    }

    /// One light sample at `at`, weighted against BSDF sampling, the
    /// connections and the merges that sample the same path.
    fn light_sample(&self, at: &ShadedHit, d: &Partials, rng: &mut Rng) -> Rgb {
        let scene = self.scene;
        let (u_light, u) = (rng.uniform(), rng.uniform2());
        let Some(ls) = scene.sample_li(at.hit.p, u_light, u) else {
            return Rgb::ZERO;
        };
        let wi_l = at.sp.frame.to_local(ls.wi);
        let f = at.bsdf.eval(at.wo_l, wi_l) * at.sp.bump.factor(ls.wi);
        let (n, scale) = (at.sp.n_geo, at.hit.offset_scale);
        if !(ls.wi.dot(n) > 0.0 && f.max_element() > 0.0 && visible(scene, at.hit.p, n, scale, ls.p_light, ls.n_light))
        {
            return Rgb::ZERO;
        }
        let w = self.light_sample_weight(at, &ls, wi_l, d);
        f * wi_l.z.abs() * ls.li * (w / ls.pdf)
    }

    /// SmallVCM's `DirectIllumination` weight.
    fn light_sample_weight(&self, at: &ShadedHit, ls: &LightSample, wi_l: Vec3, d: &Partials) -> f32 {
        let Some(e) = emission_densities(self.scene, ls.light, ls.n_light, -ls.wi) else {
            return 0.0;
        };
        let cos_x = ls.wi.dot(at.hit.n_geo).abs();
        // The light emitting towards `x`, per area at `x`, over light
        // sampling choosing the light's point (for a light at a point,
        // both share it: its choice alone).
        let dist2 = if e.delta && e.finite {
            (ls.p_light - at.hit.p).length_squared()
        } else {
            1.0
        };
        let ratio = e.emission * cos_x / (ls.pdf * e.cos_light * dist2);
        let w_light = if ls.is_delta {
            0.0
        } else {
            mis(at.bsdf.pdf(at.wo_l, wi_l) / ls.pdf)
        };
        // No `mis(η)` term: merging at `x` would merge direct light.
        let w_camera = mis(ratio) * (d.vcm + d.vc * mis(at.bsdf.pdf(wi_l, at.wo_l)));
        1.0 / (w_light + 1.0 + w_camera)
    }

    /// Connections from `at` (the camera path's `bounce`-th vertex) to
    /// the vertices of `path`, each weighted.
    fn connect(&self, at: &ShadedHit, d: &Partials, path: &[PathVertex], bounce: u32) -> Rgb {
        let mut sum = Rgb::ZERO;
        for y in path {
            if y.segments as u32 + bounce + 1 > self.max_bounces {
                break;
            }
            sum += self.connect_one(at, d, y);
        }
        sum
    }

    /// SmallVCM's `ConnectVertices`.
    fn connect_one(&self, at: &ShadedHit, d: &Partials, y: &PathVertex) -> Rgb {
        let to = y.hit.p - at.hit.p;
        let dist2 = to.length_squared();
        let w = to / dist2.sqrt();
        if !(dist2 > 0.0 && w.dot(at.sp.n_geo) > 0.0) {
            return Rgb::ZERO;
        }
        let w_l = at.sp.frame.to_local(w);
        let f_camera = at.bsdf.eval(at.wo_l, w_l) * at.sp.bump.factor(w);
        if f_camera.max_element() <= 0.0 {
            return Rgb::ZERO;
        }
        let ys = ShadedHit::new(self.scene, y.hit, -w);
        if y.wi.dot(ys.sp.n_geo) <= 0.0 {
            return Rgb::ZERO;
        }
        let f_light = ys.eval_photon(y.wi);
        if f_light.max_element() <= 0.0 {
            return Rgb::ZERO;
        }
        let weight = self.connection_weight(at, d, y, &ys);
        let (scale, n) = (at.hit.offset_scale, at.sp.n_geo);
        if !visible(self.scene, at.hit.p, n, scale, y.hit.p, ys.sp.n_geo) {
            return Rgb::ZERO;
        }
        let cos_y = w.dot(y.hit.n_geo).abs();
        f_camera * f_light * y.throughput * (w_l.z.abs() * cos_y / dist2 * weight)
    }

    /// The weight of the connection from camera vertex `at` (partials `d`)
    /// to light vertex `y`, shaded as `ys` (seen from `at`).
    fn connection_weight(&self, at: &ShadedHit, d: &Partials, y: &PathVertex, ys: &ShadedHit) -> f32 {
        let to = y.hit.p - at.hit.p;
        let dist2 = to.length_squared();
        let w = to / dist2.sqrt();
        let w_l = at.sp.frame.to_local(w);
        let (cos_x, cos_y) = (w.dot(at.hit.n_geo).abs(), w.dot(y.hit.n_geo).abs());
        let y_wi_l = ys.sp.frame.to_local(y.wi);
        let camera_pdf_a = at.bsdf.pdf(at.wo_l, w_l) * cos_y / dist2;
        let light_pdf_a = ys.bsdf.pdf(y_wi_l, ys.wo_l) * cos_x / dist2;
        let yp = y.partials.resolve(self.factors);
        let f = self.factors;
        let merge_at_y = if merges_at(y.segments) { f.vm } else { 0.0 };
        let w_light = mis(camera_pdf_a) * (merge_at_y + yp.vcm + yp.vc * mis(ys.bsdf.pdf(ys.wo_l, y_wi_l)));
        let w_camera = mis(light_pdf_a) * (f.vm + d.vcm + d.vc * mis(at.bsdf.pdf(w_l, at.wo_l)));
        1.0 / (w_light + 1.0 + w_camera)
    }

    /// The weight of merging light vertex `y` at camera vertex `at`
    /// (partials `d`).
    fn merge_weight(&self, at: &ShadedHit, d: &Partials, y: &PathVertex) -> f32 {
        let f = self.factors;
        let wi_l = at.sp.frame.to_local(y.wi);
        let yp = y.partials.resolve(f);
        let w_light = yp.vcm * f.vc + yp.vm * mis(at.bsdf.pdf(at.wo_l, wi_l));
        let w_camera = d.vcm * f.vc + d.vm * mis(at.bsdf.pdf(wi_l, at.wo_l));
        1.0 / (w_light + 1.0 + w_camera)
    }

    /// The light vertices within `r` of `at` merged, each weighted, by
    /// the component its path makes at the camera's first vertex
    /// (`caustic` for those whose last bounce was specular); light paths
    /// of one segment (direct light) are not merged ([`merges_at`]).
    fn merge(&self, at: &ShadedHit, d: &Partials, bounce: u32, scratch: &mut Scratch) -> Merged {
        let mut out = Merged::default();
        if self.merge_norm == 0.0 {
            return out;
        }
        let buf = &mut scratch.buf;
        buf.clear();
        let r2 = self.radius * self.radius;
        self.paths.tree.within_radius_unsorted(at.hit.p.to_array(), r2, buf);
        let n = at.sp.n_geo;
        for nb in buf.iter() {
            let y = self.paths.at_slot(nb.index);
            // The tree holds only vertices that merge (`merges_at`).
            if y.segments as u32 + bounce + 1 > self.max_bounces
                || y.wi.dot(n) <= 0.0
                || y.normal().dot(n) < MIN_NORMAL_COS
            {
                continue;
            }
            let value = at.eval_photon(y.wi);
            if value.max_element() <= 0.0 {
                continue;
            }
            let l = value * y.throughput * (self.merge_norm * self.merge_weight(at, d, y));
            match y.after_specular {
                true => out.caustic += l,
                false => out.indirect += l,
            }
        }
        out
    }

    /// The radiance along a camera ray, by component.
    fn radiance(&self, ray: Ray, pt: &PathTracerSettings, rng: &mut Rng, scratch: &mut Scratch) -> Components {
        let mut path = CameraPath {
            c: Components::default(),
            first_specular: false,
        };
        let light_path = self.pick_path(rng);
        let mut ray = ray;
        let mut t = Throughput::new();
        let mut d = Partials::CAMERA;
        let mut hit = SurfaceHit::placeholder();
        // From the camera or after a delta lobe (what sees an unlit surface).
        let mut after_delta = true;
        for bounce in 0..=pt.max_bounces {
            let found = if bounce == 0 {
                self.scene.camera_hit(&mut ray, &mut hit)
            } else {
                self.scene.intersect_into(&ray, &mut hit)
            };
            if !found {
                path.add(bounce, Technique::Emission, t.beta * self.environment(ray.dir, &d));
                break;
            }
            if let Some(tr) = self.scene.volume_transmittance(&ray, &hit) {
                t.beta *= tr;
            }
            if let Some(c) = self.scene.unlit(&hit) {
                // Seen by camera paths only: from the camera or after delta lobes.
                if after_delta {
                    path.add(bounce, Technique::Emission, t.beta * c);
                }
                break;
            }
            d.arrive(hit.t * hit.t, ray.dir.dot(hit.n_geo).abs());
            if hit.light.is_some() {
                let le = self.scene.emitted(&hit, -ray.dir);
                if le.max_element() > 0.0 {
                    let w = self.emitter_weight(&hit, ray.dir, &d);
                    path.add(bounce, Technique::Emission, t.beta * le * w);
                }
            }
            if bounce == pt.max_bounces {
                break;
            }
            let at = ShadedHit::new(self.scene, hit, -ray.dir);
            if bounce == 0 {
                path.first_specular = at.bsdf.is_delta();
            }
            if !at.bsdf.is_delta() {
                path.add(bounce, Technique::LightSample, t.beta * self.light_sample(&at, &d, rng));
                if let Some(lp) = light_path {
                    path.add(
                        bounce,
                        Technique::Connection,
                        t.beta * self.connect(&at, &d, lp, bounce),
                    );
                }
                let m = self.merge(&at, &d, bounce, scratch);
                path.add_merged(bounce, t.beta, m);
            }
            let Some((next, mis_data)) = continue_path(&at, &mut t, bounce, pt, rng) else {
                break;
            };
            let pdfs = mis_data.map(|_| {
                let wi_l = at.sp.frame.to_local(next.dir);
                (at.bsdf.pdf(at.wo_l, wi_l), at.bsdf.pdf(wi_l, at.wo_l))
            });
            if pdfs.is_some_and(|(p, _)| p <= 0.0) {
                break;
            }
            d.scatter(next.dir.dot(at.hit.n_geo).abs(), pdfs, self.factors);
            after_delta = pdfs.is_none();
            ray = next;
        }
        path.c.zero_nonfinite();
        path.c
    }
}

/// Merged light by component (see [`Vcm::merge`]).
#[derive(Clone, Copy, Default)]
struct Merged {
    caustic: Rgb,
    indirect: Rgb,
}

/// How a contribution was made.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Technique {
    Emission,
    LightSample,
    Connection,
}

/// A camera path's components as they add up.
struct CameraPath {
    c: Components,
    first_specular: bool,
}

impl CameraPath {
    /// The component of a contribution made by `technique` at the path's
    /// vertex `bounce` (an emission at `bounce` was reached from `bounce − 1`).
    fn component(&self, bounce: u32, technique: Technique) -> Component {
        match (bounce, technique) {
            (0, Technique::Emission) => Component::Emitted,
            _ if self.first_specular => Component::SpecularChain,
            (1, Technique::Emission) | (0, Technique::LightSample) => Component::Direct,
            _ => Component::Indirect,
        }
    }

    fn add(&mut self, bounce: u32, technique: Technique, l: Rgb) {
        *self.c.get_mut(self.component(bounce, technique)) += l;
    }

    fn add_merged(&mut self, bounce: u32, beta: Rgb, m: Merged) {
        if bounce > 0 || self.first_specular {
            let c = if self.first_specular {
                Component::SpecularChain
            } else {
                Component::Indirect
            };
            *self.c.get_mut(c) += beta * (m.caustic + m.indirect);
            return;
        }
        self.c.caustic += beta * m.caustic;
        self.c.indirect += beta * m.indirect;
    }
}

/// The radiance along each lane's ray, by component (zero for an empty lane).
pub(super) fn radiance(
    vcm: &Vcm,
    pt: &PathTracerSettings,
    rays: [Option<Ray>; LANES],
    rngs: &mut [Rng; LANES],
    scratch: &mut Scratch,
) -> [Components; LANES] {
    let mut out = [Components::default(); LANES];
    for ((ray, rng), c) in rays.into_iter().zip(rngs.iter_mut()).zip(out.iter_mut()) {
        if let Some(ray) = ray {
            *c = vcm.radiance(ray, pt, rng, scratch);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrator::path_tracer::radiance as path_radiance;
    use crate::photon::{LightPartials, trace_light_paths};

    /// Mean and standard error of the mean of `values`.
    fn mean_and_error(values: &[f64]) -> (f64, f64) {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, (var / n).sqrt())
    }

    /// With merging off, vcm is a bidirectional path tracer without light
    /// tracing — light sampling, connections to every vertex of a light
    /// path, emitter hits, weighed by the same partial sums — which samples
    /// the paths the path tracer samples: over the same camera rays their
    /// means agree within their noise, with an area light (cornell-diffuse)
    /// and with a point light in a shade (lamp-shade, where connections
    /// carry most of the light).
    #[test]
    fn without_merging_the_mean_is_the_path_tracers() {
        for (name, n) in [("cornell-diffuse", 200_000u64), ("lamp-shade", 200_000)] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../tests/scenes/{name}.gltf"));
            let scene = crate::load_scene(&path).unwrap();
            let paths = trace_light_paths(&scene, 4096, 64, 7);
            let pt = PathTracerSettings::default();
            let vcm = Vcm::new(&scene, &paths, 0.05, false, pt.max_bounces);
            assert_eq!(vcm.merge_norm, 0.0);
            let size = (64, 48);
            let mut scratch = Scratch::new();
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for i in 0..n {
                let mut rng = Rng::for_key(11, i, 0);
                let film = glam::Vec2::new(rng.uniform() * size.0 as f32, rng.uniform() * size.1 as f32);
                let ray = scene.camera.generate_ray(film, size);
                let l = vcm.radiance(ray, &pt, &mut rng, &mut scratch).total();
                a.push((l.x + l.y + l.z) as f64);
                let l = path_radiance(&scene, ray, &pt, &mut rng);
                b.push((l.x + l.y + l.z) as f64);
            }
            // Paired by camera ray, so the image's own variation cancels.
            let diff: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
            let (d, sigma) = mean_and_error(&diff);
            let (mb, _) = mean_and_error(&b);
            assert!(d.abs() < 4.0 * sigma, "{name}: vcm − pt = {d} ± {sigma} of {mb}");
            // The check has power: the noise is a per cent or two at most.
            assert!(sigma < 0.02 * mb, "{name}: ±{sigma} of {mb}");
        }
    }

    /// A full path from the camera: its surface vertices `x₁ … xₙ`
    /// (camera ray, then BSDF samples) and a point `z` on a light that
    /// `xₙ` sees (a light sample: `ls`), with the emitter's hit for an
    /// area light.
    struct FullPath {
        origin: Vec3,
        xs: Vec<SurfaceHit>,
        ls: LightSample,
        z_hit: Option<SurfaceHit>,
    }

    fn full_path(scene: &Scene, n: usize, rng: &mut Rng) -> Option<FullPath> {
        let size = (64, 48);
        let film = glam::Vec2::new(rng.uniform() * size.0 as f32, rng.uniform() * size.1 as f32);
        let mut ray = scene.camera.generate_ray(film, size);
        let origin = ray.origin;
        let mut xs = Vec::new();
        for _ in 0..n {
            let hit = scene.intersect(&ray)?;
            let at = ShadedHit::new(scene, hit, -ray.dir);
            if hit.light.is_some() || at.bsdf.is_delta() {
                return None;
            }
            xs.push(hit);
            let s = at.sample(rng.uniform(), rng.uniform2())?;
            ray = at.spawn(s.wi);
        }
        let last = ShadedHit::new(
            scene,
            *xs.last()?,
            (xs.len().checked_sub(2).map_or(origin, |i| xs[i].p) - xs.last()?.p).normalize(),
        );
        let ls = scene.sample_li(last.hit.p, rng.uniform(), rng.uniform2())?;
        let (p, n_geo, scale) = (last.hit.p, last.sp.n_geo, last.hit.offset_scale);
        if ls.wi.dot(n_geo) <= 0.0 || !visible(scene, p, n_geo, scale, ls.p_light, ls.n_light) {
            return None;
        }
        let z_hit = match ls.is_delta {
            true => None,
            false => Some(
                scene
                    .intersect(&last.spawn(ls.wi))
                    .filter(|h| h.light == Some(ls.light as u32))?,
            ),
        };
        Some(FullPath { origin, xs, ls, z_hit })
    }

    /// The unit direction from `a` to `b` and the squared distance.
    fn towards(a: Vec3, b: Vec3) -> (Vec3, f32) {
        let d = b - a;
        (d.normalize(), d.length_squared())
    }

    impl FullPath {
        /// The point before `xs[i]` on the camera side.
        fn before(&self, i: usize) -> Vec3 {
            if i == 0 { self.origin } else { self.xs[i - 1].p }
        }

        /// The point after `xs[i]` on the light side.
        fn after(&self, i: usize) -> Vec3 {
            self.xs.get(i + 1).map_or(self.ls.p_light, |h| h.p)
        }

        /// The camera subpath's partials at `xs[j]` and its shading there.
        fn camera(&self, scene: &Scene, f: MisFactors, j: usize) -> (Partials, ShadedHit) {
            let mut d = Partials::CAMERA;
            for i in 0..=j {
                let (dir, d2) = towards(self.before(i), self.xs[i].p);
                d.arrive(d2, dir.dot(self.xs[i].n_geo).abs());
                if i == j {
                    break;
                }
                let at = ShadedHit::new(scene, self.xs[i], -dir);
                let (wi, _) = towards(self.xs[i].p, self.after(i));
                let wi_l = at.sp.frame.to_local(wi);
                let pdfs = (at.bsdf.pdf(at.wo_l, wi_l), at.bsdf.pdf(wi_l, at.wo_l));
                d.scatter(wi.dot(at.hit.n_geo).abs(), Some(pdfs), f);
            }
            let (dir, _) = towards(self.before(j), self.xs[j].p);
            (d, ShadedHit::new(scene, self.xs[j], -dir))
        }

        /// The light subpath's vertex at `xs[m]` (traced from `z` back
        /// along the path); `None` where a light path cannot sample the
        /// path (a BSDF density of zero on the way).
        fn light_vertex(&self, scene: &Scene, m: usize) -> Option<PathVertex> {
            let n = self.xs.len();
            let (z, nz) = (self.ls.p_light, self.ls.n_light);
            let (dir0, _) = towards(z, self.xs[n - 1].p);
            let e = emission_densities(scene, self.ls.light, nz, dir0).expect("the light emits towards xₙ");
            let mut lp = LightPartials::at_emission(&e);
            let mut i = n - 1;
            loop {
                let from = self.after(i);
                let (dir, d2) = towards(from, self.xs[i].p);
                let finite = i + 1 < n || e.finite;
                lp.arrive(finite.then_some(d2), dir.dot(self.xs[i].n_geo).abs());
                let segments = (n - i) as u16;
                if i == m {
                    return Some(PathVertex {
                        hit: self.xs[i],
                        wi: -dir,
                        throughput: Rgb::ONE,
                        partials: lp,
                        segments,
                        after_specular: false,
                    });
                }
                let at = ShadedHit::new(scene, self.xs[i], -dir);
                let (wi, _) = towards(self.xs[i].p, self.xs[i - 1].p);
                let wi_l = at.sp.frame.to_local(wi);
                let pdfs = (at.bsdf.pdf(at.wo_l, wi_l), at.bsdf.pdf(wi_l, at.wo_l));
                if pdfs.0 <= 0.0 {
                    return None;
                }
                lp.scatter(wi.dot(at.hit.n_geo).abs(), Some(pdfs), merges_at(segments));
                i -= 1;
            }
        }

        /// Every technique's weight for this path, as vcm computes it:
        /// the emitter hit (area lights), the light sample at `xₙ`, the
        /// connections `x_j`–`x_{j+1}` and the merges at `x_j` of light
        /// paths of at least two segments; `None` where a light path
        /// cannot sample the path.
        fn weights(&self, scene: &Scene, vcm: &Vcm) -> Option<Vec<f32>> {
            let n = self.xs.len();
            let f = vcm.factors;
            let mut w = Vec::new();
            if let Some(z_hit) = &self.z_hit {
                let (mut d, at) = self.camera(scene, f, n - 1);
                let (dir, d2) = towards(at.hit.p, z_hit.p);
                let wi_l = at.sp.frame.to_local(dir);
                let pdfs = (at.bsdf.pdf(at.wo_l, wi_l), at.bsdf.pdf(wi_l, at.wo_l));
                d.scatter(dir.dot(at.hit.n_geo).abs(), Some(pdfs), f);
                d.arrive(d2, dir.dot(z_hit.n_geo).abs());
                w.push(vcm.emitter_weight(z_hit, dir, &d));
            }
            let (d, at) = self.camera(scene, f, n - 1);
            w.push(vcm.light_sample_weight(&at, &self.ls, at.sp.frame.to_local(self.ls.wi), &d));
            for j in 0..n - 1 {
                let (d, at) = self.camera(scene, f, j);
                let y = self.light_vertex(scene, j + 1)?;
                let ys = ShadedHit::new(scene, y.hit, (at.hit.p - y.hit.p).normalize());
                w.push(vcm.connection_weight(&at, &d, &y, &ys));
                w.push(vcm.merge_weight(&at, &d, &self.light_vertex(scene, j)?));
            }
            Some(w)
        }
    }

    impl FullPath {
        /// The balance heuristic's weights of the same techniques, in the
        /// same order, from the path's densities multiplied out vertex by
        /// vertex (merging: `η` times the light subpath's density of the
        /// merged vertex), without the partial sums.
        fn oracle_weights(&self, scene: &Scene, eta: f32) -> Vec<f32> {
            let n = self.xs.len();
            let light = self.ls.light;
            let pmf = scene.light_sampler.pmf(light);
            let (z, nz) = (self.ls.p_light, self.ls.n_light);
            // Area density of `b` sampled from `a` along a solid-angle density.
            let area = |pdf_w: f32, a: Vec3, b: &SurfaceHit| {
                let (d, d2) = towards(a, b.p);
                pdf_w * d.dot(b.n_geo).abs() / d2
            };
            let bsdf_pdf = |i: usize, from: Vec3, to: Vec3| {
                let at = ShadedHit::new(scene, self.xs[i], (from - self.xs[i].p).normalize());
                at.bsdf
                    .pdf(at.wo_l, at.sp.frame.to_local((to - self.xs[i].p).normalize()))
            };
            // Camera: xs[i + 1] (z for the last) sampled from xs[i].
            let pf: Vec<f32> = (0..n)
                .map(|i| {
                    let pdf = bsdf_pdf(i, self.before(i), self.after(i));
                    match &self.z_hit {
                        _ if i + 1 < n => area(pdf, self.xs[i].p, &self.xs[i + 1]),
                        Some(zh) => area(pdf, self.xs[i].p, zh),
                        None => 0.0,
                    }
                })
                .collect();
            // Light: xs[i − 1] sampled from xs[i].
            let pb: Vec<f32> = (1..n)
                .map(|i| {
                    area(
                        bsdf_pdf(i, self.after(i), self.xs[i - 1].p),
                        self.xs[i].p,
                        &self.xs[i - 1],
                    )
                })
                .collect();
            let (to_x, _) = towards(z, self.xs[n - 1].p);
            let (p_start, p_dir) = match scene.lights[light] {
                crate::scene::Light::Triangle { area: a, .. } => (pmf / a, to_x.dot(nz) / PI),
                _ => (pmf, crate::sampling::UNIFORM_SPHERE_PDF),
            };
            let p_emit = p_start * area(p_dir, z, &self.xs[n - 1]);
            let camera = |j: usize| pf[..j].iter().product::<f32>();
            // The light subpath down to xs[m].
            let light_to = |m: usize| p_emit * pb[m..].iter().product::<f32>();
            let mut p = Vec::new();
            if self.z_hit.is_some() {
                p.push(camera(n));
            }
            p.push(camera(n - 1) * p_start);
            for j in 0..n - 1 {
                p.push(camera(j) * light_to(j + 1));
                p.push(camera(j) * light_to(j) * eta);
            }
            let total: f32 = p.iter().sum();
            p.iter().map(|x| x / total).collect()
        }
    }

    /// For paths of one to five surface vertices, with an area light
    /// (cornell-diffuse) and a point light in a shade over a rough metal
    /// sphere (lamp-shade), the weights of every technique vcm has for the
    /// path — each computed from the two subpaths' partials as the
    /// renderer computes it — sum to one and equal the balance heuristic
    /// of the densities multiplied out along the path, at radii where
    /// merging and connections share paths.
    #[test]
    fn every_techniques_weights_sum_to_one_per_path() {
        for name in ["cornell-diffuse", "lamp-shade"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../tests/scenes/{name}.gltf"));
            let scene = crate::load_scene(&path).unwrap();
            let paths = trace_light_paths(&scene, 4096, 64, 3);
            let (mut checked, mut shared) = (0, 0);
            for (k, radius) in [0.01f32, 0.05, 0.2].into_iter().enumerate() {
                let vcm = Vcm::new(&scene, &paths, radius, true, 63);
                for i in 0..3000u64 {
                    let mut rng = Rng::for_key(21, i, k as u64);
                    let n = 1 + (i % 5) as usize;
                    let Some(fp) = full_path(&scene, n, &mut rng) else {
                        continue;
                    };
                    let Some(w) = fp.weights(&scene, &vcm) else {
                        continue;
                    };
                    let sum: f32 = w.iter().sum();
                    assert!((sum - 1.0).abs() < 1e-3, "{name}, r {radius}, {n} vertices: {w:?}");
                    let eta = PI * radius * radius * paths.paths as f32;
                    let oracle = fp.oracle_weights(&scene, eta);
                    let off = w.iter().zip(&oracle).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
                    assert!(off < 1e-3, "{name}, r {radius}, {n} vertices: {w:?} vs {oracle:?}");
                    checked += 1;
                    shared += usize::from(w.iter().all(|&x| x < 0.9));
                }
            }
            assert!(
                checked > 1000 && shared > 200,
                "{name}: {checked} paths, {shared} shared"
            );
        }
    }
}
