//! Same seed → bit-identical image, whatever the thread count or pass split.

use photonmap::integrator::{Overrides, Preset};
use photonmap::{Budget, Method, RenderControl, RenderSettings, Scene};

fn render_with_threads(scene: &Scene, method: Method, threads: usize, budget: Budget, seed: u64) -> photonmap::Image {
    let mut settings = RenderSettings {
        seed,
        budget,
        ..RenderSettings::resolve_within(scene, method, Preset::Final, &Overrides::size(64, 48), None).expect("valid")
    };
    settings.photon_mapper.photons.global_photons = settings.photon_mapper.photons.global_photons.min(20_000);
    settings.photon_mapper.photons.caustic_photons = settings.photon_mapper.photons.caustic_photons.min(20_000);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| photonmap::render(scene, &settings, &RenderControl::default()))
        .expect("valid settings")
        .film
        .image()
}

#[test]
fn same_seed_same_image_on_one_and_two_threads() {
    let scene = Scene::build(photonmap::scene::default_scene::description());
    let methods = [
        (Method::PathTracer, 8),
        (Method::Hybrid, 4),
        (Method::PhotonMapper, 2),
        (Method::Vcm, 2),
    ];
    for (method, n) in methods {
        let a = render_with_threads(&scene, method, 1, Budget::Samples(n), 7);
        let b = render_with_threads(&scene, method, 2, Budget::Samples(n), 7);
        assert!(
            a.pixels
                .iter()
                .zip(&b.pixels)
                .all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits)),
            "{method:?}"
        );
        // A different seed gives a different image (the test can fail).
        let c = render_with_threads(&scene, method, 2, Budget::Samples(n), 8);
        assert_ne!(a, c, "{method:?}");
        assert!(a.pixels.iter().all(|p| p.is_finite()), "{method:?}");
    }
}

#[test]
fn cancelled_render_keeps_finished_passes_only() {
    let scene = Scene::build(photonmap::scene::default_scene::description());
    let control = RenderControl::default();
    control.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
    let settings = RenderSettings {
        width: 16,
        height: 16,
        budget: Budget::Samples(4),
        ..RenderSettings::for_scene(&scene, Method::PathTracer)
    };
    let out = photonmap::render(&scene, &settings, &control).expect("valid settings");
    assert!(out.cancelled);
    assert_eq!(out.film.samples_per_pixel(), 0);
}
