//! Loader tests: every kit scene loads as its README says; malformed files
//! give errors that name the file and the problem, never a panic.

use photonmap::scene::{Filter, Light, Mipmaps, SceneDescription, WrapMode, load_gltf};
use photonmap::{LoadError, Scene};
use std::path::{Path, PathBuf};

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes")
}

#[test]
fn every_kit_scene_loads() {
    // (scene, triangles, emissive triangles, point lights, has specular)
    let expect = [
        ("cornell-diffuse", 36, 2, 0, false),
        ("cornell-glass", 163_852, 2, 0, true),
        ("point-caustic", 81_926, 0, 1, true),
        ("sds", 81_948, 2, 0, true),
    ];
    for (name, tris, emissive, points, specular) in expect {
        let desc = load_gltf(&scenes_dir().join(format!("{name}.gltf"))).unwrap();
        assert!(desc.warnings.is_empty(), "{name}: {:?}", desc.warnings);
        assert_eq!(desc.image_size, Some((320, 240)), "{name}");
        let scene = Scene::build(desc);
        assert_eq!(scene.stats.triangles, tris, "{name}");
        assert_eq!(scene.stats.dropped_triangles, 0, "{name}");
        assert_eq!(scene.stats.emissive_triangles, emissive, "{name}");
        assert_eq!(scene.stats.point_lights, points, "{name}");
        assert_eq!(scene.has_specular(), specular, "{name}");
    }
}

#[test]
fn kit_conventions_are_followed() {
    let scene = photonmap::load_scene(&scenes_dir().join("cornell-glass.gltf")).unwrap();
    // Camera from the sidecar: position (0, 1, 3.95), looking down −Z, 38°.
    let c = &scene.camera;
    assert!((c.position - photonmap::glam::Vec3::new(0.0, 1.0, 3.95)).length() < 1e-6);
    assert!((c.forward() - photonmap::glam::Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
    assert!((c.yfov.to_degrees() - 38.0).abs() < 1e-4);
    // Light: emissiveFactor × strength = 17 × (1, 0.706, 0.235), facing down.
    let Light::Triangle { prim, le, area, .. } = scene.lights[0] else {
        panic!("expected an area light")
    };
    assert!(
        (le.x - 17.0).abs() < 1e-5 && (le.y - 12.0).abs() < 1e-4 && (le.z - 4.0).abs() < 1e-4,
        "{le:?}"
    );
    assert!(scene.geometric_normal(prim).y < -0.999, "emitter must face down");
    let total_area: f32 = scene
        .lights
        .iter()
        .map(|l| match l {
            Light::Triangle { area, .. } => *area,
            _ => 0.0,
        })
        .sum();
    assert!((total_area - 0.64 * 0.52).abs() < 1e-5, "{total_area} {area}");
    // Glass IOR from the file; the mirror is ideal specular.
    let glass = scene.materials().iter().find(|m| m.name == "glass").unwrap();
    assert!(glass.is_transmissive() && (glass.ior - 1.5).abs() < 1e-6);
    assert!(
        scene
            .materials()
            .iter()
            .find(|m| m.name == "mirror")
            .unwrap()
            .is_ideal_specular()
    );
    // Sphere instancing: node scale 0.42 about (0.55, 0.421, 0.3).
    let b = scene.bounds;
    assert!((b.max.y - 2.0).abs() < 1e-5 && (b.min.x + 1.3).abs() < 1e-5);
}

#[test]
fn point_light_is_radiant_intensity() {
    let scene = photonmap::load_scene(&scenes_dir().join("point-caustic.gltf")).unwrap();
    let Some(Light::Point { position, intensity }) = scene.lights.first().copied() else {
        panic!("no point light")
    };
    assert!((position - photonmap::glam::Vec3::new(-1.45, 0.95, 0.35)).length() < 1e-6);
    // color × intensity = 12 × (1, 0.933, 0.833).
    assert!((intensity.x - 12.0).abs() < 1e-5 && (intensity.z - 10.0).abs() < 1e-4);
}

/// Copies a kit scene into a temp dir so tests can break it.
fn broken_copy(dir: &Path, name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let src = std::fs::read_to_string(scenes_dir().join(format!("{name}.gltf"))).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&src).unwrap();
    edit(&mut json);
    let p = dir.join(format!("{name}.gltf"));
    std::fs::write(&p, serde_json::to_string(&json).unwrap()).unwrap();
    std::fs::copy(
        scenes_dir().join(format!("{name}.bin")),
        dir.join(format!("{name}.bin")),
    )
    .unwrap();
    p
}

fn error_of(p: &Path) -> String {
    let e = load_gltf(p).expect_err("expected an error");
    let msg = e.to_string();
    assert!(
        msg.contains(&p.display().to_string()),
        "error must name the file: {msg}"
    );
    msg
}

#[test]
fn malformed_files_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();

    // Truncated JSON.
    let src = std::fs::read(scenes_dir().join("cornell-diffuse.gltf")).unwrap();
    let p = d.join("truncated.gltf");
    std::fs::write(&p, &src[..src.len() / 2]).unwrap();
    let msg = error_of(&p);
    assert!(msg.contains("not a valid glTF"), "{msg}");

    // Not JSON at all / wrong GLB magic and truncated GLB.
    let p = d.join("garbage.glb");
    std::fs::write(&p, b"glTF\x02\x00\x00\x00\xff\xff").unwrap();
    error_of(&p);
    let p = d.join("garbage.gltf");
    std::fs::write(&p, b"\x00\x01binary junk").unwrap();
    error_of(&p);

    // Missing file.
    let p = d.join("nope.gltf");
    assert!(matches!(load_gltf(&p), Err(LoadError::Io { .. })));
    error_of(&p);

    // Missing .bin.
    let p = broken_copy(d, "cornell-diffuse", |_| {});
    std::fs::remove_file(d.join("cornell-diffuse.bin")).unwrap();
    let msg = error_of(&p);
    assert!(msg.contains("cornell-diffuse.bin"), "{msg}");
}

