//! `photonmap compare`: the kit's error metrics, one implementation shared
//! with the tests (`photonmap::metrics`).

use anyhow::{Context, Result, bail};
use clap::Args;
use photonmap::{Image, Rgb};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The image to judge (.exr or .png).
    pub image: PathBuf,
    /// The reference image (.exr or .png), same size.
    pub reference: PathBuf,
    /// Also write a false-colour difference image (|x − ref| per channel,
    /// scaled so the 99th percentile is white).
    #[arg(long)]
    pub diff: Option<PathBuf>,
    /// Also compare the means of N×N-pixel tiles: at a few samples per
    /// pixel the per-pixel relMSE is mostly noise, the tiles' keeps a bias.
    #[arg(long, value_name = "N")]
    pub tiles: Option<u32>,
}

/// Keeps the relative mean difference finite for black references.
fn glam_floor() -> photonmap::glam::DVec3 {
    photonmap::glam::DVec3::splat(1e-12)
}

pub fn run(args: CompareArgs) -> Result<()> {
    let mut o = String::new();
    let image = photonmap::image_io::read_image(&args.image).context("reading the image")?;
    let reference = photonmap::image_io::read_image(&args.reference).context("reading the reference")?;
    if (image.width, image.height) != (reference.width, reference.height) {
        bail!(
            "{} is {}x{} but the reference {} is {}x{}",
            args.image.display(),
            image.width,
            image.height,
            args.reference.display(),
            reference.width,
            reference.height
        );
    }
    let m = photonmap::metrics::compare(&image, &reference);
    outln!(o, "relmse: {}", m.relmse);
    outln!(o, "rmse: {}", m.rmse);
    if let Some(n) = args.tiles {
        if n == 0 || n > image.width.min(image.height) {
            bail!(
                "--tiles {n}: a tile must be 1 to {} pixels wide",
                image.width.min(image.height)
            );
        }
        // Tile means are the box-filtered image.
        let t = photonmap::metrics::compare(&image.downsample(n), &reference.downsample(n));
        outln!(o, "tiles {n}x{n} relmse: {}", t.relmse);
    }
    let (a, b) = (image.mean(), reference.mean());
    outln!(o, "mean: {:.6} {:.6} {:.6}", a.x, a.y, a.z);
    outln!(o, "reference mean: {:.6} {:.6} {:.6}", b.x, b.y, b.z);
    let rel = (a - b) / b.max(glam_floor());
    outln!(
        o,
        "mean difference: {:+.3}% {:+.3}% {:+.3}%",
        100.0 * rel.x,
        100.0 * rel.y,
        100.0 * rel.z
    );
    super::emit(&o)?;
    if let Some(path) = args.diff {
        let mut diff = Image::new(image.width, image.height);
        for (d, (a, b)) in diff.pixels.iter_mut().zip(image.pixels.iter().zip(&reference.pixels)) {
            *d = (*a - *b).abs();
        }
        let mut mags: Vec<f32> = diff
            .pixels
            .iter()
            .map(|p| p.max_element())
            .filter(|v| v.is_finite())
            .collect();
        mags.sort_by(f32::total_cmp);
        let p99 = mags.get(mags.len() * 99 / 100).copied().unwrap_or(1.0).max(1e-6);
        for d in &mut diff.pixels {
            *d = (*d / p99).min(Rgb::ONE);
        }
        photonmap::image_io::write_image(&path, &diff, 0.0).context("writing the difference image")?;
        eprintln!("difference image (white = {p99:.4} or more) -> {}", path.display());
    }
    Ok(())
}
