//! The viewer window: menus, settings, the image with its overlays, stats
//! and the convergence plot. Runs on the UI thread and never waits on the
//! render worker (see `worker.rs`).

use crate::accumulation::{Accumulation, Component};
use crate::camera_control::OrbitCamera;
use crate::overlay::{disc_outline, flux_colour, project};
use crate::settings::{DisplayConfig, RenderConfig, ToneMap};
use crate::view::{View, compose, radius_range};
use crate::worker::{Job, PassUpdate, PhotonSample, PmUpdate, Worker};
use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, Vec2 as EVec2};
use photonmap::glam::{Vec2, Vec3};
use photonmap::integrator::{Probe, probe_pixel};
use photonmap::metrics::compare;
use photonmap::scene::{Camera, default_scene};
use photonmap::{Image, LoadError, Method, Scene};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

/// A scene the viewer has loaded.
#[derive(Clone)]
pub struct LoadedScene {
    pub scene: Arc<Scene>,
    /// `None` for the embedded default scene.
    pub path: Option<PathBuf>,
    pub id: u64,
}

impl LoadedScene {
    pub fn default_scene() -> LoadedScene {
        LoadedScene {
            scene: Arc::new(Scene::build(default_scene::description())),
            path: None,
            id: 0,
        }
    }

    fn name(&self) -> String {
        match &self.path {
            Some(p) => p.display().to_string(),
            None => "embedded default scene".into(),
        }
    }
}

/// Running totals of the current render.
#[derive(Clone, Debug, Default)]
pub struct RunStats {
    pub passes: u32,
    pub photons_global: u64,
    pub photons_caustic: u64,
    pub photon_time: Duration,
    pub last_pass: Duration,
    pub render_time: Duration,
    /// From the start of this render to its first pass on screen.
    pub first_image: Option<Duration>,
}

/// How the app starts.
pub struct Startup {
    pub scene: LoadedScene,
    /// Render in the background (off in tests that inject passes).
    pub render: bool,
    /// A file to load after start (shown as an error if it fails).
    pub open: Option<PathBuf>,
}

/// What the current render is of; a change restarts it.
#[derive(Clone, Debug, PartialEq)]
struct JobKey {
    scene_id: u64,
    camera: Camera,
    config: RenderConfig,
    size: (u32, u32),
    radius_map: bool,
}

/// A reference image for the convergence plot.
struct Reference {
    path: PathBuf,
    image: Image,
}

const RECENT_KEY: &str = "photonmap-viewer.recent";
const MAX_RECENT: usize = 8;

pub struct ViewerApp {
    worker: Option<Worker>,
    scene: LoadedScene,
    next_scene_id: u64,
    orbit: OrbitCamera,
    pub config: RenderConfig,
    pub display: DisplayConfig,
    pub view: View,
    paused: bool,
    generation: u64,
    job: Option<JobKey>,
    job_started: Instant,
    acc: Accumulation,
    /// The low-resolution preview shown until the first pass is in.
    preview: Option<Accumulation>,
    latest: Option<PmUpdate>,
    stats: RunStats,
    texture: Option<egui::TextureHandle>,
    texture_dirty: bool,
    /// The last error (bad file, failed save), shown until dismissed.
    pub error: Option<String>,
    notice: Option<String>,
    loading: Option<(PathBuf, Receiver<Result<Scene, LoadError>>)>,
    reference: Option<Reference>,
    convergence: Vec<[f64; 2]>,
    recent: Vec<PathBuf>,
    probe: Option<(Vec2, Probe)>,
    frame_times: VecDeque<f32>,
    /// Time spent inside `ui` per frame (the UI thread's own work).
    ui_times: VecDeque<f32>,
    last_frame: Option<Instant>,
    image_area: EVec2,
    last_view: Option<View>,
    /// Hide wall-clock readings (frame times, time to first image) so a
    /// snapshot of injected state is the same on every run.
    pub deterministic: bool,
}

impl ViewerApp {
    pub fn new(cc: &eframe::CreationContext<'_>, startup: Startup) -> ViewerApp {
        let recent = cc
            .storage
            .and_then(|s| s.get_string(RECENT_KEY))
            .map(|s| s.lines().filter(|l| !l.is_empty()).map(PathBuf::from).collect())
            .unwrap_or_default();
        let worker = startup.render.then(|| {
            let ctx = cc.egui_ctx.clone();
            Worker::spawn(move || ctx.request_repaint())
        });
        let mut app = ViewerApp::with_scene(startup.scene, worker);
        app.recent = recent;
        if let Some(p) = startup.open {
            app.open(p);
        }
        app
    }

    fn with_scene(scene: LoadedScene, worker: Option<Worker>) -> ViewerApp {
        let config = RenderConfig::for_scene(&scene.scene);
        let orbit = OrbitCamera::from_camera(&scene.scene.camera, &scene.scene.bounds);
        let next_scene_id = scene.id + 1;
        ViewerApp {
            worker,
            scene,
            next_scene_id,
            orbit,
            config,
            display: DisplayConfig::default(),
            view: View::Beauty,
            paused: false,
            generation: 0,
            job: None,
            job_started: Instant::now(),
            acc: Accumulation::new((1, 1)),
            preview: None,
            latest: None,
            stats: RunStats::default(),
            texture: None,
            texture_dirty: true,
            error: None,
            notice: None,
            loading: None,
            reference: None,
            convergence: Vec::new(),
            recent: Vec::new(),
            probe: None,
            frame_times: VecDeque::new(),
            ui_times: VecDeque::new(),
            last_frame: None,
            image_area: EVec2::new(640.0, 480.0),
            last_view: None,
            deterministic: false,
        }
    }

