//! The settings panel: view, render settings, camera, display. Widgets edit
//! copies; a changed copy becomes a command.

use super::labelled_drag;
use crate::command::Command;
use crate::display::{DisplayConfig, ToneMap};
use crate::palette;
use crate::settings::{Limit, RenderConfig};
use crate::state::ViewerState;
use crate::view::View;
use eframe::egui;
use photonmap::Method;

pub fn show(ui: &mut egui::Ui, state: &ViewerState) -> Vec<Command> {
    let mut out = Vec::new();
    egui::ScrollArea::vertical().show(ui, |ui| {
        view_section(ui, state, &mut out);
        ui.separator();
        ui.heading("Render");
        let mut config = state.config.clone();
        render_section(ui, state, &mut config);
        if let Err(e) = state.settings_problem() {
            let text = egui::RichText::new(format!("Not rendering: {e}")).color(super::colour(palette::ERROR));
            ui.add(egui::Label::new(text).wrap());
        }
        if ui
            .button("Defaults")
            .on_hover_text("The viewer's defaults for this scene")
            .clicked()
        {
            out.push(Command::ResetConfig);
        } else if config != state.config {
            out.push(Command::SetConfig(Box::new(config)));
        }
        ui.separator();
        camera_section(ui, state, &mut out);
        ui.separator();
        let mut display = state.display;
        display_section(ui, &mut display);
        if display != state.display {
            out.push(Command::SetDisplay(display));
        }
    });
    out
}

fn view_section(ui: &mut egui::Ui, state: &ViewerState, out: &mut Vec<Command>) {
    ui.heading("View");
    let mut view = state.view;
    egui::ComboBox::from_label("Show")
        .selected_text(view.label())
        .show_ui(ui, |ui| {
            for v in View::ALL {
                ui.selectable_value(&mut view, v, v.label()).on_hover_text(v.tooltip());
            }
        });
    ui.horizontal_wrapped(|ui| {
        for v in [
            View::Beauty,
            View::Caustic,
            View::Split,
            View::GlobalMap,
            View::PathTracer,
        ] {
            ui.selectable_value(&mut view, v, v.short_label())
                .on_hover_text(v.tooltip());
        }
    });
    if view != state.view {
        out.push(Command::SetView(view));
    }
}

fn render_section(ui: &mut egui::Ui, state: &ViewerState, c: &mut RenderConfig) {
    let scene = &state.scene.scene;
    method_setting(ui, &mut c.method);
    // What a setting left alone is: the defaults at this render's size.
    let d = c.defaults_at(scene, state.render_size());
    photon_settings(ui, scene, c.method, &d, &mut c.overrides);
    let (pm, o) = (&d.photon_mapper, &mut c.overrides);
    let mut depth = o.max_bounces.unwrap_or(pm.photons.max_bounces);
    ui.add(egui::Slider::new(&mut depth, 1..=128).text("Max depth"))
        .on_hover_text("Longest light path (photon bounces and path-tracer bounces).");
    set_if_changed(&mut o.max_bounces, depth, pm.photons.max_bounces);
    override_drag(
        ui,
        "Seed",
        &mut o.seed,
        d.seed,
        0..=u64::MAX,
        "Random seed: the same seed and settings give the same image.",
    );
    ui.add(egui::Slider::new(&mut c.resolution_scale, 0.1..=1.0).text("Resolution"))
        .on_hover_text("Render resolution as a fraction of the window's image area: lower is faster.");
    limit_setting(ui, &mut c.limit);
    if c.fixed_size.is_some() {
        ui.horizontal(|ui| {
            ui.label("Fixed size (reference)");
            if ui
                .button("Unlock")
                .on_hover_text("Render at the window's size again")
                .clicked()
            {
                c.fixed_size = None;
            }
        });
    }
}

