//! `photonmap render`.

use super::part::{self, PartRecord};
use anyhow::{Context, Result, bail};
use clap::{Args, Parser, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use photonmap::integrator::{PathTracerSettings, Preset, ProgressiveRender, time_budget};
use photonmap::scene::Camera;
use photonmap::{Budget, Method, RenderControl, RenderOutput, RenderSettings, Scene};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Set by Ctrl-C: the render stops after its current pass and what was
/// accumulated is written.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

fn install_interrupt_handler() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if let Err(e) = ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, Ordering::SeqCst) {
                // A second Ctrl-C: leave at once.
                std::process::exit(130);
            }
            eprintln!("\ninterrupted: finishing up and writing what was rendered (Ctrl-C again to quit now)");
        }) {
            log::warn!("Ctrl-C will not stop renders cleanly: {e}");
        }
    });
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Reference path tracer (next-event estimation + MIS).
    Pt,
    /// Progressive photon mapping: direct light, caustic map, final gathering.
    Pm,
    /// The default: path tracing with a progressive caustic map, caustic
    /// photons MIS-weighted against the path tracer's own caustic paths
    /// (docs/estimators.md).
    Ptc,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Method {
        match m {
            MethodArg::Pt => Method::PathTracer,
            MethodArg::Pm => Method::PhotonMapper,
            MethodArg::Ptc => Method::Hybrid,
        }
    }
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    /// Short passes for a quick look: a quarter of the photons per pass, half the gather rays.
    Preview,
    /// The budgets measured best per second of error (the default).
    Final,
}