#[test]
fn broken_references_and_accessors_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();

    // Short buffer: the file declares more bytes than the .bin has.
    let p = broken_copy(d, "cornell-diffuse", |j| {
        j["buffers"][0]["byteLength"] = 1_000_000.into()
    });
    let msg = error_of(&p);
    assert!(msg.contains("shorter"), "{msg}");

    // Accessor index out of range (JSON reference).
    let p = broken_copy(d, "cornell-diffuse", |j| {
        j["meshes"][0]["primitives"][0]["indices"] = 999.into()
    });
    let msg = error_of(&p);
    assert!(msg.contains("accessor 999"), "{msg}");

    // Vertex indices out of range: point the index accessor at the position data
    // (float bits read as huge u32 indices).
    let p = broken_copy(d, "cornell-diffuse", |j| {
        let pos = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
            .as_u64()
            .unwrap() as usize;
        let view = j["accessors"][pos]["bufferView"].clone();
        let idx = j["meshes"][0]["primitives"][0]["indices"].as_u64().unwrap() as usize;
        j["accessors"][idx]["bufferView"] = view;
    });
    let msg = error_of(&p);
    assert!(msg.contains("out of range"), "{msg}");

    // An accessor that runs past the end of its buffer view.
    let p = broken_copy(d, "cornell-diffuse", |j| {
        let pos = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
            .as_u64()
            .unwrap() as usize;
        j["accessors"][pos]["count"] = 100_000.into();
    });
    error_of(&p);
}

#[test]
fn versions_and_extensions_are_checked_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();

    // glTF 7.0, or a file that needs more than 2.0, is refused; 2.1 reads.
    for (version, min, refused) in [
        ("7.0", None, Some("7.0")),
        ("2.1", Some("2.1"), Some("minVersion")),
        ("two", None, Some("MAJOR.MINOR")),
        ("2.1", None, None),
        ("2.0", Some("2.0"), None),
    ] {
        let p = broken_copy(d, "cornell-diffuse", |j| {
            j["asset"]["version"] = version.into();
            if let Some(m) = min {
                j["asset"]["minVersion"] = m.into();
            }
        });
        match refused {
            Some(what) => {
                let msg = error_of(&p);
                assert!(msg.contains(what) && msg.contains("asset."), "{version} {min:?}: {msg}");
            }
            None => assert!(load_gltf(&p).is_ok(), "{version} {min:?}"),
        }
    }

    // A required extension we do not support is refused by name…
    let p = broken_copy(d, "cornell-diffuse", |j| {
        j["extensionsRequired"] = serde_json::json!(["KHR_draco_mesh_compression"]);
        j["extensionsUsed"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    });
    let msg = error_of(&p);
    assert!(
        msg.contains("KHR_draco_mesh_compression") && msg.contains("does not support"),
        "{msg}"
    );

    // …an unknown optional one is only a warning, and a required one we
    // support is accepted.
    let p = broken_copy(d, "cornell-diffuse", |j| {
        j["extensionsUsed"] = serde_json::json!(["EXT_unknown_thing", "KHR_materials_specular"]);
        j["extensionsRequired"] = serde_json::json!(["KHR_materials_specular"]);
    });
    let desc = load_gltf(&p).unwrap();
    assert!(
        desc.warnings.iter().any(|w| w.contains("EXT_unknown_thing")),
        "{:?}",
        desc.warnings
    );
}

