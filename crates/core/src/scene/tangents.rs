//! Tangent frames for normal maps. glTF's normal maps are baked in
//! MikkTSpace: a file's `TANGENT` attribute is used as given, and a mesh
//! without one gets MikkTSpace tangents from the `mikktspace` crate, the
//! reference implementation's port, so the map's normals come out as the
//! baker meant them.

use super::MeshDesc;
use glam::{Vec2, Vec3, Vec4};
use std::collections::HashMap;

/// One primitive's triangles as mikktspace reads them (object space).
struct Mesh<'a> {
    positions: &'a [Vec3],
    /// Per vertex; `None`: each face's own normal.
    normals: Option<&'a [Vec3]>,
    uvs: &'a [Vec2],
    triangles: &'a [[u32; 3]],
    /// Per triangle corner.
    out: Vec<[Vec4; 3]>,
}

impl Mesh<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.triangles[face][vert] as usize
    }
}

impl mikktspace::Geometry for Mesh<'_> {
    fn num_faces(&self) -> usize {
        self.triangles.len()
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.positions[self.vertex(face, vert)].to_array()
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        let n = match self.normals {
            Some(ns) => ns[self.vertex(face, vert)],
            None => {
                let p = self.triangles[face].map(|i| self.positions[i as usize]);
                (p[1] - p[0]).cross(p[2] - p[0])
            }
        };
        n.normalize_or_zero().to_array()
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.uvs[self.vertex(face, vert)].to_array()
    }

    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        self.out[face][vert] = Vec4::from_array(tangent);
    }
}

/// MikkTSpace tangents (xyz, w = bitangent sign) at each corner of
/// `triangles` (vertex indices into the other slices, all checked by the
/// caller). `None` when the algorithm fails (degenerate UVs everywhere).
/// Vertex by vertex in parallel where that is exact
/// ([`super::mikktspace_fast`]), else the crate's.
pub(crate) fn mikktspace_tangents(
    positions: &[Vec3],
    normals: Option<&[Vec3]>,
    uvs: &[Vec2],
    triangles: &[[u32; 3]],
) -> Option<Vec<[Vec4; 3]>> {
    if let Some(fast) = normals.and_then(|ns| super::mikktspace_fast::tangents(positions, ns, uvs, triangles)) {
        return Some(fast);
    }
    reference_tangents(positions, normals, uvs, triangles)
}

/// The `mikktspace` crate's tangents (the reference implementation's port).
pub(super) fn reference_tangents(
    positions: &[Vec3],
    normals: Option<&[Vec3]>,
    uvs: &[Vec2],
    triangles: &[[u32; 3]],
) -> Option<Vec<[Vec4; 3]>> {
    let mut mesh = Mesh {
        positions,
        normals,
        uvs,
        triangles,
        out: vec![[Vec4::ZERO; 3]; triangles.len()],
    };
    mikktspace::generate_tangents(&mut mesh).then_some(mesh.out)
}

/// `mesh.tangents` from tangents per triangle corner: a vertex whose
/// corners got different ones (MikkTSpace's groups differ where the UV
/// mapping's orientation flips) is copied, once per further tangent, and
/// those corners moved to the copy.
pub(crate) fn split_by_tangent(mesh: &mut MeshDesc, corners: &[[Vec4; 3]]) {
    let n = mesh.positions.len();
    let bits = |t: Vec4| t.to_array().map(f32::to_bits);
    let mut tangents = vec![Vec4::ZERO; n];
    let mut set = vec![false; n];
    let mut copies: HashMap<(u32, [u32; 4]), u32> = HashMap::new();
    let mut sources: Vec<u32> = Vec::new();
    for (tri, ts) in mesh.triangles.iter_mut().zip(corners) {
        for (v, &t) in tri.iter_mut().zip(ts) {
            let i = *v as usize;
            if !set[i] {
                (set[i], tangents[i]) = (true, t);
            } else if bits(tangents[i]) != bits(t) {
                *v = *copies.entry((*v, bits(t))).or_insert_with(|| {
                    sources.push(*v);
                    tangents.push(t);
                    (n + sources.len() - 1) as u32
                });
            }
        }
    }
    fn extend<T: Copy>(table: &mut Vec<T>, sources: &[u32]) {
        let copied: Vec<T> = sources.iter().map(|&v| table[v as usize]).collect();
        table.extend(copied);
    }
    extend(&mut mesh.positions, &sources);
    if let Some(table) = &mut mesh.normals {
        extend(table, &sources);
    }
    for table in [&mut mesh.uvs, &mut mesh.uvs1].into_iter().flatten() {
        extend(table, &sources);
    }
    if let Some(table) = &mut mesh.colors {
        extend(table, &sources);
    }
    mesh.tangents = Some(tangents);
}