/// The photon maps' settings (those of pm alone greyed out under ptc and pt).
fn photon_settings(
    ui: &mut egui::Ui,
    scene: &photonmap::Scene,
    method: Method,
    d: &photonmap::RenderSettings,
    o: &mut photonmap::integrator::Overrides,
) {
    let pm = &d.photon_mapper;
    let photon_mapper = method == Method::PhotonMapper;
    ui.add_enabled_ui(photon_mapper, |ui| {
        override_drag(ui, "Global photons / pass", &mut o.global_photons, pm.photons.global_photons, 1_000..=20_000_000, "Photons traced per pass for the global map, which lights the final-gather rays (indirect light). Photon mapper only.");
    });
    let has_specular = scene.caustics_possible();
    ui.add_enabled_ui(has_specular && method.uses_photons(), |ui| {
        override_drag(ui, "Caustic photons / pass", &mut o.caustic_photons, pm.photons.caustic_photons, 0..=20_000_000, "Photons aimed at mirrors and glass per pass, for sharp caustics. Off when the scene has no specular surface.");
    });
    if !has_specular {
        ui.weak("No mirror or glass: no caustic map");
    }
    ui.add_enabled_ui(photon_mapper, |ui| {
        override_drag(
            ui,
            "k (global)",
            &mut o.k_global,
            pm.k_global,
            1..=1000,
            "How many photons the automatic global radius aims to gather at each point: more is smoother but blurrier.",
        );
    });
    override_drag(
        ui,
        "k (caustic)",
        &mut o.k_caustic,
        pm.k_caustic,
        1..=1000,
        "How many photons the automatic caustic radius aims to gather: more is smoother, fewer is sharper.",
    );
    let scene_radius = scene.bounds.radius();
    radius_setting(ui, "Global radius", &mut o.global_radius, scene_radius);
    radius_setting(ui, "Caustic radius", &mut o.caustic_radius, scene_radius);
    let mut alpha = o.alpha.unwrap_or(pm.alpha);
    ui.horizontal(|ui| {
        let l = ui.label("α (radius shrink)");
        ui.add(egui::DragValue::new(&mut alpha).speed(0.005).max_decimals(3))
            .labelled_by(l.id)
            .on_hover_text("How fast the lookup radius shrinks from pass to pass, in (0, 1): smaller shrinks faster (less blur, more noise).");
    });
    set_if_changed(&mut o.alpha, alpha, pm.alpha);
    ui.add_enabled_ui(photon_mapper, |ui| {
        let mut rays = o.gather_rays.unwrap_or(pm.gather_rays);
        ui.add(egui::Slider::new(&mut rays, 0..=64).text("Gather rays"))
            .on_hover_text("Final-gather rays per pixel sample: more gives smoother indirect light per pass.");
        set_if_changed(&mut o.gather_rays, rays, pm.gather_rays);
        let mut glossy = o.glossy_threshold.unwrap_or(pm.glossy_threshold);
        ui.add(egui::Slider::new(&mut glossy, 0.0..=1.0).text("Glossy threshold"))
            .on_hover_text(
                "Surfaces smoother than this roughness are followed like mirrors; rougher ones get photons.",
            );
        set_if_changed(&mut o.glossy_threshold, glossy, pm.glossy_threshold);
    });
}

fn method_setting(ui: &mut egui::Ui, method: &mut Method) {
    ui.horizontal(|ui| {
        ui.radio_value(method, Method::PhotonMapper, "Photon mapper")
            .on_hover_text("Progressive photon mapping with final gathering: fast caustics and indirect light.");
        ui.radio_value(method, Method::PathTracer, "Path tracer")
            .on_hover_text("The unbiased reference path tracer: slow to converge on caustics.");
    });
    ui.horizontal(|ui| {
        ui.radio_value(method, Method::Hybrid, "PT + caustic map")
            .on_hover_text("Path tracing for all but caustics, which come from the progressive caustic map.");
        ui.radio_value(method, Method::Connected, "PT + connections")
            .on_hover_text("PT + caustic map, and each surface point also connects to where a light path first landed: for rooms lit through a small bright patch.");
        ui.radio_value(method, Method::Vcm, "VCM")
            .on_hover_text("The default: vertex connection and merging — light sampling, connections to light paths and merging with their photons at every surface point, each path weighed to the technique that finds it best.");
    });
}

/// A number widget for an override: shows the override, else the default
/// `shown`; a change sets the override.
fn override_drag<T: egui::emath::Numeric>(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut Option<T>,
    shown: T,
    range: std::ops::RangeInclusive<T>,
    tip: &str,
) {
    let mut v = value.unwrap_or(shown);
    labelled_drag(ui, label, &mut v, range, tip);
    set_if_changed(value, v, shown);
}

/// Sets the override `value` to `v` when `v` differs from what it showed.
fn set_if_changed<T: PartialEq + Copy>(value: &mut Option<T>, v: T, shown: T) {
    if v != value.unwrap_or(shown) {
        *value = Some(v);
    }
}

