//! Image textures: bilinear or nearest filtering (the sampler's
//! `magFilter`), the sampler's wrap modes, and mipmaps (`minFilter`): a
//! lookup with a footprint (a camera ray's cone, [`crate::geometry::Cone`])
//! reads the level whose texels match it, so a finely textured surface far
//! away reads its average instead of one texel per sample (noise, and
//! moiré at a few samples per pixel). Lookups without a footprint (shadow,
//! gather and photon rays, alpha coverage) read the full resolution.

use crate::color::{linear_to_srgb, srgb_to_linear};
use glam::{Vec2, Vec4};
use std::sync::OnceLock;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrapMode {
    Repeat,
    MirroredRepeat,
    ClampToEdge,
}

/// How a lookup between texel centres is filtered.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Filter {
    /// Bilinear between the four nearest texels (glTF's `LINEAR`, and
    /// what viewers do when the sampler says nothing).
    #[default]
    Linear,
    /// The texel under the point (`NEAREST`: pixel art, lookup tables).
    Nearest,
}

/// Which mipmap levels a minified lookup reads (glTF's `minFilter`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Mipmaps {
    /// Between the two levels nearest the footprint (`*_MIPMAP_LINEAR`,
    /// and what viewers do when the sampler says nothing: trilinear).
    #[default]
    Linear,
    /// The level nearest the footprint (`*_MIPMAP_NEAREST`).
    Nearest,
    /// The full resolution only (`minFilter` `NEAREST` or `LINEAR`).
    Off,
}

/// One level of the pyramid: texels as stored (8-bit RGBA).
#[derive(Clone, Debug)]
struct Level {
    width: u32,
    height: u32,
    texels: Vec<[u8; 4]>,
}

/// 8-bit RGBA texels as stored in the file; sRGB decoding happens on lookup
/// because one image may be used both as colour (sRGB) and as data
/// (linear). The mipmap levels are built on the first lookup that needs
/// them, once for each use: a colour texture's levels average light
/// (decoded, then encoded again), a data texture's the stored values.
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub wrap_s: WrapMode,
    pub wrap_t: WrapMode,
    pub filter: Filter,
    pub mipmaps: Mipmaps,
    /// The file's image.
    base: Level,
    /// Levels 1, 2, … (each half the last's size, rounded down, at least
    /// 1, down to 1×1), averaged as data and as sRGB colour.
    data_mips: OnceLock<Vec<Level>>,
    colour_mips: OnceLock<Vec<Level>>,
}

fn srgb_lut() -> &'static [f32; 256] {
    static LUT: OnceLock<[f32; 256]> = OnceLock::new();
    LUT.get_or_init(|| std::array::from_fn(|i| srgb_to_linear(i as f32 / 255.0)))
}

fn wrap(i: i64, n: u32, mode: WrapMode) -> u32 {
    let n = n as i64;
    let r = match mode {
        WrapMode::Repeat => i.rem_euclid(n),
        WrapMode::ClampToEdge => i.clamp(0, n - 1),
        WrapMode::MirroredRepeat => {
            let m = i.rem_euclid(2 * n);
            if m < n { m } else { 2 * n - 1 - m }
        }
    };
    r as u32
}

/// The next level: each texel the mean of the 2×2 block above it (the
/// last row or column of an odd size joins its neighbour's block). With
/// `srgb` the RGB mean is of decoded light (a black and white checker
/// averages to mid grey, 0.5, not to the encoded 128's 0.22); alpha is
/// always linear.
fn half(l: &Level, srgb: bool) -> Level {
    let (w, h) = ((l.width / 2).max(1), (l.height / 2).max(1));
    let at = |x: u32, y: u32| l.texels[(y.min(l.height - 1) * l.width + x.min(l.width - 1)) as usize];
    let texels = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            // Odd sizes: the last block takes the leftover row/column too.
            let xs = 2 * x..if x + 1 == w { l.width } else { 2 * x + 2 };
            let ys = 2 * y..if y + 1 == h { l.height } else { 2 * y + 2 };
            let mut sum = [0f32; 4];
            let mut n = 0.0;
            for yy in ys {
                for xx in xs.clone() {
                    let t = at(xx, yy);
                    for c in 0..4 {
                        let v = f32::from(t[c]);
                        sum[c] += if srgb && c < 3 {
                            srgb_lut()[t[c] as usize] * 255.0
                        } else {
                            v
                        };
                    }
                    n += 1.0;
                }
            }
            let mut out = [0u8; 4];
            for c in 0..4 {
                let mean = sum[c] / n;
                let v = if srgb && c < 3 {
                    linear_to_srgb(mean / 255.0) * 255.0
                } else {
                    mean
                };
                out[c] = v.round().clamp(0.0, 255.0) as u8;
            }
            out
        })
        .collect();
    Level {
        width: w,
        height: h,
        texels,
    }
}

