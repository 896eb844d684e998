//! Integrators and the render loop that drives them.

mod path_tracer;

pub use path_tracer::{PathTracerSettings, radiance as path_radiance};
pub(crate) use path_tracer::{shading_point, spawn_origin};

use crate::film::Film;
use crate::rng::Rng;
use crate::scene::Scene;
use glam::{DVec3, Vec2};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Rendering method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Reference path tracer.
    PathTracer,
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
    pub path_tracer: PathTracerSettings,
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

/// Renders `spp` samples per pixel, samples `first .. first+spp`, into
/// per-pixel sums. Each sample's random stream is keyed by (seed, pixel,
/// sample index), so the result does not depend on threads or pass split.
/// Returns `None` if cancelled (or past `deadline`) midway.
pub fn render_pass(
    scene: &Scene,
    settings: &RenderSettings,
    first: u64,
    spp: u64,
    control: &RenderControl,
    deadline: Option<Instant>,
) -> Option<Vec<DVec3>> {
    let (w, h) = (settings.width, settings.height);
    let mut sums = vec![DVec3::ZERO; w as usize * h as usize];
    let stopped = AtomicBool::new(false);
    sums.par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            if stopped.load(Ordering::Relaxed) {
                return;
            }
            if control.cancel.load(Ordering::Relaxed)
                || deadline.is_some_and(|d| Instant::now() > d)
            {
                stopped.store(true, Ordering::Relaxed);
                return;
            }
            for (x, sum) in row.iter_mut().enumerate() {
                let pixel = y as u64 * w as u64 + x as u64;
                for s in first..first + spp {
                    let mut rng = Rng::for_key(settings.seed, pixel, s);
                    let jitter = rng.uniform2();
                    let film = Vec2::new(x as f32, y as f32) + jitter;
                    let ray = scene.camera.generate_ray(film, (w, h));
                    let l = path_radiance(scene, ray, &settings.path_tracer, &mut rng);
                    *sum += l.as_dvec3();
                }
            }
            control
                .samples_done
                .fetch_add(spp * w as u64, Ordering::Relaxed);
        });
    (!stopped.load(Ordering::Relaxed)).then_some(sums)
}

/// Summary of a finished render.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    pub film: Film,
    pub elapsed: Duration,
    pub passes: u32,
    /// True when stopped by the cancel flag.
    pub cancelled: bool,
}

/// Renders with the current rayon pool until the budget is met or
/// `control.cancel` is set; whatever complete passes exist are returned.
pub fn render(scene: &Scene, settings: &RenderSettings, control: &RenderControl) -> RenderOutput {
    let start = Instant::now();
    let mut film = Film::new(settings.width, settings.height);
    let mut passes = 0;
    let mut cancelled = false;
    match settings.budget {
        Budget::Samples(total) => {
            // Passes of at most 64 spp let a cancel keep most of the work.
            let mut done = 0;
            while done < total {
                let spp = (total - done).min(64);
                match render_pass(scene, settings, done, spp, control, None) {
                    Some(sums) => film.add_pass(&sums, spp),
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
                let d = if passes == 0 { None } else { Some(deadline) };
                match render_pass(scene, settings, done, spp, control, d) {
                    Some(sums) => film.add_pass(&sums, spp),
                    None => {
                        cancelled = control.cancel.load(Ordering::Relaxed);
                        break;
                    }
                }
                done += spp;
                passes += 1;
                let pass_time = pass_start.elapsed().as_secs_f64() / spp as f64;
                let left = deadline
                    .saturating_duration_since(Instant::now())
                    .as_secs_f64();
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
    }
}
