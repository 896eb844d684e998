//! Mipmaps (`minFilter`): camera rays carry a pixel's cone, and a texture
//! lookup reads the level whose texels match the footprint — a finely
//! checkered floor reads its mean far away and its checks up close.

use photonmap::glam::{Vec2, Vec3};
use photonmap::material::{Bsdf, Material, TextureRef, UvTransform};
use photonmap::scene::{Camera, Filter, Mipmaps, SceneDescription, Texture, TriangleDesc};
use photonmap::{Rgb, Scene};

/// A floor (y = 0, x in ±50, z in −100..0) with a black and white 2×2
/// checker repeated every half unit (texels 1/4 unit wide), seen from
/// (0, 1, 2) towards (0, 0, −20).
fn checkered_floor(mipmaps: Mipmaps) -> Scene {
    let corner = |x: f32, z: f32| (Vec3::new(x, 0.0, z), Vec2::new(x, z) * 2.0);
    let c = [
        corner(-50.0, 0.0),
        corner(50.0, 0.0),
        corner(50.0, -100.0),
        corner(-50.0, -100.0),
    ];
    let triangles = [[0, 1, 2], [0, 2, 3]]
        .iter()
        .map(|t: &[usize; 3]| TriangleDesc {
            positions: t.map(|i| c[i].0),
            uvs: Some(t.map(|i| c[i].1)),
            material: 0,
            instance: 0,
            ..Default::default()
        })
        .collect();
    let black = [0, 0, 0, 255];
    let white = [255, 255, 255, 255];
    let mut checker = Texture::checker(2, black, white);
    // NEAREST magnification: up close each lookup is one texel, 0 or 1.
    (checker.mipmaps, checker.filter) = (mipmaps, Filter::Nearest);
    let material = Material {
        base_color: Rgb::ONE,
        base_color_texture: Some(TextureRef {
            texture: 0,
            tex_coord: 0,
            transform: UvTransform::default(),
        }),
        metallic: 0.0,
        specular: 0.0,
        ..Material::default()
    };
    Scene::build(SceneDescription {
        triangles,
        materials: vec![material],
        textures: vec![checker],
        camera: Some(Camera::look_at(
            Vec3::new(0.0, 1.0, 2.0),
            Vec3::new(0.0, 0.0, -20.0),
            Vec3::Y,
            0.8,
        )),
        ..Default::default()
    })
}

/// (distance, albedo) at each pixel centre of a 64×48 image.
fn albedos(scene: &Scene) -> Vec<(f32, f32)> {
    let size = (64, 48);
    let mut out = Vec::new();
    for y in 0..size.1 {
        for x in 0..size.0 {
            let ray = scene
                .camera
                .generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), size);
            let Some(hit) = scene.intersect(&ray) else { continue };
            match scene.bsdf(&hit) {
                Bsdf::Lambertian(l) => out.push((hit.t, l.albedo.x)),
                other => panic!("expected a diffuse BSDF, got {other:?}"),
            }
        }
    }
    out
}

#[test]
fn a_distant_fine_checker_reads_its_mean_and_a_near_one_its_checks() {
    let mipmapped = albedos(&checkered_floor(Mipmaps::Linear));
    let far: Vec<f32> = mipmapped.iter().filter(|h| h.0 > 12.0).map(|h| h.1).collect();
    assert!(far.len() > 200, "{} far pixels", far.len());
    // The mean of black and white light: 0.5 (up to the 8-bit sRGB level).
    assert!(far.iter().all(|a| (a - 0.5).abs() < 0.01), "{far:?}");
    // Up close a pixel covers less than a texel: the checks are read.
    let near = mipmapped.iter().filter(|h| h.0 < 3.0).map(|h| h.1);
    assert!(near.clone().any(|a| a < 0.05) && near.clone().any(|a| a > 0.95));
    // minFilter without mipmaps reads one texel per ray at any distance.
    let plain = albedos(&checkered_floor(Mipmaps::Off));
    let far_plain: Vec<f32> = plain.iter().filter(|h| h.0 > 12.0).map(|h| h.1).collect();
    let spread = far_plain.iter().map(|a| (a - 0.5).abs()).sum::<f32>() / far_plain.len() as f32;
    assert!(spread > 0.2, "mean |albedo − 0.5| {spread} without mipmaps");
}
