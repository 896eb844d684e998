//! `photonmap merge`: combines renders of disjoint pass ranges into the
//! render of their union. Each input `X.exr` has a record `X.exr.json`
//! (written by `render --pass-range`, see `part`); the merged image is the
//! pass-weighted mean, which is what one run over all the passes computes
//! (each pass is an independent, equally weighted estimate). Pieces of
//! different renders, overlapping pieces and gaps are refused, naming the
//! files.

use super::part::{self, PartRecord};
use anyhow::{Context, Result, bail};
use clap::Args;
use photonmap::Image;
use photonmap::glam::DVec3;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Partial renders (EXR), each with its `.exr.json` record.
    #[arg(required = true, num_args = 1..)]
    pub inputs: Vec<PathBuf>,
    /// The whole render's pass count: the inputs must cover passes 0..N
    /// exactly [default: any contiguous range they cover].
    #[arg(long, value_name = "N")]
    pub passes: Option<u64>,
    /// Merged output (EXR, with a record of the union beside it, so merged
    /// pieces merge again).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// One input: its file and what it holds.
struct Piece<'a> {
    path: &'a Path,
    record: PartRecord,
}

fn describe(p: &Piece) -> String {
    format!(
        "{} (passes {}..{})",
        p.path.display(),
        p.record.pass_range.0,
        p.record.pass_range.1
    )
}

/// Refuses pieces of another render than the first input.
fn check_same_render(pieces: &[Piece]) -> Result<()> {
    let first = &pieces[0];
    for p in &pieces[1..] {
        if let Some(why) = first.record.difference(&p.record) {
            bail!(
                "{} is a piece of another render than {}: {why}",
                p.path.display(),
                first.path.display()
            );
        }
    }
    Ok(())
}

/// Refuses overlaps and gaps between the (sorted) pieces, and with
/// `expected` passes, anything but exactly `0..expected`. Returns the union.
fn check_coverage(pieces: &[Piece], expected: Option<u64>) -> Result<(u64, u64)> {
    for w in pieces.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if b.record.pass_range.0 < a.record.pass_range.1 {
            bail!("{} and {} overlap", describe(a), describe(b));
        }
        if b.record.pass_range.0 > a.record.pass_range.1 {
            bail!(
                "passes {}..{} are missing: no input covers them (between {} and {})",
                a.record.pass_range.1,
                b.record.pass_range.0,
                describe(a),
                describe(b)
            );
        }
    }
    let (lo, hi) = (
        pieces[0].record.pass_range.0,
        pieces[pieces.len() - 1].record.pass_range.1,
    );
    if let Some(n) = expected {
        if let Some(p) = pieces.iter().find(|p| p.record.pass_range.1 > n) {
            bail!("{} lies outside the render's passes 0..{n}", describe(p));
        }
        if lo > 0 {
            bail!(
                "passes 0..{lo} are missing: no input covers them (the first is {})",
                describe(&pieces[0])
            );
        }
        if hi < n {
            bail!(
                "passes {hi}..{n} are missing: no input covers them (the last is {})",
                describe(&pieces[pieces.len() - 1])
            );
        }
    }
    Ok((lo, hi))
}

/// The pass-weighted mean of the pieces' images.
fn weighted_mean(pieces: &[Piece]) -> Result<Image> {
    let mut sum: Option<(u32, u32, Vec<DVec3>)> = None;
    let mut total = 0u64;
    for p in pieces {
        let img = photonmap::image_io::read_image(p.path)
            .with_context(|| format!("reading the partial render {}", p.path.display()))?;
        let acc = sum.get_or_insert_with(|| (img.width, img.height, vec![DVec3::ZERO; img.pixels.len()]));
        if (acc.0, acc.1) != (img.width, img.height) {
            bail!(
                "{} is {}x{}, {} is {}x{}",
                p.path.display(),
                img.width,
                img.height,
                pieces[0].path.display(),
                acc.0,
                acc.1
            );
        }
        for (a, px) in acc.2.iter_mut().zip(&img.pixels) {
            *a += px.as_dvec3() * p.record.passes as f64;
        }
        total += p.record.passes;
    }
    let (width, height, acc) = sum.expect("at least one piece");
    Ok(Image {
        width,
        height,
        pixels: acc.iter().map(|s| (*s / total.max(1) as f64).as_vec3()).collect(),
    })
}

pub fn run(args: MergeArgs) -> Result<()> {
    if args.passes == Some(0) {
        bail!("--passes must be at least 1");
    }
    if !args.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        bail!(
            "merge output {} must be .exr (linear, and it can be merged again)",
            args.output.display()
        );
    }
    super::writable_file(&args.output, "merge output")?;
    let mut pieces = args
        .inputs
        .iter()
        .map(|path| {
            Ok(Piece {
                path,
                record: part::read_record(path)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    check_same_render(&pieces)?;
    pieces.sort_by_key(|p| p.record.pass_range);
    let (lo, hi) = check_coverage(&pieces, args.passes)?;
    let image = weighted_mean(&pieces)?;
    let record = PartRecord {
        pass_range: (lo, hi),
        passes: hi - lo,
        flags_hash: None,
        ..pieces[0].record.clone()
    };
    part::write_part(&args.output, &image, &record).context("writing the merged image")?;
    eprintln!(
        "merged {} renders, passes {lo}..{hi} -> {}",
        pieces.len(),
        args.output.display()
    );
    Ok(())
}
