//! The real app under egui_kittest, drawn with wgpu (Mesa's lavapipe in
//! CI), fed a deterministic pass instead of the worker: panels, view
//! switches, the split view, the probe, a bad file, and the UI's
//! independence from a blocked render.
//!
//! Snapshots live in `tests/snapshots/`; `UPDATE_SNAPSHOTS=1 cargo test -p
//! photonmap-viewer --test ui` rewrites them (look at them before committing).

use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};
use photonmap::Method;
use photonmap::glam::Vec2;
use photonmap::integrator::ProgressiveRender;
use photonmap_viewer::settings::RenderConfig;
use photonmap_viewer::view::View;
use photonmap_viewer::worker::{PassUpdate, sample_photons};
use photonmap_viewer::{LoadedScene, Startup, ViewerApp};
use std::sync::Arc;
use std::time::{Duration, Instant};

const SIZE: (u32, u32) = (96, 72);

/// The photon mapper's settings: these tests show its views (global map,
/// split, probe of both maps); the default method, ptc, traces no global
/// map.
fn pm_config() -> RenderConfig {
    RenderConfig {
        method: Method::PhotonMapper,
        ..RenderConfig::default()
    }
}

/// One real photon-mapper pass of the default scene at `SIZE`, with fixed
/// timings: the same bytes on every run.
fn injected_pass(scene: &LoadedScene, generation: u64) -> PassUpdate {
    let settings = pm_config()
        .render_settings(&scene.scene, View::Beauty, false, SIZE, None)
        .expect("valid settings");
    let mut render = ProgressiveRender::new(&scene.scene, settings).expect("valid settings");
    let mut pass = render.next_pass(&|| false).expect("not stopped");
    pass.time = Duration::from_millis(500);
    let photons = pass.photons.as_mut().expect("photon mapper");
    photons.stats.photon_time = Duration::from_millis(250);
    let sample = Arc::new(sample_photons(&photons.maps, 2_000));
    PassUpdate {
        generation,
        preview: false,
        pass,
        photons: Some(sample),
        radius_map: None,
        photon_cache: render.photon_cache().cloned(),
    }
}

fn harness(render: bool) -> Harness<'static, ViewerApp> {
    Harness::builder()
        .with_size(eframe::egui::Vec2::new(1000.0, 640.0))
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = ViewerApp::new(
                cc,
                Startup {
                    scene: LoadedScene::default_scene(),
                    render,
                    open: None,
                },
            );
            app.state.deterministic = true;
            app.state.config = pm_config();
            app
        })
}

/// Compares with the committed snapshot. A little slack for anti-aliasing
/// differences of lavapipe on another CPU (its JIT picks the vector width):
/// up to 200 of the 640 000 pixels may differ by more than 1.0; a change of
/// view or layout moves many thousands.
fn snapshot(h: &mut Harness<'static, ViewerApp>, name: &str) {
    h.snapshot_options(name, &SnapshotOptions::default().threshold(1.0).max_failed_pixels(200));
}

/// A harness showing the injected pass, with no worker.
fn injected() -> Harness<'static, ViewerApp> {
    let mut h = harness(false);
    let scene = h.state().state.scene.clone();
    let g = h.state_mut().begin_injected(SIZE);
    let pass = injected_pass(&scene, g);
    h.state_mut().inject(pass);
    h.run();
    h
}

#[test]
fn panels_and_the_beauty_view() {
    let mut h = injected();
    assert_eq!(h.state().accumulation().passes, 1);
    // The stats panel shows the injected numbers.
    h.get_by_label("Passes");
    h.get_by_label("Global radius");
    h.get_by_label("Global photons");
    snapshot(&mut h, "beauty");
}

#[test]
fn view_buttons_switch_the_view() {
    let mut h = injected();
    let before = h.state().display_pixels().expect("beauty pixels");
    h.get_by_label("Caustic").click();
    h.run();
    assert_eq!(h.state().state.view, View::Caustic);
    let after = h.state().display_pixels().expect("caustic pixels");
    assert_ne!(before, after, "the caustic view should differ from beauty");
    snapshot(&mut h, "caustic");
}

#[test]
fn split_view_shows_caustic_and_global_sides() {
    let mut h = injected();
    h.state_mut().state.view = View::Split;
    h.state_mut().state.display.split = 0.35;
    h.run();
    snapshot(&mut h, "split");
    h.state_mut().state.view = View::FalseColour;
    h.run();
    snapshot(&mut h, "false_colour");
}

#[test]
fn probe_on_a_known_pixel() {
    let mut h = injected();
    h.state_mut().state.display.probe = true;
    // The floor below the glass sphere, where the caustic is.
    h.state_mut().probe_at(Vec2::new(66.5, 62.5));
    h.run();
    let p = h
        .state()
        .state
        .probe
        .as_ref()
        .map(|p| &p.1)
        .expect("the floor is hit")
        .clone();
    assert!(!p.global.photons.is_empty(), "no global photons found");
    assert!(p.global.radius > 0.0 && p.caustic.radius > 0.0);
    assert!(
        p.global
            .photons
            .iter()
            .all(|ph| ph.position.distance(p.point) <= p.global.radius * 1.001)
    );
    assert!(p.global.estimate.is_finite());
    h.get_by_label("photons found");
    snapshot(&mut h, "probe");
}

#[test]
fn photons_overlay_draws() {
    let mut h = injected();
    h.state_mut().state.display.show_photons = true;
    h.run();
    snapshot(&mut h, "photons");
}

#[test]
fn a_broken_file_shows_an_error_and_keeps_the_scene() {
    let mut h = injected();
    // A committed file (a fixed path keeps the snapshot's text fixed).
    let bad = std::path::PathBuf::from("tests/data/broken.glb");
    let scene_id = h.state().state.scene.id();
    h.state_mut().open_blocking(bad.clone());
    h.run();
    let err = h.state().state.error.clone().expect("an error");
    assert!(err.contains("broken.glb"), "{err}");
    assert_eq!(
        h.state().state.scene.id(),
        scene_id,
        "the default scene must stay loaded"
    );
    assert_eq!(h.state().accumulation().passes, 1, "nothing rendered is lost");
    h.get_by_label_contains("broken.glb");
    snapshot(&mut h, "bad_file");
    h.get_by_label("Dismiss").click();
    h.run();
    assert!(h.state().state.error.is_none());
}

#[test]
fn the_ui_never_waits_on_a_held_render() {
    let mut h = harness(true);
    h.state().worker().expect("a worker").hold().set(true);
    // Frames keep coming while the worker sits inside its first pass.
    let deadline = Instant::now() + Duration::from_secs(60);
    while !h.state().worker().expect("worker").is_busy() {
        assert!(Instant::now() < deadline, "the worker never started");
        h.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    for _ in 0..20 {
        h.step();
    }
    assert!(
        h.state().worker().expect("worker").is_busy(),
        "the hold should keep it inside the pass"
    );
    // Input is handled: a view switch restarts the render without blocking.
    h.get_by_label("Reference PT").click();
    for _ in 0..5 {
        h.step();
    }
    assert_eq!(h.state().state.view, View::PathTracer);
    assert_eq!(h.state().accumulation().passes, 0);
    h.state().worker().expect("worker").hold().set(false);
    // Released, the restarted render delivers.
    let deadline = Instant::now() + Duration::from_secs(120);
    while h.state().accumulation().passes == 0 {
        assert!(Instant::now() < deadline, "no pass after the release");
        h.step();
        std::thread::sleep(Duration::from_millis(10));
    }
}
