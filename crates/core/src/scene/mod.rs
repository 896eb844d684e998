//! Scenes: what a file describes (`SceneDescription`, plain data) and what
//! the renderer traces (`Scene`: triangles in BVH order, lights, camera).

mod accel;
mod attributes;
mod camera;
pub mod default_scene;
mod environment;
mod gltf_loader;
mod huge_pages;
mod light;
mod placement;
mod shading;
mod tangents;
mod texture;
mod tri_pack;
mod wide_bvh;

pub use accel::{Accel, Hit, NO_INSTANCE, Triangle};
pub use camera::Camera;
pub use environment::{
    DEFAULT_ENVIRONMENT, Environment, EnvironmentChoice, EnvironmentError, environment_bytes, light_scene,
    load_environment,
};
pub use gltf_loader::{load_gltf, load_gltf_slice};
pub use light::{Light, LightSample, LightSampler, spot_falloff};
pub use placement::Placement;
pub(crate) use shading::{ShadedHit, shading_point, spawn_origin, spawn_origin_in_lanes, spawn_ray, visible};
pub use tangents::perturbed_normal;
pub use texture::{Filter, Mipmaps, Texture, WrapMode};

use crate::Rgb;
use crate::geometry::Cone;
use crate::material::{AlphaMode, Bsdf, Material, ShadingParams, TextureRef};
use crate::photon::encode_direction;
use glam::{Vec2, Vec3, Vec4};

/// Axis-aligned bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub const EMPTY: Bounds = Bounds {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    pub fn diagonal(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// A box that holds this one placed by `p`: its eight corners placed.
    pub fn placed(&self, p: &Placement) -> Bounds {
        let mut out = Bounds::EMPTY;
        for k in 0..8 {
            let corner = Vec3::select(glam::BVec3::new(k & 1 != 0, k & 2 != 0, k & 4 != 0), self.max, self.min);
            out.grow(p.point(corner));
        }
        out
    }

    /// Radius of the bounding sphere about `center()`.
    pub fn radius(&self) -> f32 {
        0.5 * self.diagonal().length()
    }
}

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
    /// Light from infinitely far away (`--env`, or the white default of a
    /// file without lights, [`light_scene`]); not part of glTF.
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
                ..i.placement.place_triangle(t)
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

/// The triangles worth tracing: degenerate and non-finite ones are dropped
/// (counted in `stats`), unknown materials become material 0. In
/// place: a second `Vec` of descriptions (~250 B a triangle) would double
/// them while both live.
fn valid_triangles(mut triangles: Vec<TriangleDesc>, materials: usize, stats: &mut SceneStats) -> Vec<TriangleDesc> {
    let before = triangles.len();
    triangles.retain_mut(|t| {
        let [a, b, c] = t.positions;
        let finite = a.is_finite() && b.is_finite() && c.is_finite();
        let area2 = (b - a).cross(c - a).length();
        if !finite || area2.is_nan() || area2 <= 0.0 || !area2.is_finite() {
            return false;
        }
        if t.material as usize >= materials {
            t.material = 0;
        }
        true
    });
    stats.dropped_triangles += before - triangles.len();
    triangles
}

/// Everything with a position in a scene being built, to move together.
///
/// A scene far from the origin relative to its size is moved to it: f32
/// positions there have spacing comparable to the scene's details and ray
/// offsets (a fixed number of ULPs) become large. Rendering is translation
/// invariant, so nothing else changes; everything in `Scene` (camera,
/// lights, hits) is in the moved frame.
struct Recentred<'a> {
    triangles: &'a mut Vec<TriangleDesc>,
    instances: &'a mut Vec<MeshInstance>,
    bounds: &'a mut Bounds,
    camera: &'a mut Option<Camera>,
    cameras: &'a mut Vec<(String, Camera)>,
    lights: &'a mut Vec<PunctualLight>,
}

impl Recentred<'_> {
    fn shift(&mut self, shift: Vec3) {
        for t in self.triangles.iter_mut() {
            t.positions = t.positions.map(|p| p - shift);
        }
        for i in self.instances.iter_mut() {
            i.placement = i.placement.translated(-shift);
        }
        *self.bounds = Bounds {
            min: self.bounds.min - shift,
            max: self.bounds.max - shift,
        };
        if let Some(c) = self.camera {
            c.position -= shift;
        }
        for (_, c) in self.cameras.iter_mut() {
            c.position -= shift;
        }
        for l in self.lights.iter_mut() {
            if let Some(p) = l.position_mut() {
                *p -= shift;
            }
        }
    }
}

