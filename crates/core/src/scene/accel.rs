//! Ray-tracing acceleration: a BVH over all triangles (built by `obvhs`,
//! flattened and traversed by [`super::wide_bvh`]), with the triangles
//! stored in the BVH's primitive order so a leaf's triangles are one
//! contiguous run (no `primitive_indices` indirection per test).

use glam::{Vec3, Vec3A};
use obvhs::{BvhBuildParams, bvh2::builder::build_bvh2_from_tris, triangle::Triangle};
use std::time::Duration;

use super::wide_bvh::{BoxRay, MAX_LEAF, WideBvh};
use crate::geometry::Ray;

/// Triangle in the form the intersection test wants: a vertex and two
/// edges, packed in 36 bytes (`Vec3`, not the 16-byte-aligned `Vec3A`:
/// triangle loads are a third of traversal time on a 164k-triangle scene,
/// and a quarter less memory is a quarter fewer cache lines).
#[derive(Clone, Copy, Debug)]
struct TriAccel {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
}

/// A closest hit: BVH slot and barycentrics of vertices 1 and 2.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub prim: u32,
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
}

/// Boxes and triangles are both in world space: the slab test and the
/// triangle test are relative, so a scene 10⁻⁶ or 10⁶ in size traverses
/// alike (tests/render_tests/tests/robustness.rs).
pub struct Accel {
    bvh: Option<WideBvh>,
    tris: Vec<TriAccel>,
}

impl Accel {
    /// Builds the BVH. Returns it with `order`, where `order[slot]` is the
    /// input index of the triangle now at `slot`.
    pub fn build(triangles: Vec<[Vec3; 3]>) -> (Accel, Vec<u32>) {
        if triangles.is_empty() {
            return (
                Accel {
                    bvh: None,
                    tris: Vec::new(),
                },
                Vec::new(),
            );
        }
        let obvhs_tris: Vec<Triangle> = triangles
            .iter()
            .map(|t| Triangle {
                v0: t[0].into(),
                v1: t[1].into(),
                v2: t[2].into(),
            })
            .collect();
        // No pre-splits: `primitive_indices` is then a permutation and each
        // slot holds exactly one triangle.
        // At most MAX_LEAF triangles per leaf; obvhs's SAH collapse picks
        // fewer where that is cheaper.
        let params = BvhBuildParams {
            max_prims_per_leaf: MAX_LEAF,
            ..BvhBuildParams::medium_build()
        };
        let bvh2 = build_bvh2_from_tris(&obvhs_tris, params, &mut Duration::default());
        drop(obvhs_tris);
        let bvh = WideBvh::from_bvh2(&bvh2);
        let order = bvh2.primitive_indices;
        let tris = order
            .iter()
            .map(|&i| {
                let t = &triangles[i as usize];
                TriAccel {
                    v0: t[0],
                    e1: (t[1] - t[0]),
                    e2: (t[2] - t[0]),
                }
            })
            .collect();
        (Accel { bvh: Some(bvh), tris }, order)
    }

    pub fn len(&self) -> usize {
        self.tris.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// Möller–Trumbore; returns `(t, b1, b2)` for `t` in `(0, t_max)`.
    /// The bounds are tested on `det`-scaled values, so a miss (most
    /// tests) never pays the division.
    #[inline(always)]
    fn intersect_tri(tri: &TriAccel, origin: Vec3A, dir: Vec3A, t_max: f32) -> Option<(f32, f32, f32)> {
        let (v0, e1, e2) = (Vec3A::from(tri.v0), Vec3A::from(tri.e1), Vec3A::from(tri.e2));
        let p = dir.cross(e2);
        let det = e1.dot(p);
        // Work with |det| and the signs folded in, so the tests below read
        // as for a front-facing triangle.
        let sign = det.signum();
        let abs_det = det.abs();
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let s = origin - v0;
        let u = s.dot(p) * sign;
        if !(0.0..=abs_det).contains(&u) {
            return None;
        }
        let q = s.cross(e1);
        let v = dir.dot(q) * sign;
        if v < 0.0 || u + v > abs_det {
            return None;
        }
        let t = e2.dot(q) * sign;
        if t <= 0.0 || t >= t_max * abs_det {
            return None;
        }
        let inv = 1.0 / abs_det;
        Some((t * inv, u * inv, v * inv))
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
        let mut best = None;
        bvh.traverse(
            &self.tris,
            &BoxRay::new(origin, dir),
            ray.t_max,
            false,
            |first, count, mut t_max| {
                let mut nearer = None;
                for slot in first..first + count {
                    if let Some((t, b1, b2)) = Self::intersect_tri(&self.tris[slot as usize], origin, dir, t_max)
                        && accept(slot, b1, b2)
                    {
                        t_max = t;
                        nearer = Some(t);
                        best = Some(Hit { prim: slot, t, b1, b2 });
                    }
                }
                nearer
            },
        );
        best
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
        bvh.traverse(
            &self.tris,
            &BoxRay::new(origin, dir),
            t_max,
            true,
            |first, count, t_max| {
                (first..first + count).find_map(|slot| {
                    let (t, b1, b2) = Self::intersect_tri(&self.tris[slot as usize], origin, dir, t_max)?;
                    accept(slot, b1, b2).then_some(t)
                })
            },
        )
        .is_some()
    }

    /// Point at barycentrics `(b1, b2)`: computed from the vertices, not from
    /// `o + t·d`, so it lies on the triangle to float precision.
    pub fn point(&self, prim: u32, b1: f32, b2: f32) -> Vec3 {
        let t = &self.tris[prim as usize];
        t.v0 + b1 * t.e1 + b2 * t.e2
    }

    /// Unit geometric normal `(v1−v0)×(v2−v0)`.
    pub fn geometric_normal(&self, prim: u32) -> Vec3 {
        let t = &self.tris[prim as usize];
        t.e1.cross(t.e2).try_normalize().unwrap_or(Vec3::Z)
    }

    pub fn area(&self, prim: u32) -> f32 {
        let t = &self.tris[prim as usize];
        0.5 * t.e1.cross(t.e2).length()
    }

    pub fn vertices(&self, prim: u32) -> [Vec3; 3] {
        let t = &self.tris[prim as usize];
        [t.v0, (t.v0 + t.e1), (t.v0 + t.e2)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn brute(tris: &[[Vec3; 3]], o: Vec3, d: Vec3) -> Option<(usize, f32)> {
        let mut best: Option<(usize, f32)> = None;
        for (i, t) in tris.iter().enumerate() {
            let ta = TriAccel {
                v0: t[0],
                e1: (t[1] - t[0]),
                e2: (t[2] - t[0]),
            };
            let tmax = best.map_or(f32::INFINITY, |b| b.1);
            if let Some((t, _, _)) = Accel::intersect_tri(&ta, o.into(), d.into(), tmax) {
                best = Some((i, t));
            }
        }
        best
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
