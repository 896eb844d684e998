//! Numerical robustness: the same image at any scale and position, energy
//! conservation in closed scenes, degenerate geometry and scenes, and
//! random scenes — never a NaN, never a panic. Heavier variants are
//! `#[ignore]`d (see docs/robustness.md).

use photonmap::glam::{Vec2, Vec3, vec3};
use photonmap::integrator::{Overrides, PhotonMapperSettings, Preset};
use photonmap::material::Material;
use photonmap::metrics::compare;
use photonmap::scene::{Camera, PunctualLight, SceneDescription, TriangleDesc, load_gltf};
use photonmap::{Image, Method, RenderControl, RenderSettings, Rgb, Scene, render};
use std::path::PathBuf;

fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes").join(name)
}

/// `method`'s final settings at `size`, `budget` samples, with at most 40 000
/// photon paths a map per pass, resolved as the CLI resolves its flags.
fn settings(scene: &Scene, method: Method, size: (u32, u32), budget: u64, seed: u64) -> RenderSettings {
    let photons = PhotonMapperSettings::for_scene(scene).photons;
    let o = Overrides {
        seed: Some(seed),
        spp: Some(budget),
        global_photons: Some(photons.global_photons.min(40_000)),
        caustic_photons: Some(photons.caustic_photons.min(40_000)),
        ..Overrides::size(size.0, size.1)
    };
    RenderSettings::resolve_within(scene, method, Preset::Final, &o, None).expect("valid settings")
}

fn render_image(scene: &Scene, s: &RenderSettings) -> Image {
    let out = render(scene, s, &RenderControl::default()).expect("valid settings");
    let img = out.film.image();
    assert!(
        img.pixels.iter().all(|p| p.is_finite() && p.min_element() >= 0.0),
        "non-finite or negative pixel in {}",
        scene.name
    );
    img
}

/// The description with every position mapped by `p·s + t` (camera and
/// punctual lights too; light intensities unchanged, so area-lit images
/// must not change).
fn transformed(desc: &SceneDescription, s: f32, t: Vec3) -> SceneDescription {
    let mut d = desc.clone();
    for p in d.world_meshes.iter_mut().flat_map(|m| m.positions.iter_mut()) {
        *p = *p * s + t;
    }
    for tri in &mut d.triangles {
        tri.positions = tri.positions.map(|p| p * s + t);
    }
    if let Some(c) = &mut d.camera {
        c.position = c.position * s + t;
    }
    for p in d.lights.iter_mut().filter_map(PunctualLight::position_mut) {
        *p = *p * s + t;
    }
    d
}

/// Renders cornell-glass transformed by each `(scale, offset)` and returns
/// the cases whose image differs from the original's by more than the
/// noise of two independent renders (or whose mean moved by 5 %).
fn scale_failures(cases: &[(f32, Vec3)]) -> Vec<String> {
    let desc = load_gltf(&scene_path("cornell-glass.gltf")).expect("kit scene");
    let size = (40, 30);
    let mut failures = Vec::new();
    for (method, budget) in [(Method::PathTracer, 16), (Method::PhotonMapper, 2)] {
        let base_scene = Scene::build(desc.clone());
        let base = render_image(&base_scene, &settings(&base_scene, method, size, budget, 1));
        let other_seed = render_image(&base_scene, &settings(&base_scene, method, size, budget, 2));
        let noise = compare(&other_seed, &base).relmse;
        for &(s, t) in cases {
            let scene = Scene::build(transformed(&desc, s, t));
            let img = render_image(&scene, &settings(&scene, method, size, budget, 1));
            let e = compare(&img, &base).relmse;
            let mean_ratio = img.mean().element_sum() / base.mean().element_sum();
            let line = format!(
                "{method:?} scale {s:e} offset {t}: relMSE vs unscaled {e:.3e} (noise {noise:.3e}), mean ratio {mean_ratio:.4}"
            );
            eprintln!("{line}");
            if e >= 1.5 * noise || (mean_ratio - 1.0).abs() >= 0.05 {
                failures.push(line);
            }
        }
    }
    failures
}

