//! What the user can set: render settings (a change restarts the render),
//! display settings (a change only redraws), and the `photonmap render`
//! command line that reproduces a view. The render settings are the core's
//! own [`RenderSettings`], validated by the same function as the CLI's flags.

use crate::view::View;
use photonmap::integrator::{PhotonCache, SettingsError};
use photonmap::scene::{Camera, EnvironmentChoice};
use photonmap::{Budget, Method, RenderSettings, Scene};
use std::path::Path;
use std::time::Duration;

/// When the viewer stops refining.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Limit {
    /// Refine until paused.
    None,
    Passes(u32),
    Seconds(f32),
}

/// Settings that change the rendered image: any change restarts the render.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderConfig {
    /// Method, photons, radii, seed… (size and budget are set per render).
    pub render: RenderSettings,
    /// Render resolution as a fraction of the image area's pixels.
    pub resolution_scale: f32,
    pub limit: Limit,
    /// Render at exactly this size (set by loading a reference image).
    pub fixed_size: Option<(u32, u32)>,
}

impl RenderConfig {
    /// The interactive preset for `scene`, photon mapper.
    pub fn for_scene(scene: &Scene) -> RenderConfig {
        RenderConfig {
            render: RenderSettings::preview(scene, Method::Hybrid),
            resolution_scale: 0.5,
            limit: Limit::None,
            fixed_size: None,
        }
    }

    /// What "Defaults" restores on `scene`: its preset, but a fixed size
    /// (set by loading a reference image) stays, so the image can still
    /// be compared with the reference.
    pub fn defaults_for(&self, scene: &Scene) -> RenderConfig {
        RenderConfig {
            fixed_size: self.fixed_size,
            ..RenderConfig::for_scene(scene)
        }
    }

    /// What switching to `scene` starts with: its defaults, with both
    /// resolution choices (fixed size and scale) kept — they belong to
    /// the window, not to the scene.
    pub fn for_new_scene(&self, scene: &Scene) -> RenderConfig {
        RenderConfig {
            resolution_scale: self.resolution_scale,
            ..self.defaults_for(scene)
        }
    }

    /// Longest light path: photon bounces and path-tracer bounces alike.
    pub fn max_depth(&self) -> u32 {
        self.render.photon_mapper.photons.max_bounces
    }

    pub fn set_max_depth(&mut self, depth: u32) {
        self.render.photon_mapper.photons.max_bounces = depth;
        self.render.path_tracer.max_bounces = depth;
    }

    /// Render size for an image area of `area` pixels.
    pub fn render_size(&self, area: (f32, f32)) -> (u32, u32) {
        if let Some(s) = self.fixed_size {
            return s;
        }
        let scale = self.resolution_scale.clamp(0.05, 2.0);
        // NaN (no layout yet) becomes the smallest size.
        let side = |v: f32| {
            if v.is_nan() {
                16
            } else {
                v.round().clamp(16.0, 4096.0) as u32
            }
        };
        (side(area.0 * scale), side(area.1 * scale))
    }

    /// The settings of the render `view` shows at `size`: the path tracer's
    /// view renders with it, the global-map view with the diagnostic flag.
    pub fn render_settings(&self, view: View, size: (u32, u32)) -> RenderSettings {
        let mut s = self.render.clone();
        (s.width, s.height) = size;
        match view {
            View::PathTracer => s.method = Method::PathTracer,
            View::GlobalMap => s.method = Method::PhotonMapper,
            _ => {}
        }
        s.photon_mapper.visualize_global_map = view == View::GlobalMap;
        let spp_per_pass = match s.method {
            Method::PhotonMapper | Method::Hybrid => s.photon_mapper.spp_per_pass as u64,
            Method::PathTracer => s.path_tracer.max_spp_per_pass as u64,
        };
        s.budget = match self.limit {
            Limit::None => Budget::Unlimited,
            Limit::Passes(n) => Budget::Samples(n as u64 * spp_per_pass),
            Limit::Seconds(t) => Budget::Time(Duration::from_secs_f32(t.max(0.001))),
        };
        s
    }

    /// The problem with these settings, if any (the CLI's own check),
    /// given `available` bytes of memory (`None`: unknown).
    pub fn validate_within(&self, available: Option<u64>) -> Result<(), SettingsError> {
        self.render.validate_within(available)
    }

