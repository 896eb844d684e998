//! Environment light. The white furnace: a convex diffuse object of albedo
//! ρ under a uniform environment of radiance L reflects exactly ρ·L from
//! every point (it sees the environment alone, once), so every pixel that
//! sees only the object must render ρ·L, with every method.

use photonmap::glam::{Vec2, Vec3};
use photonmap::material::{Material, TextureRef, UvTransform};
use photonmap::scene::{
    Camera, Environment, EnvironmentChoice, PunctualLight, SceneDescription, TriangleDesc, has_own_light, light_scene,
};
use photonmap::{Budget, Image, Method, RenderControl, RenderSettings, Rgb, Scene};

/// A unit icosphere subdivided `levels` times, flat-shaded (geometric and
/// shading normals agree, so nothing is lost at the facets).
fn icosphere(levels: u32) -> Vec<[Vec3; 3]> {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let v: Vec<Vec3> = [
        (-1., t, 0.),
        (1., t, 0.),
        (-1., -t, 0.),
        (1., -t, 0.),
        (0., -1., t),
        (0., 1., t),
        (0., -1., -t),
        (0., 1., -t),
        (t, 0., -1.),
        (t, 0., 1.),
        (-t, 0., -1.),
        (-t, 0., 1.),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let faces = [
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
    let mut tris: Vec<[Vec3; 3]> = faces.iter().map(|f| f.map(|i| v[i])).collect();
    for _ in 0..levels {
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = ((a + b).normalize(), (b + c).normalize(), (c + a).normalize());
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    tris
}

const ALBEDO: f32 = 0.6;
const SIZE: (u32, u32) = (12, 12);

fn furnace_scene(radiance: Rgb) -> Scene {
    let triangles = icosphere(3)
        .into_iter()
        .map(|positions| TriangleDesc {
            positions,
            material: 0,
            instance: 0,
            ..Default::default()
        })
        .collect();
    Scene::build(SceneDescription {
        triangles,
        materials: vec![Material {
            base_color: Rgb::splat(ALBEDO),
            metallic: 0.0,
            specular: 0.0,
            ..Material::default()
        }],
        camera: Some(Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 0.45)),
        environment: Some(Environment::uniform(radiance)),
        ..Default::default()
    })
}

/// Pixels whose corners and centre all see the sphere.
fn sphere_pixels(scene: &Scene) -> Vec<usize> {
    let (w, h) = SIZE;
    (0..(w * h) as usize)
        .filter(|&i| {
            let (x, y) = ((i as u32 % w) as f32, (i as u32 / w) as f32);
            [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)]
                .iter()
                .all(|&(dx, dy)| {
                    let ray = scene.camera.generate_ray(Vec2::new(x + dx, y + dy), SIZE);
                    scene.intersect(&ray).is_some()
                })
        })
        .collect()
}

fn render(scene: &Scene, method: Method, spp: u64) -> Image {
    let mut s = RenderSettings::for_scene(scene, method);
    (s.width, s.height, s.budget) = (SIZE.0, SIZE.1, Budget::Samples(spp));
    if method == Method::PhotonMapper {
        // ptc traces no global map.
        s.photon_mapper.photons.global_photons = 2_000;
    }
    s.photon_mapper.spp_per_pass = 64;
    photonmap::render(scene, &s, &RenderControl::default())
        .unwrap()
        .film
        .image()
}

/// Largest relative error of the sphere's pixels against ρ·L.
fn worst_error(image: &Image, pixels: &[usize], expected: Rgb) -> f64 {
    pixels
        .iter()
        .map(|&i| {
            let p = image.pixels[i].as_dvec3();
            ((p - expected.as_dvec3()) / expected.as_dvec3()).abs().max_element()
        })
        .fold(0.0, f64::max)
}

/// The white default environment lights what glTF viewers show lit: a
/// file whose only emission is an emissive texture (a helmet's visor) gets
/// it; a punctual light or a plain emissive material is the file's own
/// light, and then no environment is added.
#[test]
fn only_punctual_lights_and_untextured_emitters_are_a_files_own_light() {
    let quad = TriangleDesc {
        positions: [Vec3::ZERO, Vec3::X, Vec3::Y],
        ..TriangleDesc::default()
    };
    let glowing = |texture: bool| Material {
        emission: Rgb::ONE,
        emissive_texture: texture.then(|| TextureRef {
            texture: 0,
            tex_coord: 0,
            transform: UvTransform::default(),
        }),
        ..Material::default()
    };
    let point = PunctualLight::Point {
        position: Vec3::Z,
        intensity: Rgb::ONE,
    };
    for (material, lights, own) in [
        (Material::default(), vec![], false),
        (glowing(true), vec![], false),
        (glowing(false), vec![], true),
        (glowing(true), vec![point], true),
    ] {
        let mut desc = SceneDescription {
            triangles: vec![quad],
            materials: vec![material],
            lights,
            ..SceneDescription::default()
        };
        assert_eq!(has_own_light(&desc), own);
        light_scene(&mut desc, &EnvironmentChoice::Automatic).unwrap();
        assert_eq!((desc.default_environment, desc.environment.is_some()), (!own, !own));
    }
}

#[test]
fn a_diffuse_sphere_in_a_uniform_environment_renders_albedo_times_radiance() {
    let radiance = Rgb::new(1.0, 1.5, 2.0);
    let scene = furnace_scene(radiance);
    let pixels = sphere_pixels(&scene);
    assert!(pixels.len() > 40, "only {} sphere pixels", pixels.len());
    let expected = radiance * ALBEDO;
    for (method, spp, tolerance) in [
        (Method::PathTracer, 4096, 0.01),
        (Method::Hybrid, 4096, 0.01),
        (Method::PhotonMapper, 1024, 0.02),
    ] {
        let image = render(&scene, method, spp);
        let worst = worst_error(&image, &pixels, expected);
        assert!(
            worst < tolerance,
            "{method:?}: a sphere pixel is {:.2} % off",
            worst * 100.0
        );
        // The background is the environment itself.
        let corner = image.pixels[0].as_dvec3();
        assert!(
            ((corner - radiance.as_dvec3()) / radiance.as_dvec3())
                .abs()
                .max_element()
                < 1e-3,
            "{corner}"
        );
    }
}

#[test]
fn photons_from_a_uniform_environment_carry_its_irradiance() {
    use photonmap::photon::{MapKind, TraceSettings, trace_photons};
    // A square of area A (both sides opaque): each side receives the
    // irradiance π·L of a hemisphere of radiance L, so the photons' first
    // hits carry 2·π·L·A.
    let (side, radiance) = (2.0f32, 0.75f32);
    let c = |x: f32, z: f32| Vec3::new(x, 0.0, z);
    let h = side / 2.0;
    let quad = [[c(-h, -h), c(h, h), c(h, -h)], [c(-h, -h), c(-h, h), c(h, h)]];
    let scene = Scene::build(SceneDescription {
        triangles: quad
            .into_iter()
            .map(|positions| TriangleDesc {
                positions,
                material: 0,
                instance: 0,
                ..Default::default()
            })
            .collect(),
        materials: vec![Material {
            base_color: Rgb::splat(0.5),
            metallic: 0.0,
            specular: 0.0,
            ..Material::default()
        }],
        environment: Some(Environment::uniform(Rgb::splat(radiance))),
        ..Default::default()
    });
    let settings = TraceSettings {
        emitted: 200_000,
        max_bounces: 4,
        seed: 9,
        glossy_threshold: 0.0,
    };
    let out = trace_photons(&scene, MapKind::Global, &settings);
    let expected = 2.0 * std::f32::consts::PI * radiance * side * side;
    let got = out.direct_flux.x;
    // The disc covers the square's bounding sphere; about 40 % of 200 000
    // photons land (σ ≈ 0.2 %).
    assert!((got / expected - 1.0).abs() < 0.02, "{got} vs {expected}");
}

mod files {
    //! Environment maps as files: bad texels are repaired with a warning,
    //! sizes are checked before anything is decoded.
    use photonmap::scene::{EnvironmentChoice, EnvironmentError, SceneDescription, light_scene};
    use std::path::Path;

    fn lit_by(path: &Path) -> Result<SceneDescription, EnvironmentError> {
        let mut desc = SceneDescription::default();
        let choice = EnvironmentChoice::Map {
            path: path.to_path_buf(),
            strength: 1.0,
            rotation_deg: 0.0,
        };
        light_scene(&mut desc, &choice).map(|_| desc)
    }

    #[test]
    fn an_exr_with_nan_infinite_and_negative_texels_loads_them_as_zero_with_a_warning() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.exr");
        let texels = [
            1.0,
            1.0,
            1.0,
            f32::NAN,
            0.5,
            0.5,
            f32::INFINITY,
            1.0,
            1.0,
            -2.0,
            1.0,
            1.0,
        ];
        image::Rgb32FImage::from_raw(2, 2, texels.to_vec())
            .unwrap()
            .save(&p)
            .unwrap();
        let desc = lit_by(&p).unwrap();
        let warning = desc.warnings.iter().find(|w| w.contains("bad.exr")).expect("a warning");
        assert!(warning.contains("3 texels were NaN, infinite or negative"), "{warning}");
        let env = desc.environment.expect("an environment");
        // Every direction's radiance is finite and non-negative: the bad
        // texels read as 0, the good one as itself.
        for i in 0..64 {
            let phi = i as f32 * 0.1;
            for theta in [0.3f32, 1.2, 2.0, 2.9] {
                let d = photonmap::glam::Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
                let l = env.radiance(d);
                assert!(l.is_finite() && l.min_element() >= 0.0, "{d:?}: {l:?}");
            }
        }
    }

    /// A Radiance header claiming `width × height` texels, and no pixels.
    fn hdr_header(dir: &Path, width: u32, height: u32) -> std::path::PathBuf {
        let p = dir.join(format!("sky-{width}x{height}.hdr"));
        std::fs::write(
            &p,
            format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {height} +X {width}\n"),
        )
        .unwrap();
        p
    }

    #[test]
    fn a_map_too_big_for_memory_is_refused_from_its_header() {
        let dir = tempfile::tempdir().unwrap();
        // 10⁶ × 5·10⁵ texels: petabytes, whatever this machine has.
        let p = hdr_header(dir.path(), 1_000_000, 500_000);
        match lit_by(&p) {
            Err(EnvironmentError::Memory { width, height, .. }) => assert_eq!((width, height), (1_000_000, 500_000)),
            other => panic!("expected a memory refusal, got {other:?}"),
        }
    }

    /// 16k × 8k (≈ 7 GB to decode and build): refused for memory on a
    /// small machine, else decoding finds the pixels missing. Either way a
    /// clear error naming the file, never a panic.
    #[test]
    fn a_16k_by_8k_map_without_its_pixels_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = hdr_header(dir.path(), 16384, 8192);
        let e = lit_by(&p).unwrap_err();
        assert!(
            matches!(e, EnvironmentError::Memory { .. } | EnvironmentError::Read { .. }),
            "{e:?}"
        );
        assert!(e.to_string().contains("sky-16384x8192.hdr"), "{e}");
    }
}

