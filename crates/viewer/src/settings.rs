//! What the user can set: render settings (a change restarts the render),
//! display settings (a change only redraws), and the `photonmap render`
//! command line that reproduces a view. The render settings are the core's
//! own [`Overrides`], resolved and validated by the same function as the
//! CLI's flags, and printed back as those flags.

use crate::view::View;
use photonmap::integrator::{Overrides, PhotonCache, Preset, SettingsError};
use photonmap::scene::{Camera, EnvironmentChoice};
use photonmap::{Method, RenderSettings, Scene};
use std::path::Path;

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
    pub method: Method,
    /// Photons, radii, seed… as the user set them (size and budget are set
    /// per render from the window and [`Self::limit`]).
    pub overrides: Overrides,
    /// Render resolution as a fraction of the image area's pixels.
    pub resolution_scale: f32,
    pub limit: Limit,
    /// Render at exactly this size (set by loading a reference image).
    pub fixed_size: Option<(u32, u32)>,
}

/// The viewer renders short passes, so every pass refines a visible image.
pub const PRESET: Preset = Preset::Preview;

/// The viewer's defaults: the default method, nothing overridden (what
/// the settings left alone resolve to depends on the scene and the size,
/// at each render).
impl Default for RenderConfig {
    fn default() -> RenderConfig {
        RenderConfig {
            method: Method::DEFAULT,
            overrides: Overrides::default(),
            resolution_scale: 0.5,
            limit: Limit::None,
            fixed_size: None,
        }
    }
}

impl RenderConfig {
    /// What "Defaults" restores: the defaults, but a fixed size (set by
    /// loading a reference image) stays, so the image can still be
    /// compared with the reference.
    pub fn defaults(&self) -> RenderConfig {
        RenderConfig {
            fixed_size: self.fixed_size,
            ..RenderConfig::default()
        }
    }

