//! The viewer window: the state (`state.rs`), the panels that draw it and
//! return commands (`panels/`), and the one place that applies them. Runs
//! on the UI thread and never waits on the render worker (`worker.rs`).

use crate::command::Command;
use crate::panels;
use crate::state::{LoadedScene, Reference, RunStats, ViewerState};
use crate::view::{DisplayImage, View, compose_shown, draw_rows};
use crate::worker::{Job, PassUpdate, Worker};
use eframe::egui::{self, Vec2 as EVec2};
use photonmap::glam::Vec2;
use photonmap::integrator::{Accumulation, probe_pixel};
use photonmap::progress::LoadProgress;
use photonmap::scene::EnvironmentChoice;
use photonmap::{LoadError, Scene};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

/// How the app starts.
pub struct Startup {
    pub scene: LoadedScene,
    /// Render in the background (off in tests that inject passes).
    pub render: bool,
    /// A file to load after start (shown as an error if it fails).
    pub open: Option<PathBuf>,
}

const RECENT_KEY: &str = "photonmap-viewer.recent";

pub struct ViewerApp {
    pub state: ViewerState,
    worker: Option<Worker>,
    texture: Option<egui::TextureHandle>,
    /// What the texture was composed from; a different key recomposes it.
    composed: Option<TextureKey>,
    /// When it was composed (new rows of a pass redraw it at most every
    /// [`ROW_REDRAW`]).
    composed_at: Instant,
    /// The pixels last uploaded: new rows of a pass are drawn into them
    /// (a 1080p image is not composed again for each batch of rows).
    shown_image: Option<DisplayImage>,
    loading: Option<Loading>,
    frame_times: VecDeque<f32>,
    /// Time spent inside `ui` per frame (the UI thread's own work).
    ui_times: VecDeque<f32>,
    last_frame: Option<Instant>,
    image_area: EVec2,
    /// Generation counter for renders without a worker (injected passes).
    injected_generation: u64,
}

impl ViewerApp {
    pub fn new(cc: &eframe::CreationContext<'_>, startup: Startup) -> ViewerApp {
        let worker = startup.render.then(|| {
            let ctx = cc.egui_ctx.clone();
            Worker::spawn(move || ctx.request_repaint())
        });
        let mut app = ViewerApp {
            state: ViewerState::new(startup.scene),
            worker,
            texture: None,
            composed: None,
            composed_at: Instant::now(),
            shown_image: None,
            loading: None,
            frame_times: VecDeque::new(),
            ui_times: VecDeque::new(),
            last_frame: None,
            image_area: EVec2::new(640.0, 480.0),
            injected_generation: 0,
        };
        app.state.recent = cc
            .storage
            .and_then(|s| s.get_string(RECENT_KEY))
            .map(|s| s.lines().filter(|l| !l.is_empty()).map(PathBuf::from).collect())
            .unwrap_or_default();
        if let Some(p) = startup.open {
            app.apply(None, Command::OpenScene(p));
        }
        app
    }

    pub fn accumulation(&self) -> &Accumulation {
        &self.state.render.acc
    }

    pub fn stats(&self) -> &RunStats {
        &self.state.render.stats
    }

    /// Recent UI work per frame and frame intervals (s), for the benchmark.
    pub fn frame_timings(&self) -> [Option<(f32, f32)>; 2] {
        [frame_stats(&self.ui_times), frame_stats(&self.frame_times)]
    }

    /// The render worker (`None` when started without rendering).
    pub fn worker(&self) -> Option<&Worker> {
        self.worker.as_ref()
    }

    /// Applies a pass as if the worker had sent it (tests inject fixed
    /// state this way; the generation must be the current one).
    pub fn inject(&mut self, update: PassUpdate) {
        self.receive(update);
    }

    /// Starts a render of `size` without a worker (for tests): resets the
    /// accumulation so injected passes of that size are taken.
    pub fn begin_injected(&mut self, size: (u32, u32)) -> u64 {
        self.injected_generation += 1;
        self.state.render.restart(self.injected_generation, size, None);
        self.injected_generation
    }

