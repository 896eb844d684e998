//! Ray-tracing acceleration: a BVH over all triangles (built by `obvhs`,
//! flattened and traversed by [`super::wide_bvh`]), each leaf's triangles
//! one [`TriPack`] tested four at a time. Triangle slots are the BVH's
//! primitive order, so a leaf's triangles are one contiguous run of slots.

use glam::{Vec3, Vec3A};
use obvhs::{BvhBuildParams, bvh2::builder::build_bvh2_from_tris};
use std::time::Duration;

use super::tri_pack::{LANES, TriPack, lanes};
use super::wide_bvh::{BoxRay, LeafTest, MAX_LEAF, WideBvh};
use crate::geometry::Ray;

/// A closest hit: BVH slot and barycentrics of vertices 1 and 2.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub prim: u32,
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
    /// The leaf whose pack holds the triangle: [`Accel::hit_triangle`]
    /// reads the pack just tested (in cache) instead of looking it up.
    leaf: u32,
}

/// A triangle as its vertex 0 and two edges.
#[derive(Clone, Copy, Debug, Default)]
pub struct Triangle {
    pub v0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
}

impl Triangle {
    /// Point at barycentrics `(b1, b2)`: computed from the vertices, not
    /// from `o + t·d`, so it lies on the triangle to float precision.
    pub fn point(&self, b1: f32, b2: f32) -> Vec3 {
        self.v0 + b1 * self.e1 + b2 * self.e2
    }

    /// Unit geometric normal `(v1−v0)×(v2−v0)`.
    pub fn normal(&self) -> Vec3 {
        self.e1.cross(self.e2).try_normalize().unwrap_or(Vec3::Z)
    }

    pub fn area(&self) -> f32 {
        0.5 * self.e1.cross(self.e2).length()
    }

    pub fn vertices(&self) -> [Vec3; 3] {
        [self.v0, (self.v0 + self.e1), (self.v0 + self.e2)]
    }
}

/// Boxes and triangles are both in world space: the slab test and the
/// triangle test are relative, so a scene 10⁻⁶ or 10⁶ in size traverses
/// alike (tests/render_tests/tests/robustness.rs).
pub struct Accel {
    bvh: Option<WideBvh>,
    /// One pack per BVH leaf, in the traversal's leaf numbering.
    packs: Vec<TriPack>,
    /// Leaf `i`'s first slot; its lane `j` is slot `leaf_first[i] + j`.
    leaf_first: Vec<u32>,
    /// The leaf of each slot (for the per-hit lookups: point, normal).
    slot_leaf: Vec<u32>,
}

// A leaf fills at most one pack.
const _: () = assert!(MAX_LEAF as usize <= LANES);

impl Accel {
    /// Builds the BVH. Returns it with `order`, where `order[slot]` is the
    /// input index of the triangle now at `slot`.
    pub fn build(triangles: impl IntoIterator<Item = [Vec3; 3]>) -> (Accel, Vec<u32>) {
        // obvhs's own triangles are the only copy of the positions while
        // the tree is built (the packs are filled from them): the build is
        // the load's memory peak.
        let obvhs_tris: Vec<obvhs::triangle::Triangle> = triangles
            .into_iter()
            .map(|t| obvhs::triangle::Triangle {
                v0: t[0].into(),
                v1: t[1].into(),
                v2: t[2].into(),
            })
            .collect();
        if obvhs_tris.is_empty() {
            let empty = Accel {
                bvh: None,
                packs: Vec::new(),
                leaf_first: Vec::new(),
                slot_leaf: Vec::new(),
            };
            return (empty, Vec::new());
        }
        // No pre-splits: `primitive_indices` is then a permutation and each
        // slot holds exactly one triangle.
        // At most MAX_LEAF triangles per leaf; obvhs's SAH collapse picks
        // fewer where that is cheaper.
        let params = BvhBuildParams {
            max_prims_per_leaf: MAX_LEAF,
            ..BvhBuildParams::medium_build()
        };
        let bvh2 = build_bvh2_from_tris(&obvhs_tris, params, &mut Duration::default());
        let (bvh, leaves) = WideBvh::from_bvh2(&bvh2);
        let order = bvh2.primitive_indices;
        let mut slot_leaf = vec![0; order.len()];
        let packs = leaves
            .iter()
            .enumerate()
            .map(|(leaf, &(first, count))| {
                let slots = first as usize..(first + count) as usize;
                slot_leaf[slots.clone()].fill(leaf as u32);
                TriPack::new(slots.map(|s| {
                    let t = &obvhs_tris[order[s] as usize];
                    [t.v0.into(), t.v1.into(), t.v2.into()]
                }))
            })
            .collect();
        drop(obvhs_tris);
        let leaf_first = leaves.iter().map(|l| l.0).collect();
        let accel = Accel {
            bvh: Some(bvh),
            packs,
            leaf_first,
            slot_leaf,
        };
        (accel, order)
    }

