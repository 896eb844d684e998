//! Light-vertex connections (`--method ptlc`): at every non-specular
//! camera vertex `x`, one shadow ray to a light vertex `y` picked
//! uniformly from the pass's pool (a light path's first non-specular hit,
//! `photon::LightVertex`) — the light-vertex cache of Davidovič et al.
//! 2014, kept to the light path's first vertex. Where a room is lit
//! through a small bright patch (a lamp shade open at the bottom, a sunlit
//! spot on the floor), the path tracer finds the patch only by BSDF
//! sampling; the light vertices lie on it in proportion to its light, so
//! every vertex of the room connects to it.
//!
//! A path `x₀ y x … camera` with `x` and `y` non-specular has three
//! techniques that share the camera prefix up to `x`, so their densities'
//! ratios are local (as ptc's merging, `hybrid.rs`):
//!
//! * the path tracer's light sample at `y`: `p_A(x→y) · p_light(x₀)`,
//! * its BSDF sample at `y` hitting the emitter: `p_A(x→y) · p_σ(y→x₀)`
//!   (none for delta lights),
//! * the connection at `x`: `c · e(x₀→y)`,
//!
//! with `p_A(x→y) = p_σ(x→y) |cos θ_y| / d²` the path tracer's density of
//! reaching `y` from `x`, `e` the light path's density of arriving at `y`
//! ([`light_vertex_density`], in the light sample's measure) and
//! `c = N_L / V` for one pick from `V` vertices of `N_L` light paths (the
//! expected number of connections per unit of that density). They are
//! combined by the power heuristic, as the path tracer's own two are. The
//! weights need no density from the rest of the path, so the path tracer
//! keeps its loop: it only adds the third density to its two weights at
//! `y` ([`ConnectionMis`]). With an empty pool `c` is 0 and the path
//! tracer's weights are its own, bit for bit.

use super::direct::{light_pdf, nee_density};
use crate::Rgb;
use crate::photon::{LightVertex, LightVertices, light_vertex_density};
use crate::rng::Rng;
use crate::sampling::power3;
use crate::scene::{LightSample, Scene, ShadedHit, SurfaceHit, visible};
use glam::Vec3;

/// A pass's connection technique: its pool and `c`.
#[derive(Clone, Copy)]
pub(super) struct Connections<'a> {
    pool: &'a LightVertices,
    /// `c = N_L / V` (0 for an empty pool: no technique).
    c: f32,
    /// Connections are made at camera vertices before this bounce: the
    /// first [`CONNECTED_BOUNCES`], and never where the path tracer would
    /// not sample the light at `y`.
    last_bounce: u32,
}

/// Camera vertices that connect: the first two. A connection costs about
/// as much as the rest of a vertex (its shadow ray crosses the room), and
/// light a deeper vertex connects to has already lost most of the path's
/// throughput. (cornell-glass at 30 s: 1.52e-3 connecting at every vertex,
/// ptc's own 1.05e-3; docs/estimators.md has the figures with this limit.)
pub const CONNECTED_BOUNCES: u32 = 2;

impl<'a> Connections<'a> {
    pub fn new(pool: &'a LightVertices, max_bounces: u32) -> Self {
        let c = if pool.is_empty() {
            0.0
        } else {
            pool.paths as f32 / pool.vertices.len() as f32
        };
        Connections {
            pool,
            c,
            last_bounce: max_bounces.saturating_sub(1).min(CONNECTED_BOUNCES),
        }
    }

    /// `c / p_A(x→y)` for the vertex `y` (geometric normal `n_y`) reached
    /// by a BSDF sample of density `pdf` from `x`; `None` when no
    /// connection could have made the path.
    fn scale_at(&self, y: Vec3, n_y: Vec3, from: Option<(Vec3, f32)>) -> Option<f32> {
        let (x, pdf) = from?;
        let d = y - x;
        let dist2 = d.length_squared();
        let p_a = pdf * d.dot(n_y).abs() / (dist2 * dist2.sqrt());
        (self.c > 0.0 && p_a > 0.0 && p_a.is_finite()).then(|| self.c / p_a)
    }