    /// The current camera.
    pub fn camera(&self) -> Camera {
        self.orbit.camera()
    }

    pub fn accumulation(&self) -> &Accumulation {
        &self.acc
    }

    pub fn stats(&self) -> &RunStats {
        &self.stats
    }

    /// Recent UI work per frame and frame intervals (s), for the benchmark.
    pub fn frame_timings(&self) -> [Option<(f32, f32)>; 2] {
        [frame_stats(&self.ui_times), frame_stats(&self.frame_times)]
    }

    /// The render worker (`None` when started without rendering).
    pub fn worker(&self) -> Option<&Worker> {
        self.worker.as_ref()
    }

    pub fn probe(&self) -> Option<&Probe> {
        self.probe.as_ref().map(|p| &p.1)
    }

    pub fn scene(&self) -> &LoadedScene {
        &self.scene
    }

    /// Applies a pass as if the worker had sent it (tests inject fixed
    /// state this way; the generation must be the current one).
    pub fn inject(&mut self, update: PassUpdate) {
        self.apply(update);
    }

    /// Starts a render of `size` without a worker (for tests): resets the
    /// accumulation so injected passes of that size are taken.
    pub fn begin_injected(&mut self, size: (u32, u32)) -> u64 {
        self.generation += 1;
        self.acc = Accumulation::new(size);
        self.preview = None;
        self.stats = RunStats::default();
        self.latest = None;
        self.job_started = Instant::now();
        self.generation
    }

    /// Probes a render pixel (what hovering does).
    pub fn probe_at(&mut self, film: Vec2) {
        self.probe = self.compute_probe(film).map(|p| (film, p));
    }

    /// Starts loading `path` on a helper thread; the current scene stays
    /// until the new one has loaded, and stays if it fails.
    pub fn open(&mut self, path: PathBuf) {
        let (tx, rx) = std::sync::mpsc::channel();
        let p = path.clone();
        let spawned = std::thread::Builder::new()
            .name("photonmap-load".into())
            .spawn(move || {
                let _ = tx.send(photonmap::load_scene(&p));
            });
        match spawned {
            Ok(_) => self.loading = Some((path, rx)),
            Err(e) => self.error = Some(format!("{}: could not start loading: {e}", path.display())),
        }
    }

    /// Loads synchronously (tests and the first scene).
    pub fn open_blocking(&mut self, path: PathBuf) {
        let result = photonmap::load_scene(&path);
        self.finish_load(path, result);
    }

