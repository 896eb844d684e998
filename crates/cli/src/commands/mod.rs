//! One module per subcommand.

pub mod bench;
pub mod compare;
pub mod convert;
pub mod info;
pub mod job_scripts;
pub mod merge;
pub mod part;
pub mod plot;
pub mod render;
pub mod slurm;

use anyhow::{Context, Result, bail};
use photonmap::Scene;
use photonmap::scene::{EnvironmentChoice, Sky};
use std::path::{Path, PathBuf};

/// How `render`, `bench` and `info` read the scene and light it from afar.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct EnvArgs {
    /// Refuse a file with a missing or unreadable texture [default: render
    /// it with a placeholder in the texture's place, and a warning naming
    /// the image and the material].
    #[arg(long)]
    pub strict: bool,
    /// Environment light: an equirectangular map (.hdr or .exr, linear
    /// radiance; Mitsuba 3's `envmap` mapping, row 0 straight up, its
    /// left edge at −Z), `sky` (a built-in sun and sky: Preetham's clear
    /// sky, turbidity 3, and the sun as a directional light, together as
    /// bright on a horizontal surface as the white default), or `none`
    /// [default: a uniform white environment for a file without lights,
    /// else none].
    #[arg(long, value_name = "FILE|sky|none")]
    pub env: Option<PathBuf>,
    /// `--env sky`: the sun's elevation above the horizon, degrees.
    #[arg(long, default_value_t = Sky::default().sun_elevation_deg, value_name = "DEG", allow_negative_numbers = true)]
    pub sun_elevation: f32,
    /// `--env sky`: the sun's azimuth about +Y, degrees from +Z towards +X
    /// (0: behind a camera that looks down −Z).
    #[arg(long, default_value_t = Sky::default().sun_azimuth_deg, value_name = "DEG", allow_negative_numbers = true)]
    pub sun_azimuth: f32,
    /// Multiplies the environment map's radiance.
    #[arg(long, default_value_t = 1.0)]
    pub env_strength: f32,
    /// Turns the environment map about +Y by this many degrees
    /// (counter-clockwise seen from above).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub env_rotate: f32,
}

impl EnvArgs {
    pub fn choice(&self) -> EnvironmentChoice {
        match &self.env {
            None => EnvironmentChoice::Automatic,
            Some(p) if p.as_os_str() == "none" => EnvironmentChoice::Off,
            Some(p) if p.as_os_str() == "sky" => EnvironmentChoice::Sky(Sky {
                sun_elevation_deg: self.sun_elevation,
                sun_azimuth_deg: self.sun_azimuth,
                ..Default::default()
            }),
            Some(p) => EnvironmentChoice::Map {
                path: p.clone(),
                strength: self.env_strength,
                rotation_deg: self.env_rotate,
            },
        }
    }
}

/// Refuses an output file that could not be written, before any work is
/// spent on it: its folder must exist and take a new file, and it must
/// not be a folder itself. `what` names the output in the message.
pub fn writable_file(path: &Path, what: &str) -> Result<()> {
    if path.is_dir() {
        bail!("{what} {}: is a folder, not a file", path.display());
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if dir.exists() && !dir.is_dir() {
        bail!("{what} {}: {} is not a folder", path.display(), dir.display());
    }
    if !dir.is_dir() {
        bail!("{what} {}: the folder {} does not exist", path.display(), dir.display());
    }
    takes_new_files(dir).with_context(|| format!("{what} {}: its folder is not writable", path.display()))
}

/// Creates `dir` if needed and checks that it takes new files.
pub fn writable_folder(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("output folder {} cannot be created", dir.display()))?;
    takes_new_files(dir).with_context(|| format!("output folder {} is not writable", dir.display()))
}

/// Writes and removes a probe file in `dir`.
fn takes_new_files(dir: &Path) -> std::io::Result<()> {
    let probe = dir.join(format!(".photonmap-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"")?;
    std::fs::remove_file(&probe).ok();
    Ok(())
}

/// Loads `path`, or the embedded default scene when `None`, lit as `env`
/// says; prints the loader's warnings to stderr.
pub fn load_scene(path: Option<&Path>, env: &EnvArgs) -> Result<Scene> {
    let start = std::time::Instant::now();
    let mut desc = match path {
        Some(p) => photonmap::scene::load_gltf(p).with_context(|| format!("loading scene {}", p.display()))?,
        None => photonmap::scene::default_scene::description(),
    };
    if env.strict && !desc.missing_textures.is_empty() {
        let label = path.map_or("default scene".into(), |p| p.display().to_string());
        bail!("{label} (--strict): {}", desc.missing_textures.join("; "));
    }
    photonmap::scene::light_scene(&mut desc, &env.choice())?;
    let loaded = start.elapsed();
    let scene = Scene::build(desc);
    let built = start.elapsed() - loaded;
    // Big scenes take seconds before the first pass: say where they went.
    if (loaded + built).as_secs_f64() > 0.25 {
        eprintln!(
            "loaded {} triangles in {:.2} s, built the BVH and light sampler in {:.2} s",
            scene.stats.triangles,
            loaded.as_secs_f64(),
            built.as_secs_f64()
        );
    }
    for w in &scene.warnings {
        eprintln!(
            "warning: {}: {w}",
            path.map_or("default scene".into(), |p| p.display().to_string())
        );
    }
    Ok(scene)
}

/// Writes `text` to stdout. A closed pipe (`photonmap info x | head`) is
/// not an error: the reader has what it wanted.
pub fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r.context("writing to stdout"),
    }
}
