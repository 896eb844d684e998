//! What a file describes, as plain data: meshes in world space, meshes
//! several nodes place (stored once) with their placements, loose
//! triangles, materials, textures, punctual lights, cameras. The loader
//! makes it; `Scene::build` consumes it.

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

/// Triangles that share vertices: each vertex attribute a table over all
/// the vertices (or absent), one material, one object. What the loader
/// makes of a glTF primitive: ~25 bytes a triangle on a grid-like mesh,
/// where a [`TriangleDesc`] per triangle is ~250.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshDesc {
    pub positions: Vec<Vec3>,
    /// Vertex normals; `None`: flat shading.
    pub normals: Option<Vec<Vec3>>,
    pub uvs: Option<Vec<Vec2>>,
    /// Vertex tangents (xyz, w = the bitangent's sign) for a normal map.
    pub tangents: Option<Vec<Vec4>>,
    pub uvs1: Option<Vec<Vec2>>,
    /// `COLOR_0` (RGBA, linear).
    pub colors: Option<Vec<Vec4>>,
    /// Vertex indices, counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
    pub material: u32,
    /// The object it is ([`TriangleDesc::instance`]); unused in a shared
    /// mesh, whose placements name their objects.
    pub instance: u32,
}

impl MeshDesc {
    /// Triangle `k` with its corners' attributes.
    pub fn triangle(&self, k: usize) -> TriangleDesc {
        let idx = self.triangles[k].map(|i| i as usize);
        TriangleDesc {
            positions: idx.map(|i| self.positions[i]),
            normals: self.normals.as_ref().map(|t| idx.map(|i| t[i])),
            uvs: self.uvs.as_ref().map(|t| idx.map(|i| t[i])),
            tangents: self.tangents.as_ref().map(|t| idx.map(|i| t[i])),
            uvs1: self.uvs1.as_ref().map(|t| idx.map(|i| t[i])),
            colors: self.colors.as_ref().map(|t| idx.map(|i| t[i])),
            material: self.material,
            instance: self.instance,
        }
    }

    /// Every triangle with its corners' attributes.
    pub fn triangle_descs(&self) -> impl Iterator<Item = TriangleDesc> + '_ {
        (0..self.triangles.len()).map(|k| self.triangle(k))
    }

    /// Moves this mesh to where `p` places it. A mirroring placement
    /// swaps each triangle's corners 1 and 2, so the winding — the front
    /// side — stays the outward one.
    pub fn place(&mut self, p: &Placement) {
        self.positions.iter_mut().for_each(|q| *q = p.point(*q));
        for n in self.normals.iter_mut().flatten() {
            *n = p.normal(*n);
        }
        for t in self.tangents.iter_mut().flatten() {
            *t = p.tangent(*t);
        }
        if p.mirrors() {
            self.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        }
    }

    /// A copy of this mesh placed by `p` ([`MeshDesc::place`]).
    pub fn placed(&self, p: &Placement) -> MeshDesc {
        let mut m = self.clone();
        m.place(p);
        m
    }

    /// Loose triangles as meshes: one per run of triangles with the same
    /// material and object, each triangle with vertices of its own. An
    /// attribute some triangles of a run lack is filled as a mesh without
    /// it reads: no normal (flat), zero UVs and tangents, white.
    pub fn of_triangles(triangles: &[TriangleDesc]) -> Vec<MeshDesc> {
        triangles
            .chunk_by(|a, b| (a.material, a.instance) == (b.material, b.instance))
            .map(|run| {
                fn table<T: Copy>(
                    run: &[TriangleDesc],
                    attr: impl Fn(&TriangleDesc) -> Option<[T; 3]>,
                    none: T,
                ) -> Option<Vec<T>> {
                    run.iter()
                        .any(|t| attr(t).is_some())
                        .then(|| run.iter().flat_map(|t| attr(t).unwrap_or([none; 3])).collect())
                }
                MeshDesc {
                    positions: run.iter().flat_map(|t| t.positions).collect(),
                    normals: table(run, |t| t.normals, Vec3::ZERO),
                    uvs: table(run, |t| t.uvs, Vec2::ZERO),
                    tangents: table(run, |t| t.tangents, Vec4::ZERO),
                    uvs1: table(run, |t| t.uvs1, Vec2::ZERO),
                    colors: table(run, |t| t.colors, Vec4::ONE),
                    triangles: (0..run.len() as u32).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect(),
                    material: run[0].material,
                    instance: run[0].instance,
                }
            })
            .collect()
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
    /// Meshes in world space: the file's primitives, each placed copy
    /// its own.
    pub world_meshes: Vec<MeshDesc>,
    /// Loose triangles in world space, each stored as it is (scenes made
    /// in code).
    pub triangles: Vec<TriangleDesc>,
    /// Meshes that several nodes place, each stored once in its object
    /// space and placed by `instances`.
    pub meshes: Vec<MeshDesc>,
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
    /// `world_meshes`, those meshes emptied.
    pub fn flatten_meshes(&mut self, pick: impl Fn(&MeshDesc) -> bool) {
        let picked: Vec<bool> = self.meshes.iter().map(&pick).collect();
        for i in self.instances.iter().filter(|i| picked[i.mesh as usize]) {
            let mesh = &self.meshes[i.mesh as usize];
            self.world_meshes.push(MeshDesc {
                instance: i.id,
                ..mesh.placed(&i.placement)
            });
        }
        self.instances.retain(|i| !picked[i.mesh as usize]);
        for (mesh, _) in self.meshes.iter_mut().zip(&picked).filter(|(_, p)| **p) {
            *mesh = MeshDesc::default();
        }
    }

    /// Every mesh placement copied into `world_meshes`: the one-level
    /// scene the instanced one must render like (the tests' oracle).
    pub fn flatten_instances(&mut self) {
        self.flatten_meshes(|_| true);
    }

    /// The world's triangles, each with its corners' attributes: those of
    /// `world_meshes`, then the loose ones.
    pub fn world_triangles(&self) -> impl Iterator<Item = TriangleDesc> + '_ {
        let meshed = self.world_meshes.iter().flat_map(MeshDesc::triangle_descs);
        meshed.chain(self.triangles.iter().copied())
    }

    /// `world_meshes` written out as loose triangles (for code that edits
    /// triangles one by one).
    pub fn loosen_world_meshes(&mut self) {
        let meshed: Vec<TriangleDesc> = self.world_meshes.iter().flat_map(MeshDesc::triangle_descs).collect();
        self.world_meshes.clear();
        self.triangles.splice(0..0, meshed);
    }
}
