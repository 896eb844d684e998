//! The photon mapper end to end on small images: components add up to the
//! beauty image, results are deterministic, and the kit scenes come out
//! with the reference's brightness and a small error.

mod common;

use photonmap::integrator::{Component, PhotonMapperSettings};
use photonmap::{Budget, Image, Method, RenderControl, RenderOutput, RenderSettings, Scene};

fn render_pm(
    scene: &Scene,
    pm: PhotonMapperSettings,
    (w, h): (u32, u32),
    passes: u64,
    seed: u64,
    threads: usize,
) -> RenderOutput {
    let settings = RenderSettings {
        width: w,
        height: h,
        seed,
        budget: Budget::Samples(passes),
        photon_mapper: pm,
        ..RenderSettings::for_scene(scene, Method::PhotonMapper)
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| photonmap::render(scene, &settings, &RenderControl::default()))
        .expect("valid settings")
}

/// The kit scene and its reference at this file's render size.
fn kit(name: &str) -> (Scene, Image) {
    common::kit(name, 4)
}

#[test]
fn components_sum_to_beauty_and_render_is_deterministic() {
    let scene = Scene::build(photonmap::scene::default_scene::description());
    let mut s = PhotonMapperSettings::for_scene(&scene);
    s.photons.global_photons = 20_000;
    s.photons.caustic_photons = 40_000;
    let out = render_pm(&scene, s, (48, 36), 2, 3, 2);
    let c = out.components.as_ref().unwrap();
    let beauty = out.film.image();
    let parts: Vec<_> = c.iter().map(|(_, f)| f.image()).collect();
    assert_eq!(parts.len(), Component::ALL.len());
    for i in 0..beauty.pixels.len() {
        let sum: photonmap::Rgb = parts.iter().map(|p| p.pixels[i]).sum();
        let b = beauty.pixels[i];
        assert!(
            (sum - b).abs().max_element() <= 1e-5 * b.max_element().max(1e-3),
            "pixel {i}: {sum:?} vs {b:?}"
        );
    }
    // Every component contributes somewhere in this scene.
    for p in &parts {
        assert!(p.mean().max_element() > 0.0);
    }
    assert!(beauty.pixels.iter().all(|p| p.is_finite()));
    // Same seed, one or two threads: bit-identical.
    let again = render_pm(&scene, s, (48, 36), 2, 3, 1).film.image();
    assert_eq!(again, beauty);
}

/// The photon mapper is biased (it converges as the radius shrinks), so the
/// tolerances are measured ones with a margin: at 80×60 and 8 passes the
/// mean brightness is within 2% of the reference on every channel (energy
/// bookkeeping of the whole pipeline), and relMSE stays below the bound
/// given per scene (≈2× what it measures, far below the 1e-1 a missing or
/// doubled component gives).
fn check(name: &str, passes: u64, max_relmse: f64) {
    let (scene, reference) = kit(name);
    let out = render_pm(&scene, PhotonMapperSettings::for_scene(&scene), (80, 60), passes, 1, 2);
    let image = out.film.image();
    let m = photonmap::metrics::compare(&image, &reference);
    let (a, b) = (image.mean(), reference.mean());
    let off = common::mean_error(&image, &reference);
    eprintln!(
        "{name}: pm relMSE {:.3e} (bound {max_relmse:.1e}), mean off {:.2}%",
        m.relmse,
        100.0 * off
    );
    assert!(off < 0.02, "{name}: mean {a:?} vs reference {b:?}");
    assert!(m.relmse < max_relmse, "{name}: relMSE {}", m.relmse);
}

#[test]
fn pm_matches_cornell_glass() {
    check("cornell-glass", 8, 4e-2);
}

#[test]
fn pm_matches_point_caustic() {
    check("point-caustic", 8, 1.2e-2);
}

#[test]
fn no_final_gathering_without_indirect_light() {
    use photonmap::Rgb;
    use photonmap::glam::Vec3;
    use photonmap::material::Material;
    use photonmap::scene::{Camera, PunctualLight, SceneDescription, TriangleDesc};
    // One diffuse plane under a point light: light bounces off and leaves.
    let s = 5.0;
    let (a, b, c, d) = (
        Vec3::new(-s, 0.0, -s),
        Vec3::new(-s, 0.0, s),
        Vec3::new(s, 0.0, s),
        Vec3::new(s, 0.0, -s),
    );
    let tri = |p: [Vec3; 3]| TriangleDesc {
        positions: p,
        material: 0,
        instance: 0,
        ..Default::default()
    };
    let scene = Scene::build(SceneDescription {
        triangles: vec![tri([a, b, c]), tri([a, c, d])],
        materials: vec![Material {
            base_color: Rgb::splat(0.5),
            metallic: 0.0,
            specular: 0.0,
            ..Material::default()
        }],
        lights: vec![PunctualLight::Point {
            position: Vec3::new(0.0, 1.0, 0.0),
            intensity: Rgb::ONE,
        }],
        camera: Some(Camera::look_at(Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO, Vec3::Y, 0.8)),
        ..Default::default()
    });
    let out = render_pm(&scene, PhotonMapperSettings::for_scene(&scene), (32, 24), 2, 1, 2);
    let st = out.pm_stats.unwrap();
    assert!(st.gathering_skipped && st.caustics_skipped);
    let c = out.components.unwrap();
    assert_eq!(c.get(Component::Indirect).image().mean().max_element(), 0.0);
    assert!(c.get(Component::Direct).image().mean().max_element() > 0.0);
    // The Cornell box has indirect light: gathering stays on.
    let (glass, _) = kit("cornell-diffuse");
    let mut small = PhotonMapperSettings::for_scene(&glass);
    small.photons.global_photons = 20_000;
    let out = render_pm(&glass, small, (16, 12), 1, 1, 2);
    assert!(!out.pm_stats.unwrap().gathering_skipped);
}
