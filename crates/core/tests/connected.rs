//! ptlc (`Method::Connected`): light-vertex connections leave the path
//! tracer's expectation alone — its image mean is the Mitsuba reference's
//! with an area light (three techniques a path) and with a point light in
//! a lamp shade — and its components sum to its image.

mod common;

use common::mean_error;
use photonmap::integrator::{Overrides, Preset};
use photonmap::{Image, Method, RenderControl, RenderSettings, Scene};

/// A scene of tests/scenes and its full-size reference.
fn scene(name: &str) -> (Scene, Image) {
    common::kit(name, 1)
}

fn render(scene: &Scene, method: Method, samples: u64) -> photonmap::RenderOutput {
    let o = Overrides {
        spp: Some(samples),
        ..Overrides::size(64, 48)
    };
    let s = RenderSettings::resolve_within(scene, method, Preset::Final, &o, None).expect("valid settings");
    photonmap::render(scene, &s, &RenderControl::default()).expect("valid settings")
}

#[test]
fn connections_keep_the_path_tracers_mean() {
    for name in ["cornell-diffuse", "lamp-shade"] {
        let (scene, reference) = scene(name);
        let out = render(&scene, Method::Connected, 256);
        let ptlc = out.film.image();
        // The image mean at 256 spp carries ≈ 0.2 % of noise on
        // cornell-diffuse, ≈ 0.5 % on the lamp shade (pt's own was +1.1 %
        // there: fireflies).
        assert!(
            mean_error(&ptlc, &reference) < 0.015,
            "{name}: ptlc {:?} vs reference {:?}",
            ptlc.mean(),
            reference.mean()
        );
        let sum: f64 = out.components.unwrap().iter().map(|(_, f)| f.image().mean().x).sum();
        assert!(
            (sum - ptlc.mean().x).abs() < 1e-5 * ptlc.mean().x,
            "{name}: {sum} vs {}",
            ptlc.mean().x
        );
    }
}
