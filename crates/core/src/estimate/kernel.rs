//! Density-estimation filters over the disc of radius `r` around the query
//! point, each normalised so it integrates to one over the disc.

use std::f32::consts::PI;

/// The filter that weights photons by distance in a radiance estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// Constant `1 / (π r²)`: Jensen's basic estimate.
    Box,
    /// Jensen's cone filter `w = 1 − d/(k r)`, `k ≥ 1`, normalised by
    /// `(1 − 2/(3k)) π r²`: sharper caustic edges.
    Cone { k: f32 },
    /// Epanechnikov `w = 2/(π r²) (1 − d²/r²)`: the kernel with least
    /// asymptotic mean integrated squared error.
    Epanechnikov,
}

impl Filter {
    /// Weight of a photon at squared distance `d2` in a disc of squared
    /// radius `r2`; integrates to 1 over the disc.
    #[inline]
    pub fn weight(&self, d2: f32, r2: f32) -> f32 {
        if r2 <= 0.0 || d2 > r2 {
            return 0.0;
        }
        match *self {
            Filter::Box => 1.0 / (PI * r2),
            Filter::Cone { k } => {
                let k = k.max(1.0);
                let w = 1.0 - (d2 / r2).sqrt() / k;
                w / ((1.0 - 2.0 / (3.0 * k)) * PI * r2)
            }
            Filter::Epanechnikov => 2.0 / (PI * r2) * (1.0 - d2 / r2),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filters_integrate_to_one() {
        for f in [
            Filter::Box,
            Filter::Cone { k: 1.0 },
            Filter::Cone { k: 1.5 },
            Filter::Epanechnikov,
        ] {
            let r = 0.7f32;
            let n = 20_000;
            // ∫ w(s) 2π s ds over [0, r], midpoint rule.
            let mut acc = 0.0f64;
            for i in 0..n {
                let s = (i as f32 + 0.5) / n as f32 * r;
                acc += (f.weight(s * s, r * r) * 2.0 * PI * s) as f64 * (r / n as f32) as f64;
            }
            assert!((acc - 1.0).abs() < 1e-4, "{f:?}: {acc}");
        }
    }
}
