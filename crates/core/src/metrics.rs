//! Error metrics against a reference image, as defined by the scene kit:
//! `relMSE = mean over pixels and channels of (x − ref)² / (ref² + ε)` with
//! `ε = 0.01`, and `RMSE = sqrt(mean (x − ref)²)`. One implementation for
//! `compare`, `bench` and the tests.

use crate::film::Image;

/// The kit's ε in the relMSE denominator (absolute image units).
pub const RELMSE_EPSILON: f64 = 0.01;

/// Errors of `image` against `reference`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorMetrics {
    pub relmse: f64,
    pub rmse: f64,
}

/// # Panics
/// If the images differ in size (check first; `image_io` reports it as an error).
pub fn compare(image: &Image, reference: &Image) -> ErrorMetrics {
    assert_eq!(
        (image.width, image.height),
        (reference.width, reference.height),
        "images must have the same size"
    );
    let mut rel = 0.0f64;
    let mut sq = 0.0f64;
    for (x, r) in image.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let (xv, rv) = (x[c] as f64, r[c] as f64);
            // A non-finite pixel is an error of its own magnitude, not a NaN metric.
            let xv = if xv.is_finite() { xv } else { 1e30 };
            let d = xv - rv;
            rel += d * d / (rv * rv + RELMSE_EPSILON);
            sq += d * d;
        }
    }
    let n = (image.pixels.len() * 3).max(1) as f64;
    ErrorMetrics {
        relmse: rel / n,
        rmse: (sq / n).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Rgb;

    #[test]
    fn known_values() {
        let mut a = Image::new(2, 1);
        let mut b = Image::new(2, 1);
        a.pixels = vec![Rgb::splat(1.0), Rgb::splat(0.0)];
        b.pixels = vec![Rgb::splat(0.9), Rgb::splat(0.0)];
        let m = compare(&a, &b);
        let want = (0.01 / (0.81 + 0.01)) / 2.0;
        assert!((m.relmse - want).abs() < 1e-7, "{}", m.relmse);
        assert!((m.rmse - (0.01f64 / 2.0).sqrt()).abs() < 1e-7);
        assert_eq!(compare(&a, &a).relmse, 0.0);
    }
}