#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// glTF 2.0 scene (.gltf or .glb). Omit to render the embedded default scene.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub env: super::EnvArgs,
    /// Rendering method.
    #[arg(long, value_enum, default_value_t = MethodArg::Ptc)]
    pub method: MethodArg,
    /// Defaults for photons per pass and gather rays (flags below override them).
    #[arg(long, value_enum, default_value_t = PresetArg::Final)]
    pub preset: PresetArg,
    /// Samples per pixel [default: 64 when --time is not given].
    #[arg(long, conflicts_with = "time")]
    pub spp: Option<u64>,
    /// Render for this many seconds of wall time instead of a fixed spp.
    #[arg(long)]
    pub time: Option<f64>,
    /// Image width in pixels [default: the scene's, else 640].
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels [default: the scene's, else 480].
    #[arg(long)]
    pub height: Option<u32>,
    /// Random seed: the same seed gives the same image on any thread count.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Exposure in stops applied to PNG output (EXR stays linear).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// Most scattering events per path (pt) or per photon path (pm)
    /// [default: 63 for pt, 64 for pm photons].
    #[arg(long)]
    pub max_bounces: Option<u32>,
    /// Russian roulette starts after this many scattering events.
    #[arg(long, default_value_t = PathTracerSettings::default().rr_start)]
    pub rr_start: u32,
    /// pm: photons the automatic global radius aims to gather [default: 60].
    #[arg(long)]
    pub k_global: Option<usize>,
    /// pm: photons the automatic caustic radius aims to gather [default: 40].
    #[arg(long)]
    pub k_caustic: Option<usize>,
    /// Render through the file's camera of this name [default: its first] (`info` lists them).
    #[arg(long, value_name = "NAME", conflicts_with = "look_from")]
    pub camera: Option<String>,
    /// Camera position X,Y,Z, replacing the scene's camera (with --look-at).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, requires = "look_at")]
    pub look_from: Option<[f32; 3]>,
    /// Point the replacement camera looks at, X,Y,Z (with --look-from).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, requires = "look_from")]
    pub look_at: Option<[f32; 3]>,
    /// Vertical field of view in degrees [default: the scene camera's].
    #[arg(long)]
    pub fov: Option<f32>,
    /// pm: number of progressive passes (instead of --spp/--time).
    #[arg(long, conflicts_with_all = ["spp", "time"])]
    pub passes: Option<u64>,
    /// pm: global-map photon paths per pass [default: from the scene, see `info`].
    #[arg(long)]
    pub global_photons: Option<u64>,
    /// pm: caustic-map photon paths per pass [default: from the scene; 0 without specular surfaces].
    #[arg(long)]
    pub caustic_photons: Option<u64>,
    /// pm: final-gather rays per camera sample.
    #[arg(long)]
    pub gather_rays: Option<u32>,
    /// pm: first-pass gather lookup radius in scene units [default: auto from photon density].
    #[arg(long)]
    pub global_radius: Option<f32>,
    /// pm: first-pass caustic lookup radius in scene units [default: auto].
    #[arg(long)]
    pub caustic_radius: Option<f32>,
    /// pm: radius shrink rate α of progressive photon mapping, in (0, 1).
    #[arg(long)]
    pub alpha: Option<f32>,
    /// Render only passes START..END (END exclusive) with their seeds and
    /// radii (the path tracer's passes are its samples), and write a record
    /// of what was rendered beside the output (OUT.exr.json) for `photonmap merge`.
    #[arg(long, value_name = "START..END", conflicts_with_all = ["spp", "time", "passes"], value_parser = parse_range)]
    pub pass_range: Option<(u64, u64)>,
    /// With --pass-range: do nothing when the output already holds this very
    /// piece (its record matches the scene's files and every setting), as a
    /// re-submitted cluster job does for the pieces that finished; with the
    /// same flags that wrote it, decided before the scene is loaded.
    #[arg(long, requires = "pass_range")]
    pub skip_existing: bool,
    /// pm: glossy surfaces with roughness below this are followed like
    /// mirrors (no photons stored, no density estimate); rougher ones count as diffuse.
    #[arg(long)]
    pub glossy_threshold: Option<f32>,
    /// pm: precompute irradiance at every N-th global photon for final
    /// gathering (Christensen); 0 = full radiance estimate per gather ray.
    #[arg(long)]
    pub irradiance_stride: Option<u32>,
    /// pm: also write the components (emitted, direct, caustic, indirect, specular_chain) as EXR into DIR.
    #[arg(long, value_name = "DIR")]
    pub aov: Option<PathBuf>,
    /// Output image: .exr (linear float) or .png (sRGB, 8 bit).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// `photonmap` with no subcommand: a 10-second photon-mapped preview of the default scene.
pub fn run_default() -> Result<()> {
    let args = RenderArgsParser::parse_from([
        "render",
        "--method",
        "pm",
        "--preset",
        "preview",
        "--time",
        "10",
        "-o",
        "photonmap-default.png",
    ])
    .args;
    eprintln!(
        "No command given: rendering the embedded default scene with the photon mapper for 10 s to {} (see `photonmap --help`).",
        args.output.display()
    );
    run(args)
}

/// Parses `render`'s flags alone (for [`run_default`]).
#[derive(Parser)]
struct RenderArgsParser {
    #[command(flatten)]
    args: RenderArgs,
}

fn check_output_path(p: &Path) -> Result<()> {
    match p
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("exr" | "png") => Ok(()),
        _ => bail!("output {}: unsupported image format (use .exr or .png)", p.display()),
    }
}

fn parse_vec3(s: &str) -> Result<[f32; 3], String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("expected X,Y,Z numbers, got {s:?}"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([x, y, z]),
        _ => Err(format!("expected three finite numbers X,Y,Z, got {s:?}")),
    }
}

fn parse_range(s: &str) -> Result<(u64, u64), String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("expected START..END, got {s:?}"))?;
    let a: u64 = a.trim().parse().map_err(|_| format!("bad start in {s:?}"))?;
    let b: u64 = b.trim().parse().map_err(|_| format!("bad end in {s:?}"))?;
    if b <= a {
        return Err(format!("empty pass range {s:?} (END must be greater than START)"));
    }
    Ok((a, b))
}

/// Flags that only make sense together.
fn check_flag_combinations(a: &RenderArgs) -> Result<()> {
    check_output_path(&a.output)?;
    if a.method == MethodArg::Pt && a.aov.is_some() {
        bail!("--aov needs --method pm or ptc");
    }
    if a.pass_range.is_some() && !a.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        bail!("--pass-range output must be .exr (merge needs linear values)");
    }
    if let Some(f) = a.fov
        && !(f > 0.0 && f < 180.0)
    {
        bail!("--fov must be between 0 and 180 degrees");
    }
    Ok(())
}