    /// What switching scenes starts with: the defaults, with both
    /// resolution choices (fixed size and scale) kept — they belong to
    /// the window, not to the scene.
    pub fn for_new_scene(&self) -> RenderConfig {
        RenderConfig {
            resolution_scale: self.resolution_scale,
            ..self.defaults()
        }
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

    /// The method `view` renders with: the path tracer's view with it, the
    /// global-map view with the photon mapper.
    pub fn method_for(&self, view: View) -> Method {
        match view {
            View::PathTracer => Method::PathTracer,
            View::GlobalMap => Method::PhotonMapper,
            _ => self.method,
        }
    }

    /// What the render `view` shows at `size` overrides: the user's
    /// settings, the size, the limit as a budget, the global-map view's
    /// diagnostic switch.
    pub fn overrides_for(&self, view: View, size: (u32, u32)) -> Overrides {
        let mut o = Overrides {
            visualize_global_map: view == View::GlobalMap,
            ..self.overrides.clone()
        };
        (o.width, o.height) = (Some(size.0), Some(size.1));
        (o.spp, o.passes, o.time, o.unlimited) = (None, None, None, false);
        match self.limit {
            Limit::None => o.unlimited = true,
            Limit::Passes(n) => o.passes = Some(n as u64),
            Limit::Seconds(t) => o.time = Some(t.max(0.001) as f64),
        }
        o
    }

    /// The settings of the render `view` shows at `size`, resolved as the
    /// CLI resolves its flags, against `available` bytes of memory.
    /// `shows_global_photons`: something on screen draws the global map,
    /// which ptc then traces too (a view of it restarts the render; under
    /// pm it only redraws).
    pub fn render_settings(
        &self,
        scene: &Scene,
        view: View,
        shows_global_photons: bool,
        size: (u32, u32),
        available: Option<u64>,
    ) -> Result<RenderSettings, SettingsError> {
        let method = self.method_for(view);
        let o = Overrides {
            global_map_for_display: method.global_map_is_for_display() && shows_global_photons,
            ..self.overrides_for(view, size)
        };
        RenderSettings::resolve_within(scene, method, PRESET, &o, available)
    }

    /// The values a setting left alone takes at `size` (what the panel
    /// shows for it): the preset's defaults at that size.
    pub fn defaults_at(&self, scene: &Scene, size: (u32, u32)) -> RenderSettings {
        let o = Overrides::size(size.0, size.1);
        RenderSettings::resolve_within(scene, self.method, PRESET, &o, None)
            .unwrap_or_else(|_| RenderSettings::preset(scene, self.method, PRESET))
    }

    /// A `photonmap render` command line that renders this view: the same
    /// scene, camera, size, method and settings (and the pass or time limit,
    /// or 10 s when there is none). With another camera than the scene's,
    /// the automatic radii (which come from the scene's camera) are written
    /// out, so the command renders what the viewer shows.
    pub fn command_line(&self, view: &CommandLineView<'_>) -> String {
        let mut c: Vec<String> = vec!["photonmap".into(), "render".into()];
        if let Some(p) = view.scene_path {
            c.push(shell_quote(&p.display().to_string()));
        }
        c.extend(environment_flags(view.environment));
        let method = self.method_for(view.view);
        c.extend([
            "--method".into(),
            method.short_name().into(),
            "--preset".into(),
            "preview".into(),
        ]);
        let mut o = self.overrides_for(view.view, view.size);
        if o.unlimited {
            (o.unlimited, o.time) = (false, Some(10.0));
        }
        if method.uses_photons() && view.camera != view.scene_camera {
            let auto = view.photons.map(PhotonCache::radii);
            o.global_radius = o.global_radius.or(auto.map(|r| r.0));
            o.caustic_radius = o.caustic_radius.or(auto.map(|r| r.1));
        }
        c.extend(o.to_flags());
        if view.camera != view.scene_camera {
            let p = view.camera.position;
            let t = view.camera.position + view.camera.forward();
            c.extend([
                "--look-from".into(),
                format!("{},{},{}", p.x, p.y, p.z),
                "--look-at".into(),
                format!("{},{},{}", t.x, t.y, t.z),
                "--fov".into(),
                format!("{}", view.camera.yfov.to_degrees()),
            ]);
        }
        if view.exposure != 0.0 {
            c.push(format!("--exposure={}", view.exposure));
        }
        c.extend(["-o".into(), "photonmap-view.exr".into()]);
        c.join(" ")
    }
}

/// The `--env` flags of `choice`.
fn environment_flags(choice: &EnvironmentChoice) -> Vec<String> {
    match choice {
        EnvironmentChoice::Automatic => vec![],
        EnvironmentChoice::Off => vec!["--env".into(), "none".into()],
        EnvironmentChoice::Map {
            path,
            strength,
            rotation_deg,
        } => {
            let mut f = vec!["--env".into(), shell_quote(&path.display().to_string())];
            if *strength != 1.0 {
                f.extend(["--env-strength".into(), format!("{strength}")]);
            }
            if *rotation_deg != 0.0 {
                f.extend(["--env-rotate".into(), format!("{rotation_deg}")]);
            }
            f
        }
        EnvironmentChoice::Sky(sky) => vec![
            "--env".into(),
            "sky".into(),
            "--sun-elevation".into(),
            format!("{}", sky.sun_elevation_deg),
            "--sun-azimuth".into(),
            format!("{}", sky.sun_azimuth_deg),
        ],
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

#[cfg(test)]
mod tests {
    use super::*;
    use photonmap::Budget;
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
        let cfg = RenderConfig {
            fixed_size: Some((64, 48)),
            resolution_scale: 0.8,
            overrides: Overrides {
                max_bounces: Some(3),
                ..Overrides::default()
            },
            limit: Limit::Passes(4),
            ..RenderConfig::default()
        };
        let preset = RenderConfig::default();
        let defaults = cfg.defaults();
        assert_eq!(
            defaults,
            RenderConfig {
                fixed_size: Some((64, 48)),
                ..preset.clone()
            }
        );
        let switched = cfg.for_new_scene();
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
        let cfg = RenderConfig::default();
        let (w, h) = scene.default_image_size();
        assert_eq!(
            cfg.render_settings(&scene, View::Beauty, false, (w, h), None),
            Ok(photonmap::RenderSettings {
                budget: photonmap::Budget::Unlimited,
                ..RenderSettings::preview(&scene, Method::DEFAULT)
            })
        );
        let cmd = cfg.command_line(&view(&scene, scene.camera, None));
        assert!(
            cmd.starts_with("photonmap render --method vcm --preset preview --width 320 --height 240 --time 10 -o"),
            "{cmd}"
        );
        let moved = Camera::look_at(Vec3::new(1.0, 2.0, 3.0), Vec3::ZERO, Vec3::Y, 0.7);
        let mut v = view(&scene, moved, Some(Path::new("my scene.glb")));
        v.exposure = 1.5;
        let cmd = cfg.command_line(&v);
        assert!(cmd.starts_with("photonmap render 'my scene.glb' --method vcm"), "{cmd}");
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
        let sun = EnvironmentChoice::Sky(photonmap::scene::Sky {
            sun_elevation_deg: 20.0,
            sun_azimuth_deg: -45.0,
            ..Default::default()
        });
        v.environment = &sun;
        let cmd = cfg.command_line(&v);
        assert!(
            cmd.contains(" --env sky --sun-elevation 20 --sun-azimuth -45 "),
            "{cmd}"
        );
    }

    #[test]
    fn the_command_line_carries_every_override() {
        let scene = Scene::build(default_scene::description());
        let cfg = RenderConfig {
            method: Method::PhotonMapper,
            overrides: Overrides {
                alpha: Some(0.5),
                k_global: Some(12),
                ..Overrides::default()
            },
            limit: Limit::Passes(3),
            ..RenderConfig::default()
        };
        let cmd = cfg.command_line(&view(&scene, scene.camera, None));
        assert!(
            cmd.contains("--method pm --preset preview --width 320 --height 240 --passes 3 --k-global 12")
                && cmd.contains("--alpha 0.5"),
            "{cmd}"
        );
    }

    #[test]
    fn the_views_and_limits_pick_method_and_budget() {
        let scene = Scene::build(default_scene::description());
        let mut cfg = RenderConfig::default();
        let at = |cfg: &RenderConfig, view| cfg.render_settings(&scene, view, false, (8, 4), None).expect("valid");
        let s = at(&cfg, View::PathTracer);
        assert_eq!(
            (s.method, s.width, s.height, s.budget),
            (Method::PathTracer, 8, 4, Budget::Unlimited)
        );
        assert!(at(&cfg, View::GlobalMap).photon_mapper.visualize_global_map);
        assert!(!at(&cfg, View::Beauty).photon_mapper.visualize_global_map);
        cfg.limit = Limit::Passes(3);
        assert_eq!(at(&cfg, View::Beauty).budget, Budget::Samples(3));
        cfg.overrides.max_bounces = Some(7);
        let s = at(&cfg, View::Beauty);
        assert_eq!((s.path_tracer.max_bounces, s.photon_mapper.photons.max_bounces), (7, 7));
    }

    #[test]
    fn invalid_settings_are_refused_with_the_clis_message() {
        let scene = Scene::build(default_scene::description());
        let mut cfg = RenderConfig::default();
        assert!(cfg.render_settings(&scene, View::Beauty, false, (8, 4), None).is_ok());
        cfg.overrides.alpha = Some(1.0);
        let e = cfg
            .render_settings(&scene, View::Beauty, false, (8, 4), None)
            .unwrap_err();
        assert!(e.to_string().contains("--alpha"), "{e}");
    }

    #[test]
    fn render_size_follows_the_area_and_a_fixed_size_wins() {
        let mut cfg = RenderConfig::default();
        assert_eq!(cfg.render_size((800.0, 600.0)), (400, 300));
        assert_eq!(cfg.render_size((0.0, f32::NAN)), (16, 16));
        cfg.fixed_size = Some((320, 240));
        assert_eq!(cfg.render_size((800.0, 600.0)), (320, 240));
    }
}