fn camera_section(ui: &mut egui::Ui, state: &ViewerState, out: &mut Vec<Command>) {
    ui.heading("Camera");
    let mut orbit = state.orbit;
    let mut fov = orbit.yfov.to_degrees();
    if ui
        .add(egui::Slider::new(&mut fov, 5.0..=120.0).text("Field of view (°)"))
        .on_hover_text("Vertical field of view")
        .changed()
    {
        orbit.yfov = fov.to_radians();
        out.push(Command::SetCamera(orbit));
    }
    ui.horizontal(|ui| {
        if ui
            .button("Scene camera")
            .on_hover_text("The camera the scene file defines")
            .clicked()
        {
            out.push(Command::SetCamera(state.scene.home()));
        }
        let cams = &state.scene.scene.cameras;
        if cams.len() > 1 {
            egui::ComboBox::from_label("Cameras")
                .selected_text(format!("{} in file", cams.len()))
                .show_ui(ui, |ui| {
                    for (name, cam) in cams {
                        if ui.selectable_label(false, name).clicked() {
                            out.push(Command::SetCamera(state.scene.orbit_from(cam)));
                        }
                    }
                });
        }
    });
    ui.weak("Drag: orbit · right/middle drag: pan · wheel: zoom · WASD/QE: fly");
}

fn display_section(ui: &mut egui::Ui, d: &mut DisplayConfig) {
    ui.heading("Display");
    ui.add(egui::Slider::new(&mut d.exposure, -10.0..=10.0).text("Exposure (stops)"))
        .on_hover_text("Brightens (positive) or darkens the displayed image; the render is unchanged.");
    egui::ComboBox::from_label("Tone mapping")
        .selected_text(d.tone_map.label())
        .show_ui(ui, |ui| {
            for tm in ToneMap::ALL {
                ui.selectable_value(&mut d.tone_map, tm, tm.label());
            }
        });
    ui.checkbox(&mut d.show_photons, "Show photons")
        .on_hover_text("Draw a sample of the photons over the image: global in blue, caustic in orange.");
    ui.add_enabled_ui(d.show_photons, |ui| {
        ui.add(egui::Slider::new(&mut d.photon_points, 100..=20_000).text("Photons drawn per map"))
            .on_hover_text("A random subset, so the points keep the maps' density.");
        ui.checkbox(&mut d.photons_by_flux, "Colour photons by flux")
            .on_hover_text("Each photon in its own colour and brightness instead of by map.");
    });
    ui.checkbox(&mut d.probe, "Gather-radius probe")
        .on_hover_text("Hover the image to see the photons a density estimate uses there, its radius and value.");
}

fn radius_setting(ui: &mut egui::Ui, label: &str, value: &mut Option<f32>, scene_radius: f32) {
    ui.horizontal(|ui| {
        let mut auto = value.is_none();
        if ui
            .checkbox(&mut auto, format!("{label}: auto"))
            .on_hover_text(
                "Automatic: chosen from the photon density where the camera looks, so about k photons are found.",
            )
            .changed()
        {
            *value = if auto {
                None
            } else {
                Some(scene_radius.max(1e-6) * 0.02)
            };
        }
        if let Some(r) = value {
            let l = ui.label("r");
            ui.add(egui::DragValue::new(r).speed(scene_radius.max(1e-6) * 0.001))
                .labelled_by(l.id)
                .on_hover_text("First-pass lookup radius in scene units; it shrinks with every pass.");
        }
    });
}

fn limit_setting(ui: &mut egui::Ui, limit: &mut Limit) {
    ui.horizontal(|ui| {
        ui.label("Stop after");
        let tip = "Refine until paused, or stop after a number of passes or seconds.";
        ui.radio_value(limit, Limit::None, "never").on_hover_text(tip);
        if ui
            .radio(matches!(limit, Limit::Passes(_)), "passes")
            .on_hover_text(tip)
            .clicked()
        {
            *limit = Limit::Passes(100);
        }
        if ui
            .radio(matches!(limit, Limit::Seconds(_)), "seconds")
            .on_hover_text(tip)
            .clicked()
        {
            *limit = Limit::Seconds(60.0);
        }
    });
    match limit {
        Limit::Passes(n) => labelled_drag(ui, "passes", n, 1..=100_000, "Stop refining after this many passes."),
        Limit::Seconds(t) => labelled_drag(
            ui,
            "seconds",
            t,
            1.0..=86_400.0,
            "Stop refining after this many seconds.",
        ),
        Limit::None => {}
    }
}
