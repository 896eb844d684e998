//! The viewer's colours, defined once: which map is which colour in the
//! photon overlay, the probe, the split labels and the false-colour view.

use photonmap::Rgb;
use photonmap::color::srgb_to_linear;

/// The caustic map (sRGB).
pub const CAUSTIC: [u8; 3] = [255, 160, 40];
/// The global map (sRGB).
pub const GLOBAL: [u8; 3] = [90, 160, 255];
/// Error messages (sRGB).
pub const ERROR: [u8; 3] = [255, 110, 110];

/// A palette colour as linear RGB (for images composed in linear light).
pub fn linear(c: [u8; 3]) -> Rgb {
    Rgb::from_array(c.map(|v| srgb_to_linear(v as f32 / 255.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_colours_keep_their_hue_order() {
        let (c, g) = (linear(CAUSTIC), linear(GLOBAL));
        assert!(c.x > c.y && c.y > c.z, "caustic is orange: {c}");
        assert!(g.z > g.y && g.y > g.x, "global is blue: {g}");
        assert_eq!(linear([255, 255, 255]), Rgb::ONE);
    }
}