fn budget(a: &RenderArgs) -> Result<Budget> {
    let range_passes = a.pass_range.map(|(s, e)| e - s);
    Ok(match (range_passes.or(a.passes).or(a.spp), a.time) {
        (_, Some(t)) => time_budget(t).map_err(|e| anyhow::anyhow!("--time: {e}"))?,
        (Some(n), _) => Budget::Samples(n),
        (None, None) => Budget::Samples(64),
    })
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("render-{i}"));
    if let Some(t) = threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        builder = builder.num_threads(t);
    }
    builder.build().context("starting worker threads")
}

/// The scene's camera, or the one `--look-from/--look-at/--fov` describe.
fn camera(scene: &Scene, a: &RenderArgs) -> Result<Camera> {
    let base = match &a.camera {
        None => scene.camera,
        Some(name) => named_camera(scene, name)?,
    };
    let fov = a.fov.map_or(base.yfov, f32::to_radians);
    Ok(match (a.look_from, a.look_at) {
        (Some(from), Some(at)) => {
            if from == at {
                bail!("--look-from and --look-at must be different points");
            }
            Camera::look_at(from.into(), at.into(), photonmap::glam::Vec3::Y, fov)
        }
        _ => Camera { yfov: fov, ..base },
    })
}

/// The file's camera called `name`.
pub fn named_camera(scene: &Scene, name: &str) -> Result<Camera> {
    match scene.cameras.iter().find(|(n, _)| n == name) {
        Some((_, c)) => Ok(*c),
        None => {
            let names: Vec<&str> = scene.cameras.iter().map(|(n, _)| n.as_str()).collect();
            bail!("--camera {name:?}: the scene has no such camera (it has {names:?})")
        }
    }
}

/// The render settings the flags describe: the preset, then each flag given.
fn render_settings(scene: &Scene, a: &RenderArgs) -> Result<RenderSettings> {
    let preset = match a.preset {
        PresetArg::Preview => Preset::Preview,
        PresetArg::Final => Preset::Final,
    };
    let s = RenderSettings::preset(scene, a.method.into(), preset);
    let size = (a.width.unwrap_or(s.width), a.height.unwrap_or(s.height));
    let mut s = s.with_size(scene, size);
    s.seed = a.seed;
    s.budget = budget(a)?;
    s.path_tracer.max_bounces = a.max_bounces.unwrap_or(s.path_tracer.max_bounces);
    s.path_tracer.rr_start = a.rr_start;
    let pm = &mut s.photon_mapper;
    let or = |flag: Option<u64>, default: u64| flag.unwrap_or(default);
    pm.photons.global_photons = or(a.global_photons, pm.photons.global_photons);
    pm.photons.caustic_photons = or(a.caustic_photons, pm.photons.caustic_photons);
    pm.photons.max_bounces = a.max_bounces.unwrap_or(pm.photons.max_bounces);
    pm.gather_rays = a.gather_rays.unwrap_or(pm.gather_rays);
    pm.global_radius = a.global_radius.or(pm.global_radius);
    pm.caustic_radius = a.caustic_radius.or(pm.caustic_radius);
    pm.alpha = a.alpha.unwrap_or(pm.alpha);
    pm.glossy_threshold = a.glossy_threshold.unwrap_or(pm.glossy_threshold);
    pm.irradiance_stride = a.irradiance_stride.unwrap_or(pm.irradiance_stride);
    pm.k_global = a.k_global.unwrap_or(pm.k_global);
    pm.k_caustic = a.k_caustic.unwrap_or(pm.k_caustic);
    if let Some((start, _)) = a.pass_range {
        s.first_pass = u32::try_from(start).context("--pass-range start is too large")?;
    }
    Ok(s)
}

