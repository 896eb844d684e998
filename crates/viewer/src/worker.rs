//! The render worker: a named thread that owns the render and streams its
//! passes to the UI.
//!
//! On big images the finished rows of a full pass also go to the UI as
//! they are done ([`RowUpdate`], through a shared buffer the UI drains),
//! so a pass of seconds is drawn row by row instead of all at once.
//!
//! The UI posts a [`Job`] for every change (camera, settings, scene, view
//! mode) tagged with a new generation number, into a one-job mailbox where
//! a newer job replaces one not yet read; the worker checks the shared
//! generation once per image row, so a pass in flight stops within a row's
//! time and the new job starts. Results go back through a bounded channel;
//! the UI drops any whose generation is not current. The UI thread never
//! waits on the worker: it only `try_recv`s.
//!
//! The passes come from the core's [`ProgressiveRender`]. Photon maps do not
//! depend on the camera, so the first pass's maps and the automatic radii
//! ([`PhotonCache`]) are kept from job to job while only the camera or the
//! view changes: moving the camera costs one camera pass before an image is
//! back, not a photon pass.

use photonmap::integrator::{Pass, PassMaps, PassRow, PhotonCache, ProgressiveRender, RowSink, knn_radius_image};
use photonmap::scene::Camera;
use photonmap::{RenderSettings, Scene};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A render to do.
#[derive(Clone)]
pub struct Job {
    pub scene: Arc<Scene>,
    pub camera: Camera,
    /// Validated by the UI (the worker refuses invalid ones and goes idle).
    pub settings: RenderSettings,
    /// Compute the k-NN radius heat map after each pass.
    pub radius_map: bool,
}

/// A sample of a pass's photons for drawing: positions and flux.
#[derive(Clone, Debug, Default)]
pub struct PhotonSample {
    pub global: Vec<(photonmap::glam::Vec3, photonmap::Rgb)>,
    pub caustic: Vec<(photonmap::glam::Vec3, photonmap::Rgb)>,
}

/// One finished pass.
pub struct PassUpdate {
    pub generation: u64,
    /// A quick low-resolution look ([`preview_sizes`]) sent before a
    /// render's first pass, so moving the camera shows something at once;
    /// it is not added to the accumulation.
    pub preview: bool,
    pub pass: Pass,
    /// Photons to draw (photon mapper).
    pub photons: Option<Arc<PhotonSample>>,
    /// Per-pixel k-NN radius of the global map, when asked for.
    pub radius_map: Option<Vec<f32>>,
    /// The render's pass-0 photons (for the command line's radii).
    pub photon_cache: Option<PhotonCache>,
}

/// A finished row of the full pass in flight.
pub struct RowUpdate {
    pub generation: u64,
    pub row: PassRow,
}

/// Images from this many pixels up send their passes' rows as they finish:
/// a photon-mapped pass of 640×480 takes about a second on two cores.
pub const ROW_STREAM_PIXELS: u64 = 300_000;

/// The UI is woken for new rows at most this often (it redraws the image
/// each time).
const ROW_WAKE: Duration = Duration::from_millis(150);

/// Rows waiting for the UI: all of one (generation, pass) — rows of a
/// finished pass are dropped when the next pass's first row comes (the
/// pass itself arrives whole through the channel), so a UI that stops
/// polling holds at most one pass of rows.
type RowBuffer = Arc<Mutex<Vec<RowUpdate>>>;

/// What the UI has asked of the worker and the worker has not read yet.
/// A newer request replaces an older one (only the newest job matters),
/// so the mailbox holds one job at most: the UI never waits to post, and
/// nothing piles up while a long pass runs.
#[derive(Default)]
struct Requests {
    job: Option<(Box<Job>, u64)>,
    paused: Option<bool>,
    shutdown: bool,
}

impl Requests {
    fn is_empty(&self) -> bool {
        self.job.is_none() && self.paused.is_none() && !self.shutdown
    }
}

/// How long [`Mailbox::take`] waits for a request when none is posted.
#[derive(Clone, Copy, PartialEq)]
enum Wait {
    No,
    For(Duration),
    Forever,
}