    /// A `photonmap render` command line that renders this view: the same
    /// scene, camera, size, method and settings (and the pass or time limit,
    /// or 10 s when there is none). With another camera than the scene's,
    /// the automatic radii (which come from the scene's camera) are written
    /// out, so the command renders what the viewer shows.
    pub fn command_line(&self, view: &CommandLineView<'_>) -> String {
        let s = self.render_settings(view.view, view.size);
        let mut c: Vec<String> = vec!["photonmap".into(), "render".into()];
        if let Some(p) = view.scene_path {
            c.push(shell_quote(&p.display().to_string()));
        }
        let mut flag = |name: &str, value: String| c.extend([format!("--{name}"), value]);
        match view.environment {
            EnvironmentChoice::Automatic => {}
            EnvironmentChoice::Off => flag("env", "none".into()),
            EnvironmentChoice::Map {
                path,
                strength,
                rotation_deg,
            } => {
                flag("env", shell_quote(&path.display().to_string()));
                if *strength != 1.0 {
                    flag("env-strength", format!("{strength}"));
                }
                if *rotation_deg != 0.0 {
                    flag("env-rotate", format!("{rotation_deg}"));
                }
            }
        }
        flag("method", s.method.short_name().into());
        flag("width", s.width.to_string());
        flag("height", s.height.to_string());
        flag("seed", s.seed.to_string());
        match (self.limit, s.method) {
            (Limit::Passes(n), Method::PathTracer) => flag("spp", n.to_string()),
            (Limit::Passes(n), _) => flag("passes", n.to_string()),
            (Limit::Seconds(t), _) => flag("time", format!("{t}")),
            (Limit::None, _) => flag("time", "10".into()),
        }
        if s.method.uses_photons() {
            let pm = &s.photon_mapper;
            flag("global-photons", pm.photons.global_photons.to_string());
            flag("caustic-photons", pm.photons.caustic_photons.to_string());
            flag("k-global", pm.k_global.to_string());
            flag("k-caustic", pm.k_caustic.to_string());
            let moved = view.camera != view.scene_camera;
            let auto = view.photons.filter(|_| moved).map(PhotonCache::radii);
            if let Some(r) = pm.global_radius.or(auto.map(|r| r.0)) {
                flag("global-radius", format!("{r}"));
            }
            if let Some(r) = pm.caustic_radius.or(auto.map(|r| r.1)) {
                flag("caustic-radius", format!("{r}"));
            }
            flag("alpha", format!("{}", pm.alpha));
            flag("gather-rays", pm.gather_rays.to_string());
            flag("glossy-threshold", format!("{}", pm.glossy_threshold));
        }
        flag("max-bounces", self.max_depth().to_string());
        if view.camera != view.scene_camera {
            let p = view.camera.position;
            let t = view.camera.position + view.camera.forward();
            flag("look-from", format!("{},{},{}", p.x, p.y, p.z));
            flag("look-at", format!("{},{},{}", t.x, t.y, t.z));
            flag("fov", format!("{}", view.camera.yfov.to_degrees()));
        }
        if view.exposure != 0.0 {
            c.push(format!("--exposure={}", view.exposure));
        }
        c.extend(["-o".into(), "photonmap-view.exr".into()]);
        c.join(" ")
    }
}

/// What a command line reproduces besides the settings.
pub struct CommandLineView<'a> {
    pub scene_path: Option<&'a Path>,
    pub view: View,
    pub camera: Camera,
    pub scene_camera: Camera,
    pub size: (u32, u32),
    pub exposure: f32,
    /// The current render's pass-0 photons (their automatic radii).
    pub photons: Option<&'a PhotonCache>,
    /// How the scene is lit from afar (`--env`).
    pub environment: &'a EnvironmentChoice,
}

fn shell_quote(s: &str) -> String {
    if s.chars().all(|c| c.is_ascii_alphanumeric() || "/._-+".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// How the accumulated image is turned into display pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ToneMap {
    /// Clamp after exposure.
    Linear,
    /// Reinhard's `x / (1 + x)` on luminance.
    Reinhard,
    /// Narkowicz's fit of the ACES filmic curve.
    Aces,
}

impl ToneMap {
    pub const ALL: [ToneMap; 3] = [ToneMap::Linear, ToneMap::Reinhard, ToneMap::Aces];

    pub fn label(self) -> &'static str {
        match self {
            ToneMap::Linear => "Linear (clamp)",
            ToneMap::Reinhard => "Reinhard",
            ToneMap::Aces => "ACES filmic",
        }
    }
}

/// Settings that only change how the image is displayed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisplayConfig {
    /// Exposure in stops.
    pub exposure: f32,
    pub tone_map: ToneMap,
    /// Position of the split line as a fraction of the image width.
    pub split: f32,
    pub show_photons: bool,
    /// Most photons drawn per map.
    pub photon_points: usize,
    pub photons_by_flux: bool,
    pub probe: bool,
}

impl Default for DisplayConfig {
    fn default() -> Self {
        DisplayConfig {
            exposure: 0.0,
            tone_map: ToneMap::Linear,
            split: 0.5,
            show_photons: false,
            photon_points: 5000,
            photons_by_flux: false,
            probe: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use photonmap::glam::Vec3;
    use photonmap::scene::default_scene;

    fn view<'a>(scene: &Scene, camera: Camera, path: Option<&'a Path>) -> CommandLineView<'a> {
        CommandLineView {
            scene_path: path,
            view: View::Beauty,
            camera,
            scene_camera: scene.camera,
            size: (320, 240),
            exposure: 0.0,
            photons: None,
            environment: &EnvironmentChoice::Automatic,
        }
    }