    pub fn len(&self) -> usize {
        self.slot_leaf.len()
    }

    /// Bytes held: nodes, triangle packs and the slot tables.
    pub fn memory_bytes(&self) -> usize {
        self.bvh.as_ref().map_or(0, WideBvh::memory_bytes)
            + self.packs.capacity() * std::mem::size_of::<TriPack>()
            + (self.leaf_first.capacity() + self.slot_leaf.capacity()) * 4
    }

    pub fn is_empty(&self) -> bool {
        self.slot_leaf.is_empty()
    }

    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.intersect_where(ray, |_, _, _| true)
    }

    /// The closest hit that `accept(slot, b1, b2)` lets count (alpha-masked
    /// surfaces reject the hits their mask cuts away; traversal goes on
    /// behind them).
    #[inline(always)]
    pub fn intersect_where(&self, ray: &Ray, accept: impl Fn(u32, f32, f32) -> bool) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let origin = Vec3A::from(ray.origin);
        let dir = Vec3A::from(ray.dir);
        if !origin.is_finite() || !dir.is_finite() || dir == Vec3A::ZERO {
            return None;
        }
        let mut closest = Closest {
            accel: self,
            origin,
            dir,
            accept,
            best: None,
        };
        bvh.traverse(&self.packs, &BoxRay::new(origin, dir), ray.t_max, false, &mut closest);
        closest.best
    }

    /// Any hit in `(0, t_max)` along `dir` from `origin`.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        self.occluded_where(origin, dir, t_max, |_, _, _| true)
    }

    /// Any hit in `(0, t_max)` that `accept(slot, b1, b2)` lets count.
    #[inline(always)]
    pub fn occluded_where(&self, origin: Vec3, dir: Vec3, t_max: f32, accept: impl Fn(u32, f32, f32) -> bool) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let origin = Vec3A::from(origin);
        let dir = Vec3A::from(dir);
        if !origin.is_finite() || !dir.is_finite() || dir == Vec3A::ZERO {
            return false;
        }
        let any = AnyHit {
            accel: self,
            origin,
            dir,
            accept,
        };
        bvh.traverse(&self.packs, &BoxRay::new(origin, dir), t_max, true, any)
            .is_some()
    }

    /// Triangle `prim` (a slot).
    pub fn triangle(&self, prim: u32) -> Triangle {
        self.in_leaf(self.slot_leaf[prim as usize], prim)
    }

    /// The triangle `hit` hit, from the pack its test just read.
    pub fn hit_triangle(&self, hit: &Hit) -> Triangle {
        self.in_leaf(hit.leaf, hit.prim)
    }

    fn in_leaf(&self, leaf: u32, prim: u32) -> Triangle {
        let lane = prim - self.leaf_first[leaf as usize];
        let (v0, e1, e2) = self.packs[leaf as usize].edges(lane as usize);
        Triangle { v0, e1, e2 }
    }

    /// [`Triangle::point`] of slot `prim`.
    pub fn point(&self, prim: u32, b1: f32, b2: f32) -> Vec3 {
        self.triangle(prim).point(b1, b2)
    }

    /// [`Triangle::normal`] of slot `prim`.
    pub fn geometric_normal(&self, prim: u32) -> Vec3 {
        self.triangle(prim).normal()
    }

    pub fn area(&self, prim: u32) -> f32 {
        self.triangle(prim).area()
    }

    pub fn vertices(&self, prim: u32) -> [Vec3; 3] {
        self.triangle(prim).vertices()
    }
}

/// The closest-hit leaf test: lanes nearest first, the first one
/// `accept` lets count is the leaf's hit.
struct Closest<'a, A> {
    accel: &'a Accel,
    origin: Vec3A,
    dir: Vec3A,
    accept: A,
    best: Option<Hit>,
}

