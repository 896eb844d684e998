//! The one resolution step: what a front end asks for ([`Overrides`]: the
//! CLI's flags, the viewer's controls) turned into validated
//! [`RenderSettings`] by [`RenderSettings::resolve`].
//!
//! Every default that depends on the scene or the image size is applied
//! here once, in one order: the preset's defaults at the image size, then
//! each override given, then the rules the method and scene impose (no
//! caustic photons where no caustic can form; ptc's photons classified by
//! ideal specular bounces only), then validation. Nothing changes the
//! settings after that: [`ProgressiveRender::new`](super::ProgressiveRender::new)
//! only checks them. The same struct prints itself back as flags
//! ([`Overrides::to_flags`]), which the viewer's "Copy command line" uses
//! and a round-trip test in the CLI holds to the parser.

use super::settings::{Budget, Method, Preset, RenderSettings, SettingsError, time_budget};
use crate::scene::Scene;

/// What a render's settings are asked to be, each `None` taking the
/// default. The doc comments are the CLI's `--help`.
#[derive(Clone, Debug, Default, PartialEq, clap::Args)]
pub struct Overrides {
    /// Image width in pixels [default: the scene's, else 640].
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels [default: the scene's, else 480].
    #[arg(long)]
    pub height: Option<u32>,
    /// Random seed: the same seed gives the same image on any thread count [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Samples per pixel [default: 64 when --time is not given].
    #[arg(long, conflicts_with_all = ["time", "passes"])]
    pub spp: Option<u64>,
    /// Render for this many seconds of wall time instead of a fixed spp.
    #[arg(long, conflicts_with = "passes")]
    pub time: Option<f64>,
    /// pm, ptc: number of progressive passes (pt: samples per pixel), instead of --spp/--time.
    #[arg(long)]
    pub passes: Option<u64>,
    /// Most scattering events per path (pt) or per photon path (pm)
    /// [default: 63 for pt, 64 for pm photons].
    #[arg(long)]
    pub max_bounces: Option<u32>,
    /// Russian roulette starts after this many scattering events [default: 16].
    #[arg(long)]
    pub rr_start: Option<u32>,
    /// pm: photons the automatic global radius aims to gather [default: 60].
    #[arg(long)]
    pub k_global: Option<usize>,
    /// pm, ptc: photons the automatic caustic radius aims to gather [default: 40; ptc 4].
    #[arg(long)]
    pub k_caustic: Option<usize>,
    /// pm: global-map photon paths per pass [default: from the scene, see `info`].
    #[arg(long)]
    pub global_photons: Option<u64>,
    /// pm, ptc: caustic-map photon paths per pass [default: from the scene and,
    /// for ptc, the image size; 0 without specular surfaces].
    #[arg(long)]
    pub caustic_photons: Option<u64>,
    /// ptlc: light paths traced per pass for light-vertex connections
    /// [default: one per image pixel].
    #[arg(long)]
    pub light_paths: Option<u64>,
    /// pm: final-gather rays per camera sample [default: 8; preview 4].
    #[arg(long)]
    pub gather_rays: Option<u32>,
    /// pm: first-pass gather lookup radius in scene units [default: auto from photon density].
    #[arg(long)]
    pub global_radius: Option<f32>,
    /// pm, ptc: first-pass caustic lookup radius in scene units [default: auto].
    #[arg(long)]
    pub caustic_radius: Option<f32>,
    /// pm, ptc: radius shrink rate α of progressive photon mapping, in (0, 1) [default: 2/3].
    #[arg(long)]
    pub alpha: Option<f32>,
    /// pm: glossy surfaces with roughness below this are followed like
    /// mirrors (no photons stored, no density estimate); rougher ones count
    /// as diffuse [default: 0.1; ptc always 0].
    #[arg(long)]
    pub glossy_threshold: Option<f32>,
    /// pm: precompute irradiance at every N-th global photon for final
    /// gathering (Christensen); 0 = full radiance estimate per gather ray [default: 4].
    #[arg(long)]
    pub irradiance_stride: Option<u32>,
    /// First pass of a pass range (set from `--pass-range`, not a flag of its own).
    #[arg(skip)]
    pub first_pass: Option<u32>,
    /// Render until cancelled (an interactive viewer; not a flag).
    #[arg(skip)]
    pub unlimited: bool,
    /// Show the global photon map itself (the viewer's diagnostic view; not a flag).
    #[arg(skip)]
    pub visualize_global_map: bool,
    /// ptc: also trace the global map, for a viewer's photon views (not a flag).
    #[arg(skip)]
    pub global_map_for_display: bool,
}

impl Overrides {
    /// Only the image size overridden.
    pub fn size(width: u32, height: u32) -> Overrides {
        Overrides {
            width: Some(width),
            height: Some(height),
            ..Overrides::default()
        }
    }