impl Texture {
    /// A texture of `width × height` texels (row-major, top row first)
    /// with its mipmap levels; REPEAT, bilinear, trilinear mipmaps.
    /// Panics unless `texels` holds `width × height` texels.
    pub fn new(width: u32, height: u32, texels: Vec<[u8; 4]>) -> Texture {
        assert_eq!(
            texels.len(),
            width as usize * height as usize,
            "texels for {width}×{height}"
        );
        Texture {
            width,
            height,
            wrap_s: WrapMode::Repeat,
            wrap_t: WrapMode::Repeat,
            filter: Filter::Linear,
            mipmaps: Mipmaps::Linear,
            base: Level { width, height, texels },
            data_mips: OnceLock::new(),
            colour_mips: OnceLock::new(),
        }
    }

    /// A texture of the same size, sampler and mipmap settings whose
    /// texels are `f` of this one's (a texture derived on load).
    pub fn map_texels(&self, f: impl Fn([u8; 4]) -> [u8; 4]) -> Texture {
        let mut t = Texture::new(
            self.width,
            self.height,
            self.base.texels.iter().map(|&t| f(t)).collect(),
        );
        (t.wrap_s, t.wrap_t, t.filter, t.mipmaps) = (self.wrap_s, self.wrap_t, self.filter, self.mipmaps);
        t
    }

    /// A `cells × cells` checkerboard ([`Self::new`]'s defaults), `even`
    /// in the top-left texel and wherever the texel's row plus column is
    /// even, `odd` elsewhere.
    pub fn checker(cells: u32, even: [u8; 4], odd: [u8; 4]) -> Texture {
        let texels = (0..cells * cells)
            .map(|i| {
                if (i % cells + i / cells).is_multiple_of(2) {
                    even
                } else {
                    odd
                }
            })
            .collect();
        Texture::new(cells, cells, texels)
    }

    /// Levels 1, 2, … for a lookup as colour (`srgb`) or data.
    fn mips(&self, srgb: bool) -> &[Level] {
        let cell = if srgb { &self.colour_mips } else { &self.data_mips };
        cell.get_or_init(|| {
            let mut levels: Vec<Level> = Vec::new();
            let mut last = &self.base;
            while last.width * last.height > 1 {
                levels.push(half(last, srgb));
                last = levels.last().expect("just pushed");
            }
            levels
        })
    }

    /// Level `k` (0: the image) as colour or data.
    fn level(&self, k: usize, srgb: bool) -> &Level {
        if k == 0 { &self.base } else { &self.mips(srgb)[k - 1] }
    }

    fn texel(&self, level: &Level, x: i64, y: i64, srgb: bool) -> Vec4 {
        let x = wrap(x, level.width, self.wrap_s);
        let y = wrap(y, level.height, self.wrap_t);
        let t = level.texels[(y * level.width + x) as usize];
        let lin = |v: u8| {
            if srgb { srgb_lut()[v as usize] } else { v as f32 / 255.0 }
        };
        Vec4::new(lin(t[0]), lin(t[1]), lin(t[2]), t[3] as f32 / 255.0)
    }

    /// Lookup at glTF texture coordinates (origin top-left) at full
    /// resolution, filtered as `self.filter` says. RGB decoded from sRGB
    /// when `srgb` (per texel, before filtering); alpha always linear.
    pub fn sample(&self, uv: Vec2, srgb: bool) -> Vec4 {
        self.sample_lod(uv, 0.0, srgb)
    }

    /// [`Self::sample`] at level of detail `lod` (log2 of the footprint in
    /// texels of level 0): between levels as `self.mipmaps` says. `lod`
    /// ≤ 0 (or NaN) reads level 0.
    pub fn sample_lod(&self, uv: Vec2, lod: f32, srgb: bool) -> Vec4 {
        if self.width == 0 || self.height == 0 || self.base.texels.is_empty() {
            return Vec4::ONE;
        }
        let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
        if lod.is_nan() || lod <= 0.0 {
            return self.sample_level(0, uv, srgb);
        }
        // The last level is 1×1. Asked only where levels are read: they
        // are built on first use.
        let top = || self.mips(srgb).len() as f32;
        match self.mipmaps {
            Mipmaps::Off => self.sample_level(0, uv, srgb),
            Mipmaps::Nearest => self.sample_level(lod.min(top()).round() as usize, uv, srgb),
            Mipmaps::Linear => {
                let lod = lod.min(top());
                let (lo, f) = (lod.floor(), lod.fract());
                let a = self.sample_level(lo as usize, uv, srgb);
                if f == 0.0 {
                    return a;
                }
                a.lerp(self.sample_level(lo as usize + 1, uv, srgb), f)
            }
        }
    }

