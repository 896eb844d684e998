//! The one settings type of a render ([`RenderSettings`]): what every front
//! end (CLI flags, viewer controls, bench, tests) builds, its presets, and
//! the validation that gives all of them the same limits and messages.

use super::path_tracer::PathTracerSettings;
use crate::photon::PhotonSettings;
use crate::scene::Scene;
use std::time::Duration;

/// Rendering method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// Reference path tracer.
    PathTracer,
    /// Progressive photon mapping with final gathering.
    PhotonMapper,
    /// Path tracing with a progressive caustic photon map
    /// (`integrator/hybrid.rs`): unbiased except for caustics.
    Hybrid,
    /// ptc with light-vertex connections (`integrator/connections.rs`):
    /// each non-specular camera vertex also connects to a light path's
    /// first hit, all three techniques MIS-weighted.
    Connected,
    /// Vertex connection and merging (`integrator/vcm.rs`): light
    /// sampling, connections to whole light paths and merging with their
    /// vertices at every non-specular camera vertex, all MIS-weighted.
    Vcm,
}

impl Method {
    /// The short name the CLI and the bench use (`pt`, `pm`).
    pub const fn short_name(self) -> &'static str {
        match self {
            Method::PathTracer => "pt",
            Method::PhotonMapper => "pm",
            Method::Hybrid => "ptc",
            Method::Connected => "ptlc",
            Method::Vcm => "vcm",
        }
    }

    /// Every method, the reference first.
    pub const ALL: [Method; 5] = [
        Method::PathTracer,
        Method::PhotonMapper,
        Method::Hybrid,
        Method::Connected,
        Method::Vcm,
    ];

    /// True for the methods that trace photons each pass.
    pub fn uses_photons(self) -> bool {
        self != Method::PathTracer
    }

    /// True for the path tracer with caustic merging, ptc and ptlc.
    pub fn merges_caustics(self) -> bool {
        matches!(self, Method::Hybrid | Method::Connected)
    }

    /// True for the photon methods whose image never reads a global map
    /// (ptc, ptlc, vcm): they trace one only for a photon view.
    pub fn global_map_is_for_display(self) -> bool {
        matches!(self, Method::Hybrid | Method::Connected | Method::Vcm)
    }

    /// The method of `render`, `bench` and the viewer when none is named:
    /// the one whose error is never far from the best method's
    /// (docs/estimators.md, "The default, and why").
    pub const DEFAULT: Method = Method::Vcm;

    /// The method of a short name.
    pub fn from_short_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.short_name() == name)
    }
}

/// When to stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    /// Samples per pixel (the photon mapper: `passes × spp_per_pass`).
    Samples(u64),
    /// Wall time; at least one pass is always finished.
    Time(Duration),
    /// Until cancelled (an interactive viewer).
    Unlimited,
}

/// How much work a pass and a render do by default.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// Interactive: short passes (a quarter of the photons, half the gather
    /// rays, one path-tracer sample per pass), so a first image comes fast
    /// and every pass refines it.
    Preview,
    /// Final images: the budgets measured best per second (docs/benchmarks.md).
    Final,
}

/// Everything a render needs besides the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub seed: u64,
    pub budget: Budget,
    pub method: Method,
    pub path_tracer: PathTracerSettings,
    pub photon_mapper: PhotonMapperSettings,
    /// Index of the first pass to render: a render of passes `a..b` has
    /// their seeds (and the photon mapper's radii), so renders of disjoint
    /// ranges merge into the render of their union (`photonmap merge`).
    /// The path tracer's passes are its samples: its range `a..b` is
    /// samples `a..b` of every pixel.
    pub first_pass: u32,
}

