//! End-to-end: the path tracer against Mitsuba 3 references.
//!
//! Renders at 80×60 and compares with the 320×240 reference box-filtered
//! down by 4 (a box-filtered image downsampled by block averaging is the
//! box-filtered image at the coarser resolution, so no bias is introduced).
//!
//! Tolerance: an unbiased renderer's relMSE is variance, falling as 1/spp.
//! One 80×60 pixel at N spp covers 16 reference pixels, so it has the noise
//! of a 320×240 render at N/16 spp averaged over 16 pixels: expected relMSE
//! ≈ relMSE_mitsuba(N/16 spp at 320×240) / 16. We allow 1.5× that (plus the
//! reference's own noise), which a correct renderer passes with near
//! certainty over 14 400 pixel-channels, and a biased one (wrong BSDF,
//! light units, missed emitter side…) fails. On failure the render, the
//! reference and a difference image are written to `target/render_tests/`.

use photonmap::{Budget, Image, RenderControl, RenderSettings};
use std::path::{Path, PathBuf};

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

fn evidence_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/render_tests")
}

/// Mitsuba `path` relMSE at 16 spp, 320×240, from `mitsuba_path_curves.csv`.
fn mitsuba_relmse_16spp(scene: &str) -> f64 {
    let csv = std::fs::read_to_string(scenes().join("mitsuba_path_curves.csv")).unwrap();
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .find(|f| f[0] == scene && f[1] == "path" && f[2] == "16")
        .map(|f| f[4].parse().unwrap())
        .unwrap()
}

fn check_scene(name: &str, spp: u64, reference_floor: f64) {
    let scene = photonmap::load_scene(&scenes().join(format!("{name}.gltf"))).unwrap();
    let settings = RenderSettings {
        width: 80,
        height: 60,
        seed: 1,
        budget: Budget::Samples(spp),
        ..RenderSettings::for_scene(&scene, photonmap::Method::PathTracer)
    };
    let image = photonmap::render(&scene, &settings, &RenderControl::default())
        .expect("valid settings")
        .film
        .image();
    let reference = photonmap::image_io::read_image(&scenes().join(format!("{name}.ref.exr")))
        .unwrap()
        .downsample(4);
    let m = photonmap::metrics::compare(&image, &reference);
    // N spp at 80×60 ≈ N/16 spp per 320×240 pixel, averaged over 16 pixels.
    let expected = mitsuba_relmse_16spp(name) * (16.0 / (spp as f64 / 16.0)) / 16.0;
    let tolerance = 1.5 * expected + reference_floor / 16.0;
    let (mean, ref_mean) = (image.mean(), reference.mean());
    let mean_err = ((mean - ref_mean) / ref_mean).abs().max_element();
    eprintln!(
        "{name}: relMSE {:.3e} (expected {expected:.3e}, tolerance {tolerance:.3e}), mean off by {:.3}%",
        m.relmse,
        100.0 * mean_err
    );
    let ok = m.relmse <= tolerance && mean_err < 0.01 && image.pixels.iter().all(|p| p.is_finite());
    if !ok {
        let dir = evidence_dir();
        std::fs::create_dir_all(&dir).unwrap();
        let mut diff = Image::new(image.width, image.height);
        for (d, (a, b)) in diff.pixels.iter_mut().zip(image.pixels.iter().zip(&reference.pixels)) {
            *d = (*a - *b).abs() * 4.0;
        }
        for (suffix, img) in [("actual", &image), ("reference", &reference), ("diff", &diff)] {
            photonmap::image_io::write_image(&dir.join(format!("{name}.{suffix}.png")), img, 0.0).unwrap();
        }
    }
    assert!(
        ok,
        "{name}: relMSE {:.3e} (tolerance {tolerance:.3e}, expected {expected:.3e}); mean {mean:?} vs reference {ref_mean:?} ({:.2}% off); evidence in {}",
        m.relmse,
        100.0 * mean_err,
        evidence_dir().display()
    );
}

#[test]
fn cornell_diffuse_matches_mitsuba() {
    check_scene("cornell-diffuse", 256, 1.12e-4);
}

#[test]
fn cornell_glass_matches_mitsuba() {
    check_scene("cornell-glass", 256, 3.23e-4);
}

#[test]
fn sds_matches_mitsuba() {
    check_scene("sds", 256, 2.59e-4);
}

/// The bench's error curve for the path tracer falls at least as 1/samples
/// (slope −1 on log–log axes, Monte Carlo's rate) well above the reference
/// floor; the camera samples' scrambled Sobol points (`rng.rs`) may make it
/// steeper (−1.15 measured from 4 to 64 spp), never shallower. Measured against
/// samples, not seconds, so the test does not depend on machine speed; the
/// bench's time axis is proportional to samples for a fixed scene.
#[test]
fn path_tracer_error_falls_as_one_over_samples() {
    let scene = scenes().join("cornell-diffuse.gltf");
    let reference = photonmap::image_io::read_image(&scenes().join("cornell-diffuse.ref.exr"))
        .unwrap()
        .downsample(4);
    let points: Vec<(f64, f64)> = [4u64, 16, 64]
        .iter()
        .map(|&spp| {
            let run = photonmap::benchmark::timed_run(
                &scene,
                &reference,
                photonmap::Method::PathTracer,
                Budget::Samples(spp),
                1,
            )
            .unwrap();
            assert_eq!(run.samples_or_photons, spp);
            (spp as f64, run.error.relmse)
        })
        .collect();
    let slope = photonmap::benchmark::log_log_slope(&points).unwrap();
    eprintln!("relMSE vs spp: {points:?}, slope {slope:.3}");
    assert!((-1.5..=-0.9).contains(&slope), "slope {slope}");
}

/// The default method (ptc) keeps every kit scene's image mean within
/// 0.5 % of the reference's, per channel, after 30 s at the scene's own
/// size: its unbiased part must not drift, and its merged caustics (a
/// shrinking-radius estimate) must already be close. Two minutes of
/// rendering, so not in CI: `cargo test -p render_tests --test reference
/// -- --ignored`.
#[test]
#[ignore = "renders 4 × 30 s"]
fn default_method_keeps_the_reference_mean_at_30_seconds() {
    let mut bad = Vec::new();
    for name in ["cornell-glass", "sds", "point-caustic", "cornell-diffuse"] {
        let scene = photonmap::load_scene(&scenes().join(format!("{name}.gltf"))).unwrap();
        let settings = RenderSettings {
            budget: Budget::Time(std::time::Duration::from_secs(30)),
            ..RenderSettings::for_scene(&scene, photonmap::Method::Hybrid)
        };
        let image = photonmap::render(&scene, &settings, &RenderControl::default())
            .expect("valid settings")
            .film
            .image();
        let reference = photonmap::image_io::read_image(&scenes().join(format!("{name}.ref.exr"))).unwrap();
        let (mean, ref_mean) = (image.mean(), reference.mean());
        let err = ((mean - ref_mean) / ref_mean).abs().max_element();
        eprintln!("{name}: mean {mean:?} vs reference {ref_mean:?}: {:.3} %", err * 100.0);
        if err > 0.005 {
            bad.push(format!("{name}: {:.3} % off", err * 100.0));
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
