//! The kit scenes render with no non-finite value caught by any of the
//! integrators' guards: the guards are for pathological input, and a change
//! that starts producing NaNs on ordinary scenes must fail here. Its own
//! test binary (own process), so no other test adds to the global count.
//! (The count exists in debug-assertion builds, which the test profile is.)

use photonmap::integrator::nonfinite_count;
use photonmap::scene::load_gltf;
use photonmap::{Budget, Method, RenderControl, RenderSettings, Scene, render};
use std::path::PathBuf;

#[test]
fn kit_scenes_trip_no_nonfinite_guard() {
    for name in [
        "cornell-glass.gltf",
        "sds.gltf",
        "point-caustic.gltf",
        "cornell-diffuse.gltf",
    ] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes").join(name);
        let scene = Scene::build(load_gltf(&path).expect("kit scene"));
        for (method, n) in [(Method::PathTracer, 4), (Method::Hybrid, 2), (Method::PhotonMapper, 2)] {
            let s = RenderSettings {
                width: 32,
                height: 24,
                seed: 9,
                budget: Budget::Samples(n),
                ..RenderSettings::for_scene(&scene, method)
            };
            let out = render(&scene, &s, &RenderControl::default()).expect("valid settings");
            assert!(out.film.image().pixels.iter().all(|p| p.is_finite()));
        }
        assert_eq!(nonfinite_count(), 0, "{name}: non-finite values were caught");
    }
}
