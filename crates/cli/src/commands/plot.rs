//! Convergence plots: log–log relMSE against seconds, one line per method,
//! the reference's noise floor as a horizontal line. PNG via `plotters`
//! drawing into a buffer (with an embedded font, so no system fonts are
//! needed) and the `image` crate encoding it.

use anyhow::{Context, Result, anyhow};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

const FONT: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSans.ttf");

/// One line of the plot: a method's (seconds, relMSE) points.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in and known to parse; failure would only
        // mean unlabelled text, so it is not fatal.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

const COLORS: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

pub fn write_convergence_plot(path: &Path, title: &str, series: &[Series], floor: Option<f64>) -> Result<()> {
    register_font();
    let (w, h) = (900u32, 600u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let all: Vec<(f64, f64)> = series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|p| p.0 > 0.0 && p.1 > 0.0)
            .collect();
        if all.is_empty() {
            return Err(anyhow!("nothing to plot"));
        }
        let ((x0, x1), (y0, y1)) = axis_ranges(&all, floor);
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(
                (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                (y0..y1).log_scale(),
            )
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .x_desc("wall-clock seconds (all phases)")
            .y_desc("relMSE vs reference")
            .x_label_formatter(&|v| trim_number(*v))
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        for (i, s) in series.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| p.0 > 0.0 && p.1 > 0.0).collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(|e| anyhow!("{e}"))?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(|e| anyhow!("{e}"))?;
        }
        if let Some(f) = floor {
            let grey = RGBColor(90, 90, 90);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(x0, f), (x1, f)],
                    8,
                    6,
                    grey.stroke_width(2),
                ))
                .map_err(|e| anyhow!("{e}"))?
                .label("reference noise floor")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| anyhow!("plot buffer size"))?;
    img.save_with_format(path, image::ImageFormat::Png)
        .with_context(|| format!("writing plot {}", path.display()))
}

/// Log-axis ranges around the points (and the floor), with some margin.
fn axis_ranges(points: &[(f64, f64)], floor: Option<f64>) -> ((f64, f64), (f64, f64)) {
    let (x0, x1) = points
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (mut y0, mut y1) = points
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
    if let Some(f) = floor {
        y0 = y0.min(f);
        y1 = y1.max(f);
    }
    ((x0 / 1.5, x1 * 1.5), (y0 / 2.0, y1 * 2.0))
}

/// Tick values for a log axis over `[lo, hi]`: 1, 2, 3 and 5 times the
/// powers of ten inside it. plotters' own choice for a 20–900 s axis was
/// 100, 200, …, 900 alone (the first budgets unlabelled, 800 and 900
/// overprinted).
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Vec::new();
    }
    let mut ticks = Vec::new();
    let mut decade = 10f64.powf(lo.log10().floor());
    while decade <= hi {
        for m in [1.0, 2.0, 3.0, 5.0] {
            let v = m * decade;
            if (lo..=hi).contains(&v) {
                ticks.push(v);
            }
        }
        decade *= 10.0;
    }
    ticks
}

/// `0.25`, `1`, `16`: axis labels without trailing zeros.
fn trim_number(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ticks_are_one_two_three_five_per_decade_inside_the_range() {
        assert_eq!(
            log_ticks(20.0, 900.0),
            vec![20.0, 30.0, 50.0, 100.0, 200.0, 300.0, 500.0]
        );
        assert_eq!(log_ticks(0.6, 2.5), vec![1.0, 2.0]);
        assert!(log_ticks(0.0, 10.0).is_empty());
        assert!(log_ticks(5.0, 5.0).is_empty());
    }
}