#[test]
fn missing_normals_are_computed_and_no_camera_gets_a_default() {
    let dir = tempfile::tempdir().unwrap();
    let p = broken_copy(dir.path(), "cornell-diffuse", |j| {
        for m in j["meshes"].as_array_mut().unwrap() {
            m["primitives"][0]["attributes"]
                .as_object_mut()
                .unwrap()
                .remove("NORMAL");
        }
        j["nodes"].as_array_mut().unwrap().retain(|n| n.get("camera").is_none());
        let n = j["nodes"].as_array().unwrap().len();
        j["scenes"][0]["nodes"] = (0..n).collect::<Vec<_>>().into();
    });
    let scene = photonmap::load_scene(&p).unwrap();
    assert_eq!(scene.stats.triangles, 36);
    // Default camera frames the bounds: looks at their centre from the
    // three-quarter direction, outside them.
    let c = scene.camera;
    let to_centre = (scene.bounds.center() - c.position).normalize();
    assert!((c.forward() - to_centre).length() < 1e-5);
    assert!((c.forward() + photonmap::scene::Camera::FRAMING_DIRECTION).length() < 1e-5);
    assert!((c.position - scene.bounds.center()).length() > scene.bounds.radius());
}

/// A PNG whose header declares `w × h` pixels and has no pixel data.
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    fn crc32(data: &[u8]) -> u32 {
        let mut c = !0u32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            }
        }
        !c
    }
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]); // 8-bit RGBA
    let mut out = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    out.extend(13u32.to_be_bytes());
    out.extend(&ihdr);
    out.extend(crc32(&ihdr).to_be_bytes());
    out.extend(0u32.to_be_bytes());
    out.extend(b"IEND");
    out.extend(crc32(b"IEND").to_be_bytes());
    out
}

/// A texture that is missing, not an image or too big to decode does not
/// refuse the model (Blender and the web viewers load it): the file loads
/// with a warning naming the image and the material's slot, and the slot
/// reads a placeholder — a magenta and black checker for colour, a flat
/// normal map for a normal texture, so the rest of the material renders
/// as its factors say. `--strict` (the CLI) refuses such a file.
#[test]
fn bad_textures_load_as_placeholders_with_a_warning_naming_the_image_and_material() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("notimage.png"), "this is not a picture").unwrap();
    std::fs::write(d.join("huge.png"), png_header_only(200_000, 200_000)).unwrap();
    for uri in ["missing.png", "notimage.png", "huge.png"] {
        for slot in ["baseColorTexture", "normalTexture"] {
            let p = broken_copy(d, "cornell-diffuse", |j| {
                j["images"] = serde_json::json!([{ "uri": uri }]);
                j["textures"] = serde_json::json!([{ "source": 0 }]);
                let m = &mut j["materials"][0];
                match slot {
                    "normalTexture" => m["normalTexture"] = serde_json::json!({ "index": 0 }),
                    _ => m["pbrMetallicRoughness"]["baseColorTexture"] = serde_json::json!({ "index": 0 }),
                }
            });
            let desc = load_gltf(&p).unwrap_or_else(|e| panic!("{uri} {slot}: {e}"));
            let name = &desc.materials[0].name;
            assert_eq!(desc.missing_textures.len(), 1, "{uri} {slot}");
            let problem = &desc.missing_textures[0];
            assert!(
                problem.contains(uri) && problem.contains(slot) && problem.contains(name.as_str()),
                "{problem}"
            );
            assert!(
                desc.warnings.iter().any(|w| w.contains(problem.as_str())),
                "{:?}",
                desc.warnings
            );
            let m = &desc.materials[0];
            let t = match slot {
                "normalTexture" => &desc.textures[m.normal_texture.expect("a placeholder").texture],
                _ => &desc.textures[m.base_color_texture.expect("a placeholder").texture],
            };
            let want = if slot == "normalTexture" { (1, 1) } else { (8, 8) };
            assert_eq!((t.width, t.height), want, "{uri} {slot}");
        }
    }
}

#[test]
fn samplers_set_each_textures_filter_and_wrap_modes() {
    let dir = tempfile::tempdir().unwrap();
    image::RgbaImage::from_pixel(2, 2, image::Rgba([200, 100, 50, 255]))
        .save(dir.path().join("t.png"))
        .unwrap();
    let p = broken_copy(dir.path(), "cornell-diffuse", |j| {
        j["images"] = serde_json::json!([{ "uri": "t.png" }]);
        // NEAREST = 9728, LINEAR = 9729; CLAMP_TO_EDGE = 33071,
        // MIRRORED_REPEAT = 33648.
        j["samplers"] = serde_json::json!([
            { "magFilter": 9728, "minFilter": 9728, "wrapS": 33071, "wrapT": 33648 },
            { "magFilter": 9729, "minFilter": 9985 },
            {}
        ]);
        j["textures"] = serde_json::json!([
            { "source": 0, "sampler": 0 },
            { "source": 0, "sampler": 1 },
            { "source": 0, "sampler": 2 },
            { "source": 0 }
        ]);
        for (m, t) in [(0, 0), (1, 1), (2, 2), (3, 3)] {
            j["materials"][m]["pbrMetallicRoughness"]["baseColorTexture"] = serde_json::json!({ "index": t });
        }
    });
    let desc = load_gltf(&p).unwrap();
    let got: Vec<_> = desc.textures.iter().map(|t| (t.filter, t.wrap_s, t.wrap_t)).collect();
    let linear_repeat = (Filter::Linear, WrapMode::Repeat, WrapMode::Repeat);
    assert_eq!(
        got,
        [
            (Filter::Nearest, WrapMode::ClampToEdge, WrapMode::MirroredRepeat),
            linear_repeat,
            linear_repeat,
            linear_repeat
        ]
    );
    // minFilter: NEAREST → no mipmaps, LINEAR_MIPMAP_NEAREST → the
    // nearest level, absent → trilinear.
    let mips: Vec<_> = desc.textures.iter().map(|t| t.mipmaps).collect();
    assert_eq!(mips, [Mipmaps::Off, Mipmaps::Nearest, Mipmaps::Linear, Mipmaps::Linear]);
}

