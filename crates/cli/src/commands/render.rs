//! `photonmap render`.

use super::part::{self, PartRecord};
use anyhow::{Context, Result, bail};
use clap::{Args, Parser, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use photonmap::integrator::{Overrides, Preset, ProgressiveRender};
use photonmap::scene::Camera;
use photonmap::{Budget, Method, RenderControl, RenderOutput, RenderSettings, Scene};
use std::path::PathBuf;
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
    /// Path tracing with a progressive caustic map, caustic photons
    /// MIS-weighted against the path tracer's own caustic paths
    /// (docs/estimators.md).
    Ptc,
    /// ptc with light-vertex connections: every diffuse or glossy camera
    /// vertex also connects to where a light path first landed, for light
    /// that reaches a room through a small bright patch.
    Ptlc,
    /// The default: vertex connection and merging — light sampling,
    /// connections to whole light paths and merging with their vertices at
    /// every diffuse or glossy camera vertex, all MIS-weighted; the lowest
    /// error on four of seven test scenes, 1.9× the best at worst, where
    /// ptc is up to 15× off (docs/estimators.md).
    Vcm,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Method {
        match m {
            MethodArg::Pt => Method::PathTracer,
            MethodArg::Pm => Method::PhotonMapper,
            MethodArg::Ptc => Method::Hybrid,
            MethodArg::Ptlc => Method::Connected,
            MethodArg::Vcm => Method::Vcm,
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
    #[arg(long, value_enum, default_value = Method::DEFAULT.short_name())]
    pub method: MethodArg,
    /// Defaults for photons per pass and gather rays (flags below override them).
    #[arg(long, value_enum, default_value_t = PresetArg::Final)]
    pub preset: PresetArg,
    /// The render settings the flags override.
    #[command(flatten)]
    pub settings: Overrides,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Exposure in stops applied to PNG output (EXR stays linear).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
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

/// The refusals that need no scene: flags that only make sense together,
/// and outputs that could not be written (before any work is spent).
pub fn check_flag_combinations(a: &RenderArgs) -> Result<()> {
    photonmap::image_io::check_output_format(&a.output).context("output")?;
    super::writable_file(&a.output, "output")?;
    if let Some(dir) = &a.aov {
        super::writable_folder(dir).context("--aov")?;
    }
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

/// What the flags override, a pass range's first pass and pass count among it.
fn overrides(a: &RenderArgs) -> Result<Overrides> {
    let mut o = a.settings.clone();
    if let Some((start, end)) = a.pass_range {
        o.first_pass = Some(u32::try_from(start).context("--pass-range start is too large")?);
        o.passes = Some(end - start);
    }
    Ok(o)
}

/// The render settings the flags describe, resolved once.
fn render_settings(scene: &Scene, a: &RenderArgs) -> Result<RenderSettings> {
    let preset = match a.preset {
        PresetArg::Preview => Preset::Preview,
        PresetArg::Final => Preset::Final,
    };
    RenderSettings::resolve(scene, a.method.into(), preset, &overrides(a)?).context("invalid render settings")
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
            "photon mapper: {} passes, {} global + {} caustic photon paths{}{}{}, gather radius {:.4} -> {:.4}, caustic radius {:.4} -> {:.4}, photons {:.2} s, render {:.2} s",
            output.passes,
            st.photons_global,
            st.photons_caustic,
            match st.light_paths {
                0 => String::new(),
                n => format!(" + {n} light paths"),
            },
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
/// render settings they describe, resolved: what `render` renders and
/// what `slurm` checks before it submits anything (after
/// [`check_flag_combinations`]).
pub fn prepare(args: &RenderArgs) -> Result<(Scene, RenderSettings)> {
    let mut scene = super::load_scene(args.scene.as_deref(), &args.env)?;
    // The automatic radii come from what this camera sees.
    scene.camera = camera(&scene, args)?;
    let settings = render_settings(&scene, args)?;
    Ok((scene, settings))
}

pub fn run(args: RenderArgs) -> Result<()> {
    check_flag_combinations(&args)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    /// Every override set to a value unlike its default, with the budget
    /// given as `budget` (the three budget flags exclude each other). The
    /// literal names every field: a new override does not compile until
    /// it is here.
    fn every_override(budget: (Option<u64>, Option<f64>, Option<u64>)) -> Overrides {
        let (spp, time, passes) = budget;
        Overrides {
            width: Some(123),
            height: Some(45),
            seed: Some(9),
            spp,
            time,
            passes,
            max_bounces: Some(11),
            rr_start: Some(3),
            k_global: Some(17),
            k_caustic: Some(5),
            global_photons: Some(4321),
            caustic_photons: Some(8765),
            light_paths: Some(999),
            gather_rays: Some(3),
            global_radius: Some(0.037),
            caustic_radius: Some(0.0123),
            alpha: Some(0.55),
            glossy_threshold: Some(0.27),
            irradiance_stride: Some(2),
            first_pass: None,
            unlimited: false,
            visualize_global_map: false,
            global_map_for_display: false,
        }
    }

    const BUDGETS: [(Option<u64>, Option<f64>, Option<u64>); 3] =
        [(Some(7), None, None), (None, Some(2.5), None), (None, None, Some(6))];

    fn parse(flags: &[String]) -> RenderArgs {
        let words = ["render"].into_iter().map(String::from).chain(flags.iter().cloned());
        RenderArgsParser::try_parse_from(words.chain(["-o".into(), "x.exr".into()]))
            .unwrap_or_else(|e| panic!("{flags:?}: {e}"))
            .args
    }

    #[test]
    fn overrides_round_trip_through_their_flags() {
        for budget in BUDGETS {
            let o = every_override(budget);
            assert_eq!(parse(&o.to_flags()).settings, o);
        }
        assert_eq!(parse(&Overrides::default().to_flags()).settings, Overrides::default());
    }

    #[test]
    fn every_override_flag_is_printed() {
        let command = <Overrides as Args>::augment_args(clap::Command::new("render"));
        let flags: BTreeSet<String> = command
            .get_arguments()
            .filter_map(|a| a.get_long().map(|l| format!("--{l}")))
            .collect();
        let printed: BTreeSet<String> = BUDGETS
            .into_iter()
            .flat_map(|b| every_override(b).to_flags())
            .filter(|w| w.starts_with("--"))
            .collect();
        assert_eq!(printed, flags);
    }

    #[test]
    fn resolved_settings_do_not_depend_on_the_order_of_the_flags() {
        let scene = Scene::build(photonmap::scene::default_scene::description());
        for budget in BUDGETS {
            let flags = every_override(budget).to_flags();
            let pairs: Vec<&[String]> = flags.chunks(2).collect();
            let resolved = |order: &[&[String]]| {
                let words: Vec<String> = order.iter().flat_map(|p| p.iter().cloned()).collect();
                render_settings(&scene, &parse(&words)).expect("valid")
            };
            let forward = resolved(&pairs);
            let reversed: Vec<&[String]> = pairs.iter().rev().copied().collect();
            assert_eq!(resolved(&reversed), forward);
            for k in 1..pairs.len() {
                let mut rotated = pairs.clone();
                rotated.rotate_left(k);
                assert_eq!(resolved(&rotated), forward, "rotated by {k}");
            }
        }
    }
}