/// Settings of the photon mapper. Radii in world units; `None` = automatic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhotonMapperSettings {
    /// Photons per pass (each pass traces a new batch).
    pub photons: PhotonSettings,
    /// First-pass caustic lookup radius; `None` picks it from the photon
    /// density at the visible surfaces, weighted by that density (where
    /// the caustic is, not its sparse fringe: `pass_maps::RadiusSummary`).
    pub caustic_radius: Option<f32>,
    /// First-pass global-map lookup radius (gather hits); `None` = auto.
    pub global_radius: Option<f32>,
    /// Photons the automatic radii aim to gather in the first pass.
    pub k_caustic: usize,
    /// Measure the automatic caustic radius around the caustic photons
    /// themselves (the median distance from a photon to its k-th
    /// neighbour) instead of around the surfaces the camera sees. For ptc:
    /// where the caustic is seen only in a mirror, the visible surfaces'
    /// median is the sparse fringe of the caustic and the radius came out
    /// 3–6× too large (sds); where a small radius finds few photons, MIS
    /// hands the paths to the path tracer.
    pub caustic_radius_at_photons: bool,
    pub k_global: usize,
    /// Knaus–Zwicker α in `r²_{i+1} = r²_i (i+α)/(i+1)`.
    pub alpha: f32,
    /// Final-gather rays per camera sample.
    pub gather_rays: u32,
    /// Glossy lobes with roughness below this are followed like specular
    /// ones (sampled, no density estimate); rougher ones are treated as
    /// diffuse for photon storage and gathering.
    pub glossy_threshold: f32,
    /// Camera samples per pixel per pass.
    pub spp_per_pass: u32,
    /// Most specular bounces followed on camera and gather paths.
    pub max_specular_depth: u32,
    /// Read indirect light from irradiance precomputed at every
    /// `irradiance_stride`-th global photon (Christensen); 0 = full
    /// radiance estimate at every gather hit.
    pub irradiance_stride: u32,
    /// Show the global photon map itself: the raw radiance estimate at the
    /// first non-specular hit replaces direct light, caustics and final
    /// gathering (a diagnostic view; it is blotchy and biased by design).
    pub visualize_global_map: bool,
    /// ptc only: trace the global map as pm would, for a viewer's photon
    /// views (points, radius heat map, probe). ptc's image never reads it,
    /// so it costs time and nothing else; off, ptc traces caustic photons
    /// alone.
    pub global_map_for_display: bool,
}

impl PhotonMapperSettings {
    /// Sample indices of pass `pass` (each pass has its own, so passes of
    /// any range add up to the render of their union).
    pub(crate) fn pass_samples(&self, pass: u32) -> std::ops::Range<u64> {
        let spp = self.spp_per_pass as u64;
        pass as u64 * spp..(pass as u64 + 1) * spp
    }

    /// The defaults for `scene`; a scene that no light can reach a
    /// specular surface of gets no caustic photons.
    pub fn for_scene(scene: &Scene) -> Self {
        let mut photons = PhotonSettings::for_scene(scene);
        // Per pass: progressive passes add up; smaller batches give more
        // passes (the radius shrinks faster) for the same time. Caustic
        // batches of 100k measured best over the kit scenes at 30 s
        // (sds 2.9e-3 vs 4.0e-3 with 250k, cornell-glass equal,
        // point-caustic 1.23e-3 vs 1.37e-3; docs/benchmarks.md).
        photons.global_photons /= 2;
        photons.caustic_photons /= 5;
        PhotonMapperSettings {
            photons,
            caustic_radius: None,
            global_radius: None,
            k_caustic: 40,
            caustic_radius_at_photons: false,
            k_global: 60,
            alpha: 2.0 / 3.0,
            gather_rays: 8,
            glossy_threshold: 0.1,
            spp_per_pass: 1,
            max_specular_depth: 32,
            irradiance_stride: 4,
            visualize_global_map: false,
            global_map_for_display: false,
        }
    }
}

/// Largest image side, and most pixels, a render accepts.
pub const MAX_IMAGE_SIDE: u32 = 1 << 16;
pub const MAX_IMAGE_PIXELS: u64 = 1 << 28;