/// cornell-glass at scales 1e-6 … 1e6 and moved 1e4 away renders the image
/// of the original within the noise of two independent renders. (Found and
/// fixed here: obvhs's absolute node-entry clamp lost hits at small scales,
/// the ray offset's absolute floor, scenes far from the origin.) Not 1e5
/// away: there f32 positions are 0.008 apart, which flattens the finely
/// tessellated glass sphere itself, and the image (4 % darker with the
/// photon mapper at 8 passes) is of a different scene.
#[test]
fn scale_and_translation_invariance() {
    let f = scale_failures(&[
        (1e-6, Vec3::ZERO),
        (1e-4, Vec3::ZERO),
        (1e-2, Vec3::ZERO),
        (1e2, Vec3::ZERO),
        (1e4, Vec3::ZERO),
        (1e6, Vec3::ZERO),
        (1.0, vec3(1e4, -1e4, 1e4)),
    ]);
    assert!(f.is_empty(), "{f:#?}");
}

fn diffuse(albedo: f32, emission: f32) -> Material {
    Material {
        name: "diffuse".into(),
        base_color: Rgb::splat(albedo),
        metallic: 0.0,
        roughness: 1.0,
        specular: 0.0,
        emission: Rgb::splat(emission),
        ..Material::default()
    }
}

/// An icosphere of `radius`, faces wound so their normals point inward.
fn inward_sphere(radius: f32, subdivisions: u32, material: u32, instance: u32) -> Vec<TriangleDesc> {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut v: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| vec3(x, y, z).normalize())
    .collect();
    let mut f: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut next = Vec::new();
        let mut mid = std::collections::HashMap::new();
        let mut midpoint = |a: usize, b: usize, v: &mut Vec<Vec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a] + v[b]) * 0.5).normalize());
                v.len() - 1
            })
        };
        for [a, b, c] in f {
            let ab = midpoint(a, b, &mut v);
            let bc = midpoint(b, c, &mut v);
            let ca = midpoint(c, a, &mut v);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    f.iter()
        .map(|&[a, b, c]| TriangleDesc {
            // Reversed winding: the geometric normal points to the centre.
            positions: [v[a] * radius, v[c] * radius, v[b] * radius],
            material,
            instance,
            ..Default::default()
        })
        .collect()
}

fn camera_inside() -> Camera {
    Camera::look_at(vec3(0.0, 0.0, 0.1), vec3(0.0, 0.0, -1.0), Vec3::Y, 1.0)
}

/// White furnace: inside a closed sphere that emits `Le` and reflects with
/// albedo ρ, the radiance is `Le / (1 − ρ)` everywhere, for both methods.
#[test]
fn furnace_sphere_radiance_is_le_over_one_minus_albedo() {
    for rho in [0.5f32, 0.8] {
        let desc = SceneDescription {
            name: format!("furnace-{rho}"),
            triangles: inward_sphere(1.0, 2, 0, 0),
            materials: vec![diffuse(rho, 1.0)],
            camera: Some(camera_inside()),
            ..SceneDescription::default()
        };
        let scene = Scene::build(desc);
        let expected = 1.0 / (1.0 - rho);
        for (method, budget) in [(Method::PathTracer, 32), (Method::PhotonMapper, 4)] {
            let img = render_image(&scene, &settings(&scene, method, (24, 24), budget, 3));
            let mean = img.mean().x as f32;
            eprintln!("furnace ρ={rho} {method:?}: mean {mean:.4}, expected {expected:.4}");
            assert!(
                (mean / expected - 1.0).abs() < 0.03,
                "{method:?} ρ={rho}: mean {mean} vs {expected}"
            );
        }
    }
}

fn glass() -> Material {
    Material {
        name: "glass".into(),
        transmission: 1.0,
        metallic: 0.0,
        roughness: 0.0,
        ior: 1.5,
        ..Material::default()
    }
}

fn mirror() -> Material {
    Material {
        name: "mirror".into(),
        metallic: 1.0,
        roughness: 0.0,
        ..Material::default()
    }
}