/// The descriptions' vertex attributes as tables in load order, split off
/// before the BVH is built: the descriptions (~250 B a triangle, most of
/// it `Option` padding and attributes a scene lacks) were alive through
/// the build, the load's memory peak. A table no triangle needs is empty.
struct LoadOrderAttributes {
    normals: Vec<Option<[Vec3; 3]>>,
    uvs: Vec<[Vec2; 3]>,
    materials: Vec<u32>,
    tangents: Vec<[Vec4; 3]>,
    uvs1: Vec<[Vec2; 3]>,
    colors: Vec<[Vec4; 3]>,
}

impl LoadOrderAttributes {
    /// The tables of `parts` (the world's triangles, then each shared
    /// mesh's) as one list, the order [`Accel::build_instanced`] numbers.
    fn of(parts: &[&[TriangleDesc]]) -> LoadOrderAttributes {
        let all = || parts.iter().flat_map(|p| p.iter());
        LoadOrderAttributes {
            normals: all().map(|t| t.normals).collect(),
            uvs: table(parts, |t| t.uvs, [Vec2::ZERO; 3]),
            materials: all().map(|t| t.material).collect(),
            tangents: table(parts, |t| t.tangents, [Vec4::ZERO; 3]),
            uvs1: table(parts, |t| t.uvs1, [Vec2::ZERO; 3]),
            colors: table(parts, |t| t.colors, [Vec4::ONE; 3]),
        }
    }
}

/// Each triangle's `attr`, or nothing when no triangle has it (a scene
/// pays only for the vertex attributes it uses).
fn table<T: Copy>(parts: &[&[TriangleDesc]], attr: impl Fn(&TriangleDesc) -> Option<T>, none: T) -> Vec<T> {
    let all = || parts.iter().flat_map(|p| p.iter());
    if all().all(|t| attr(t).is_none()) {
        return Vec::new();
    }
    all().map(|t| attr(t).unwrap_or(none)).collect()
}

/// Material `m`'s BSDF if every hit on it has the same one: no texture
/// changes its parameters and the scene has no vertex colours
/// (`vertex_colours`). The same value `Scene::bsdf` computes at a hit
/// (white vertex colour and no texture leave the parameters' bits as they
/// are).
fn fixed_bsdf(m: &Material, vertex_colours: bool) -> Option<Bsdf> {
    let textured = m.base_color_texture.is_some() || m.metallic_roughness_texture.is_some();
    (!textured && !vertex_colours).then(|| m.bsdf(ShadingParams::of(m)))
}

/// A load-order table in BVH slot order (empty stays empty).
fn in_slot_order<T: Copy>(order: &[u32], table: Vec<T>) -> Vec<T> {
    if table.is_empty() {
        return table;
    }
    order.iter().map(|&i| table[i as usize]).collect()
}

/// Per-triangle shading data in BVH order, and the area lights of the
/// emissive triangles (counted in `stats`, with the specular ones).
fn triangle_shading(
    accel: &Accel,
    order: &[u32],
    attrs: &LoadOrderAttributes,
    materials: &[Material],
    stats: &mut SceneStats,
) -> (Vec<TriangleShading>, Vec<Light>) {
    let mut shading = Vec::with_capacity(order.len());
    let mut lights = Vec::new();
    for (slot, &orig) in order.iter().enumerate() {
        let orig = orig as usize;
        let tri = accel.triangle(slot as u32);
        let ng = tri.normal();
        let normals = match attrs.normals[orig] {
            Some(ns) => ns.map(|n| {
                let n = n.try_normalize().unwrap_or(ng);
                if n.dot(ng) < 0.0 { -n } else { n }
            }),
            None => [ng; 3],
        };
        let material_id = attrs.materials[orig];
        let material = &materials[material_id as usize];
        let mut light = u32::MAX;
        if material.is_emissive() {
            light = lights.len() as u32;
            lights.push(Light::Triangle {
                prim: slot as u32,
                le: material.emission,
                area: accel.area(slot as u32),
                textured: material.emissive_texture.is_some(),
            });
            stats.emissive_triangles += 1;
        }
        if material.is_ideal_specular() {
            stats.specular_triangles += 1;
        }
        shading.push(TriangleShading {
            normals,
            n_geo: ng,
            offset_scale: offset_scale(&tri),
            material: material_id,
            light,
            normal_codes: [encode_direction(ng), encode_direction(-ng)],
        });
    }
    (shading, lights)
}

/// The file's named cameras, or the one the scene renders with.
fn named_cameras(cameras: Vec<(String, Camera)>, camera: Camera) -> Vec<(String, Camera)> {
    if cameras.is_empty() {
        vec![("scene camera".to_string(), camera)]
    } else {
        cameras
    }
}

