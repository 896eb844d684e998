//! What the image area shows, and how linear radiance becomes display
//! pixels (exposure, tone curve, sRGB). Pure functions on plain images.

use crate::palette;
use crate::settings::{DisplayConfig, ToneMap};
use photonmap::color::linear_to_srgb;
use photonmap::integrator::{Accumulation, Component};
use photonmap::{Image, Rgb, luminance};

/// The views a user can pick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    Beauty,
    Direct,
    Caustic,
    Indirect,
    Emitted,
    SpecularChain,
    /// The global photon map seen directly: its raw radiance estimate at
    /// the first diffuse hit, no final gathering (renders differently).
    GlobalMap,
    /// Caustic light left of a draggable line, the rest (global) right of it.
    Split,
    /// Caustic light tinted orange, indirect (global-map) light blue,
    /// direct light grey.
    FalseColour,
    /// Distance to the k-th nearest global photon at each pixel.
    RadiusHeat,
    /// The reference path tracer (renders differently).
    PathTracer,
}

impl View {
    pub const ALL: [View; 11] = [
        View::Beauty,
        View::Direct,
        View::Caustic,
        View::Indirect,
        View::Emitted,
        View::SpecularChain,
        View::GlobalMap,
        View::Split,
        View::FalseColour,
        View::RadiusHeat,
        View::PathTracer,
    ];

    pub fn label(self) -> &'static str {
        match self {
            View::Beauty => "Beauty",
            View::Direct => "Direct",
            View::Caustic => "Caustic",
            View::Indirect => "Indirect (final gather)",
            View::Emitted => "Emitted",
            View::SpecularChain => "Through mirrors/glass",
            View::GlobalMap => "Global map (no gather)",
            View::Split => "Caustic | global split",
            View::FalseColour => "False colour",
            View::RadiusHeat => "Radius heat map",
            View::PathTracer => "Path tracer (reference)",
        }
    }

    pub fn tooltip(self) -> &'static str {
        match self {
            View::Beauty => "The full image: all light components added up.",
            View::Direct => "Light that reaches a surface straight from a light source (sampled exactly, no photons).",
            View::Caustic => {
                "Light focused by mirrors and glass onto diffuse surfaces, estimated from the caustic photon map."
            }
            View::Indirect => "Light bounced off other diffuse surfaces, found by final gathering into the global map.",
            View::Emitted => "Light sources seen directly.",
            View::SpecularChain => "Everything seen in mirrors and through glass.",
            View::GlobalMap => {
                "Looks at the global photon map directly: its density estimate at the first surface, with no final gathering. Blotchy by nature — this is what final gathering hides."
            }
            View::Split => {
                "Caustic light left of the line, everything else (global light) right of it. Drag the line to move it."
            }
            View::FalseColour => {
                "Caustic light in orange, indirect light from the global map in blue, direct light in grey."
            }
            View::RadiusHeat => {
                "How far the k-th nearest global photon is from each visible point: blue where photons are dense, red where sparse."
            }
            View::PathTracer => "The independent reference path tracer, for comparison (no photons).",
        }
    }

    /// The image this view shows as it is: `Some(None)` for the beauty
    /// image, `Some(Some(c))` for component `c`; `None` for the views
    /// composed from several images.
    pub fn image(self) -> Option<Option<Component>> {
        match self {
            View::Beauty | View::GlobalMap | View::PathTracer => Some(None),
            View::Direct => Some(Some(Component::Direct)),
            View::Caustic => Some(Some(Component::Caustic)),
            View::Indirect => Some(Some(Component::Indirect)),
            View::Emitted => Some(Some(Component::Emitted)),
            View::SpecularChain => Some(Some(Component::SpecularChain)),
            View::Split | View::FalseColour | View::RadiusHeat => None,
        }
    }

    /// A shorter label for the quick-access buttons.
    pub fn short_label(self) -> &'static str {
        match self {
            View::GlobalMap => "Global map",
            View::PathTracer => "Reference PT",
            View::Split => "Split",
            other => other.label(),
        }
    }
}

/// Exposure and tone curve for one linear channel triple, then sRGB.
pub fn tone_map(c: Rgb, d: &DisplayConfig) -> [u8; 4] {
    let scale = d.exposure.exp2();
    let c = if c.is_finite() {
        c.max(Rgb::ZERO) * scale
    } else {
        Rgb::ZERO
    };
    let mapped = match d.tone_map {
        ToneMap::Linear => c,
        ToneMap::Reinhard => {
            let l = luminance(c);
            if l > 0.0 { c * (1.0 / (1.0 + l)) } else { c }
        }
        ToneMap::Aces => {
            // Narkowicz 2015, with the 0.6 input scale of the original fit.
            let x = c * 0.6;
            (x * (x * 2.51 + 0.03)) / (x * (x * 2.43 + 0.59) + 0.14)
        }
    };
    let q = |v: f32| (linear_to_srgb(v.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8;
    [q(mapped.x), q(mapped.y), q(mapped.z), 255]
}

/// A blue-to-red ramp for `t` in [0, 1].
fn heat(t: f32) -> [u8; 4] {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let r = (1.5 - (4.0 * t - 3.0).abs()).clamp(0.0, 1.0);
    let g = (1.5 - (4.0 * t - 2.0).abs()).clamp(0.0, 1.0);
    let b = (1.5 - (4.0 * t - 1.0).abs()).clamp(0.0, 1.0);
    [(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8, 255]
}

/// Range of a radius image (positive entries), for its legend.
pub fn radius_range(radii: &[f32]) -> Option<(f32, f32)> {
    let mut it = radii.iter().copied().filter(|r| r.is_finite() && *r > 0.0);
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), r| (lo.min(r), hi.max(r))))
}