    fn finish_load(&mut self, path: PathBuf, result: Result<Scene, LoadError>) {
        match result {
            Ok(scene) => {
                for w in &scene.warnings {
                    log::warn!("{}: {w}", path.display());
                }
                self.scene = LoadedScene {
                    scene: Arc::new(scene),
                    path: Some(path.clone()),
                    id: self.next_scene_id,
                };
                self.next_scene_id += 1;
                self.config = RenderConfig {
                    fixed_size: self.config.fixed_size,
                    resolution_scale: self.config.resolution_scale,
                    ..RenderConfig::for_scene(&self.scene.scene)
                };
                self.orbit = OrbitCamera::from_camera(&self.scene.scene.camera, &self.scene.scene.bounds);
                self.error = None;
                self.notice = Some(format!("Loaded {}", path.display()));
                self.recent.retain(|p| p != &path);
                self.recent.insert(0, path);
                self.recent.truncate(MAX_RECENT);
                self.job = None;
            }
            // The error names the file and the reason; the scene stays.
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    fn poll_loading(&mut self) {
        let Some((path, rx)) = &self.loading else {
            return;
        };
        match rx.try_recv() {
            Ok(result) => {
                let path = path.clone();
                self.loading = None;
                self.finish_load(path, result);
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                self.error = Some(format!("{}: the loader stopped unexpectedly", path.display()));
                self.loading = None;
            }
        }
    }

    /// The render the current state asks for.
    fn wanted_job(&self) -> JobKey {
        let mut config = self.config.clone();
        match self.view {
            View::PathTracer => config.method = Method::PathTracer,
            View::GlobalMap => {
                config.method = Method::PhotonMapper;
                config.visualize_global_map = true;
            }
            _ => {}
        }
        if self.view != View::GlobalMap {
            config.visualize_global_map = false;
        }
        JobKey {
            scene_id: self.scene.id,
            camera: self.orbit.camera(),
            size: config.render_size((self.image_area.x, self.image_area.y)),
            radius_map: self.view == View::RadiusHeat,
            config,
        }
    }

    /// Restarts the render if anything it depends on changed.
    fn sync_job(&mut self) {
        let Some(worker) = &self.worker else {
            return;
        };
        let want = self.wanted_job();
        if self.job.as_ref() == Some(&want) {
            return;
        }
        self.generation = worker.start(Job {
            scene: self.scene.scene.clone(),
            scene_id: want.scene_id,
            camera: want.camera,
            config: want.config.clone(),
            size: want.size,
            radius_map: want.radius_map,
        });
        self.acc = Accumulation::new(want.size);
        self.preview = None;
        self.stats = RunStats::default();
        self.latest = None;
        self.probe = None;
        self.convergence.clear();
        self.job_started = Instant::now();
        self.job = Some(want);
        self.texture_dirty = true;
    }

    fn apply(&mut self, u: PassUpdate) {
        if u.generation != self.generation {
            return;
        }
        if u.preview {
            let mut p = Accumulation::new(u.size);
            if p.add(&u.data) && self.acc.passes == 0 {
                self.preview = Some(p);
                if let Some(pm) = u.pm {
                    self.latest = Some(pm);
                }
                if self.stats.first_image.is_none() && !self.deterministic {
                    self.stats.first_image = Some(self.job_started.elapsed());
                }
                self.texture_dirty = true;
            }
            return;
        }
        if u.size != self.acc.size {
            return;
        }
        if !self.acc.add(&u.data) {
            return;
        }
        self.stats.passes = self.acc.passes;
        self.stats.last_pass = u.pass_time;
        self.stats.render_time += u.pass_time;
        if self.stats.first_image.is_none() && !self.deterministic {
            self.stats.first_image = Some(self.job_started.elapsed());
        }
        if let Some(pm) = u.pm {
            self.stats.photons_global += pm.stats.photons_global;
            self.stats.photons_caustic += pm.stats.photons_caustic;
            self.stats.photon_time += pm.stats.photon_time;
            self.latest = Some(pm);
        }
        if let Some(r) = &self.reference
            && (r.image.width, r.image.height) == self.acc.size
            && self.camera() == self.scene.scene.camera
        {
            let m = compare(&self.acc.beauty.image(), &r.image);
            if m.relmse.is_finite() && m.relmse > 0.0 {
                self.convergence
                    .push([self.job_started.elapsed().as_secs_f64(), m.relmse]);
            }
        }
        self.texture_dirty = true;
    }

    /// What is on screen: the accumulation, or the preview before the
    /// first pass.
    fn shown(&self) -> &Accumulation {
        match &self.preview {
            Some(p) if self.acc.passes == 0 => p,
            _ => &self.acc,
        }
    }

    fn compute_probe(&self, film: Vec2) -> Option<Probe> {
        let pm = self.latest.as_ref()?;
        let size = self.shown().size;
        probe_pixel(&self.scene.scene, &self.camera(), &pm.maps, &pm.settings, size, film)
    }

    /// The pixels on screen now (also what "Save PNG" writes).
    pub fn display_pixels(&self) -> Option<Vec<[u8; 4]>> {
        let radii = self.latest.as_ref().and_then(|p| p.radius_map.as_deref());
        compose(self.view, self.shown(), radii, &self.display)
    }

    fn update_texture(&mut self, ctx: &egui::Context) {
        if !self.texture_dirty {
            return;
        }
        self.texture_dirty = false;
        if self.shown().passes == 0 {
            // Keep showing the last image until the new render has one.
            return;
        }
        let Some(px) = self.display_pixels() else {
            self.texture = None;
            return;
        };
        let (w, h) = self.shown().size;
        let bytes: Vec<u8> = px.iter().flatten().copied().collect();
        let image = egui::ColorImage::from_rgba_unmultiplied([w as usize, h as usize], &bytes);
        let options = egui::TextureOptions::LINEAR;
        match &mut self.texture {
            Some(t) => t.set(image, options),
            None => self.texture = Some(ctx.load_texture("render", image, options)),
        }
    }

    fn record_frame_time(&mut self) {
        let now = Instant::now();
        if let Some(last) = self.last_frame {
            push_bounded(&mut self.frame_times, (now - last).as_secs_f32());
        }
        self.last_frame = Some(now);
    }

    fn save_image(&mut self, path: &Path) {
        let result = match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => match self.display_pixels() {
                Some(px) => photonmap::image_io::write_display_png(path, self.shown().size.0, self.shown().size.1, &px)
                    .map_err(|e| e.to_string()),
                None => Err("nothing rendered yet for this view".into()),
            },
            Some("exr") => {
                let img = self
                    .acc
                    .image(view_component(self.view))
                    .unwrap_or_else(|| self.acc.beauty.image());
                photonmap::image_io::write_image(path, &img, 0.0).map_err(|e| e.to_string())
            }
            _ => Err(format!("{}: use a .png or .exr file name", path.display())),
        };
        match result {
            Ok(()) => self.notice = Some(format!("Saved {}", path.display())),
            Err(e) => self.error = Some(e),
        }
    }

    fn load_reference(&mut self, path: PathBuf) {
        match photonmap::image_io::read_image(&path) {
            Ok(image) => {
                self.config.fixed_size = Some((image.width, image.height));
                self.notice = Some(format!(
                    "Reference {} loaded: rendering at its {}×{} from the scene camera",
                    path.display(),
                    image.width,
                    image.height
                ));
                self.orbit = OrbitCamera::from_camera(&self.scene.scene.camera, &self.scene.scene.bounds);
                self.reference = Some(Reference { path, image });
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }

    pub fn command_line(&self) -> String {
        let job = self.wanted_job();
        job.config.command_line(
            self.scene.path.as_deref(),
            &job.camera,
            &self.scene.scene.camera,
            job.size,
            self.display.exposure,
        )
    }

    // ---- UI ----

    fn menu_bar(&mut self, ui: &mut egui::Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("Open scene…").clicked() {
                    if let Some(p) = rfd::FileDialog::new()
                        .add_filter("glTF scene", &["gltf", "glb"])
                        .pick_file()
                    {
                        self.open(p);
                    }
                    ui.close();
                }
                ui.menu_button("Open recent", |ui| {
                    if self.recent.is_empty() {
                        ui.label("No recent files");
                    }
                    for p in self.recent.clone() {
                        if ui.button(p.display().to_string()).clicked() {
                            self.open(p);
                            ui.close();
                        }
                    }
                });
                if ui.button("Default scene").clicked() {
                    self.scene = LoadedScene {
                        id: self.next_scene_id,
                        ..LoadedScene::default_scene()
                    };
                    self.next_scene_id += 1;
                    self.orbit = OrbitCamera::from_camera(&self.scene.scene.camera, &self.scene.scene.bounds);
                    self.config = RenderConfig::for_scene(&self.scene.scene);
                    ui.close();
                }
                ui.separator();
                if ui.button("Load reference (EXR)…").clicked() {
                    if let Some(p) = rfd::FileDialog::new()
                        .add_filter("Reference image", &["exr", "png"])
                        .pick_file()
                    {
                        self.load_reference(p);
                    }
                    ui.close();
                }
                if ui.button("Save image…").clicked() {
                    if let Some(p) = rfd::FileDialog::new()
                        .add_filter("PNG (as displayed)", &["png"])
                        .add_filter("OpenEXR (linear)", &["exr"])
                        .set_file_name("photonmap.png")
                        .save_file()
                    {
                        self.save_image(&p);
                    }
                    ui.close();
                }
                if ui.button("Copy command line").clicked() {
                    ui.ctx().copy_text(self.command_line());
                    self.notice = Some("Copied the photonmap render command line".into());
                    ui.close();
                }
                ui.separator();
                if ui.button("Quit").clicked() {
                    ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
                }
            });
            ui.menu_button("View", |ui| {
                for v in View::ALL {
                    ui.radio_value(&mut self.view, v, v.label()).on_hover_text(v.tooltip());
                }
            });
            ui.separator();
            let label = if self.paused { "Resume" } else { "Pause" };
            if ui
                .button(label)
                .on_hover_text("Stop or continue refining the image")
                .clicked()
            {
                self.paused = !self.paused;
                if let Some(w) = &self.worker {
                    w.set_paused(self.paused);
                }
            }
            if ui
                .button("Reset camera")
                .on_hover_text("Back to the scene's own camera")
                .clicked()
            {
                self.orbit = OrbitCamera::from_camera(&self.scene.scene.camera, &self.scene.scene.bounds);
            }
            if self.loading.is_some() {
                ui.spinner();
                ui.label("Loading…");
            }
            ui.separator();
            ui.weak(self.scene.name());
        });
    }

    fn settings_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("View");
            egui::ComboBox::from_label("Show")
                .selected_text(self.view.label())
                .show_ui(ui, |ui| {
                    for v in View::ALL {
                        ui.selectable_value(&mut self.view, v, v.label()).on_hover_text(v.tooltip());
                    }
                });
            ui.horizontal_wrapped(|ui| {
                for v in [View::Beauty, View::Caustic, View::Split, View::GlobalMap, View::PathTracer] {
                    ui.selectable_value(&mut self.view, v, short_label(v)).on_hover_text(v.tooltip());
                }
            });
            ui.separator();
            ui.heading("Render");
            let has_specular = self.scene.scene.caustics_possible();
            let c = &mut self.config;
            ui.horizontal(|ui| {
                ui.radio_value(&mut c.method, Method::PhotonMapper, "Photon mapper")
                    .on_hover_text("Progressive photon mapping with final gathering: fast caustics and indirect light.");
                ui.radio_value(&mut c.method, Method::PathTracer, "Path tracer")
                    .on_hover_text("The unbiased reference path tracer: slow to converge on caustics.");
            });
            labelled_drag(ui, "Global photons / pass", &mut c.global_photons, 1_000..=20_000_000, "Photons traced per pass for the global map, which lights the final-gather rays (indirect light).");
            ui.add_enabled_ui(has_specular, |ui| {
                labelled_drag(ui, "Caustic photons / pass", &mut c.caustic_photons, 0..=20_000_000, "Photons aimed at mirrors and glass per pass, for sharp caustics. Off when the scene has no specular surface.");
            });
            if !has_specular {
                ui.weak("No mirror or glass: no caustic map");
            }
            labelled_drag(ui, "k (global)", &mut c.k_global, 1..=1000, "How many photons the automatic global radius aims to gather at each point: more is smoother but blurrier.");
            labelled_drag(ui, "k (caustic)", &mut c.k_caustic, 1..=1000, "How many photons the automatic caustic radius aims to gather: more is smoother, fewer is sharper.");
            radius_setting(ui, "Global radius", &mut c.global_radius, self.scene.scene.bounds.radius());
            radius_setting(ui, "Caustic radius", &mut c.caustic_radius, self.scene.scene.bounds.radius());
            ui.add(egui::Slider::new(&mut c.alpha, 0.05..=0.95).text("α (radius shrink)"))
                .on_hover_text("How fast the lookup radius shrinks from pass to pass: smaller shrinks faster (less blur, more noise).");
            ui.add(egui::Slider::new(&mut c.gather_rays, 0..=64).text("Gather rays"))
                .on_hover_text("Final-gather rays per pixel sample: more gives smoother indirect light per pass.");
            ui.add(egui::Slider::new(&mut c.glossy_threshold, 0.0..=1.0).text("Glossy threshold"))
                .on_hover_text("Surfaces smoother than this roughness are followed like mirrors; rougher ones get photons.");
            ui.add(egui::Slider::new(&mut c.max_depth, 1..=128).text("Max depth"))
                .on_hover_text("Longest light path (photon bounces and path-tracer bounces).");
            labelled_drag(ui, "Seed", &mut c.seed, 0..=u64::MAX, "Random seed: the same seed and settings give the same image.");
            ui.add(egui::Slider::new(&mut c.resolution_scale, 0.1..=1.0).text("Resolution"))
                .on_hover_text("Render resolution as a fraction of the window's image area: lower is faster.");
            optional_limit(ui, "Pass limit", &mut c.pass_limit, 1..=100_000, "Stop refining after this many passes.");
            let mut t = c.time_limit.map(|t| t as u32);
            optional_limit(ui, "Time limit (s)", &mut t, 1..=86_400, "Stop refining after this many seconds.");
            c.time_limit = t.map(|t| t as f32);
            if c.fixed_size.is_some() {
                ui.horizontal(|ui| {
                    ui.label("Fixed size (reference)");
                    if ui.button("Unlock").on_hover_text("Render at the window's size again").clicked() {
                        c.fixed_size = None;
                    }
                });
            }
            if ui.button("Defaults").on_hover_text("The photon mapper's defaults for this scene").clicked() {
                *c = RenderConfig::for_scene(&self.scene.scene);
            }
            ui.separator();
            ui.heading("Camera");
            let mut fov = self.orbit.yfov.to_degrees();
            if ui
                .add(egui::Slider::new(&mut fov, 5.0..=120.0).text("Field of view (°)"))
                .on_hover_text("Vertical field of view")
                .changed()
            {
                self.orbit.yfov = fov.to_radians();
            }
            ui.horizontal(|ui| {
                if ui.button("Scene camera").on_hover_text("The camera the scene file defines").clicked() {
                    self.orbit = OrbitCamera::from_camera(&self.scene.scene.camera, &self.scene.scene.bounds);
                }
                let cams = &self.scene.scene.cameras;
                if cams.len() > 1 {
                    let mut pick = None;
                    egui::ComboBox::from_label("Cameras")
                        .selected_text(format!("{} in file", cams.len()))
                        .show_ui(ui, |ui| {
                            for (i, (name, _)) in cams.iter().enumerate() {
                                if ui.selectable_label(false, name).clicked() {
                                    pick = Some(i);
                                }
                            }
                        });
                    if let Some(i) = pick {
                        self.orbit = OrbitCamera::from_camera(&cams[i].1, &self.scene.scene.bounds);
                    }
                }
            });
            ui.weak("Drag: orbit · right/middle drag: pan · wheel: zoom · WASD/QE: fly");
            ui.separator();
            ui.heading("Display");
            let d = &mut self.display;
            let mut changed = false;
            changed |= ui
                .add(egui::Slider::new(&mut d.exposure, -10.0..=10.0).text("Exposure (stops)"))
                .on_hover_text("Brightens (positive) or darkens the displayed image; the render is unchanged.")
                .changed();
            egui::ComboBox::from_label("Tone mapping")
                .selected_text(d.tone_map.label())
                .show_ui(ui, |ui| {
                    for tm in ToneMap::ALL {
                        changed |= ui.selectable_value(&mut d.tone_map, tm, tm.label()).changed();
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
            if changed {
                self.texture_dirty = true;
            }
        });
    }

    fn stats_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("Progress");
            let s = &self.stats;
            egui::Grid::new("stats").num_columns(2).striped(true).show(ui, |ui| {
                row(ui, "Passes", s.passes.to_string());
                row(ui, "Samples / pixel", self.acc.beauty.samples_per_pixel().to_string());
                row(ui, "Resolution", format!("{}×{}", self.acc.size.0, self.acc.size.1));
                row(ui, "Time / pass", format!("{:.0} ms", s.last_pass.as_secs_f64() * 1e3));
                row(ui, "Render time", format!("{:.1} s", s.render_time.as_secs_f64()));
                if let Some(t) = s.first_image {
                    row(ui, "First image after", format!("{:.0} ms", t.as_secs_f64() * 1e3));
                }
                if self.latest.is_some() || s.photons_global > 0 {
                    row(ui, "Global photons", format_count(s.photons_global));
                    row(ui, "Caustic photons", format_count(s.photons_caustic));
                    let pt = s.photon_time.as_secs_f64();
                    if pt > 0.0 {
                        row(
                            ui,
                            "Photons / s",
                            format_count(((s.photons_global + s.photons_caustic) as f64 / pt) as u64),
                        );
                    }
                }
                if let Some(pm) = &self.latest {
                    row(ui, "Global radius", format!("{:.4}", pm.stats.global_radius));
                    row(ui, "Caustic radius", format!("{:.4}", pm.stats.caustic_radius));
                    row(ui, "Map memory", format!("{:.1} MB", pm.stats.map_bytes as f64 / 1e6));
                }
                if let Some((mean, max)) = frame_stats(&self.frame_times).filter(|_| !self.deterministic) {
                    row(
                        ui,
                        "Frame interval",
                        format!("{:.1} ms (max {:.0})", mean * 1e3, max * 1e3),
                    );
                }
                if let Some((mean, max)) = frame_stats(&self.ui_times).filter(|_| !self.deterministic) {
                    row(
                        ui,
                        "UI work / frame",
                        format!("{:.2} ms (max {:.1})", mean * 1e3, max * 1e3),
                    );
                }
                row(ui, "Status", status_text(self.paused, self.worker.as_ref()).to_string());
            });
            if let Some(pm) = &self.latest {
                if pm.stats.caustics_skipped {
                    ui.weak("Skipped: caustic map (no specular surface)");
                }
                if pm.stats.gathering_skipped {
                    ui.weak("Skipped: final gathering (no indirect light)");
                }
            }
            if let Some((_, p)) = &self.probe {
                ui.separator();
                ui.heading("Probe");
                probe_grid(ui, p);
            }
            if self.view == View::RadiusHeat
                && let Some((lo, hi)) = self
                    .latest
                    .as_ref()
                    .and_then(|p| p.radius_map.as_deref())
                    .and_then(radius_range)
            {
                ui.separator();
                ui.label(format!("k-NN radius: blue {lo:.4} … red {hi:.4} (log scale)"));
            }
            ui.separator();
            ui.heading("Convergence");
            match &self.reference {
                None => {
                    ui.weak("File > Load reference to plot relMSE against time.");
                }
                Some(r) => {
                    ui.label(format!("Reference: {}", r.path.display()));
                    if self.camera() != self.scene.scene.camera {
                        ui.weak("Camera moved: reset it to compare with the reference.");
                    }
                    if let Some(last) = self.convergence.last() {
                        ui.label(format!("relMSE {:.3e} at {:.1} s", last[1], last[0]));
                    }
                    let pts: Vec<[f64; 2]> = self.convergence.iter().map(|p| [p[0], p[1].log10()]).collect();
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
            }
        });
    }

    fn image_panel(&mut self, ui: &mut egui::Ui) {
        if let Some(e) = self.error.clone() {
            ui.horizontal(|ui| {
                if ui.button("Dismiss").clicked() {
                    self.error = None;
                }
                let text = egui::RichText::new(format!("Error: {e}")).color(Color32::from_rgb(255, 110, 110));
                ui.add(egui::Label::new(text).wrap());
            });
        } else if let Some(n) = &self.notice {
            ui.weak(n.as_str());
        }
        let area = ui.available_size();
        self.image_area = area.max(EVec2::splat(16.0));
        let (rect, response) = ui.allocate_exact_size(area, Sense::click_and_drag());
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::from_gray(24));
        let shown_passes = self.shown().passes;
        let (w, h) = match &self.texture {
            Some(t) => (t.size()[0] as u32, t.size()[1] as u32),
            None => self.shown().size,
        };
        let img_rect = fit_rect(rect, w as f32 / h.max(1) as f32);
        match &self.texture {
            Some(t) => {
                painter.image(
                    t.id(),
                    img_rect,
                    Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                    Color32::WHITE,
                );
            }
            _ => {
                let msg = if shown_passes > 0 {
                    "This view needs the photon mapper"
                } else {
                    "Rendering the first pass…"
                };
                painter.text(
                    rect.center(),
                    egui::Align2::CENTER_CENTER,
                    msg,
                    egui::FontId::proportional(16.0),
                    Color32::GRAY,
                );
            }
        }
        self.camera_input(ui, &response, img_rect);
        if self.view == View::Split {
            self.split_handle(ui, img_rect);
        }
        if self.display.show_photons
            && let Some(pm) = &self.latest
        {
            draw_photons(&painter, img_rect, &self.camera(), &pm.photons, &self.display);
        }
        if self.display.probe {
            if let Some(pos) = response.hover_pos() {
                let film = to_film(pos, img_rect, self.shown().size);
                if self.probe.as_ref().is_none_or(|p| p.0 != film) {
                    self.probe_at(film);
                }
            }
            if let Some((_, p)) = &self.probe {
                draw_probe(&painter, img_rect, &self.camera(), p);
            }
        }
    }

    fn camera_input(&mut self, ui: &egui::Ui, response: &egui::Response, img_rect: Rect) {
        let h = img_rect.height().max(1.0);
        if response.dragged_by(egui::PointerButton::Primary) {
            let d = response.drag_delta();
            self.orbit.orbit(-d.x / h * 3.0, d.y / h * 3.0);
        }
        if response.dragged_by(egui::PointerButton::Secondary) || response.dragged_by(egui::PointerButton::Middle) {
            let d = response.drag_delta();
            self.orbit.pan(d.x / h, d.y / h);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.orbit.zoom((-scroll * 0.002).exp());
            }
            if !ui.ctx().egui_wants_keyboard_input() {
                let (dt, keys) = ui.input(|i| {
                    let k = |key| i.key_down(key) as i32 as f32;
                    (
                        i.stable_dt.min(0.1),
                        [
                            k(egui::Key::W) - k(egui::Key::S),
                            k(egui::Key::D) - k(egui::Key::A),
                            k(egui::Key::E) - k(egui::Key::Q),
                        ],
                    )
                });
                if keys != [0.0; 3] {
                    let speed = 0.5 * dt;
                    self.orbit.fly(keys[0] * speed, keys[1] * speed, keys[2] * speed);
                    ui.ctx().request_repaint();
                }
            }
        }
    }

    fn split_handle(&mut self, ui: &egui::Ui, img_rect: Rect) {
        let x = img_rect.left() + self.display.split * img_rect.width();
        let handle = Rect::from_x_y_ranges(x - 6.0..=x + 6.0, img_rect.y_range());
        let r = ui.interact(handle, ui.scope_id().with("split"), Sense::drag());
        if r.dragged()
            && let Some(p) = r.interact_pointer_pos()
        {
            self.display.split = ((p.x - img_rect.left()) / img_rect.width().max(1.0)).clamp(0.0, 1.0);
            self.texture_dirty = true;
        }
        let painter = ui.painter_at(img_rect);
        painter.line_segment(
            [Pos2::new(x, img_rect.top()), Pos2::new(x, img_rect.bottom())],
            Stroke::new(2.0, Color32::WHITE),
        );
        painter.text(
            Pos2::new(x - 8.0, img_rect.top() + 8.0),
            egui::Align2::RIGHT_TOP,
            "caustic",
            egui::FontId::proportional(13.0),
            Color32::from_rgb(255, 170, 60),
        );
        painter.text(
            Pos2::new(x + 8.0, img_rect.top() + 8.0),
            egui::Align2::LEFT_TOP,
            "global",
            egui::FontId::proportional(13.0),
            Color32::from_rgb(90, 160, 255),
        );
        r.on_hover_cursor(egui::CursorIcon::ResizeHorizontal);
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        for p in dropped {
            let ext = p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
            match ext.as_deref() {
                Some("gltf" | "glb") => self.open(p),
                Some("exr") => self.load_reference(p),
                _ => self.error = Some(format!("{}: not a glTF scene (.gltf or .glb)", p.display())),
            }
        }
    }
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let work = Instant::now();
        self.frame(ui);
        push_bounded(&mut self.ui_times, work.elapsed().as_secs_f32());
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        let s: Vec<String> = self.recent.iter().map(|p| p.display().to_string()).collect();
        storage.set_string(RECENT_KEY, s.join("\n"));
    }
}