/// The box around `triangles` and the placed meshes (each placement's
/// box holds its mesh's object-space box).
fn bounds_of(triangles: &[TriangleDesc], meshes: &[Vec<TriangleDesc>], instances: &[MeshInstance]) -> Bounds {
    let box_of = |tris: &[TriangleDesc]| {
        let mut b = Bounds::EMPTY;
        tris.iter().flat_map(|t| t.positions).for_each(|p| b.grow(p));
        b
    };
    let mut bounds = box_of(triangles);
    let mesh_boxes: Vec<Bounds> = meshes.iter().map(|m| box_of(m)).collect();
    for i in instances {
        let b = mesh_boxes[i.mesh as usize].placed(&i.placement);
        bounds.grow(b.min);
        bounds.grow(b.max);
    }
    bounds
}

/// Appends the file's punctual lights, counted in `stats`.
fn add_punctual_lights(lights: &mut Vec<Light>, punctual: Vec<PunctualLight>, stats: &mut SceneStats) {
    for p in punctual {
        match p {
            PunctualLight::Point { .. } => stats.point_lights += 1,
            PunctualLight::Spot { .. } => stats.spot_lights += 1,
            PunctualLight::Directional { .. } => stats.directional_lights += 1,
        }
        lights.push(Light::from_punctual(p));
    }
}

/// A vertex attribute at barycentrics `(b1, b2)`.
/// See [`SurfaceHit::offset_scale`].
fn offset_scale(tri: &Triangle) -> f32 {
    tri.vertices().iter().fold(0.0f32, |m, v| m.max(v.abs().max_element()))
}

fn interpolate<T>(corners: &[T; 3], bary: Vec2) -> T
where
    T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    corners[0] * (1.0 - bary.x - bary.y) + corners[1] * bary.x + corners[2] * bary.y
}

/// How far to move a scene to bring it to the origin: its centre when that
/// is more than 8 scene radii away (else none, so ordinary scenes keep
/// their exact coordinates).
fn recentring_shift(bounds: &Bounds) -> Vec3 {
    if bounds.is_empty() {
        return Vec3::ZERO;
    }
    let c = bounds.center();
    if c.is_finite() && c.abs().max_element() > 8.0 * bounds.radius().max(f32::MIN_POSITIVE) {
        c
    } else {
        Vec3::ZERO
    }
}

/// Bounding spheres of the specular objects: triangles grouped by object
/// (the world's by [`TriangleDesc::instance`], each mesh placement by its
/// id).
fn specular_object_bounds(
    tris: &[TriangleDesc],
    meshes: &[Vec<TriangleDesc>],
    instances: &[MeshInstance],
    materials: &[Material],
) -> Vec<Sphere> {
    use std::collections::BTreeMap;
    let is_specular = |t: &&TriangleDesc| materials[t.material as usize].is_ideal_specular();
    // (object, world-space corners) of every specular triangle.
    let specular = || {
        let own = tris.iter().filter(is_specular).map(|t| (t.instance, t.positions));
        let placed = instances.iter().flat_map(|i| {
            meshes[i.mesh as usize]
                .iter()
                .filter(is_specular)
                .map(move |t| (i.id, t.positions.map(|p| i.placement.point(p))))
        });
        own.chain(placed)
    };
    let mut boxes: BTreeMap<u32, Bounds> = BTreeMap::new();
    for (id, corners) in specular() {
        let b = boxes.entry(id).or_insert(Bounds::EMPTY);
        corners.iter().for_each(|&p| b.grow(p));
    }
    // Centre of the box, radius to the farthest vertex (tight for spheres).
    let mut radii: BTreeMap<u32, f32> = BTreeMap::new();
    for (id, corners) in specular() {
        let c = boxes[&id].center();
        let r = radii.entry(id).or_insert(0.0);
        for p in corners {
            *r = r.max((p - c).length());
        }
    }
    boxes
        .iter()
        .map(|(id, b)| {
            let center = b.center();
            // Slightly enlarged so the surface lies strictly inside.
            Sphere {
                center,
                radius: radii[id] * (1.0 + 1e-4) + 1e-7 * center.abs().max_element(),
            }
        })
        .collect()
}

/// Per-triangle shading data, in BVH order (index = BVH primitive slot).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct TriangleShading {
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
    /// path's instructions (docs/performance.md, "Session 23"). Fits the
    /// line's last four bytes.
    normal_codes: [[u8; 2]; 2],
}

