//! The viewer's plain state, apart from any panel: the loaded scene, the
//! user's settings, and the render on screen with what its passes brought.
//! Panels read it and return [`crate::command::Command`]s; only the app
//! changes it, in one place (`app.rs`).

use crate::camera_control::OrbitCamera;
use crate::display::DisplayConfig;
use crate::settings::RenderConfig;
use crate::view::View;
use crate::worker::{PassUpdate, PhotonSample, RowUpdate};
use photonmap::glam::Vec2;
use photonmap::integrator::{Accumulation, PassRow, PhotonCache, PhotonPass, Probe};
use photonmap::metrics::compare;
use photonmap::scene::{Camera, EnvironmentChoice, default_scene};
use photonmap::{Image, RenderSettings, Scene, SettingsError};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A scene the viewer has loaded.
#[derive(Clone)]
pub struct LoadedScene {
    pub scene: Arc<Scene>,
    /// `None` for the embedded default scene.
    pub path: Option<PathBuf>,
}

impl LoadedScene {
    pub fn default_scene() -> LoadedScene {
        LoadedScene {
            scene: Arc::new(Scene::build(default_scene::description())),
            path: None,
        }
    }

    /// The embedded default scene lit as `environment` says.
    pub fn default_scene_lit(environment: &EnvironmentChoice) -> Result<LoadedScene, photonmap::LoadError> {
        let mut desc = default_scene::description();
        photonmap::scene::light_scene(&mut desc, environment)?;
        Ok(LoadedScene {
            scene: Arc::new(Scene::build(desc)),
            path: None,
        })
    }

    /// Unique per loaded scene.
    pub fn id(&self) -> u64 {
        self.scene.id()
    }

    pub fn name(&self) -> String {
        match &self.path {
            Some(p) => p.display().to_string(),
            None => "embedded default scene".into(),
        }
    }

    /// The orbit camera that starts where `camera` is, about this scene.
    pub fn orbit_from(&self, camera: &Camera) -> OrbitCamera {
        OrbitCamera::from_camera(camera, &self.scene.bounds)
    }

