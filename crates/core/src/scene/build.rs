//! `SceneDescription` → `Scene`: the valid triangles, moved to the origin
//! when far from it, the BVH and the per-slot tables in its order, the
//! lights and their sampler.

use super::surface::offset_scale;
use super::{
    Camera, Light, LightSampler, MeshDesc, MeshInstance, PunctualLight, Scene, SceneDescription, SceneStats, Sphere,
    TriangleShading,
};
use crate::accel::Accel;
use crate::codec::encode_direction;
use crate::geometry::{Bounds, Placement};
use crate::material::{Bsdf, Material, ShadingParams};
use crate::progress::{LoadProgress, LoadStage};
use glam::{Vec2, Vec3, Vec4};

/// Drops the triangles not worth tracing from `mesh`: degenerate and
/// non-finite ones, and any with a vertex index out of range (counted in
/// `stats`); an unknown material becomes material 0.
pub(super) fn keep_valid_triangles(mesh: &mut MeshDesc, materials: usize, stats: &mut SceneStats) {
    let before = mesh.triangles.len();
    let p = &mesh.positions;
    mesh.triangles.retain(|t| {
        if t.iter().any(|&i| i as usize >= p.len()) {
            return false;
        }
        let [a, b, c] = t.map(|i| p[i as usize]);
        let finite = a.is_finite() && b.is_finite() && c.is_finite();
        let area2 = (b - a).cross(c - a).length();
        finite && !area2.is_nan() && area2 > 0.0 && area2.is_finite()
    });
    stats.dropped_triangles += before - mesh.triangles.len();
    if mesh.material as usize >= materials {
        mesh.material = 0;
    }
}

/// A mesh's triangles' corners.
fn corners(mesh: &MeshDesc) -> impl Iterator<Item = [Vec3; 3]> + '_ {
    mesh.triangles.iter().map(|t| t.map(|i| mesh.positions[i as usize]))
}

/// Everything with a position in a scene being built, to move together.
///
/// A scene far from the origin relative to its size is moved to it: f32
/// positions there have spacing comparable to the scene's details and ray
/// offsets (a fixed number of ULPs) become large. Rendering is translation
/// invariant, so nothing else changes; everything in `Scene` (camera,
/// lights, hits) is in the moved frame.
pub(super) struct Recentred<'a> {
    meshes: &'a mut Vec<MeshDesc>,
    instances: &'a mut Vec<MeshInstance>,
    bounds: &'a mut Bounds,
    camera: &'a mut Option<Camera>,
    cameras: &'a mut Vec<(String, Camera)>,
    lights: &'a mut Vec<PunctualLight>,
}