/// The 12 triangles of the cube `[-1, 1]³`, `open` without its +z face.
fn cube(open: bool) -> Vec<TriangleDesc> {
    let mut tris = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            if open && axis == 2 && sign > 0.0 {
                continue;
            }
            let corner = |a: f32, b: f32| {
                let mut p = [0.0; 3];
                (p[axis], p[(axis + 1) % 3], p[(axis + 2) % 3]) = (sign, a, b);
                Vec3::from(p)
            };
            let [p00, p10, p11, p01] = [corner(-1., -1.), corner(1., -1.), corner(1., 1.), corner(-1., 1.)];
            for positions in [[p00, p10, p11], [p00, p11, p01]] {
                tris.push(TriangleDesc {
                    positions,
                    ..Default::default()
                });
            }
        }
    }
    tris
}

/// A file without lights whose camera sits inside a closed box: the
/// default environment cannot enter, so a point light at the camera
/// replaces it, said in a warning, and the image is lit. With one face of
/// the box open, the environment lights it as usual.
#[test]
fn a_camera_enclosed_by_the_scene_gets_a_headlight_instead_of_the_default_environment() {
    for open in [false, true] {
        let mut desc = SceneDescription {
            triangles: cube(open),
            materials: vec![Material {
                double_sided: true,
                metallic: 0.0,
                ..Material::default()
            }],
            camera: Some(Camera::look_at(
                Vec3::new(0.0, 0.0, 0.5),
                Vec3::new(0.0, 0.0, -1.0),
                Vec3::Y,
                1.0,
            )),
            ..Default::default()
        };
        light_scene(&mut desc, &EnvironmentChoice::Automatic).unwrap();
        let scene = Scene::build(desc);
        let headlight = scene.warnings.iter().any(|w| w.contains("enclosed"));
        assert_eq!(headlight, !open, "{:?}", scene.warnings);
        assert_eq!(scene.stats.point_lights, usize::from(!open));
        assert_eq!(scene.default_environment, open);
        let mean = render(&scene, Method::PathTracer, 8).mean();
        assert!(mean.min_element() > 0.1, "open {open}: mean {mean}");
    }
}
