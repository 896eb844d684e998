//! Image textures with bilinear filtering.

use crate::color::srgb_to_linear;
use glam::{Vec2, Vec4};
use std::sync::OnceLock;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrapMode {
    Repeat,
    MirroredRepeat,
    ClampToEdge,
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

    /// Bilinear lookup at glTF texture coordinates (origin top-left).
    /// RGB decoded from sRGB when `srgb`; alpha always linear.
    pub fn sample(&self, uv: Vec2, srgb: bool) -> Vec4 {
        if self.width == 0 || self.height == 0 || self.texels.is_empty() {
            return Vec4::ONE;
        }
        let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        // Keep indices in range even for huge uv values.
        let (xi, yi) = (
            (x0 as i64).clamp(-(1 << 40), 1 << 40),
            (y0 as i64).clamp(-(1 << 40), 1 << 40),
        );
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
}
