//! Photon tracing and radiance estimates: flux bookkeeping, map
//! classification, and an analytic radiance case for every filter.

use photonmap::Rgb;
use photonmap::estimate::{EstimateSettings, Filter, radiance_estimate};
use photonmap::glam::Vec3;
use photonmap::material::Material;
use photonmap::photon::{MapKind, PhotonMap, TraceSettings, trace_photons};
use photonmap::scene::{PunctualLight, SceneDescription, TriangleDesc};
use photonmap::spatial::KnnHeap;
use photonmap::{Scene, luminance};
use std::f32::consts::PI;
use std::path::Path;

fn diffuse(albedo: f32) -> Material {
    Material {
        name: "diffuse".into(),
        base_color: Rgb::splat(albedo),
        metallic: 0.0,
        specular: 0.0,
        double_sided: true,
        ..Material::default()
    }
}

fn quad(a: Vec3, b: Vec3, c: Vec3, d: Vec3, material: u32, instance: u32) -> [TriangleDesc; 2] {
    let t = |p: [Vec3; 3]| TriangleDesc {
        positions: p,
        material,
        instance,
        ..Default::default()
    };
    [t([a, b, c]), t([a, c, d])]
}

/// A closed unit cube of albedo `rho` with a small emitter quad under its
/// top face, facing down.
fn closed_box(rho: f32, le: f32) -> Scene {
    let mut tris = Vec::new();
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let faces = [
        [v(0., 0., 0.), v(1., 0., 0.), v(1., 0., 1.), v(0., 0., 1.)],
        [v(0., 1., 0.), v(0., 1., 1.), v(1., 1., 1.), v(1., 1., 0.)],
        [v(0., 0., 0.), v(0., 1., 0.), v(1., 1., 0.), v(1., 0., 0.)],
        [v(0., 0., 1.), v(1., 0., 1.), v(1., 1., 1.), v(0., 1., 1.)],
        [v(0., 0., 0.), v(0., 0., 1.), v(0., 1., 1.), v(0., 1., 0.)],
        [v(1., 0., 0.), v(1., 1., 0.), v(1., 1., 1.), v(1., 0., 1.)],
    ];
    for f in faces {
        tris.extend(quad(f[0], f[1], f[2], f[3], 0, 0));
    }
    // Emitter at y = 0.99, normal −y: (b−a)×(c−a) must point down.
    let y = 0.99;
    tris.extend(quad(
        v(0.4, y, 0.4),
        v(0.6, y, 0.4),
        v(0.6, y, 0.6),
        v(0.4, y, 0.6),
        1,
        1,
    ));
    let mut light = diffuse(0.0);
    light.emission = Rgb::new(le, 0.5 * le, 0.25 * le);
    Scene::build(SceneDescription {
        name: "closed box".into(),
        triangles: tris,
        materials: vec![diffuse(rho), light],
        ..Default::default()
    })
}

#[test]
fn direct_photon_flux_equals_emitted_power_and_never_grows() {
    let scene = closed_box(0.6, 10.0);
    let le = Rgb::new(10.0, 5.0, 2.5);
    let power = le * PI * 0.2 * 0.2;
    let out = trace_photons(
        &scene,
        MapKind::Global,
        &TraceSettings {
            emitted: 100_000,
            max_bounces: 64,
            seed: 1,
            glossy_threshold: 0.0,
        },
    );
    let rel = ((out.direct_flux - power) / power).abs().max_element();
    assert!(rel < 1e-3, "direct flux {:?} vs power {power:?}", out.direct_flux);
    assert_eq!(out.flux_increases, 0);
    // Every photon carries the same flux luminance at emission (equal-flux emission).
    let first = out.photons[0].payload.flux();
    assert!(
        out.photons
            .iter()
            .all(|p| luminance(p.payload.flux()) <= luminance(first) * 1.02)
    );
    // Total stored flux of a random walk in a closed box of albedo ρ whose only
    // other surface is the small black emitter: below Φ/(1−ρ), above Φ.
    let stored: Rgb = out.photons.iter().map(|p| p.payload.flux()).sum();
    let s = luminance(stored) / luminance(power);
    assert!(s > 1.5 && s < 1.0 / (1.0 - 0.6) * 1.02, "stored/emitted {s}");
    // No caustic map without specular surfaces, and no photon traced for it.
    let c = trace_photons(
        &scene,
        MapKind::Caustic,
        &TraceSettings {
            emitted: 10_000,
            max_bounces: 64,
            seed: 1,
            glossy_threshold: 0.0,
        },
    );
    assert!(c.photons.is_empty() && c.emitted == 0);
}

