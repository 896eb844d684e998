//! Rays, orthonormal frames and robust ray-origin offsetting.

mod bounds;
mod placement;

pub use bounds::Bounds;
pub use placement::Placement;

use glam::{Vec3, Vec3A};

/// A ray `origin + t·dir` for `t` in `(0, t_max)`. `dir` need not be unit
/// length for occlusion queries but is for everything that measures distance.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
    pub t_max: f32,
    /// The pixel footprint the ray carries (camera rays and their mirror
    /// and glass continuations); none for every other ray.
    pub cone: Cone,
}

/// A ray's footprint as a cone, `width + spread·t` wide at distance `t`
/// (ray cones: Akenine-Möller et al., "Texture Level of Detail Strategies
/// for Real-Time Ray Tracing", Ray Tracing Gems, 2019, ch. 20). It picks
/// the mipmap level of a texture lookup. A camera ray's spread is the
/// angle of a pixel; a mirror or a pane of glass passes the cone on
/// (curvature ignored); a diffuse or glossy bounce drops it, since the
/// path's integral, not the lookup, then averages what the lobe sees.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cone {
    pub width: f32,
    pub spread: f32,
}

impl Cone {
    /// The width at distance `t`.
    pub fn width_at(&self, t: f32) -> f32 {
        self.width + self.spread * t
    }
}

impl Ray {
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Ray {
            origin,
            dir,
            t_max: f32::INFINITY,
            cone: Cone::default(),
        }
    }

    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.dir
    }
}

/// An orthonormal basis with `n` as local +z (Duff et al. 2017, "Building an
/// Orthonormal Basis, Revisited": branch-free and exact for any unit `n`).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    pub fn from_normal(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }

    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// Moves a ray origin `p` off the surface with geometric normal `n` (unit,
/// pointing to the side the new ray leaves on), so that the new ray cannot
/// re-hit the surface it starts on. `scale` is the magnitude of the
/// coordinates the intersection was computed from (the hit triangle's
/// largest vertex coordinate; 0 when unknown, then `p`'s own is used).
///
/// Wächter & Binder, "A Fast and Robust Method for Avoiding
/// Self-Intersection", Ray Tracing Gems ch. 6: the offset is a fixed number
/// of float ULPs of each coordinate, with a floor for coordinates near zero
/// where ULPs vanish. Their floor is absolute (1/65 536 below 1/32), which
/// assumes a unit-sized scene: at scale 10⁻⁴ it moved rays visibly off the
/// surface (tests/render_tests/tests/robustness.rs). Here both are relative
/// to `scale`, which is what the intersection's rounding error scales with.
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3, scale: f32) -> Vec3 {
    offset_with(p, n, scale, ulp_bumped)
}

/// [`offset_ray_origin`] for the body of a loop over path lanes that the
/// compiler vectorises: its integer bump one coordinate at a time, which
/// LLVM vectorises across the lanes (eight at once with AVX2), where the
/// SSE2 form, one lane's three coordinates at once, would stop it (the
/// Lambertian stage took twice the instructions). The same bits.
#[inline(always)]
pub fn offset_ray_origin_in_lanes(p: Vec3, n: Vec3, scale: f32) -> Vec3 {
    offset_with(p, n, scale, ulp_bumped_portable)
}

#[inline(always)]
fn offset_with(p: Vec3, n: Vec3, scale: f32, bumped: impl Fn(Vec3, Vec3) -> Vec3) -> Vec3 {
    let s = if scale.is_finite() {
        scale.max(p.abs().max_element())
    } else {
        p.abs().max_element()
    };
    let origin = s / 32.0;
    let float_scale = s / 65_536.0;
    let p_i = bumped(p, n);
    let pick = |x: f32, xi: f32, nx: f32| {
        if x.abs() < origin { x + float_scale * nx } else { xi }
    };
    Vec3::new(pick(p.x, p_i.x, n.x), pick(p.y, p_i.y, n.y), pick(p.z, p_i.z, n.z))
}

/// Ray Tracing Gems' integer scale: a unit normal moves each coordinate
/// by up to 256 ULPs.
const INT_SCALE: f32 = 256.0;

