//! Issue 14's scale acceptance: a generated scene of ≥ 1 M triangles with
//! every material feature (normal map with a texture transform, alpha
//! mask, vertex colours, absorbing glass, instancing, environment light)
//! loads through the glTF loader, and renders at 1920×1080 with the path
//! tracer and the photon mapper without a NaN, their image means within
//! 1 % and their 60-pixel tiles within noise of each other at equal samples
//! (docs/assets.md, "pt against pm"). Heavy (minutes on 2 cores, ~1 GB): ignored in CI,
//! `cargo test --release -p render_tests --test scale -- --ignored`.

use photonmap::integrator::{Overrides, Preset};
use photonmap::metrics::compare;
use photonmap::scene::{EnvironmentChoice, light_scene, load_gltf};
use photonmap::{Budget, Image, Method, RenderControl, RenderSettings, Scene, render};
use render_tests::big_scene;

fn render_at(scene: &Scene, method: Method, spp: u64, seed: u64) -> Image {
    let s = RenderSettings {
        seed,
        budget: Budget::Samples(spp),
        ..RenderSettings::resolve_within(scene, method, Preset::Final, &Overrides::size(1920, 1080), None)
            .expect("valid")
    };
    let img = render(scene, &s, &RenderControl::default())
        .expect("valid settings")
        .film
        .image();
    assert!(
        img.pixels.iter().all(|p| p.is_finite() && p.min_element() >= 0.0),
        "{method:?}: a non-finite or negative pixel"
    );
    img
}

#[test]
#[ignore = "heavy: 1 M triangles at 1920x1080"]
fn a_million_triangles_with_every_feature_render_at_1080p_with_pt_and_pm() {
    let dir = std::env::temp_dir().join(format!("photonmap-scale-{}", std::process::id()));
    let written = big_scene::write(&dir, 710).unwrap();
    assert!(written.triangles >= 1_000_000, "{} triangles", written.triangles);
    let mut desc = load_gltf(&written.gltf).unwrap();
    let sky = EnvironmentChoice::Map {
        path: written.sky.clone(),
        strength: 1.0,
        rotation_deg: 0.0,
    };
    light_scene(&mut desc, &sky).unwrap();
    let scene = Scene::build(desc);
    assert_eq!(scene.stats.triangles as u64, written.triangles, "{:?}", scene.warnings);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let spp = 4;
    let pt = render_at(&scene, Method::PathTracer, spp, 1);
    let pt_again = render_at(&scene, Method::PathTracer, spp, 3);
    let pm = render_at(&scene, Method::PhotonMapper, spp, 2);
    let pm_again = render_at(&scene, Method::PhotonMapper, spp, 4);
    let (m_pt, m_pm) = (pt.mean(), pm.mean());
    let worst = ((m_pm - m_pt).abs() / m_pt.max(photonmap::glam::DVec3::splat(1e-6))).max_element();
    // Within noise, tile by tile: two renders of one estimator differ by
    // twice its noise, so pm against pt should differ by the mean of the
    // two self-differences (pm's noise plus pt's). A bias (pm's radius on
    // the small pebbles, a blurred caustic) adds to pm against pt alone.
    let tile = |a: &Image, b: &Image| compare(&a.downsample(60), &b.downsample(60)).relmse;
    let (pm_pt, pt_pt, pm_pm) = (tile(&pm, &pt), tile(&pt_again, &pt), tile(&pm_again, &pm));
    let noise = (pt_pt + pm_pm) / 2.0;
    eprintln!(
        "image means pt {m_pt:.4?} pm {m_pm:.4?} (worst channel {worst:.2e}); 60-pixel tiles relMSE pm-pt {pm_pt:.3e}, \
         pt-pt {pt_pt:.3e}, pm-pm {pm_pm:.3e}: pm-pt over noise alone {:.2}",
        pm_pt / noise
    );
    // Means 0.16 % apart (0.68 % and 2.1 % with earlier estimators).
    assert!(worst < 0.01, "image means {m_pm:?} (pm) and {m_pt:?} (pt)");
    // Within noise: 1.00× since photon estimates weigh by the
    // shading normal's cosine). The seeds are fixed and the images do not
    // depend on the thread count, so the ratio is deterministic; the
    // bound is what noise of the ratio itself allows (576 tiles), and it
    // fails the earlier estimators: 1.41× (short gather rays alone),
    // 1.73× (discs that cross edges), ≈ 40× (the first estimator).
    assert!(
        pm_pt < 1.25 * noise,
        "tiles: pm against pt {pm_pt:.3e}, noise alone {noise:.3e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