/// Renders a specular sphere inside a uniformly emitting, non-reflecting
/// enclosure; returns the cases where the image is not flat at 1: a mean
/// off by more than 1 %, or more than 8 % of the pixels off by 3 %. (Pixels
/// at the silhouette of the coarse glass sphere stray: paths that bounce
/// inside its facets dozens of times meet Russian roulette and the
/// 63-bounce limit. 7–7.5 % of the pixels at 16 spp, with the PCG and the
/// Sobol camera samplers alike, so this is not sampling noise.)
fn enclosure_failures(name: &str, m: Material) -> Vec<String> {
    let mut bad = Vec::new();
    let mut tris = inward_sphere(4.0, 2, 0, 0);
    // An outward-facing small sphere: the inward one, rewound.
    tris.extend(inward_sphere(1.0, 3, 1, 1).into_iter().map(|mut t| {
        t.positions.swap(1, 2);
        t.positions = t.positions.map(|p| p + vec3(0.0, 0.0, -2.5));
        t
    }));
    let desc = SceneDescription {
        name: format!("enclosure-{name}"),
        triangles: tris,
        materials: vec![diffuse(0.0, 1.0), m],
        camera: Some(camera_inside()),
        ..SceneDescription::default()
    };
    let scene = Scene::build(desc);
    for (method, budget) in [(Method::PathTracer, 8), (Method::PhotonMapper, 4)] {
        let img = render_image(&scene, &settings(&scene, method, (24, 24), budget, 5));
        let mean = img.mean().x;
        let off = img.pixels.iter().filter(|p| (p.x - 1.0).abs() > 0.03).count();
        let frac = off as f64 / img.pixels.len() as f64;
        eprintln!(
            "{name} sphere {method:?}: mean {mean:.4}, {:.1} % of pixels off by > 3 %",
            frac * 100.0
        );
        if (mean - 1.0).abs() > 0.01 || frac > 0.08 {
            bad.push(format!("{name} {method:?}: mean {mean}, {off} pixels off by > 3 %"));
        }
    }
    bad
}

/// A white mirror sphere (F = 1) and a glass sphere inside a uniformly
/// emitting enclosure are invisible: every path off or through them ends
/// on the enclosure with radiance Le, the η² radiance scale cancelling in
/// and out of the glass.
#[test]
fn specular_spheres_in_a_uniform_enclosure_are_invisible() {
    let mut bad = enclosure_failures("mirror", mirror());
    bad.extend(enclosure_failures("glass", glass()));
    assert!(bad.is_empty(), "{bad:#?}");
}

fn quad(y: f32, size: f32, material: u32, up: bool) -> Vec<TriangleDesc> {
    let (a, b, c, d) = (
        vec3(-size, y, -size),
        vec3(size, y, -size),
        vec3(size, y, size),
        vec3(-size, y, size),
    );
    let tri = |p: [Vec3; 3]| TriangleDesc {
        positions: if up { [p[0], p[2], p[1]] } else { p },
        material,
        instance: material,
        ..Default::default()
    };
    vec![tri([a, b, c]), tri([a, c, d])]
}