    /// One connection from the camera vertex `at` (its `bounce`), MIS
    /// weighted, per unit of the path's throughput.
    pub fn connect(&self, scene: &Scene, at: &ShadedHit, bounce: u32, rng: &mut Rng) -> Rgb {
        let u = rng.uniform();
        let n = self.pool.vertices.len();
        if n == 0 || bounce >= self.last_bounce || at.bsdf.is_delta() {
            return Rgb::ZERO;
        }
        let v = &self.pool.vertices[((u * n as f32) as usize).min(n - 1)];
        let Some(seg) = Segment::between(at, v) else {
            return Rgb::ZERO;
        };
        // Reflection only, as the light sample.
        if seg.dir.dot(at.sp.n_geo) <= 0.0 {
            return Rgb::ZERO;
        }
        let f_x = at.eval(seg.dir) * seg.dir_l.z.abs();
        if f_x.max_element() <= 0.0 {
            return Rgb::ZERO;
        }
        let y = ShadedHit::new(scene, v.hit, -seg.dir);
        // The light must arrive on the side of `y` that `x` sees.
        if v.wi.dot(y.sp.n_geo) <= 0.0 {
            return Rgb::ZERO;
        }
        let f_y = y.eval_photon(v.wi);
        let scale = at.hit.offset_scale.max(v.hit.offset_scale);
        if f_y.max_element() <= 0.0 || !visible(scene, at.hit.p, at.sp.n_geo, scale, v.hit.p, y.sp.n_geo) {
            return Rgb::ZERO;
        }
        let w = self.weight(scene, at, v, &y, &seg);
        f_x * f_y * v.flux * (seg.cos_y / seg.dist2 * w * n as f32)
    }

    /// The connection's MIS weight for the path from the camera vertex
    /// `at` along `seg` to the light vertex `v`, shaded as `y` seen from
    /// `at`, and on to `v`'s light.
    fn weight(&self, scene: &Scene, at: &ShadedHit, v: &LightVertex, y: &ShadedHit, seg: &Segment) -> f32 {
        let p_a = at.bsdf.pdf(at.wo_l, seg.dir_l) * seg.cos_y / seg.dist2;
        let light = v.light as usize;
        let p_light = nee_density(scene, light, v.x0, v.n0, v.hit.p);
        let p_hit = if scene.lights[light].is_delta() {
            0.0
        } else {
            y.bsdf.pdf(y.wo_l, y.sp.frame.to_local(v.wi))
        };
        power3(self.c * v.density, p_a * p_light, p_a * p_hit)
    }
}

/// The segment from a camera vertex to a light vertex.
struct Segment {
    /// Unit direction towards the light vertex, world and shading frame.
    dir: Vec3,
    dir_l: Vec3,
    dist2: f32,
    /// `|cos θ_y|` at the light vertex (geometric normal).
    cos_y: f32,
}

impl Segment {
    fn between(at: &ShadedHit, v: &LightVertex) -> Option<Segment> {
        let d = v.hit.p - at.hit.p;
        let dist2 = d.length_squared();
        let dir = d.try_normalize()?;
        Some(Segment {
            dir,
            dir_l: at.sp.frame.to_local(dir),
            dist2,
            cos_y: dir.dot(v.hit.n_geo).abs(),
        })
    }
}

/// The path tracer's side of the connections, per camera path: what its
/// light samples and emitter hits at a vertex `y` need to weigh
/// themselves against the connection from the vertex before it.
#[derive(Clone, Copy, Default)]
pub(super) struct ConnectionMis {
    /// The last vertex the path continued from by a non-delta BSDF sample
    /// (point, density); `None` from the camera and after delta lobes.
    from: Option<(Vec3, f32)>,
    /// At the path's current vertex `y` (after [`Self::at_vertex`]):
    /// `c / p_A(x→y)` and `y`'s geometric normal, when a connection from
    /// the vertex before could reach it.
    here: Option<(f32, Vec3)>,
    /// The current vertex connects ([`Connections::connect`]'s rule).
    connects: bool,
}

impl ConnectionMis {
    /// The connection's density, in the light sample's measure and
    /// relative to `p_A(x→y)`, of the path the light sample `ls` at `at`
    /// makes; 0 when none could make it.
    pub fn light_sample_competitor(&self, c: &Connections, scene: &Scene, at: &ShadedHit, ls: &LightSample) -> f32 {
        if at.bsdf.is_delta() {
            return 0.0;
        }
        match c.scale_at(at.hit.p, at.hit.n_geo, self.from) {
            Some(scale) => {
                scale * light_vertex_density(scene, ls.light, ls.p_light, ls.n_light, at.hit.p, at.hit.n_geo)
            }
            None => 0.0,
        }
    }

    /// The weight of the emitter at `hit` reached by a BSDF sample from
    /// `prev` (the vertex `y`: point, density), against the light sample
    /// at `y` and the connection to `y`; `None` when the connection cannot
    /// make this path (the path tracer's own weight holds).
    pub fn emitter_weight(&self, scene: &Scene, hit: &SurfaceHit, prev: Option<(Vec3, f32)>) -> Option<f32> {
        let (y, pdf) = prev?;
        let (scale, n_y) = self.here?;
        let light = hit.light? as usize;
        let e = light_vertex_density(scene, light, hit.p, scene.geometric_normal(hit.prim), y, n_y);
        (e > 0.0).then(|| power3(pdf, light_pdf(scene, y, hit), scale * e))
    }

