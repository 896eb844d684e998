//! MikkTSpace's tangents computed vertex by vertex, in parallel.
//!
//! The `mikktspace` crate (a port of Mikkelsen's reference C code) ran
//! single-threaded and took 23 of the 27 s that the 10 M-triangle scale
//! scene's load took. Its result at a triangle corner depends only on the
//! triangles around the same vertex: it merges vertices with equal
//! position, normal and UV; groups the corners at a vertex that are joined
//! by shared edges and map the texture with the same orientation; and
//! gives every corner of a group the angle-weighted sum of the group's
//! face tangents, projected into the vertex's tangent plane, normalised
//! (faces in ascending order, as the reference sorts them). So each vertex
//! can be done alone.
//!
//! That holds where none of the reference's special cases arise: every
//! triangle has three distinct positions and a non-zero UV area (its
//! degenerate and "group with any" paths depend on the order it meets
//! triangles in), no directed edge is used twice (it pairs non-manifold
//! edges by sort order), no two face tangents at a vertex point exactly
//! opposite (its angular threshold of 180° splits those), every value is
//! finite. [`tangents`] checks each and answers `None` when one fails; the
//! caller then runs the crate. Where it answers, it performs the
//! reference's floating-point operations in the reference's order: the
//! test compares with the crate bit for bit.

use glam::{Vec2, Vec3, Vec4};
use rayon::prelude::*;

/// MikkTSpace tangents (xyz, w = bitangent sign) at each corner of
/// `triangles`, from per-vertex `positions`, `normals` and `uvs` (indices
/// checked by the caller); `None` where the mesh needs the reference's
/// special cases (module docs).
pub(super) fn tangents(
    positions: &[Vec3],
    normals: &[Vec3],
    uvs: &[Vec2],
    triangles: &[[u32; 3]],
) -> Option<Vec<[Vec4; 3]>> {
    let mesh = Mesh {
        positions,
        normals,
        uvs,
        triangles,
    };
    if triangles.is_empty() || !mesh.all_finite() {
        return None;
    }
    let canonical = merged_vertices(&mesh);
    let corners = CornersByVertex::of(triangles, &canonical);
    let per_vertex: Option<Vec<Vec<Vec4>>> = corners
        .vertices()
        .par_chunks(4096)
        .map_init(Vec::new, |scratch, chunk| {
            let mut out = Vec::new();
            for range in chunk {
                vertex_tangents(
                    &mesh,
                    &canonical,
                    &corners.corners[range.0 as usize..range.1 as usize],
                    scratch,
                    &mut out,
                )?;
            }
            Some(out)
        })
        .collect();
    Some(corners.scatter(per_vertex?, triangles.len()))
}

/// The mesh as MikkTSpace reads it.
struct Mesh<'a> {
    positions: &'a [Vec3],
    normals: &'a [Vec3],
    uvs: &'a [Vec2],
    triangles: &'a [[u32; 3]],
}

impl Mesh<'_> {
    fn all_finite(&self) -> bool {
        self.positions.par_iter().all(|p| p.is_finite())
            && self.normals.par_iter().all(|n| n.is_finite())
            && self.uvs.par_iter().all(|t| t.is_finite())
    }

    /// The normal the reference is given at vertex `v` (as `tangents.rs`
    /// hands it to the crate).
    fn normal(&self, v: u32) -> Vec3 {
        self.normals[v as usize].normalize_or_zero()
    }

    fn position(&self, v: u32) -> Vec3 {
        self.positions[v as usize]
    }
}