fn kit_scene(name: &str) -> Scene {
    photonmap::load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../tests/scenes/{name}.gltf")))
        .unwrap()
}

#[test]
fn caustic_map_classification_on_kit_scenes() {
    let diffuse = kit_scene("cornell-diffuse");
    assert!(diffuse.specular_bounds.is_empty());
    let c = trace_photons(
        &diffuse,
        MapKind::Caustic,
        &TraceSettings {
            emitted: 50_000,
            max_bounces: 64,
            seed: 1,
            glossy_threshold: 0.0,
        },
    );
    assert_eq!(
        (c.emitted, c.photons.len()),
        (0, 0),
        "cornell-diffuse must trace no caustic photon"
    );

    let glass = kit_scene("cornell-glass");
    assert_eq!(glass.specular_bounds.len(), 2);
    let n = 50_000;
    let c = trace_photons(
        &glass,
        MapKind::Caustic,
        &TraceSettings {
            emitted: n,
            max_bounces: 64,
            seed: 1,
            glossy_threshold: 0.0,
        },
    );
    // Aimed emission: nearly every photon hits a specular object first
    // (misses are discarded, never stored). The spheres are tessellated
    // inside their bounding spheres, so a few graze past.
    assert!(
        c.caustic_misses < n / 50,
        "{} of {n} caustic photons missed the specular objects",
        c.caustic_misses
    );
    assert!(
        c.photons.len() as u64 > n / 2,
        "only {} caustic photons stored",
        c.photons.len()
    );
    assert_eq!(c.flux_increases, 0);
    // Caustic photons land on diffuse surfaces: under the glass sphere the
    // floor (y ≈ 0) gets a focused spot.
    let under_glass = c
        .photons
        .iter()
        .filter(|p| p.position[1] < 0.01 && (p.position[0] - 0.55).abs() < 0.3 && (p.position[2] - 0.3).abs() < 0.3)
        .count();
    assert!(
        under_glass > c.photons.len() / 10,
        "{under_glass} photons in the caustic region"
    );

    let g = trace_photons(
        &glass,
        MapKind::Global,
        &TraceSettings {
            emitted: 20_000,
            max_bounces: 64,
            seed: 1,
            glossy_threshold: 0.0,
        },
    );
    assert_eq!(g.flux_increases, 0);
    assert!(g.photons.len() > 20_000);
}