    fn sample_level(&self, level: usize, uv: Vec2, srgb: bool) -> Vec4 {
        let l = self.level(level, srgb);
        // Keep indices in range even for huge uv values.
        let index = |c: f32| (c.floor() as i64).clamp(-(1 << 40), 1 << 40);
        if self.filter == Filter::Nearest {
            let (x, y) = (uv.x * l.width as f32, uv.y * l.height as f32);
            return self.texel(l, index(x), index(y), srgb);
        }
        let x = uv.x * l.width as f32 - 0.5;
        let y = uv.y * l.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (xi, yi) = (index(x0), index(y0));
        let a = self.texel(l, xi, yi, srgb);
        let b = self.texel(l, xi + 1, yi, srgb);
        let c = self.texel(l, xi, yi + 1, srgb);
        let d = self.texel(l, xi + 1, yi + 1, srgb);
        a.lerp(b, fx).lerp(c.lerp(d, fx), fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_and_wrap() {
        let t = Texture {
            wrap_s: WrapMode::ClampToEdge,
            wrap_t: WrapMode::ClampToEdge,
            ..Texture::new(2, 1, vec![[0, 0, 0, 255], [255, 255, 255, 255]])
        };
        assert!((t.sample(Vec2::new(0.25, 0.5), false).x).abs() < 1e-6);
        assert!((t.sample(Vec2::new(0.5, 0.5), false).x - 0.5).abs() < 1e-6);
        assert!((t.sample(Vec2::new(0.75, 0.5), true).x - 1.0).abs() < 1e-6);
        assert!(
            (t.sample(Vec2::new(0.5, 0.5), true).x - 0.5).abs() < 1e-6,
            "sRGB decoded per texel, then filtered"
        );
        assert_eq!(wrap(-1, 4, WrapMode::Repeat), 3);
        assert_eq!(wrap(-1, 4, WrapMode::MirroredRepeat), 0);
        assert_eq!(wrap(5, 4, WrapMode::MirroredRepeat), 2);
    }

    #[test]
    fn nearest_reads_the_texel_under_the_point_and_wraps() {
        // 4×1: black, white, black, white; x in texels = u · 4.
        let t = Texture {
            filter: Filter::Nearest,
            ..Texture::new(
                4,
                1,
                vec![
                    [0, 0, 0, 255],
                    [255, 255, 255, 255],
                    [0, 0, 0, 255],
                    [255, 255, 255, 255],
                ],
            )
        };
        for (u, want) in [
            (0.01, 0.0),
            (0.24, 0.0),
            (0.26, 1.0),
            (0.49, 1.0),
            (0.51, 0.0),
            (0.99, 1.0),
            (1.01, 0.0),
            (-0.01, 1.0),
        ] {
            assert_eq!(t.sample(Vec2::new(u, 0.5), false).x, want, "u = {u}");
        }
        // Bilinear at the same point between texels blends.
        let linear = Texture {
            filter: Filter::Linear,
            ..t
        };
        assert!((linear.sample(Vec2::new(0.25, 0.5), false).x - 0.5).abs() < 1e-6);
    }

    /// A 4×4 checker's levels are 2×2 and 1×1 of its means; a lookup a
    /// level up reads grey, halfway between levels blends them (trilinear),
    /// and `minFilter` without mipmaps reads the texels.
    #[test]
    fn mipmap_levels_average_and_lookups_blend_between_them() {
        let t = Texture {
            filter: Filter::Nearest,
            ..Texture::checker(4, [0, 0, 0, 255], [255, 255, 255, 255])
        };
        let sizes: Vec<_> = (0..=t.mips(false).len())
            .map(|k| t.level(k, false))
            .map(|l| (l.width, l.height))
            .collect();
        assert_eq!(sizes, [(4, 4), (2, 2), (1, 1)]);
        assert_eq!(t.level(2, false).texels, vec![[128, 128, 128, 255]]);
        // As colour the mean is of light: 0.5, encoded as sRGB 188.
        assert_eq!(t.level(2, true).texels, vec![[188, 188, 188, 255]]);
        assert!((t.sample_lod(Vec2::ZERO, 2.0, true).x - 0.5).abs() < 3e-3);
        let uv = Vec2::new(0.1, 0.1); // a black texel
        let grey = 128.0 / 255.0;
        assert_eq!(t.sample_lod(uv, 0.0, false).x, 0.0);
        assert!((t.sample_lod(uv, 1.0, false).x - grey).abs() < 1e-6);
        assert!(
            (t.sample_lod(uv, 9.0, false).x - grey).abs() < 1e-6,
            "clamped to the last level"
        );
        assert!((t.sample_lod(uv, 0.5, false).x - 0.5 * grey).abs() < 1e-6);
        assert_eq!(t.sample_lod(uv, f32::NAN, false).x, 0.0);
        let nearest = Texture {
            mipmaps: Mipmaps::Nearest,
            ..t.clone()
        };
        assert_eq!(nearest.sample_lod(uv, 0.4, false).x, 0.0);
        assert!((nearest.sample_lod(uv, 0.6, false).x - grey).abs() < 1e-6);
        let off = Texture {
            mipmaps: Mipmaps::Off,
            ..t
        };
        assert_eq!(off.sample_lod(uv, 2.0, false).x, 0.0);
        // Odd sizes: 3×1 → 1×1, the mean of all three.
        let odd = Texture::new(3, 1, vec![[0, 0, 0, 0], [30, 0, 0, 0], [60, 0, 0, 0]]);
        assert_eq!(odd.level(1, false).texels, vec![[30, 0, 0, 0]]);
        assert_eq!(1 + odd.mips(false).len(), 2);
    }
}