/// Zero-area, needle and non-finite triangles are dropped and counted;
/// broken normals are repaired; the rest renders with no NaN.
#[test]
fn degenerate_geometry_is_dropped_counted_and_renders_clean() {
    let mut tris = quad(0.0, 1.0, 0, true);
    let base = tris[0];
    let bad_positions = [
        [Vec3::ZERO, Vec3::ZERO, Vec3::ZERO],
        [Vec3::ZERO, Vec3::X, Vec3::X * 2.0],
        [Vec3::ZERO, Vec3::X, vec3(f32::NAN, 0.0, 0.0)],
        [Vec3::ZERO, Vec3::X, vec3(0.0, f32::INFINITY, 0.0)],
        [Vec3::splat(f32::MAX), Vec3::splat(-f32::MAX), Vec3::ZERO],
    ];
    for p in bad_positions {
        tris.push(TriangleDesc { positions: p, ..base });
    }
    // A needle (valid but extreme), zero-length / NaN / flipped normals,
    // a coplanar duplicate face and a duplicate-vertex triangle.
    tris.push(TriangleDesc {
        positions: [vec3(-1.0, 0.5, 0.0), vec3(1.0, 0.5, 0.0), vec3(1.0, 0.5, 1e-6)],
        ..base
    });
    tris.push(TriangleDesc {
        normals: Some([Vec3::ZERO, Vec3::NAN, -Vec3::Y]),
        ..tris[1]
    });
    tris.push(tris[0]);
    tris.push(TriangleDesc {
        positions: [vec3(0.2, 0.3, 0.2), vec3(0.2, 0.3, 0.2), vec3(0.4, 0.3, 0.2)],
        ..base
    });
    let desc = SceneDescription {
        name: "degenerate".into(),
        triangles: tris,
        materials: vec![diffuse(0.7, 0.0), glass()],
        lights: vec![PunctualLight::Point {
            position: vec3(0.0, 2.0, 0.0),
            intensity: Rgb::splat(10.0),
        }],
        camera: Some(Camera::look_at(vec3(0.0, 2.0, 3.0), Vec3::ZERO, Vec3::Y, 0.8)),
        ..SceneDescription::default()
    };
    let scene = Scene::build(desc);
    assert_eq!(scene.stats.dropped_triangles, 6, "{:?}", scene.warnings);
    assert!(scene.warnings.iter().any(|w| w.contains("dropped 6")));
    for method in [Method::PathTracer, Method::PhotonMapper] {
        let img = render_image(&scene, &settings(&scene, method, (32, 24), 2, 1));
        assert!(img.mean().x > 0.0, "{method:?}: the lit floor should show");
    }
}

/// The scene rendered by every method: pt, pm, ptc (the default) and ptlc.
fn render_all(desc: SceneDescription) -> [Image; Method::ALL.len()] {
    let scene = Scene::build(desc);
    Method::ALL.map(|m| render_image(&scene, &settings(&scene, m, (16, 12), 2, 1)))
}

/// Scenes with nothing to render, or nothing to see, give black images
/// (or the light alone), never a panic or a NaN.
#[test]
fn degenerate_scenes_render_without_panic() {
    let cam = Some(Camera::look_at(vec3(0.0, 1.0, 3.0), Vec3::ZERO, Vec3::Y, 0.8));
    // Empty scene.
    for img in render_all(SceneDescription::default()) {
        assert_eq!(img.mean().element_sum(), 0.0);
    }
    // Geometry, no lights.
    for img in render_all(SceneDescription {
        triangles: quad(0.0, 1.0, 0, true),
        materials: vec![diffuse(0.5, 0.0)],
        camera: cam,
        ..SceneDescription::default()
    }) {
        assert_eq!(img.mean().element_sum(), 0.0);
    }
    // Black lights of every kind.
    let black = Rgb::ZERO;
    let _ = render_all(SceneDescription {
        triangles: quad(0.0, 1.0, 0, true),
        materials: vec![diffuse(0.5, 0.0)],
        lights: vec![
            PunctualLight::Point {
                position: Vec3::Y,
                intensity: black,
            },
            PunctualLight::Spot {
                position: Vec3::Y,
                direction: -Vec3::Y,
                intensity: black,
                inner_cone: 0.0,
                outer_cone: 0.0,
            },
            PunctualLight::Directional {
                direction: Vec3::ZERO,
                irradiance: black,
            },
        ],
        camera: cam,
        ..SceneDescription::default()
    });
    // One triangle that is its own light.
    let one = render_all(SceneDescription {
        triangles: vec![quad(0.0, 1.0, 0, true)[0]],
        materials: vec![diffuse(0.5, 2.0)],
        camera: cam,
        ..SceneDescription::default()
    });
    assert!(one.iter().all(|i| i.mean().x > 0.0));
    // A light inside a closed glass sphere (caustics only through glass).
    let mut tris = inward_sphere(0.5, 1, 1, 1);
    for t in &mut tris {
        t.positions.swap(1, 2);
        t.positions = t.positions.map(|p| p + Vec3::Y * 0.6);
    }
    tris.extend(quad(0.0, 2.0, 0, true));
    let _ = render_all(SceneDescription {
        triangles: tris,
        materials: vec![diffuse(0.5, 0.0), glass()],
        lights: vec![PunctualLight::Point {
            position: Vec3::Y * 0.6,
            intensity: Rgb::splat(5.0),
        }],
        camera: cam,
        ..SceneDescription::default()
    });
    // The camera inside a closed mesh (an unlit sphere around it).
    let _ = render_all(SceneDescription {
        triangles: inward_sphere(1.0, 1, 0, 0),
        materials: vec![diffuse(0.5, 0.0)],
        lights: vec![PunctualLight::Point {
            position: Vec3::Y * 5.0,
            intensity: Rgb::splat(5.0),
        }],
        camera: Some(camera_inside()),
        ..SceneDescription::default()
    });
    // Zero photons asked for.
    let scene = Scene::build(SceneDescription {
        triangles: quad(0.0, 1.0, 0, true),
        materials: vec![diffuse(0.5, 0.0)],
        lights: vec![PunctualLight::Point {
            position: Vec3::Y,
            intensity: Rgb::ONE,
        }],
        camera: cam,
        ..SceneDescription::default()
    });
    let mut s = settings(&scene, Method::PhotonMapper, (16, 12), 1, 1);
    s.photon_mapper.photons.global_photons = 0;
    s.photon_mapper.photons.caustic_photons = 0;
    let img = render_image(&scene, &s);
    assert!(img.mean().x > 0.0, "direct light needs no photons");
}