#[test]
fn cameras_are_named_by_their_nodes_and_never_alike() {
    let dir = tempfile::tempdir().unwrap();
    let p = broken_copy(dir.path(), "cornell-diffuse", |j| {
        for name in [Some("side"), Some("side"), None] {
            let mut node = serde_json::json!({ "camera": 0, "translation": [0.5, 1.0, 4.0] });
            if let Some(n) = name {
                node["name"] = n.into();
            }
            j["nodes"].as_array_mut().unwrap().push(node);
            let n = j["nodes"].as_array().unwrap().len() - 1;
            j["scenes"][0]["nodes"].as_array_mut().unwrap().push(n.into());
        }
    });
    let scene = photonmap::Scene::build(load_gltf(&p).unwrap());
    let names: Vec<&str> = scene.cameras.iter().map(|(n, _)| n.as_str()).collect();
    // The file's own camera node is "camera"; the unnamed node takes its
    // camera object's name, also "camera".
    assert_eq!(names, ["camera", "side", "side 2", "camera 2"]);
}

#[test]
fn every_perspective_camera_is_kept_with_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let p = broken_copy(dir.path(), "cornell-diffuse", |j| {
        let cams = j["cameras"].as_array().unwrap().len();
        j["cameras"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({ "type": "perspective", "name": "second", "perspective": { "yfov": 0.5, "znear": 0.1 } }));
        j["nodes"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({ "camera": cams, "translation": [0.0, 1.0, 5.0] }));
        let n = j["nodes"].as_array().unwrap().len() - 1;
        j["scenes"][0]["nodes"].as_array_mut().unwrap().push(n.into());
    });
    let scene = photonmap::Scene::build(load_gltf(&p).unwrap());
    assert_eq!(scene.cameras.len(), 2, "{:?}", scene.cameras);
    assert_eq!(scene.cameras[0].1, scene.camera, "the first is the scene camera");
    assert_eq!(scene.cameras[1].0, "second");
    assert!((scene.cameras[1].1.yfov - 0.5).abs() < 1e-6);
    assert!((scene.cameras[1].1.position - photonmap::glam::Vec3::new(0.0, 1.0, 5.0)).length() < 1e-5);
}

#[test]
fn alpha_modes_are_read_and_a_bad_cutoff_is_repaired_with_a_warning() {
    use photonmap::material::AlphaMode;
    let dir = tempfile::tempdir().unwrap();
    let p = broken_copy(dir.path(), "cornell-diffuse", |j| {
        let m = &mut j["materials"];
        m[0]["alphaMode"] = "MASK".into();
        m[0]["alphaCutoff"] = 1.5.into();
        m[1]["alphaMode"] = "BLEND".into();
        m[1]["pbrMetallicRoughness"]["baseColorFactor"] = serde_json::json!([1.0, 1.0, 1.0, 0.25]);
    });
    let desc = load_gltf(&p).unwrap();
    assert_eq!(desc.materials[0].alpha_mode, AlphaMode::Mask { cutoff: 1.0 });
    assert!(
        desc.warnings.iter().any(|w| w.contains("alphaCutoff 1.5")),
        "{:?}",
        desc.warnings
    );
    assert_eq!(desc.materials[1].alpha_mode, AlphaMode::Blend);
    assert_eq!(desc.materials[1].alpha, 0.25);
    assert_eq!(desc.materials[2].alpha_mode, AlphaMode::Opaque);
}

