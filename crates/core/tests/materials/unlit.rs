//! `KHR_materials_unlit`: a surface that shows its base colour to the
//! camera whatever lights it, and reflects nothing.

use photonmap::glam::Vec3;
use photonmap::material::Material;
use photonmap::scene::{Camera, Environment, EnvironmentChoice, SceneDescription, TriangleDesc, light_scene};
use photonmap::{Budget, Method, RenderControl, RenderSettings, Rgb, Scene};

const COLOUR: Rgb = Rgb::new(0.3, 0.6, 0.9);

/// A quad in the plane `z` over `[lo, hi]²`, facing +z, of `material`.
fn quad(z: f32, lo: f32, hi: f32, material: u32) -> [TriangleDesc; 2] {
    let p = |x, y| Vec3::new(x, y, z);
    let t = |positions| TriangleDesc {
        positions,
        material,
        ..Default::default()
    };
    [
        t([p(lo, lo), p(hi, lo), p(hi, hi)]),
        t([p(lo, lo), p(hi, hi), p(lo, hi)]),
    ]
}

/// A grey floor under a bright environment and an unlit quad above it,
/// seen from straight above.
fn scene() -> Scene {
    let grey = Material {
        base_color: Rgb::splat(0.5),
        metallic: 0.0,
        specular: 0.0,
        ..Material::default()
    };
    let unlit = Material {
        base_color: COLOUR,
        unlit: true,
        ..Material::default()
    };
    let mut desc = SceneDescription {
        triangles: [quad(0.0, -2.0, 3.0, 0), quad(0.5, 0.2, 0.8, 1)].concat(),
        materials: vec![grey, unlit],
        camera: Some(Camera::look_at(
            Vec3::new(0.5, 0.5, 2.0),
            Vec3::new(0.5, 0.5, 0.0),
            Vec3::Y,
            0.5,
        )),
        environment: Some(Environment::uniform(Rgb::splat(3.0))),
        ..Default::default()
    };
    light_scene(&mut desc, &EnvironmentChoice::Automatic).unwrap();
    Scene::build(desc)
}

/// Every method shows the unlit quad's pixels as exactly its base colour
/// (a lit Lambertian of that colour under radiance 3 would read 3× it),
/// and the floor beside it as lit.
#[test]
fn an_unlit_surface_shows_its_base_colour_in_every_method() {
    let scene = scene();
    for method in [Method::PathTracer, Method::PhotonMapper, Method::Hybrid] {
        let mut s = RenderSettings::for_scene(&scene, method);
        (s.width, s.height, s.budget) = (32, 32, Budget::Samples(4));
        let img = photonmap::render(&scene, &s, &RenderControl::default())
            .unwrap()
            .film
            .image();
        for y in 12..20 {
            for x in 12..20 {
                let p = img.pixels[y * 32 + x];
                assert!((p - COLOUR).abs().max_element() < 1e-5, "{method:?} ({x}, {y}): {p}");
            }
        }
        let floor = img.pixels[32 + 1];
        assert!(floor.min_element() > 0.5, "{method:?}: the floor reads {floor}");
    }
}
