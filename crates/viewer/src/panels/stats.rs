//! The stats panel: progress, photon-map numbers, the probe's readings,
//! the heat map's legend and the convergence plot. Read-only.

use super::row;
use crate::state::ViewerState;
use crate::view::{View, radius_range};
use eframe::egui;
use photonmap::integrator::Probe;

/// What the app knows besides the state: the worker's status line and
/// recent frame timings (mean, max in seconds).
pub struct Readings {
    pub status: String,
    pub frame_interval: Option<(f32, f32)>,
    pub ui_work: Option<(f32, f32)>,
}

pub fn show(ui: &mut egui::Ui, state: &ViewerState, readings: &Readings) {
    egui::ScrollArea::vertical().show(ui, |ui| {
        ui.heading("Progress");
        egui::Grid::new("stats").num_columns(2).striped(true).show(ui, |ui| {
            progress_rows(ui, state, readings);
        });
        if let Some(pm) = &state.render.latest {
            if pm.pass.stats.caustics_skipped {
                ui.weak("Skipped: caustic map (no specular surface)");
            }
            if pm.pass.stats.gathering_skipped {
                ui.weak("Skipped: final gathering (no indirect light)");
            }
        }
        if let Some((_, p)) = &state.probe {
            ui.separator();
            ui.heading("Probe");
            probe_grid(ui, p);
        }
        if state.view == View::RadiusHeat
            && let Some((lo, hi)) = state
                .render
                .latest
                .as_ref()
                .and_then(|p| p.radius_map.as_deref())
                .and_then(radius_range)
        {
            ui.separator();
            ui.label(format!("k-NN radius: blue {lo:.4} … red {hi:.4} (log scale)"));
        }
        ui.separator();
        convergence(ui, state);
    });
}

fn progress_rows(ui: &mut egui::Ui, state: &ViewerState, readings: &Readings) {
    let r = &state.render;
    let s = &r.stats;
    let method = match r.job.as_ref().map(|j| j.settings.method) {
        Some(photonmap::Method::PathTracer) => "path tracer",
        Some(photonmap::Method::PhotonMapper) => "photon mapper",
        Some(photonmap::Method::Hybrid) => "path tracer + caustic map",
        Some(photonmap::Method::Connected) => "path tracer + connections + caustic map",
        Some(photonmap::Method::Vcm) => "vertex connection and merging",
        None => "–",
    };
    row(ui, "Method", method.to_string());
    row(ui, "Passes", s.passes.to_string());
    row(ui, "Samples / pixel", r.acc.beauty.samples_per_pixel().to_string());
    row(ui, "Resolution", format!("{}×{}", r.acc.size.0, r.acc.size.1));
    row(ui, "Time / pass", format!("{:.0} ms", s.last_pass.as_secs_f64() * 1e3));
    row(ui, "Render time", format!("{:.1} s", s.render_time.as_secs_f64()));
    if let Some(t) = s.first_image {
        row(ui, "First image after", format!("{:.0} ms", t.as_secs_f64() * 1e3));
    }
    if r.latest.is_some() || s.photons_global > 0 {
        row(ui, "Global photons", format_count(s.photons_global));
        row(ui, "Caustic photons", format_count(s.photons_caustic));
        let pt = s.photon_time.as_secs_f64();
        if pt > 0.0 {
            let rate = (s.photons_global + s.photons_caustic) as f64 / pt;
            row(ui, "Photons / s", format_count(rate as u64));
        }
    }
    if let Some(pm) = &r.latest {
        row(ui, "Global radius", format!("{:.4}", pm.pass.stats.global_radius));
        row(ui, "Caustic radius", format!("{:.4}", pm.pass.stats.caustic_radius));
        row(
            ui,
            "Map memory",
            format!("{:.1} MB", pm.pass.stats.map_bytes as f64 / 1e6),
        );
    }
    if !state.deterministic {
        if let Some((mean, max)) = readings.frame_interval {
            row(
                ui,
                "Frame interval",
                format!("{:.1} ms (max {:.0})", mean * 1e3, max * 1e3),
            );
        }
        if let Some((mean, max)) = readings.ui_work {
            row(
                ui,
                "UI work / frame",
                format!("{:.2} ms (max {:.1})", mean * 1e3, max * 1e3),
            );
        }
    }
    row(ui, "Status", readings.status.clone());
}

