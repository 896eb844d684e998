//! The render worker: a named thread that owns the render and streams its
//! passes to the UI.
//!
//! The UI sends a [`Job`] for every change (camera, settings, scene, view
//! mode) tagged with a new generation number; the worker checks the shared
//! generation once per image row, so a pass in flight stops within a row's
//! time and the new job starts. Results go back through a bounded channel;
//! the UI drops any whose generation is not current. The UI thread never
//! waits on the worker: it only `try_recv`s.
//!
//! Photon maps do not depend on the camera, so the first pass's maps and the
//! automatic radii are kept while only the camera changes: moving the camera
//! costs one camera pass before an image is back, not a photon pass.

use crate::accumulation::PassData;
use crate::settings::RenderConfig;
use photonmap::integrator::{
    PassMaps, PhotonMapperSettings, build_pass, initial_radii, knn_radius_image, render_pass, render_pm_pass,
    trace_pass_maps,
};
use photonmap::scene::Camera;
use photonmap::{Method, Scene};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A render to do.
#[derive(Clone)]
pub struct Job {
    pub scene: Arc<Scene>,
    /// Identifies the scene (a new load gets a new id) for the map cache.
    pub scene_id: u64,
    pub camera: Camera,
    pub config: RenderConfig,
    pub size: (u32, u32),
    /// Compute the k-NN radius heat map after each pass.
    pub radius_map: bool,
}

/// A sample of a pass's photons for drawing: positions and flux.
#[derive(Clone, Debug, Default)]
pub struct PhotonSample {
    pub global: Vec<(photonmap::glam::Vec3, photonmap::Rgb)>,
    pub caustic: Vec<(photonmap::glam::Vec3, photonmap::Rgb)>,
}

/// What the photon mapper did in a pass (for the stats panel).
#[derive(Clone, Debug, Default)]
pub struct PassStats {
    pub photons_global: u64,
    pub photons_caustic: u64,
    pub global_radius: f32,
    pub caustic_radius: f32,
    pub map_bytes: usize,
    pub caustics_skipped: bool,
    pub gathering_skipped: bool,
    /// Photon tracing and map building time of this pass.
    pub photon_time: Duration,
}

impl PassStats {
    /// The stats of a pass with `maps` on `scene`.
    pub fn of(scene: &Scene, maps: &PassMaps, gathering_skipped: bool, photon_time: Duration) -> PassStats {
        PassStats {
            photons_global: maps.traced_global,
            photons_caustic: maps.traced_caustic,
            global_radius: maps.global_radius,
            caustic_radius: maps.caustic_radius,
            map_bytes: maps.global.memory_bytes() + maps.caustic.memory_bytes(),
            caustics_skipped: !scene.caustics_possible(),
            gathering_skipped,
            photon_time,
        }
    }
}

/// One finished pass.
pub struct PassUpdate {
    pub generation: u64,
    /// A quick low-resolution look (a quarter of the width and height) sent
    /// before a render's first pass, so moving the camera shows something
    /// at once; it is not added to the accumulation.
    pub preview: bool,
    pub size: (u32, u32),
    pub data: PassData,
    /// Wall time of the pass (photons and camera rays).
    pub pass_time: Duration,
    /// Photon-mapper details (`None` for the path tracer).
    pub pm: Option<PmUpdate>,
}

/// The photon mapper's part of a pass: stats, and the maps for the probe.
pub struct PmUpdate {
    pub stats: PassStats,
    pub maps: Arc<PassMaps>,
    pub settings: PhotonMapperSettings,
    pub photons: Arc<PhotonSample>,
    /// Per-pixel k-NN radius of the global map, when asked for.
    pub radius_map: Option<Vec<f32>>,
}

enum Command {
    Start(Box<Job>, u64),
    Pause(bool),
    Shutdown,
}

/// A test hook: while held, the worker blocks inside its pass.
#[derive(Default)]
pub struct Hold {
    held: Mutex<bool>,
    cond: Condvar,
}