impl Recentred<'_> {
    fn shift(&mut self, shift: Vec3) {
        for p in self.meshes.iter_mut().flat_map(|m| m.positions.iter_mut()) {
            *p -= shift;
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

/// The meshes' vertex attributes as tables over all their vertices (the
/// meshes' in turn), and each triangle's vertices there and material, in
/// load order. A table no mesh has is empty; a mesh without one that
/// others have is filled as [`MeshDesc::of_triangles`] fills it.
pub(super) struct VertexTables {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    tangents: Vec<Vec4>,
    uvs1: Vec<Vec2>,
    colors: Vec<Vec4>,
    triangles: Vec<[u32; 3]>,
    materials: Vec<u32>,
}

impl VertexTables {
    /// The tables of `parts` (the world's meshes, then each shared
    /// mesh), in the order [`Accel::build_instanced`] numbers triangles;
    /// everything is moved out of the meshes.
    fn of(parts: &mut [&mut MeshDesc]) -> VertexTables {
        let mut triangles = Vec::with_capacity(parts.iter().map(|m| m.triangles.len()).sum());
        let mut materials = Vec::with_capacity(triangles.capacity());
        let mut base = 0u32;
        for m in parts.iter_mut() {
            triangles.extend(
                std::mem::take(&mut m.triangles)
                    .into_iter()
                    .map(|t| t.map(|i| i + base)),
            );
            materials.extend(std::iter::repeat_n(m.material, triangles.len() - materials.len()));
            base += m.positions.len() as u32;
        }
        // Unit normals, zero where there is none (the corner then takes
        // the triangle's geometric normal, as a mesh without normals).
        let mut normals = table(parts, |m| &mut m.normals, Vec3::ZERO);
        normals
            .iter_mut()
            .for_each(|n| *n = n.try_normalize().unwrap_or(Vec3::ZERO));
        let uvs = table(parts, |m| &mut m.uvs, Vec2::ZERO);
        let tangents = table(parts, |m| &mut m.tangents, Vec4::ZERO);
        let uvs1 = table(parts, |m| &mut m.uvs1, Vec2::ZERO);
        let colors = table(parts, |m| &mut m.colors, Vec4::ONE);
        // Last: the tables above fill by the positions' count.
        let mut positions = Vec::with_capacity(base as usize);
        parts
            .iter_mut()
            .for_each(|m| positions.extend(std::mem::take(&mut m.positions)));
        VertexTables {
            positions,
            normals,
            uvs,
            tangents,
            uvs1,
            colors,
            triangles,
            materials,
        }
    }
}

/// One attribute over every part's vertices, moved out of them, or
/// nothing when no part has it (a scene pays only for the vertex
/// attributes it uses).
fn table<T: Copy>(parts: &mut [&mut MeshDesc], attr: impl Fn(&mut MeshDesc) -> &mut Option<Vec<T>>, none: T) -> Vec<T> {
    if parts.iter_mut().all(|m| attr(m).is_none()) {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(parts.iter().map(|m| m.positions.len()).sum());
    for m in parts.iter_mut() {
        let n = m.positions.len();
        match attr(m).take() {
            Some(t) => out.extend(t),
            None => out.extend(std::iter::repeat_n(none, n)),
        }
    }
    out
}

/// Material `m`'s BSDF if every hit on it has the same one: no texture
/// changes its parameters and the scene has no vertex colours
/// (`vertex_colours`). The same value `Scene::bsdf` computes at a hit
/// (white vertex colour and no texture leave the parameters' bits as they
/// are).
pub(super) fn fixed_bsdf(m: &Material, vertex_colours: bool) -> Option<Bsdf> {
    let textured =
        m.base_color_texture.is_some() || m.metallic_roughness_texture.is_some() || m.specular_color_texture.is_some();
    (!textured && !vertex_colours).then(|| m.bsdf(ShadingParams::of(m)))
}

/// Each BVH slot's corners with the vertices renumbered in the order the
/// slots first use them, so the vertices of nearby slots lie near each
/// other; and the old index of each new vertex.
fn slot_vertices(order: &[u32], triangles: &[[u32; 3]], vertices: usize) -> (Vec<[u32; 3]>, Vec<u32>) {
    let mut new = vec![u32::MAX; vertices];
    let mut old = Vec::with_capacity(vertices);
    let slots = order
        .iter()
        .map(|&t| {
            triangles[t as usize].map(|v| {
                if new[v as usize] == u32::MAX {
                    new[v as usize] = old.len() as u32;
                    old.push(v);
                }
                new[v as usize]
            })
        })
        .collect();
    (slots, old)
}

/// A vertex table in [`slot_vertices`]' order (empty stays empty).
fn in_vertex_order<T: Copy>(old: &[u32], table: Vec<T>) -> Vec<T> {
    if table.is_empty() {
        return table;
    }
    old.iter().map(|&v| table[v as usize]).collect()
}

/// Per-triangle shading data in BVH order, and the area lights of the
/// emissive triangles (counted in `stats`, with the specular ones).
pub(super) fn triangle_shading(
    accel: &Accel,
    order: &[u32],
    tables: &VertexTables,
    materials: &[Material],
    stats: &mut SceneStats,
) -> (Vec<TriangleShading>, Vec<Light>) {
    let mut shading = Vec::with_capacity(order.len());
    let mut lights = Vec::new();
    for (slot, &orig) in order.iter().enumerate() {
        let orig = orig as usize;
        let tri = accel.triangle(slot as u32);
        let ng = tri.normal();
        let normals = tables.triangles[orig].map(|v| match tables.normals.get(v as usize) {
            Some(&n) if n != Vec3::ZERO => {
                if n.dot(ng) < 0.0 {
                    -n
                } else {
                    n
                }
            }
            _ => ng,
        });
        let material_id = tables.materials[orig];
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
pub(super) fn named_cameras(cameras: Vec<(String, Camera)>, camera: Camera) -> Vec<(String, Camera)> {
    if cameras.is_empty() {
        vec![("scene camera".to_string(), camera)]
    } else {
        cameras
    }
}

/// The box around `triangles` and the placed meshes (each placement's
/// box holds its mesh's object-space box).
pub(super) fn bounds_of(world: &[MeshDesc], meshes: &[MeshDesc], instances: &[MeshInstance]) -> Bounds {
    let box_of = |m: &MeshDesc| {
        let mut b = Bounds::EMPTY;
        corners(m).flatten().for_each(|p| b.grow(p));
        b
    };
    let mut bounds = Bounds::EMPTY;
    for b in world.iter().map(box_of) {
        bounds.grow(b.min);
        bounds.grow(b.max);
    }
    let mesh_boxes: Vec<Bounds> = meshes.iter().map(box_of).collect();
    for i in instances {
        let b = mesh_boxes[i.mesh as usize].placed(&i.placement);
        bounds.grow(b.min);
        bounds.grow(b.max);
    }
    bounds
}

/// Appends the file's punctual lights, counted in `stats`.
pub(super) fn add_punctual_lights(lights: &mut Vec<Light>, punctual: Vec<PunctualLight>, stats: &mut SceneStats) {
    for p in punctual {
        match p {
            PunctualLight::Point { .. } => stats.point_lights += 1,
            PunctualLight::Spot { .. } => stats.spot_lights += 1,
            PunctualLight::Directional { .. } => stats.directional_lights += 1,
        }
        lights.push(Light::from_punctual(p));
    }
}

/// How far to move a scene to bring it to the origin: its centre when that
/// is more than 8 scene radii away (else none, so ordinary scenes keep
/// their exact coordinates).
pub(super) fn recentring_shift(bounds: &Bounds) -> Vec3 {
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
/// (the world's meshes by [`MeshDesc::instance`], each mesh placement by
/// its id).
pub(super) fn specular_object_bounds(
    world: &[MeshDesc],
    meshes: &[MeshDesc],
    instances: &[MeshInstance],
    materials: &[Material],
) -> Vec<Sphere> {
    use std::collections::BTreeMap;
    let is_specular = |m: &&MeshDesc| materials[m.material as usize].is_ideal_specular();
    // (object, world-space corners) of every specular triangle.
    let specular = || {
        let own = world
            .iter()
            .filter(is_specular)
            .flat_map(|m| corners(m).map(|c| (m.instance, c)));
        let placed = instances.iter().flat_map(|i| {
            let m = &meshes[i.mesh as usize];
            is_specular(&m)
                .then_some(m)
                .into_iter()
                .flat_map(move |m| corners(m).map(move |c| (i.id, c.map(|p| i.placement.point(p)))))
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

/// What a scene is built from: a description whose triangles are the
/// valid ones only, emissive meshes copied per placement, moved to the
/// origin when it lies far from it; its bounds and the counts so far.
struct World {
    desc: SceneDescription,
    bounds: Bounds,
    stats: SceneStats,
}

impl World {
    fn of(mut desc: SceneDescription) -> World {
        if desc.materials.is_empty() {
            desc.materials.push(Material::default());
        }
        // Lights are sampled on world-space triangles: emissive meshes are
        // copied per placement (the one place this rule lives).
        let emissive: Vec<bool> = desc.materials.iter().map(Material::is_emissive).collect();
        desc.flatten_meshes(|m| emissive.get(m.material as usize) == Some(&true));
        // Loose triangles become meshes after the file's: one list to build.
        let loose = MeshDesc::of_triangles(&std::mem::take(&mut desc.triangles));
        desc.world_meshes.extend(loose);
        let mut stats = SceneStats::default();
        let materials = desc.materials.len();
        for m in desc.world_meshes.iter_mut().chain(desc.meshes.iter_mut()) {
            keep_valid_triangles(m, materials, &mut stats);
        }
        if stats.dropped_triangles > 0 {
            desc.warnings.push(format!(
                "dropped {} degenerate triangle(s) (zero area or non-finite vertices)",
                stats.dropped_triangles
            ));
        }
        let SceneDescription { meshes, instances, .. } = &mut desc;
        instances.retain(|i| meshes.get(i.mesh as usize).is_some_and(|m| !m.triangles.is_empty()));
        let mut bounds = bounds_of(&desc.world_meshes, &desc.meshes, &desc.instances);
        let shift = recentring_shift(&bounds);
        if shift != Vec3::ZERO {
            let mut world = Recentred {
                meshes: &mut desc.world_meshes,
                instances: &mut desc.instances,
                bounds: &mut bounds,
                camera: &mut desc.camera,
                cameras: &mut desc.cameras,
                lights: &mut desc.lights,
            };
            world.shift(shift);
            desc.warnings.push(format!(
                "the scene lies far from the origin (centre {shift}); it is rendered moved to the origin"
            ));
        }
        World { desc, bounds, stats }
    }
}

/// The BVH and what each of its triangle slots carries: shading records,
/// the triangle lights, and the vertex tables.
struct Geometry {
    accel: Accel,
    shading: Vec<TriangleShading>,
    lights: Vec<Light>,
    slot_vertices: Vec<[u32; 3]>,
    tangents: Vec<Vec4>,
    uvs0: Vec<Vec2>,
    uvs1: Vec<Vec2>,
    colors: Vec<Vec4>,
}

impl Geometry {
    /// Builds it from the world's meshes and the shared ones: their
    /// vertex attributes become the scene's tables, their positions
    /// obvhs's triangles (the only copy of the triangles' corners while
    /// the BVH, the load's memory peak, is built).
    fn build(
        mut world: Vec<MeshDesc>,
        mut meshes: Vec<MeshDesc>,
        (instances, materials): (&[MeshInstance], &[Material]),
        stats: &mut SceneStats,
        progress: &LoadProgress,
    ) -> Geometry {
        let mesh_positions: Vec<Vec<[Vec3; 3]>> = meshes.iter().map(|m| corners(m).collect()).collect();
        let world_triangles = world.iter().map(|m| m.triangles.len()).sum::<usize>();
        stats.instances = instances.len();
        stats.instanced_triangles = instances.iter().map(|i| meshes[i.mesh as usize].triangles.len()).sum();
        stats.triangles = world_triangles + stats.instanced_triangles;
        let mut parts: Vec<&mut MeshDesc> = world.iter_mut().chain(meshes.iter_mut()).collect();
        let mut tables = VertexTables::of(&mut parts);
        drop((world, meshes));
        let vertices = tables.positions.len();
        let placements: Vec<(u32, Placement)> = instances.iter().map(|i| (i.mesh, i.placement)).collect();
        let world_corners = |i: u32| tables.triangles[i as usize].map(|v| tables.positions[v as usize]);
        let parts_done = |done, total| progress.set(LoadStage::Bvh, done, total);
        let world_tree = (world_triangles, world_corners, &parts_done as &dyn Fn(usize, usize));
        let (accel, order) = Accel::build_reporting(world_tree, mesh_positions, &placements);
        tables.positions = Vec::new();
        let (shading, lights) = triangle_shading(&accel, &order, &tables, materials, stats);
        crate::accel::huge_pages::advise(&shading);
        let VertexTables {
            tangents,
            uvs,
            uvs1,
            colors,
            triangles,
            ..
        } = tables;
        let none = tangents.is_empty() && colors.is_empty() && uvs.is_empty() && uvs1.is_empty();
        let (slot_vertices, old_vertex) = if none {
            (Vec::new(), Vec::new())
        } else {
            slot_vertices(&order, &triangles, vertices)
        };
        drop(triangles);
        Geometry {
            accel,
            shading,
            lights,
            slot_vertices,
            tangents: in_vertex_order(&old_vertex, tangents),
            uvs0: in_vertex_order(&old_vertex, uvs),
            uvs1: in_vertex_order(&old_vertex, uvs1),
            colors: in_vertex_order(&old_vertex, colors),
        }
    }
}

impl Scene {
    /// Builds the BVH and the light sampler. Degenerate triangles (zero area,
    /// non-finite vertices) are dropped and counted in `stats`.
    pub fn build(desc: SceneDescription) -> Scene {
        Scene::build_reporting(desc, &LoadProgress::new())
    }

    /// [`Scene::build`], reporting to `progress` as it goes.
    pub fn build_reporting(desc: SceneDescription, progress: &LoadProgress) -> Scene {
        let World {
            desc,
            bounds,
            mut stats,
        } = World::of(desc);
        let SceneDescription {
            name,
            world_meshes,
            triangles: _,
            meshes,
            instances,
            materials,
            textures,
            lights: punctual,
            camera,
            cameras,
            image_size,
            warnings,
            missing_textures: _,
            environment,
            default_environment,
        } = desc;
        let specular_bounds = specular_object_bounds(&world_meshes, &meshes, &instances, &materials);
        let geometry = Geometry::build(world_meshes, meshes, (&instances, &materials), &mut stats, progress);
        progress.set(LoadStage::Finishing, 0, 1);
        let Geometry {
            accel,
            shading,
            mut lights,
            slot_vertices,
            tangents,
            uvs0,
            uvs1,
            colors,
        } = geometry;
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
        let has_unlit = materials.iter().any(|m| m.unlit);
        let culls_back_faces = materials.iter().any(Material::culls_back_faces);
        let fixed_bsdfs = materials.iter().map(|m| fixed_bsdf(m, !colors.is_empty())).collect();
        let mut scene = Scene {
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
            has_unlit,
            culls_back_faces,
            default_environment,
            slot_vertices,
            tangents,
            uvs0,
            uvs1,
            colors,
        };
        if default_environment {
            scene.light_an_enclosed_camera();
        }
        progress.set(LoadStage::Done, 1, 1);
        scene
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(z: f32) -> MeshDesc {
        MeshDesc {
            positions: vec![
                Vec3::new(0.0, 0.0, z),
                Vec3::new(1.0, 0.0, z),
                Vec3::new(1.0, 1.0, z),
                Vec3::new(0.0, 1.0, z),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            ..Default::default()
        }
    }

    /// Meshes that lack an attribute another has are filled as a mesh
    /// without it reads, vertex for vertex: every table then has one
    /// entry per vertex and each triangle names its own mesh's vertices.
    #[test]
    fn vertex_tables_fill_what_a_mesh_lacks_vertex_for_vertex() {
        let mut a = quad(0.0);
        a.normals = Some(vec![Vec3::Z * 2.0; 4]);
        a.tangents = Some(vec![Vec4::new(1.0, 0.0, 0.0, -1.0); 4]);
        a.material = 1;
        let mut b = quad(1.0);
        b.positions.push(Vec3::splat(9.0)); // unused by its triangles
        b.uvs = Some((0..5).map(|k| Vec2::splat(k as f32)).collect());
        b.colors = Some(vec![Vec4::splat(0.5); 5]);
        let c = quad(2.0);
        let (mut a2, mut b2, mut c2) = (a.clone(), b.clone(), c.clone());
        let t = VertexTables::of(&mut [&mut a2, &mut b2, &mut c2]);
        assert_eq!(t.positions.len(), 13);
        for len in [t.normals.len(), t.uvs.len(), t.tangents.len(), t.colors.len()] {
            assert_eq!(len, 13);
        }
        assert!(t.uvs1.is_empty(), "no mesh has a second UV set");
        assert_eq!(
            t.triangles,
            vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7], [9, 10, 11], [9, 11, 12]]
        );
        assert_eq!(t.materials, vec![1, 1, 0, 0, 0, 0]);
        assert_eq!(t.normals[0], Vec3::Z, "unit normals");
        assert_eq!((t.normals[4], t.normals[12]), (Vec3::ZERO, Vec3::ZERO), "none: zero");
        assert_eq!(
            (t.tangents[3], t.tangents[4]),
            (Vec4::new(1.0, 0.0, 0.0, -1.0), Vec4::ZERO)
        );
        assert_eq!(
            (t.uvs[3], t.uvs[4], t.uvs[8], t.uvs[9]),
            (Vec2::ZERO, Vec2::ZERO, Vec2::splat(4.0), Vec2::ZERO)
        );
        assert_eq!(
            (t.colors[0], t.colors[5], t.colors[9]),
            (Vec4::ONE, Vec4::splat(0.5), Vec4::ONE)
        );
        assert_eq!(t.positions[9], Vec3::new(0.0, 0.0, 2.0));
    }
}