impl ViewerApp {
    /// One frame of the UI.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.record_frame_time();
        self.handle_dropped_files(&ctx);
        self.poll_loading();
        if let Some(w) = &self.worker {
            for u in w.poll() {
                self.apply(u);
            }
        }
        egui::Panel::top("menu").show(ui, |ui| self.menu_bar(ui));
        egui::Panel::left("settings")
            .default_size(270.0)
            .show(ui, |ui| self.settings_panel(ui));
        egui::Panel::right("stats")
            .default_size(260.0)
            .show(ui, |ui| self.stats_panel(ui));
        // Views and settings changed this frame show in this frame's image.
        if self
            .job
            .as_ref()
            .is_some_and(|j| j.radius_map != (self.view == View::RadiusHeat))
            || self.view_changed()
        {
            self.texture_dirty = true;
        }
        self.update_texture(&ctx);
        egui::CentralPanel::default_margins().show(ui, |ui| self.image_panel(ui));
        self.sync_job();
        if self.loading.is_some() {
            ctx.request_repaint_after(Duration::from_millis(50));
        }
    }

    /// True once per view change (the texture must be recomposed).
    fn view_changed(&mut self) -> bool {
        let changed = self.last_view != Some(self.view);
        self.last_view = Some(self.view);
        changed
    }
}

