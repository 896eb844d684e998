//! The render loop, once for every method and every front end: a
//! [`ProgressiveRender`] yields passes until its budget is spent. It owns
//! the pass sequence — for the photon mapper: trace the pass's photons →
//! first-pass radii from pass 0's photons → shrink them by the schedule →
//! build the pass → render it — with the pass seeds, the gathering-skipped
//! test, the cached pass-0 maps (a camera change keeps them), the stop and
//! cancel checks and the per-pass statistics. `photonmap render`, `bench`,
//! `info`, `merge` (through `render`'s pass ranges) and the viewer's worker
//! all drive it; a new method plugs in at [`ProgressiveRender::render_pass`].

use super::components::{Accumulation, ComponentFilms, Components};
use super::hybrid;
use super::image_pass::{RowsDone, render_image};
use super::pass_maps::{PassMaps, build_pass, initial_radii, trace_pass_maps};
use super::path_tracer::radiance_lanes as path_radiance;
use super::photon_mapper::{Scratch, render_pm_pass};
use super::settings::{Budget, Method, PhotonMapperSettings, RenderSettings, SettingsError};
use super::vcm::{self, Vcm};
use crate::film::Film;
use crate::scene::{Camera, Scene};
use glam::DVec3;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Most samples per pixel in one pass of a timed path-traced render: keeps
/// the pass short enough to stop close to the deadline.
const MAX_TIMED_PASS_SPP: u64 = 16;

/// A finished row of a full pass still in flight: what a viewer draws
/// while a long pass runs (a 1080p photon-mapped pass takes seconds).
#[derive(Clone, Debug)]
pub struct PassRow {
    /// The render's pass this row belongs to: the number of full passes
    /// done before it ([`ProgressiveRender::passes`]).
    pub pass: u32,
    pub y: u32,
    pub spp: u64,
    /// The row's sums, `width` pixels.
    pub sums: PassSums,
}

/// Where [`ProgressiveRender::on_rows`] sends finished rows.
pub type RowSink = Arc<dyn Fn(PassRow) + Send + Sync>;

/// The row observer of a pass that sends each row to `sink` as pass
/// `pass` of `spp` samples, its sums made by `wrap`.
fn row_reporter<T>(
    sink: RowSink,
    pass: u32,
    spp: u64,
    wrap: impl Fn(&[T]) -> PassSums + Sync,
) -> impl Fn(u32, &[T]) + Sync {
    move |y, row| {
        sink(PassRow {
            pass,
            y,
            spp,
            sums: wrap(row),
        })
    }
}

/// One pass's per-pixel sums.
#[derive(Clone, Debug)]
pub enum PassSums {
    /// Radiance only (the path tracer).
    Radiance(Vec<DVec3>),
    /// By component (the photon mapper); they sum to the image.
    Components(Vec<Components>),
}