/// `p` with each coordinate moved `n · 256` ULPs away from zero (towards
/// zero where `n` points that way): the integer half of
/// [`offset_ray_origin`]. Written for one coordinate at a time it cost
/// ≈ 20 instructions a call, most of them Rust's saturating `f32 as i32`
/// (three a path vertex; 1.5 % of a path-traced render's instructions);
/// here it is a few SSE2 instructions, the same bits for any finite `n`
/// with |n| < 2²³ (a test compares the two).
#[inline(always)]
fn ulp_bumped(p: Vec3, n: Vec3) -> Vec3 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: SSE2 is part of every x86-64 processor (the target's
        // baseline); the function is `unsafe` to call only because it
        // names the feature so that its intrinsics may be used.
        #[allow(unsafe_code)]
        unsafe {
            ulp_bumped_sse2(p, n)
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    ulp_bumped_portable(p, n)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse2")]
#[inline]
fn ulp_bumped_sse2(p: Vec3, n: Vec3) -> Vec3 {
    use std::arch::x86_64::*;
    let pv: __m128 = Vec3A::from(p).into();
    let nv: __m128 = Vec3A::from(n).into();
    // Truncating conversion, as `as i32` (NaN: 0, as `as` gives).
    let o = _mm_cvttps_epi32(_mm_mul_ps(nv, _mm_set1_ps(INT_SCALE)));
    let o = _mm_and_si128(o, _mm_castps_si128(_mm_cmpord_ps(nv, nv)));
    // −o where the coordinate is negative: (o ^ m) − m with m = −1.
    let neg = _mm_castps_si128(_mm_cmplt_ps(pv, _mm_setzero_ps()));
    let o = _mm_sub_epi32(_mm_xor_si128(o, neg), neg);
    let moved = _mm_add_epi32(_mm_castps_si128(pv), o);
    Vec3::from(Vec3A::from(_mm_castsi128_ps(moved)))
}

/// [`ulp_bumped`] one coordinate at a time (Ray Tracing Gems' listing).
#[inline(always)]
fn ulp_bumped_portable(p: Vec3, n: Vec3) -> Vec3 {
    let of_i = (n * INT_SCALE).as_ivec3();
    let bump = |x: f32, o: i32| -> f32 {
        let bits = x.to_bits() as i32;
        let moved = if x < 0.0 {
            bits.wrapping_sub(o)
        } else {
            bits.wrapping_add(o)
        };
        f32::from_bits(moved as u32)
    };
    Vec3::new(bump(p.x, of_i.x), bump(p.y, of_i.y), bump(p.z, of_i.z))
}

/// Reflection of `wo` about `n` (both pointing away from the surface).
#[inline]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    2.0 * wo.dot(n) * n - wo
}

#[inline]
pub fn to_a(v: Vec3) -> Vec3A {
    Vec3A::from(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.4, 0.866).normalize(),
            Vec3::new(1e-8, 0.0, -1.0).normalize(),
        ] {
            let f = Frame::from_normal(n);
            assert!((f.s.length() - 1.0).abs() < 1e-5);
            assert!((f.t.length() - 1.0).abs() < 1e-5);
            assert!(f.s.dot(f.t).abs() < 1e-5 && f.s.dot(n).abs() < 1e-5 && f.t.dot(n).abs() < 1e-5);
            let v = Vec3::new(0.2, 0.5, -0.7);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
        }
    }

    /// The SSE2 bump is the one-coordinate listing bit for bit, signed
    /// zeros, tiny and huge coordinates, and NaN normals included.
    #[test]
    fn ulp_bump_matches_the_portable_listing() {
        let mut rng = crate::rng::Rng::for_key(23, 0, 0);
        let coordinate = |rng: &mut crate::rng::Rng| match (rng.uniform() * 6.0) as u32 {
            0 => 0.0,
            1 => -0.0,
            2 => (rng.uniform() - 0.5) * 1e-30,
            3 => (rng.uniform() - 0.5) * 1e30,
            _ => (rng.uniform() - 0.5) * 20.0,
        };
        for i in 0..20_000 {
            let p = Vec3::new(coordinate(&mut rng), coordinate(&mut rng), coordinate(&mut rng));
            let mut n = crate::sampling::uniform_sphere(rng.uniform2());
            if i % 97 == 0 {
                n.y = f32::NAN;
            }
            let (a, b) = (ulp_bumped(p, n), ulp_bumped_portable(p, n));
            assert_eq!(
                a.to_array().map(f32::to_bits),
                b.to_array().map(f32::to_bits),
                "{p} {n}"
            );
        }
    }

    #[test]
    fn offset_moves_to_the_normal_side_at_any_scale() {
        for scale in [1e-4f32, 1e-2, 1.0, 1e2, 1e4, 1e5] {
            let p = Vec3::new(0.37, -1.3, 2.1) * scale;
            let n = Vec3::new(0.0, 1.0, 0.0);
            let q = offset_ray_origin(p, n, 0.0);
            assert!(q.y > p.y, "scale {scale}");
            // Offset is tiny relative to the coordinate magnitude.
            assert!((q - p).length() <= 1e-3 * p.length(), "scale {scale}");
            let q2 = offset_ray_origin(p, -n, 0.0);
            assert!(q2.y < p.y);
            // A coordinate at zero (a floor at y = 0) still moves, by an
            // amount relative to the scene's scale, not an absolute one.
            let z = Vec3::new(0.37, 0.0, 2.1) * scale;
            let q3 = offset_ray_origin(z, n, 2.1 * scale);
            assert!(q3.y > 0.0 && q3.y < 1e-3 * scale, "scale {scale}: {}", q3.y);
        }
    }
}
