//! The film: per-pixel running sums of box-filtered radiance samples, and
//! the linear RGB image they average to.

use crate::Rgb;
use glam::DVec3;

/// A linear RGB float image, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Rgb>,
}

impl Image {
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            pixels: vec![Rgb::ZERO; width as usize * height as usize],
        }
    }

    pub fn get(&self, x: u32, y: u32) -> Rgb {
        self.pixels[(y * self.width + x) as usize]
    }

    /// Per-channel mean over all pixels.
    pub fn mean(&self) -> DVec3 {
        let s: DVec3 = self.pixels.iter().map(|p| p.as_dvec3()).sum();
        s / self.pixels.len().max(1) as f64
    }

    /// Box-filters down by an integer `factor` (each output pixel averages a
    /// `factor × factor` block): a box-filtered image at a coarser resolution.
    pub fn downsample(&self, factor: u32) -> Image {
        let f = factor.max(1);
        let (w, h) = (self.width / f, self.height / f);
        let mut out = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let mut s = DVec3::ZERO;
                for dy in 0..f {
                    for dx in 0..f {
                        s += self.get(x * f + dx, y * f + dy).as_dvec3();
                    }
                }
                out.pixels[(y * w + x) as usize] = (s / (f * f) as f64).as_vec3();
            }
        }
        out
    }
}

/// Accumulates samples. Every pixel holds the same number of samples
/// (`samples_per_pixel`), so the image is a plain mean.
#[derive(Clone, Debug)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    sums: Vec<DVec3>,
    samples_per_pixel: u64,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Film {
        Film {
            width,
            height,
            sums: vec![DVec3::ZERO; width as usize * height as usize],
            samples_per_pixel: 0,
        }
    }

    pub fn samples_per_pixel(&self) -> u64 {
        self.samples_per_pixel
    }

    /// Adds a pass: per-pixel sums of `spp` samples each.
    pub fn add_pass(&mut self, sums: &[DVec3], spp: u64) {
        assert_eq!(sums.len(), self.sums.len(), "pass size must match the film");
        for (a, b) in self.sums.iter_mut().zip(sums) {
            *a += *b;
        }
        self.samples_per_pixel += spp;
    }

    /// Row `y` alone, as a film one row high with the same samples.
    pub fn row(&self, y: u32) -> Film {
        let w = self.width as usize;
        let start = y as usize * w;
        Film {
            width: self.width,
            height: 1,
            sums: self.sums[start..start + w].to_vec(),
            samples_per_pixel: self.samples_per_pixel,
        }
    }

    /// The mean image (black before any sample).
    pub fn image(&self) -> Image {
        let n = self.samples_per_pixel.max(1) as f64;
        Image {
            width: self.width,
            height: self.height,
            pixels: self.sums.iter().map(|s| (*s / n).as_vec3()).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn film_averages_passes() {
        let mut f = Film::new(2, 1);
        f.add_pass(&[DVec3::splat(2.0), DVec3::ZERO], 2);
        f.add_pass(&[DVec3::splat(4.0), DVec3::splat(3.0)], 2);
        let img = f.image();
        assert_eq!(img.pixels[0], Rgb::splat(1.5));
        assert_eq!(img.pixels[1], Rgb::splat(0.75));
        assert_eq!(f.samples_per_pixel(), 4);
        let row = f.row(0);
        assert_eq!((row.width, row.height, row.samples_per_pixel()), (2, 1, 4));
        assert_eq!(row.image(), img);
    }

    #[test]
    fn downsample_averages_blocks() {
        let mut img = Image::new(4, 2);
        for (i, p) in img.pixels.iter_mut().enumerate() {
            *p = Rgb::splat(i as f32);
        }
        let d = img.downsample(2);
        assert_eq!((d.width, d.height), (2, 1));
        assert_eq!(d.pixels[0], Rgb::splat((0.0 + 1.0 + 4.0 + 5.0) / 4.0));
        // A partial last column of blocks is dropped; factor 1 is the image.
        let mut odd = Image::new(5, 2);
        for (i, p) in odd.pixels.iter_mut().enumerate() {
            *p = Rgb::splat(i as f32);
        }
        let d = odd.downsample(2);
        assert_eq!((d.width, d.height), (2, 1));
        assert_eq!(d.pixels, vec![Rgb::splat(3.0), Rgb::splat(5.0)]);
        assert_eq!(odd.downsample(1).pixels, odd.pixels);
    }
}