fn view_component(v: View) -> Component {
    match v {
        View::Direct => Component::Direct,
        View::Caustic => Component::Caustic,
        View::Indirect => Component::Indirect,
        View::Emitted => Component::Emitted,
        View::SpecularChain => Component::SpecularChain,
        _ => Component::Beauty,
    }
}

fn short_label(v: View) -> &'static str {
    match v {
        View::Beauty => "Beauty",
        View::Caustic => "Caustic",
        View::Split => "Split",
        View::GlobalMap => "Global map",
        View::PathTracer => "Reference PT",
        other => other.label(),
    }
}

fn labelled_drag<T: egui::emath::Numeric>(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut T,
    range: std::ops::RangeInclusive<T>,
    tip: &str,
) {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        ui.add(egui::DragValue::new(value).range(range).speed(1.0))
            .labelled_by(l.id)
            .on_hover_text(tip);
    });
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
            ui.add(
                egui::DragValue::new(r)
                    .range(1e-7..=1e7)
                    .speed(scene_radius.max(1e-6) * 0.001),
            )
            .labelled_by(l.id)
            .on_hover_text("First-pass lookup radius in scene units; it shrinks with every pass.");
        }
    });
}

fn optional_limit(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut Option<u32>,
    range: std::ops::RangeInclusive<u32>,
    tip: &str,
) {
    ui.horizontal(|ui| {
        let mut on = value.is_some();
        if ui.checkbox(&mut on, label).on_hover_text(tip).changed() {
            *value = on.then_some(*range.start().max(&10));
        }
        if let Some(v) = value {
            let l = ui.label("at");
            ui.add(egui::DragValue::new(v).range(range))
                .labelled_by(l.id)
                .on_hover_text(tip);
        }
    });
}