    /// [`Self::emitter_weight`] for the environment along `dir`.
    pub fn environment_weight(&self, scene: &Scene, dir: Vec3, prev: Option<(Vec3, f32)>) -> Option<f32> {
        let (y, pdf) = prev?;
        let (scale, n_y) = self.here?;
        let light = scene.light_sampler.environment_index()?;
        let e = light_vertex_density(scene, light, y + dir, Vec3::ZERO, y, n_y);
        (e > 0.0).then(|| power3(pdf, scene.light_sampler.environment_pdf(dir), scale * e))
    }

    /// At the path's vertex `at` (its `bounce`), after its light sample.
    pub fn at_vertex(&mut self, c: &Connections, at: &ShadedHit, bounce: u32) {
        let delta = at.bsdf.is_delta();
        self.here = if delta {
            None
        } else {
            c.scale_at(at.hit.p, at.hit.n_geo, self.from).map(|s| (s, at.hit.n_geo))
        };
        self.connects = !delta && bounce < c.last_bounce;
    }

    /// The path continued with the BSDF sample `mis` ([`super::path_tracer::continue_path`]'s):
    /// the next vertex's techniques include a connection from this one
    /// only if this one connects.
    pub fn continued(&mut self, mis: Option<(Vec3, f32)>) {
        self.from = mis.filter(|_| self.connects);
    }
}

#[cfg(test)]
mod tests {
    use super::super::direct::light_sample_weight;
    use super::*;
    use crate::photon::trace_light_vertices;

    /// Every path `x₀ y x` that a camera vertex `x`, its BSDF sample `y`
    /// and a light sample at `y` make is also an emitter hit from `y` (area
    /// lights) and a connection from `x` to a light vertex at `y`: the three
    /// weights, each computed as its technique computes it, sum to one —
    /// for an area light (cornell-diffuse) and a point light in a lamp
    /// shade, with the weights spread over all three.
    #[test]
    fn the_three_techniques_weights_sum_to_one_per_path() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes");
        for name in ["cornell-diffuse", "lamp-shade"] {
            let scene = crate::load_scene(&dir.join(format!("{name}.gltf"))).unwrap();
            let pool = trace_light_vertices(&scene, 4000, 1);
            let c = Connections::new(&pool, 63);
            let (mut checked, mut balanced) = (0, 0);
            for i in 0..20_000u64 {
                let mut rng = Rng::for_key(8, i, 0);
                let size = (64, 48);
                let film = glam::Vec2::new(rng.uniform() * 64.0, rng.uniform() * 48.0);
                let ray = scene.camera.generate_ray(film, size);
                let Some(hit) = scene.intersect(&ray) else { continue };
                let x = ShadedHit::new(&scene, hit, -ray.dir);
                let Some(s) = x.bsdf.sample(x.wo_l, rng.uniform(), rng.uniform2()) else {
                    continue;
                };
                let wi = x.sp.frame.to_world(s.wi);
                let Some(y_hit) = scene.intersect(&x.spawn(wi)) else {
                    continue;
                };
                let y = ShadedHit::new(&scene, y_hit, -wi);
                let Some(ls) = scene.sample_li(y.hit.p, rng.uniform(), rng.uniform2()) else {
                    continue;
                };
                if y.bsdf.is_delta() || ls.wi.dot(y.sp.n_geo) <= 0.0 {
                    continue;
                }
                let mut mis = ConnectionMis {
                    from: Some((x.hit.p, s.pdf)),
                    ..ConnectionMis::default()
                };
                let pdf_y = y.bsdf.pdf(y.wo_l, y.sp.frame.to_local(ls.wi));
                let w_light = light_sample_weight(&ls, || pdf_y, mis.light_sample_competitor(&c, &scene, &y, &ls));
                let w_hit = if ls.is_delta {
                    0.0
                } else {
                    let Some(l_hit) = scene.intersect(&y.spawn(ls.wi)) else {
                        continue;
                    };
                    if l_hit.light != Some(ls.light as u32) {
                        continue;
                    }
                    mis.at_vertex(&c, &y, 1);
                    mis.emitter_weight(&scene, &l_hit, Some((y.hit.p, pdf_y)))
                        .expect("a connection reaches y")
                };
                let v = LightVertex {
                    hit: y_hit,
                    wi: ls.wi,
                    flux: Rgb::ONE,
                    light: ls.light as u32,
                    x0: ls.p_light,
                    n0: ls.n_light,
                    density: light_vertex_density(&scene, ls.light, ls.p_light, ls.n_light, y_hit.p, y_hit.n_geo),
                };
                let w_connect = c.weight(&scene, &x, &v, &y, &Segment::between(&x, &v).unwrap());
                let sum = w_light + w_hit + w_connect;
                assert!((sum - 1.0).abs() < 2e-3, "{name}: {w_light} + {w_hit} + {w_connect}");
                checked += 1;
                balanced += u32::from((0.05..0.95).contains(&w_connect));
            }
            assert!(
                checked > 2000 && balanced > 100,
                "{name}: {checked} paths, {balanced} balanced"
            );
        }
    }
}