    /// The scene's own camera as an orbit camera.
    pub fn home(&self) -> OrbitCamera {
        self.orbit_from(&self.scene.camera)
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

/// A reference image for the convergence plot.
pub struct Reference {
    pub path: PathBuf,
    pub image: Image,
}

/// What the current render is of; a change restarts it.
#[derive(Clone, Debug, PartialEq)]
pub struct JobKey {
    pub scene_id: u64,
    pub camera: Camera,
    pub settings: RenderSettings,
    pub radius_map: bool,
}

/// The photon mapper's latest pass: its maps and what was drawn from them.
#[derive(Clone)]
pub struct PhotonView {
    pub pass: PhotonPass,
    pub sample: Arc<PhotonSample>,
    /// Per-pixel k-NN radius of the global map, when asked for.
    pub radius_map: Option<Vec<f32>>,
    pub cache: Option<PhotonCache>,
}

/// The render on screen: one generation of the worker.
pub struct RenderState {
    pub generation: u64,
    pub job: Option<JobKey>,
    pub started: Instant,
    pub acc: Accumulation,
    /// The low-resolution preview shown until the first pass is in.
    pub preview: Option<Accumulation>,
    /// Finished rows of the full pass in flight (pass `acc.passes`), drawn
    /// over the image until the pass arrives whole.
    pub rows: Vec<PassRow>,
    pub latest: Option<PhotonView>,
    pub stats: RunStats,
    /// (seconds, relMSE) against the reference.
    pub convergence: Vec<[f64; 2]>,
}

impl RenderState {
    pub fn new() -> RenderState {
        RenderState {
            generation: 0,
            job: None,
            started: Instant::now(),
            acc: Accumulation::new((1, 1)),
            preview: None,
            rows: Vec::new(),
            latest: None,
            stats: RunStats::default(),
            convergence: Vec::new(),
        }
    }

    /// Starts over for generation `generation` at `size`.
    pub fn restart(&mut self, generation: u64, size: (u32, u32), job: Option<JobKey>) {
        *self = RenderState {
            generation,
            job,
            acc: Accumulation::new(size),
            ..RenderState::new()
        };
    }

    /// What is on screen: the accumulation, or the preview before the
    /// first pass.
    pub fn shown(&self) -> &Accumulation {
        match &self.preview {
            Some(p) if self.acc.passes == 0 => p,
            _ => &self.acc,
        }
    }

    /// Adds a pass of the current generation; true when the image changed.
    /// `clock` is false for deterministic snapshots (no wall-clock stats).
    pub fn apply(&mut self, u: PassUpdate, clock: bool) -> bool {
        if u.generation != self.generation {
            return false;
        }
        let photons = u.pass.photons.clone().map(|pass| PhotonView {
            pass,
            sample: u.photons.clone().unwrap_or_default(),
            radius_map: u.radius_map,
            cache: u.photon_cache,
        });
        if u.preview {
            let mut p = Accumulation::new(u.pass.size);
            if !(p.add(&u.pass.sums, u.pass.spp) && self.acc.passes == 0) {
                return false;
            }
            self.preview = Some(p);
            self.latest = photons.or(self.latest.take());
        } else {
            if !self.acc.add(&u.pass.sums, u.pass.spp) {
                return false;
            }
            // The pass's rows are in the accumulation now.
            let next = self.acc.passes;
            self.rows.retain(|r| r.pass == next);
            let s = &mut self.stats;
            s.passes = self.acc.passes;
            s.last_pass = u.pass.time;
            s.render_time += u.pass.time;
            if let Some(p) = &photons {
                s.photons_global += p.pass.stats.photons_global;
                s.photons_caustic += p.pass.stats.photons_caustic;
                s.photon_time += p.pass.stats.photon_time;
                self.latest = photons;
            }
        }
        if self.stats.first_image.is_none() && clock {
            self.stats.first_image = Some(self.started.elapsed());
        }
        true
    }

    /// Keeps the rows that belong to the pass in flight of this
    /// generation; true when some were new.
    pub fn add_rows(&mut self, rows: Vec<RowUpdate>) -> bool {
        let before = self.rows.len();
        let (generation, pass) = (self.generation, self.acc.passes);
        let size = self.acc.size;
        self.rows.extend(
            rows.into_iter()
                .filter(|r| r.generation == generation && r.row.pass == pass)
                .filter(|r| r.row.y < size.1 && r.row.sums.len() == size.0 as usize)
                .map(|r| r.row),
        );
        self.rows.len() != before
    }

    /// Records the error against `reference` after a pass.
    pub fn measure(&mut self, reference: &Image) {
        if (reference.width, reference.height) != self.acc.size || self.acc.passes == 0 {
            return;
        }
        let m = compare(&self.acc.beauty.image(), reference);
        if m.relmse.is_finite() && m.relmse > 0.0 {
            self.convergence.push([self.started.elapsed().as_secs_f64(), m.relmse]);
        }
    }
}

impl Default for RenderState {
    fn default() -> Self {
        RenderState::new()
    }
}

/// Everything the viewer shows and the user has chosen.
pub struct ViewerState {
    pub scene: LoadedScene,
    pub config: RenderConfig,
    pub display: DisplayConfig,
    pub view: View,
    pub orbit: OrbitCamera,
    pub paused: bool,
    pub render: RenderState,
    pub reference: Option<Reference>,
    pub recent: Vec<PathBuf>,
    /// How scenes are lit from afar (File → Open environment…); kept
    /// across scene changes.
    pub environment: EnvironmentChoice,
    pub probe: Option<(Vec2, Probe)>,
    /// The last error (bad file, failed save, invalid settings), shown
    /// until dismissed.
    pub error: Option<String>,
    pub notice: Option<String>,
    /// A scene file loading (the render of this one waits for it).
    pub loading: Option<PathBuf>,
    /// Hide wall-clock readings (frame times, time to first image) so a
    /// snapshot of injected state is the same on every run.
    pub deterministic: bool,
    /// Bytes of memory available (`None`: unknown), read once a frame
    /// ([`Self::refresh_memory`]): the settings' check needs it up to three
    /// times a frame, and each read of `/proc/meminfo` is a system call.
    pub memory_available: Option<u64>,
}

/// Recent files kept at most.
pub const MAX_RECENT: usize = 8;

impl ViewerState {
    pub fn new(scene: LoadedScene) -> ViewerState {
        ViewerState {
            config: RenderConfig::default(),
            orbit: scene.home(),
            scene,
            display: DisplayConfig::default(),
            view: View::Beauty,
            paused: false,
            render: RenderState::new(),
            reference: None,
            recent: Vec::new(),
            environment: EnvironmentChoice::Automatic,
            probe: None,
            error: None,
            notice: None,
            loading: None,
            deterministic: false,
            memory_available: photonmap::sysinfo::memory_available(),
        }
    }

    /// Reads the memory available now, for this frame's checks.
    pub fn refresh_memory(&mut self) {
        self.memory_available = photonmap::sysinfo::memory_available();
    }

    /// The problem with the render settings, if any (the CLI's own check,
    /// against the memory read this frame), at the current render's size.
    pub fn settings_problem(&self) -> Result<(), SettingsError> {
        self.resolved(self.render_size()).map(|_| ())
    }

    /// The current render's size (the scene's own before the first).
    pub fn render_size(&self) -> (u32, u32) {
        let job = self.render.job.as_ref();
        job.map_or(self.scene.scene.default_image_size(), |j| {
            (j.settings.width, j.settings.height)
        })
    }

    /// The settings the current view renders with at `size`.
    fn resolved(&self, size: (u32, u32)) -> Result<RenderSettings, SettingsError> {
        let shows_global = self.shows_global_photons();
        self.config
            .render_settings(&self.scene.scene, self.view, shows_global, size, self.memory_available)
    }

    /// The one way to switch scenes (a file, the default scene): the
    /// scene's own settings and camera, the resolution choices kept.
    pub fn switch_scene(&mut self, scene: LoadedScene) {
        self.config = self.config.for_new_scene();
        self.orbit = scene.home();
        if let Some(p) = &scene.path {
            self.recent.retain(|r| r != p);
            self.recent.insert(0, p.clone());
            self.recent.truncate(MAX_RECENT);
        }
        self.scene = scene;
        self.probe = None;
        self.render.job = None;
    }

    pub fn camera(&self) -> Camera {
        self.orbit.camera()
    }

    /// The render the state asks for at an image area of `area` pixels,
    /// or why there is none.
    pub fn wanted_job(&self, area: (f32, f32)) -> Result<JobKey, SettingsError> {
        let settings = self.resolved(self.config.render_size(area))?;
        Ok(JobKey {
            scene_id: self.scene.id(),
            camera: self.camera(),
            settings,
            radius_map: self.view == View::RadiusHeat,
        })
    }

    /// True when something on screen draws the global photon map: the
    /// photon points, the probe's gather disc, the radius heat map.
    pub fn shows_global_photons(&self) -> bool {
        self.display.show_photons || self.display.probe || self.view == View::RadiusHeat
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use photonmap::Method;
    use photonmap::integrator::ProgressiveRender;

    /// The settings' check reads the memory the frame read, not
    /// `/proc/meminfo` again: with little memory left, a photon budget
    /// that fits nowhere is refused; with the reading unknown, not.
    #[test]
    fn the_settings_check_uses_this_frames_memory_reading() {
        let mut state = ViewerState::new(LoadedScene::default_scene());
        state.config.method = Method::PhotonMapper;
        state.config.overrides.global_photons = Some(100_000_000_000);
        state.memory_available = Some(1 << 30);
        assert!(
            state
                .settings_problem()
                .unwrap_err()
                .to_string()
                .contains("fewer photons")
        );
        state.memory_available = None;
        assert_eq!(state.settings_problem(), Ok(()));
    }

    /// Rows are kept only for the pass in flight of the current render:
    /// not another generation's, not a pass already in, not a wrong size;
    /// the pass arriving whole replaces them.
    #[test]
    fn rows_belong_to_the_pass_in_flight() {
        use photonmap::glam::DVec3;
        use photonmap::integrator::{Pass, PassRow, PassSums};
        let mut r = RenderState::new();
        r.restart(7, (3, 2), None);
        let row = |generation, pass, y, width| RowUpdate {
            generation,
            row: PassRow {
                pass,
                y,
                spp: 1,
                sums: PassSums::Radiance(vec![DVec3::ONE; width]),
            },
        };
        assert!(r.add_rows(vec![
            row(7, 0, 0, 3),
            row(6, 0, 1, 3),
            row(7, 1, 1, 3),
            row(7, 0, 5, 3),
            row(7, 0, 1, 2)
        ]));
        assert_eq!(r.rows.iter().map(|r| r.y).collect::<Vec<_>>(), vec![0]);
        assert!(!r.add_rows(vec![row(6, 0, 1, 3)]));
        let pass = |index| PassUpdate {
            generation: 7,
            preview: false,
            pass: Pass {
                index,
                spp: 1,
                size: (3, 2),
                sums: PassSums::Radiance(vec![DVec3::ONE; 6]),
                time: Duration::ZERO,
                photons: None,
            },
            photons: None,
            radius_map: None,
            photon_cache: None,
        };
        assert!(r.add_rows(vec![row(7, 0, 1, 3)]));
        assert!(r.apply(pass(0), false));
        assert!(r.rows.is_empty(), "pass 0's rows are in the accumulation");
        assert!(!r.add_rows(vec![row(7, 0, 1, 3)]), "late rows of pass 0");
        assert!(r.add_rows(vec![row(7, 1, 1, 3)]));
    }

    /// Under the default method (vcm, as under ptc) the global map exists
    /// only while a view draws it, and then it is traced as pm would trace it.
    #[test]
    fn the_default_traces_a_global_map_only_while_a_photon_view_shows_it() {
        let mut state = ViewerState::new(LoadedScene::default_scene());
        assert_eq!(state.config.method, Method::DEFAULT);
        assert!(Method::DEFAULT.global_map_is_for_display());
        let global_photons = |state: &ViewerState| {
            let job = state.wanted_job((64.0, 48.0)).expect("valid");
            let mut r = ProgressiveRender::new(&state.scene.scene, job.settings).expect("valid");
            let pass = r.next_pass(&|| false).expect("not stopped");
            pass.photons.expect("ptc traces photons").maps.global.len()
        };
        assert_eq!(global_photons(&state), 0);
        state.display.show_photons = true;
        assert!(global_photons(&state) > 0);
        state.display.show_photons = false;
        state.view = View::RadiusHeat;
        assert!(global_photons(&state) > 0);
    }
}
