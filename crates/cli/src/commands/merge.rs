//! `photonmap merge`: combines renders of disjoint pass ranges into the
//! render of their union. Each input `X.exr` has a sidecar `X.exr.json`
//! (written by `render --pass-range`) with its pass count; the merged image
//! is the pass-weighted mean, which is what one run over all the passes
//! computes (each pass is an independent, equally weighted estimate).

use anyhow::{Context, Result, bail};
use clap::Args;
use photonmap::Image;
use photonmap::glam::DVec3;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Partial renders (EXR), each with its `.exr.json` sidecar.
    #[arg(required = true, num_args = 1..)]
    pub inputs: Vec<PathBuf>,
    /// Merged output (EXR; a sidecar with the total pass count is written beside it).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// The sidecar of a partial render.
pub fn sidecar_path(image: &Path) -> PathBuf {
    let mut s = image.as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

/// Writes `{"passes": n, "pass_range": [a, b], "seed": s}` beside `image`.
pub fn write_sidecar(image: &Path, passes: u64, range: (u64, u64), seed: u64) -> Result<()> {
    let v = serde_json::json!({ "passes": passes, "pass_range": [range.0, range.1], "seed": seed });
    let p = sidecar_path(image);
    std::fs::write(&p, serde_json::to_string_pretty(&v)?).with_context(|| format!("writing {}", p.display()))
}

fn read_sidecar(image: &Path) -> Result<(u64, (u64, u64), u64)> {
    let p = sidecar_path(image);
    let text = std::fs::read_to_string(&p).with_context(|| {
        format!(
            "{}: no pass-count sidecar {} (render with --pass-range)",
            image.display(),
            p.display()
        )
    })?;
    let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))?;
    let passes = v["passes"]
        .as_u64()
        .with_context(|| format!("{}: no \"passes\"", p.display()))?;
    let r = &v["pass_range"];
    let range = (r[0].as_u64().unwrap_or(0), r[1].as_u64().unwrap_or(passes));
    Ok((passes, range, v["seed"].as_u64().unwrap_or(0)))
}

pub fn run(args: MergeArgs) -> Result<()> {
    let mut sum: Option<(u32, u32, Vec<DVec3>)> = None;
    let mut total = 0u64;
    let mut ranges = Vec::new();
    let mut seed = None;
    for input in &args.inputs {
        let (passes, range, s) = read_sidecar(input)?;
        if seed.is_some_and(|x| x != s) {
            bail!(
                "{}: rendered with seed {s}, the others with {}",
                input.display(),
                seed.unwrap_or(0)
            );
        }
        seed = Some(s);
        let img = photonmap::image_io::read_image(input).context("reading a partial render")?;
        let acc = sum.get_or_insert_with(|| (img.width, img.height, vec![DVec3::ZERO; img.pixels.len()]));
        if (acc.0, acc.1) != (img.width, img.height) {
            bail!(
                "{} is {}x{}, the first input is {}x{}",
                input.display(),
                img.width,
                img.height,
                acc.0,
                acc.1
            );
        }
        for (a, p) in acc.2.iter_mut().zip(&img.pixels) {
            *a += p.as_dvec3() * passes as f64;
        }
        total += passes;
        ranges.push(range);
    }
    ranges.sort();
    for w in ranges.windows(2) {
        if w[1].0 < w[0].1 {
            bail!("pass ranges {}..{} and {}..{} overlap", w[0].0, w[0].1, w[1].0, w[1].1);
        }
    }
    let (w, h, acc) = sum.expect("clap requires at least one input");
    let image = Image {
        width: w,
        height: h,
        pixels: acc.iter().map(|s| (*s / total.max(1) as f64).as_vec3()).collect(),
    };
    photonmap::image_io::write_image(&args.output, &image, 0.0).context("writing the merged image")?;
    let lo = ranges.first().map_or(0, |r| r.0);
    let hi = ranges.last().map_or(0, |r| r.1);
    write_sidecar(&args.output, total, (lo, hi), seed.unwrap_or(0))?;
    eprintln!(
        "merged {} renders, {total} passes -> {}",
        args.inputs.len(),
        args.output.display()
    );
    Ok(())
}