    /// The flags that give these overrides back when parsed (those that
    /// are flags: not the first pass, an unlimited budget or the viewer's
    /// display switches). Floats print in Rust's shortest round-trip form.
    pub fn to_flags(&self) -> Vec<String> {
        let Overrides {
            width,
            height,
            seed,
            spp,
            time,
            passes,
            max_bounces,
            rr_start,
            k_global,
            k_caustic,
            global_photons,
            caustic_photons,
            light_paths,
            gather_rays,
            global_radius,
            caustic_radius,
            alpha,
            glossy_threshold,
            irradiance_stride,
            first_pass: _,
            unlimited: _,
            visualize_global_map: _,
            global_map_for_display: _,
        } = self;
        let mut out = Vec::new();
        let mut flag = |name: &str, value: Option<String>| {
            if let Some(v) = value {
                out.extend([format!("--{name}"), v]);
            }
        };
        flag("width", text(width));
        flag("height", text(height));
        flag("seed", text(seed));
        flag("spp", text(spp));
        flag("time", text(time));
        flag("passes", text(passes));
        flag("max-bounces", text(max_bounces));
        flag("rr-start", text(rr_start));
        flag("k-global", text(k_global));
        flag("k-caustic", text(k_caustic));
        flag("global-photons", text(global_photons));
        flag("caustic-photons", text(caustic_photons));
        flag("light-paths", text(light_paths));
        flag("gather-rays", text(gather_rays));
        flag("global-radius", text(global_radius));
        flag("caustic-radius", text(caustic_radius));
        flag("alpha", text(alpha));
        flag("glossy-threshold", text(glossy_threshold));
        flag("irradiance-stride", text(irradiance_stride));
        out
    }

    /// The budget these overrides ask for under `method` (passes are the
    /// photon methods' passes, the path tracer's samples).
    fn budget(&self, s: &RenderSettings) -> Result<Budget, SettingsError> {
        Ok(match (self.time, self.passes, self.spp) {
            _ if self.unlimited => Budget::Unlimited,
            (Some(t), _, _) => time_budget(t)?,
            (None, Some(n), _) => Budget::Samples(n.saturating_mul(s.spp_per_pass())),
            (None, None, Some(n)) => Budget::Samples(n),
            (None, None, None) => s.budget,
        })
    }

    /// Sets every override given on `s`.
    fn apply(&self, s: &mut RenderSettings) -> Result<(), SettingsError> {
        s.budget = self.budget(s)?;
        set(&mut s.seed, self.seed);
        set(&mut s.first_pass, self.first_pass);
        set(&mut s.path_tracer.max_bounces, self.max_bounces);
        set(&mut s.path_tracer.rr_start, self.rr_start);
        let pm = &mut s.photon_mapper;
        set(&mut pm.photons.max_bounces, self.max_bounces);
        set(&mut pm.photons.global_photons, self.global_photons);
        set(&mut pm.photons.caustic_photons, self.caustic_photons);
        set(&mut pm.photons.light_vertex_paths, self.light_paths);
        set(&mut pm.gather_rays, self.gather_rays);
        set(&mut pm.k_global, self.k_global);
        set(&mut pm.k_caustic, self.k_caustic);
        set(&mut pm.alpha, self.alpha);
        set(&mut pm.glossy_threshold, self.glossy_threshold);
        set(&mut pm.irradiance_stride, self.irradiance_stride);
        pm.global_radius = self.global_radius.or(pm.global_radius);
        pm.caustic_radius = self.caustic_radius.or(pm.caustic_radius);
        pm.visualize_global_map |= self.visualize_global_map;
        pm.global_map_for_display |= self.global_map_for_display;
        Ok(())
    }
}

fn text<T: std::fmt::Display>(value: &Option<T>) -> Option<String> {
    value.as_ref().map(T::to_string)
}

fn set<T>(field: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *field = v;
    }
}

impl RenderSettings {
    /// The settings `overrides` ask for on `scene` with `method` and
    /// `preset`, validated against the memory available now: the one way
    /// front ends make settings.
    pub fn resolve(
        scene: &Scene,
        method: Method,
        preset: Preset,
        overrides: &Overrides,
    ) -> Result<RenderSettings, SettingsError> {
        Self::resolve_within(scene, method, preset, overrides, crate::sysinfo::memory_available())
    }

