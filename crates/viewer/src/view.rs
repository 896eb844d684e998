//! What the image area shows, and how linear radiance becomes display
//! pixels (exposure, tone curve, sRGB). Pure functions on plain images.

use crate::display::{DisplayConfig, ToneMap};
use crate::palette;
use photonmap::color::linear_to_srgb;
use photonmap::integrator::{Accumulation, Component, PassRow};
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

/// Display pixels with their image's size.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplayImage {
    pub size: (u32, u32),
    pub pixels: Vec<[u8; 4]>,
}

/// What is on screen, composed: `shown` (the accumulation `acc`, or the
/// preview before the first pass) with the finished `rows` of the pass in
/// flight drawn over it at full size — each row as `acc`'s row with the
/// row's samples added, exactly what the whole pass will show there.
/// `None` as [`compose`]. The radius
/// heat map, which no pass row changes, is drawn as it is.
pub fn compose_shown(
    view: View,
    shown: &Accumulation,
    acc: &Accumulation,
    rows: &[PassRow],
    radii: Option<&[f32]>,
    d: &DisplayConfig,
) -> Option<DisplayImage> {
    let base = compose(view, shown, radii, d);
    if rows.is_empty() || view == View::RadiusHeat {
        return base.map(|pixels| DisplayImage {
            size: shown.size,
            pixels,
        });
    }
    let (w, h) = acc.size;
    let mut img = DisplayImage {
        size: acc.size,
        pixels: match base {
            Some(px) => resized(&px, shown.size, acc.size),
            None => vec![[0, 0, 0, 255]; w as usize * h as usize],
        },
    };
    draw_rows(view, acc, rows, d, &mut img)?;
    Some(img)
}

/// Draws finished `rows` of the pass in flight into `img` (composed at
/// `acc`'s size), each as `acc`'s row with the row's samples added: what
/// [`compose_shown`] does after its base image, and what a viewer does
/// alone for the rows that came since its last redraw. `None` when the
/// view cannot show them (a component the method does not have).
pub fn draw_rows(
    view: View,
    acc: &Accumulation,
    rows: &[PassRow],
    d: &DisplayConfig,
    img: &mut DisplayImage,
) -> Option<()> {
    let w = acc.size.0 as usize;
    if img.size != acc.size {
        return None;
    }
    for row in rows {
        let mut line = acc.row(row.y);
        if !line.add(&row.sums, row.spp) {
            continue;
        }
        let drawn = compose(view, &line, None, d)?;
        let start = row.y as usize * w;
        img.pixels[start..start + w].copy_from_slice(&drawn);
    }
    Some(())
}

/// `px` (of size `from`) at size `to`, nearest pixel.
fn resized(px: &[[u8; 4]], from: (u32, u32), to: (u32, u32)) -> Vec<[u8; 4]> {
    if from == to {
        return px.to_vec();
    }
    let pick = |i: u32, n: u32, m: u32| ((i as u64 * m as u64) / n.max(1) as u64).min(m.max(1) as u64 - 1) as usize;
    (0..to.1)
        .flat_map(|y| (0..to.0).map(move |x| (x, y)))
        .map(|(x, y)| px[pick(y, to.1, from.1) * from.0 as usize + pick(x, to.0, from.0)])
        .collect()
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

    /// A pass of `w × h` components whose pixel `i` has value `v + i`.
    fn ramp(w: u32, h: u32, v: f32) -> Vec<Components> {
        (0..w * h)
            .map(|i| Components {
                direct: Rgb::splat(0.01 * (v + i as f32)),
                caustic: Rgb::splat(0.02 * v),
                ..Components::default()
            })
            .collect()
    }

    /// A finished row of the pass in flight looks exactly as it will once
    /// the whole pass is in; the other rows are as before.
    #[test]
    fn finished_rows_show_what_the_whole_pass_will() {
        let d = DisplayConfig::default();
        let (w, h) = (6, 4);
        let mut acc = Accumulation::new((w, h));
        assert!(acc.add(&PassSums::Components(ramp(w, h, 1.0)), 2));
        let next = ramp(w, h, 7.0);
        let row = |y: u32| PassRow {
            pass: 1,
            y,
            spp: 2,
            sums: PassSums::Components(next[(y * w) as usize..((y + 1) * w) as usize].to_vec()),
        };
        let mut whole = acc.clone();
        assert!(whole.add(&PassSums::Components(next.clone()), 2));
        for view in [View::Beauty, View::Caustic, View::Split, View::FalseColour] {
            let before = compose(view, &acc, None, &d).unwrap();
            let after = compose(view, &whole, None, &d).unwrap();
            let DisplayImage { size, pixels: px } =
                compose_shown(view, &acc, &acc, &[row(2), row(0)], None, &d).unwrap();
            assert_eq!(size, (w, h));
            for y in 0..h as usize {
                let line = y * w as usize..(y + 1) * w as usize;
                let want = if y == 0 || y == 2 {
                    &after[line.clone()]
                } else {
                    &before[line.clone()]
                };
                assert_eq!(&px[line], want, "{view:?} row {y}");
            }
            // The viewer's redraw: the rows since last time drawn alone.
            let mut img = compose_shown(view, &acc, &acc, &[row(2)], None, &d).unwrap();
            draw_rows(view, &acc, &[row(0)], &d, &mut img).unwrap();
            assert_eq!(img.pixels, px, "{view:?}: two batches");
        }
    }

    /// Before the first pass the preview (smaller) is shown: with rows it
    /// is drawn at the image's size and the rows over it at theirs.
    #[test]
    fn rows_over_a_preview_draw_at_the_image_size() {
        let d = DisplayConfig::default();
        let mut preview = Accumulation::new((2, 2));
        assert!(preview.add(&PassSums::Components(ramp(2, 2, 40.0)), 1));
        let acc = Accumulation::new((4, 4));
        let sums = ramp(4, 1, 3.0);
        let row = PassRow {
            pass: 0,
            y: 3,
            spp: 1,
            sums: PassSums::Components(sums.clone()),
        };
        let DisplayImage { size, pixels: px } = compose_shown(View::Beauty, &preview, &acc, &[row], None, &d).unwrap();
        assert_eq!(size, (4, 4));
        let small = compose(View::Beauty, &preview, None, &d).unwrap();
        assert_eq!(px[0], small[0]);
        assert_eq!(px[4 + 3], small[1], "nearest preview pixel");
        assert_eq!(px[2 * 4], small[2]);
        let mut line = Accumulation::new((4, 1));
        assert!(line.add(&PassSums::Components(sums), 1));
        assert_eq!(&px[12..16], &compose(View::Beauty, &line, None, &d).unwrap()[..]);
        // No rows: the preview as it is.
        let DisplayImage { size, pixels: px } = compose_shown(View::Beauty, &preview, &acc, &[], None, &d).unwrap();
        assert_eq!((size, px), ((2, 2), small));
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
