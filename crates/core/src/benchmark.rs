//! Error against time: one render from scratch per curve, its image taken
//! as each budget is spent, every phase timed, each image compared with a
//! reference. The `photonmap bench` command and the tests share this code, and the error comes from
//! [`crate::metrics::compare`], so the CSV's relMSE is what `compare` prints.

use crate::LoadError;
use crate::film::Image;
use crate::integrator::{
    Budget, Method, Overrides, Preset, ProgressiveRender, RenderControl, RenderOutput, RenderSettings, SettingsError,
};
use crate::metrics::{ErrorMetrics, compare};
use crate::scene::{EnvironmentChoice, EnvironmentError, Scene, light_scene, load_gltf};
use std::path::Path;
use std::time::{Duration, Instant};

/// Why a timed run could not be done.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Load(#[from] LoadError),
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error(transparent)]
    Environment(#[from] EnvironmentError),
}

/// Seconds spent in each phase of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    pub load_s: f64,
    pub accel_s: f64,
    pub photon_trace_s: f64,
    pub map_build_s: f64,
    pub render_s: f64,
}

/// One timed run.
#[derive(Clone, Debug)]
pub struct TimedRun {
    pub method: Method,
    /// The budget asked for (seconds of wall time, all phases), or `None`
    /// for a sample budget.
    pub budget_s: Option<f64>,
    pub elapsed_s: f64,
    pub passes: u32,
    /// Samples per pixel (pt) or photons traced (pm).
    pub samples_or_photons: u64,
    pub phases: PhaseTimes,
    pub image: Image,
    pub error: ErrorMetrics,
}

/// Renders `scene_path` from scratch with `method` within `budget` (a time
/// budget counts loading and BVH build), at the reference's size, and
/// measures the error against `reference`.
pub fn timed_run(
    scene_path: &Path,
    reference: &Image,
    method: Method,
    budget: Budget,
    seed: u64,
) -> Result<TimedRun, BenchError> {
    let mut runs = timed_runs(
        scene_path,
        reference,
        method,
        &[budget],
        seed,
        &EnvironmentChoice::Automatic,
    )?;
    Ok(runs.remove(0))
}

/// [`timed_run`] for each of `budgets` (ascending, all of one kind) from a
/// single render, the scene lit as `environment` says: the image is taken as each budget is spent, which is the
/// image a run with that budget alone would have made
/// ([`ProgressiveRender::run_with_checkpoints`]). A curve to 600 s thus
/// costs 600 s, not the sum of its budgets.
pub fn timed_runs(
    scene_path: &Path,
    reference: &Image,
    method: Method,
    budgets: &[Budget],
    seed: u64,
    environment: &EnvironmentChoice,
) -> Result<Vec<TimedRun>, BenchError> {
    let start = Instant::now();
    let mut desc = load_gltf(scene_path)?;
    light_scene(&mut desc, environment)?;
    let load_s = start.elapsed().as_secs_f64();
    let t = Instant::now();
    let scene = Scene::build(desc);
    let accel_s = t.elapsed().as_secs_f64();
    // Time budgets count loading and the BVH build.
    let setup = start.elapsed();
    let render_budgets: Vec<Budget> = budgets
        .iter()
        .map(|&b| match b {
            Budget::Time(total) => Budget::Time(total.saturating_sub(setup).max(Duration::from_millis(1))),
            b => b,
        })
        .collect();
    let overrides = Overrides {
        seed: Some(seed),
        ..Overrides::size(reference.width, reference.height)
    };
    let settings = RenderSettings {
        budget: render_budgets.last().copied().unwrap_or(Budget::Samples(1)),
        ..RenderSettings::resolve(&scene, method, Preset::Final, &overrides)?
    };
    let mut runs = Vec::with_capacity(budgets.len());
    let render = ProgressiveRender::new(&scene, settings)?;
    render.run_with_checkpoints(&render_budgets, &RenderControl::default(), |out| {
        let budget = budgets[runs.len()];
        runs.push(checkpoint_run(method, budget, start, (load_s, accel_s), out, reference));
    });
    Ok(runs)
}

/// One checkpoint of [`timed_runs`] as a [`TimedRun`].
fn checkpoint_run(
    method: Method,
    budget: Budget,
    start: Instant,
    (load_s, accel_s): (f64, f64),
    out: RenderOutput,
    reference: &Image,
) -> TimedRun {
    let elapsed_s = start.elapsed().as_secs_f64();
    let render_total_s = out.elapsed.as_secs_f64();
    // The photon mapper reports its photon time; the rest is rendering.
    let (photon_trace_s, render_s) = match &out.pm_stats {
        Some(st) => (st.photon_trace_s, (render_total_s - st.photon_trace_s).max(0.0)),
        None => (0.0, render_total_s),
    };
    let image = out.film.image();
    let error = compare(&image, reference);
    TimedRun {
        method,
        budget_s: match budget {
            Budget::Time(d) => Some(d.as_secs_f64()),
            Budget::Samples(_) | Budget::Unlimited => None,
        },
        elapsed_s,
        passes: out.passes,
        samples_or_photons: match &out.pm_stats {
            Some(st) => st.photons_global + st.photons_caustic,
            None => out.film.samples_per_pixel(),
        },
        phases: PhaseTimes {
            load_s,
            accel_s,
            photon_trace_s,
            // Map builds run inside each pass's photon phase and are counted there.
            map_build_s: 0.0,
            render_s,
        },
        image,
        error,
    }
}

/// Least-squares slope of `ln y` against `ln x` (points with non-positive
/// values are ignored). `None` with fewer than two usable points.
pub fn log_log_slope(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Median of `v` (empty: NaN).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    match s.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_power_law() {
        let pts: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(-1.0)))
            .collect();
        assert!((log_log_slope(&pts).unwrap() + 1.0).abs() < 1e-12);
        assert!(log_log_slope(&pts[..1]).is_none());
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
