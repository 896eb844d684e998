//! Normal maps, through the whole pipeline: a glTF plane whose normal map
//! tilts every normal by the same angle (MikkTSpace tangents generated on
//! load, the file has no TANGENT) shades exactly as the same plane with
//! that tilted normal given as its vertex normals.

use photonmap::geometry::Ray;
use photonmap::glam::Vec3;
use photonmap::scene::{Camera, PunctualLight, SceneDescription, load_gltf};
use photonmap::{Budget, Image, Method, RenderControl, RenderSettings, Rgb, Scene};
use std::path::Path;

/// Writes a unit plane at z = 0 (normal +z, u along +x, v down the image
/// = along −y) with a 1×1 normal map of texel `rgb`, and loads it.
fn normal_mapped_plane(dir: &Path, rgb: [u8; 3]) -> SceneDescription {
    let positions: [[f32; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
    let uvs: [[f32; 2]; 4] = [[0., 1.], [1., 1.], [1., 0.], [0., 0.]];
    let indices: [u16; 6] = [0, 1, 2, 0, 2, 3];
    let mut bin: Vec<u8> = Vec::new();
    positions.iter().flatten().for_each(|v| bin.extend(v.to_le_bytes()));
    [[0f32, 0., 1.]; 4]
        .iter()
        .flatten()
        .for_each(|v| bin.extend(v.to_le_bytes()));
    uvs.iter().flatten().for_each(|v| bin.extend(v.to_le_bytes()));
    indices.iter().for_each(|v| bin.extend(v.to_le_bytes()));
    std::fs::write(dir.join("plane.bin"), &bin).unwrap();
    image::RgbImage::from_pixel(1, 1, image::Rgb(rgb))
        .save(dir.join("normal.png"))
        .unwrap();
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
            "indices": 3, "material": 0
        }]}],
        "materials": [{
            "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0},
            "normalTexture": {"index": 0}
        }],
        "textures": [{"source": 0}],
        "images": [{"uri": "normal.png"}],
        "buffers": [{"uri": "plane.bin", "byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 48},
            {"buffer": 0, "byteOffset": 96, "byteLength": 32},
            {"buffer": 0, "byteOffset": 128, "byteLength": 12}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ]
    });
    let path = dir.join("plane.gltf");
    std::fs::write(&path, serde_json::to_string(&gltf).unwrap()).unwrap();
    let mut desc = load_gltf(&path).unwrap();
    assert!(desc.warnings.is_empty(), "{:?}", desc.warnings);
    assert!(
        desc.world_triangles().all(|t| t.tangents.is_some()),
        "MikkTSpace tangents"
    );
    // Light from above and the +x side; a camera looking straight down.
    desc.lights.push(PunctualLight::Directional {
        direction: Vec3::new(-0.5, 0.0, -1.0).normalize(),
        irradiance: Rgb::splat(2.0),
    });
    desc.camera = Some(Camera::look_at(
        Vec3::new(0.5, 0.5, 2.0),
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::Y,
        0.4,
    ));
    desc
}

/// The same plane, its normals set to `n` and no normal map.
fn tilted_plane(mut desc: SceneDescription, n: Vec3) -> SceneDescription {
    desc.materials[0].normal_texture = None;
    desc.loosen_world_meshes();
    for t in &mut desc.triangles {
        (t.normals, t.tangents) = (Some([n; 3]), None);
    }
    desc
}

fn render(scene: &Scene) -> Image {
    let mut s = RenderSettings::for_scene(scene, Method::PathTracer);
    (s.width, s.height, s.budget) = (24, 18, Budget::Samples(8));
    photonmap::render(scene, &s, &RenderControl::default())
        .unwrap()
        .film
        .image()
}

#[test]
fn a_uniformly_tilting_normal_map_shades_as_the_tilted_normal() {
    let dir = tempfile::tempdir().unwrap();
    // 30° towards +u (+x): (x, z) = (sin 30°, cos 30°) encoded as (v+1)/2;
    // green 128 is y = +1/255, a tilt of 0.2° at most.
    let (sin, cos) = 30f32.to_radians().sin_cos();
    let enc = |v: f32| ((v + 1.0) / 2.0 * 255.0).round() as u8;
    let desc = normal_mapped_plane(dir.path(), [enc(sin), 128, enc(cos)]);
    let expected = Vec3::new(sin, 0.0, cos);

    let mapped = Scene::build(desc.clone());
    let hit = mapped
        .intersect(&Ray::new(Vec3::new(0.3, 0.6, 1.0), -Vec3::Z))
        .expect("the plane");
    assert!(
        (hit.n_shading - expected).length() < 0.01,
        "shading normal {} vs {expected}",
        hit.n_shading
    );

    let tilted = Scene::build(tilted_plane(desc.clone(), expected));
    let flat = Scene::build(tilted_plane(desc, Vec3::Z));
    let (a, b, c) = (render(&mapped), render(&tilted), render(&flat));
    let rel = |x: &Image, y: &Image| ((x.mean() - y.mean()).abs() / y.mean()).max_element();
    // cos(n, l) is 0.998 tilted and 0.894 flat: the map must matter …
    assert!(rel(&c, &b) > 0.08, "flat {:?} vs tilted {:?}", c.mean(), b.mean());
    // … and give the tilted plane's shading.
    assert!(rel(&a, &b) < 0.005, "mapped {:?} vs tilted {:?}", a.mean(), b.mean());
}