    /// Probes a render pixel (what hovering does).
    pub fn probe_at(&mut self, film: Vec2) {
        self.apply(None, Command::Probe(film));
    }

    /// Loads synchronously (tests).
    pub fn open_blocking(&mut self, path: PathBuf) {
        let result = photonmap::load_scene(&path);
        self.finish_load(path, result);
    }

    /// The pixels on screen now and their image size (also what "Save
    /// PNG" writes).
    pub fn display_pixels(&self) -> Option<DisplayImage> {
        let r = &self.state.render;
        let radii = r.latest.as_ref().and_then(|p| p.radius_map.as_deref());
        compose_shown(self.state.view, r.shown(), &r.acc, &r.rows, radii, &self.state.display)
    }

    /// The command line that renders the current view (File → Copy command line).
    pub fn command_line(&self) -> String {
        let s = &self.state;
        s.config.command_line(&crate::settings::CommandLineView {
            scene_path: s.scene.path.as_deref(),
            view: s.view,
            camera: s.camera(),
            scene_camera: s.scene.scene.camera,
            size: s.config.render_size((self.image_area.x, self.image_area.y)),
            exposure: s.display.exposure,
            photons: s.render.latest.as_ref().and_then(|p| p.cache.as_ref()),
            environment: &s.environment,
        })
    }

