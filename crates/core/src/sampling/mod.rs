//! Warps from the unit square to directions and points, with their densities.

mod alias;
mod trig;

pub use alias::AliasTable;
pub use trig::{sin_cos_quarter, sin_cos_turn};

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// Concentric (Shirley–Chiu) map of the unit square onto the unit disc; keeps
/// strata compact, which matters for low sample counts.
#[inline]
pub fn concentric_disc(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    // θ = π/4 · (y/x), or π/2 − π/4 · (x/y): both from an angle within
    // a quarter turn's half.
    if o.x.abs() > o.y.abs() {
        let (s, c) = sin_cos_quarter(PI / 4.0 * (o.y / o.x));
        o.x * Vec2::new(c, s)
    } else {
        let (s, c) = sin_cos_quarter(PI / 4.0 * (o.x / o.y));
        o.y * Vec2::new(s, c)
    }
}

/// Cosine-weighted direction about +z; pdf `cos θ / π`.
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disc(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// Uniform direction on the unit sphere; pdf `1 / 4π`.
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (sin_phi, cos_phi) = sin_cos_turn(u.y);
    Vec3::new(r * cos_phi, r * sin_phi, z)
}

pub const UNIFORM_SPHERE_PDF: f32 = 1.0 / (4.0 * PI);

/// Uniform direction in the cone of half-angle `acos(cos_max)` about +z;
/// pdf `1 / (2π (1 − cos_max))`.
pub fn uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let z = 1.0 - u.x * (1.0 - cos_max);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (sin_phi, cos_phi) = sin_cos_turn(u.y);
    Vec3::new(r * cos_phi, r * sin_phi, z)
}

pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    1.0 / (2.0 * PI * (1.0 - cos_max)).max(f32::MIN_POSITIVE)
}

/// Uniform barycentrics `(b1, b2)` on a triangle (Heitz's low-distortion
/// square-to-triangle map, which keeps stratification).
pub fn uniform_triangle(u: Vec2) -> Vec2 {
    let (mut b0, mut b1);
    if u.x < u.y {
        b0 = u.x / 2.0;
        b1 = u.y - b0;
    } else {
        b1 = u.y / 2.0;
        b0 = u.x - b1;
    }
    b0 = b0.clamp(0.0, 1.0);
    b1 = b1.clamp(0.0, 1.0 - b0);
    Vec2::new(b0, b1)
}

/// Balance-free power heuristic (β = 2) for two strategies with one sample each.
#[inline]
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    let a = pdf_a * pdf_a;
    let b = pdf_b * pdf_b;
    if a.is_infinite() {
        return 1.0;
    }
    if a + b <= 0.0 { 0.0 } else { a / (a + b) }
}

/// The power heuristic (β = 2) of technique `a` against `b` and `c`, one
/// sample each.
#[inline]
pub fn power3(a: f32, b: f32, c: f32) -> f32 {
    let (a2, b2, c2) = (a * a, b * b, c * c);
    if a2.is_infinite() {
        return 1.0;
    }
    let sum = a2 + b2 + c2;
    if sum.is_infinite() || sum <= 0.0 || sum.is_nan() {
        return 0.0;
    }
    a2 / sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn warps_land_in_their_domains() {
        let mut rng = Rng::for_key(1, 0, 0);
        for _ in 0..10_000 {
            let u = rng.uniform2();
            assert!(concentric_disc(u).length() <= 1.0 + 1e-6);
            let c = cosine_hemisphere(u);
            assert!(c.z >= 0.0 && (c.length() - 1.0).abs() < 1e-5);
            assert!((uniform_sphere(u).length() - 1.0).abs() < 1e-5);
            let k = uniform_cone(u, 0.8);
            assert!(k.z >= 0.8 - 1e-6);
            let b = uniform_triangle(u);
            assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
        }
    }

    #[test]
    fn uniform_triangle_is_uniform() {
        // Mean barycentric of a uniform triangle point is (1/3, 1/3).
        let mut rng = Rng::for_key(2, 0, 0);
        let n = 100_000;
        let mut s = Vec2::ZERO;
        for _ in 0..n {
            s += uniform_triangle(rng.uniform2());
        }
        s /= n as f32;
        assert!((s.x - 1.0 / 3.0).abs() < 0.005 && (s.y - 1.0 / 3.0).abs() < 0.005);
    }
}