/// The mean of the middle half of `img` (away from the plane's edges,
/// where a photon disc would reach past the surface).
fn centre_mean(img: &Image) -> Vec3 {
    let (w, h) = (img.width, img.height);
    let mut sum = photonmap::glam::DVec3::ZERO;
    for y in h / 4..3 * h / 4 {
        for x in w / 4..3 * w / 4 {
            sum += img.pixels[(y * w + x) as usize].as_dvec3();
        }
    }
    (sum / f64::from((w / 2) * (h / 2))).as_vec3()
}

/// Photons land on the geometric surface, so their flux per area carries
/// `cos(n_g, l)` (0.894 here); the path tracer weighs light by the shading
/// normal, `cos(n_s, l)` = 0.998. The global map read at the plane (the
/// map's own view: one density estimate per pixel) must give the path
/// tracer's direct light: each photon weighed by `|wi·n_s| / |wi·n_g|`.
#[test]
fn photon_estimates_on_a_normal_mapped_plane_weigh_light_by_the_shading_normal() {
    let dir = tempfile::tempdir().unwrap();
    let (sin, cos) = 30f32.to_radians().sin_cos();
    let enc = |v: f32| ((v + 1.0) / 2.0 * 255.0).round() as u8;
    let mapped = Scene::build(normal_mapped_plane(dir.path(), [enc(sin), 128, enc(cos)]));
    let pt = render(&mapped);
    let mut s = RenderSettings::for_scene(&mapped, Method::PhotonMapper);
    (s.width, s.height, s.budget) = (24, 18, Budget::Samples(4));
    s.photon_mapper.visualize_global_map = true;
    s.photon_mapper.photons.global_photons = 200_000;
    let pm = photonmap::render(&mapped, &s, &RenderControl::default())
        .unwrap()
        .film
        .image();
    let (a, b) = (centre_mean(&pm), centre_mean(&pt));
    // Photon noise at 4 × 200k photons on a 1×1 plane is well under 1 %;
    // the geometric cosine would read 10 % low.
    let rel = ((a - b).abs() / b).max_element();
    assert!(rel < 0.02, "global map {a} vs path tracer {b}");
}

/// The largest relative difference between the 16-pixel tile means of
/// two images of the same size, and that of their whole-image means.
fn tile_and_mean_differences(x: &Image, y: &Image) -> (f32, f32) {
    let (tx, ty) = (x.downsample(16), y.downsample(16));
    let worst_tile = tx
        .pixels
        .iter()
        .zip(&ty.pixels)
        .map(|(a, b)| ((*a - *b).abs() / *b).max_element())
        .fold(0.0, f32::max);
    let mean = ((x.mean() - y.mean()).abs() / y.mean()).max_element() as f32;
    (worst_tile, mean)
}

/// A floor whose normal map ripples along u with slopes up to 50°, under
/// the uniform white environment, from a low three-quarter view: many
/// mapped normals lean past the light's horizon and some face away from
/// the camera. Its oracles are two independent renderers' images of the
/// same file, which agree with each other to 0.1 %: Mitsuba 3's
/// `normalmap` (1024 spp a half) and Blender Cycles 5.0.1 through
/// Blender's own glTF importer (1024 spp), both made by
/// `scripts/normal_map_scene.py`. Read without the normal map's shadowing
/// term the floor was 8 % brighter (with a black band where mapped
/// normals face away from the camera); every tile of 16 × 16 pixels must
/// be within 3 % of both.
#[test]
fn a_steep_normal_map_reads_as_mitsuba_and_cycles_read_it() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/normal-map");
    let scene = photonmap::load_scene(&dir.join("normal-map.gltf")).unwrap();
    let mut s = RenderSettings::for_scene(&scene, Method::PathTracer);
    (s.width, s.height, s.budget) = (192, 144, Budget::Samples(64));
    let ours = photonmap::render(&scene, &s, &RenderControl::default())
        .unwrap()
        .film
        .image();
    for oracle in ["ref", "cycles"] {
        let theirs = photonmap::image_io::read_image(&dir.join(format!("normal-map.{oracle}.exr"))).unwrap();
        let (tile, mean) = tile_and_mean_differences(&ours, &theirs);
        assert!(mean < 0.01, "{oracle}: means differ by {:.1} %", 100.0 * mean);
        assert!(tile < 0.03, "{oracle}: a tile differs by {:.1} %", 100.0 * tile);
    }
}