fn row(ui: &mut egui::Ui, k: &str, v: String) {
    ui.label(k);
    ui.label(v);
    ui.end_row();
}

fn format_count(n: u64) -> String {
    match n {
        0..1_000 => n.to_string(),
        1_000..1_000_000 => format!("{:.1} k", n as f64 / 1e3),
        _ => format!("{:.2} M", n as f64 / 1e6),
    }
}

fn push_bounded(q: &mut VecDeque<f32>, v: f32) {
    q.push_back(v);
    if q.len() > 240 {
        q.pop_front();
    }
}

/// Mean and max of recent frame times (s).
pub fn frame_stats(times: &VecDeque<f32>) -> Option<(f32, f32)> {
    if times.is_empty() {
        return None;
    }
    let mean = times.iter().sum::<f32>() / times.len() as f32;
    let max = times.iter().copied().fold(0.0, f32::max);
    Some((mean, max))
}

fn status_text(paused: bool, worker: Option<&Worker>) -> &'static str {
    match (paused, worker) {
        (true, _) => "paused",
        (false, None) => "not rendering",
        (false, Some(w)) if w.is_busy() => "rendering",
        (false, Some(_)) => "idle",
    }
}

fn probe_grid(ui: &mut egui::Ui, p: &Probe) {
    egui::Grid::new("probe").num_columns(3).striped(true).show(ui, |ui| {
        ui.label("");
        ui.label("global");
        ui.label("caustic");
        ui.end_row();
        ui.label("photons found");
        ui.label(p.global.photons.len().to_string());
        ui.label(p.caustic.photons.len().to_string());
        ui.end_row();
        ui.label("radius");
        ui.label(format!("{:.4}", p.global.radius));
        ui.label(format!("{:.4}", p.caustic.radius));
        ui.end_row();
        ui.label("k-NN radius");
        let f = |r: Option<f32>| r.map_or("–".to_string(), |r| format!("{r:.4}"));
        ui.label(f(p.global.knn_radius));
        ui.label(f(p.caustic.knn_radius));
        ui.end_row();
        ui.label("estimate (lum.)");
        ui.label(format!("{:.4}", photonmap::luminance(p.global.estimate)));
        ui.label(format!("{:.4}", photonmap::luminance(p.caustic.estimate)));
        ui.end_row();
    });
}

