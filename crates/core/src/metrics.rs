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

/// Means of `block × block` pixel tiles (a partial last row or column of
/// tiles is dropped). Compared tile by tile, two estimators at a few
/// samples show what they disagree on beyond noise: per pixel both are
/// mostly noise, a tile's mean averages it away but keeps a bias.
pub fn tiles(image: &Image, block: u32) -> Image {
    let block = block.max(1);
    let (w, h) = (image.width / block, image.height / block);
    let mut pixels = Vec::with_capacity((w * h) as usize);
    for ty in 0..h {
        for tx in 0..w {
            let mut sum = glam::DVec3::ZERO;
            for y in ty * block..(ty + 1) * block {
                let row = (y * image.width) as usize;
                for x in tx * block..(tx + 1) * block {
                    sum += image.pixels[row + x as usize].as_dvec3();
                }
            }
            pixels.push((sum / f64::from(block * block)).as_vec3());
        }
    }
    Image {
        width: w,
        height: h,
        pixels,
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

    #[test]
    fn tiles_are_block_means_and_drop_the_partial_edge() {
        let mut a = Image::new(5, 2);
        for (i, p) in a.pixels.iter_mut().enumerate() {
            *p = Rgb::splat(i as f32);
        }
        let t = tiles(&a, 2);
        assert_eq!((t.width, t.height), (2, 1));
        // Pixels 0, 1, 5, 6 and 2, 3, 7, 8; column 4 is dropped.
        assert_eq!(t.pixels, vec![Rgb::splat(3.0), Rgb::splat(5.0)]);
        assert_eq!(tiles(&a, 1).pixels, a.pixels);
    }
}