/// One mesh under two nodes: decoded once, placed twice — the second copy
/// is the first moved by the nodes' offset, triangle for triangle.
#[test]
fn a_mesh_under_two_nodes_is_placed_by_each() {
    let dir = tempfile::tempdir().unwrap();
    let one = load_gltf(&broken_copy(dir.path(), "cornell-diffuse", |_| {})).unwrap();
    let p = broken_copy(dir.path(), "cornell-diffuse", |j| {
        let mut node = j["nodes"][6].clone();
        assert_eq!(node["name"], "short_box");
        node["name"] = "short_box_2".into();
        node["translation"] = serde_json::json!([0.45, 0.3, -0.45]);
        j["nodes"].as_array_mut().unwrap().push(node);
        let n = j["nodes"].as_array().unwrap().len() - 1;
        j["scenes"][0]["nodes"].as_array_mut().unwrap().push(n.into());
    });
    let two = load_gltf(&p).unwrap();
    let box_of = |d: &photonmap::scene::SceneDescription, id: u32| -> Vec<[photonmap::glam::Vec3; 3]> {
        d.world_triangles()
            .filter(|t| t.instance == id)
            .map(|t| t.positions)
            .collect()
    };
    // Instances are numbered from 1 in node order, one per primitive:
    // the short box (node 6, one primitive) is the 7th.
    let short = 7;
    let first = box_of(&two, short);
    let copy: Vec<_> = two
        .world_triangles()
        .skip(one.world_triangles().count())
        .map(|t| t.positions)
        .collect();
    assert_eq!(
        two.world_triangles().count(),
        one.world_triangles().count() + first.len()
    );
    assert_eq!(first.len(), copy.len());
    let offset = photonmap::glam::Vec3::new(0.0, 0.0, -0.8);
    for (a, b) in first.iter().zip(&copy) {
        for k in 0..3 {
            assert!((a[k] + offset - b[k]).length() < 1e-5, "{a:?} + {offset:?} vs {b:?}");
        }
    }
}

/// A quad (two triangles, normal +z) written with `KHR_mesh_quantization`
/// encodings — positions as normalized shorts under a node scale, normals
/// as normalized bytes, TEXCOORD_0 as plain (not normalized) bytes — or
/// as floats, into `dir`; returns the file's path.
fn quad_file(dir: &Path, quantized: bool) -> PathBuf {
    let corners: [[f32; 3]; 4] = [[-1., -1., 0.], [1., -1., 0.], [1., 1., 0.], [-1., 1., 0.]];
    let uvs: [[f32; 2]; 4] = [[0., 1.], [1., 1.], [1., 0.], [0., 0.]];
    let mut bin: Vec<u8> = Vec::new();
    // Each attribute padded to a 4-byte stride, as glTF requires.
    let (pos_type, nrm_type, uv_type, strides) = if quantized {
        for c in corners {
            c.iter().for_each(|&v| bin.extend(((v * 32767.0) as i16).to_le_bytes()));
            bin.extend([0, 0]);
        }
        for _ in 0..4 {
            bin.extend([0u8, 0, 127, 0]);
        }
        for uv in uvs {
            bin.extend([uv[0] as i8 as u8, uv[1] as i8 as u8, 0, 0]);
        }
        (5122, 5120, 5120, [8, 4, 4])
    } else {
        corners.iter().flatten().for_each(|v| bin.extend(v.to_le_bytes()));
        [[0f32, 0., 1.]; 4]
            .iter()
            .flatten()
            .for_each(|v| bin.extend(v.to_le_bytes()));
        uvs.iter().flatten().for_each(|v| bin.extend(v.to_le_bytes()));
        (5126, 5126, 5126, [12, 12, 8])
    };
    let at = [0, 4 * strides[0], 4 * (strides[0] + strides[1])];
    let index_at = 4 * strides.iter().sum::<usize>();
    [0u16, 1, 2, 0, 2, 3].iter().for_each(|v| bin.extend(v.to_le_bytes()));
    let name = if quantized { "quantized" } else { "float" };
    std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
    let view = |i: usize| serde_json::json!({"buffer": 0, "byteOffset": at[i], "byteLength": 4 * strides[i], "byteStride": strides[i]});
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_mesh_quantization"],
        "extensionsRequired": ["KHR_mesh_quantization"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "scale": [1.5, 1.5, 1.5]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3}]}],
        "buffers": [{"uri": format!("{name}.bin"), "byteLength": bin.len()}],
        "bufferViews": [view(0), view(1), view(2), {"buffer": 0, "byteOffset": index_at, "byteLength": 12}],
        "accessors": [
            {"bufferView": 0, "componentType": pos_type, "normalized": quantized, "count": 4, "type": "VEC3",
             "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": nrm_type, "normalized": quantized, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": uv_type, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ]
    });
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_string(&gltf).unwrap()).unwrap();
    path
}

#[test]
fn quantized_attributes_load_as_their_float_equivalents() {
    let dir = tempfile::tempdir().unwrap();
    let float = load_gltf(&quad_file(dir.path(), false)).unwrap();
    let quantized = load_gltf(&quad_file(dir.path(), true)).unwrap();
    assert!(quantized.warnings.is_empty(), "{:?}", quantized.warnings);
    assert_eq!(float.world_triangles().count(), 2);
    assert_eq!(quantized.world_triangles().count(), 2);
    for (f, q) in float.world_triangles().zip(quantized.world_triangles()) {
        for i in 0..3 {
            assert!(
                (f.positions[i] - q.positions[i]).abs().max_element() < 1e-6,
                "{f:?} / {q:?}"
            );
            assert!(f.positions[i].x.abs() == 1.5, "the node's scale applies");
            let (fnrm, qnrm) = (f.normals.unwrap()[i], q.normals.unwrap()[i]);
            assert!((fnrm - qnrm.normalize()).abs().max_element() < 1e-6);
            assert_eq!(f.uvs.unwrap()[i], q.uvs.unwrap()[i]);
        }
    }
}

