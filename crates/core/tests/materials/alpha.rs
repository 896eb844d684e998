//! glTF `alphaMode`: a masked or blended surface is absent where its
//! coverage says so, for every ray query alike. Oracle: the fraction of
//! rays through a quad that find it equals the mask's covered fraction.

use photonmap::geometry::Ray;
use photonmap::glam::{Vec2, Vec3};
use photonmap::material::{AlphaMode, Material, TextureRef};
use photonmap::rng::Rng;
use photonmap::scene::{SceneDescription, Texture, TriangleDesc};
use photonmap::{Rgb, Scene};

/// A unit quad in the plane z = 0 (uv = xy), in front of a large opaque
/// backdrop at z = −1, with `material` on the quad.
fn quad_scene(material: Material, texture: Option<Texture>) -> Scene {
    let tri = |p: [Vec3; 3], material| TriangleDesc {
        positions: p,
        uvs: Some(p.map(|v| Vec2::new(v.x, v.y))),
        material,
        instance: material,
        ..Default::default()
    };
    let corner = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let (a, b, c, d) = (
        corner(0., 0., 0.),
        corner(1., 0., 0.),
        corner(1., 1., 0.),
        corner(0., 1., 0.),
    );
    let (e, f, g, h) = (
        corner(-9., -9., -1.),
        corner(9., -9., -1.),
        corner(9., 9., -1.),
        corner(-9., 9., -1.),
    );
    Scene::build(SceneDescription {
        triangles: vec![
            tri([a, b, c], 0),
            tri([a, c, d], 0),
            tri([e, f, g], 1),
            tri([e, g, h], 1),
        ],
        materials: vec![material, Material::default()],
        textures: texture.into_iter().collect(),
        ..Default::default()
    })
}

/// A `cells`×`cells` checkerboard whose dark cells have alpha 0.
fn checker(cells: u32) -> Texture {
    // REPEAT, bilinear (`Texture::new`'s defaults).
    Texture::checker(cells, [200, 200, 200, 255], [0, 0, 0, 0])
}

/// Fractions of rays through random points of the quad (from +z, along −z)
/// that hit it as camera rays and that it blocks as shadow rays.
fn coverage(scene: &Scene) -> (f64, f64) {
    let n = 40_000;
    let (mut hits, mut blocked) = (0, 0);
    let mut rng = Rng::for_key(5, 0, 0);
    for _ in 0..n {
        let p = Vec3::new(rng.uniform(), rng.uniform(), 0.5);
        let hit = scene.intersect(&Ray::new(p, -Vec3::Z)).expect("the backdrop is behind");
        hits += usize::from(hit.p.z > -0.5);
        blocked += usize::from(scene.occluded(p, -Vec3::Z, 1.0));
    }
    (hits as f64 / n as f64, blocked as f64 / n as f64)
}

fn masked(alpha: f32, mode: AlphaMode, texture: bool) -> Material {
    Material {
        base_color: Rgb::ONE,
        alpha,
        alpha_mode: mode,
        base_color_texture: texture.then_some(TextureRef {
            texture: 0,
            tex_coord: 0,
            transform: Default::default(),
        }),
        ..Material::default()
    }
}

#[test]
fn a_checkerboard_mask_covers_half_the_quad_for_camera_and_shadow_rays() {
    // Bilinear filtering blurs the cell edges, but the 0.5 level set of a
    // repeating checkerboard splits the plane in two mirror-image halves.
    let scene = quad_scene(masked(1.0, AlphaMode::Mask { cutoff: 0.5 }, true), Some(checker(8)));
    let (camera, shadow) = coverage(&scene);
    // 40 000 rays: the binomial σ is 0.0025.
    assert!((camera - 0.5).abs() < 0.01, "camera rays found the quad {camera}");
    assert!((shadow - 0.5).abs() < 0.01, "shadow rays were blocked {shadow}");
}

#[test]
fn a_constant_alpha_is_all_or_nothing_under_a_mask_and_a_fraction_when_blended() {
    let cut = AlphaMode::Mask { cutoff: 0.5 };
    assert_eq!(coverage(&quad_scene(masked(0.3, cut, false), None)), (0.0, 0.0));
    assert_eq!(coverage(&quad_scene(masked(0.7, cut, false), None)), (1.0, 1.0));
    assert_eq!(
        coverage(&quad_scene(masked(0.3, AlphaMode::Opaque, false), None)),
        (1.0, 1.0)
    );
    let (camera, shadow) = coverage(&quad_scene(masked(0.3, AlphaMode::Blend, false), None));
    assert!((camera - 0.3).abs() < 0.01, "blended camera coverage {camera}");
    assert!((shadow - 0.3).abs() < 0.01, "blended shadow coverage {shadow}");
}

#[test]
fn blending_over_a_checkerboard_multiplies_the_coverages() {
    // Half the quad has texture alpha 1 (the other 0), times a factor 0.6.
    let scene = quad_scene(masked(0.6, AlphaMode::Blend, true), Some(checker(8)));
    let (camera, shadow) = coverage(&scene);
    assert!((camera - 0.3).abs() < 0.015, "{camera}");
    assert!((shadow - 0.3).abs() < 0.015, "{shadow}");
}