fn progress_bar(budget: Budget, pixels: u64) -> ProgressBar {
    let (len, template) = match budget {
        Budget::Samples(n) => (n * pixels, "{spinner} rendering [{bar:40}] {percent}% eta {eta}"),
        Budget::Time(t) => (
            t.as_millis() as u64,
            "{spinner} rendering [{bar:40}] {elapsed} of the time budget",
        ),
        Budget::Unlimited => (0, "{spinner} rendering {elapsed} (Ctrl-C to stop)"),
    };
    ProgressBar::new(len)
        .with_style(ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()))
}

/// Runs the render on `pool` while this thread shows progress and turns
/// Ctrl-C into a cancel.
fn render_with_progress(pool: &rayon::ThreadPool, render: ProgressiveRender<'_>) -> Result<RenderOutput> {
    let s = render.settings();
    let bar = progress_bar(s.budget, s.width as u64 * s.height as u64);
    let budget = s.budget;
    let control = RenderControl::default();
    install_interrupt_handler();
    let output = std::thread::scope(|scope| {
        let worker = scope.spawn(|| pool.install(|| render.run(&control)));
        let start = std::time::Instant::now();
        while !worker.is_finished() {
            if INTERRUPTED.load(Ordering::SeqCst) {
                control.cancel.store(true, Ordering::SeqCst);
            }
            bar.set_position(match budget {
                Budget::Time(t) => start.elapsed().min(t).as_millis() as u64,
                _ => control.samples_done.load(Ordering::Relaxed),
            });
            std::thread::sleep(Duration::from_millis(100));
        }
        worker.join()
    })
    .map_err(|_| anyhow::anyhow!("the renderer crashed (a bug: please report it with the scene)"))?;
    bar.finish_and_clear();
    Ok(output)
}

/// Refuses to write nothing, or a pass range that is not whole.
fn check_output(a: &RenderArgs, output: &RenderOutput) -> Result<()> {
    if output.cancelled && output.passes == 0 {
        bail!("interrupted before the first pass finished: nothing to write");
    }
    if output.cancelled {
        eprintln!(
            "stopped after {} pass(es) ({:.1} s): writing what was accumulated",
            output.passes,
            output.elapsed.as_secs_f64()
        );
    }
    // The path tracer's passes in a range are its samples.
    let done = match a.method {
        MethodArg::Pt => output.film.samples_per_pixel(),
        _ => output.passes as u64,
    };
    if let Some((start, end)) = a.pass_range
        && (output.cancelled || done != end - start)
    {
        bail!(
            "the render stopped after {done} of {} passes; not writing a partial pass range",
            end - start
        );
    }
    Ok(())
}

/// Writes the image, the components (`--aov`), and for a pass range the
/// image with its record (`part`).
fn write_outputs(a: &RenderArgs, output: &RenderOutput, piece: Option<&PartRecord>) -> Result<()> {
    if let (Some(dir), Some(films)) = (&a.aov, &output.components) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (c, film) in films.iter() {
            let p = dir.join(format!("{}.exr", c.name()));
            photonmap::image_io::write_image(&p, &film.image(), 0.0).context("writing a component image")?;
        }
        eprintln!("components (they sum to the image) -> {}", dir.display());
    }
    match piece {
        Some(record) => part::write_part(&a.output, &output.film.image(), record),
        None => {
            photonmap::image_io::write_image(&a.output, &output.film.image(), a.exposure).context("writing the image")
        }
    }
}

fn print_summary(a: &RenderArgs, output: &RenderOutput) {
    if let Some(st) = &output.pm_stats {
        eprintln!(
            "photon mapper: {} passes, {} global + {} caustic photon paths{}{}, gather radius {:.4} -> {:.4}, caustic radius {:.4} -> {:.4}, photons {:.2} s, render {:.2} s",
            output.passes,
            st.photons_global,
            st.photons_caustic,
            if st.caustics_skipped {
                " (caustic map skipped: no specular surfaces)"
            } else {
                ""
            },
            if st.gathering_skipped {
                " (final gathering skipped: no indirect light)"
            } else {
                ""
            },
            st.initial_global_radius,
            st.final_global_radius,
            st.initial_caustic_radius,
            st.final_caustic_radius,
            st.photon_trace_s,
            st.render_s
        );
    }
    eprintln!(
        "rendered {}x{} at {} spp in {:.2} s ({} passes) -> {}",
        output.film.width,
        output.film.height,
        output.film.samples_per_pixel(),
        output.elapsed.as_secs_f64(),
        output.passes,
        a.output.display()
    );
}