/// The UI's requests to the worker, behind a lock and a condition variable.
#[derive(Default)]
struct Mailbox {
    requests: Mutex<Requests>,
    posted: Condvar,
}

impl Mailbox {
    fn post(&self, f: impl FnOnce(&mut Requests)) {
        f(&mut self.requests.lock().unwrap_or_else(|e| e.into_inner()));
        self.posted.notify_one();
    }

    /// Everything posted so far (emptying the mailbox), waiting as `wait`
    /// says while nothing is.
    fn take(&self, wait: Wait) -> Requests {
        let mut r = self.requests.lock().unwrap_or_else(|e| e.into_inner());
        match wait {
            Wait::No => {}
            Wait::For(d) => {
                r = self
                    .posted
                    .wait_timeout_while(r, d, |r| r.is_empty())
                    .unwrap_or_else(|e| e.into_inner())
                    .0;
            }
            Wait::Forever => {
                r = self
                    .posted
                    .wait_while(r, |r| r.is_empty())
                    .unwrap_or_else(|e| e.into_inner());
            }
        }
        std::mem::take(&mut *r)
    }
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
    requests: Arc<Mailbox>,
    updates: Receiver<PassUpdate>,
    generation: Arc<AtomicU64>,
    /// Set while the worker is inside a pass (for tests and the status line).
    busy: Arc<AtomicBool>,
    progress: Arc<PassProgress>,
    rows: RowBuffer,
    hold: Arc<Hold>,
    handle: Option<JoinHandle<()>>,
}

/// How far the pass in flight is: a big image's pass takes seconds (a
/// 1080p photon-mapped pass, tens of them on two cores), and the status
/// line says how much of it is done.
#[derive(Default)]
pub struct PassProgress {
    /// Rows begun (the core calls the pass's stop check once per row).
    rows_begun: AtomicU32,
    rows: AtomicU32,
    /// The pass in flight is a preview, not counted in the render.
    preview: AtomicBool,
}

impl PassProgress {
    fn begin(&self, rows: u32, preview: bool) {
        self.rows_begun.store(0, Ordering::Relaxed);
        self.rows.store(rows, Ordering::Relaxed);
        self.preview.store(preview, Ordering::Relaxed);
    }

    /// The fraction of the pass's rows begun, and whether it is a preview.
    pub fn get(&self) -> (f32, bool) {
        let rows = self.rows.load(Ordering::Relaxed).max(1);
        let begun = self.rows_begun.load(Ordering::Relaxed).min(rows);
        (begun as f32 / rows as f32, self.preview.load(Ordering::Relaxed))
    }
}

/// Passes in flight to the UI at most; a slow UI holds the worker back
/// rather than letting memory grow.
const CHANNEL_DEPTH: usize = 2;

impl Worker {
    /// Starts the worker thread. `wake` is called after each pass is sent
    /// (the UI passes `ctx.request_repaint`).
    pub fn spawn(wake: impl Fn() + Send + Sync + 'static) -> Worker {
        let requests = Arc::new(Mailbox::default());
        let (up_tx, up_rx) = std::sync::mpsc::sync_channel(CHANNEL_DEPTH);
        let generation = Arc::new(AtomicU64::new(0));
        let busy = Arc::new(AtomicBool::new(false));
        let progress = Arc::new(PassProgress::default());
        let rows = RowBuffer::default();
        let hold = Arc::new(Hold::default());
        let state = WorkerState {
            requests: requests.clone(),
            updates: up_tx,
            generation: generation.clone(),
            busy: busy.clone(),
            progress: progress.clone(),
            rows: rows.clone(),
            hold: hold.clone(),
            wake: Arc::new(wake),
            photons: None,
            paused: false,
        };
        let handle = std::thread::Builder::new()
            .name("photonmap-render".into())
            .spawn(move || state.run())
            .expect("spawning the render thread");
        Worker {
            requests,
            updates: up_rx,
            generation,
            busy,
            progress,
            rows,
            hold,
            handle: Some(handle),
        }
    }