// What every hit reads, in one cache line: a hit's shading data is a
// miss to memory when the scene outgrows the cache (cornell-glass's 164k
// triangles), so a second line was a second miss. The texture
// coordinates, which only texture lookups read, are in `Scene::uvs0`.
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
    /// Lit by the white default environment (the file has no light).
    pub default_environment: bool,
    /// Per BVH slot, each empty when no triangle has it: corner tangents
    /// (normal maps), the two UV sets, vertex colours.
    tangents: Vec<[Vec4; 3]>,
    uvs0: Vec<[Vec2; 3]>,
    uvs1: Vec<[Vec2; 3]>,
    colors: Vec<[Vec4; 3]>,
}

/// A ray–surface intersection with everything shading needs.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub p: Vec3,
    pub t: f32,
    /// Unit geometric normal, on the triangle's front side (winding order).
    pub n_geo: Vec3,
    /// Unit shading normal on the same side as `n_geo`.
    pub n_shading: Vec3,
    /// Barycentrics `(b1, b2)` of the hit on its triangle (for the other
    /// vertex attributes: second UV set, colours, tangents).
    pub bary: Vec2,
    pub material: u32,
    pub prim: u32,
    /// The placed copy of a shared mesh the hit is on ([`Accel::placement`]),
    /// or [`NO_INSTANCE`].
    pub instance: u32,
    /// Light index when the triangle is emissive.
    pub light: Option<u32>,
    /// Largest vertex coordinate magnitude of the triangle: the scale of
    /// the hit's rounding error, for ray offsets.
    pub offset_scale: f32,
    /// The arriving ray's cone here (its width at the hit), passed on by
    /// mirrors and glass; zero for rays without one.
    pub cone: Cone,
    /// `(footprint / |cos θ|)² / (2 · triangle area)`: with the texture's
    /// texel area of the triangle, the lookup's mipmap level (0: none).
    pub lod_scale: f32,
}

impl SurfaceHit {
    /// A hit at the origin facing +z, finite throughout: what the path
    /// tracer's idle lanes hold (`ShadedHit::placeholder`).
    pub fn placeholder() -> SurfaceHit {
        SurfaceHit {
            p: Vec3::ZERO,
            t: 0.0,
            n_geo: Vec3::Z,
            n_shading: Vec3::Z,
            bary: Vec2::ZERO,
            material: 0,
            prim: 0,
            instance: 0,
            light: None,
            offset_scale: 0.0,
            cone: Cone::default(),
            lod_scale: 0.0,
        }
    }
}

/// How the ray that found a hit arrived: [`SurfaceHit`]'s `t`, `cone`
/// and `lod_scale`, known before the hit is built so it is built once.
#[derive(Clone, Copy, Default)]
struct Arrival {
    t: f32,
    cone: Cone,
    lod_scale: f32,
}