/// The largest rect of aspect `aspect` centred in `outer`.
fn fit_rect(outer: Rect, aspect: f32) -> Rect {
    let aspect = if aspect.is_finite() && aspect > 0.0 {
        aspect
    } else {
        1.0
    };
    let (w, h) = (outer.width(), outer.height());
    let size = if w / h.max(1.0) > aspect {
        EVec2::new(h * aspect, h)
    } else {
        EVec2::new(w, w / aspect)
    };
    Rect::from_center_size(outer.center(), size)
}

/// Screen position → render film position.
fn to_film(pos: Pos2, img_rect: Rect, size: (u32, u32)) -> Vec2 {
    let u = ((pos.x - img_rect.left()) / img_rect.width().max(1.0)).clamp(0.0, 0.9999);
    let v = ((pos.y - img_rect.top()) / img_rect.height().max(1.0)).clamp(0.0, 0.9999);
    // Pixel centres, so the same hover gives the same probe.
    Vec2::new((u * size.0 as f32).floor() + 0.5, (v * size.1 as f32).floor() + 0.5)
}

fn to_screen(camera: &Camera, img_rect: Rect, p: Vec3) -> Option<Pos2> {
    let size = Vec2::new(img_rect.width(), img_rect.height());
    project(camera, size, p).map(|q| Pos2::new(img_rect.left() + q.x, img_rect.top() + q.y))
}

