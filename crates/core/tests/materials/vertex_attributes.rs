//! Vertex attributes beyond position and normal: `COLOR_0` multiplies the
//! base colour, and a texture on `TEXCOORD_1` reads the second UV set.

use photonmap::geometry::Ray;
use photonmap::glam::{Vec2, Vec3, Vec4};
use photonmap::material::{Bsdf, Material, TextureRef, UvTransform};
use photonmap::scene::{SceneDescription, Texture, TriangleDesc, WrapMode};
use photonmap::{Rgb, Scene};

/// The diffuse albedo at the centre of a unit quad at z = 0 built by `tri`.
fn albedo_at_centre(desc: SceneDescription) -> Rgb {
    let scene = Scene::build(desc);
    let hit = scene
        .intersect(&Ray::new(Vec3::new(0.25, 0.5, 1.0), -Vec3::Z))
        .expect("the quad");
    match scene.bsdf(&hit) {
        Bsdf::Lambertian(l) => l.albedo,
        other => panic!("expected a diffuse BSDF, got {other:?}"),
    }
}

fn quad(uvs1: Option<[Vec2; 3]>, colors: Option<[Vec4; 3]>) -> Vec<TriangleDesc> {
    let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
    [[0, 1, 3], [0, 3, 2]]
        .iter()
        .map(|t| TriangleDesc {
            positions: t.map(|i| p[i]),
            uvs: Some([Vec2::ZERO; 3]),
            uvs1,
            colors,
            material: 0,
            instance: 0,
            ..Default::default()
        })
        .collect()
}

fn diffuse(base: Rgb, texture: Option<TextureRef>) -> Material {
    Material {
        base_color: base,
        base_color_texture: texture,
        metallic: 0.0,
        specular: 0.0,
        ..Material::default()
    }
}

#[test]
fn vertex_colours_multiply_the_base_colour() {
    let c = Vec4::new(1.0, 0.5, 0.25, 1.0);
    let albedo = albedo_at_centre(SceneDescription {
        triangles: quad(None, Some([c; 3])),
        materials: vec![diffuse(Rgb::splat(0.5), None)],
        ..Default::default()
    });
    assert!(
        (albedo - Rgb::new(0.5, 0.25, 0.125)).abs().max_element() < 1e-6,
        "{albedo}"
    );
}

#[test]
fn a_texture_on_the_second_uv_set_reads_it() {
    // Texel 0 black, texel 1 white (linear 1 in sRGB too); UV set 0 points
    // at texel 0 everywhere, set 1 at texel 1.
    let mut texture = Texture::new(2, 1, vec![[0, 0, 0, 255], [255, 255, 255, 255]]);
    (texture.wrap_s, texture.wrap_t) = (WrapMode::ClampToEdge, WrapMode::ClampToEdge);
    let slot = |tex_coord| TextureRef {
        texture: 0,
        tex_coord,
        transform: UvTransform::default(),
    };
    let albedo = |tex_coord| {
        albedo_at_centre(SceneDescription {
            triangles: quad(Some([Vec2::new(1.0, 0.5); 3]), None),
            materials: vec![diffuse(Rgb::splat(0.8), Some(slot(tex_coord)))],
            textures: vec![texture.clone()],
            ..Default::default()
        })
    };
    assert!(albedo(0).max_element() < 1e-6, "set 0: {}", albedo(0));
    assert!(
        (albedo(1) - Rgb::splat(0.8)).abs().max_element() < 1e-5,
        "set 1: {}",
        albedo(1)
    );
}

/// A material without textures has one BSDF, built once when the scene is
/// (`Scene::bsdf`'s per-material cache): it is the BSDF computed at a hit,
/// which white vertex colours force (they are read per hit), for every
/// kind of material.
#[test]
fn an_untextured_materials_bsdf_is_the_one_computed_at_each_hit() {
    let materials = [
        diffuse(Rgb::new(0.7, 0.5, 0.2), None),
        Material {
            base_color: Rgb::splat(0.9),
            metallic: 1.0,
            roughness: 0.0,
            ..Material::default()
        },
        Material {
            base_color: Rgb::new(0.3, 0.6, 0.9),
            metallic: 0.4,
            roughness: 0.35,
            ..Material::default()
        },
        Material {
            base_color: Rgb::splat(0.5),
            metallic: 0.0,
            roughness: 0.2,
            specular: 1.0,
            ..Material::default()
        },
        Material {
            transmission: 1.0,
            ior: 1.5,
            ..Material::default()
        },
    ];
    for m in materials {
        let bsdf = |colors| {
            let scene = Scene::build(SceneDescription {
                triangles: quad(None, colors),
                materials: vec![m.clone()],
                ..Default::default()
            });
            let hit = scene
                .intersect(&Ray::new(Vec3::new(0.25, 0.5, 1.0), -Vec3::Z))
                .expect("the quad");
            format!("{:?}", scene.bsdf(&hit))
        };
        assert_eq!(bsdf(None), bsdf(Some([Vec4::ONE; 3])), "{m:?}");
    }
}