impl<A: Fn(u32, f32, f32) -> bool> LeafTest for &mut Closest<'_, A> {
    #[inline(always)]
    fn test(&mut self, leaf: u32, count: u32, t_max: f32) -> Option<f32> {
        let hits = self.accel.packs[leaf as usize].intersect(self.origin, self.dir, t_max, lanes(count));
        let mut mask = hits.mask;
        while let Some(lane) = hits.nearest(mask) {
            let slot = self.accel.leaf_first[leaf as usize] + lane as u32;
            let (t, b1, b2) = (hits.t[lane], hits.b1[lane], hits.b2[lane]);
            if (self.accept)(slot, b1, b2) {
                self.best = Some(Hit {
                    prim: slot,
                    t,
                    b1,
                    b2,
                    leaf,
                });
                return Some(t);
            }
            mask &= !(1 << lane);
        }
        None
    }
}

/// The occlusion leaf test: any lane `accept` lets count.
struct AnyHit<'a, A> {
    accel: &'a Accel,
    origin: Vec3A,
    dir: Vec3A,
    accept: A,
}

impl<A: Fn(u32, f32, f32) -> bool> LeafTest for AnyHit<'_, A> {
    #[inline(always)]
    fn test(&mut self, leaf: u32, count: u32, t_max: f32) -> Option<f32> {
        let hits = self.accel.packs[leaf as usize].intersect(self.origin, self.dir, t_max, lanes(count));
        let mut mask = hits.mask;
        while mask != 0 {
            let lane = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let slot = self.accel.leaf_first[leaf as usize] + lane as u32;
            if (self.accept)(slot, hits.b1[lane], hits.b2[lane]) {
                return Some(hits.t[lane]);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The nearest triangle along the ray, one at a time in f64.
    fn brute(tris: &[[Vec3; 3]], o: Vec3, d: Vec3) -> Option<(usize, f32)> {
        let f = |v: Vec3| glam::DVec3::new(v.x.into(), v.y.into(), v.z.into());
        let hit = |t: &[Vec3; 3]| {
            let (v0, e1, e2, o, d) = (f(t[0]), f(t[1] - t[0]), f(t[2] - t[0]), f(o), f(d));
            let (p, s) = (d.cross(e2), o - v0);
            let det = e1.dot(p);
            let (u, q) = (s.dot(p) / det, s.cross(e1));
            let (v, t) = (d.dot(q) / det, e2.dot(q) / det);
            (det != 0.0 && u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t as f32)
        };
        tris.iter()
            .enumerate()
            .filter_map(|(i, t)| Some((i, hit(t)?)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    #[test]
    fn closest_hit_matches_brute_force() {
        let mut rng = Rng::for_key(42, 0, 0);
        let mut tris = Vec::new();
        for _ in 0..500 {
            let c = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 10.0;
            let a = c + Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5;
            let b = c + Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5;
            tris.push([c, a, b]);
        }
        let (accel, order) = Accel::build(tris.clone());
        assert_eq!(order.len(), tris.len());
        for _ in 0..2000 {
            let o = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 12.0 - 1.0;
            let d = crate::sampling::uniform_sphere(rng.uniform2());
            let got = accel.intersect(&Ray::new(o, d));
            let want = brute(&tris, o, d);
            match (got, want) {
                (None, None) => {}
                (Some(h), Some((i, t))) => {
                    assert!((h.t - t).abs() <= 1e-4 * t.max(1.0));
                    // Same triangle unless two are hit at the same distance.
                    if order[h.prim as usize] as usize != i {
                        assert!((h.t - t).abs() < 1e-5);
                    }
                    assert!(accel.occluded(o, d, t * 1.001));
                    assert!(!accel.occluded(o, d, t * 0.999));
                }
                (g, w) => panic!("bvh {g:?} vs brute {w:?}"),
            }
        }
    }

    #[test]
    fn rays_with_negative_zero_components_hit_a_flat_scene() {
        // One quad in z = 0: every node box is flat in z.
        let quad = vec![
            [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)],
            [Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
        ];
        let (accel, _) = Accel::build(quad);
        let o = Vec3::new(0.25, 0.5, 1.0);
        for d in [-Vec3::Z, Vec3::new(0.0, 0.0, -1.0), Vec3::new(-0.0, 0.0, -1.0)] {
            let hit = accel.intersect(&Ray::new(o, d));
            assert!(hit.is_some_and(|h| (h.t - 1.0).abs() < 1e-6), "{d:?}");
            assert!(accel.occluded(o, d, 2.0), "{d:?}");
        }
        assert!(accel.intersect(&Ray::new(-o, Vec3::Z)).is_none());
    }

    #[test]
    fn empty_scene_never_hits() {
        let (accel, _) = Accel::build(Vec::new());
        assert!(accel.intersect(&Ray::new(Vec3::ZERO, Vec3::X)).is_none());
        assert!(!accel.occluded(Vec3::ZERO, Vec3::X, 1.0));
    }
}