/// Random small scenes (random triangles anywhere from 1e-3 to 1e3 in size,
/// random materials including glass, mirrors and emitters, random punctual
/// lights) render without a NaN, by a fixed-seed generator so a failure
/// reproduces.
#[test]
fn random_scenes_render_finite() {
    let mut rng = photonmap::rng::Rng::for_key(0xbad5_cede, 0, 0);
    let mut r = move || rng.uniform();
    for case in 0..24 {
        let scale = 10f32.powf(r() * 6.0 - 3.0);
        let centre = vec3(r() - 0.5, r() - 0.5, r() - 0.5) * scale * 10.0;
        let n_mat = 1 + (r() * 4.0) as usize;
        let materials: Vec<Material> = (0..n_mat)
            .map(|_| match (r() * 5.0) as u32 {
                0 => glass(),
                1 => mirror(),
                2 => diffuse(r(), r() * 5.0),
                3 => Material {
                    metallic: r(),
                    roughness: r(),
                    base_color: Rgb::new(r(), r(), r()),
                    ..Material::default()
                },
                _ => diffuse(r(), 0.0),
            })
            .collect();
        let triangles: Vec<TriangleDesc> = (0..1 + (r() * 40.0) as usize)
            .map(|i| {
                let p = |r: &mut dyn FnMut() -> f32| centre + vec3(r() - 0.5, r() - 0.5, r() - 0.5) * scale;
                TriangleDesc {
                    positions: [p(&mut r), p(&mut r), p(&mut r)],
                    normals: (r() < 0.3).then(|| [vec3(r(), r() - 0.5, r()), Vec3::ZERO, -Vec3::Y]),
                    uvs: (r() < 0.3).then_some([Vec2::ZERO, Vec2::X, Vec2::Y]),
                    material: (r() * n_mat as f32) as u32,
                    instance: i as u32 % 3,
                    ..Default::default()
                }
            })
            .collect();
        let lights = (0..(r() * 3.0) as usize)
            .map(|_| PunctualLight::Point {
                position: centre + vec3(r() - 0.5, r(), r() - 0.5) * scale,
                intensity: Rgb::splat(r() * 10.0 * scale * scale),
            })
            .collect();
        let camera = Camera::look_at(centre + vec3(0.3, 0.4, 2.0) * scale, centre, Vec3::Y, 0.3 + r());
        let desc = SceneDescription {
            name: format!("random-{case}"),
            triangles,
            materials,
            lights,
            camera: Some(camera),
            ..SceneDescription::default()
        };
        let _ = render_all(desc);
    }
}