/// A bumpy 8×8 grid (128 triangles, normals, UVs, a 4×4 normal map whose
/// tangents MikkTSpace makes) placed by three nodes: as authored, turned
/// and squashed, and mirrored. Written into `dir`; returns the path.
fn placed_grid_file(dir: &Path) -> PathBuf {
    let n = 8usize;
    let mut bin: Vec<u8> = Vec::new();
    let (mut positions, mut normals, mut uvs) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (i as f32 / n as f32 - 0.5, j as f32 / n as f32 - 0.5);
            let y = 0.1 * (6.0 * x).sin() * (5.0 * z).cos();
            let (dx, dz) = (
                0.6 * (6.0 * x).cos() * (5.0 * z).cos(),
                -0.5 * (6.0 * x).sin() * (5.0 * z).sin(),
            );
            let len = (dx * dx + 1.0 + dz * dz).sqrt();
            positions.extend([x, y, z]);
            normals.extend([-dx / len, 1.0 / len, -dz / len]);
            uvs.extend([i as f32 / n as f32, j as f32 / n as f32]);
        }
    }
    let mut indices: Vec<u16> = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let v = (j * (n + 1) + i) as u16;
            let w = v + (n + 1) as u16;
            indices.extend([v, w, v + 1, v + 1, w, w + 1]);
        }
    }
    let vertices = (n + 1) * (n + 1);
    for v in positions.iter().chain(&normals).chain(&uvs) {
        bin.extend(v.to_le_bytes());
    }
    indices.iter().for_each(|v| bin.extend(v.to_le_bytes()));
    std::fs::write(dir.join("grid.bin"), &bin).unwrap();
    let texels = image::RgbImage::from_fn(4, 4, |x, y| image::Rgb([90 + 40 * x as u8, 100 + 30 * y as u8, 230]));
    texels.save(dir.join("bumps.png")).unwrap();
    let (p, nrm, uv) = (0, 12 * vertices, 24 * vertices);
    let idx = 32 * vertices;
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0},
            {"mesh": 0, "translation": [1.5, 0.2, 0.0], "rotation": [0.0, 0.3428978, 0.0, 0.9393727], "scale": [1.3, 0.6, 0.9]},
            {"mesh": 0, "translation": [-1.5, 0.0, 0.3], "scale": [-1.0, 1.0, 1.0]}
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"metallicFactor": 0.0}, "normalTexture": {"index": 0}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "bumps.png"}],
        "buffers": [{"uri": "grid.bin", "byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": p, "byteLength": 12 * vertices},
            {"buffer": 0, "byteOffset": nrm, "byteLength": 12 * vertices},
            {"buffer": 0, "byteOffset": uv, "byteLength": 8 * vertices},
            {"buffer": 0, "byteOffset": idx, "byteLength": 2 * indices.len()}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": vertices, "type": "VEC3",
             "min": [-0.5, -0.1, -0.5], "max": [0.5, 0.1, 0.5]},
            {"bufferView": 1, "componentType": 5126, "count": vertices, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": vertices, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": indices.len(), "type": "SCALAR"}
        ]
    });
    let path = dir.join("grid.gltf");
    std::fs::write(&path, serde_json::to_string(&gltf).unwrap()).unwrap();
    path
}

/// Issue 14's instancing: a mesh placed by several nodes is stored once
/// and placed by transforms, not copied per node.
#[test]
fn a_mesh_placed_by_many_nodes_is_stored_once() {
    let dir = tempfile::tempdir().unwrap();
    let desc = load_gltf(&placed_grid_file(dir.path())).unwrap();
    assert!(desc.warnings.is_empty(), "{:?}", desc.warnings);
    assert!(
        desc.world_triangles().next().is_none(),
        "no copies: {} triangles",
        desc.world_triangles().count()
    );
    assert_eq!(desc.meshes.len(), 1);
    assert_eq!(desc.meshes[0].triangles.len(), 128);
    assert_eq!(desc.instances.len(), 3);
    assert!(desc.meshes[0].tangents.is_some(), "tangents made once, in object space");
    let scene = Scene::build(desc);
    assert_eq!(scene.stats.triangles, 3 * 128, "placed triangles are counted");
    assert_eq!((scene.stats.instances, scene.stats.instanced_triangles), (3, 3 * 128));
    assert_eq!(scene.accel.len(), 128, "stored once");
}

/// A load reports each primitive placement (its corners) as it decodes it, then the
/// BVH and the rest, and ends done (what the viewer's progress bar reads).
#[test]
fn a_load_reports_its_progress_to_the_end() {
    use photonmap::progress::{LoadProgress, LoadStage};
    let dir = tempfile::tempdir().unwrap();
    let path = placed_grid_file(dir.path());
    let progress = LoadProgress::new();
    let desc = photonmap::scene::load_gltf_with_progress(&path, &progress).unwrap();
    let corners = 3 * 128 * 3;
    assert_eq!(
        progress.get(),
        (LoadStage::Meshes, corners, corners),
        "three placements of 128 triangles"
    );
    assert_eq!(progress.describe(), "decoding meshes 100 %");
    let scene = Scene::build_reporting(desc, &progress);
    assert_eq!((progress.get(), progress.fraction()), ((LoadStage::Done, 1, 1), 1.0));
    assert_eq!(scene.stats.instances, 3);
}