/// Each vertex's representative: the first vertex with the same
/// position, normal and UV (compared as the reference does, `==` on each
/// float, so −0 and 0 are one value).
fn merged_vertices(mesh: &Mesh) -> Vec<u32> {
    let n = mesh.positions.len();
    let key = |v: usize| -> [u32; 8] {
        let p = mesh.positions[v];
        let q = mesh.normal(v as u32);
        let t = mesh.uvs[v];
        // `+ 0.0` turns −0 into 0; all values are finite.
        [p.x, p.y, p.z, q.x, q.y, q.z, t.x, t.y].map(|c| (c + 0.0).to_bits())
    };
    let mut by_key: Vec<(u64, u32)> = (0..n).into_par_iter().map(|v| (hash(&key(v)), v as u32)).collect();
    by_key.par_sort_unstable();
    let mut canonical: Vec<u32> = (0..n as u32).collect();
    for run in by_key.chunk_by(|a, b| a.0 == b.0).filter(|r| r.len() > 1) {
        // Equal hashes: usually equal vertices; compare the keys to be sure.
        for (k, &(_, v)) in run.iter().enumerate() {
            if let Some(&(_, first)) = run[..k].iter().find(|&&(_, u)| key(u as usize) == key(v as usize)) {
                canonical[v as usize] = canonical[first as usize];
            }
        }
    }
    canonical
}