/// Display pixels (RGBA8, row-major) for `view`. `radii` is the heat map's
/// input (one value per pixel, 0 = nothing there). `None` when the view's
/// data is not there yet (the path tracer has no components; no heat map
/// has arrived).
pub fn compose(view: View, acc: &Accumulation, radii: Option<&[f32]>, d: &DisplayConfig) -> Option<Vec<[u8; 4]>> {
    let (w, h) = acc.size;
    if let Some(c) = view.image() {
        let img = acc.image(c)?;
        return Some(img.pixels.iter().map(|&p| tone_map(p, d)).collect());
    }
    match view {
        View::Split => {
            let caustic = acc.image(Some(Component::Caustic))?;
            let beauty = acc.image(None)?;
            let split_x = (d.split.clamp(0.0, 1.0) * w as f32).round() as u32;
            Some(
                (0..w * h)
                    .map(|i| {
                        let x = i % w;
                        let i = i as usize;
                        if x < split_x {
                            tone_map(caustic.pixels[i], d)
                        } else {
                            tone_map(beauty.pixels[i] - caustic.pixels[i], d)
                        }
                    })
                    .collect(),
            )
        }
        View::FalseColour => {
            let get = |c| acc.image(Some(c));
            let (caustic, indirect, beauty) = (get(Component::Caustic)?, get(Component::Indirect)?, acc.image(None)?);
            Some(
                false_colour(&caustic, &indirect, &beauty)
                    .pixels
                    .iter()
                    .map(|&p| tone_map(p, d))
                    .collect(),
            )
        }
        View::RadiusHeat => {
            let radii = radii.filter(|r| r.len() == (w * h) as usize)?;
            let Some((lo, hi)) = radius_range(radii) else {
                return Some(vec![[0, 0, 0, 255]; radii.len()]);
            };
            let (llo, lhi) = (lo.ln(), hi.ln());
            let span = (lhi - llo).max(1e-6);
            Some(
                radii
                    .iter()
                    .map(|&r| {
                        if r > 0.0 {
                            heat((r.ln() - llo) / span)
                        } else {
                            [0, 0, 0, 255]
                        }
                    })
                    .collect(),
            )
        }
        _ => None,
    }
}

/// Caustic light orange, indirect light blue, the rest (direct, emitted,
/// through glass) grey, each by its luminance: which map lights what.
pub fn false_colour(caustic: &Image, indirect: &Image, beauty: &Image) -> Image {
    let (orange, blue) = (palette::linear(palette::CAUSTIC), palette::linear(palette::GLOBAL));
    let mut out = Image::new(beauty.width, beauty.height);
    for (i, o) in out.pixels.iter_mut().enumerate() {
        let lc = luminance(caustic.pixels[i]);
        let li = luminance(indirect.pixels[i]);
        let rest = (luminance(beauty.pixels[i]) - lc - li).max(0.0);
        *o = orange * lc + blue * li + Rgb::splat(rest);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use photonmap::integrator::{Components, PassSums};

    fn acc() -> Accumulation {
        let mut a = Accumulation::new((4, 1));
        let c = Components {
            emitted: Rgb::ZERO,
            direct: Rgb::splat(0.2),
            caustic: Rgb::splat(0.5),
            indirect: Rgb::splat(0.1),
            specular_chain: Rgb::ZERO,
        };
        a.add(&PassSums::Components(vec![c; 4]), 1);
        a
    }

    #[test]
    fn tone_map_is_monotone_and_never_fails() {
        let d = DisplayConfig::default();
        for tm in ToneMap::ALL {
            let d = DisplayConfig { tone_map: tm, ..d };
            let mut last = 0;
            for v in [0.0, 0.01, 0.1, 0.5, 1.0, 4.0, 100.0] {
                let p = tone_map(Rgb::splat(v), &d);
                assert!(p[0] >= last, "{tm:?} not monotone at {v}");
                last = p[0];
            }
            assert_eq!(tone_map(Rgb::new(f32::NAN, 1.0, f32::INFINITY), &d), [0, 0, 0, 255]);
        }
        assert_eq!(tone_map(Rgb::splat(0.5), &DisplayConfig { exposure: 1.0, ..d })[0], 255);
    }

    #[test]
    fn split_shows_caustic_left_and_the_rest_right() {
        let d = DisplayConfig {
            split: 0.5,
            ..DisplayConfig::default()
        };
        let px = compose(View::Split, &acc(), None, &d).unwrap();
        assert_eq!(px[0], tone_map(Rgb::splat(0.5), &d));
        assert_eq!(px[3], tone_map(Rgb::splat(0.3), &d));
        // The path tracer has no components: no split, no false colour.
        let pt = Accumulation::new((4, 1));
        assert!(compose(View::Split, &pt, None, &d).is_none());
        assert!(compose(View::FalseColour, &pt, None, &d).is_none());
    }

    #[test]
    fn false_colour_tints_caustics_orange() {
        let d = DisplayConfig::default();
        let px = compose(View::FalseColour, &acc(), None, &d).unwrap();
        assert!(
            px[0][0] > px[0][2],
            "caustic-dominated pixel should be orange: {:?}",
            px[0]
        );
    }

    #[test]
    fn heat_map_spans_blue_to_red() {
        let d = DisplayConfig::default();
        let a = Accumulation::new((4, 1));
        let px = compose(View::RadiusHeat, &a, Some(&[0.0, 0.01, 0.1, 1.0]), &d).unwrap();
        assert_eq!(px[0], [0, 0, 0, 255]);
        assert!(px[1][2] > px[1][0] && px[3][0] > px[3][2]);
        assert!(compose(View::RadiusHeat, &a, Some(&[1.0]), &d).is_none());
    }
}
