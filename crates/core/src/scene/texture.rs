//! Image textures: bilinear or nearest filtering (the sampler's
//! `magFilter`), with the sampler's wrap modes. No mipmaps: a lookup has
//! no footprint (no ray differentials), so `minFilter` is not used.

use crate::color::srgb_to_linear;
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

/// 8-bit RGBA texels as stored in the file; sRGB decoding happens on lookup
/// because one image may be used both as colour (sRGB) and as data (linear).
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[u8; 4]>,
    pub wrap_s: WrapMode,
    pub wrap_t: WrapMode,
    pub filter: Filter,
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

impl Texture {
    fn texel(&self, x: i64, y: i64, srgb: bool) -> Vec4 {
        let x = wrap(x, self.width, self.wrap_s);
        let y = wrap(y, self.height, self.wrap_t);
        let t = self.texels[(y * self.width + x) as usize];
        let lin = |v: u8| {
            if srgb { srgb_lut()[v as usize] } else { v as f32 / 255.0 }
        };
        Vec4::new(lin(t[0]), lin(t[1]), lin(t[2]), t[3] as f32 / 255.0)
    }

    /// Lookup at glTF texture coordinates (origin top-left), filtered as
    /// `self.filter` says. RGB decoded from sRGB when `srgb` (per texel,
    /// before filtering); alpha always linear.
    pub fn sample(&self, uv: Vec2, srgb: bool) -> Vec4 {
        if self.width == 0 || self.height == 0 || self.texels.is_empty() {
            return Vec4::ONE;
        }
        let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
        // Keep indices in range even for huge uv values.
        let index = |c: f32| (c.floor() as i64).clamp(-(1 << 40), 1 << 40);
        if self.filter == Filter::Nearest {
            let (x, y) = (uv.x * self.width as f32, uv.y * self.height as f32);
            return self.texel(index(x), index(y), srgb);
        }
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (xi, yi) = (index(x0), index(y0));
        let a = self.texel(xi, yi, srgb);
        let b = self.texel(xi + 1, yi, srgb);
        let c = self.texel(xi, yi + 1, srgb);
        let d = self.texel(xi + 1, yi + 1, srgb);
        a.lerp(b, fx).lerp(c.lerp(d, fx), fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_and_wrap() {
        let t = Texture {
            width: 2,
            height: 1,
            texels: vec![[0, 0, 0, 255], [255, 255, 255, 255]],
            wrap_s: WrapMode::ClampToEdge,
            wrap_t: WrapMode::ClampToEdge,
            filter: Filter::Linear,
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
            width: 4,
            height: 1,
            texels: vec![
                [0, 0, 0, 255],
                [255, 255, 255, 255],
                [0, 0, 0, 255],
                [255, 255, 255, 255],
            ],
            wrap_s: WrapMode::Repeat,
            wrap_t: WrapMode::Repeat,
            filter: Filter::Nearest,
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
}
