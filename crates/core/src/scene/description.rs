//! What a file describes, as plain data: triangles in world space, meshes
//! several nodes place (stored once) with their placements, materials,
//! textures, punctual lights, cameras. The loader makes it; `Scene::build`
//! consumes it.

use super::{Camera, Environment, Texture};
use crate::Rgb;
use crate::geometry::Placement;
use crate::material::Material;
use glam::{Vec2, Vec3, Vec4};

/// One triangle as the loader produced it (world space). `Default` is a
/// flat, untextured triangle of material 0 at the origin: programmatic
/// scenes set the fields they use and `..Default::default()` the rest.
#[derive(Clone, Copy, Debug, Default)]
pub struct TriangleDesc {
    pub positions: [Vec3; 3],
    /// Vertex normals; `None` when the mesh has none (flat shading).
    pub normals: Option<[Vec3; 3]>,
    pub uvs: Option<[Vec2; 3]>,
    /// Vertex tangents (xyz, w = the bitangent's sign) for a normal map:
    /// the file's or MikkTSpace's; `None` without a normal map.
    pub tangents: Option<[Vec4; 3]>,
    /// `TEXCOORD_1`, for textures that use the second UV set.
    pub uvs1: Option<[Vec2; 3]>,
    /// `COLOR_0` (RGBA, linear): multiplies the base colour and its alpha.
    pub colors: Option<[Vec4; 3]>,
    pub material: u32,
    /// Which object (mesh primitive instance) the triangle belongs to; used
    /// to bound specular objects for aiming caustic photons.
    pub instance: u32,
}

impl TriangleDesc {
    /// This object-space triangle placed in world space by `p`. A mirroring placement
    /// swaps vertices 1 and 2 (and their attributes), so the winding — the
    /// front side — stays the outward one.
    pub fn placed(&self, p: &Placement) -> TriangleDesc {
        let mut placed = TriangleDesc {
            positions: self.positions.map(|q| p.point(q)),
            normals: self.normals.map(|ns| ns.map(|n| p.normal(n))),
            tangents: self.tangents.map(|ts| ts.map(|c| p.tangent(c))),
            ..*self
        };
        if p.mirrors() {
            placed.positions.swap(1, 2);
            swap_corners(&mut placed.normals);
            swap_corners(&mut placed.uvs);
            swap_corners(&mut placed.uvs1);
            swap_corners(&mut placed.tangents);
            swap_corners(&mut placed.colors);
        }
        placed
    }
}

/// Corners 1 and 2 of a per-corner attribute exchanged.
fn swap_corners<T>(corners: &mut Option<[T; 3]>) {
    if let Some(c) = corners {
        c.swap(1, 2);
    }
}

/// A bounding sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
}

/// A light that is not part of the geometry (`KHR_lights_punctual`).
#[derive(Clone, Copy, Debug)]
pub enum PunctualLight {
    /// Radiant intensity `I` (power per steradian) at `position`.
    Point { position: Vec3, intensity: Rgb },
    /// glTF spot: `intensity` on the axis, smooth fall-off between the cones.
    Spot {
        position: Vec3,
        direction: Vec3,
        intensity: Rgb,
        inner_cone: f32,
        outer_cone: f32,
    },
    /// Light arriving along `direction` with irradiance `irradiance` on a
    /// surface facing it.
    Directional { direction: Vec3, irradiance: Rgb },
}

impl PunctualLight {
    /// The light's position; `None` for a directional light.
    pub fn position_mut(&mut self) -> Option<&mut Vec3> {
        match self {
            PunctualLight::Point { position, .. } | PunctualLight::Spot { position, .. } => Some(position),
            PunctualLight::Directional { .. } => None,
        }
    }
}

/// One placement of a shared mesh ([`SceneDescription::meshes`]).
#[derive(Clone, Copy, Debug)]
pub struct MeshInstance {
    pub mesh: u32,
    pub placement: Placement,
    /// The object this copy is ([`TriangleDesc::instance`]; ids are shared
    /// with the world's triangles).
    pub id: u32,
}

/// A scene as plain data: what the loader (or a test) describes.
#[derive(Clone, Debug, Default)]
pub struct SceneDescription {
    pub name: String,
    /// Triangles in world space, each stored as it is.
    pub triangles: Vec<TriangleDesc>,
    /// Meshes that several nodes place, each stored once in its object
    /// space (its triangles' `instance` is unused: each placement names
    /// its object) and placed by `instances`.
    pub meshes: Vec<Vec<TriangleDesc>>,
    pub instances: Vec<MeshInstance>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub lights: Vec<PunctualLight>,
    pub camera: Option<Camera>,
    /// Every perspective camera in the file, named, in node order (the
    /// first is `camera`).
    pub cameras: Vec<(String, Camera)>,
    /// Image size the file asks for (`scenes[0].extras.image_width/height`).
    pub image_size: Option<(u32, u32)>,
    /// Messages worth showing the user (ignored extensions, dropped data).
    pub warnings: Vec<String>,
    /// Textures that could not be read and were replaced by a placeholder,
    /// each naming the material, its slot and the image (also in
    /// `warnings`); `--strict` refuses a file with any.
    pub missing_textures: Vec<String>,
    /// Light from infinitely far away (`--env`, or the white default of a
    /// file without lights, [`light_scene`](super::light_scene)); not part of glTF.
    pub environment: Option<Environment>,
    /// True when `environment` is the white default of a file without
    /// lights (front ends say so).
    pub default_environment: bool,
}

impl SceneDescription {
    /// Every placed copy of the meshes `pick` chooses copied into
    /// `triangles` (world space), those meshes emptied.
    pub fn flatten_meshes(&mut self, pick: impl Fn(&[TriangleDesc]) -> bool) {
        let picked: Vec<bool> = self.meshes.iter().map(|m| pick(m)).collect();
        for i in self.instances.iter().filter(|i| picked[i.mesh as usize]) {
            let mesh = &self.meshes[i.mesh as usize];
            self.triangles.extend(mesh.iter().map(|t| TriangleDesc {
                instance: i.id,
                ..t.placed(&i.placement)
            }));
        }
        self.instances.retain(|i| !picked[i.mesh as usize]);
        for (mesh, _) in self.meshes.iter_mut().zip(&picked).filter(|(_, p)| **p) {
            *mesh = Vec::new();
        }
    }

    /// Every mesh placement copied into `triangles`: the one-level scene
    /// the instanced one must render like (the tests' oracle).
    pub fn flatten_instances(&mut self) {
        self.flatten_meshes(|_| true);
    }
}