impl Hold {
    pub fn set(&self, held: bool) {
        *self.held.lock().unwrap_or_else(|e| e.into_inner()) = held;
        self.cond.notify_all();
    }

    fn wait(&self) {
        let mut held = self.held.lock().unwrap_or_else(|e| e.into_inner());
        while *held {
            held = self.cond.wait(held).unwrap_or_else(|e| e.into_inner());
        }
    }
}

/// The UI's handle on the worker thread.
pub struct Worker {
    commands: std::sync::mpsc::Sender<Command>,
    updates: Receiver<PassUpdate>,
    generation: Arc<AtomicU64>,
    /// Set while the worker is inside a pass (for tests and the status line).
    busy: Arc<AtomicBool>,
    hold: Arc<Hold>,
    handle: Option<JoinHandle<()>>,
}

/// Passes in flight to the UI at most; a slow UI holds the worker back
/// rather than letting memory grow.
const CHANNEL_DEPTH: usize = 2;

impl Worker {
    /// Starts the worker thread. `wake` is called after each pass is sent
    /// (the UI passes `ctx.request_repaint`).
    pub fn spawn(wake: impl Fn() + Send + 'static) -> Worker {
        let (cmd_tx, cmd_rx) = std::sync::mpsc::channel();
        let (up_tx, up_rx) = std::sync::mpsc::sync_channel(CHANNEL_DEPTH);
        let generation = Arc::new(AtomicU64::new(0));
        let busy = Arc::new(AtomicBool::new(false));
        let hold = Arc::new(Hold::default());
        let state = WorkerState {
            commands: cmd_rx,
            updates: up_tx,
            generation: generation.clone(),
            busy: busy.clone(),
            hold: hold.clone(),
            wake: Box::new(wake),
            cache: None,
            paused: false,
        };
        let handle = std::thread::Builder::new()
            .name("photonmap-render".into())
            .spawn(move || state.run())
            .expect("spawning the render thread");
        Worker {
            commands: cmd_tx,
            updates: up_rx,
            generation,
            busy,
            hold,
            handle: Some(handle),
        }
    }

    /// Starts `job`, abandoning whatever is in flight. Returns its generation.
    pub fn start(&self, job: Job) -> u64 {
        let g = self.generation.fetch_add(1, Ordering::SeqCst) + 1;
        let _ = self.commands.send(Command::Start(Box::new(job), g));
        g
    }

    pub fn set_paused(&self, paused: bool) {
        let _ = self.commands.send(Command::Pause(paused));
    }

    /// Finished passes, without waiting.
    pub fn poll(&self) -> Vec<PassUpdate> {
        let mut out = Vec::new();
        while let Ok(u) = self.updates.try_recv() {
            out.push(u);
        }
        out
    }

    pub fn is_busy(&self) -> bool {
        self.busy.load(Ordering::Relaxed)
    }

