//! A BVH leaf's triangles (up to four) side by side, one SIMD lane each,
//! and their ray test four at a time.
//!
//! Why: a leaf's triangles were tested one after another, each test a
//! chain of dependent cross and dot products on three-component vectors
//! (a quarter of each SSE register idle). Here each lane is one triangle
//! and every operation does four tests: Embree's `Triangle4`, in glam's
//! `Vec4` (SSE2 on every x86-64, plain floats elsewhere; no `unsafe`).
//! The lanes compute exactly what the one-at-a-time Möller–Trumbore test
//! computed, in the same order (`(a·b)` as `(x·x' + y·y') + z·z'`, crosses
//! as glam writes them), so hits and images are the same bits.

use glam::{Vec3, Vec3A, Vec4};

/// Triangles per pack: one per lane of `Vec4`.
pub(super) const LANES: usize = 4;

/// Up to four triangles as a vertex and two edges, component by component
/// (`v0[0]` is the four x's of vertex 0). Unused lanes are all zero: a
/// degenerate triangle no ray hits. 144 bytes: three cache lines.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(super) struct TriPack {
    v0: [Vec4; 3],
    e1: [Vec4; 3],
    e2: [Vec4; 3],
}

/// What a pack's test found: a bit per lane hit within `(0, t_max)` and,
/// per lane, the distance and barycentrics of vertices 1 and 2.
#[derive(Clone, Copy, Debug)]
pub(super) struct PackHits {
    pub mask: u32,
    pub t: [f32; LANES],
    pub b1: [f32; LANES],
    pub b2: [f32; LANES],
}

impl PackHits {
    /// The lane of the nearest hit among those in `mask` (the first of
    /// equals).
    #[inline(always)]
    pub fn nearest(&self, mask: u32) -> Option<usize> {
        let mut best: Option<usize> = None;
        let mut m = mask;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            if best.is_none_or(|b| self.t[i] < self.t[b]) {
                best = Some(i);
            }
        }
        best
    }
}

impl TriPack {
    /// A pack of `tris` (one to four triangles, lane `i` = the `i`-th).
    pub(super) fn new(tris: impl ExactSizeIterator<Item = [Vec3; 3]>) -> TriPack {
        assert!((1..=LANES).contains(&tris.len()), "a pack of {} triangles", tris.len());
        let mut p = TriPack {
            v0: [Vec4::ZERO; 3],
            e1: [Vec4::ZERO; 3],
            e2: [Vec4::ZERO; 3],
        };
        for (lane, t) in tris.enumerate() {
            let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
            for a in 0..3 {
                p.v0[a][lane] = t[0][a];
                p.e1[a][lane] = e1[a];
                p.e2[a][lane] = e2[a];
            }
        }
        p
    }

    /// Lane `lane`'s vertex 0 and its two edges. Read as arrays: `Vec4`'s
    /// `Index` is a `match` on the lane, which compiles to an indirect
    /// jump that a random lane mispredicts (≈ 0.7 times a hit on sds,
    /// `cachegrind --branch-sim=yes`).
    pub(super) fn edges(&self, lane: usize) -> (Vec3, Vec3, Vec3) {
        let get = |v: &[Vec4; 3]| {
            let c = |i: usize| <Vec4 as AsRef<[f32; LANES]>>::as_ref(&v[i])[lane];
            Vec3::new(c(0), c(1), c(2))
        };
        (get(&self.v0), get(&self.e1), get(&self.e2))
    }