/// A generated 10-million-triangle height field (a wavy grid) builds and
/// renders without a NaN. Heavy (≈2 GB, a minute on 2 cores): ignored in CI,
/// `cargo test -p render_tests --test robustness -- --ignored ten_million`.
#[test]
#[ignore = "heavy: 10 million triangles"]
fn ten_million_triangles() {
    let n = 2237usize; // n² quads × 2 ≈ 10.0 M triangles
    let h = |i: usize, j: usize| 0.02 * ((i as f32 * 0.05).sin() + (j as f32 * 0.07).cos());
    let v = |i: usize, j: usize| vec3(i as f32 / n as f32 - 0.5, h(i, j), j as f32 / n as f32 - 0.5);
    let mut triangles = Vec::with_capacity(2 * n * n);
    for i in 0..n {
        for j in 0..n {
            let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
            let t = |p: [Vec3; 3]| TriangleDesc {
                positions: p,
                material: 0,
                instance: 0,
                ..Default::default()
            };
            triangles.push(t([a, c, b]));
            triangles.push(t([a, d, c]));
        }
    }
    assert!(triangles.len() >= 10_000_000);
    let scene = Scene::build(SceneDescription {
        name: "ten-million".into(),
        triangles,
        materials: vec![diffuse(0.6, 0.0)],
        lights: vec![PunctualLight::Point {
            position: vec3(0.0, 1.0, 0.0),
            intensity: Rgb::splat(2.0),
        }],
        camera: Some(Camera::look_at(vec3(0.0, 0.6, 0.9), Vec3::ZERO, Vec3::Y, 0.8)),
        ..SceneDescription::default()
    });
    assert_eq!(scene.stats.triangles, 2 * n * n);
    for m in [Method::PathTracer, Method::PhotonMapper] {
        let img = render_image(&scene, &settings(&scene, m, (32, 24), 1, 1));
        assert!(img.mean().x > 0.0);
    }
}

mod generated {
    //! proptest: random small scenes (triangles of any size and place,
    //! random materials, lights and camera) render with finite pixels;
    //! proptest shrinks a failure to a minimal scene.
    use super::*;
    use proptest::prelude::*;

    fn v3(range: f32) -> impl Strategy<Value = Vec3> {
        (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| vec3(x, y, z))
    }

    fn material() -> impl Strategy<Value = Material> {
        prop_oneof![
            (0.0f32..1.0, 0.0f32..4.0).prop_map(|(a, e)| diffuse(a, e)),
            Just(glass()),
            Just(mirror()),
            (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0).prop_map(|(m, r, c)| Material {
                metallic: m,
                roughness: r,
                base_color: Rgb::splat(c),
                ..Material::default()
            }),
        ]
    }

    prop_compose! {
        fn scene()(
            scale in prop_oneof![Just(1e-3f32), Just(1.0f32), Just(1e3f32)],
            tris in prop::collection::vec((v3(1.0), v3(1.0), v3(1.0), 0u32..3, any::<bool>()), 1..24),
            mats in prop::collection::vec(material(), 3),
            light in prop::option::of((v3(2.0), 0.0f32..20.0)),
            eye in v3(3.0),
            fov in 0.2f32..2.5,
        ) -> SceneDescription {
            SceneDescription {
                name: "proptest".into(),
                triangles: tris
                    .into_iter()
                    .enumerate()
                    .map(|(i, (a, b, c, m, bad_normals))| TriangleDesc {
                        positions: [a * scale, b * scale, c * scale],
                        normals: bad_normals.then_some([Vec3::ZERO, Vec3::NAN, -a]),
                        material: m,
                        instance: i as u32 % 2,
                        ..Default::default()
                    })
                    .collect(),
                materials: mats,
                lights: light
                    .map(|(p, i)| PunctualLight::Point { position: p * scale, intensity: Rgb::splat(i * scale * scale) })
                    .into_iter()
                    .collect(),
                camera: Some(Camera::look_at(eye * scale + Vec3::splat(1e-3 * scale), Vec3::ZERO, Vec3::Y, fov)),
                ..SceneDescription::default()
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]
        #[test]
        fn random_scenes_render_finite(desc in scene()) {
            let scene = Scene::build(desc);
            for m in Method::ALL {
                let img = render(&scene, &settings(&scene, m, (12, 9), 1, 1), &RenderControl::default())
                    .expect("valid settings")
                    .film
                    .image();
                prop_assert!(img.pixels.iter().all(|p| p.is_finite() && p.min_element() >= 0.0));
            }
        }
    }
}