/// Why settings were refused. The messages name the setting as the CLI
/// flag and the viewer label both call it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SettingsError {
    #[error(
        "image size {width}x{height} is out of range (1 to {MAX_IMAGE_SIDE} pixels a side, {MAX_IMAGE_PIXELS} in all)"
    )]
    ImageSize { width: u32, height: u32 },
    #[error("the sample budget must be at least 1 sample (or pass) per pixel")]
    NoSamples,
    #[error("the time budget (--time) must be a positive number of seconds, got {0}")]
    Time(f64),
    #[error("{setting} must be {expected}, got {got}")]
    OutOfRange {
        setting: &'static str,
        expected: &'static str,
        got: String,
    },
    #[error(
        "{global} global + {caustic} caustic photons per pass would need about {:.1} GB for the photon maps, more than the {:.1} GB of memory available; use fewer photons per pass (more passes give the same quality)",
        *need as f64 / 1e9, *available as f64 / 1e9
    )]
    PhotonMemory {
        global: u64,
        caustic: u64,
        need: u64,
        available: u64,
    },
    #[error(
        "settings break a rule of the method or scene (caustic photons where no caustic can form; for ptc, global photons without a photon view or a glossy threshold): make them with RenderSettings::resolve"
    )]
    Unresolved,
}

fn out_of_range(setting: &'static str, expected: &'static str, got: impl std::fmt::Display) -> SettingsError {
    SettingsError::OutOfRange {
        setting,
        expected,
        got: got.to_string(),
    }
}

/// ptc's caustic photon paths per pass per image pixel (12.8k at
/// 320×240: the best of 6k–100k on cornell-glass at 30 s).
pub const HYBRID_CAUSTIC_PATHS_PER_PIXEL: f64 = 1.0 / 6.0;

/// ptlc's light paths per pass per image pixel (the light-vertex pool
/// of one pass; SmallVCM traces one light path per pixel).
pub const LIGHT_PATHS_PER_PIXEL: f64 = 1.0;

/// vcm's first-pass merging radius gathers this many light vertices
/// around the median visible surface point: of 1, 4 and 16, 4 measured
/// best on six of the seven tests/scenes scenes at 10 s (lamp-shade
/// preferred 1: 0.078 against 0.134; docs/estimators.md).
pub const VCM_K_GLOBAL: usize = 4;

/// vcm's camera paths start Russian roulette at this many scattering
/// events (pt's 16 matches the references' Mitsuba `rr_depth`): every
/// vcm vertex costs a light sample, a shadow ray per light vertex and a
/// merge query, and in closed rooms paths ran to 16 bounces and more. Of
/// 2, 4, 6 and 16, 4 measured best at 10 s on door (3.6e-3 against 9.8e-3
/// at 16), sds (4.4e-3 against 8.0e-3) and cornell-glass (2.3e-3 against
/// 2.4e-3 at 6); docs/estimators.md.
pub const VCM_RR_START: u32 = 4;

/// Most light paths a vcm pass traces: one per pixel up to this (about
/// 75 MB of light vertices a pass in a closed room; a camera sample
/// connects to one of the pool's paths, chosen uniformly, whatever its size).
pub const VCM_MAX_LIGHT_PATHS: u64 = 1 << 17;

/// ptc's first-pass caustic radius gathers this many photons around each
/// caustic photon (4 measured best of 4, 16, 48 on sds and cornell-glass
/// at 30 s; docs/estimators.md).
pub const HYBRID_K_CAUSTIC: usize = 4;

/// The radius shrink rate α must lie in this open interval.
pub const ALPHA_RANGE: (f32, f32) = (0.0, 1.0);

impl RenderSettings {
    /// The final-quality settings for `scene` with `method`, at the scene's
    /// image size, 64 samples per pixel.
    pub fn for_scene(scene: &Scene, method: Method) -> RenderSettings {
        Self::preset(scene, method, Preset::Final)
    }