    /// Möller–Trumbore in every lane of `lanes` (a bit mask), for
    /// distances in `(0, t_max)`. The bounds are tested on
    /// `det`-scaled values, so the division is paid only when a lane hits.
    #[inline(always)]
    pub(super) fn intersect(&self, origin: Vec3A, dir: Vec3A, t_max: f32, lanes: u32) -> PackHits {
        let [ex, ey, ez] = self.e1;
        let [fx, fy, fz] = self.e2;
        let (dx, dy, dz) = (Vec4::splat(dir.x), Vec4::splat(dir.y), Vec4::splat(dir.z));
        // p = d × e2
        let (px, py, pz) = (dy * fz - dz * fy, dz * fx - dx * fz, dx * fy - dy * fx);
        let det = (ex * px + ey * py) + ez * pz;
        // |det| and the sign folded in: the tests read as for a
        // front-facing triangle. `copysign` rather than `signum`: the
        // same ±1 for every lane that can hit (`ok` drops a zero or
        // non-finite `det`) in half the instructions.
        let sign = Vec4::ONE.copysign(det);
        let abs_det = det.abs();
        let mut ok = det.cmpne(Vec4::ZERO) & det.is_finite_mask();
        let s = [0, 1, 2].map(|a| Vec4::splat(origin[a]) - self.v0[a]);
        let [sx, sy, sz] = s;
        let u = ((sx * px + sy * py) + sz * pz) * sign;
        ok &= u.cmpge(Vec4::ZERO) & u.cmple(abs_det);
        // q = s × e1
        let (qx, qy, qz) = (sy * ez - sz * ey, sz * ex - sx * ez, sx * ey - sy * ex);
        let v = ((dx * qx + dy * qy) + dz * qz) * sign;
        ok &= v.cmpge(Vec4::ZERO) & (u + v).cmple(abs_det);
        let t = ((fx * qx + fy * qy) + fz * qz) * sign;
        ok &= t.cmpgt(Vec4::ZERO) & t.cmplt(Vec4::splat(t_max) * abs_det);
        let mask = ok.bitmask() & lanes;
        if mask == 0 {
            return PackHits {
                mask,
                t: [0.0; LANES],
                b1: [0.0; LANES],
                b2: [0.0; LANES],
            };
        }
        let inv = Vec4::ONE / abs_det;
        PackHits {
            mask,
            t: (t * inv).to_array(),
            b1: (u * inv).to_array(),
            b2: (v * inv).to_array(),
        }
    }
}

/// The lanes `0..count`.
#[inline(always)]
pub(super) fn lanes(count: u32) -> u32 {
    (1 << count) - 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Möller–Trumbore in f64, one triangle: the oracle.
    fn reference(t: &[Vec3; 3], o: Vec3, d: Vec3) -> Option<(f64, f64, f64)> {
        let f = |v: Vec3| glam::DVec3::new(v.x.into(), v.y.into(), v.z.into());
        let (v0, e1, e2, o, d) = (f(t[0]), f(t[1] - t[0]), f(t[2] - t[0]), f(o), f(d));
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det == 0.0 {
            return None;
        }
        let s = o - v0;
        let (u, q) = (s.dot(p) / det, s.cross(e1));
        let (v, t) = (d.dot(q) / det, e2.dot(q) / det);
        (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some((t, u, v))
    }

    #[test]
    fn each_lane_is_the_one_triangle_test() {
        let mut rng = Rng::for_key(11, 0, 0);
        let mut v = || Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 2.0 - 1.0;
        for case in 0..20_000 {
            let count = 1 + (case % 4);
            let tris: Vec<[Vec3; 3]> = (0..count).map(|_| [v(), v(), v()]).collect();
            let (o, d) = (v() * 3.0, v().normalize());
            let hits =
                TriPack::new(tris.iter().copied()).intersect(o.into(), d.into(), f32::INFINITY, lanes(count as u32));
            for (lane, tri) in tris.iter().enumerate() {
                let want = reference(tri, o, d);
                let got = hits.mask >> lane & 1 == 1;
                match want {
                    // Far from an edge, both agree; near one, either may.
                    Some((t, u, v)) if u.min(v).min(1.0 - u - v) > 1e-4 => {
                        assert!(got, "lane {lane} missed");
                        assert!((f64::from(hits.t[lane]) - t).abs() <= 1e-4 * t.max(1.0));
                        assert!((f64::from(hits.b1[lane]) - u).abs() <= 1e-4);
                        assert!((f64::from(hits.b2[lane]) - v).abs() <= 1e-4);
                    }
                    None => assert!(!got || hits.t[lane] < 1e-3, "lane {lane} hit nothing"),
                    _ => {}
                }
            }
        }
    }

    #[test]
    fn unused_lanes_and_t_max_bound_the_hits() {
        let tri = [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let pack = TriPack::new([tri, tri].into_iter());
        let (o, d) = (Vec3A::new(0.0, 0.0, 2.0), -Vec3A::Z);
        assert_eq!(pack.intersect(o, d, 3.0, lanes(4)).mask, 0b11, "zero lanes never hit");
        assert_eq!(pack.intersect(o, d, 3.0, lanes(1)).mask, 0b1);
        assert_eq!(pack.intersect(o, d, 2.0, lanes(2)).mask, 0, "t = t_max is out");
        assert_eq!(pack.intersect(o, -d, 9.0, lanes(2)).mask, 0, "behind the origin");
        let h = pack.intersect(o, d, 3.0, lanes(2));
        assert_eq!((h.t[0], h.nearest(h.mask)), (2.0, Some(0)), "first of equals");
    }
}
