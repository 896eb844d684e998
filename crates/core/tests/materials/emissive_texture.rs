//! An emissive texture scales the light an emitter gives, in every
//! technique that sees it: emitter hits, light samples (next-event
//! estimation) and emitted photons. A quad light whose texture is black on
//! one triangle and white on the other must light the floor exactly as the
//! same quad with only the white triangle emissive.

use photonmap::glam::{Vec2, Vec3};
use photonmap::material::{Material, TextureRef, UvTransform};
use photonmap::scene::{Camera, SceneDescription, Texture, TriangleDesc, WrapMode};
use photonmap::{Budget, Image, Method, RenderControl, RenderSettings, Rgb, Scene};

const EMISSION: f32 = 4.0;

fn triangle(positions: [Vec3; 3], uv: Vec2, material: u32) -> TriangleDesc {
    TriangleDesc {
        positions,
        uvs: Some([uv; 3]),
        material,
        ..Default::default()
    }
}

/// A grey floor at z = 0 under a unit quad light at z = 1 facing down; the
/// camera between them looks down at the floor (the light is behind it).
/// `light_materials`: the materials of the quad's two triangles (1 + i).
fn scene(light_materials: [Material; 2], textures: Vec<Texture>) -> Scene {
    let floor = [
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(2.0, -1.0, 0.0),
        Vec3::new(2.0, 2.0, 0.0),
        Vec3::new(-1.0, 2.0, 0.0),
    ];
    let q = [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
    ];
    // Clockwise seen from below: the quad's front faces the floor. Texel 0
    // (black) under triangle 1's UVs, texel 1 (white) under triangle 2's.
    let triangles = vec![
        triangle([floor[0], floor[1], floor[2]], Vec2::ZERO, 0),
        triangle([floor[0], floor[2], floor[3]], Vec2::ZERO, 0),
        triangle([q[0], q[2], q[1]], Vec2::new(0.25, 0.5), 1),
        triangle([q[0], q[3], q[2]], Vec2::new(0.75, 0.5), 2),
    ];
    let grey = Material {
        base_color: Rgb::splat(0.5),
        metallic: 0.0,
        specular: 0.0,
        ..Material::default()
    };
    let [a, b] = light_materials;
    Scene::build(SceneDescription {
        triangles,
        materials: vec![grey, a, b],
        textures,
        camera: Some(Camera::look_at(
            Vec3::new(0.5, 0.5, 0.9),
            Vec3::new(0.5, 0.5, 0.0),
            Vec3::Y,
            0.8,
        )),
        ..Default::default()
    })
}

/// A black, non-reflecting material emitting `emission` through `texture`.
fn emitter(emission: f32, texture: Option<TextureRef>) -> Material {
    Material {
        base_color: Rgb::ZERO,
        metallic: 0.0,
        specular: 0.0,
        emission: Rgb::splat(emission),
        emissive_texture: texture,
        ..Material::default()
    }
}

fn textured_light() -> Scene {
    let mut texture = Texture::new(2, 1, vec![[0, 0, 0, 255], [255, 255, 255, 255]]);
    (texture.wrap_s, texture.wrap_t) = (WrapMode::ClampToEdge, WrapMode::ClampToEdge);
    let slot = TextureRef {
        texture: 0,
        tex_coord: 0,
        transform: UvTransform::default(),
    };
    let m = emitter(EMISSION, Some(slot));
    scene([m.clone(), m], vec![texture])
}

fn half_light() -> Scene {
    scene([emitter(0.0, None), emitter(EMISSION, None)], Vec::new())
}

fn render(scene: &Scene, method: Method) -> Image {
    let mut s = RenderSettings::for_scene(scene, method);
    (s.width, s.height, s.budget) = (24, 24, Budget::Samples(16));
    photonmap::render(scene, &s, &RenderControl::default())
        .unwrap()
        .film
        .image()
}

fn assert_same_light(method: Method) {
    let (textured, half) = (render(&textured_light(), method), render(&half_light(), method));
    let (a, b) = (textured.mean(), half.mean());
    // Both light the floor with the same triangle; a technique that reads
    // the factor without the texture lights it with both (≈ 2×).
    let rel = ((a - b).abs() / b).max_element();
    assert!(b.min_element() > 0.01, "{method:?}: the floor is lit: {b}");
    assert!(rel < 0.03, "{method:?}: textured light {a} vs half light {b}");
}

#[test]
fn light_sampling_and_emitter_hits_read_the_emissive_texture() {
    assert_same_light(Method::PathTracer);
}

#[test]
fn emitted_photons_carry_the_emissive_texture() {
    assert_same_light(Method::PhotonMapper);
}

#[test]
fn the_hybrids_caustic_paths_and_light_samples_read_the_emissive_texture() {
    assert_same_light(Method::Hybrid);
}
