//! Ray-tracing acceleration: an `obvhs` compressed wide BVH (CWBVH) over all
//! triangles, with the triangles stored in the BVH's primitive order so a hit
//! id indexes them directly (no `primitive_indices` indirection per test).

use glam::{Vec3, Vec3A};
use obvhs::{BvhBuildParams, cwbvh::CwBvh, cwbvh::builder::build_cwbvh_from_tris, ray::RayHit, triangle::Triangle};
use std::time::Duration;

use crate::geometry::Ray;

/// Triangle in the form the intersection test wants: a vertex and two edges.
#[derive(Clone, Copy, Debug)]
struct TriAccel {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

/// A closest hit: BVH slot and barycentrics of vertices 1 and 2.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub prim: u32,
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
}

/// The BVH is built over the triangles mapped to a unit-sized frame
/// (`(p − centre) · scale`), and rays are mapped the same way for
/// traversal; triangles are intersected in world space. obvhs's CWBVH
/// traversal clamps the entry distance of every node box to an absolute
/// 1e-4, which in world units lost most hits of a scene 10⁻⁴ in size and all
/// of one 10⁻⁵ in size (tests/render_tests/tests/robustness.rs); in the unit
/// frame that clamp is 10⁻⁴ of the scene's size whatever its scale.
pub struct Accel {
    bvh: Option<CwBvh>,
    tris: Vec<TriAccel>,
    centre: Vec3A,
    /// World → BVH distance factor.
    scale: f32,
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
                    centre: Vec3A::ZERO,
                    scale: 1.0,
                },
                Vec::new(),
            );
        }
        let (mut lo, mut hi) = (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
        for t in &triangles {
            for v in t {
                lo = lo.min((*v).into());
                hi = hi.max((*v).into());
            }
        }
        let centre = (lo + hi) * 0.5;
        let half_diagonal = ((hi - lo) * 0.5).length();
        let scale = if half_diagonal.is_finite() && half_diagonal > 0.0 {
            1.0 / half_diagonal
        } else {
            1.0
        };
        let to_bvh = |v: Vec3| (Vec3A::from(v) - centre) * scale;
        let obvhs_tris: Vec<Triangle> = triangles
            .iter()
            .map(|t| Triangle {
                v0: to_bvh(t[0]),
                v1: to_bvh(t[1]),
                v2: to_bvh(t[2]),
            })
            .collect();
        // No pre-splits: `primitive_indices` is then a permutation and each
        // slot holds exactly one triangle.
        let params = BvhBuildParams::medium_build();
        let bvh = build_cwbvh_from_tris(&obvhs_tris, params, &mut Duration::default());
        let order = bvh.primitive_indices.clone();
        let tris = order
            .iter()
            .map(|&i| {
                let t = &triangles[i as usize];
                TriAccel {
                    v0: t[0].into(),
                    e1: (t[1] - t[0]).into(),
                    e2: (t[2] - t[0]).into(),
                }
            })
            .collect();
        (
            Accel {
                bvh: Some(bvh),
                tris,
                centre,
                scale,
            },
            order,
        )
    }

    /// The traversal ray in the BVH's unit frame, with a unit direction
    /// (obvhs's node clamp is in its ray's t units), and the factor `k`
    /// with `t_bvh = t_world · k` for the world ray `origin + t·dir`.
    fn bvh_ray(&self, origin: Vec3A, dir: Vec3A, t_max: f32) -> (obvhs::ray::Ray, f32) {
        let len = dir.length();
        let k = self.scale * len;
        // `+ 0.0` turns −0 into +0: obvhs's traversal lost every hit of a
        // ray with a −0 component (`-Vec3::Z`, straight down at a plane)
        // when the node boxes are flat in that axis; +0 traverses right.
        let unit = dir / len + Vec3A::ZERO;
        (
            obvhs::ray::Ray::new((origin - self.centre) * self.scale, unit, 0.0, t_max * k),
            k,
        )
    }

    pub fn len(&self) -> usize {
        self.tris.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// Möller–Trumbore; returns `(t, b1, b2)` for `t` in `(t_min, t_max)`.
    #[inline(always)]
    fn intersect_tri(tri: &TriAccel, origin: Vec3A, dir: Vec3A, t_max: f32) -> Option<(f32, f32, f32)> {
        let p = dir.cross(tri.e2);
        let det = tri.e1.dot(p);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv = 1.0 / det;
        let s = origin - tri.v0;
        let b1 = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&b1) {
            return None;
        }
        let q = s.cross(tri.e1);
        let b2 = dir.dot(q) * inv;
        if b2 < 0.0 || b1 + b2 > 1.0 {
            return None;
        }
        let t = tri.e2.dot(q) * inv;
        (t > 0.0 && t < t_max).then_some((t, b1, b2))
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
        let (r, k) = self.bvh_ray(origin, dir, ray.t_max);
        let mut rh = RayHit::none();
        let mut best = (0.0f32, 0.0f32, 0.0f32);
        let hit = bvh.ray_traverse(r, &mut rh, |r, id| {
            match Self::intersect_tri(&self.tris[id], origin, dir, r.tmax / k) {
                // Only a hit the traversal will accept (t·k below its
                // current closest) may update the barycentrics.
                Some((t, b1, b2)) if t * k < r.tmax && accept(id as u32, b1, b2) => {
                    best = (t, b1, b2);
                    t * k
                }
                Some(_) => f32::INFINITY,
                None => f32::INFINITY,
            }
        });
        hit.then_some(Hit {
            prim: rh.primitive_id,
            t: best.0,
            b1: best.1,
            b2: best.2,
        })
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
        let (r, k) = self.bvh_ray(origin, dir, t_max);
        !bvh.ray_traverse_miss(r, |r, id| {
            match Self::intersect_tri(&self.tris[id], origin, dir, r.tmax / k) {
                Some((t, b1, b2)) if accept(id as u32, b1, b2) => t * k,
                _ => f32::INFINITY,
            }
        })
    }

    /// Point at barycentrics `(b1, b2)`: computed from the vertices, not from
    /// `o + t·d`, so it lies on the triangle to float precision.
    pub fn point(&self, prim: u32, b1: f32, b2: f32) -> Vec3 {
        let t = &self.tris[prim as usize];
        Vec3::from(t.v0 + b1 * t.e1 + b2 * t.e2)
    }

    /// Unit geometric normal `(v1−v0)×(v2−v0)`.
    pub fn geometric_normal(&self, prim: u32) -> Vec3 {
        let t = &self.tris[prim as usize];
        Vec3::from(t.e1.cross(t.e2)).try_normalize().unwrap_or(Vec3::Z)
    }

    pub fn area(&self, prim: u32) -> f32 {
        let t = &self.tris[prim as usize];
        0.5 * t.e1.cross(t.e2).length()
    }

    pub fn vertices(&self, prim: u32) -> [Vec3; 3] {
        let t = &self.tris[prim as usize];
        [t.v0.into(), (t.v0 + t.e1).into(), (t.v0 + t.e2).into()]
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
                v0: t[0].into(),
                e1: (t[1] - t[0]).into(),
                e2: (t[2] - t[0]).into(),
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