/// [`placed_grid_file`] as loaded, and with every placement written out
/// as world-space triangles.
fn placed_grid_and_written_out(dir: &Path) -> (SceneDescription, SceneDescription) {
    let desc = load_gltf(&placed_grid_file(dir)).unwrap();
    let mut flat = desc.clone();
    flat.flatten_instances();
    (desc, flat)
}

/// The oracle for instancing: the scene with every placement written out
/// as world-space triangles (what the loader made before instancing).
/// Every ray finds the same surface in both — point, distance, normals
/// (the normal map's tangent frame included), UVs — under a rotation with
/// a non-uniform scale and under a mirror; shadow rays agree too.
#[test]
fn placed_meshes_shade_like_their_copies_written_out() {
    use photonmap::geometry::Ray;
    use photonmap::glam::Vec3;
    let dir = tempfile::tempdir().unwrap();
    let (desc, flat) = placed_grid_and_written_out(dir.path());
    assert_eq!((flat.world_triangles().count(), flat.instances.len()), (3 * 128, 0));
    let (placed, flat) = (Scene::build(desc), Scene::build(flat));
    let mut rng = photonmap::rng::Rng::for_key(3, 0, 0);
    let mut hits = 0;
    for _ in 0..4000 {
        let o = photonmap::sampling::uniform_sphere(rng.uniform2()) * 4.0;
        let target = Vec3::new(
            rng.uniform() * 4.0 - 2.0,
            rng.uniform() * 0.6 - 0.3,
            rng.uniform() * 2.0 - 1.0,
        );
        let ray = Ray::new(o, (target - o).normalize());
        match (placed.intersect(&ray), flat.intersect(&ray)) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                hits += 1;
                assert!(
                    (a.t - b.t).abs() < 1e-4 && (a.p - b.p).length() < 1e-4,
                    "{a:?} vs {b:?}"
                );
                assert!(a.n_geo.dot(b.n_geo) > 0.99999, "{} vs {}", a.n_geo, b.n_geo);
                assert!(
                    a.n_shading.dot(b.n_shading) > 0.9999,
                    "{} vs {}",
                    a.n_shading,
                    b.n_shading
                );
                let (ua, ub) = (placed.uv(&a), flat.uv(&b));
                assert!((ua - ub).length() < 1e-4, "{ua} vs {ub}");
                let back = a.p + a.n_geo * 1e-3;
                let to_origin = o - back;
                assert_eq!(
                    placed.occluded(back, to_origin, 1.0),
                    flat.occluded(back, to_origin, 1.0)
                );
            }
            (a, b) => panic!("placed {a:?} vs written out {b:?}"),
        }
    }
    assert!(hits > 1000, "{hits} hits");
}

/// A stored photon's normal bytes come from the hit's shading record
/// when the normal is the slot's own (`Scene::encoded_normal`): they must
/// be the normal's encoding, on either side, on placed copies (encoded
/// afresh) and written-out ones (read from the record) alike.
#[test]
fn photon_normal_bytes_are_the_normals_encoding_placed_or_not() {
    use photonmap::codec::encode_direction;
    use photonmap::geometry::Ray;
    use photonmap::glam::Vec3;
    let dir = tempfile::tempdir().unwrap();
    let (desc, flat) = placed_grid_and_written_out(dir.path());
    let mut rng = photonmap::rng::Rng::for_key(8, 0, 0);
    for scene in [Scene::build(desc), Scene::build(flat)] {
        let mut hits = 0;
        for _ in 0..2000 {
            let o = photonmap::sampling::uniform_sphere(rng.uniform2()) * 4.0;
            let target = Vec3::new(rng.uniform() * 4.0 - 2.0, 0.0, rng.uniform() * 2.0 - 1.0);
            let Some(hit) = scene.intersect(&Ray::new(o, (target - o).normalize())) else {
                continue;
            };
            hits += 1;
            for n in [hit.n_geo, -hit.n_geo, hit.n_shading, -o.normalize()] {
                assert_eq!(scene.encoded_normal(&hit, n), encode_direction(n), "{n} at {hit:?}");
            }
        }
        assert!(hits > 500, "{hits} hits");
    }
}