    /// The one place the state changes on the user's behalf.
    pub fn apply(&mut self, ctx: Option<&egui::Context>, command: Command) {
        let s = &mut self.state;
        match command {
            Command::OpenScene(path) => self.start_loading(path),
            Command::OpenDefaultScene => self.open_default_scene(),
            Command::SetEnvironment(choice) => {
                s.environment = choice;
                match s.scene.path.clone() {
                    Some(path) => self.start_loading(path),
                    None => self.open_default_scene(),
                }
            }
            Command::LoadReference(path) => self.load_reference(path),
            Command::SaveImage(path) => self.save_image(&path),
            Command::CopyCommandLine => {
                if let Some(ctx) = ctx {
                    ctx.copy_text(self.command_line());
                }
                self.state.notice = Some("Copied the photonmap render command line".into());
            }
            Command::Quit => {
                if let Some(ctx) = ctx {
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
            }
            Command::SetPaused(p) => {
                s.paused = p;
                if let Some(w) = &self.worker {
                    w.set_paused(p);
                }
            }
            Command::SetView(v) => s.view = v,
            Command::SetConfig(c) => s.config = *c,
            Command::ResetConfig => s.config = s.config.defaults(),
            Command::SetDisplay(d) => s.display = d,
            Command::SetCamera(o) => s.orbit = o,
            Command::Probe(film) => {
                let r = &s.render;
                let probe = r.latest.as_ref().and_then(|pm| {
                    let (maps, settings) = (&pm.pass.maps, &pm.pass.settings);
                    probe_pixel(&s.scene.scene, &s.camera(), maps, settings, r.shown().size, film)
                });
                s.probe = probe.map(|p| (film, p));
            }
            Command::DismissError => s.error = None,
        }
    }

    /// Starts loading `path` on a helper thread; the current scene stays
    /// until the new one has loaded, and stays if it fails.
    fn start_loading(&mut self, path: PathBuf) {
        let (tx, rx) = std::sync::mpsc::channel();
        let p = path.clone();
        let environment = self.state.environment.clone();
        let progress = Arc::new(LoadProgress::new());
        let reported = Arc::clone(&progress);
        let spawned = std::thread::Builder::new()
            .name("photonmap-load".into())
            .spawn(move || {
                let _ = tx.send(photonmap::load_scene_reporting(&p, &environment, &reported));
            });
        match spawned {
            Ok(_) => {
                // The cores go to the load; the image on screen stays.
                if let Some(w) = &self.worker {
                    w.set_paused(true);
                }
                self.state.loading = Some(path);
                self.loading = Some(Loading { result: rx, progress });
            }
            Err(e) => self.state.error = Some(format!("{}: could not start loading: {e}", path.display())),
        }
    }

    /// The embedded default scene, lit by the chosen environment.
    fn open_default_scene(&mut self) {
        match LoadedScene::default_scene_lit(&self.state.environment) {
            Ok(scene) => {
                self.state.switch_scene(scene);
                self.state.notice = Some(environment_notice(&self.state.environment));
            }
            Err(e) => self.state.error = Some(e.to_string()),
        }
    }

    fn finish_load(&mut self, path: PathBuf, result: Result<Scene, LoadError>) {
        match result {
            Ok(scene) => {
                for w in &scene.warnings {
                    log::warn!("{}: {w}", path.display());
                }
                self.state.switch_scene(LoadedScene {
                    scene: Arc::new(scene),
                    path: Some(path.clone()),
                });
                self.state.error = None;
                let lit = match (&self.state.environment, self.state.scene.scene.default_environment) {
                    (_, true) => ": it has no light, so a uniform white environment lights it".to_string(),
                    (EnvironmentChoice::Map { path: env, .. }, _) => format!(", lit by {}", env.display()),
                    (EnvironmentChoice::Sky(_), _) => ", lit by the built-in sun and sky".to_string(),
                    _ if self
                        .state
                        .scene
                        .scene
                        .warnings
                        .iter()
                        .any(|w| w == photonmap::scene::ENCLOSED_CAMERA) =>
                    {
                        ": its camera is enclosed (a sky box?), so a light at the camera lights it".to_string()
                    }
                    _ => String::new(),
                };
                self.state.notice = Some(format!("Loaded {}{lit}", path.display()));
            }
            // The error names the file and the reason; the scene stays.
            Err(e) => self.state.error = Some(e.to_string()),
        }
    }

    fn poll_loading(&mut self) {
        let Some(Loading { result, .. }) = &self.loading else {
            return;
        };
        let result = match result.try_recv() {
            Err(std::sync::mpsc::TryRecvError::Empty) => return,
            Ok(result) => Some(result),
            Err(std::sync::mpsc::TryRecvError::Disconnected) => None,
        };
        self.loading = None;
        let path = self.state.loading.take().unwrap_or_default();
        if let Some(w) = &self.worker {
            w.set_paused(self.state.paused);
        }
        match result {
            Some(result) => self.finish_load(path, result),
            None => self.state.error = Some(format!("{}: the loader stopped unexpectedly", path.display())),
        }
    }

    fn load_reference(&mut self, path: PathBuf) {
        match photonmap::image_io::read_image(&path) {
            Ok(image) => {
                let s = &mut self.state;
                s.config.fixed_size = Some((image.width, image.height));
                s.notice = Some(format!(
                    "Reference {} loaded: rendering at its {}×{} from the scene camera",
                    path.display(),
                    image.width,
                    image.height
                ));
                s.orbit = s.scene.home();
                s.reference = Some(Reference { path, image });
            }
            Err(e) => self.state.error = Some(e.to_string()),
        }
    }

    fn save_image(&mut self, path: &Path) {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let result = match ext.as_deref() {
            Some("png") => match self.display_pixels() {
                Some(img) => {
                    let (w, h) = img.size;
                    photonmap::image_io::write_display_png(path, w, h, &img.pixels).map_err(|e| e.to_string())
                }
                None => Err("nothing rendered yet for this view".into()),
            },
            Some("exr") => {
                let acc = &self.state.render.acc;
                let img = self.state.view.image().and_then(|c| acc.image(c));
                let img = img.unwrap_or_else(|| acc.beauty.image());
                photonmap::image_io::write_image(path, &img, 0.0).map_err(|e| e.to_string())
            }
            _ => Err(format!("{}: use a .png or .exr file name", path.display())),
        };
        match result {
            Ok(()) => self.state.notice = Some(format!("Saved {}", path.display())),
            Err(e) => self.state.error = Some(e),
        }
    }

    /// A pass from the worker (or a test).
    fn receive(&mut self, u: PassUpdate) {
        let full = !u.preview;
        let s = &mut self.state;
        if !s.render.apply(u, !s.deterministic) {
            return;
        }
        if let Some(r) = &s.reference
            && full
            && s.camera() == s.scene.scene.camera
        {
            s.render.measure(&r.image);
        }
    }

    /// Restarts the render if anything it depends on changed; invalid
    /// settings start nothing (the panels say why).
    fn sync_job(&mut self) {
        let Some(worker) = &self.worker else {
            return;
        };
        let s = &mut self.state;
        let Ok(want) = s.wanted_job((self.image_area.x, self.image_area.y)) else {
            return;
        };
        if s.render.job.as_ref() == Some(&want) {
            return;
        }
        let generation = worker.start(Job {
            scene: s.scene.scene.clone(),
            camera: want.camera,
            settings: want.settings.clone(),
            radius_map: want.radius_map,
        });
        let size = (want.settings.width, want.settings.height);
        s.render.restart(generation, size, Some(want));
        s.probe = None;
    }

    fn update_texture(&mut self, ctx: &egui::Context) {
        let key = TextureKey::of(&self.state);
        if self.composed.as_ref() == Some(&key) {
            return;
        }
        let since = self.composed_at.elapsed();
        if self.composed.as_ref().is_some_and(|k| k.same_but_rows(&key)) && since < ROW_REDRAW {
            // More rows of the pass in flight: drawn soon, not every frame.
            ctx.request_repaint_after(ROW_REDRAW - since);
            return;
        }
        let previous = self.composed.replace(key.clone());
        self.composed_at = Instant::now();
        let r = &self.state.render;
        if r.shown().passes == 0 && r.rows.is_empty() {
            // Keep showing the last image until the new render has one.
            return;
        }
        // Only rows came since the last redraw: draw those alone.
        let more_rows = previous.filter(|p| p.same_but_rows(&key) && p.rows < key.rows);
        let last = self.shown_image.take();
        let image = match (more_rows, last) {
            (Some(p), Some(mut img)) if key.view != View::RadiusHeat => {
                let (view, d) = (self.state.view, &self.state.display);
                draw_rows(view, &r.acc, &r.rows[p.rows..], d, &mut img).map(|()| img)
            }
            _ => None,
        };
        let Some(image) = image.or_else(|| self.display_pixels()) else {
            self.texture = None;
            return;
        };
        let (w, h) = image.size;
        let bytes: Vec<u8> = image.pixels.iter().flatten().copied().collect();
        let color = egui::ColorImage::from_rgba_unmultiplied([w as usize, h as usize], &bytes);
        let options = egui::TextureOptions::LINEAR;
        match &mut self.texture {
            Some(t) => t.set(color, options),
            None => self.texture = Some(ctx.load_texture("render", color, options)),
        }
        self.shown_image = Some(image);
    }

    fn record_frame_time(&mut self) {
        let now = Instant::now();
        if let Some(last) = self.last_frame {
            push_bounded(&mut self.frame_times, (now - last).as_secs_f32());
        }
        self.last_frame = Some(now);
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
                Some("gltf" | "glb") => self.apply(Some(ctx), Command::OpenScene(p)),
                Some("exr") => self.apply(Some(ctx), Command::LoadReference(p)),
                Some("hdr") => self.apply(Some(ctx), Command::environment_map(p)),
                _ => {
                    self.state.error = Some(format!(
                        "{}: not a glTF scene (.gltf, .glb), a reference (.exr) or an environment (.hdr)",
                        p.display()
                    ))
                }
            }
        }
    }

    fn readings(&self) -> panels::stats::Readings {
        let status = match (self.state.paused, &self.worker) {
            (true, _) => "paused".to_string(),
            (false, None) => "not rendering".to_string(),
            (false, Some(w)) if w.is_busy() => {
                let (done, preview) = w.progress();
                panels::stats::rendering_status(done, preview, self.state.render.acc.passes)
            }
            (false, Some(_)) => "idle".to_string(),
        };
        panels::stats::Readings {
            status,
            frame_interval: frame_stats(&self.frame_times),
            ui_work: frame_stats(&self.ui_times),
        }
    }

    /// One frame of the UI.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.record_frame_time();
        self.handle_dropped_files(&ctx);
        self.poll_loading();
        let updates = self.worker.as_ref().map(Worker::poll).unwrap_or_default();
        for u in updates {
            self.receive(u);
        }
        if let Some(w) = &self.worker {
            self.state.render.add_rows(w.poll_rows());
        }
        self.state.refresh_memory();
        let mut commands = Vec::new();
        let loading = self.loading.as_ref().map(|l| &*l.progress);
        egui::Panel::top("menu").show(ui, |ui| commands.extend(panels::menu::show(ui, &self.state, loading)));
        egui::Panel::left("settings")
            .default_size(270.0)
            .show(ui, |ui| commands.extend(panels::settings::show(ui, &self.state)));
        let readings = self.readings();
        egui::Panel::right("stats")
            .default_size(260.0)
            .show(ui, |ui| panels::stats::show(ui, &self.state, &readings));
        // Views and settings changed this frame show in this frame's image.
        for c in commands.drain(..) {
            self.apply(Some(&ctx), c);
        }
        self.update_texture(&ctx);
        egui::CentralPanel::default_margins().show(ui, |ui| {
            let (area, cmds) = panels::image::show(ui, &self.state, self.texture.as_ref());
            self.image_area = area.max(EVec2::splat(16.0));
            commands = cmds;
        });
        for c in commands {
            self.apply(Some(&ctx), c);
        }
        self.sync_job();
        if self.loading.is_some() {
            ctx.request_repaint_after(Duration::from_millis(50));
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
        let s: Vec<String> = self.state.recent.iter().map(|p| p.display().to_string()).collect();
        storage.set_string(RECENT_KEY, s.join("\n"));
    }
}