impl Scene {
    /// Identifies this built scene among all built in this process: two
    /// scenes never share an id, even when built from the same file.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Builds the BVH and the light sampler. Degenerate triangles (zero area,
    /// non-finite vertices) are dropped and counted in `stats`.
    pub fn build(mut desc: SceneDescription) -> Scene {
        if desc.materials.is_empty() {
            desc.materials.push(Material::default());
        }
        // Lights are sampled on world-space triangles: emissive meshes are
        // copied per placement (the one place this rule lives).
        let emissive: Vec<bool> = desc.materials.iter().map(Material::is_emissive).collect();
        desc.flatten_meshes(|m| m.iter().any(|t| emissive.get(t.material as usize) == Some(&true)));
        let SceneDescription {
            name,
            triangles,
            meshes,
            mut instances,
            materials,
            textures,
            lights: punctual,
            camera,
            mut cameras,
            image_size,
            mut warnings,
            environment,
            default_environment,
        } = desc;
        let mut stats = SceneStats::default();
        let mut kept = valid_triangles(triangles, materials.len(), &mut stats);
        let meshes: Vec<Vec<TriangleDesc>> = meshes
            .into_iter()
            .map(|m| valid_triangles(m, materials.len(), &mut stats))
            .collect();
        if stats.dropped_triangles > 0 {
            warnings.push(format!(
                "dropped {} degenerate triangle(s) (zero area or non-finite vertices)",
                stats.dropped_triangles
            ));
        }
        instances.retain(|i| meshes.get(i.mesh as usize).is_some_and(|m| !m.is_empty()));
        let mut bounds = bounds_of(&kept, &meshes, &instances);
        let mut camera = camera;
        let mut punctual = punctual;
        let shift = recentring_shift(&bounds);
        if shift != Vec3::ZERO {
            let mut world = Recentred {
                triangles: &mut kept,
                instances: &mut instances,
                bounds: &mut bounds,
                camera: &mut camera,
                cameras: &mut cameras,
                lights: &mut punctual,
            };
            world.shift(shift);
            warnings.push(format!(
                "the scene lies far from the origin (centre {shift}); it is rendered moved to the origin"
            ));
        }
        let specular_bounds = specular_object_bounds(&kept, &meshes, &instances, &materials);
        let parts: Vec<&[TriangleDesc]> = std::iter::once(&kept[..])
            .chain(meshes.iter().map(|m| &m[..]))
            .collect();
        let attrs = LoadOrderAttributes::of(&parts);
        let positions: Vec<[Vec3; 3]> = kept.iter().map(|t| t.positions).collect();
        let mesh_positions: Vec<Vec<[Vec3; 3]>> =
            meshes.iter().map(|m| m.iter().map(|t| t.positions).collect()).collect();
        stats.instances = instances.len();
        stats.instanced_triangles = instances.iter().map(|i| meshes[i.mesh as usize].len()).sum();
        stats.triangles = kept.len() + stats.instanced_triangles;
        drop((kept, meshes));
        let placements: Vec<(u32, Placement)> = instances.iter().map(|i| (i.mesh, i.placement)).collect();
        let (accel, order) = Accel::build_instanced(positions, mesh_positions, &placements);
        let (shading, mut lights) = triangle_shading(&accel, &order, &attrs, &materials, &mut stats);
        huge_pages::advise(&shading);
        let LoadOrderAttributes {
            tangents,
            uvs,
            uvs1,
            colors,
            ..
        } = attrs;
        let tangents = in_slot_order(&order, tangents);
        let uvs0 = in_slot_order(&order, uvs);
        let uvs1 = in_slot_order(&order, uvs1);
        let colors = in_slot_order(&order, colors);
        add_punctual_lights(&mut lights, punctual, &mut stats);
        let camera = camera.unwrap_or_else(|| Camera::framing(&bounds));
        let environment = environment.filter(|e| !e.is_black());
        if environment.is_some() {
            lights.push(Light::Environment);
        }
        let light_sampler = LightSampler::with_environment(&lights, &accel, &bounds, environment);
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        let alpha_tested = materials.iter().any(Material::is_alpha_tested);
        let absorbing = materials.iter().any(|m| m.absorption.is_some());
        let fixed_bsdfs = materials.iter().map(|m| fixed_bsdf(m, !colors.is_empty())).collect();
        Scene {
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            name,
            accel,
            shading,
            materials,
            fixed_bsdfs,
            textures,
            lights,
            light_sampler,
            camera,
            cameras: named_cameras(cameras, camera),
            bounds,
            image_size,
            warnings,
            stats,
            specular_bounds,
            alpha_tested,
            absorbing,
            default_environment,
            tangents,
            uvs0,
            uvs1,
            colors,
        }
    }

    /// Closest hit along `ray`, with shading data.
    pub fn intersect(&self, ray: &crate::geometry::Ray) -> Option<SurfaceHit> {
        self.closest(ray)
    }

    /// [`Self::intersect`] written into `out` (left as it was on a miss):
    /// false when nothing is hit. For a caller that keeps the hit in a
    /// larger record (the path tracer's lanes): a returned `SurfaceHit`,
    /// written field by field, was copied out with 32-byte loads that
    /// could not be forwarded from those stores (8 % of the path tracer's
    /// own samples on sds, `perf annotate`).
    pub fn intersect_into(&self, ray: &crate::geometry::Ray, out: &mut SurfaceHit) -> bool {
        match self.closest(ray) {
            Some(hit) => {
                *out = hit;
                true
            }
            None => false,
        }
    }

    /// The body of [`Self::intersect`] and [`Self::intersect_into`],
    /// inlined into each: `inline(always)` on `intersect` itself made the
    /// PGO build slower (1.048×, docs/performance.md "Sessions 19–20").
    #[inline(always)]
    fn closest(&self, ray: &crate::geometry::Ray) -> Option<SurfaceHit> {
        let hit = if self.alpha_tested {
            self.accel
                .intersect_where(ray, |slot, b1, b2| self.present(slot, b1, b2))?
        } else {
            // The first hit found is usually the nearest (traversal is
            // nearest first): fetch its shading data while traversal
            // finishes.
            self.accel.intersect_where(ray, |slot, _, _| {
                wide_bvh::prefetch(&self.shading[slot as usize], std::mem::size_of::<TriangleShading>());
                true
            })?
        };
        Some(self.surface(ray, hit))
    }