/// For a pass range: the record of what this render is, over scene
/// content `scene_hash`.
fn piece_record(a: &RenderArgs, scene_hash: &str, settings: &RenderSettings, camera: &Camera) -> PartRecord {
    let label = a
        .scene
        .as_ref()
        .map_or("default scene".into(), |p| p.display().to_string());
    part::record((&label, scene_hash), &flags_hash(a), settings, camera)
}

/// The fingerprint of `a`'s flags as parsed, with this build's version,
/// less those that cannot change a pixel (threads; the output, which the
/// record lies beside; `--skip-existing` itself).
fn flags_hash(a: &RenderArgs) -> String {
    let a = RenderArgs {
        threads: None,
        skip_existing: false,
        output: PathBuf::new(),
        ..a.clone()
    };
    part::hash_text(&format!("photonmap {} {a:?}", env!("CARGO_PKG_VERSION")))
}

/// `--skip-existing` before the scene loads: true when the output holds
/// this pass range as written by these very flags over files of content
/// `scene_hash` (the files are hashed, not loaded; a large scene's load
/// and BVH take a minute, which a re-submitted array paid for every
/// finished piece).
fn skip_without_loading(a: &RenderArgs, scene_hash: &str) -> bool {
    let Some(range) = a.pass_range.filter(|_| a.skip_existing) else {
        return false;
    };
    if !part::written_by(&a.output, &flags_hash(a), scene_hash, range) {
        return false;
    }
    eprintln!(
        "{} already holds passes {}..{} of this render: skipped (written by these flags over files of the same content; the scene was not loaded)",
        a.output.display(),
        range.0,
        range.1
    );
    true
}

/// The scene the flags name, seen through the camera they choose, and the
/// render settings they describe, all checked: what `render` renders and
/// what `slurm` checks before it submits anything.
pub fn prepare(args: &RenderArgs) -> Result<(Scene, RenderSettings)> {
    check_flag_combinations(args)?;
    let mut scene = super::load_scene(args.scene.as_deref(), &args.env)?;
    // The automatic radii come from what this camera sees.
    scene.camera = camera(&scene, args)?;
    let settings = render_settings(&scene, args)?;
    let checked = ProgressiveRender::new(&scene, settings)
        .context("invalid render settings")?
        .settings()
        .clone();
    Ok((scene, checked))
}

pub fn run(args: RenderArgs) -> Result<()> {
    // A pass range's record names the scene's content: hashed once, first.
    let scene_hash = match args.pass_range {
        Some(_) => Some(part::scene_hash(args.scene.as_deref(), &args.env)?),
        None => None,
    };
    if scene_hash.as_deref().is_some_and(|h| skip_without_loading(&args, h)) {
        return Ok(());
    }
    let pool = thread_pool(args.threads)?;
    let (scene, settings) = prepare(&args)?;
    let render = ProgressiveRender::new(&scene, settings).context("invalid render settings")?;
    let piece = scene_hash.map(|h| piece_record(&args, &h, render.settings(), &scene.camera));
    if let Some(record) = &piece
        && args.skip_existing
    {
        let size = (render.settings().width, render.settings().height);
        match part::already_rendered(&args.output, record, size) {
            Ok(true) => {
                eprintln!(
                    "{} already holds passes {}..{} of this render: skipped",
                    args.output.display(),
                    record.pass_range.0,
                    record.pass_range.1
                );
                return Ok(());
            }
            Ok(false) => {}
            Err(why) => eprintln!("rendering again: {why}"),
        }
    }
    let output = render_with_progress(&pool, render)?;
    check_output(&args, &output)?;
    write_outputs(&args, &output, piece.as_ref())?;
    print_summary(&args, &output);
    Ok(())
}