    /// The test hook: hold the worker inside its next pass row.
    pub fn hold(&self) -> &Hold {
        &self.hold
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.generation.fetch_add(1, Ordering::SeqCst);
        self.hold.set(false);
        let _ = self.commands.send(Command::Shutdown);
        // Drain so a blocked send returns; then wait for the thread.
        while self.updates.try_recv().is_ok() {}
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Pass 0 of a scene and settings, kept across camera moves.
struct MapCache {
    key: (u64, PhotonMapperSettings),
    radii: (f32, f32),
    pass0: Arc<PassMaps>,
    gathering_skipped: bool,
}

struct WorkerState {
    commands: Receiver<Command>,
    updates: SyncSender<PassUpdate>,
    generation: Arc<AtomicU64>,
    busy: Arc<AtomicBool>,
    hold: Arc<Hold>,
    wake: Box<dyn Fn() + Send>,
    cache: Option<MapCache>,
    paused: bool,
}

/// What to do after a pass.
enum Next {
    Continue,
    Switch(Box<Job>, u64),
    Shutdown,
}

impl WorkerState {
    fn run(mut self) {
        let mut job: Option<(Box<Job>, u64)> = None;
        loop {
            let Some((j, g)) = job.take() else {
                match self.commands.recv() {
                    Ok(Command::Start(j, g)) => job = Some((j, g)),
                    Ok(Command::Pause(p)) => self.paused = p,
                    Ok(Command::Shutdown) | Err(_) => return,
                }
                continue;
            };
            match self.render(&j, g) {
                Next::Switch(j, g) => job = Some((j, g)),
                Next::Shutdown => return,
                Next::Continue => {}
            }
        }
    }

    fn current(&self, g: u64) -> bool {
        self.generation.load(Ordering::SeqCst) == g
    }

    /// Handles commands between passes. Blocks while paused or `idle`
    /// (budget spent).
    fn between_passes(&mut self, idle: bool) -> Next {
        loop {
            let cmd = if self.paused || idle {
                match self.commands.recv() {
                    Ok(c) => c,
                    Err(_) => return Next::Shutdown,
                }
            } else {
                match self.commands.try_recv() {
                    Ok(c) => c,
                    Err(TryRecvError::Empty) => return Next::Continue,
                    Err(TryRecvError::Disconnected) => return Next::Shutdown,
                }
            };
            match cmd {
                Command::Start(j, g) => return Next::Switch(j, g),
                Command::Pause(p) => self.paused = p,
                Command::Shutdown => return Next::Shutdown,
            }
        }
    }

    /// Sends a pass, waiting for room while it is still current.
    fn send(&self, mut update: PassUpdate) {
        loop {
            match self.updates.try_send(update) {
                Ok(()) => {
                    (self.wake)();
                    return;
                }
                Err(TrySendError::Full(u)) => {
                    if !self.current(u.generation) {
                        return;
                    }
                    update = u;
                    std::thread::sleep(Duration::from_millis(2));
                }
                Err(TrySendError::Disconnected(_)) => return,
            }
        }
    }

    fn render(&mut self, job: &Job, g: u64) -> Next {
        let start = Instant::now();
        let mut pass: u32 = 0;
        loop {
            let budget_spent = job.config.pass_limit.is_some_and(|n| pass >= n)
                || job
                    .config
                    .time_limit
                    .is_some_and(|t| start.elapsed().as_secs_f32() >= t);
            match self.between_passes(budget_spent) {
                Next::Continue => {}
                other => return other,
            }
            if !self.current(g) {
                // A newer job is on its way in the command queue.
                match self.commands.recv_timeout(Duration::from_secs(1)) {
                    Ok(Command::Start(j, g)) => return Next::Switch(j, g),
                    Ok(Command::Pause(p)) => self.paused = p,
                    Ok(Command::Shutdown) => return Next::Shutdown,
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return Next::Shutdown,
                }
                continue;
            }
            self.busy.store(true, Ordering::Relaxed);
            if pass == 0 && job.config.method == Method::PhotonMapper {
                let small = Job {
                    size: preview_size(job.size),
                    radius_map: false,
                    ..job.clone()
                };
                if let Some(mut u) = self.pm_pass(&small, g, 0) {
                    u.preview = true;
                    self.send(u);
                }
            }
            let update = match job.config.method {
                Method::PathTracer => self.pt_pass(job, g, pass),
                Method::PhotonMapper => self.pm_pass(job, g, pass),
            };
            self.busy.store(false, Ordering::Relaxed);
            match update {
                Some(u) => self.send(u),
                None => continue,
            }
            pass += 1;
        }
    }

    fn stop_fn(&self, g: u64) -> impl Fn() -> bool + Sync + 'static {
        let (hold, generation) = (self.hold.clone(), self.generation.clone());
        move || {
            hold.wait();
            generation.load(Ordering::SeqCst) != g
        }
    }

    fn pt_pass(&self, job: &Job, g: u64, pass: u32) -> Option<PassUpdate> {
        let t = Instant::now();
        let settings = job.config.render_settings(&job.scene, job.size);
        let stop = self.stop_fn(g);
        let sums = render_pass(&job.scene, &job.camera, &settings, pass as u64, 1, &stop)?;
        Some(PassUpdate {
            generation: g,
            preview: false,
            size: job.size,
            data: PassData::PathTracer { sums, spp: 1 },
            pass_time: t.elapsed(),
            pm: None,
        })
    }

    fn pm_pass(&mut self, job: &Job, g: u64, pass: u32) -> Option<PassUpdate> {
        let t = Instant::now();
        let scene = &job.scene;
        let mut s = job.config.photon_mapper(scene);
        let seed = job.config.seed;
        // Only what the photons and the first-pass radii depend on: the
        // global-map view and the gather rays reuse the same maps.
        let key = (
            job.scene_id,
            PhotonMapperSettings {
                visualize_global_map: false,
                gather_rays: 0,
                ..s
            },
        );
        let cached = self.cache.as_ref().filter(|c| c.key == key);
        let (maps, gathering_skipped) = match cached {
            Some(c) if pass == 0 => (c.pass0.clone(), c.gathering_skipped),
            Some(c) => {
                let (radii, skip) = (c.radii, c.gathering_skipped);
                let traced = trace_pass_maps(scene, &s, seed, pass);
                (Arc::new(build_pass(&s, traced, pass, radii)), skip)
            }
            None => {
                let traced = trace_pass_maps(scene, &s, seed, 0);
                // The radii come from the scene's own camera, so they are the
                // same wherever the user looks.
                let radii = initial_radii(scene, &s, seed, job.size, &traced);
                let skip = traced.no_indirect_light();
                let pass0 = Arc::new(build_pass(&s, traced, 0, radii));
                self.cache = Some(MapCache {
                    key,
                    radii,
                    pass0: pass0.clone(),
                    gathering_skipped: skip,
                });
                if pass == 0 {
                    (pass0, skip)
                } else {
                    let traced = trace_pass_maps(scene, &s, seed, pass);
                    (Arc::new(build_pass(&s, traced, pass, radii)), skip)
                }
            }
        };
        if gathering_skipped {
            s.gather_rays = 0;
        }
        let photon_time = t.elapsed();
        if !self.current(g) {
            return None;
        }
        let stop = self.stop_fn(g);
        let sums = render_pm_pass(scene, &job.camera, &maps, &s, job.size, seed, pass, &stop)?;
        let radius_map = job
            .radius_map
            .then(|| knn_radius_image(scene, &job.camera, &maps.global, &s, s.k_global, job.size));
        let stats = PassStats::of(scene, &maps, gathering_skipped, photon_time);
        let photons = Arc::new(sample_photons(&maps, 20_000));
        Some(PassUpdate {
            generation: g,
            preview: false,
            size: job.size,
            data: PassData::PhotonMapper {
                sums,
                spp: s.spp_per_pass as u64,
            },
            pass_time: t.elapsed(),
            pm: Some(PmUpdate {
                stats,
                maps,
                settings: s,
                photons,
                radius_map,
            }),
        })
    }
}

/// Size of the preview pass: a quarter of the width and height.
pub fn preview_size(size: (u32, u32)) -> (u32, u32) {
    ((size.0 / 4).max(1), (size.1 / 4).max(1))
}

/// At most `max` photons of each map, chosen uniformly at random (a hash of
/// the index), so the drawn points keep the maps' density.
pub fn sample_photons(maps: &PassMaps, max: usize) -> PhotonSample {
    let pick = |map: &photonmap::photon::PhotonMap| {
        let n = map.len();
        if n == 0 {
            return Vec::new();
        }
        let keep = (max as f64 / n as f64).min(1.0);
        let threshold = (keep * u64::MAX as f64) as u64;
        (0..n as u32)
            .filter(|&i| keep >= 1.0 || photonmap::rng::mix64(i as u64 ^ 0x000f_f5e7) <= threshold)
            .map(|i| (map.position(i), map.payload(i).flux()))
            .collect()
    };
    PhotonSample {
        global: pick(&maps.global),
        caustic: pick(&maps.caustic),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use photonmap::scene::default_scene;

    fn job(scene: &Arc<Scene>, size: (u32, u32)) -> Job {
        let mut config = RenderConfig::for_scene(scene);
        config.global_photons = 20_000;
        config.caustic_photons = 20_000;
        config.gather_rays = 2;
        Job {
            scene: scene.clone(),
            scene_id: 1,
            camera: scene.camera,
            config,
            size,
            radius_map: true,
        }
    }

    fn wait_for(worker: &Worker, generation: u64, n: usize) -> Vec<PassUpdate> {
        let deadline = Instant::now() + Duration::from_secs(120);
        let mut got = Vec::new();
        while got.len() < n {
            assert!(Instant::now() < deadline, "no pass from the worker");
            got.extend(worker.poll().into_iter().filter(|u| u.generation == generation));
            std::thread::sleep(Duration::from_millis(5));
        }
        got
    }

    #[test]
    fn streams_passes_and_restarts_on_a_new_job() {
        let scene = Arc::new(Scene::build(default_scene::description()));
        let worker = Worker::spawn(|| {});
        let g1 = worker.start(job(&scene, (32, 24)));
        let first: Vec<PassUpdate> = wait_for(&worker, g1, 3).into_iter().filter(|u| !u.preview).collect();
        let pm = first[0].pm.as_ref().expect("photon mapper stats");
        assert!(pm.stats.photons_global > 0 && pm.stats.global_radius > 0.0);
        assert_eq!(pm.radius_map.as_ref().map(Vec::len), Some(32 * 24));
        assert!(pm.photons.global.len() <= 20_000 && !pm.photons.global.is_empty());
        // A new camera: passes of the new generation only, new size honoured.
        let mut j = job(&scene, (16, 12));
        j.camera.position += photonmap::glam::Vec3::new(0.01, 0.0, 0.0);
        let g2 = worker.start(j);
        let second = wait_for(&worker, g2, 2);
        assert!(second[0].preview && second[0].size == (4, 3));
        assert_eq!(second[1].size, (16, 12));
        // The path tracer.
        let mut j = job(&scene, (16, 12));
        j.config.method = Method::PathTracer;
        let g3 = worker.start(j);
        let third = wait_for(&worker, g3, 1);
        assert!(third[0].pm.is_none());
    }

    #[test]
    fn a_held_pass_is_abandoned_by_a_restart() {
        let scene = Arc::new(Scene::build(default_scene::description()));
        let worker = Worker::spawn(|| {});
        worker.hold().set(true);
        let g1 = worker.start(job(&scene, (32, 24)));
        let deadline = Instant::now() + Duration::from_secs(60);
        while !worker.is_busy() {
            assert!(Instant::now() < deadline);
            std::thread::sleep(Duration::from_millis(5));
        }
        // Nothing can arrive while held; starting again must not block us.
        assert!(worker.poll().is_empty());
        let g2 = worker.start(job(&scene, (16, 12)));
        assert!(g2 > g1);
        worker.hold().set(false);
        let got = wait_for(&worker, g2, 2);
        assert_eq!(got[1].size, (16, 12));
    }

    #[test]
    fn pass_limit_stops_the_worker() {
        let scene = Arc::new(Scene::build(default_scene::description()));
        let worker = Worker::spawn(|| {});
        let mut j = job(&scene, (16, 12));
        j.config.pass_limit = Some(2);
        let g = worker.start(j);
        let got = wait_for(&worker, g, 3);
        assert_eq!(got.iter().filter(|u| !u.preview).count(), 2);
        std::thread::sleep(Duration::from_millis(300));
        assert!(worker.poll().is_empty(), "a third pass despite the limit");
    }
}
