//! The radius schedule of probabilistic progressive photon mapping (Knaus &
//! Zwicker 2011): pass `i` (1-based) uses `r_i` with
//! `r²_{i+1} = r²_i · (i + α) / (i + 1)`, so the bias vanishes while the
//! variance of the running average still falls; α ≈ 2/3.

/// Squared-radius scale of pass `pass` (0-based) relative to the first pass.
pub fn radius2_scale(pass: u32, alpha: f32) -> f32 {
    let mut s = 1.0f64;
    for i in 1..=pass as u64 {
        s *= (i as f64 + alpha as f64) / (i as f64 + 1.0);
    }
    s as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_shrinks_like_the_paper() {
        assert_eq!(radius2_scale(0, 2.0 / 3.0), 1.0);
        let a = 2.0 / 3.0;
        assert!((radius2_scale(1, a) - (1.0 + a) / 2.0).abs() < 1e-6);
        // r² ∝ i^(α−1) asymptotically: from pass 100 to 1000, r² shrinks by ≈ 10^(−1/3).
        let ratio = radius2_scale(999, a) / radius2_scale(99, a);
        assert!((ratio - 10f32.powf(a - 1.0)).abs() < 0.01, "{ratio}");
        // Monotone.
        assert!((1..50).all(|p| radius2_scale(p, a) < radius2_scale(p - 1, a)));
    }
}
