//! Scenes: what a file describes (`SceneDescription`, plain data) and what
//! the renderer traces (`Scene`: triangles in BVH order, lights, camera).

mod attributes;
mod build;
mod camera;
pub mod default_scene;
mod description;
mod environment;
mod gltf_loader;
mod headlight;
mod light;
mod load_error;
mod mikktspace_fast;
mod shading;
mod sky;
mod surface;
mod tangents;
mod texture;

pub use camera::Camera;
pub use description::{MeshDesc, MeshInstance, PunctualLight, SceneDescription, Sphere, TriangleDesc};
pub use environment::{
    DEFAULT_ENVIRONMENT, Environment, EnvironmentChoice, EnvironmentError, environment_bytes, has_own_light,
    light_scene, load_environment,
};
pub use gltf_loader::{load_gltf, load_gltf_slice, load_gltf_with_progress};
pub use headlight::ENCLOSED_CAMERA;
pub use light::{Light, LightSample, LightSampler, spot_falloff};
pub use load_error::LoadError;
pub(crate) use shading::{ShadedHit, shading_point, spawn_origin, spawn_origin_in_lanes, spawn_ray, visible};
pub use sky::Sky;
pub use surface::SurfaceHit;
pub use tangents::perturbed_normal;
pub use texture::{Filter, Mipmaps, Texture, WrapMode};

use crate::accel::Accel;
use crate::geometry::Bounds;
use crate::material::{Bsdf, Material};
use glam::{Vec2, Vec3, Vec4};

/// Per-triangle shading data, in BVH order (index = BVH primitive slot).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct TriangleShading {
    /// Unit normals at the corners, each on the side of `n_geo`.
    normals: [Vec3; 3],
    /// The slot's unit geometric normal and [`SurfaceHit::offset_scale`]
    /// (in its mesh's space), computed once: the cross product's square
    /// root and division were a quarter of `surface_on`'s time.
    n_geo: Vec3,
    offset_scale: f32,
    material: u32,
    /// Index into the light list when emissive, else `u32::MAX`.
    light: u32,
    /// `n_geo` and `−n_geo` as a photon records them
    /// ([`encode_direction`]): a stored photon's normal is one of the two
    /// (on an unplaced slot), and encoding it was ≈ 4 % of a global photon
    /// path's instructions (docs/performance.md, "Photon tracing"). Fits the
    /// line's last four bytes.
    normal_codes: [[u8; 2]; 2],
}

// What every hit reads, in one cache line: a hit's shading data is a
// miss to memory when the scene outgrows the cache (cornell-glass's 164k
// triangles), so a second line was a second miss. Normals read through
// a vertex table instead made cornell-glass's path tracer 7 % slower.
// The other vertex attributes, which only texture lookups, normal maps
// and vertex colours read, are per vertex (`Scene::slot_vertices`).
const _: () = assert!(std::mem::size_of::<TriangleShading>() == 64);

/// Summary counts for `photonmap info`.
#[derive(Clone, Debug, Default)]
pub struct SceneStats {
    /// Triangles as placed: each copy of a shared mesh counts.
    pub triangles: usize,
    /// Placements of shared meshes, and the triangles they place (stored
    /// once per mesh: `Accel::len` counts what is stored).
    pub instances: usize,
    pub instanced_triangles: usize,
    pub dropped_triangles: usize,
    pub emissive_triangles: usize,
    pub specular_triangles: usize,
    pub point_lights: usize,
    pub spot_lights: usize,
    pub directional_lights: usize,
}

/// A renderable scene.
pub struct Scene {
    /// Unique per built scene in this process (caches key on it).
    id: u64,
    pub name: String,
    pub accel: Accel,
    shading: Vec<TriangleShading>,
    /// Private so that `fixed_bsdfs` cannot go stale ([`Self::materials`]).
    materials: Vec<Material>,
    /// Per material, its BSDF when no hit can change it (no base-colour or
    /// metallic-roughness texture, no vertex colours), built once here
    /// rather than at every hit: `Material::bsdf` classifies its
    /// parameters with branches on the material a ray happened to hit,
    /// about one mispredict a vertex on sds (`cachegrind
    /// --branch-sim=yes`) and 4 % of the path tracer's instructions.
    fixed_bsdfs: Vec<Option<Bsdf>>,
    pub textures: Vec<Texture>,
    pub lights: Vec<Light>,
    pub light_sampler: LightSampler,
    pub camera: Camera,
    /// The file's cameras with their names (`camera` first), for viewers.
    pub cameras: Vec<(String, Camera)>,
    pub bounds: Bounds,
    pub image_size: Option<(u32, u32)>,
    pub warnings: Vec<String>,
    pub stats: SceneStats,
    /// Bounding spheres of the objects with ideal specular materials (the
    /// targets of caustic photons). Empty when the scene has none.
    pub specular_bounds: Vec<Sphere>,
    /// Some material is alpha-masked or blended: ray queries test coverage.
    alpha_tested: bool,
    /// Some glass absorbs (`volume_transmittance`).
    absorbing: bool,
    /// Some material is `KHR_materials_unlit` (`Scene::unlit`).
    has_unlit: bool,
    /// Some material's back faces are culled for camera rays
    /// (`Scene::camera_hit`).
    culls_back_faces: bool,
    /// Lit by the white default environment (the file has no light).
    pub default_environment: bool,
    /// Each slot's corners in the vertex tables below (empty when they
    /// are all empty).
    slot_vertices: Vec<[u32; 3]>,
    /// Vertex attributes in the order the slots first use them, each
    /// empty when no triangle has it: tangents (normal maps), the two UV
    /// sets, vertex colours.
    tangents: Vec<Vec4>,
    uvs0: Vec<Vec2>,
    uvs1: Vec<Vec2>,
    colors: Vec<Vec4>,
}

impl Scene {
    /// Identifies this built scene among all built in this process: two
    /// scenes never share an id, even when built from the same file.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// True when light can reach a specular surface, so caustics (`L S+ D`)
    /// exist and a caustic map is worth tracing: some light has power and
    /// some object is ideal specular.
    pub fn caustics_possible(&self) -> bool {
        !self.light_sampler.is_empty() && !self.specular_bounds.is_empty()
    }

    /// True when the scene has a surface with an ideal specular lobe.
    pub fn has_specular(&self) -> bool {
        self.stats.specular_triangles > 0
    }

    /// Image size to render when the user gives none.
    pub fn default_image_size(&self) -> (u32, u32) {
        self.image_size.unwrap_or((640, 480))
    }

    /// The scene's materials, indexed by [`SurfaceHit::material`].
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }
}