    /// The settings of `preset` for `scene` at its own image size
    /// ([`Self::resolve`] with no overrides, less the memory check).
    pub fn preset(scene: &Scene, method: Method, preset: Preset) -> RenderSettings {
        let mut s = Self::defaults(scene, method, preset, scene.default_image_size());
        s.constrain(scene);
        s
    }

    /// The defaults of `preset` at image size `size`, every default that
    /// depends on the image among them. ptc's caustic batch is a fixed
    /// number of photon paths per pixel, so photon tracing keeps its share
    /// of a pass (about a tenth on the kit scenes) at any image size, and a
    /// small merging radius: with MIS the path tracer covers what a small
    /// radius misses, while a large one blurs and costs lookups
    /// (docs/estimators.md has the measurements).
    pub(super) fn defaults(scene: &Scene, method: Method, preset: Preset, size: (u32, u32)) -> RenderSettings {
        let mut s = RenderSettings {
            width: size.0,
            height: size.1,
            seed: 1,
            budget: Budget::Samples(64),
            method,
            path_tracer: PathTracerSettings::default(),
            photon_mapper: PhotonMapperSettings::for_scene(scene),
            first_pass: 0,
        };
        if preset == Preset::Preview {
            let pm = &mut s.photon_mapper;
            pm.photons.global_photons /= 4;
            pm.photons.caustic_photons /= 4;
            pm.gather_rays = pm.gather_rays.div_ceil(2);
            s.path_tracer.max_spp_per_pass = 1;
        }
        if matches!(method, Method::Connected | Method::Vcm) {
            let pixels = size.0 as f64 * size.1 as f64;
            s.photon_mapper.photons.light_vertex_paths = ((pixels * LIGHT_PATHS_PER_PIXEL) as u64).max(1000);
        }
        if method == Method::Vcm {
            s.path_tracer.rr_start = VCM_RR_START;
            let pm = &mut s.photon_mapper;
            pm.k_global = VCM_K_GLOBAL;
            // Large images share a bounded pool (memory: ~570 B a path in a
            // closed room); a preview's passes trace a quarter, as its photons.
            pm.photons.light_vertex_paths = pm.photons.light_vertex_paths.min(VCM_MAX_LIGHT_PATHS);
            if preset == Preset::Preview {
                pm.photons.light_vertex_paths = (pm.photons.light_vertex_paths / 4).max(1000);
            }
        }
        if method.merges_caustics() && scene.caustics_possible() {
            let pixels = size.0 as f64 * size.1 as f64;
            let pm = &mut s.photon_mapper;
            pm.photons.caustic_photons = ((pixels * HYBRID_CAUSTIC_PATHS_PER_PIXEL) as u64).max(1000);
            pm.k_caustic = HYBRID_K_CAUSTIC;
            pm.caustic_radius_at_photons = true;
        }
        s
    }

    /// The rules the method and the scene impose on any settings, applied
    /// after the overrides: a scene where no light reaches a specular
    /// surface gets no caustic photons (its map would stay empty); ptc's
    /// path tracer does all but caustics, whose photons must be classified
    /// as its paths are — by ideal specular bounces only — and it traces a
    /// global map only to be looked at.
    pub(super) fn constrain(&mut self, scene: &Scene) {
        let pm = &mut self.photon_mapper;
        if !scene.caustics_possible() {
            pm.photons.caustic_photons = 0;
        }
        if !matches!(self.method, Method::Connected | Method::Vcm) {
            pm.photons.light_vertex_paths = 0;
        }
        pm.photons.whole_light_paths = self.method == Method::Vcm;
        if self.method == Method::Vcm {
            // vcm merges with its light paths' vertices and connects to
            // them: no caustic map.
            pm.photons.caustic_photons = 0;
        }
        if self.method.global_map_is_for_display() {
            if !pm.global_map_for_display {
                pm.photons.global_photons = 0;
            }
            pm.glossy_threshold = 0.0;
        }
    }

