//! What only changes how the image is displayed (a change redraws, never
//! restarts the render): exposure, the tone curve, the split line, the
//! photon overlay and the probe.

/// How the accumulated image is turned into display pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ToneMap {
    /// Clamp after exposure.
    Linear,
    /// Reinhard's `x / (1 + x)` on luminance.
    Reinhard,
    /// Narkowicz's fit of the ACES filmic curve.
    Aces,
}

impl ToneMap {
    pub const ALL: [ToneMap; 3] = [ToneMap::Linear, ToneMap::Reinhard, ToneMap::Aces];

    pub fn label(self) -> &'static str {
        match self {
            ToneMap::Linear => "Linear (clamp)",
            ToneMap::Reinhard => "Reinhard",
            ToneMap::Aces => "ACES filmic",
        }
    }
}

/// Settings that only change how the image is displayed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisplayConfig {
    /// Exposure in stops.
    pub exposure: f32,
    pub tone_map: ToneMap,
    /// Position of the split line as a fraction of the image width.
    pub split: f32,
    pub show_photons: bool,
    /// Most photons drawn per map.
    pub photon_points: usize,
    pub photons_by_flux: bool,
    pub probe: bool,
}

impl Default for DisplayConfig {
    fn default() -> Self {
        DisplayConfig {
            exposure: 0.0,
            tone_map: ToneMap::Linear,
            split: 0.5,
            show_photons: false,
            photon_points: 5000,
            photons_by_flux: false,
            probe: false,
        }
    }
}
