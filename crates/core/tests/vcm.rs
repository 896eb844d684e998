//! vcm (`Method::Vcm`): connections and merging with MIS keep the image
//! mean the Mitsuba reference's — with an area light, with a point light
//! in a lamp shade (where merging and connections carry most of the
//! light), with light through a door — and its components sum to its
//! image.

mod common;

use photonmap::integrator::{Overrides, Preset};
use photonmap::{Image, Method, RenderControl, RenderSettings, Scene};

/// A scene of tests/scenes and its full-size reference.
fn scene(name: &str) -> (Scene, Image) {
    common::kit(name, 1)
}

#[test]
fn vcm_keeps_the_references_mean_and_its_components_sum_to_the_image() {
    for name in ["cornell-diffuse", "lamp-shade", "door"] {
        let (scene, reference) = scene(name);
        // More light paths than this small image's pixels: the merging
        // radius (and its kernel's bias) of a 160×120 render.
        let o = Overrides {
            spp: Some(64),
            light_paths: Some(19_200),
            ..Overrides::size(64, 48)
        };
        let s = RenderSettings::resolve_within(&scene, Method::Vcm, Preset::Final, &o, None).expect("valid settings");
        let out = photonmap::render(&scene, &s, &RenderControl::default()).expect("valid settings");
        let image = out.film.image();
        let (m, r) = (image.mean(), reference.mean());
        let error = common::mean_error(&image, &reference);
        // Measured: cornell-diffuse 0.05 %, lamp-shade 1.1 % (its bright
        // patch: the kernel's bias and fireflies' noise; pt's own mean is
        // 1.1 % off there at 256 spp), door 0.15 %.
        assert!(error < 0.02, "{name}: vcm {m:?} vs reference {r:?}");
        let sum: f64 = out.components.unwrap().iter().map(|(_, f)| f.image().mean().x).sum();
        assert!((sum - m.x).abs() < 1e-5 * m.x, "{name}: {sum} vs {}", m.x);
    }
}