    #[test]
    fn defaults_keep_a_fixed_size_and_a_new_scene_keeps_the_resolution_too() {
        let scene = Scene::build(default_scene::description());
        let mut cfg = RenderConfig::for_scene(&scene);
        cfg.fixed_size = Some((64, 48));
        cfg.resolution_scale = 0.8;
        cfg.set_max_depth(3);
        cfg.limit = Limit::Passes(4);
        let preset = RenderConfig::for_scene(&scene);
        let defaults = cfg.defaults_for(&scene);
        assert_eq!(
            defaults,
            RenderConfig {
                fixed_size: Some((64, 48)),
                ..preset.clone()
            }
        );
        let switched = cfg.for_new_scene(&scene);
        assert_eq!(
            switched,
            RenderConfig {
                fixed_size: Some((64, 48)),
                resolution_scale: 0.8,
                ..preset
            }
        );
    }

    #[test]
    fn defaults_are_the_preview_preset_and_the_command_line_says_so() {
        let scene = Scene::build(default_scene::description());
        let cfg = RenderConfig::for_scene(&scene);
        assert_eq!(cfg.render, RenderSettings::preview(&scene, Method::Hybrid));
        let cmd = cfg.command_line(&view(&scene, scene.camera, None));
        assert!(
            cmd.starts_with("photonmap render --method ptc --width 320 --height 240 --seed 1 --time 10"),
            "{cmd}"
        );
        assert!(
            !cmd.contains("--look-from") && !cmd.contains("--global-radius"),
            "{cmd}"
        );
        let moved = Camera::look_at(Vec3::new(1.0, 2.0, 3.0), Vec3::ZERO, Vec3::Y, 0.7);
        let mut v = view(&scene, moved, Some(Path::new("my scene.glb")));
        v.exposure = 1.5;
        let cmd = cfg.command_line(&v);
        assert!(cmd.starts_with("photonmap render 'my scene.glb' --method ptc"), "{cmd}");
        assert!(
            cmd.contains("--look-from 1,2,3") && cmd.contains("--exposure=1.5"),
            "{cmd}"
        );
        let sky = EnvironmentChoice::Map {
            path: "skies/noon sky.hdr".into(),
            strength: 2.5,
            rotation_deg: -90.0,
        };
        v.environment = &sky;
        let cmd = cfg.command_line(&v);
        assert!(
            cmd.contains(" --env 'skies/noon sky.hdr' --env-strength 2.5 --env-rotate -90 "),
            "{cmd}"
        );
        v.environment = &EnvironmentChoice::Off;
        assert!(cfg.command_line(&v).contains(" --env none "));
    }

    #[test]
    fn the_views_and_limits_pick_method_and_budget() {
        let scene = Scene::build(default_scene::description());
        let mut cfg = RenderConfig::for_scene(&scene);
        let s = cfg.render_settings(View::PathTracer, (8, 4));
        assert_eq!(
            (s.method, s.width, s.height, s.budget),
            (Method::PathTracer, 8, 4, Budget::Unlimited)
        );
        assert!(
            cfg.render_settings(View::GlobalMap, (8, 4))
                .photon_mapper
                .visualize_global_map
        );
        assert!(
            !cfg.render_settings(View::Beauty, (8, 4))
                .photon_mapper
                .visualize_global_map
        );
        cfg.limit = Limit::Passes(3);
        assert_eq!(cfg.render_settings(View::Beauty, (8, 4)).budget, Budget::Samples(3));
        cfg.set_max_depth(7);
        assert_eq!((cfg.render.path_tracer.max_bounces, cfg.max_depth()), (7, 7));
    }

    #[test]
    fn invalid_settings_are_refused_with_the_clis_message() {
        let scene = Scene::build(default_scene::description());
        let mut cfg = RenderConfig::for_scene(&scene);
        assert_eq!(cfg.validate_within(None), Ok(()));
        cfg.render.photon_mapper.alpha = 1.0;
        assert!(cfg.validate_within(None).unwrap_err().to_string().contains("--alpha"));
    }

    #[test]
    fn render_size_follows_the_area_and_a_fixed_size_wins() {
        let scene = Scene::build(default_scene::description());
        let mut cfg = RenderConfig::for_scene(&scene);
        assert_eq!(cfg.render_size((800.0, 600.0)), (400, 300));
        assert_eq!(cfg.render_size((0.0, f32::NAN)), (16, 16));
        cfg.fixed_size = Some((320, 240));
        assert_eq!(cfg.render_size((800.0, 600.0)), (320, 240));
    }
}