/// FNV-1a over a vertex key.
fn hash(key: &[u32; 8]) -> u64 {
    key.iter().fold(0xcbf2_9ce4_8422_2325, |h, &w| {
        let h = (h ^ u64::from(w & 0xffff)).wrapping_mul(0x0100_0000_01b3);
        (h ^ u64::from(w >> 16)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The triangle corners (`3·face + corner`) at each merged vertex, faces
/// ascending.
struct CornersByVertex {
    corners: Vec<u32>,
    /// Each merged vertex's `[start, end)` in `corners`.
    ranges: Vec<(u32, u32)>,
}

impl CornersByVertex {
    fn of(triangles: &[[u32; 3]], canonical: &[u32]) -> CornersByVertex {
        let mut start = vec![0u32; canonical.len() + 1];
        for &v in triangles.iter().flatten() {
            start[canonical[v as usize] as usize + 1] += 1;
        }
        for v in 0..canonical.len() {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut corners = vec![0u32; triangles.len() * 3];
        for (c, &v) in triangles.iter().flatten().enumerate() {
            let slot = &mut fill[canonical[v as usize] as usize];
            corners[*slot as usize] = c as u32;
            *slot += 1;
        }
        let ranges = start.windows(2).filter(|w| w[1] > w[0]).map(|w| (w[0], w[1])).collect();
        CornersByVertex { corners, ranges }
    }

    fn vertices(&self) -> &[(u32, u32)] {
        &self.ranges
    }

    /// The per-corner results, given in `corners`' order, moved to their
    /// triangles.
    fn scatter(&self, per_vertex: Vec<Vec<Vec4>>, faces: usize) -> Vec<[Vec4; 3]> {
        let mut out = vec![[Vec4::ZERO; 3]; faces];
        for (&c, t) in self.corners.iter().zip(per_vertex.into_iter().flatten()) {
            out[c as usize / 3][c as usize % 3] = t;
        }
        out
    }
}

/// MikkTSpace's `NotZero`.
fn not_zero(x: f32) -> bool {
    x.abs() > f32::MIN_POSITIVE
}

fn v_not_zero(v: Vec3) -> bool {
    not_zero(v.x) || not_zero(v.y) || not_zero(v.z)
}

/// The reference's `Normalize`.
fn normalized(v: Vec3) -> Vec3 {
    (1.0 / v.length()) * v
}

/// The reference's projection of `v` into the plane of unit normal `n`,
/// normalised unless zero.
fn in_plane(v: Vec3, n: Vec3) -> Vec3 {
    let p = v - (n.dot(v) * n);
    if v_not_zero(p) { normalized(p) } else { p }
}

/// A triangle's texture-space derivatives as the reference's `InitTriInfo`
/// computes them: unit `s` (along u) and `t` (along v), signed by the
/// mapping's orientation, and whether the mapping preserves it. `None`
/// for a triangle the reference treats specially (repeated positions,
/// zero UV area or derivative).
fn face_frame(mesh: &Mesh, tri: [u32; 3]) -> Option<(Vec3, Vec3, bool)> {
    let [v1, v2, v3] = tri.map(|v| mesh.position(v));
    if v1 == v2 || v1 == v3 || v2 == v3 {
        return None;
    }
    let [t1, t2, t3] = tri.map(|v| mesh.uvs[v as usize]);
    let (t21x, t21y) = (t2.x - t1.x, t2.y - t1.y);
    let (t31x, t31y) = (t3.x - t1.x, t3.y - t1.y);
    let d1 = v2 - v1;
    let d2 = v3 - v1;
    let area = t21x * t31y - t21y * t31x;
    let os = (t31y * d1) - (t21y * d2);
    let ot = (-t31x * d1) + (t21x * d2);
    let preserving = area > 0.0;
    if !not_zero(area) {
        return None;
    }
    let abs_area = area.abs();
    let (len_s, len_t) = (os.length(), ot.length());
    let sign = if preserving { 1.0 } else { -1.0 };
    if !(not_zero(len_s / abs_area) && not_zero(len_t / abs_area)) {
        return None;
    }
    // Both lengths are non-zero here (their quotients are).
    Some(((sign / len_s) * os, (sign / len_t) * ot, preserving))
}

/// One corner at the vertex being done.
#[derive(Clone, Copy)]
struct Corner {
    /// The vertices after and before it in its triangle (merged).
    next: u32,
    prev: u32,
    /// Its face's tangent and bitangent directions in the vertex's
    /// tangent plane, and the angle its triangle spans there.
    s: Vec3,
    t: Vec3,
    angle: f32,
    preserving: bool,
    /// Its group: a union-find parent (an index into the vertex's
    /// corners), then the group's first corner.
    parent: usize,
}

/// Appends the tangents of the corners `at` (one merged vertex's, faces
/// ascending) to `out`; `None` when the vertex needs a special case.
fn vertex_tangents(
    mesh: &Mesh,
    canonical: &[u32],
    at: &[u32],
    scratch: &mut Vec<Corner>,
    out: &mut Vec<Vec4>,
) -> Option<()> {
    let first = at[0] as usize;
    let vertex = mesh.triangles[first / 3][first % 3];
    let (n, p1) = (mesh.normal(vertex), mesh.position(vertex));
    scratch.clear();
    for &c in at {
        let (face, k) = (c as usize / 3, c as usize % 3);
        let tri = mesh.triangles[face];
        let (s, t, preserving) = face_frame(mesh, tri)?;
        let (next, prev) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
        // The reference's EvalTspace: the angle between the edges to the
        // previous and the next vertex, in the tangent plane.
        let v1 = in_plane(mesh.position(prev) - p1, n);
        let v2 = in_plane(mesh.position(next) - p1, n);
        let cos = v1.dot(v2).clamp(-1.0, 1.0);
        scratch.push(Corner {
            next: canonical[next as usize],
            prev: canonical[prev as usize],
            s: in_plane(s, n),
            t: in_plane(t, n),
            angle: (cos as f64).acos() as f32,
            preserving,
            parent: scratch.len(),
        });
    }
    join_groups(scratch)?;
    for k in 0..scratch.len() {
        scratch[k].parent = find(scratch, k);
    }
    let mut tangents = Vec::with_capacity(scratch.len());
    for k in 0..scratch.len() {
        let root = scratch[k].parent;
        if root == k {
            let sign = if scratch[k].preserving { 1.0 } else { -1.0 };
            tangents.push(group_tangent(scratch, k)?.extend(sign));
        } else {
            tangents.push(tangents[root]);
        }
    }
    out.extend(tangents);
    Some(())
}

/// Unites the corners that share an edge and an orientation (the
/// reference's `Build4RuleGroups`: a corner's neighbours across its two
/// edges at the vertex). `None` when a directed edge repeats.
fn join_groups(corners: &mut [Corner]) -> Option<()> {
    for a in 0..corners.len() {
        for b in a + 1..corners.len() {
            if corners[a].next == corners[b].next || corners[a].prev == corners[b].prev {
                return None;
            }
            let joined = corners[a].next == corners[b].prev || corners[a].prev == corners[b].next;
            if joined && corners[a].preserving == corners[b].preserving {
                let (ra, rb) = (find(corners, a), find(corners, b));
                corners[ra.max(rb)].parent = ra.min(rb);
            }
        }
    }
    Some(())
}

fn find(corners: &[Corner], mut k: usize) -> usize {
    while corners[k].parent != k {
        k = corners[k].parent;
    }
    k
}

/// The tangent of the group whose first corner is `root` (groups
/// resolved): the reference's `EvalTspace` over the group's faces,
/// ascending. `None` when two of its face frames are exactly opposite in
/// the tangent plane (the reference's 180° threshold would split it).
fn group_tangent(corners: &[Corner], root: usize) -> Option<Vec3> {
    let threshold = ((180.0f32 * std::f64::consts::PI as f32 / 180.0f32) as f64).cos() as f32;
    let members = || corners.iter().skip(root).filter(move |c| c.parent == root);
    for a in members() {
        if members().any(|b| !(a.s.dot(b.s) > threshold && a.t.dot(b.t) > threshold)) {
            return None;
        }
    }
    let mut sum = Vec3::ZERO;
    for c in members() {
        sum += c.angle * c.s;
    }
    Some(if v_not_zero(sum) { normalized(sum) } else { sum })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::scene::tangents::reference_tangents;

    /// A rippled height field of `n × n` quads (shared vertices), UVs
    /// jittered, normals from the surface's slope: a normal-mapped
    /// ground like the scale scene's.
    fn height_field(n: u32, rng: &mut Rng) -> (Vec<Vec3>, Vec<Vec3>, Vec<Vec2>, Vec<[u32; 3]>) {
        let (mut p, mut q, mut t) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..=n {
            for i in 0..=n {
                let (x, z) = (i as f32 / n as f32, j as f32 / n as f32);
                let h = 0.1 * (9.0 * x).sin() * (7.0 * z).cos();
                p.push(Vec3::new(x, h, z));
                let slope = Vec3::new(
                    -0.9 * (9.0 * x).cos() * (7.0 * z).cos(),
                    1.0,
                    0.7 * (9.0 * x).sin() * (7.0 * z).sin(),
                );
                q.push(slope.normalize());
                let jitter = Vec2::new(rng.uniform(), rng.uniform()) * 0.3 / n as f32;
                t.push(Vec2::new(2.0 * x, 1.0 - 3.0 * z) + jitter);
            }
        }
        let v = |i: u32, j: u32| j * (n + 1) + i;
        let mut tris = Vec::new();
        for j in 0..n {
            for i in 0..n {
                tris.push([v(i, j), v(i, j + 1), v(i + 1, j)]);
                tris.push([v(i + 1, j), v(i, j + 1), v(i + 1, j + 1)]);
            }
        }
        (p, q, t, tris)
    }

    fn bits(t: &[[Vec4; 3]]) -> Vec<[u32; 4]> {
        t.iter().flatten().map(|v| v.to_array().map(f32::to_bits)).collect()
    }

    fn assert_matches_reference(p: &[Vec3], q: &[Vec3], t: &[Vec2], tris: &[[u32; 3]]) {
        let fast = tangents(p, q, t, tris).expect("an ordinary mesh takes the fast path");
        let reference = reference_tangents(p, Some(q), t, tris).expect("the reference succeeds");
        assert_eq!(bits(&fast), bits(&reference));
    }

    #[test]
    fn a_rippled_ground_gets_the_references_tangents_bit_for_bit() {
        let (p, q, t, tris) = height_field(24, &mut Rng::new(1, 2));
        assert_matches_reference(&p, &q, &t, &tris);
    }

    /// The same ground as a triangle soup (every corner its own vertex):
    /// equal vertices are merged as the reference merges them.
    #[test]
    fn equal_vertices_are_merged_as_the_reference_merges_them() {
        let (p, q, t, tris) = height_field(12, &mut Rng::new(3, 4));
        let corners: Vec<u32> = tris.iter().flatten().copied().collect();
        let soup = |a: &[Vec3]| corners.iter().map(|&v| a[v as usize]).collect::<Vec<_>>();
        let uvs: Vec<Vec2> = corners.iter().map(|&v| t[v as usize]).collect();
        let soup_tris: Vec<[u32; 3]> = (0..tris.len() as u32).map(|f| [3 * f, 3 * f + 1, 3 * f + 2]).collect();
        assert_matches_reference(&soup(&p), &soup(&q), &uvs, &soup_tris);
    }

    /// Mirrored UVs on one half of the ground (u reflected): the vertices
    /// on the mirror line carry two groups, one per orientation, and a
    /// UV seam (vertices split by their UVs) runs through the other half.
    #[test]
    fn mirrored_and_seamed_uvs_split_groups_as_the_reference_does() {
        let (p, q, mut t, mut tris) = height_field(16, &mut Rng::new(5, 6));
        for (v, uv) in t.iter_mut().enumerate() {
            if p[v].x > 0.5 {
                uv.x = 2.0 - uv.x;
            }
        }
        let (mut p, mut q) = (p, q);
        // The seam: triangles with a corner left of z = 0.25 use copies of
        // their vertices there with UVs shifted by one tile.
        let seam: Vec<u32> = (0..p.len() as u32)
            .filter(|&v| (p[v as usize].z - 0.25).abs() < 1e-3)
            .collect();
        for &v in &seam {
            p.push(p[v as usize]);
            q.push(q[v as usize]);
            t.push(t[v as usize] + Vec2::new(0.0, 1.0));
        }
        for tri in &mut tris {
            let below = tri.iter().any(|&v| p[v as usize].z < 0.25 - 1e-3);
            for v in tri.iter_mut() {
                if let Some(k) = seam.iter().position(|&s| s == *v).filter(|_| below) {
                    *v = p.len() as u32 - seam.len() as u32 + k as u32;
                }
            }
        }
        for (v, uv) in t.iter_mut().enumerate() {
            if p[v].z < 0.25 - 1e-3 {
                uv.y += 1.0;
            }
        }
        assert_matches_reference(&p, &q, &t, &tris);
    }

    /// The reference's special cases are left to it.
    #[test]
    fn special_cases_are_left_to_the_reference() {
        let (p, q, t, tris) = height_field(4, &mut Rng::new(7, 8));
        let fails = |p: &[Vec3], t: &[Vec2], tris: &[[u32; 3]]| tangents(p, &q, t, tris).is_none();
        assert!(!fails(&p, &t, &tris));
        // A triangle with two equal positions.
        let mut degenerate = p.clone();
        degenerate[1] = degenerate[0];
        assert!(fails(&degenerate, &t, &tris));
        // A triangle with zero UV area.
        let mut flat_uv = t.clone();
        let [a, b, c] = tris[5];
        flat_uv[b as usize] = flat_uv[a as usize];
        flat_uv[c as usize] = flat_uv[a as usize];
        assert!(fails(&p, &flat_uv, &tris));
        // A directed edge used twice (a triangle repeated).
        let mut doubled = tris.clone();
        doubled.push(tris[3]);
        assert!(fails(&p, &t, &doubled));
        // A non-finite UV.
        let mut nan = t.clone();
        nan[2].x = f32::NAN;
        assert!(fails(&p, &nan, &tris));
    }
}
