//! `photonmap convert`: EXR ↔ PNG (linear float ↔ sRGB 8-bit with exposure).

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// Input image (.exr or .png).
    pub input: PathBuf,
    /// Output image (.exr or .png).
    pub output: PathBuf,
    /// Exposure in stops for PNG output.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
}

pub fn run(args: ConvertArgs) -> Result<()> {
    let img = photonmap::image_io::read_image(&args.input).context("reading the input")?;
    photonmap::image_io::write_image(&args.output, &img, args.exposure).context("writing the output")
}
