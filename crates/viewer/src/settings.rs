//! What the user can set: render settings (a change restarts the render)
//! and display settings (a change only redraws), and the `photonmap render`
//! command line that reproduces a view.

use photonmap::integrator::{PathTracerSettings, PhotonMapperSettings};
use photonmap::scene::Camera;
use photonmap::{Budget, Method, RenderSettings, Scene};
use std::path::Path;

/// Settings that change the rendered image: any change restarts the render.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderConfig {
    pub method: Method,
    /// Show the global photon map directly (no final gathering).
    pub visualize_global_map: bool,
    pub global_photons: u64,
    pub caustic_photons: u64,
    pub k_global: usize,
    pub k_caustic: usize,
    /// `None` = automatic (from the photon density where the camera looks).
    pub global_radius: Option<f32>,
    pub caustic_radius: Option<f32>,
    pub alpha: f32,
    pub gather_rays: u32,
    pub glossy_threshold: f32,
    /// Longest path: photon bounces, and path-tracer bounces.
    pub max_depth: u32,
    pub seed: u64,
    /// Render resolution as a fraction of the image area's pixels.
    pub resolution_scale: f32,
    /// Stop after this many passes (`None` = refine until paused).
    pub pass_limit: Option<u32>,
    /// Stop after this many seconds (`None` = no limit).
    pub time_limit: Option<f32>,
    /// Render at exactly this size (set by loading a reference image).
    pub fixed_size: Option<(u32, u32)>,
}

impl RenderConfig {
    /// The photon mapper's own defaults for `scene`.
    pub fn for_scene(scene: &Scene) -> RenderConfig {
        let pm = PhotonMapperSettings::for_scene(scene);
        RenderConfig {
            method: Method::PhotonMapper,
            visualize_global_map: false,
            global_photons: pm.photons.global_photons,
            caustic_photons: pm.photons.caustic_photons,
            k_global: pm.k_global,
            k_caustic: pm.k_caustic,
            global_radius: None,
            caustic_radius: None,
            alpha: pm.alpha,
            gather_rays: pm.gather_rays,
            glossy_threshold: pm.glossy_threshold,
            max_depth: pm.photons.max_bounces,
            seed: 1,
            resolution_scale: 0.5,
            pass_limit: None,
            time_limit: None,
            fixed_size: None,
        }
    }

    /// The photon-mapper settings these stand for on `scene`. A scene with
    /// no specular surface gets no caustic photons whatever is asked.
    pub fn photon_mapper(&self, scene: &Scene) -> PhotonMapperSettings {
        let mut s = PhotonMapperSettings::for_scene(scene);
        s.photons.global_photons = self.global_photons;
        s.photons.caustic_photons = if scene.caustics_possible() {
            self.caustic_photons
        } else {
            0
        };
        s.photons.max_bounces = self.max_depth;
        s.photons.seed = self.seed;
        s.k_global = self.k_global.max(1);
        s.k_caustic = self.k_caustic.max(1);
        s.global_radius = self.global_radius.filter(|r| r.is_finite() && *r > 0.0);
        s.caustic_radius = self.caustic_radius.filter(|r| r.is_finite() && *r > 0.0);
        s.alpha = self.alpha.clamp(0.01, 0.99);
        s.gather_rays = self.gather_rays;
        s.glossy_threshold = self.glossy_threshold.clamp(0.0, 1.0);
        s.visualize_global_map = self.visualize_global_map;
        s
    }