    /// Camera samples per pixel of one pass of a photon method (the path
    /// tracer's passes are single samples in a pass range).
    pub fn spp_per_pass(&self) -> u64 {
        match self.method {
            Method::PhotonMapper | Method::Hybrid | Method::Connected | Method::Vcm => {
                self.photon_mapper.spp_per_pass as u64
            }
            Method::PathTracer => 1,
        }
    }

    /// [`Self::validate`], and that the settings obey the method's and
    /// `scene`'s rules, as [`Self::resolve`] makes them: what a render
    /// checks before it starts (it never changes them).
    pub fn validate_for(&self, scene: &Scene) -> Result<(), SettingsError> {
        self.validate()?;
        let mut constrained = self.clone();
        constrained.constrain(scene);
        if constrained != *self {
            return Err(SettingsError::Unresolved);
        }
        Ok(())
    }

    /// Interactive settings (see [`Preset::Preview`]).
    pub fn preview(scene: &Scene, method: Method) -> RenderSettings {
        Self::preset(scene, method, Preset::Preview)
    }

    /// Final-image settings (see [`Preset::Final`]).
    pub fn final_quality(scene: &Scene, method: Method) -> RenderSettings {
        Self::preset(scene, method, Preset::Final)
    }

    /// Checks every setting a render depends on, and that one pass's photon
    /// maps fit in the memory available now.
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.validate_within(crate::sysinfo::memory_available())
    }

    /// [`Self::validate`] against `available` bytes of memory (`None`:
    /// unknown, not checked).
    pub fn validate_within(&self, available: Option<u64>) -> Result<(), SettingsError> {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE || w as u64 * h as u64 > MAX_IMAGE_PIXELS {
            return Err(SettingsError::ImageSize { width: w, height: h });
        }
        match self.budget {
            Budget::Samples(0) => return Err(SettingsError::NoSamples),
            Budget::Time(t) if t.is_zero() => return Err(SettingsError::Time(0.0)),
            _ => {}
        }
        if self.path_tracer.max_spp_per_pass == 0 {
            return Err(out_of_range("path-tracer samples per pass", "at least 1", 0));
        }
        if self.method.uses_photons() {
            validate_photon_mapper(&self.photon_mapper, available)?;
        }
        Ok(())
    }
}

/// A time budget from seconds, refusing what is not a positive finite number.
pub fn time_budget(seconds: f64) -> Result<Budget, SettingsError> {
    if seconds.is_finite() && seconds > 0.0 && seconds < 1e12 {
        Ok(Budget::Time(Duration::from_secs_f64(seconds)))
    } else {
        Err(SettingsError::Time(seconds))
    }
}

