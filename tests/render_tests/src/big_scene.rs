//! A generated glTF scene at scale, with every material feature the
//! loader reads as authored (issue 14): a height-field ground of
//! `2·grid²` triangles with normals, UVs, vertex colours and a tiled
//! normal map (sampler REPEAT, `KHR_texture_transform`); an alpha-masked
//! fence (checkerboard, MASK); an absorbing glass sphere
//! (`KHR_materials_volume`); one small mesh under many nodes (instancing);
//! and no light of its own: it is lit by the equirectangular sky written
//! beside it (a sun and a blue gradient), `--env sky.exr`.
//!
//! `grid = 710` gives 1.0 M ground triangles, `2237` gives 10.0 M.

use photonmap::Image;
use photonmap::glam::Vec3;
use serde_json::{Value, json};
use std::f32::consts::PI;
use std::path::{Path, PathBuf};

/// The binary buffer and the glTF views and accessors into it.
#[derive(Default)]
struct Buffer {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Buffer {
    /// Appends `data` (f32 components, `kind` = "VEC3"…) as an accessor.
    fn floats(&mut self, data: &[f32], kind: &str, components: usize, bounds: bool) -> usize {
        let offset = self.bin.len();
        self.bin.reserve(data.len() * 4);
        for v in data {
            self.bin.extend(v.to_le_bytes());
        }
        let mut acc = json!({
            "bufferView": self.view(offset, data.len() * 4),
            "componentType": 5126, "count": data.len() / components, "type": kind,
        });
        if bounds {
            let (mut lo, mut hi) = (vec![f32::MAX; components], vec![f32::MIN; components]);
            for c in data.chunks(components) {
                for k in 0..components {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    fn indices(&mut self, data: &[u32]) -> usize {
        let offset = self.bin.len();
        for v in data {
            self.bin.extend(v.to_le_bytes());
        }
        let view = self.view(offset, data.len() * 4);
        self.accessors.push(json!({
            "bufferView": view, "componentType": 5125, "count": data.len(), "type": "SCALAR",
        }));
        self.accessors.len() - 1
    }

    fn view(&mut self, offset: usize, len: usize) -> usize {
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": len}));
        self.views.len() - 1
    }
}

/// A mesh's vertex attributes and triangles.
#[derive(Default)]
struct Mesh {
    positions: Vec<f32>,
    normals: Vec<f32>,
    uvs: Vec<f32>,
    colors: Vec<f32>,
    indices: Vec<u32>,
}

impl Mesh {
    fn vertex(&mut self, p: Vec3, n: Vec3, uv: [f32; 2]) {
        self.positions.extend(p.to_array());
        self.normals.extend(n.to_array());
        self.uvs.extend(uv);
    }

    /// Quads of a `(cols+1)×(rows+1)` vertex lattice, two triangles each.
    fn lattice(&mut self, cols: u32, rows: u32) {
        let w = cols + 1;
        self.indices.reserve(6 * (cols * rows) as usize);
        for i in 0..rows {
            for j in 0..cols {
                let (a, b, c, d) = (i * w + j, i * w + j + 1, (i + 1) * w + j + 1, (i + 1) * w + j);
                self.indices.extend([a, d, c, a, c, b]);
            }
        }
    }

    /// Writes the attributes into `buf`; the glTF primitive.
    fn primitive(&self, buf: &mut Buffer, material: usize) -> Value {
        let mut attributes = json!({
            "POSITION": buf.floats(&self.positions, "VEC3", 3, true),
            "NORMAL": buf.floats(&self.normals, "VEC3", 3, false),
            "TEXCOORD_0": buf.floats(&self.uvs, "VEC2", 2, false),
        });
        if !self.colors.is_empty() {
            attributes["COLOR_0"] = json!(buf.floats(&self.colors, "VEC3", 3, false));
        }
        json!({"attributes": attributes, "indices": buf.indices(&self.indices), "material": material})
    }
}

/// Ground height: gentle waves over `[-2, 2]²`.
fn height(x: f32, z: f32) -> f32 {
    0.03 * ((x * 3.0).sin() + (z * 2.3).cos())
}

/// The ground: `grid × grid` quads with analytic normals and colours.
fn ground(grid: u32) -> Mesh {
    let mut m = Mesh::default();
    let n = grid as usize + 1;
    m.positions.reserve(3 * n * n);
    for i in 0..=grid {
        for j in 0..=grid {
            let (u, v) = (j as f32 / grid as f32, i as f32 / grid as f32);
            let (x, z) = (4.0 * u - 2.0, 4.0 * v - 2.0);
            let (dx, dz) = (0.09 * (x * 3.0).cos(), -0.069 * (z * 2.3).sin());
            m.vertex(
                Vec3::new(x, height(x, z), z),
                Vec3::new(-dx, 1.0, -dz).normalize(),
                [u, v],
            );
            m.colors.extend([0.55 + 0.4 * u, 0.7, 0.55 + 0.4 * v]);
        }
    }
    m.lattice(grid, grid);
    m
}

/// A UV sphere of `rings × segments` quads.
fn sphere(center: Vec3, radius: f32, segments: u32, rings: u32) -> Mesh {
    let mut m = Mesh::default();
    for i in 0..=rings {
        let theta = PI * i as f32 / rings as f32;
        for j in 0..=segments {
            let phi = 2.0 * PI * j as f32 / segments as f32;
            let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            let uv = [j as f32 / segments as f32, i as f32 / rings as f32];
            m.vertex(center + radius * n, n, uv);
        }
    }
    m.lattice(segments, rings);
    // Outward winding (the lattice runs against it on a sphere), and no
    // zero-area triangles at the poles.
    let p = |i: u32| Vec3::from_slice(&m.positions[3 * i as usize..]);
    let indices = m
        .indices
        .chunks(3)
        .filter(|t| (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0])).length() > 1e-6 * radius * radius)
        .flat_map(|t| [t[0], t[2], t[1]])
        .collect();
    m.indices = indices;
    m
}

/// An upright fence: a `cols × rows` quad grid in the plane z = `z`.
fn fence(z: f32, cols: u32, rows: u32) -> Mesh {
    let mut m = Mesh::default();
    for i in 0..=rows {
        for j in 0..=cols {
            let (u, v) = (j as f32 / cols as f32, i as f32 / rows as f32);
            m.vertex(Vec3::new(3.0 * u - 1.5, 0.9 * (1.0 - v), z), Vec3::Z, [u, v]);
        }
    }
    m.lattice(cols, rows);
    m
}

/// A tileable normal map: bumps that tilt normals in x and y.
fn normal_map() -> image::RgbImage {
    image::RgbImage::from_fn(64, 64, |x, y| {
        let (u, v) = (x as f32 / 64.0 * 2.0 * PI, y as f32 / 64.0 * 2.0 * PI);
        let n = Vec3::new(0.35 * u.cos(), 0.35 * v.cos(), 1.0).normalize();
        let b = |c: f32| ((c * 0.5 + 0.5) * 255.0).round() as u8;
        image::Rgb([b(n.x), b(n.y), b(n.z)])
    })
}

/// An 8×8 checkerboard of opaque wood and holes (alpha 0).
fn fence_texture() -> image::RgbaImage {
    image::RgbaImage::from_fn(64, 64, |x, y| {
        let open = ((x / 8) + (y / 8)) % 2 == 0;
        image::Rgba([150, 100, 60, if open { 0 } else { 255 }])
    })
}

/// An equirectangular sky (Mitsuba's mapping, row 0 up): a blue gradient
/// and a bright sun (8° across) high in the −Z half, so the glass sphere casts a
/// caustic towards the camera.
pub fn sky(width: u32) -> Image {
    let height = width / 2;
    let sun = Vec3::new(0.3, 0.8, -0.52).normalize();
    let pixels = (0..height)
        .flat_map(|r| (0..width).map(move |c| (r, c)))
        .map(|(r, c)| {
            let (u, v) = ((c as f32 + 0.5) / width as f32, (r as f32 + 0.5) / height as f32);
            let (phi, theta) = (2.0 * PI * u, PI * v);
            // u = 0 is −Z, u = ¼ is +X: d = (sin φ sin θ, cos θ, −cos φ sin θ).
            let d = Vec3::new(phi.sin() * theta.sin(), theta.cos(), -phi.cos() * theta.sin());
            let up = d.y.max(0.0);
            let base = Vec3::new(0.35, 0.5, 0.9) * (0.4 + 0.6 * up) + Vec3::splat(0.15) * (1.0 - up);
            if d.dot(sun) > 0.99 { Vec3::splat(150.0) } else { base }
        })
        .collect();
    Image { width, height, pixels }
}

/// Where the files are.
pub struct Written {
    pub gltf: PathBuf,
    pub sky: PathBuf,
    /// Ground triangles plus all the others.
    pub triangles: u64,
}

/// Instanced spheres: one mesh, `n × n` nodes.
const INSTANCES: u32 = 10;

/// Writes `big.gltf`, `big.bin`, the textures and `sky.exr` into `dir`.
pub fn write(dir: &Path, grid: u32) -> std::io::Result<Written> {
    let io = |e: String| std::io::Error::other(e);
    std::fs::create_dir_all(dir)?;
    let mut buf = Buffer::default();
    let meshes = [
        (ground(grid), 0),
        (fence(-1.2, 24, 8), 1),
        (sphere(Vec3::new(0.35, 0.33, 0.1), 0.3, 96, 48), 2),
        (sphere(Vec3::ZERO, 0.06, 16, 8), 3),
    ];
    let triangles: u64 = meshes
        .iter()
        .enumerate()
        .map(|(k, (m, _))| {
            let n = (m.indices.len() / 3) as u64;
            if k == 3 { n * (INSTANCES * INSTANCES) as u64 } else { n }
        })
        .sum();
    let gltf_meshes: Vec<Value> = meshes
        .iter()
        .map(|(m, mat)| json!({"primitives": [m.primitive(&mut buf, *mat)]}))
        .collect();
    drop(meshes);
    let mut nodes = vec![
        json!({"mesh": 0, "name": "ground"}),
        json!({"mesh": 1, "name": "fence"}),
        json!({"mesh": 2, "name": "glass"}),
    ];
    for i in 0..INSTANCES {
        for j in 0..INSTANCES {
            let (x, z) = (-1.6 + 0.16 * j as f32, 0.9 + 0.09 * i as f32);
            nodes.push(
                json!({"mesh": 3, "name": format!("pebble {i} {j}"), "translation": [x, height(x, z) + 0.05, z]}),
            );
        }
    }
    nodes.push(json!({"name": "camera", "camera": 0, "translation": [0.0, 1.0, 3.0],
        "rotation": quaternion_looking_down(0.28)}));
    let scene_nodes: Vec<usize> = (0..nodes.len()).collect();
    let doc = json!({
        "asset": {"version": "2.0", "generator": "render_tests::big_scene"},
        "extensionsUsed": ["KHR_texture_transform", "KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume"],
        "scene": 0,
        "scenes": [{"nodes": scene_nodes, "extras": {"image_width": 1920, "image_height": 1080}}],
        "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.75, "aspectRatio": 1.7778, "znear": 0.01}}],
        "meshes": gltf_meshes,
        "materials": [
            {"name": "ground", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
             "normalTexture": {"index": 0, "extensions": {"KHR_texture_transform": {"scale": [24.0, 24.0]}}}},
            {"name": "fence", "alphaMode": "MASK", "alphaCutoff": 0.5,
             "pbrMetallicRoughness": {"baseColorTexture": {"index": 1}, "metallicFactor": 0.0, "roughnessFactor": 1.0}},
            {"name": "amber glass", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.0},
             "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_ior": {"ior": 1.5},
                "KHR_materials_volume": {"thicknessFactor": 0.6, "attenuationDistance": 0.5, "attenuationColor": [0.95, 0.6, 0.3]}}},
            {"name": "pebble", "pbrMetallicRoughness": {"baseColorFactor": [0.7, 0.25, 0.2, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}
        ],
        "samplers": [{"wrapS": 10497, "wrapT": 10497}],
        "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 0}],
        "images": [{"uri": "normal.png"}, {"uri": "fence.png"}],
        "buffers": [{"uri": "big.bin", "byteLength": buf.bin.len()}],
        "bufferViews": buf.views,
        "accessors": buf.accessors,
    });
    std::fs::write(dir.join("big.bin"), &buf.bin)?;
    normal_map()
        .save(dir.join("normal.png"))
        .map_err(|e| io(e.to_string()))?;
    fence_texture()
        .save(dir.join("fence.png"))
        .map_err(|e| io(e.to_string()))?;
    let sky_path = dir.join("sky.exr");
    photonmap::image_io::write_image(&sky_path, &sky(512), 0.0).map_err(|e| io(e.to_string()))?;
    let gltf = dir.join("big.gltf");
    std::fs::write(&gltf, serde_json::to_vec_pretty(&doc).map_err(|e| io(e.to_string()))?)?;
    Ok(Written {
        gltf,
        sky: sky_path,
        triangles,
    })
}

/// A rotation about +X tilting the camera's view (−Z) down by `angle` radians.
fn quaternion_looking_down(angle: f32) -> [f32; 4] {
    let h = -angle / 2.0;
    [h.sin(), 0.0, 0.0, h.cos()]
}