    /// True when the segment from `origin` along `dir` (unnormalised ok) to
    /// `t_max` is blocked.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        if self.alpha_tested {
            self.accel
                .occluded_where(origin, dir, t_max, |slot, b1, b2| self.present(slot, b1, b2))
        } else {
            self.accel.occluded(origin, dir, t_max)
        }
    }

    /// Beer–Lambert transmittance `exp(−σ·d)` of the segment `ray`
    /// travelled to `hit` when it ran inside an absorbing glass solid
    /// (`KHR_materials_volume`): `hit` is then on the solid's back face
    /// (a closed mesh with outward normals, as glTF requires). `None` for
    /// every other segment, and at once in a scene without absorption.
    /// Every tracer applies it after its intersection (camera, gather and
    /// photon paths), so coloured glass tints what is seen through it and
    /// the caustics it casts.
    pub fn volume_transmittance(&self, ray: &crate::geometry::Ray, hit: &SurfaceHit) -> Option<Rgb> {
        if !self.absorbing {
            return None;
        }
        let sigma = self.material(hit).absorption?;
        if ray.dir.dot(hit.n_geo) <= 0.0 {
            return None;
        }
        let distance = hit.t * ray.dir.length();
        Some((-sigma * distance).map(f32::exp))
    }

    /// Whether a ray query finds the surface of BVH slot `slot` at
    /// barycentrics `(b1, b2)`: every query goes through here (camera,
    /// shadow, gather and photon rays), so all see the same alpha mask.
    /// Blending draws its coin from a hash of the hit, so each query of one
    /// point decides alike and the result does not depend on threads.
    fn present(&self, slot: u32, b1: f32, b2: f32) -> bool {
        let s = &self.shading[slot as usize];
        let m = &self.materials[s.material as usize];
        if !m.is_alpha_tested() {
            return true;
        }
        let bary = Vec2::new(b1, b2);
        // Coverage at full resolution: a mipmapped mask's averaged alpha
        // would erode (or grow) the cut-out at a distance.
        let texture_alpha = self
            .lookup_at(m.base_color_texture, slot, bary, true, 0.0)
            .map_or(1.0, |c| c.w);
        let alpha = m.alpha * texture_alpha * self.vertex_color(slot, bary).w;
        match m.alpha_mode {
            AlphaMode::Opaque => true,
            AlphaMode::Mask { cutoff } => alpha >= cutoff,
            AlphaMode::Blend => {
                let key = ((slot as u64) << 32 | b1.to_bits() as u64) ^ crate::rng::mix64(b2.to_bits() as u64);
                let u = (crate::rng::mix64(key) >> 40) as f32 / (1u64 << 24) as f32;
                u < alpha
            }
        }
    }

    fn surface(&self, ray: &crate::geometry::Ray, hit: Hit) -> SurfaceHit {
        let tri = self.accel.hit_triangle(&hit);
        let arrival = self.arrival(ray, &tri, hit.t);
        self.surface_on(&tri, hit.instance, hit.prim, hit.b1, hit.b2, arrival)
    }

    /// `ray` arriving at distance `t` on `tri`: its cone there and the
    /// texture footprint it gives (only texture lookups read them).
    fn arrival(&self, ray: &crate::geometry::Ray, tri: &Triangle, t: f32) -> Arrival {
        if ray.cone == Cone::default() || self.textures.is_empty() {
            return Arrival {
                t,
                ..Arrival::default()
            };
        }
        let width = ray.cone.width_at(t);
        // |cos| to the geometric normal: its side (a mirroring placement
        // turns it) does not matter.
        let cos = (tri.normal().dot(ray.dir) / ray.dir.length()).abs().max(1e-2);
        let footprint = width / cos;
        let lod_scale = footprint * footprint / (2.0 * tri.area());
        Arrival {
            t,
            cone: Cone {
                width,
                spread: ray.cone.spread,
            },
            lod_scale: if lod_scale.is_finite() { lod_scale } else { 0.0 },
        }
    }

    /// Shading data at barycentrics `(b1, b2)` on triangle `prim` of the
    /// world's own triangles (a point sampled on a light).
    pub fn surface_at(&self, prim: u32, b1: f32, b2: f32) -> SurfaceHit {
        self.surface_on(
            &self.accel.triangle(prim),
            NO_INSTANCE,
            prim,
            b1,
            b2,
            Arrival::default(),
        )
    }

    /// [`Self::surface_at`] on `tri` (world space), triangle `prim` of
    /// placed copy `instance`: the slot's stored normals are in its
    /// mesh's space, placed here.
    fn surface_on(&self, tri: &Triangle, instance: u32, prim: u32, b1: f32, b2: f32, arrival: Arrival) -> SurfaceHit {
        let s = &self.shading[prim as usize];
        let b0 = 1.0 - b1 - b2;
        let mut n_interp = b0 * s.normals[0] + b1 * s.normals[1] + b2 * s.normals[2];
        let (n_geo, offset_scale) = match self.accel.placement(instance) {
            None => (s.n_geo, s.offset_scale),
            Some(p) => {
                // The stored winding is the mesh's: a mirror turns it inward.
                let n_geo = if p.mirrors() { -tri.normal() } else { tri.normal() };
                n_interp = p.normal(n_interp);
                if n_interp.dot(n_geo) < 0.0 {
                    n_interp = -n_interp;
                }
                (n_geo, offset_scale(tri))
            }
        };
        let n_interp = n_interp.try_normalize().unwrap_or(n_geo);
        let bary = Vec2::new(b1, b2);
        // Built once, in place: a hit assembled and then patched (its
        // normal mapped through a reference to it) was copied out through
        // the stack, and reading the copy back stalled on store forwarding
        // (≈ 2 % of the path tracer's time on sds).
        SurfaceHit {
            p: tri.point(b1, b2),
            t: arrival.t,
            n_geo,
            n_shading: self.mapped_normal(s.material, prim, instance, bary, n_interp, n_geo),
            bary,
            material: s.material,
            prim,
            instance,
            light: (s.light != u32::MAX).then_some(s.light),
            offset_scale,
            cone: arrival.cone,
            lod_scale: arrival.lod_scale,
        }
    }

    /// The shading normal `n_interp` after material `material`'s normal
    /// map, if any, at barycentrics `bary` of slot `prim` in placed copy
    /// `instance`.
    fn mapped_normal(&self, material: u32, prim: u32, instance: u32, bary: Vec2, n_interp: Vec3, n_geo: Vec3) -> Vec3 {
        let m = &self.materials[material as usize];
        let (Some(map), Some(t)) = (m.normal_texture, self.tangents.get(prim as usize)) else {
            return n_interp;
        };
        // Data, not colour: read at full resolution (see `lookup`).
        let Some(texel) = self.lookup_at(Some(map), prim, bary, false, 0.0) else {
            return n_interp;
        };
        let mut tangent = interpolate(t, bary);
        if let Some(p) = self.accel.placement(instance) {
            tangent = p.tangent(tangent);
        }
        let mapped = perturbed_normal(n_interp, tangent, texel.truncate(), m.normal_scale);
        // A map tilting past the geometric horizon would shade the back of
        // the surface: keep the interpolated normal there.
        if mapped.dot(n_geo) > 0.0 { mapped } else { n_interp }
    }

    /// The unit geometric normal of slot `prim` as stored at load: in its
    /// mesh's space, which for the world's own triangles is world space —
    /// every light's: `Scene::build` flattens emissive shared meshes.
    pub fn geometric_normal(&self, prim: u32) -> Vec3 {
        self.shading[prim as usize].n_geo
    }

    /// `encode_direction(n)` for a normal `n` at `hit`: read from the
    /// hit's shading record when `n` is its slot's geometric normal or
    /// that turned over (an unplaced hit's `n_geo` is the slot's own, bit
    /// for bit), encoded otherwise. The same bytes either way.
    pub fn encoded_normal(&self, hit: &SurfaceHit, n: Vec3) -> [u8; 2] {
        if hit.instance == NO_INSTANCE {
            let s = &self.shading[hit.prim as usize];
            if n == s.n_geo {
                return s.normal_codes[0];
            }
            if n == -s.n_geo {
                return s.normal_codes[1];
            }
        }
        encode_direction(n)
    }

    pub fn material(&self, hit: &SurfaceHit) -> &Material {
        &self.materials[hit.material as usize]
    }

    /// Texture `tex` at the hit, in its UV set, after its transform.
    /// Colour (`srgb`: base colour, emission) is read at the mipmap level
    /// of the hit's footprint: it enters the pixel linearly, so its
    /// average over the footprint is what the pixel's samples would
    /// average to. Data (normal, metallic-roughness maps) is read at full
    /// resolution: shading is not linear in it — an averaged normal map
    /// shades flat and bright (4 % too bright on the scale scene against
    /// the supersampled image; Toksvig or LEAN mapping would be needed).
    fn lookup(&self, tex: Option<TextureRef>, hit: &SurfaceHit, srgb: bool) -> Option<glam::Vec4> {
        let lod_scale = if srgb { hit.lod_scale } else { 0.0 };
        self.lookup_at(tex, hit.prim, hit.bary, srgb, lod_scale)
    }

    /// [`Self::lookup`] at barycentrics `bary` of triangle `prim`, with
    /// [`SurfaceHit::lod_scale`] `lod_scale` (0: full resolution).
    fn lookup_at(
        &self,
        tex: Option<TextureRef>,
        prim: u32,
        bary: Vec2,
        srgb: bool,
        lod_scale: f32,
    ) -> Option<glam::Vec4> {
        let t = tex?;
        let corners = match (t.tex_coord, self.uvs1.get(prim as usize)) {
            (1, Some(uv1)) => uv1,
            _ => self.uv0_corners(prim),
        };
        let uv = t.transform.apply(interpolate(corners, bary));
        let tx = self.textures.get(t.texture)?;
        if lod_scale == 0.0 {
            return Some(tx.sample(uv, srgb));
        }
        // The level whose texels are the footprint's size: log2 of the
        // footprint in texels, √(footprint² · texel area / world area).
        let [a, b, c] = *corners;
        let uv_area2 = (b - a).perp_dot(c - a).abs() * t.transform.area_scale();
        let texels2 = uv_area2 * tx.width as f32 * tx.height as f32;
        let lod = 0.5 * (lod_scale * texels2).log2();
        Some(tx.sample_lod(uv, lod, srgb))
    }

    /// The hit's texture coordinates in its first UV set (`TEXCOORD_0`;
    /// zero where the mesh has none), before any texture transform.
    pub fn uv(&self, hit: &SurfaceHit) -> Vec2 {
        interpolate(self.uv0_corners(hit.prim), hit.bary)
    }

    /// Slot `prim`'s corner coordinates in the first UV set (zero where
    /// no mesh has one): what texture lookups and [`Self::uv`] read.
    fn uv0_corners(&self, prim: u32) -> &[Vec2; 3] {
        self.uvs0.get(prim as usize).unwrap_or(&[Vec2::ZERO; 3])
    }

    /// `COLOR_0` at the hit (white without vertex colours).
    fn vertex_color(&self, prim: u32, bary: Vec2) -> Vec4 {
        self.colors
            .get(prim as usize)
            .map_or(Vec4::ONE, |c| interpolate(c, bary))
    }

    /// The scene's materials, indexed by [`SurfaceHit::material`].
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The BSDF at a hit, with textures applied.
    pub fn bsdf(&self, hit: &SurfaceHit) -> Bsdf {
        if let Some(b) = self.fixed_bsdfs[hit.material as usize] {
            return b;
        }
        let m = self.material(hit);
        let mut params = ShadingParams::of(m);
        params.base_color *= self.vertex_color(hit.prim, hit.bary).truncate();
        if let Some(c) = self.lookup(m.base_color_texture, hit, true) {
            params.base_color *= c.truncate();
        }
        if let Some(mr) = self.lookup(m.metallic_roughness_texture, hit, false) {
            params.roughness *= mr.y;
            params.metallic *= mr.z;
        }
        m.bsdf(params)
    }

    /// Samples incident light at `p` (next-event estimation): the light
    /// sampler's sample, with a textured emitter's radiance read at the
    /// sampled point, as an emitter hit there reads it. `None` when
    /// nothing arrives (a black texel included).
    pub fn sample_li(&self, p: Vec3, u_light: f32, u: Vec2) -> Option<LightSample> {
        let emission = |prim, le, textured, b| self.triangle_light_emission(prim, le, textured, b);
        self.light_sampler.sample_li(&self.lights, p, (u_light, u), emission)
    }

    /// Radiance a triangle light emits from its front face at barycentrics
    /// `b` of its slot `prim`, given its [`Light::Triangle`] fields: the
    /// factor `le`, times the texel where the light is `textured`. Only a
    /// texture needs the point's surface attributes: light samples and
    /// photon emission (once per photon path) skip building a
    /// [`SurfaceHit`] otherwise.
    pub(crate) fn triangle_light_emission(&self, prim: u32, le: Rgb, textured: bool, b: Vec2) -> Rgb {
        if textured {
            self.emitted(&self.surface_at(prim, b.x, b.y), self.geometric_normal(prim))
        } else {
            le
        }
    }

    /// Radiance emitted from a hit towards `wo` (front face only).
    pub fn emitted(&self, hit: &SurfaceHit, wo: Vec3) -> Rgb {
        let m = self.material(hit);
        if !m.is_emissive() || wo.dot(hit.n_geo) <= 0.0 {
            return Rgb::ZERO;
        }
        match self.lookup(m.emissive_texture, hit, true) {
            Some(c) => m.emission * c.truncate(),
            None => m.emission,
        }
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
}