fn validate_photon_mapper(s: &PhotonMapperSettings, available: Option<u64>) -> Result<(), SettingsError> {
    if !(s.alpha > ALPHA_RANGE.0 && s.alpha < ALPHA_RANGE.1) {
        return Err(out_of_range("radius shrink rate α (--alpha)", "in (0, 1)", s.alpha));
    }
    for (r, name) in [
        (s.global_radius, "global radius (--global-radius)"),
        (s.caustic_radius, "caustic radius (--caustic-radius)"),
    ] {
        if let Some(r) = r
            && !(r.is_finite() && r > 0.0)
        {
            return Err(out_of_range(name, "a positive length, or automatic", r));
        }
    }
    for (k, name) in [
        (s.k_global, "global k (--k-global)"),
        (s.k_caustic, "caustic k (--k-caustic)"),
    ] {
        if k == 0 {
            return Err(out_of_range(name, "at least 1", k));
        }
    }
    if !(0.0..=1.0).contains(&s.glossy_threshold) {
        return Err(out_of_range(
            "glossy threshold (--glossy-threshold)",
            "a roughness in [0, 1]",
            s.glossy_threshold,
        ));
    }
    if s.spp_per_pass == 0 {
        return Err(out_of_range("camera samples per pass", "at least 1", 0));
    }
    let need = s.photons.memory_estimate();
    if let Some(available) = available
        && need > available / 10 * 9
    {
        return Err(SettingsError::PhotonMemory {
            global: s.photons.global_photons,
            caustic: s.photons.caustic_photons,
            need,
            available,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::default_scene;

    fn scene() -> Scene {
        Scene::build(default_scene::description())
    }

    #[test]
    fn presets_are_valid_and_preview_is_lighter() {
        let scene = scene();
        for m in [Method::PathTracer, Method::PhotonMapper] {
            let (p, f) = (
                RenderSettings::preview(&scene, m),
                RenderSettings::final_quality(&scene, m),
            );
            assert_eq!(p.validate_within(None), Ok(()));
            assert_eq!(f.validate_within(None), Ok(()));
            assert!(p.photon_mapper.photons.global_photons < f.photon_mapper.photons.global_photons);
            assert!(p.photon_mapper.gather_rays < f.photon_mapper.gather_rays);
            assert_eq!(f, RenderSettings::for_scene(&scene, m));
        }
    }

    #[test]
    fn every_limit_is_enforced_with_a_message_naming_the_setting() {
        let scene = scene();
        let ok = RenderSettings::for_scene(&scene, Method::PhotonMapper);
        let bad = |f: &dyn Fn(&mut RenderSettings)| {
            let mut s = ok.clone();
            f(&mut s);
            s.validate_within(None).expect_err("should be refused").to_string()
        };
        assert!(bad(&|s| s.width = 0).contains("image size 0x"));
        assert!(bad(&|s| s.height = MAX_IMAGE_SIDE + 1).contains("out of range"));
        assert!(bad(&|s| s.budget = Budget::Samples(0)).contains("at least 1 sample"));
        for alpha in [0.0, 1.0, -0.5, 1.5, f32::NAN] {
            assert!(bad(&|s| s.photon_mapper.alpha = alpha).contains("--alpha"), "{alpha}");
        }
        for r in [0.0, -1.0, f32::INFINITY, f32::NAN] {
            assert!(bad(&|s| s.photon_mapper.global_radius = Some(r)).contains("--global-radius"));
            assert!(bad(&|s| s.photon_mapper.caustic_radius = Some(r)).contains("--caustic-radius"));
        }
        assert!(bad(&|s| s.photon_mapper.k_global = 0).contains("--k-global"));
        assert!(bad(&|s| s.photon_mapper.k_caustic = 0).contains("--k-caustic"));
        assert!(bad(&|s| s.photon_mapper.glossy_threshold = 1.5).contains("--glossy-threshold"));
        // α just inside the open interval is fine.
        let mut s = ok.clone();
        s.photon_mapper.alpha = 0.999;
        assert_eq!(s.validate_within(None), Ok(()));
        // Photon-mapper limits do not apply to the path tracer.
        s.method = Method::PathTracer;
        s.photon_mapper.alpha = 2.0;
        assert_eq!(s.validate_within(None), Ok(()));
    }

    #[test]
    fn photon_budgets_that_cannot_fit_are_refused() {
        let mut s = RenderSettings::for_scene(&scene(), Method::PhotonMapper);
        s.photon_mapper.photons.global_photons = 100_000_000_000;
        let e = s.validate_within(Some(8 << 30)).unwrap_err();
        assert!(matches!(e, SettingsError::PhotonMemory { .. }));
        assert!(e.to_string().contains("use fewer photons per pass"), "{e}");
        assert_eq!(s.validate_within(None), Ok(()), "unknown memory is not checked");
    }

    #[test]
    fn time_budgets_must_be_positive_and_finite() {
        assert_eq!(time_budget(2.5), Ok(Budget::Time(Duration::from_millis(2500))));
        for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(time_budget(t).is_err(), "{t}");
        }
        assert!(time_budget(-1.0).unwrap_err().to_string().contains("--time"));
        assert_eq!(Method::from_short_name("pm"), Some(Method::PhotonMapper));
        assert_eq!(Method::from_short_name("xx"), None);
    }
}
