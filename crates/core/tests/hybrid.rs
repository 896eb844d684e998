//! Path tracing with the caustic map (`Method::Hybrid`): with no caustic
//! paths to take over, or with merging turned off, it is the path tracer;
//! with merging its MIS weights of the two techniques of a caustic path sum
//! to one and its image keeps the reference's brightness.

mod common;

use common::mean_error;
use photonmap::integrator::{Overrides, Preset};
use photonmap::{Image, Method, RenderControl, RenderSettings, Scene};

/// The kit scene and its reference at this file's render size.
fn kit(name: &str) -> (Scene, Image) {
    common::kit(name, 5)
}

fn render(scene: &Scene, method: Method, samples: u64) -> photonmap::RenderOutput {
    render_with(scene, method, samples, 20_000)
}

fn render_with(scene: &Scene, method: Method, samples: u64, caustic_photons: u64) -> photonmap::RenderOutput {
    let o = Overrides {
        spp: Some(samples),
        caustic_photons: Some(caustic_photons),
        ..Overrides::size(64, 48)
    };
    let s = RenderSettings::resolve_within(scene, method, Preset::Final, &o, None).expect("valid settings");
    photonmap::render(scene, &s, &RenderControl::default()).expect("valid settings")
}

#[test]
fn without_caustic_paths_it_is_the_path_tracer() {
    // No specular surface: no caustic map, every path is the path tracer's.
    let (scene, reference) = kit("cornell-diffuse");
    let ptc = render(&scene, Method::Hybrid, 256);
    assert_eq!(ptc.pm_stats.as_ref().unwrap().photons_caustic, 0);
    let pt = render(&scene, Method::PathTracer, 256);
    let (a, b) = (ptc.film.image(), pt.film.image());
    // The image mean at 256 spp has ≈0.2% noise (measured: ptc +0.13%, pt
    // −0.18% from the reference); 0.5% is the bound.
    assert!(mean_error(&a, &b) < 0.005, "ptc {:?} vs pt {:?}", a.mean(), b.mean());
    assert!(
        mean_error(&a, &reference) < 0.01,
        "ptc {:?} vs ref {:?}",
        a.mean(),
        reference.mean()
    );
    // The components sum to the image.
    let sum: f64 = ptc.components.unwrap().iter().map(|(_, f)| f.image().mean().x).sum();
    assert!((sum - a.mean().x).abs() < 1e-5 * a.mean().x, "{sum} vs {}", a.mean().x);
}

#[test]
fn caustic_scenes_keep_the_references_brightness() {
    for name in ["cornell-glass", "sds"] {
        let (scene, reference) = kit(name);
        let out = render(&scene, Method::Hybrid, 48);
        let ptc = out.film.image();
        // The components (merged caustics included) sum to the image.
        let sum: f64 = out.components.unwrap().iter().map(|(_, f)| f.image().mean().x).sum();
        assert!(
            (sum - ptc.mean().x).abs() < 1e-5 * ptc.mean().x,
            "{name}: {sum} vs {}",
            ptc.mean().x
        );
        let err = mean_error(&ptc, &reference);
        assert!(
            err < 0.02,
            "{name}: ptc mean {:?} vs reference {:?}",
            ptc.mean(),
            reference.mean()
        );
    }
}

#[test]
fn with_merging_off_it_is_the_path_tracer_pixel_for_pixel() {
    // No caustic photons: every caustic path is the path tracer's (weight
    // 1), and ptc draws the path tracer's random numbers in the same order.
    let (scene, _) = kit("cornell-glass");
    let ptc = render_with(&scene, Method::Hybrid, 8, 0).film.image();
    let pt = render(&scene, Method::PathTracer, 8).film.image();
    for (i, (a, b)) in ptc.pixels.iter().zip(&pt.pixels).enumerate() {
        // Only the order of the additions differs (per component, then summed).
        assert!(
            (*a - *b).abs().max_element() <= 1e-4 * b.max_element().max(1e-3),
            "pixel {i}: ptc {a:?} vs pt {b:?}"
        );
    }
}
