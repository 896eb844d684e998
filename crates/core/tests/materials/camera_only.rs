//! What only camera rays see: an unlit surface (`KHR_materials_unlit`)
//! shows its base colour whatever lights it and reflects nothing; the back
//! face of a single-sided material is not seen (glTF's `doubleSided`).

use photonmap::glam::Vec3;
use photonmap::material::Material;
use photonmap::scene::{Camera, Environment, EnvironmentChoice, SceneDescription, TriangleDesc, light_scene};
use photonmap::{Budget, Method, RenderControl, RenderSettings, Rgb, Scene};

const COLOUR: Rgb = Rgb::new(0.3, 0.6, 0.9);
const METHODS: [Method; 3] = [Method::PathTracer, Method::PhotonMapper, Method::Hybrid];

/// A quad in the plane `z` over `[lo, hi]²` of `material`, facing +z
/// (towards the camera) or, `away`, −z.
fn quad(z: f32, lo: f32, hi: f32, material: u32, away: bool) -> [TriangleDesc; 2] {
    let p = |x, y| Vec3::new(x, y, z);
    let t = |[a, b, c]: [Vec3; 3]| TriangleDesc {
        positions: if away { [a, c, b] } else { [a, b, c] },
        material,
        ..Default::default()
    };
    [
        t([p(lo, lo), p(hi, lo), p(hi, hi)]),
        t([p(lo, lo), p(hi, hi), p(lo, hi)]),
    ]
}

fn unlit(colour: Rgb, double_sided: bool) -> Material {
    Material {
        base_color: colour,
        unlit: true,
        double_sided,
        ..Material::default()
    }
}

fn looking_down() -> Option<Camera> {
    Some(Camera::look_at(
        Vec3::new(0.5, 0.5, 2.0),
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::Y,
        0.5,
    ))
}

/// Checks that the 8 × 8 pixels at the centre of a 32 × 32 render of
/// `scene` by `method` are `colour`; returns the pixel at (1, 1).
fn centre_is(scene: &Scene, method: Method, colour: Rgb) -> Rgb {
    let mut s = RenderSettings::for_scene(scene, method);
    (s.width, s.height, s.budget) = (32, 32, Budget::Samples(4));
    let img = photonmap::render(scene, &s, &RenderControl::default())
        .unwrap()
        .film
        .image();
    for y in 12..20 {
        for x in 12..20 {
            let p = img.pixels[y * 32 + x];
            assert!((p - colour).abs().max_element() < 1e-5, "{method:?} ({x}, {y}): {p}");
        }
    }
    img.pixels[32 + 1]
}

/// Every method shows an unlit quad over a grey floor, under an
/// environment of radiance 3, as exactly its base colour (lit, a
/// Lambertian of that colour would read 3× it), and the floor beside it
/// as lit.
#[test]
fn an_unlit_surface_shows_its_base_colour_in_every_method() {
    let grey = Material {
        base_color: Rgb::splat(0.5),
        metallic: 0.0,
        specular: 0.0,
        ..Material::default()
    };
    let mut desc = SceneDescription {
        triangles: [quad(0.0, -2.0, 3.0, 0, false), quad(0.5, 0.2, 0.8, 1, false)].concat(),
        materials: vec![grey, unlit(COLOUR, false)],
        camera: looking_down(),
        environment: Some(Environment::uniform(Rgb::splat(3.0))),
        ..Default::default()
    };
    light_scene(&mut desc, &EnvironmentChoice::Automatic).unwrap();
    let scene = Scene::build(desc);
    for method in METHODS {
        let floor = centre_is(&scene, method, COLOUR);
        assert!(floor.min_element() > 0.5, "{method:?}: the floor reads {floor}");
    }
}

/// A red quad turned away from the camera in front of a green one facing
/// it: single-sided, the camera sees the green through the red's back
/// face; double-sided, the red.
#[test]
fn camera_rays_pass_through_the_back_face_of_a_single_sided_material() {
    let (red, green) = (Rgb::new(1.0, 0.0, 0.0), Rgb::new(0.0, 1.0, 0.0));
    for double_sided in [false, true] {
        let scene = Scene::build(SceneDescription {
            triangles: [quad(0.0, 0.0, 1.0, 0, false), quad(0.5, 0.0, 1.0, 1, true)].concat(),
            materials: vec![unlit(green, false), unlit(red, double_sided)],
            camera: looking_down(),
            ..Default::default()
        });
        for method in METHODS {
            centre_is(&scene, method, if double_sided { red } else { green });
        }
    }
}