    /// [`Self::resolve`] against `available` bytes of memory (`None`:
    /// unknown, not checked).
    pub fn resolve_within(
        scene: &Scene,
        method: Method,
        preset: Preset,
        overrides: &Overrides,
        available: Option<u64>,
    ) -> Result<RenderSettings, SettingsError> {
        let (w, h) = scene.default_image_size();
        let size = (overrides.width.unwrap_or(w), overrides.height.unwrap_or(h));
        let mut s = RenderSettings::defaults(scene, method, preset, size);
        overrides.apply(&mut s)?;
        s.constrain(scene);
        s.validate_within(available)?;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::default_scene;

    fn scene() -> Scene {
        Scene::build(default_scene::description())
    }

    #[test]
    fn no_overrides_resolve_to_the_preset() {
        let scene = scene();
        for method in Method::ALL {
            for preset in [Preset::Preview, Preset::Final] {
                let s = RenderSettings::resolve_within(&scene, method, preset, &Overrides::default(), None);
                assert_eq!(
                    s,
                    Ok(RenderSettings::preset(&scene, method, preset)),
                    "{method:?} {preset:?}"
                );
            }
        }
    }

    #[test]
    fn defaults_that_follow_the_image_size_follow_an_overridden_size() {
        let scene = scene();
        let at = |width, height| {
            let o = Overrides {
                width: Some(width),
                height: Some(height),
                ..Overrides::default()
            };
            RenderSettings::resolve_within(&scene, Method::Hybrid, Preset::Final, &o, None).unwrap()
        };
        let (small, big) = (at(320, 240), at(640, 480));
        if scene.caustics_possible() {
            assert_eq!(
                big.photon_mapper.photons.caustic_photons,
                4 * small.photon_mapper.photons.caustic_photons
            );
        }
        // An explicit count wins over the size's default.
        let o = Overrides {
            width: Some(640),
            caustic_photons: Some(1234),
            ..Overrides::default()
        };
        let s = RenderSettings::resolve_within(&scene, Method::Hybrid, Preset::Final, &o, None).unwrap();
        let expected = if scene.caustics_possible() { 1234 } else { 0 };
        assert_eq!(s.photon_mapper.photons.caustic_photons, expected);
    }

    #[test]
    fn the_methods_rules_hold_whatever_is_asked() {
        let scene = scene();
        let o = Overrides {
            global_photons: Some(5000),
            glossy_threshold: Some(0.5),
            ..Overrides::default()
        };
        let s = RenderSettings::resolve_within(&scene, Method::Hybrid, Preset::Final, &o, None).unwrap();
        assert_eq!(
            (s.photon_mapper.photons.global_photons, s.photon_mapper.glossy_threshold),
            (0, 0.0)
        );
        let shown = Overrides {
            global_map_for_display: true,
            ..o.clone()
        };
        let s = RenderSettings::resolve_within(&scene, Method::Hybrid, Preset::Final, &shown, None).unwrap();
        assert_eq!(s.photon_mapper.photons.global_photons, 5000);
        let s = RenderSettings::resolve_within(&scene, Method::PhotonMapper, Preset::Final, &o, None).unwrap();
        assert_eq!(s.photon_mapper.glossy_threshold, 0.5);
    }

    #[test]
    fn budgets_come_from_time_passes_or_samples() {
        let scene = scene();
        let budget = |o: Overrides| {
            RenderSettings::resolve_within(&scene, Method::PhotonMapper, Preset::Final, &o, None).map(|s| s.budget)
        };
        assert_eq!(budget(Overrides::default()), Ok(Budget::Samples(64)));
        let passes = Overrides {
            passes: Some(7),
            ..Overrides::default()
        };
        assert_eq!(budget(passes), Ok(Budget::Samples(7)));
        let unlimited = Overrides {
            unlimited: true,
            spp: Some(3),
            ..Overrides::default()
        };
        assert_eq!(budget(unlimited), Ok(Budget::Unlimited));
        let bad = Overrides {
            time: Some(-1.0),
            ..Overrides::default()
        };
        assert_eq!(budget(bad), Err(SettingsError::Time(-1.0)));
    }

    #[test]
    fn invalid_overrides_are_refused_by_the_one_validation() {
        let o = Overrides {
            alpha: Some(1.5),
            ..Overrides::default()
        };
        let e = RenderSettings::resolve_within(&scene(), Method::PhotonMapper, Preset::Final, &o, None);
        assert!(e.unwrap_err().to_string().contains("--alpha"));
    }
}