/// The normal a tangent-space normal map texel `rgb` (in [0, 1], linear)
/// stands for, at shading normal `n` with tangent `t` (xyz, w the
/// bitangent's sign): `normalize(x·T + y·B + z·N)` with `(x, y, z) = 2·rgb
/// − 1`, x and y scaled by the material's `scale`. `n` itself when the
/// frame or the texel is degenerate.
pub fn perturbed_normal(n: Vec3, t: Vec4, rgb: Vec3, scale: f32) -> Vec3 {
    let tangent = (t.truncate() - n * n.dot(t.truncate())).normalize_or_zero();
    if tangent == Vec3::ZERO || !tangent.is_finite() {
        return n;
    }
    let sign = if t.w < 0.0 { -1.0 } else { 1.0 };
    let bitangent = n.cross(tangent) * sign;
    let m = rgb * 2.0 - Vec3::ONE;
    let mapped = tangent * (m.x * scale) + bitangent * (m.y * scale) + n * m.z;
    match mapped.try_normalize() {
        Some(v) if v.is_finite() => v,
        _ => n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat quad in the xy plane with u along +x: MikkTSpace's tangent
    /// points along +u; a texel of "straight up" gives the normal back and
    /// one tilted towards +u tilts the normal towards the tangent.
    /// A vertex whose corners got two tangents is split in two: every
    /// corner then reads its own tangent and, as before, its position,
    /// normal, UVs and colour; a vertex with one tangent is not copied.
    #[test]
    fn a_vertex_with_two_tangents_is_split() {
        let mut mesh = MeshDesc {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            normals: Some(vec![Vec3::Z; 4]),
            uvs: Some(vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]),
            colors: Some((0..4).map(|k| Vec4::splat(k as f32)).collect()),
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            ..Default::default()
        };
        let (a, b) = (Vec4::new(1.0, 0.0, 0.0, 1.0), Vec4::new(0.0, 1.0, 0.0, -1.0));
        let corners = [[a, a, a], [b, a, b]];
        let before: Vec<_> = mesh.triangle_descs().collect();
        split_by_tangent(&mut mesh, &corners);
        assert_eq!(
            mesh.positions.len(),
            5,
            "vertex 0 copied once; vertex 2 got one tangent twice"
        );
        for (k, t) in before.iter().enumerate() {
            let after = mesh.triangle(k);
            assert_eq!(after.tangents, Some(corners[k]));
            assert_eq!(
                (after.positions, after.normals, after.uvs, after.colors),
                (t.positions, t.normals, t.uvs, t.colors)
            );
        }
        assert_eq!(mesh.triangles[1][2], 3, "vertex 3 has one tangent: kept");
    }

    #[test]
    fn a_flat_quads_tangents_follow_u_and_map_texels_to_the_frame() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let uvs = [
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 0.0),
        ];
        let tris = [[0, 1, 2], [0, 2, 3]];
        let t = mikktspace_tangents(&positions, None, &uvs, &tris).expect("regular UVs");
        for corner in t.iter().flatten() {
            assert!((corner.truncate() - Vec3::X).length() < 1e-5, "{corner}");
            assert_eq!(corner.w.abs(), 1.0);
        }
        let n = Vec3::Z;
        // (0.5, 0.5, 1) is the unperturbed normal.
        assert!((perturbed_normal(n, t[0][0], Vec3::new(0.5, 0.5, 1.0), 1.0) - n).length() < 1e-6);
        // Tilted towards +u by 45°: (x, z) = (1, 1)/√2 → rgb = (x+1)/2.
        let k = std::f32::consts::FRAC_1_SQRT_2;
        let tilted = perturbed_normal(n, t[0][0], Vec3::new((k + 1.0) / 2.0, 0.5, (k + 1.0) / 2.0), 1.0);
        assert!((tilted - Vec3::new(k, 0.0, k)).length() < 1e-5, "{tilted}");
        // Scale 0 flattens the map; a degenerate tangent keeps n.
        assert!((perturbed_normal(n, t[0][0], Vec3::new(1.0, 0.0, 0.5), 0.0) - n).length() < 1e-6);
        assert_eq!(perturbed_normal(n, Vec4::new(0.0, 0.0, 1.0, 1.0), Vec3::ONE, 1.0), n);
    }
}
