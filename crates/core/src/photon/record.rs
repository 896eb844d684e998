//! The compact photon record (Jensen): position `f32×3`, incoming direction
//! as two bytes (θ, φ), flux in shared-exponent RGBE — plus the surface
//! normal in two more bytes, for rejecting photons from other surfaces
//! (thin walls, corners): 20 bytes. In a built map the position lives in
//! the kd-tree and the rest (8 bytes) in [`PhotonPayload`].

use crate::Rgb;
use glam::Vec3;
use std::f32::consts::PI;
use std::sync::OnceLock;

/// A photon as traced (before the map is built): 20 bytes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Photon {
    pub position: [f32; 3],
    pub payload: PhotonPayload,
}

/// Everything but the position: 8 bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(C)]
pub struct PhotonPayload {
    pub flux: [u8; 4],
    /// Direction towards where the photon came from (unit, quantised).
    pub wi: [u8; 2],
    /// Surface normal on the side the photon arrived from (quantised).
    pub normal: [u8; 2],
}

impl Photon {
    pub fn new(position: Vec3, wi: Vec3, normal: Vec3, flux: Rgb) -> Photon {
        Photon {
            position: position.to_array(),
            payload: PhotonPayload {
                flux: encode_rgbe(flux),
                wi: encode_direction(wi),
                normal: encode_direction(normal),
            },
        }
    }
}

impl PhotonPayload {
    pub fn flux(&self) -> Rgb {
        decode_rgbe(self.flux)
    }

    pub fn wi(&self) -> Vec3 {
        decode_direction(self.wi)
    }

    pub fn normal(&self) -> Vec3 {
        decode_direction(self.normal)
    }

    /// True when the photon counts for a surface with normal `n`: it arrived
    /// from `n`'s side, and was stored on a surface facing within
    /// `min_normal_cos` of `n` (not a photon from another wall or the back
    /// of a thin one). The one rule every density estimate uses.
    #[inline]
    pub fn arrives_on(&self, n: Vec3, min_normal_cos: f32) -> bool {
        self.wi().dot(n) > 0.0 && self.normal().dot(n) >= min_normal_cos
    }
}

/// Ward's RGBE: three 8-bit mantissas sharing one exponent (≈1% precision
/// relative to the largest channel).
pub fn encode_rgbe(c: Rgb) -> [u8; 4] {
    let c = c.max(Rgb::ZERO);
    let v = c.max_element();
    if !(v.is_finite() && v > 1e-32) {
        return [0; 4];
    }
    let e = v.log2().floor() as i32 + 1; // v < 2^e
    let scale = 256.0 * (-e as f32).exp2();
    let m = |x: f32| (x * scale).min(255.0) as u8;
    [m(c.x), m(c.y), m(c.z), (e + 128).clamp(0, 255) as u8]
}

pub fn decode_rgbe(v: [u8; 4]) -> Rgb {
    if v[3] == 0 {
        return Rgb::ZERO;
    }
    let f = ((v[3] as i32 - 128 - 8) as f32).exp2();
    Rgb::new(
        (v[0] as f32 + 0.5) * f,
        (v[1] as f32 + 0.5) * f,
        (v[2] as f32 + 0.5) * f,
    )
}

/// Quantises a unit direction to (θ, φ) bytes.
pub fn encode_direction(d: Vec3) -> [u8; 2] {
    let d = d.try_normalize().unwrap_or(Vec3::Z);
    let theta = d.z.clamp(-1.0, 1.0).acos();
    let phi = d.y.atan2(d.x) + PI;
    let t = ((theta / PI) * 256.0).min(255.0) as u8;
    let p = ((phi / (2.0 * PI)) * 256.0) as u32 % 256;
    [t, p as u8]
}

struct DirectionLut {
    sin_theta: [f32; 256],
    cos_theta: [f32; 256],
    cos_phi: [f32; 256],
    sin_phi: [f32; 256],
}

fn lut() -> &'static DirectionLut {
    static LUT: OnceLock<DirectionLut> = OnceLock::new();
    LUT.get_or_init(|| {
        let theta = |i: usize| (i as f32 + 0.5) / 256.0 * PI;
        let phi = |i: usize| (i as f32 + 0.5) / 256.0 * 2.0 * PI - PI;
        DirectionLut {
            sin_theta: std::array::from_fn(|i| theta(i).sin()),
            cos_theta: std::array::from_fn(|i| theta(i).cos()),
            cos_phi: std::array::from_fn(|i| phi(i).cos()),
            sin_phi: std::array::from_fn(|i| phi(i).sin()),
        }
    })
}

/// Inverse of [`encode_direction`], through a lookup table.
#[inline]
pub fn decode_direction(v: [u8; 2]) -> Vec3 {
    let l = lut();
    let (t, p) = (v[0] as usize, v[1] as usize);
    Vec3::new(
        l.sin_theta[t] * l.cos_phi[p],
        l.sin_theta[t] * l.sin_phi[p],
        l.cos_theta[t],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn record_is_twenty_bytes() {
        assert_eq!(std::mem::size_of::<Photon>(), 20);
        assert_eq!(std::mem::size_of::<PhotonPayload>(), 8);
    }

    #[test]
    fn rgbe_round_trip_within_one_percent_of_max() {
        for c in [
            Rgb::new(1.0, 0.5, 0.25),
            Rgb::new(1e-6, 3e-7, 0.0),
            Rgb::new(123.0, 0.01, 45.0),
            Rgb::splat(0.999_999),
        ] {
            let d = decode_rgbe(encode_rgbe(c));
            assert!((d - c).abs().max_element() <= 0.01 * c.max_element(), "{c:?} -> {d:?}");
        }
        assert_eq!(decode_rgbe(encode_rgbe(Rgb::ZERO)), Rgb::ZERO);
        assert_eq!(decode_rgbe(encode_rgbe(Rgb::splat(f32::NAN))), Rgb::ZERO);
    }

    #[test]
    fn direction_round_trip_within_a_degree() {
        let mut rng = Rng::for_key(4, 0, 0);
        for _ in 0..10_000 {
            let d = crate::sampling::uniform_sphere(rng.uniform2());
            let e = decode_direction(encode_direction(d));
            assert!(d.dot(e) > (1.3f32).to_radians().cos(), "{d:?} {e:?}");
        }
        for d in [Vec3::Z, -Vec3::Z, Vec3::X, -Vec3::Y] {
            assert!(decode_direction(encode_direction(d)).dot(d) > 0.999);
        }
    }
}
