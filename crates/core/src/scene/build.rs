//! `SceneDescription` → `Scene`: the valid triangles, moved to the origin
//! when far from it, the BVH and the per-slot tables in its order, the
//! lights and their sampler.

use super::surface::offset_scale;
use super::{
    Camera, Light, LightSampler, MeshInstance, PunctualLight, Scene, SceneDescription, SceneStats, Sphere,
    TriangleDesc, TriangleShading,
};
use crate::accel::Accel;
use crate::codec::encode_direction;
use crate::geometry::{Bounds, Placement};
use crate::material::{Bsdf, Material, ShadingParams};
use glam::{Vec2, Vec3, Vec4};

/// The triangles worth tracing: degenerate and non-finite ones are dropped
/// (counted in `stats`), unknown materials become material 0. In
/// place: a second `Vec` of descriptions (~250 B a triangle) would double
/// them while both live.
pub(super) fn valid_triangles(
    mut triangles: Vec<TriangleDesc>,
    materials: usize,
    stats: &mut SceneStats,
) -> Vec<TriangleDesc> {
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
pub(super) struct Recentred<'a> {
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
pub(super) struct LoadOrderAttributes {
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
pub(super) fn table<T: Copy>(parts: &[&[TriangleDesc]], attr: impl Fn(&TriangleDesc) -> Option<T>, none: T) -> Vec<T> {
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
pub(super) fn fixed_bsdf(m: &Material, vertex_colours: bool) -> Option<Bsdf> {
    let textured =
        m.base_color_texture.is_some() || m.metallic_roughness_texture.is_some() || m.specular_color_texture.is_some();
    (!textured && !vertex_colours).then(|| m.bsdf(ShadingParams::of(m)))
}

/// A load-order table in BVH slot order (empty stays empty).
pub(super) fn in_slot_order<T: Copy>(order: &[u32], table: Vec<T>) -> Vec<T> {
    if table.is_empty() {
        return table;
    }
    order.iter().map(|&i| table[i as usize]).collect()
}

/// Per-triangle shading data in BVH order, and the area lights of the
/// emissive triangles (counted in `stats`, with the specular ones).
pub(super) fn triangle_shading(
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
pub(super) fn named_cameras(cameras: Vec<(String, Camera)>, camera: Camera) -> Vec<(String, Camera)> {
    if cameras.is_empty() {
        vec![("scene camera".to_string(), camera)]
    } else {
        cameras
    }
}

/// The box around `triangles` and the placed meshes (each placement's
/// box holds its mesh's object-space box).
pub(super) fn bounds_of(
    triangles: &[TriangleDesc],
    meshes: &[Vec<TriangleDesc>],
    instances: &[MeshInstance],
) -> Bounds {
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
/// (the world's by [`TriangleDesc::instance`], each mesh placement by its
/// id).
pub(super) fn specular_object_bounds(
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
        desc.flatten_meshes(|m| m.iter().any(|t| emissive.get(t.material as usize) == Some(&true)));
        let mut stats = SceneStats::default();
        let materials = desc.materials.len();
        desc.triangles = valid_triangles(std::mem::take(&mut desc.triangles), materials, &mut stats);
        desc.meshes = std::mem::take(&mut desc.meshes)
            .into_iter()
            .map(|m| valid_triangles(m, materials, &mut stats))
            .collect();
        if stats.dropped_triangles > 0 {
            desc.warnings.push(format!(
                "dropped {} degenerate triangle(s) (zero area or non-finite vertices)",
                stats.dropped_triangles
            ));
        }
        let SceneDescription { meshes, instances, .. } = &mut desc;
        instances.retain(|i| meshes.get(i.mesh as usize).is_some_and(|m| !m.is_empty()));
        let mut bounds = bounds_of(&desc.triangles, &desc.meshes, &desc.instances);
        let shift = recentring_shift(&bounds);
        if shift != Vec3::ZERO {
            let mut world = Recentred {
                triangles: &mut desc.triangles,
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
/// the triangle lights, and the attribute tables in slot order.
struct Geometry {
    accel: Accel,
    shading: Vec<TriangleShading>,
    lights: Vec<Light>,
    tangents: Vec<[Vec4; 3]>,
    uvs0: Vec<[Vec2; 3]>,
    uvs1: Vec<[Vec2; 3]>,
    colors: Vec<[Vec4; 3]>,
}

impl Geometry {
    /// Builds it from the world's triangles and shared meshes, which are
    /// dropped before the BVH build: that build is the load's memory peak,
    /// and obvhs's triangles are then the one copy of the positions.
    fn build(
        triangles: Vec<TriangleDesc>,
        meshes: Vec<Vec<TriangleDesc>>,
        instances: &[MeshInstance],
        materials: &[Material],
        stats: &mut SceneStats,
    ) -> Geometry {
        let parts: Vec<&[TriangleDesc]> = std::iter::once(&triangles[..])
            .chain(meshes.iter().map(|m| &m[..]))
            .collect();
        let attrs = LoadOrderAttributes::of(&parts);
        let positions: Vec<[Vec3; 3]> = triangles.iter().map(|t| t.positions).collect();
        let mesh_positions: Vec<Vec<[Vec3; 3]>> =
            meshes.iter().map(|m| m.iter().map(|t| t.positions).collect()).collect();
        stats.instances = instances.len();
        stats.instanced_triangles = instances.iter().map(|i| meshes[i.mesh as usize].len()).sum();
        stats.triangles = triangles.len() + stats.instanced_triangles;
        drop((triangles, meshes));
        let placements: Vec<(u32, Placement)> = instances.iter().map(|i| (i.mesh, i.placement)).collect();
        let (accel, order) = Accel::build_instanced(positions, mesh_positions, &placements);
        let (shading, lights) = triangle_shading(&accel, &order, &attrs, materials, stats);
        crate::accel::huge_pages::advise(&shading);
        let LoadOrderAttributes {
            tangents,
            uvs,
            uvs1,
            colors,
            ..
        } = attrs;
        Geometry {
            accel,
            shading,
            lights,
            tangents: in_slot_order(&order, tangents),
            uvs0: in_slot_order(&order, uvs),
            uvs1: in_slot_order(&order, uvs1),
            colors: in_slot_order(&order, colors),
        }
    }
}

impl Scene {
    /// Builds the BVH and the light sampler. Degenerate triangles (zero area,
    /// non-finite vertices) are dropped and counted in `stats`.
    pub fn build(desc: SceneDescription) -> Scene {
        let World {
            desc,
            bounds,
            mut stats,
        } = World::of(desc);
        let SceneDescription {
            name,
            triangles,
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
        let specular_bounds = specular_object_bounds(&triangles, &meshes, &instances, &materials);
        let geometry = Geometry::build(triangles, meshes, &instances, &materials, &mut stats);
        let Geometry {
            accel,
            shading,
            mut lights,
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
            tangents,
            uvs0,
            uvs1,
            colors,
        };
        if default_environment {
            scene.light_an_enclosed_camera();
        }
        scene
    }
}