    /// Starts `job`, abandoning whatever is in flight. Returns its generation.
    pub fn start(&self, job: Job) -> u64 {
        let g = self.generation.fetch_add(1, Ordering::SeqCst) + 1;
        self.requests.post(|r| r.job = Some((Box::new(job), g)));
        g
    }

    pub fn set_paused(&self, paused: bool) {
        self.requests.post(|r| r.paused = Some(paused));
    }

    /// Finished passes, without waiting.
    pub fn poll(&self) -> Vec<PassUpdate> {
        let mut out = Vec::new();
        while let Ok(u) = self.updates.try_recv() {
            out.push(u);
        }
        out
    }

    /// Finished rows of the passes in flight, without waiting.
    pub fn poll_rows(&self) -> Vec<RowUpdate> {
        std::mem::take(&mut *self.rows.lock().unwrap_or_else(|e| e.into_inner()))
    }

    pub fn is_busy(&self) -> bool {
        self.busy.load(Ordering::Relaxed)
    }

    /// The pass in flight's progress (meaningful while [`Self::is_busy`]).
    pub fn progress(&self) -> (f32, bool) {
        self.progress.get()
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
        self.requests.post(|r| r.shutdown = true);
        // Drain so a blocked send returns; then wait for the thread.
        while self.updates.try_recv().is_ok() {}
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

struct WorkerState {
    requests: Arc<Mailbox>,
    updates: SyncSender<PassUpdate>,
    generation: Arc<AtomicU64>,
    busy: Arc<AtomicBool>,
    progress: Arc<PassProgress>,
    rows: RowBuffer,
    hold: Arc<Hold>,
    wake: Arc<dyn Fn() + Send + Sync>,
    /// Pass 0's photons of the last photon-mapped job.
    photons: Option<PhotonCache>,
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
                match self.apply(self.requests.take(Wait::Forever)) {
                    Some(Next::Switch(j, g)) => job = Some((j, g)),
                    Some(Next::Shutdown) => return,
                    _ => {}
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

    /// Acts on the UI's requests: a pause is taken in, a shutdown or a new
    /// job is what to do next.
    fn apply(&mut self, r: Requests) -> Option<Next> {
        if r.shutdown {
            return Some(Next::Shutdown);
        }
        if let Some(p) = r.paused {
            self.paused = p;
        }
        r.job.map(|(j, g)| Next::Switch(j, g))
    }

    /// Handles requests between passes. Blocks while paused or `idle`
    /// (budget spent).
    fn between_passes(&mut self, idle: bool) -> Next {
        loop {
            let wait = if self.paused || idle { Wait::Forever } else { Wait::No };
            if let Some(next) = self.apply(self.requests.take(wait)) {
                return next;
            }
            if !(self.paused || idle) {
                return Next::Continue;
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
        let render = match ProgressiveRender::new(&job.scene, job.settings.clone()) {
            Ok(r) => r,
            Err(e) => {
                log::error!("not rendering: {e}");
                return self.between_passes(true);
            }
        };
        let mut render = render
            .with_camera(job.camera)
            .retain_first_pass(true)
            .reuse_photons(self.photons.clone());
        let (w, h) = job.size();
        if w as u64 * h as u64 >= ROW_STREAM_PIXELS {
            render = render.on_rows(self.row_sink(g));
        }
        loop {
            match self.between_passes(!render.budget_left()) {
                Next::Continue => {}
                other => return other,
            }
            if !self.current(g) {
                // A newer job is on its way to the mailbox.
                if let Some(next) = self.apply(self.requests.take(Wait::For(Duration::from_secs(1)))) {
                    return next;
                }
                continue;
            }
            self.busy.store(true, Ordering::Relaxed);
            let stop = self.stop_fn(g);
            if render.passes() == 0 {
                for size in preview_sizes(job.size(), job.settings.method.uses_photons()) {
                    self.progress.begin(size.1, true);
                    match render.preview_pass(size, &stop) {
                        Some(p) => self.send(update(g, true, p, None, &render)),
                        None => break,
                    }
                }
            }
            self.progress.begin(job.size().1, false);
            let pass = render.next_pass(&stop);
            self.busy.store(false, Ordering::Relaxed);
            if render.photon_cache().is_some() {
                self.photons = render.photon_cache().cloned();
            }
            if let Some(p) = pass {
                let radius_map = job.radius_map.then(|| radius_map(job, &p)).flatten();
                self.send(update(g, false, p, radius_map, &render));
            }
        }
    }

    /// Where a pass of generation `g` puts its finished rows (see
    /// [`RowBuffer`]), waking the UI at most every [`ROW_WAKE`].
    fn row_sink(&self, g: u64) -> RowSink {
        let (rows, wake) = (self.rows.clone(), self.wake.clone());
        let last_wake = Mutex::new(Instant::now());
        Arc::new(move |row: PassRow| {
            let mut buffer = rows.lock().unwrap_or_else(|e| e.into_inner());
            if buffer
                .first()
                .is_some_and(|r| (r.generation, r.row.pass) != (g, row.pass))
            {
                buffer.clear();
            }
            buffer.push(RowUpdate { generation: g, row });
            drop(buffer);
            let mut last = last_wake.lock().unwrap_or_else(|e| e.into_inner());
            if last.elapsed() >= ROW_WAKE {
                *last = Instant::now();
                drop(last);
                wake();
            }
        })
    }

    /// The pass's stop check, called once per row: it also counts the rows.
    fn stop_fn(&self, g: u64) -> impl Fn() -> bool + Sync + 'static {
        let (hold, generation, progress) = (self.hold.clone(), self.generation.clone(), self.progress.clone());
        move || {
            hold.wait();
            progress.rows_begun.fetch_add(1, Ordering::Relaxed);
            generation.load(Ordering::SeqCst) != g
        }
    }
}

impl Job {
    pub fn size(&self) -> (u32, u32) {
        (self.settings.width, self.settings.height)
    }
}

/// The message for a finished pass.
fn update(
    generation: u64,
    preview: bool,
    pass: Pass,
    radius_map: Option<Vec<f32>>,
    r: &ProgressiveRender,
) -> PassUpdate {
    let photons = pass.photons.as_ref().map(|p| Arc::new(sample_photons(&p.maps, 20_000)));
    PassUpdate {
        generation,
        preview,
        pass,
        photons,
        radius_map,
        photon_cache: r.photon_cache().cloned(),
    }
}

/// The k-NN radius heat map of a photon-mapped pass.
fn radius_map(job: &Job, pass: &Pass) -> Option<Vec<f32>> {
    let p = pass.photons.as_ref()?;
    let s = &p.settings;
    Some(knn_radius_image(
        &job.scene,
        &job.camera,
        &p.maps.global,
        s,
        s.k_global,
        pass.size,
    ))
}

/// Pixels of the smallest preview at most: on two cores its photon-mapped
/// pass takes a few hundred milliseconds.
const SMALLEST_PREVIEW_PIXELS: u64 = 40_000;

/// Images from this many pixels up also get a half-size preview: their
/// full pass is long (1080p: ≈ 27 passes' work of a 320×240 image).
const BIG_IMAGE_PIXELS: u64 = 1_000_000;

/// The quick looks rendered before a render's first pass, smallest first,
/// each twice the last's width and height: from the first size (a power-of-two
/// fraction, at least a quarter, of the width and height) with at most
/// [`SMALLEST_PREVIEW_PIXELS`] up to a quarter of the image's size, or a
/// half for big images — the pass size adapts to the image, so a 1080p
/// image shows something within a fraction of a second and sharper looks
/// while its first pass runs. A small image gets one quarter-size look for
/// the photon methods (whose first pass also traces photons) and none for
/// the path tracer, whose first pass is one quick sample.
pub fn preview_sizes(size: (u32, u32), uses_photons: bool) -> Vec<(u32, u32)> {
    let pixels = size.0 as u64 * size.1 as u64;
    if !uses_photons && pixels < BIG_IMAGE_PIXELS {
        return Vec::new();
    }
    let last = if pixels >= BIG_IMAGE_PIXELS { 1 } else { 2 };
    let mut first = 2;
    while first < 12 && pixels >> (2 * first) > SMALLEST_PREVIEW_PIXELS {
        first += 1;
    }
    (last..=first)
        .rev()
        .map(|k| ((size.0 >> k).max(1), (size.1 >> k).max(1)))
        .collect()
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
    use crate::settings::RenderConfig;
    use crate::view::View;
    use photonmap::scene::default_scene;
    use std::time::Instant;

    fn job(scene: &Arc<Scene>, size: (u32, u32)) -> Job {
        // The photon mapper: these tests read its global map too.
        let config = RenderConfig {
            method: photonmap::Method::PhotonMapper,
            overrides: photonmap::integrator::Overrides {
                global_photons: Some(20_000),
                caustic_photons: Some(20_000),
                gather_rays: Some(2),
                ..Default::default()
            },
            ..RenderConfig::default()
        };
        Job {
            scene: scene.clone(),
            camera: scene.camera,
            settings: config
                .render_settings(scene, View::Beauty, false, size, None)
                .expect("valid"),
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
        let pm = first[0].pass.photons.as_ref().expect("photon mapper stats");
        assert!(pm.stats.photons_global > 0 && pm.stats.global_radius > 0.0);
        assert_eq!(first[0].radius_map.as_ref().map(Vec::len), Some(32 * 24));
        let photons = first[0].photons.as_ref().expect("photons to draw");
        assert!(photons.global.len() <= 20_000 && !photons.global.is_empty());
        // A new camera: passes of the new generation only; pass 0's maps are
        // the cached ones (same radii), the preview comes first.
        let mut j = job(&scene, (32, 24));
        j.camera.position += photonmap::glam::Vec3::new(0.01, 0.0, 0.0);
        let g2 = worker.start(j);
        let second = wait_for(&worker, g2, 2);
        assert!(second[0].preview && second[0].pass.size == (8, 6));
        assert_eq!(second[1].pass.size, (32, 24));
        let maps = |u: &PassUpdate| u.pass.photons.as_ref().map(|p| p.maps.clone()).expect("maps");
        assert!(
            Arc::ptr_eq(&maps(&first[0]), &maps(&second[1])),
            "pass 0 was traced again"
        );
        // The path tracer.
        let mut j = job(&scene, (16, 12));
        j.settings.method = photonmap::Method::PathTracer;
        let g3 = worker.start(j);
        let third = wait_for(&worker, g3, 1);
        assert!(third[0].pass.photons.is_none());
    }

    /// The mailbox keeps the newest job and the last pause asked for, and
    /// hands them out once.
    #[test]
    fn a_newer_request_replaces_one_not_yet_read() {
        let scene = Arc::new(Scene::build(default_scene::description()));
        let m = Mailbox::default();
        assert!(m.take(Wait::No).is_empty());
        m.post(|r| r.job = Some((Box::new(job(&scene, (8, 6))), 1)));
        m.post(|r| r.paused = Some(true));
        m.post(|r| r.job = Some((Box::new(job(&scene, (8, 6))), 2)));
        let r = m.take(Wait::For(Duration::from_millis(1)));
        assert_eq!((r.job.map(|j| j.1), r.paused, r.shutdown), (Some(2), Some(true), false));
        assert!(
            m.take(Wait::For(Duration::from_millis(5))).is_empty(),
            "handed out once"
        );
    }

    /// A big image's full passes send their rows as they finish, all of
    /// one render and pass at a time; a small image's do not.
    #[test]
    fn big_images_stream_their_rows() {
        let scene = Arc::new(Scene::build(default_scene::description()));
        let worker = Worker::spawn(|| {});
        let mut j = job(&scene, (640, 480));
        j.settings.method = photonmap::Method::PathTracer;
        j.radius_map = false;
        let g = worker.start(j);
        let deadline = Instant::now() + Duration::from_secs(120);
        let mut rows = Vec::new();
        while rows.is_empty() {
            assert!(Instant::now() < deadline, "no rows from the worker");
            rows = worker.poll_rows();
            std::thread::sleep(Duration::from_millis(5));
        }
        let (generation, pass) = (rows[0].generation, rows[0].row.pass);
        assert_eq!(generation, g);
        assert!(rows.iter().all(|r| (r.generation, r.row.pass) == (g, pass)));
        assert!(rows.iter().all(|r| r.row.y < 480 && r.row.sums.len() == 640));
        let small = worker.start(job(&scene, (32, 24)));
        wait_for(&worker, small, 2);
        assert!(worker.poll_rows().iter().all(|r| r.generation != small));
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
        assert_eq!(got[1].pass.size, (16, 12));
    }

    #[test]
    fn previews_grow_to_a_quarter_or_for_big_images_a_half() {
        // The kit's 320×240: one quarter-size look, none for the path tracer.
        assert_eq!(preview_sizes((320, 240), true), vec![(80, 60)]);
        assert!(preview_sizes((320, 240), false).is_empty());
        // 1080p: from ≤ 40k pixels (1/8 a side) to half size, for every method.
        let hd = vec![(240, 135), (480, 270), (960, 540)];
        assert_eq!(preview_sizes((1920, 1080), true), hd);
        assert_eq!(preview_sizes((1920, 1080), false), hd);
        assert_eq!(preview_sizes((1280, 720), true), vec![(160, 90), (320, 180)]);
        // Degenerate sizes never give an empty side.
        assert_eq!(preview_sizes((1, 1), true), vec![(1, 1)]);
        assert_eq!(preview_sizes((8192, 1), true), vec![(2048, 1)]);
        for size in [(7, 3), (640, 480), (4000, 3000), (16384, 16384)] {
            let p = preview_sizes(size, true);
            assert!(
                p[0].0 as u64 * p[0].1 as u64 <= SMALLEST_PREVIEW_PIXELS.max(4),
                "{size:?}: {p:?}"
            );
            assert!(p.windows(2).all(|w| w[1].0 >= w[0].0 && w[1].1 > w[0].1), "{p:?}");
            assert!(
                p.iter().all(|s| 2 * s.0 <= size.0.max(2) && 2 * s.1 <= size.1.max(2)),
                "{p:?}"
            );
        }
    }

    /// A big image: previews from 1/8 to 1/2 of its size arrive in order,
    /// before its first pass, and the worker reports that pass's progress.
    #[test]
    fn a_big_image_streams_growing_previews_before_its_first_pass() {
        let scene = Arc::new(Scene::build(default_scene::description()));
        let worker = Worker::spawn(|| {});
        let size = (1024, 1024);
        let g = worker.start(job(&scene, size));
        let got = wait_for(&worker, g, 3);
        let sizes: Vec<(u32, u32)> = got.iter().map(|u| u.pass.size).collect();
        assert_eq!(sizes, vec![(128, 128), (256, 256), (512, 512)]);
        assert!(got.iter().all(|u| u.preview));
        // The full pass runs next: its progress is not a preview's.
        let deadline = Instant::now() + Duration::from_secs(60);
        while worker.progress().1 {
            assert!(Instant::now() < deadline, "still in a preview");
            std::thread::sleep(Duration::from_millis(2));
        }
        let done = worker.progress().0;
        assert!((0.0..=1.0).contains(&done), "{done}");
        // Abandon it for a small job.
        let g2 = worker.start(job(&scene, (16, 12)));
        let small = wait_for(&worker, g2, 2);
        assert_eq!(small[1].pass.size, (16, 12));
    }

    #[test]
    fn pass_limit_stops_the_worker() {
        let scene = Arc::new(Scene::build(default_scene::description()));
        let worker = Worker::spawn(|| {});
        let mut j = job(&scene, (16, 12));
        j.settings.budget = photonmap::Budget::Samples(2);
        let g = worker.start(j);
        let got = wait_for(&worker, g, 3);
        assert_eq!(got.iter().filter(|u| !u.preview).count(), 2);
        std::thread::sleep(Duration::from_millis(300));
        assert!(worker.poll().is_empty(), "a third pass despite the limit");
    }
}