impl PassSums {
    /// Pixels.
    pub fn len(&self) -> usize {
        match self {
            PassSums::Radiance(v) => v.len(),
            PassSums::Components(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What the photon mapper did in a pass (the viewer's stats panel, and
/// summed into [`PhotonMapperStats`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PassStats {
    pub photons_global: u64,
    pub photons_caustic: u64,
    /// Light paths traced for connections (ptlc: to their first hit; vcm:
    /// whole, also merged with `global_radius`).
    pub light_paths: u64,
    pub global_radius: f32,
    pub caustic_radius: f32,
    pub map_bytes: usize,
    /// True when the scene needed no caustic map.
    pub caustics_skipped: bool,
    /// True when the scene has no indirect diffuse light (no final gathering).
    pub gathering_skipped: bool,
    /// Photon tracing and map building (and, in pass 0, the automatic radii).
    pub photon_time: Duration,
}

/// The photon mapper's part of a pass: its maps (for probes and photon
/// views), the settings it rendered with and its statistics.
#[derive(Clone)]
pub struct PhotonPass {
    pub maps: Arc<PassMaps>,
    /// As rendered: `gather_rays` is 0 where gathering was skipped.
    pub settings: PhotonMapperSettings,
    pub stats: PassStats,
}

/// One finished pass.
#[derive(Clone)]
pub struct Pass {
    /// Pass index (the photon mapper's counts from `first_pass`).
    pub index: u32,
    pub spp: u64,
    pub size: (u32, u32),
    pub sums: PassSums,
    /// Wall time of the whole pass.
    pub time: Duration,
    pub photons: Option<PhotonPass>,
}

/// Pass 0's photon maps and the first-pass radii for one scene, seed, size
/// and set of photon settings: what a restart with another camera keeps.
#[derive(Clone)]
pub struct PhotonCache {
    key: CacheKey,
    radii: (f32, f32),
    /// Released after use unless the render retains it (see
    /// [`ProgressiveRender::retain_first_pass`]); traced again if needed.
    pass0: Option<Arc<PassMaps>>,
    gathering_skipped: bool,
}

impl PhotonCache {
    /// The first-pass (global, caustic) radii.
    pub fn radii(&self) -> (f32, f32) {
        self.radii
    }

    /// True when no photon reached a second diffuse surface (no final gathering).
    pub fn gathering_skipped(&self) -> bool {
        self.gathering_skipped
    }
}

/// What pass 0's photons and radii depend on.
#[derive(Clone, Debug, PartialEq)]
struct CacheKey {
    scene: u64,
    seed: u64,
    size: (u32, u32),
    settings: PhotonMapperSettings,
}

impl CacheKey {
    fn new(scene: &Scene, s: &RenderSettings) -> CacheKey {
        CacheKey {
            scene: scene.id(),
            seed: s.seed,
            size: (s.width, s.height),
            // The global-map view and the gather rays reuse the same photons.
            settings: PhotonMapperSettings {
                visualize_global_map: false,
                gather_rays: 0,
                spp_per_pass: 1,
                ..s.photon_mapper
            },
        }
    }
}

/// A render in progress: the pass loop of one scene, method and settings.
pub struct ProgressiveRender<'s> {
    scene: &'s Scene,
    settings: RenderSettings,
    camera: Camera,
    photons: Option<PhotonCache>,
    retain_first_pass: bool,
    passes: u32,
    samples: u64,
    start: Instant,
    last_pass: Option<(Duration, u64)>,
    rows: Option<RowSink>,
}

impl<'s> ProgressiveRender<'s> {
    /// A render of `scene` seen by its own camera, after checking
    /// `settings` ([`RenderSettings::validate_for`]; they are used as
    /// given, never changed).
    pub fn new(scene: &'s Scene, settings: RenderSettings) -> Result<Self, SettingsError> {
        settings.validate_for(scene)?;
        Ok(ProgressiveRender {
            scene,
            settings,
            camera: scene.camera,
            photons: None,
            retain_first_pass: false,
            passes: 0,
            samples: 0,
            start: Instant::now(),
            last_pass: None,
            rows: None,
        })
    }

    /// Sends each finished row of every full pass to `sink` as it is done
    /// (previews send none).
    pub fn on_rows(mut self, sink: RowSink) -> Self {
        self.rows = Some(sink);
        self
    }

    /// Renders through `camera` instead of the scene's (photons and the
    /// automatic radii do not depend on it).
    pub fn with_camera(mut self, camera: Camera) -> Self {
        self.camera = camera;
        self
    }

    /// Keeps pass 0's maps after use (an interactive view that restarts
    /// often); otherwise they are freed once rendered.
    pub fn retain_first_pass(mut self, retain: bool) -> Self {
        self.retain_first_pass = retain;
        self
    }

    /// Reuses a previous render's pass-0 photons when they are the ones
    /// these settings would trace (same scene, seed, size, photon settings).
    pub fn reuse_photons(mut self, cache: Option<PhotonCache>) -> Self {
        if self.settings.method.uses_photons() {
            let key = CacheKey::new(self.scene, &self.settings);
            self.photons = cache.filter(|c| c.key == key);
        }
        self
    }

    /// Pass 0's photons and the first-pass radii, once traced.
    pub fn photon_cache(&self) -> Option<&PhotonCache> {
        self.photons.as_ref()
    }

    /// The settings, as validated.
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Passes finished so far.
    pub fn passes(&self) -> u32 {
        self.passes
    }

    /// True while the budget allows another pass. A time budget stops when
    /// the next pass would not fit; at least one pass is always rendered.
    pub fn budget_left(&self) -> bool {
        match self.settings.budget {
            Budget::Samples(total) => self.samples < total,
            Budget::Unlimited => true,
            Budget::Time(_) if self.passes == 0 => true,
            Budget::Time(t) => {
                let left = t.saturating_sub(self.start.elapsed());
                match (self.settings.method.uses_photons(), self.last_pass) {
                    (true, Some((last, _))) => left >= last.mul_f64(0.5),
                    _ => !left.is_zero(),
                }
            }
        }
    }

    /// Samples per pixel of the next pass.
    fn next_spp(&self) -> u64 {
        let pt = &self.settings.path_tracer;
        match (self.settings.method, self.settings.budget) {
            (Method::PhotonMapper | Method::Hybrid | Method::Connected | Method::Vcm, _) => {
                self.settings.spp_per_pass()
            }
            (Method::PathTracer, Budget::Samples(total)) => (total - self.samples).min(pt.max_spp_per_pass as u64),
            (Method::PathTracer, Budget::Unlimited) => pt.max_spp_per_pass as u64,
            (Method::PathTracer, Budget::Time(t)) => {
                let Some((last, spp)) = self.last_pass else {
                    return 1;
                };
                // Double, but only what is expected to fit.
                let per_sample = last.as_secs_f64() / spp as f64;
                let left = t.saturating_sub(self.start.elapsed()).as_secs_f64();
                let fits = (left / per_sample.max(1e-9)).floor() as u64;
                (spp * 2)
                    .min(MAX_TIMED_PASS_SPP)
                    .min(pt.max_spp_per_pass as u64)
                    .min(fits.max(1))
            }
        }
    }

    /// True when the deadline of a time budget has passed.
    pub fn past_deadline(&self) -> bool {
        matches!(self.settings.budget, Budget::Time(t) if self.start.elapsed() > t)
    }

    /// Renders the next pass. `None` when `stop()` turned true midway (the
    /// pass is discarded; the render can go on with the same pass later).
    pub fn next_pass(&mut self, stop: &(dyn Fn() -> bool + Sync)) -> Option<Pass> {
        let t = Instant::now();
        let spp = self.next_spp();
        let size = (self.settings.width, self.settings.height);
        let pass = self.render_pass(self.passes, spp, size, stop, true)?;
        self.passes += 1;
        self.samples += spp;
        self.last_pass = Some((t.elapsed(), spp));
        Some(pass)
    }

    /// The first pass again at another `size` (a quick look before the
    /// first full pass), not counted in the render.
    pub fn preview_pass(&mut self, size: (u32, u32), stop: &(dyn Fn() -> bool + Sync)) -> Option<Pass> {
        self.render_pass(0, 1, size, stop, false)
    }

    /// Pass `n` of this render (0-based) at `size`: the method's one
    /// entry point.
    /// `report_rows`: finished rows go to the [`Self::on_rows`] sink.
    fn render_pass(
        &mut self,
        n: u32,
        spp: u64,
        size: (u32, u32),
        stop: &(dyn Fn() -> bool + Sync),
        report_rows: bool,
    ) -> Option<Pass> {
        let t = Instant::now();
        let sink = self.rows.clone().filter(|_| report_rows);
        let mut pass = match self.settings.method {
            Method::PathTracer => {
                let rows =
                    sink.map(|sink| row_reporter(sink, self.passes, spp, |r: &[DVec3]| PassSums::Radiance(r.to_vec())));
                self.path_traced_pass(spp, size, stop, rows.as_ref().map(|r| r as _))?
            }
            Method::PhotonMapper | Method::Hybrid | Method::Connected | Method::Vcm => {
                let spp = self.settings.spp_per_pass();
                let rows = sink.map(|sink| {
                    row_reporter(sink, self.passes, spp, |r: &[Components]| {
                        PassSums::Components(r.to_vec())
                    })
                });
                self.photon_mapped_pass(n, size, stop, rows.as_ref().map(|r| r as _))?
            }
        };
        pass.time = t.elapsed();
        Some(pass)
    }

    fn path_traced_pass(
        &self,
        spp: u64,
        size: (u32, u32),
        stop: &(dyn Fn() -> bool + Sync),
        rows: RowsDone<DVec3>,
    ) -> Option<Pass> {
        let (scene, pt) = (self.scene, &self.settings.path_tracer);
        let first = self.samples + self.settings.first_pass as u64;
        let samples = first..first + spp;
        let sums = render_image(
            &self.camera,
            size,
            self.settings.seed,
            samples,
            stop,
            rows,
            || (),
            |_, rays, rngs| path_radiance(scene, rays, pt, rngs).map(|l| l.as_dvec3()),
        )?;
        Some(Pass {
            index: self.passes,
            spp,
            size,
            sums: PassSums::Radiance(sums),
            time: Duration::ZERO,
            photons: None,
        })
    }

    fn photon_mapped_pass(
        &mut self,
        n: u32,
        size: (u32, u32),
        stop: &(dyn Fn() -> bool + Sync),
        rows: RowsDone<Components>,
    ) -> Option<Pass> {
        let t = Instant::now();
        let index = self.settings.first_pass + n;
        let maps = self.pass_maps(index);
        let gathering_skipped = self.photons.as_ref().is_some_and(|c| c.gathering_skipped);
        let mut s = self.settings.photon_mapper;
        if gathering_skipped {
            // No indirect light exists: direct light and caustics are exact.
            s.gather_rays = 0;
        }
        let photon_time = t.elapsed();
        if stop() {
            return None;
        }
        let seed = self.settings.seed;
        let sums = match self.settings.method {
            Method::Hybrid | Method::Connected => {
                let (scene, pt) = (self.scene, &self.settings.path_tracer);
                // The path tracer's streams: without photons to merge,
                // ptc renders the path tracer's image (tests/hybrid.rs).
                render_image(
                    &self.camera,
                    size,
                    seed,
                    s.pass_samples(index),
                    stop,
                    rows,
                    Scratch::new,
                    |scratch, rays, rngs| hybrid::radiance(scene, &maps, pt, rays, rngs, scratch),
                )?
            }
            Method::Vcm => {
                let (scene, pt) = (self.scene, &self.settings.path_tracer);
                let vcm = Vcm::new(scene, &maps.light_paths, maps.global_radius, true, pt.max_bounces);
                render_image(
                    &self.camera,
                    size,
                    seed,
                    s.pass_samples(index),
                    stop,
                    rows,
                    Scratch::new,
                    |scratch, rays, rngs| vcm::radiance(&vcm, pt, rays, rngs, scratch),
                )?
            }
            _ => render_pm_pass(self.scene, &self.camera, &maps, &s, size, seed, index, stop, rows)?,
        };
        let stats = PassStats {
            photons_global: maps.traced_global,
            photons_caustic: maps.traced_caustic,
            light_paths: maps.light_vertices.paths + maps.light_paths.paths,
            global_radius: maps.global_radius,
            caustic_radius: maps.caustic_radius,
            map_bytes: maps.memory_bytes(),
            caustics_skipped: !self.scene.caustics_possible(),
            gathering_skipped,
            photon_time,
        };
        Some(Pass {
            index,
            spp: self.settings.spp_per_pass(),
            size,
            sums: PassSums::Components(sums),
            time: Duration::ZERO,
            photons: Some(PhotonPass {
                maps,
                settings: s,
                stats,
            }),
        })
    }

    /// Traces pass 0's photons and the first-pass radii if not done yet.
    pub fn prepare_photons(&mut self) -> &PhotonCache {
        let (scene, s) = (self.scene, &self.settings);
        self.photons.get_or_insert_with(|| {
            let pm = &s.photon_mapper;
            let traced = trace_pass_maps(scene, pm, s.seed, 0);
            // The radii come from the scene's own camera, so they are the
            // same wherever a viewer looks.
            let radii = initial_radii(scene, pm, s.seed, (s.width, s.height), &traced);
            // Under an environment the gather rays also carry the BSDF
            // half of its direct light (light sampling alone is noisy for
            // light from every direction): keep them.
            let gathering_skipped = traced.no_indirect_light() && scene.light_sampler.environment().is_none();
            PhotonCache {
                key: CacheKey::new(scene, s),
                radii,
                pass0: Some(Arc::new(build_pass(pm, traced, 0, radii))),
                gathering_skipped,
            }
        })
    }

    /// The maps of absolute pass `pass`.
    fn pass_maps(&mut self, pass: u32) -> Arc<PassMaps> {
        let retain = self.retain_first_pass;
        let radii = self.prepare_photons().radii;
        let (scene, seed, pm) = (self.scene, self.settings.seed, self.settings.photon_mapper);
        let cache = self.photons.as_mut().expect("prepared");
        if pass == 0 {
            let maps = if retain {
                cache.pass0.clone()
            } else {
                cache.pass0.take()
            };
            if let Some(m) = maps {
                return m;
            }
        }
        Arc::new(build_pass(&pm, trace_pass_maps(scene, &pm, seed, pass), pass, radii))
    }

    /// Renders until the budget is spent or `control.cancel` is set (the
    /// pass in flight is then discarded, finished passes kept), adding the
    /// passes up.
    pub fn run(self, control: &RenderControl) -> RenderOutput {
        let budget = self.settings.budget;
        let mut out = None;
        self.run_with_checkpoints(&[budget], control, |o| out = Some(o));
        out.expect("one checkpoint, always reached")
    }

    /// Renders to the last of `checkpoints` (all time budgets or all sample
    /// budgets, ascending), handing `at` the render as it stands each time
    /// one of them is spent: the output a run with that budget would have
    /// returned. The photon methods' passes do not depend on the budget, so
    /// their checkpoints are exactly those runs; a time-budgeted path tracer
    /// sizes its passes to fit the next checkpoint as it would its deadline.
    /// One run thus gives a whole error-against-time curve (`bench`).
    /// Cancelling ends the run; checkpoints not reached are not reported.
    pub fn run_with_checkpoints(
        mut self,
        checkpoints: &[Budget],
        control: &RenderControl,
        mut at: impl FnMut(RenderOutput),
    ) {
        let mut state = RunState {
            acc: Accumulation::new((self.settings.width, self.settings.height)),
            stats: self.settings.method.uses_photons().then(PhotonMapperStats::default),
            cancelled: false,
        };
        for &budget in checkpoints {
            self.settings.budget = budget;
            self.advance(&mut state, control);
            at(self.output(&state));
            if state.cancelled {
                return;
            }
        }
    }

    /// Adds passes to `state` until the current budget is spent or the
    /// render is cancelled.
    fn advance(&mut self, state: &mut RunState, control: &RenderControl) {
        let (w, h) = (self.settings.width as u64, self.settings.height as u64);
        let deadline = match self.settings.budget {
            Budget::Time(t) => Some(self.start + t),
            _ => None,
        };
        while self.budget_left() {
            if control.cancel.load(Ordering::Relaxed) {
                state.cancelled = true;
                return;
            }
            let first = self.passes == 0;
            // Progress within the pass too (a 1080p pass can take a
            // minute): `stop` is asked once per row as it starts.
            let done = control.samples_done.load(Ordering::Relaxed);
            let row_samples = self.next_spp() * w;
            let rows = std::sync::atomic::AtomicU64::new(0);
            let stop = || {
                let started = (rows.fetch_add(1, Ordering::Relaxed) + 1).min(h);
                control
                    .samples_done
                    .fetch_max(done + started * row_samples, Ordering::Relaxed);
                control.cancel.load(Ordering::Relaxed) || (!first && deadline.is_some_and(|d| Instant::now() > d))
            };
            let Some(pass) = self.next_pass(&stop) else {
                control.samples_done.store(done, Ordering::Relaxed);
                state.cancelled = control.cancel.load(Ordering::Relaxed);
                return;
            };
            state.acc.add(&pass.sums, pass.spp);
            if let (Some(st), Some(p)) = (&mut state.stats, &pass.photons) {
                st.add_pass(p, pass.time);
            }
            control.samples_done.store(done + pass.spp * w * h, Ordering::Relaxed);
        }
    }

    /// The render so far, as [`Self::run`] returns it.
    fn output(&self, state: &RunState) -> RenderOutput {
        let mut stats = state.stats.clone();
        if let (Some(st), Some(cache)) = (&mut stats, &self.photons) {
            (st.initial_global_radius, st.initial_caustic_radius) = cache.radii;
        }
        RenderOutput {
            film: state.acc.beauty.clone(),
            elapsed: self.start.elapsed(),
            passes: self.passes,
            cancelled: state.cancelled,
            components: state.acc.components.clone(),
            pm_stats: stats,
        }
    }
}

/// What [`ProgressiveRender::run_with_checkpoints`] has added up so far.
struct RunState {
    acc: Accumulation,
    stats: Option<PhotonMapperStats>,
    cancelled: bool,
}

/// Shared with whoever watches a render: progress counters and a cancel flag.
#[derive(Debug, Default)]
pub struct RenderControl {
    /// Set to stop: the pass in flight is discarded, finished passes kept.
    pub cancel: AtomicBool,
    /// Pixel samples finished so far (for progress bars).
    pub samples_done: AtomicU64,
}

/// What the photon mapper did over a render (the CLI's summary, the bench's
/// phase times).
#[derive(Clone, Debug, Default)]
pub struct PhotonMapperStats {
    /// Photon paths traced over all passes.
    pub photons_global: u64,
    pub photons_caustic: u64,
    /// Light paths traced over all passes (ptlc, vcm).
    pub light_paths: u64,
    pub initial_global_radius: f32,
    pub initial_caustic_radius: f32,
    pub final_global_radius: f32,
    pub final_caustic_radius: f32,
    pub photon_trace_s: f64,
    pub render_s: f64,
    /// True when the scene needed no caustic map.
    pub caustics_skipped: bool,
    /// True when the scene has no indirect diffuse light (no final gathering).
    pub gathering_skipped: bool,
}

impl PhotonMapperStats {
    fn add_pass(&mut self, p: &PhotonPass, time: Duration) {
        let s = &p.stats;
        self.photons_global += s.photons_global;
        self.photons_caustic += s.photons_caustic;
        self.light_paths += s.light_paths;
        self.final_global_radius = s.global_radius;
        self.final_caustic_radius = s.caustic_radius;
        self.photon_trace_s += s.photon_time.as_secs_f64();
        self.render_s += time.saturating_sub(s.photon_time).as_secs_f64();
        self.caustics_skipped = s.caustics_skipped;
        self.gathering_skipped = s.gathering_skipped;
    }
}

/// Summary of a finished render.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub film: Film,
    pub elapsed: Duration,
    pub passes: u32,
    /// True when stopped by the cancel flag.
    pub cancelled: bool,
    /// The component images (photon mapper); they sum to `film`.
    pub components: Option<ComponentFilms>,
    pub pm_stats: Option<PhotonMapperStats>,
}

/// Renders `settings` with the current rayon pool until the budget is met
/// or `control.cancel` is set; whatever complete passes exist are returned.
pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    control: &RenderControl,
) -> Result<RenderOutput, SettingsError> {
    Ok(ProgressiveRender::new(scene, settings.clone())?.run(control))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrator::{Overrides, Preset};
    use crate::scene::default_scene;

    /// A 24×18 render of 3 samples with light photon budgets.
    fn small_overrides() -> Overrides {
        Overrides {
            spp: Some(3),
            global_photons: Some(10_000),
            caustic_photons: Some(10_000),
            gather_rays: Some(2),
            ..Overrides::size(24, 18)
        }
    }

    fn small(scene: &Scene, method: Method) -> RenderSettings {
        RenderSettings::resolve_within(scene, method, Preset::Final, &small_overrides(), None).unwrap()
    }

    fn bits(f: &Film) -> Vec<[u32; 3]> {
        f.image()
            .pixels
            .iter()
            .map(|p| p.to_array().map(f32::to_bits))
            .collect()
    }

    /// Rows sent while a pass runs are the pass's own rows, each once,
    /// labelled with the pass; previews send none. Their accumulation row
    /// by row is the accumulation of the whole pass.
    #[test]
    fn finished_rows_are_the_pass_row_by_row() {
        use std::sync::Mutex;
        let scene = Scene::build(default_scene::description());
        for method in Method::ALL {
            let got = Arc::new(Mutex::new(Vec::<PassRow>::new()));
            let sink = got.clone();
            let sink: RowSink = Arc::new(move |r| sink.lock().unwrap().push(r));
            let mut r = ProgressiveRender::new(&scene, small(&scene, method))
                .unwrap()
                .on_rows(sink);
            r.preview_pass((12, 9), &|| false).unwrap();
            assert!(got.lock().unwrap().is_empty(), "{method:?}: a preview sends no rows");
            let mut acc = Accumulation::new((24, 18));
            for pass in 0..2 {
                let before = acc.clone();
                let p = r.next_pass(&|| false).unwrap();
                assert!(acc.add(&p.sums, p.spp));
                let mut rows = std::mem::take(&mut *got.lock().unwrap());
                rows.sort_by_key(|r| r.y);
                assert_eq!(
                    rows.iter().map(|r| r.y).collect::<Vec<_>>(),
                    (0..18).collect::<Vec<_>>()
                );
                for row in rows {
                    assert_eq!((row.pass, row.spp), (pass, p.spp), "{method:?}");
                    let mut one = before.row(row.y);
                    assert!(one.add(&row.sums, row.spp));
                    assert_eq!(
                        bits(&one.beauty),
                        bits(&acc.row(row.y).beauty),
                        "{method:?} row {}",
                        row.y
                    );
                }
            }
        }
    }

    #[test]
    fn render_is_the_passes_added_up() {
        let scene = Scene::build(default_scene::description());
        for method in [Method::PathTracer, Method::PhotonMapper] {
            let s = small(&scene, method);
            let out = render(&scene, &s, &RenderControl::default()).unwrap();
            let mut r = ProgressiveRender::new(&scene, s).unwrap();
            let mut acc = Accumulation::new((24, 18));
            while r.budget_left() {
                let p = r.next_pass(&|| false).unwrap();
                assert!(acc.add(&p.sums, p.spp));
            }
            assert_eq!(bits(&out.film), bits(&acc.beauty), "{method:?}");
            assert_eq!(out.film.samples_per_pixel(), 3);
            assert_eq!(out.components.is_some(), method == Method::PhotonMapper);
        }
    }

    /// The progress counter ends at exactly the samples rendered, though
    /// it also moves row by row within each pass.
    #[test]
    fn progress_counts_every_sample_once() {
        let scene = Scene::build(default_scene::description());
        for method in [Method::PathTracer, Method::PhotonMapper] {
            let s = small(&scene, method);
            let control = RenderControl::default();
            ProgressiveRender::new(&scene, s).unwrap().run(&control);
            assert_eq!(control.samples_done.load(Ordering::Relaxed), 3 * 24 * 18, "{method:?}");
        }
    }

    /// What `photonmap merge` relies on: renders of passes `0..a` and
    /// `a..n`, weighted by their pass counts, are the render of `0..n`.
    #[test]
    fn disjoint_pass_ranges_merge_into_the_whole_render() {
        let scene = Scene::build(default_scene::description());
        for method in Method::ALL {
            let range = |first: u32, n: u64| {
                let s = RenderSettings {
                    first_pass: first,
                    budget: Budget::Samples(n),
                    ..small(&scene, method)
                };
                render(&scene, &s, &RenderControl::default()).unwrap().film.image()
            };
            let (whole, head, tail) = (range(0, 5), range(0, 2), range(2, 3));
            for ((w, h), t) in whole.pixels.iter().zip(&head.pixels).zip(&tail.pixels) {
                let merged = (*h * 2.0 + *t * 3.0) / 5.0;
                assert!(
                    (merged - *w).abs().max_element() <= 1e-5 * w.max_element().max(1.0),
                    "{method:?}"
                );
            }
            assert_ne!(head.pixels, tail.pixels, "{method:?}: each range has its own samples");
        }
    }

    #[test]
    fn each_checkpoint_is_the_render_its_budget_alone_would_make() {
        let scene = Scene::build(default_scene::description());
        for method in Method::ALL {
            let mut s = small(&scene, method);
            s.path_tracer.max_spp_per_pass = 2;
            let budgets = [Budget::Samples(1), Budget::Samples(3), Budget::Samples(6)];
            let mut outs = Vec::new();
            let r = ProgressiveRender::new(&scene, s.clone()).unwrap();
            r.run_with_checkpoints(&budgets, &RenderControl::default(), |o| outs.push(o));
            assert_eq!(outs.len(), 3, "{method:?}");
            for (b, out) in budgets.iter().zip(&outs) {
                let alone = render(
                    &scene,
                    &RenderSettings {
                        budget: *b,
                        ..s.clone()
                    },
                    &RenderControl::default(),
                )
                .unwrap();
                let Budget::Samples(n) = *b else { unreachable!() };
                assert_eq!(out.film.samples_per_pixel(), n, "{method:?}");
                if method.uses_photons() {
                    // One sample per pass: the very same passes.
                    assert_eq!(out.passes, alone.passes, "{method:?} {b:?}");
                }
                // The same samples; the path tracer's passes may split them
                // differently (1 + 2 against 2 + 1), so equal to rounding.
                let (a, z) = (out.film.image(), alone.film.image());
                for (p, q) in a.pixels.iter().zip(&z.pixels) {
                    assert!(
                        (*p - *q).abs().max_element() <= 1e-5 * (1.0 + q.abs().max_element()),
                        "{method:?} {b:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_global_map_for_display_leaves_the_hybrid_image_as_it_is() {
        let scene = Scene::build(default_scene::description());
        let s = small(&scene, Method::Hybrid);
        let o = Overrides {
            global_map_for_display: true,
            ..small_overrides()
        };
        let shown = RenderSettings::resolve_within(&scene, Method::Hybrid, Preset::Final, &o, None).unwrap();
        let mut plain = ProgressiveRender::new(&scene, s).unwrap();
        let mut with_map = ProgressiveRender::new(&scene, shown).unwrap();
        let (a, b) = (
            plain.next_pass(&|| false).unwrap(),
            with_map.next_pass(&|| false).unwrap(),
        );
        let maps = |p: &Pass| p.photons.as_ref().unwrap().maps.clone();
        assert!(maps(&a).global.is_empty() && !maps(&b).global.is_empty());
        let (mut fa, mut fb) = (Accumulation::new((24, 18)), Accumulation::new((24, 18)));
        fa.add(&a.sums, a.spp);
        fb.add(&b.sums, b.spp);
        assert_eq!(bits(&fa.beauty), bits(&fb.beauty));
    }

    #[test]
    fn pass_zero_photons_are_reused_only_for_the_same_photon_settings() {
        let scene = Scene::build(default_scene::description());
        let s = small(&scene, Method::PhotonMapper);
        let mut first = ProgressiveRender::new(&scene, s.clone())
            .unwrap()
            .retain_first_pass(true);
        let a = first.next_pass(&|| false).unwrap();
        let cache = first.photon_cache().cloned();
        // Another camera and more gather rays: the same pass-0 maps.
        let mut moved = s.clone();
        moved.photon_mapper.gather_rays = 4;
        let mut camera = scene.camera;
        camera.position.x += 0.05;
        let mut second = ProgressiveRender::new(&scene, moved)
            .unwrap()
            .with_camera(camera)
            .reuse_photons(cache.clone());
        let b = second.next_pass(&|| false).unwrap();
        let maps = |p: &Pass| p.photons.as_ref().unwrap().maps.clone();
        assert!(Arc::ptr_eq(&maps(&a), &maps(&b)));
        // Another seed traces its own.
        let mut reseeded = s.clone();
        reseeded.seed = 2;
        let third = ProgressiveRender::new(&scene, reseeded).unwrap().reuse_photons(cache);
        assert!(third.photon_cache().is_none());
    }

    #[test]
    fn a_stopped_pass_is_discarded_and_the_render_goes_on() {
        let scene = Scene::build(default_scene::description());
        let mut r = ProgressiveRender::new(&scene, small(&scene, Method::PhotonMapper)).unwrap();
        assert!(r.next_pass(&|| true).is_none());
        assert_eq!(r.passes(), 0);
        assert_eq!(r.next_pass(&|| false).unwrap().index, 0);
        assert_eq!(r.passes(), 1);
    }

    #[test]
    fn a_time_budget_always_renders_one_pass_and_then_stops() {
        let scene = Scene::build(default_scene::description());
        let mut s = small(&scene, Method::PathTracer);
        s.budget = Budget::Time(Duration::from_nanos(1));
        let out = render(&scene, &s, &RenderControl::default()).unwrap();
        assert_eq!(out.passes, 1);
        assert!(!out.cancelled);
    }

    #[test]
    fn invalid_settings_never_start() {
        let scene = Scene::build(default_scene::description());
        let mut s = small(&scene, Method::PhotonMapper);
        s.photon_mapper.alpha = 0.0;
        assert!(ProgressiveRender::new(&scene, s).is_err());
    }
}