const GLOBAL_COLOUR: [u8; 3] = [90, 160, 255];
const CAUSTIC_COLOUR: [u8; 3] = [255, 160, 40];

fn draw_photons(painter: &egui::Painter, img_rect: Rect, camera: &Camera, sample: &PhotonSample, d: &DisplayConfig) {
    let mut mesh = egui::Mesh::default();
    for (points, base) in [(&sample.global, GLOBAL_COLOUR), (&sample.caustic, CAUSTIC_COLOUR)] {
        let step = points.len().div_ceil(d.photon_points.max(1)).max(1);
        let max_lum = points.iter().map(|p| photonmap::luminance(p.1)).fold(0.0f32, f32::max);
        for (p, flux) in points.iter().step_by(step) {
            let Some(q) = to_screen(camera, img_rect, *p) else {
                continue;
            };
            if !img_rect.contains(q) {
                continue;
            }
            let c = if d.photons_by_flux {
                flux_colour(*flux, max_lum)
            } else {
                base
            };
            mesh.add_colored_rect(
                Rect::from_center_size(q, EVec2::splat(2.0)),
                Color32::from_rgb(c[0], c[1], c[2]),
            );
        }
    }
    painter.add(egui::Shape::mesh(mesh));
}

fn draw_probe(painter: &egui::Painter, img_rect: Rect, camera: &Camera, p: &Probe) {
    for (m, c) in [(&p.global, GLOBAL_COLOUR), (&p.caustic, CAUSTIC_COLOUR)] {
        let colour = Color32::from_rgb(c[0], c[1], c[2]);
        for ph in &m.photons {
            if let Some(q) = to_screen(camera, img_rect, ph.position) {
                painter.circle_filled(q, 2.0, colour);
            }
        }
        let outline: Vec<Pos2> = disc_outline(p.point, p.normal, m.radius, 48)
            .into_iter()
            .filter_map(|v| to_screen(camera, img_rect, v))
            .collect();
        if outline.len() > 2 {
            painter.add(egui::Shape::line(outline, Stroke::new(1.5, colour)));
        }
    }
    if let Some(q) = to_screen(camera, img_rect, p.point) {
        painter.circle_stroke(q, 3.0, Stroke::new(1.0, Color32::WHITE));
        let text = format!(
            "global: {} photons, r {:.4}\ncaustic: {} photons, r {:.4}",
            p.global.photons.len(),
            p.global.radius,
            p.caustic.photons.len(),
            p.caustic.radius
        );
        // Label on the side of the point with more room.
        let (offset, align) = if q.x < img_rect.center().x {
            (EVec2::new(12.0, 12.0), egui::Align2::LEFT_TOP)
        } else {
            (EVec2::new(-12.0, 12.0), egui::Align2::RIGHT_TOP)
        };
        painter.text(q + offset, align, text, egui::FontId::monospace(12.0), Color32::WHITE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn film_positions_are_pixel_centres_inside_the_image() {
        let r = Rect::from_min_size(Pos2::new(10.0, 20.0), EVec2::new(200.0, 100.0));
        assert_eq!(to_film(Pos2::new(10.0, 20.0), r, (20, 10)), Vec2::new(0.5, 0.5));
        assert_eq!(to_film(Pos2::new(500.0, 500.0), r, (20, 10)), Vec2::new(19.5, 9.5));
        let f = fit_rect(Rect::from_min_size(Pos2::ZERO, EVec2::new(400.0, 100.0)), 2.0);
        assert_eq!(f.size(), EVec2::new(200.0, 100.0));
        assert!(fit_rect(r, f32::NAN).is_positive());
    }

    #[test]
    fn counts_read_like_numbers() {
        assert_eq!(format_count(999), "999");
        assert_eq!(format_count(125_000), "125.0 k");
        assert_eq!(format_count(2_500_000), "2.50 M");
    }
}
