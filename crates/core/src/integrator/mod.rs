//! Integrators and the render loop that drives them.

mod path_tracer;
mod photon_mapper;
mod probe;
mod progressive;

pub use path_tracer::{PathTracerSettings, radiance as path_radiance};
pub(crate) use path_tracer::{shading_point, spawn_origin};
pub use photon_mapper::{
    Components, PassMaps, PhotonMapperSettings, TracedMaps, build_pass, initial_radii, pass_seed, render_pm_pass,
    trace_pass_maps,
};
pub use probe::{MapProbe, Probe, ProbedPhoton, knn_radius_image, probe_pixel};
pub use progressive::radius2_scale;

use crate::film::Film;
use crate::rng::Rng;
use crate::scene::{Camera, Scene};
use glam::{DVec3, Vec2};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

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

/// Rendering method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Reference path tracer.
    PathTracer,
    /// Progressive photon mapping with final gathering.
    PhotonMapper,
}

/// When to stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    Samples(u64),
    Time(Duration),
}

#[derive(Clone, Debug)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub seed: u64,
    pub budget: Budget,
    pub method: Method,
    pub path_tracer: PathTracerSettings,
    /// Photon-mapper settings; `None` = [`PhotonMapperSettings::for_scene`].
    pub photon_mapper: Option<PhotonMapperSettings>,
}

/// Shared with whoever watches a render: progress counters and a cancel flag.
#[derive(Debug, Default)]
pub struct RenderControl {
    /// Set to stop: the pass in flight is discarded, finished passes kept.
    pub cancel: AtomicBool,
    /// Pixel samples finished so far (for progress bars).
    pub samples_done: AtomicU64,
}

/// Most samples per pixel in one pass of a timed render: keeps the pass
/// short enough to stop close to the deadline.
const MAX_TIMED_PASS_SPP: u64 = 16;

/// Renders `spp` samples per pixel, samples `first .. first+spp`, seen by
/// `camera`, into per-pixel sums. Each sample's random stream is keyed by
/// (seed, pixel, sample index), so the result does not depend on threads
/// or pass split. Returns `None` if `stop()` turned true midway (checked
/// once per row, so a viewer's restart is felt within a row's time).
pub fn render_pass(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    first: u64,
    spp: u64,
    stop: &(dyn Fn() -> bool + Sync),
) -> Option<Vec<DVec3>> {
    let (w, h) = (settings.width, settings.height);
    let mut sums = vec![DVec3::ZERO; w as usize * h as usize];
    let stopped = AtomicBool::new(false);
    sums.par_chunks_mut(w as usize).enumerate().for_each(|(y, row)| {
        if stopped.load(Ordering::Relaxed) {
            return;
        }
        if stop() {
            stopped.store(true, Ordering::Relaxed);
            return;
        }
        for (x, sum) in row.iter_mut().enumerate() {
            let pixel = y as u64 * w as u64 + x as u64;
            for s in first..first + spp {
                let mut rng = Rng::for_key(settings.seed, pixel, s);
                let jitter = rng.uniform2();
                let film = Vec2::new(x as f32, y as f32) + jitter;
                let ray = camera.generate_ray(film, (w, h));
                let l = path_radiance(scene, ray, &settings.path_tracer, &mut rng);
                *sum += l.as_dvec3();
            }
        }
    });
    (!stopped.load(Ordering::Relaxed)).then_some(sums)
}

/// What the photon mapper did (for stats, the bench's phase times, `info`).
#[derive(Clone, Debug, Default)]
pub struct PhotonMapperStats {
    /// Photon paths traced over all passes (the pilot pass included).
    pub photons_global: u64,
    pub photons_caustic: u64,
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

/// Component images (AOVs) of the photon mapper; they sum to the beauty film.
#[derive(Clone, Debug)]
pub struct ComponentFilms {
    pub emitted: Film,
    pub direct: Film,
    pub caustic: Film,
    pub indirect: Film,
    /// What is seen through mirrors and glass (see [`Components::specular_chain`]).
    pub specular_chain: Film,
}

/// Summary of a finished render.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub film: Film,
    pub elapsed: Duration,
    pub passes: u32,
    /// True when stopped by the cancel flag.
    pub cancelled: bool,
    pub components: Option<ComponentFilms>,
    pub pm_stats: Option<PhotonMapperStats>,
}

/// Renders with the current rayon pool until the budget is met or
/// `control.cancel` is set; whatever complete passes exist are returned.
pub fn render(scene: &Scene, settings: &RenderSettings, control: &RenderControl) -> RenderOutput {
    match settings.method {
        Method::PathTracer => render_pt(scene, settings, control),
        Method::PhotonMapper => render_pm(scene, settings, control),
    }
}

