//! `sin` and `cos` of the angles the warps produce, without libm's call
//! and general range reduction: a sampled direction needs both of an
//! angle in a known range, and `sincosf` was 2.5 % of the path tracer's
//! time on sds (cosine-weighted BSDF samples) and 2 % of photon tracing.
//! Both are within a relative error of 2ε (`f32::EPSILON`) of the exact
//! values (tested against `f64`).

use std::f32::consts::FRAC_PI_2;

/// `(sin a, cos a)` for `|a| ≤ π/4`: Taylor polynomials to a⁹ and a¹⁰,
/// whose truncation error there (< 2e-9) is below `f32`'s rounding.
#[inline]
pub fn sin_cos_quarter(a: f32) -> (f32, f32) {
    let a2 = a * a;
    let sin = a * (1.0 + a2 * (-1.0 / 6.0 + a2 * (1.0 / 120.0 + a2 * (-1.0 / 5040.0 + a2 * (1.0 / 362_880.0)))));
    let cos =
        1.0 + a2 * (-0.5 + a2 * (1.0 / 24.0 + a2 * (-1.0 / 720.0 + a2 * (1.0 / 40_320.0 - a2 * (1.0 / 3_628_800.0)))));
    (sin, cos)
}

/// `(sin 2πu, cos 2πu)` for `u ∈ [0, 1]`: the quadrant from `4u`, then
/// the angle within it, folded onto `[0, π/4]` by the quadrant's
/// symmetries (exact sign changes and swaps).
#[inline]
pub fn sin_cos_turn(u: f32) -> (f32, f32) {
    let t = 4.0 * u;
    let q = t.floor();
    let r = t - q;
    let (s, c) = if r <= 0.5 {
        sin_cos_quarter(r * FRAC_PI_2)
    } else {
        let (s, c) = sin_cos_quarter((1.0 - r) * FRAC_PI_2);
        (c, s)
    };
    match (q as i32) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The error relative to `|want|` (to 0.5 where `|want|` is smaller:
    /// near zero a relative error means nothing for a direction's
    /// components), in units of `f32::EPSILON`: one such unit is one or
    /// two ulp.
    fn ulps(got: f32, want: f64) -> f64 {
        (got as f64 - want).abs() / (want.abs().max(0.5) * f32::EPSILON as f64)
    }

    #[test]
    fn quarter_turn_is_within_two_epsilon() {
        for i in -10_000..=10_000 {
            let a = i as f32 / 10_000.0 * std::f32::consts::FRAC_PI_4;
            let (s, c) = sin_cos_quarter(a);
            let (ws, wc) = (a as f64).sin_cos();
            assert!(ulps(s, ws) <= 2.0 && ulps(c, wc) <= 2.0, "{a}: {s} {c}");
        }
    }

    #[test]
    fn whole_turn_is_within_two_epsilon_and_exact_at_the_quadrants() {
        for i in 0..=40_000 {
            let u = i as f32 / 40_000.0;
            let (s, c) = sin_cos_turn(u);
            let (ws, wc) = (2.0 * PI * u as f64).sin_cos();
            assert!(ulps(s, ws) <= 2.0 && ulps(c, wc) <= 2.0, "{u}: {s} {c}");
        }
        assert_eq!(sin_cos_turn(0.0), (0.0, 1.0));
        assert_eq!(sin_cos_turn(0.25), (1.0, -0.0));
        assert_eq!(sin_cos_turn(0.5), (-0.0, -1.0));
        assert_eq!(sin_cos_turn(0.75), (-1.0, 0.0));
    }
}