/// KHR_materials_pbrSpecularGlossiness becomes metallic-roughness with a
/// specular layer whose F0 is the specular colour: base colour = diffuse
/// (its alpha the coverage), metallic 0, roughness = 1 − glossiness (a
/// texture's glossiness, in its alpha, made a roughness texture), the
/// texture's RGB the specular colour texture.
#[test]
fn specular_glossiness_converts_to_metallic_roughness_with_its_specular_colour() {
    let dir = tempfile::tempdir().unwrap();
    // Glossiness 1 in the left texel, 0 in the right.
    image::RgbaImage::from_fn(2, 1, |x, _| image::Rgba([200, 150, 100, if x == 0 { 255 } else { 0 }]))
        .save(dir.path().join("sg.png"))
        .unwrap();
    let p = broken_copy(dir.path(), "cornell-diffuse", |j| {
        j["extensionsUsed"] = serde_json::json!(["KHR_materials_pbrSpecularGlossiness"]);
        j["extensionsRequired"] = serde_json::json!(["KHR_materials_pbrSpecularGlossiness"]);
        j["images"] = serde_json::json!([{ "uri": "sg.png" }]);
        j["textures"] = serde_json::json!([{ "source": 0 }]);
        j["materials"][0]["extensions"] = serde_json::json!({"KHR_materials_pbrSpecularGlossiness": {
            "diffuseFactor": [0.2, 0.4, 0.6, 0.5], "specularFactor": [0.9, 0.6, 0.3], "glossinessFactor": 0.8
        }});
        j["materials"][1]["extensions"] = serde_json::json!({"KHR_materials_pbrSpecularGlossiness": {
            "glossinessFactor": 0.8, "specularGlossinessTexture": {"index": 0}
        }});
    });
    let desc = load_gltf(&p).unwrap();
    let close = |a: photonmap::Rgb, b: [f32; 3]| (a - photonmap::Rgb::from(b)).abs().max_element() < 1e-5;
    let m = &desc.materials[0];
    assert!(close(m.base_color, [0.2, 0.4, 0.6]) && m.alpha == 0.5, "{m:?}");
    assert_eq!((m.metallic, m.specular), (0.0, 1.0));
    assert!((m.roughness - 0.2).abs() < 1e-6);
    // F0 = ((η−1)/(η+1))² × specular colour = the file's specular colour.
    let r = ((m.ior - 1.0) / (m.ior + 1.0)).powi(2);
    assert!(
        close(m.specular_color * r, [0.9, 0.6, 0.3]),
        "{:?}",
        m.specular_color * r
    );
    assert!(m.metallic_roughness_texture.is_none() && m.specular_color_texture.is_none());

    let m = &desc.materials[1];
    assert_eq!(m.roughness, 1.0, "the texture holds the roughness");
    let rough = &desc.textures[m.metallic_roughness_texture.expect("a roughness texture").texture];
    let at = |u: f32| rough.sample(photonmap::glam::Vec2::new(u, 0.5), false);
    // 1 − 0.8 × 1 and 1 − 0.8 × 0, read at the texel centres; metallic 0.
    assert!((at(0.25).y - 0.2).abs() < 0.005 && (at(0.75).y - 1.0).abs() < 0.005);
    assert_eq!(at(0.25).z, 0.0);
    let spec = &desc.textures[m.specular_color_texture.expect("the specular colour").texture];
    assert!((spec.sample(photonmap::glam::Vec2::new(0.25, 0.5), false).x - 200.0 / 255.0).abs() < 1e-3);
}

/// A file may require KHR_materials_unlit; its materials say so.
#[test]
fn unlit_materials_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let p = broken_copy(dir.path(), "cornell-diffuse", |j| {
        j["extensionsUsed"] = serde_json::json!(["KHR_materials_unlit"]);
        j["extensionsRequired"] = serde_json::json!(["KHR_materials_unlit"]);
        j["materials"][1]["extensions"] = serde_json::json!({"KHR_materials_unlit": {}});
    });
    let desc = load_gltf(&p).unwrap();
    let unlit: Vec<bool> = desc.materials.iter().map(|m| m.unlit).collect();
    assert_eq!(unlit, [false, true, false, false]);
}

/// A scene's extras may name a uniform environment (the sun-window
/// scene's sky); a malformed one is ignored with a warning.
#[test]
fn scene_extras_may_name_a_uniform_environment() {
    let dir = tempfile::tempdir().unwrap();
    let sky = broken_copy(dir.path(), "point-caustic", |g| {
        g["scenes"][0]["extras"]["environment"] = serde_json::json!({"uniform": [0.25, 0.5, 1.0]});
    });
    let desc = load_gltf(&sky).unwrap();
    let env = desc.environment.as_ref().expect("the extras' environment");
    let l = env.radiance(glam::Vec3::Y);
    assert_eq!((l.x, l.y, l.z), (0.25, 0.5, 1.0));
    let bad = broken_copy(dir.path(), "point-caustic", |g| {
        g["scenes"][0]["extras"]["environment"] = serde_json::json!({"uniform": [0.25, -1.0]});
    });
    let desc = load_gltf(&bad).unwrap();
    assert!(desc.environment.is_none());
    assert!(
        desc.warnings.iter().any(|w| w.contains("\"environment\"")),
        "{:?}",
        desc.warnings
    );
}