    pub fn path_tracer(&self) -> PathTracerSettings {
        PathTracerSettings {
            max_bounces: self.max_depth,
            ..PathTracerSettings::default()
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
        let (w, h) = (side(area.0 * scale), side(area.1 * scale));
        (w, h)
    }

    pub fn render_settings(&self, scene: &Scene, size: (u32, u32)) -> RenderSettings {
        RenderSettings {
            width: size.0,
            height: size.1,
            seed: self.seed,
            budget: Budget::Samples(u64::MAX),
            method: self.method,
            path_tracer: self.path_tracer(),
            photon_mapper: Some(self.photon_mapper(scene)),
        }
    }

    /// A `photonmap render` command line that renders this view: the same
    /// scene, camera, size, method and settings (and the pass or time limit,
    /// or 10 s when there is none).
    pub fn command_line(
        &self,
        scene_path: Option<&Path>,
        camera: &Camera,
        scene_camera: &Camera,
        size: (u32, u32),
        exposure: f32,
    ) -> String {
        let mut c = vec!["photonmap".to_string(), "render".to_string()];
        if let Some(p) = scene_path {
            c.push(shell_quote(&p.display().to_string()));
        }
        c.push("--method".into());
        c.push(
            match self.method {
                Method::PhotonMapper => "pm",
                Method::PathTracer => "pt",
            }
            .into(),
        );
        c.extend([
            "--width".into(),
            size.0.to_string(),
            "--height".into(),
            size.1.to_string(),
        ]);
        c.extend(["--seed".into(), self.seed.to_string()]);
        match (self.pass_limit, self.time_limit) {
            (Some(n), _) if self.method == Method::PhotonMapper => c.extend(["--passes".into(), n.to_string()]),
            (Some(n), _) => c.extend(["--spp".into(), n.to_string()]),
            (None, Some(t)) => c.extend(["--time".into(), format!("{t}")]),
            (None, None) => c.extend(["--time".into(), "10".into()]),
        }
        if self.method == Method::PhotonMapper {
            c.extend(["--global-photons".into(), self.global_photons.to_string()]);
            c.extend(["--caustic-photons".into(), self.caustic_photons.to_string()]);
            c.extend(["--k-global".into(), self.k_global.to_string()]);
            c.extend(["--k-caustic".into(), self.k_caustic.to_string()]);
            if let Some(r) = self.global_radius {
                c.extend(["--global-radius".into(), format!("{r}")]);
            }
            if let Some(r) = self.caustic_radius {
                c.extend(["--caustic-radius".into(), format!("{r}")]);
            }
            c.extend(["--alpha".into(), format!("{}", self.alpha)]);
            c.extend(["--gather-rays".into(), self.gather_rays.to_string()]);
            c.extend(["--glossy-threshold".into(), format!("{}", self.glossy_threshold)]);
        }
        c.extend(["--max-bounces".into(), self.max_depth.to_string()]);
        if camera != scene_camera {
            let p = camera.position;
            let t = camera.position + camera.forward();
            c.extend([
                "--look-from".into(),
                format!("{},{},{}", p.x, p.y, p.z),
                "--look-at".into(),
                format!("{},{},{}", t.x, t.y, t.z),
                "--fov".into(),
                format!("{}", camera.yfov.to_degrees()),
            ]);
        }
        if exposure != 0.0 {
            c.push(format!("--exposure={exposure}"));
        }
        c.extend(["-o".into(), "photonmap-view.exr".into()]);
        c.join(" ")
    }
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
    use photonmap::scene::default_scene;

    #[test]
    fn defaults_are_the_photon_mappers_and_the_command_line_says_so() {
        let scene = Scene::build(default_scene::description());
        let cfg = RenderConfig::for_scene(&scene);
        assert_eq!(cfg.photon_mapper(&scene), PhotonMapperSettings::for_scene(&scene));
        let cmd = cfg.command_line(None, &scene.camera, &scene.camera, (320, 240), 0.0);
        assert!(cmd.starts_with("photonmap render --method pm --width 320 --height 240 --seed 1 --time 10"));
        assert!(!cmd.contains("--look-from"), "{cmd}");
        let moved = Camera::look_at(
            glam_vec(1.0, 2.0, 3.0),
            glam_vec(0.0, 0.0, 0.0),
            glam_vec(0.0, 1.0, 0.0),
            0.7,
        );
        let cmd = cfg.command_line(Some(Path::new("my scene.glb")), &moved, &scene.camera, (8, 8), 1.5);
        assert!(cmd.contains("'my scene.glb'") && cmd.contains("--look-from 1,2,3") && cmd.contains("--exposure=1.5"));
    }

    fn glam_vec(x: f32, y: f32, z: f32) -> photonmap::glam::Vec3 {
        photonmap::glam::Vec3::new(x, y, z)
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