#[test]
fn tracing_is_deterministic_across_thread_counts() {
    let scene = kit_scene("cornell-glass");
    let s = TraceSettings {
        emitted: 20_000,
        max_bounces: 64,
        seed: 5,
        glossy_threshold: 0.0,
    };
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| trace_photons(&scene, MapKind::Caustic, &s).photons)
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn radiance_estimate_matches_point_light_over_plane_for_every_filter() {
    // A 40×40 diffuse plane (ρ = 0.5) at y = 0 under a point light at height
    // 1: L = ρ/π · I cos θ / d².
    let h = 1.0f32;
    let intensity = 3.0f32;
    let s = 20.0;
    let tris = quad(
        Vec3::new(-s, 0.0, -s),
        Vec3::new(-s, 0.0, s),
        Vec3::new(s, 0.0, s),
        Vec3::new(s, 0.0, -s),
        0,
        0,
    )
    .to_vec();
    let scene = Scene::build(SceneDescription {
        triangles: tris,
        materials: vec![diffuse(0.5)],
        lights: vec![PunctualLight::Point {
            position: Vec3::new(0.0, h, 0.0),
            intensity: Rgb::splat(intensity),
        }],
        ..Default::default()
    });
    let out = trace_photons(
        &scene,
        MapKind::Global,
        &TraceSettings {
            emitted: 2_000_000,
            max_bounces: 0,
            seed: 3,
            glossy_threshold: 0.0,
        },
    );
    let map = PhotonMap::build(&out.photons, out.emitted);
    let mut heap = KnnHeap::new(1);
    // Tolerance: with k = 400, a box estimate has relative noise ≈ 1/√k = 5%
    // per point; cone and Epanechnikov weights raise it to ≈ 6–7%. The mean
    // over 16 points has ≈ 1.7% noise, plus the bias of E curving over the
    // disc (r ≈ 0.06 here: < 1%). So: each point within 25% (≈ 4σ), the
    // mean relative error within 4%.
    for filter in [Filter::Box, Filter::Cone { k: 1.1 }, Filter::Epanechnikov] {
        let settings = EstimateSettings {
            k: 400,
            max_radius: 0.5,
            filter,
            min_normal_cos: 0.7,
        };
        let mut errs = Vec::new();
        for i in 0..16 {
            let (x, z) = ((i % 4) as f32 * 0.25 - 0.4, (i / 4) as f32 * 0.25 - 0.35);
            let p = Vec3::new(x, 0.0, z);
            let d2 = x * x + z * z + h * h;
            let want = 0.5 / PI * intensity * (h / d2.sqrt()) / d2;
            let e = radiance_estimate(&map, p, Vec3::Y, |_| Rgb::splat(0.5 / PI), &settings, &mut heap);
            let rel = (e.radiance.x - want) / want;
            assert!(rel.abs() < 0.25, "{filter:?} at {p:?}: {} vs {want}", e.radiance.x);
            errs.push(rel);
        }
        let mean = errs.iter().sum::<f32>() / errs.len() as f32;
        assert!(mean.abs() < 0.04, "{filter:?}: mean relative error {mean}");
        // Photons from below the surface are rejected: the back side sees nothing.
        let e = radiance_estimate(&map, Vec3::ZERO, -Vec3::Y, |_| Rgb::ONE, &settings, &mut heap);
        assert_eq!(e.radiance, Rgb::ZERO);
    }
    // Fewer than 5 photons: zero.
    let tiny = PhotonMap::build(&out.photons[..3], out.emitted);
    let e = radiance_estimate(
        &tiny,
        Vec3::ZERO,
        Vec3::Y,
        |_| Rgb::ONE,
        &EstimateSettings::default(),
        &mut heap,
    );
    assert_eq!(e.radiance, Rgb::ZERO);
}

#[test]
fn glossy_below_threshold_is_specular_for_photons() {
    // A smooth-ish metal plane (roughness 0.05) under a point light.
    let s = 5.0;
    let tris = quad(
        Vec3::new(-s, 0.0, -s),
        Vec3::new(-s, 0.0, s),
        Vec3::new(s, 0.0, s),
        Vec3::new(s, 0.0, -s),
        0,
        0,
    )
    .to_vec();
    let metal = Material {
        base_color: Rgb::splat(0.9),
        metallic: 1.0,
        roughness: 0.05,
        double_sided: true,
        ..Material::default()
    };
    let scene = Scene::build(SceneDescription {
        triangles: tris,
        materials: vec![metal],
        lights: vec![PunctualLight::Point {
            position: Vec3::new(0.0, 1.0, 0.0),
            intensity: Rgb::ONE,
        }],
        ..Default::default()
    });
    let trace = |glossy_threshold| {
        trace_photons(
            &scene,
            MapKind::Global,
            &TraceSettings {
                emitted: 10_000,
                max_bounces: 8,
                seed: 1,
                glossy_threshold,
            },
        )
        .photons
        .len()
    };
    assert!(
        trace(0.0) > 4_000,
        "rough enough to store photons when the threshold is 0"
    );
    assert_eq!(
        trace(0.1),
        0,
        "below the threshold the plane is specular: nothing stored"
    );
}