fn render_pt(scene: &Scene, settings: &RenderSettings, control: &RenderControl) -> RenderOutput {
    let start = Instant::now();
    let mut film = Film::new(settings.width, settings.height);
    let pixels = settings.width as u64 * settings.height as u64;
    let mut passes = 0;
    let mut cancelled = false;
    match settings.budget {
        Budget::Samples(total) => {
            // Passes of at most 64 spp let a cancel keep most of the work.
            let mut done = 0;
            while done < total {
                let spp = (total - done).min(64);
                let stop = || control.cancel.load(Ordering::Relaxed);
                match render_pass(scene, &scene.camera, settings, done, spp, &stop) {
                    Some(sums) => {
                        film.add_pass(&sums, spp);
                        control.samples_done.fetch_add(spp * pixels, Ordering::Relaxed);
                    }
                    None => {
                        cancelled = true;
                        break;
                    }
                }
                done += spp;
                passes += 1;
            }
        }
        Budget::Time(budget) => {
            let deadline = start + budget;
            let mut done = 0;
            let mut spp = 1;
            loop {
                let pass_start = Instant::now();
                // Always finish at least one pass so there is an image.
                let first = passes == 0;
                let stop = || control.cancel.load(Ordering::Relaxed) || (!first && Instant::now() > deadline);
                match render_pass(scene, &scene.camera, settings, done, spp, &stop) {
                    Some(sums) => {
                        film.add_pass(&sums, spp);
                        control.samples_done.fetch_add(spp * pixels, Ordering::Relaxed);
                    }
                    None => {
                        cancelled = control.cancel.load(Ordering::Relaxed);
                        break;
                    }
                }
                done += spp;
                passes += 1;
                let pass_time = pass_start.elapsed().as_secs_f64() / spp as f64;
                let left = deadline.saturating_duration_since(Instant::now()).as_secs_f64();
                if left <= 0.0 {
                    break;
                }
                // Next pass: double, but only what is expected to fit.
                let fits = (left / pass_time.max(1e-9)).floor() as u64;
                spp = (spp * 2).min(MAX_TIMED_PASS_SPP).min(fits.max(1));
            }
        }
    }
    RenderOutput {
        film,
        elapsed: start.elapsed(),
        passes,
        cancelled,
        components: None,
        pm_stats: None,
    }
}

/// Progressive photon mapping: passes until the budget (samples = passes ×
/// `spp_per_pass`, or time) is spent or the render is cancelled.
fn render_pm(scene: &Scene, settings: &RenderSettings, control: &RenderControl) -> RenderOutput {
    let start = Instant::now();
    let mut s = settings
        .photon_mapper
        .unwrap_or_else(|| PhotonMapperSettings::for_scene(scene));
    let size = (settings.width, settings.height);
    let (w, h) = size;
    let mut films = ComponentFilms {
        emitted: Film::new(w, h),
        direct: Film::new(w, h),
        caustic: Film::new(w, h),
        indirect: Film::new(w, h),
        specular_chain: Film::new(w, h),
    };
    let mut film = Film::new(w, h);
    // Pass 0's photons also set the automatic radii.
    let t = Instant::now();
    let mut first_maps = Some(trace_pass_maps(scene, &s, settings.seed, 0));
    let radii = initial_radii(
        scene,
        &s,
        settings.seed,
        size,
        first_maps.as_ref().expect("just traced"),
    );
    // No global photon reached a second diffuse surface: no indirect light
    // exists, so final gathering is skipped (direct + caustics are exact).
    let gathering_skipped = first_maps.as_ref().is_some_and(|m| m.no_indirect_light());
    if gathering_skipped {
        s.gather_rays = 0;
    }
    let mut stats = PhotonMapperStats {
        gathering_skipped,
        initial_global_radius: radii.0,
        initial_caustic_radius: radii.1,
        caustics_skipped: !scene.caustics_possible(),
        ..Default::default()
    };
    stats.photon_trace_s += t.elapsed().as_secs_f64();
    let max_passes = match settings.budget {
        Budget::Samples(n) => n.div_ceil(s.spp_per_pass.max(1) as u64) as u32,
        Budget::Time(_) => u32::MAX,
    };
    let deadline = match settings.budget {
        Budget::Time(t) => Some(start + t),
        Budget::Samples(_) => None,
    };
    let mut passes = 0u32;
    let mut cancelled = false;
    let mut last_pass = Duration::ZERO;
    while passes < max_passes {
        if control.cancel.load(Ordering::Relaxed) {
            cancelled = true;
            break;
        }
        // Stop when the next pass would not fit (always render one).
        if let Some(d) = deadline
            && passes > 0
            && Instant::now() + last_pass.mul_f64(0.5) > d
        {
            break;
        }
        let pass_start = Instant::now();
        let pass = s.first_pass + passes;
        let traced = match first_maps.take() {
            Some(m) if pass == 0 => m,
            _ => trace_pass_maps(scene, &s, settings.seed, pass),
        };
        let maps = build_pass(&s, traced, pass, radii);
        stats.photon_trace_s += pass_start.elapsed().as_secs_f64();
        stats.photons_global += maps.traced_global;
        stats.photons_caustic += maps.traced_caustic;
        let t = Instant::now();
        let first = passes == 0;
        let stop =
            || control.cancel.load(Ordering::Relaxed) || (!first && deadline.is_some_and(|d| Instant::now() > d));
        let Some(sums) = render_pm_pass(scene, &scene.camera, &maps, &s, size, settings.seed, pass, &stop) else {
            cancelled = control.cancel.load(Ordering::Relaxed);
            break;
        };
        stats.render_s += t.elapsed().as_secs_f64();
        stats.final_global_radius = maps.global_radius;
        stats.final_caustic_radius = maps.caustic_radius;
        let spp = s.spp_per_pass as u64;
        let pick = |f: fn(&Components) -> crate::Rgb| sums.iter().map(|c| f(c).as_dvec3()).collect::<Vec<DVec3>>();
        films.emitted.add_pass(&pick(|c| c.emitted), spp);
        films.direct.add_pass(&pick(|c| c.direct), spp);
        films.caustic.add_pass(&pick(|c| c.caustic), spp);
        films.indirect.add_pass(&pick(|c| c.indirect), spp);
        films.specular_chain.add_pass(&pick(|c| c.specular_chain), spp);
        film.add_pass(&pick(|c| c.total()), spp);
        control
            .samples_done
            .fetch_add(spp * w as u64 * h as u64, Ordering::Relaxed);
        passes += 1;
        last_pass = pass_start.elapsed();
    }
    RenderOutput {
        film,
        elapsed: start.elapsed(),
        passes,
        cancelled,
        components: Some(films),
        pm_stats: Some(stats),
    }
}