fn convergence(ui: &mut egui::Ui, state: &ViewerState) {
    ui.heading("Convergence");
    let Some(r) = &state.reference else {
        ui.weak("File > Load reference to plot relMSE against time.");
        return;
    };
    ui.label(format!("Reference: {}", r.path.display()));
    if state.camera() != state.scene.scene.camera {
        ui.weak("Camera moved: reset it to compare with the reference.");
    }
    if let Some(last) = state.render.convergence.last() {
        ui.label(format!("relMSE {:.3e} at {:.1} s", last[1], last[0]));
    }
    let pts: Vec<[f64; 2]> = state.render.convergence.iter().map(|p| [p[0], p[1].log10()]).collect();
    egui_plot::Plot::new("convergence")
        .height(180.0)
        .x_axis_label("time (s)")
        .y_axis_label("relMSE")
        .y_axis_formatter(|m, _| format!("1e{:.1}", m.value))
        .allow_scroll(false)
        .show(ui, |plot| {
            plot.line(egui_plot::Line::new("relMSE", pts));
        });
}

fn probe_grid(ui: &mut egui::Ui, p: &Probe) {
    egui::Grid::new("probe").num_columns(3).striped(true).show(ui, |ui| {
        let mut line = |k: &str, g: String, c: String| {
            ui.label(k);
            ui.label(g);
            ui.label(c);
            ui.end_row();
        };
        line("", "global".into(), "caustic".into());
        line(
            "photons found",
            p.global.photons.len().to_string(),
            p.caustic.photons.len().to_string(),
        );
        line(
            "radius",
            format!("{:.4}", p.global.radius),
            format!("{:.4}", p.caustic.radius),
        );
        let f = |r: Option<f32>| r.map_or("–".to_string(), |r| format!("{r:.4}"));
        line("k-NN radius", f(p.global.knn_radius), f(p.caustic.knn_radius));
        line(
            "estimate (lum.)",
            format!("{:.4}", photonmap::luminance(p.global.estimate)),
            format!("{:.4}", photonmap::luminance(p.caustic.estimate)),
        );
    });
}

pub fn format_count(n: u64) -> String {
    match n {
        0..1_000 => n.to_string(),
        1_000..1_000_000 => format!("{:.1} k", n as f64 / 1e3),
        _ => format!("{:.2} M", n as f64 / 1e6),
    }
}

/// The status line while a pass runs: which pass, and how much of it is
/// done (a big image's pass takes seconds).
pub fn rendering_status(done: f32, preview: bool, passes: u32) -> String {
    let done = if done.is_nan() { 0.0 } else { done.clamp(0.0, 1.0) };
    let percent = (done * 100.0).floor();
    if preview {
        format!("rendering a preview ({percent:.0} %)")
    } else {
        format!("rendering pass {} ({percent:.0} %)", passes + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_read_like_numbers() {
        assert_eq!(format_count(999), "999");
        assert_eq!(format_count(125_000), "125.0 k");
        assert_eq!(format_count(2_500_000), "2.50 M");
    }

    #[test]
    fn the_status_line_names_the_pass_and_its_progress() {
        assert_eq!(rendering_status(0.0, true, 0), "rendering a preview (0 %)");
        assert_eq!(rendering_status(0.376, false, 0), "rendering pass 1 (37 %)");
        assert_eq!(rendering_status(1.5, false, 9), "rendering pass 10 (100 %)");
        assert_eq!(rendering_status(f32::NAN, false, 2), "rendering pass 3 (0 %)");
    }
}