/// A scene loading on a helper thread (its file: `ViewerState::loading`).
struct Loading {
    result: Receiver<Result<Scene, LoadError>>,
    /// How far it has got (the menu bar's progress bar).
    progress: Arc<LoadProgress>,
}

/// Everything the displayed pixels depend on.
#[derive(Clone, Debug, PartialEq)]
struct TextureKey {
    view: crate::view::View,
    display: crate::display::DisplayConfig,
    generation: u64,
    passes: u32,
    /// The preview's size: a sharper preview replaces a smaller one.
    preview: Option<(u32, u32)>,
    /// Rows of the pass in flight drawn.
    rows: usize,
}

/// How often new rows of a pass in flight redraw the image at most (a
/// 1080p image takes tens of milliseconds to compose).
const ROW_REDRAW: Duration = Duration::from_millis(200);

impl TextureKey {
    fn of(s: &ViewerState) -> TextureKey {
        TextureKey {
            view: s.view,
            display: s.display,
            generation: s.render.generation,
            passes: s.render.acc.passes,
            preview: s.render.preview.as_ref().map(|p| p.size),
            rows: s.render.rows.len(),
        }
    }

    /// Equal but for the rows drawn.
    fn same_but_rows(&self, other: &TextureKey) -> bool {
        TextureKey {
            rows: 0,
            ..self.clone()
        } == TextureKey {
            rows: 0,
            ..other.clone()
        }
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

/// The status line after the environment of the default scene changed.
fn environment_notice(choice: &EnvironmentChoice) -> String {
    match choice {
        EnvironmentChoice::Map { path, .. } => format!("Environment: {}", path.display()),
        EnvironmentChoice::Off => "Environment: none".into(),
        EnvironmentChoice::Sky(sky) => format!(
            "Environment: sun and sky (sun {}° up, azimuth {}°)",
            sky.sun_elevation_deg, sky.sun_azimuth_deg
        ),
        EnvironmentChoice::Automatic => "Environment: automatic (white for a file without lights)".into(),
    }
}
