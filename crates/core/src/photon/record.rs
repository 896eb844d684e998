//! The compact photon record (Jensen): position `f32×3`, incoming direction
//! as two bytes (θ, φ), flux in shared-exponent RGBE — plus the surface
//! normal in two more bytes, for rejecting photons from other surfaces
//! (thin walls, corners), and two bytes of the emission density the path
//! was sampled with (for the MIS weights of `--method ptc`): 22 bytes. In
//! a built map the position lives in the kd-tree and the rest (10 bytes) in
//! [`PhotonPayload`].

use crate::Rgb;
use crate::codec::{decode_density, decode_direction, decode_rgbe, encode_density, encode_direction, encode_rgbe};
use glam::Vec3;

/// A photon as traced (before the map is built): 22 bytes, 24 aligned.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Photon {
    pub position: [f32; 3],
    pub payload: PhotonPayload,
}

/// Everything but the position: 10 bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(C)]
pub struct PhotonPayload {
    pub flux: [u8; 4],
    /// Direction towards where the photon came from (unit, quantised).
    pub wi: [u8; 2],
    /// Surface normal on the side the photon arrived from (quantised).
    pub normal: [u8; 2],
    /// [`encode_density`] of the photon's emission density per projected
    /// area, `p(x₀) p(ω₀) / cos θ₀` (0 = not recorded, ∞ = a delta light).
    pub density: [u8; 2],
}

impl Photon {
    pub fn new(position: Vec3, wi: Vec3, normal: Vec3, flux: Rgb) -> Photon {
        Photon::with_normal_code(position, wi, encode_direction(normal), flux)
    }

    /// [`Photon::new`] with the normal already encoded
    /// ([`crate::Scene::encoded_normal`]).
    pub fn with_normal_code(position: Vec3, wi: Vec3, normal: [u8; 2], flux: Rgb) -> Photon {
        Photon {
            position: position.to_array(),
            payload: PhotonPayload {
                flux: encode_rgbe(flux),
                wi: encode_direction(wi),
                normal,
                density: [0; 2],
            },
        }
    }

    /// The photon with its path's emission density recorded.
    pub fn with_emission_density(mut self, density: f32) -> Photon {
        self.payload.density = encode_density(density);
        self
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

    /// The emission density per projected area the photon was sampled with.
    pub fn emission_density(&self) -> f32 {
        decode_density(self.density)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn record_is_twenty_two_bytes_and_two_of_alignment() {
        assert_eq!(std::mem::size_of::<Photon>(), 24);
        assert_eq!(std::mem::size_of::<PhotonPayload>(), 10);
    }
}
