//! `photonmap`: render scenes, compare images, describe scenes.

/// `writeln!` into a `String` (cannot fail).
macro_rules! outln {
    ($dst:expr, $($arg:tt)*) => {{
        let _ = writeln!($dst, $($arg)*);
    }};
}

mod commands;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

/// A physically based renderer built on photon mapping: progressive photon
/// mapping with caustic and global maps and final gathering (`--method pm`),
/// a reference path tracer (`--method pt`), path tracing with the caustic
/// map (`--method ptc`), and vertex connection and merging, every technique
/// MIS-weighted (`--method vcm`, the default). Scenes are glTF 2.0.
///
/// With no command, renders the embedded default scene for 10 s.
#[derive(Parser, Debug)]
#[command(name = "photonmap", version)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a glTF scene (or the embedded default scene) to EXR or PNG.
    Render(commands::render::RenderArgs),
    /// Compare an image with a reference: prints relMSE and RMSE.
    Compare(commands::compare::CompareArgs),
    /// Error against time: render each budget from scratch and compare with a reference.
    Bench(commands::bench::BenchArgs),
    /// Convert between EXR (linear) and PNG (sRGB, with --exposure).
    Convert(commands::convert::ConvertArgs),
    /// Merge renders of disjoint pass ranges (`render --pass-range`) into one.
    Merge(commands::merge::MergeArgs),
    /// Describe a scene: triangles, materials, lights, bounds, what it contains.
    Info(commands::info::InfoArgs),
    /// Render on a Slurm cluster: pass ranges as a job array, merged by a
    /// dependent job (docs/cluster.md); `--kubernetes` writes Kubernetes Jobs.
    Slurm(commands::slurm::SlurmArgs),
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    // The matches too: `slurm` passes the render flags on as they were typed.
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let result = match cli.command {
        Some(Command::Render(a)) => commands::render::run(a),
        Some(Command::Compare(a)) => commands::compare::run(a),
        Some(Command::Info(a)) => commands::info::run(a),
        Some(Command::Bench(a)) => commands::bench::run(a),
        Some(Command::Merge(a)) => commands::merge::run(a),
        Some(Command::Convert(a)) => commands::convert::run(a),
        Some(Command::Slurm(a)) => {
            let m = matches.subcommand_matches("slurm").expect("parsed as slurm");
            commands::slurm::run(a, m)
        }
        None => commands::render::run_default(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
