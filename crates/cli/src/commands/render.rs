//! `photonmap render`.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use photonmap::integrator::{PathTracerSettings, PhotonMapperSettings};
use photonmap::{Budget, Method, RenderControl, RenderSettings};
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

/// Available memory (bytes) from /proc/meminfo, where there is one.
fn memory_available() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Reference path tracer (next-event estimation + MIS).
    Pt,
    /// Progressive photon mapping: direct light, caustic map, final gathering.
    Pm,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// glTF 2.0 scene (.gltf or .glb). Omit to render the embedded default scene.
    pub scene: Option<PathBuf>,
    /// Rendering method.
    #[arg(long, value_enum, default_value_t = MethodArg::Pt)]
    pub method: MethodArg,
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
    /// pm: render only passes START..END (END exclusive) with their seeds and
    /// radii, and record the pass count beside the output for `photonmap merge`.
    #[arg(long, value_name = "START..END", conflicts_with_all = ["spp", "time", "passes"], value_parser = parse_range)]
    pub pass_range: Option<(u64, u64)>,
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
    let out = PathBuf::from("photonmap-default.png");
    eprintln!(
        "No command given: rendering the embedded default scene with the photon mapper for 10 s to {} (see `photonmap --help`).",
        out.display()
    );
    run(RenderArgs {
        scene: None,
        method: MethodArg::Pm,
        spp: None,
        time: Some(10.0),
        width: None,
        height: None,
        seed: 1,
        threads: None,
        exposure: 0.0,
        max_bounces: None,
        k_global: None,
        k_caustic: None,
        look_from: None,
        look_at: None,
        fov: None,
        rr_start: PathTracerSettings::default().rr_start,
        passes: None,
        global_photons: None,
        caustic_photons: None,
        gather_rays: None,
        global_radius: None,
        caustic_radius: None,
        alpha: None,
        aov: None,
        pass_range: None,
        irradiance_stride: None,
        glossy_threshold: None,
        output: out,
    })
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

fn pm_settings(scene: &photonmap::Scene, a: &RenderArgs) -> Result<PhotonMapperSettings> {
    let mut s = PhotonMapperSettings::for_scene(scene);
    if let Some(n) = a.global_photons {
        s.photons.global_photons = n;
    }
    if let Some(n) = a.caustic_photons {
        s.photons.caustic_photons = if scene.caustics_possible() { n } else { 0 };
    }
    if let Some(g) = a.gather_rays {
        s.gather_rays = g;
    }
    for (r, name) in [
        (a.global_radius, "--global-radius"),
        (a.caustic_radius, "--caustic-radius"),
    ] {
        if r.is_some_and(|r| !(r.is_finite() && r > 0.0)) {
            bail!("{name} must be a positive length");
        }
    }
    s.global_radius = a.global_radius.or(s.global_radius);
    s.caustic_radius = a.caustic_radius.or(s.caustic_radius);
    if let Some(al) = a.alpha {
        if !(al > 0.0 && al < 1.0) {
            bail!("--alpha must be in (0, 1)");
        }
        s.alpha = al;
    }
    if let Some(g) = a.glossy_threshold {
        if !(0.0..=1.0).contains(&g) {
            bail!("--glossy-threshold must be a roughness in [0, 1]");
        }
        s.glossy_threshold = g;
    }
    if let Some(n) = a.irradiance_stride {
        s.irradiance_stride = n;
    }
    for (k, name) in [(a.k_global, "--k-global"), (a.k_caustic, "--k-caustic")] {
        if k == Some(0) {
            bail!("{name} must be at least 1");
        }
    }
    s.k_global = a.k_global.unwrap_or(s.k_global);
    s.k_caustic = a.k_caustic.unwrap_or(s.k_caustic);
    if let Some(b) = a.max_bounces {
        s.photons.max_bounces = b;
    }
    s.photons.seed = a.seed;
    let need = s.photons.memory_estimate();
    if let Some(avail) = memory_available()
        && need > avail / 10 * 9
    {
        bail!(
            "{} global + {} caustic photons per pass would need about {:.1} GB for the photon maps, more than the {:.1} GB of memory available; use fewer photons per pass (more passes give the same quality)",
            s.photons.global_photons,
            s.photons.caustic_photons,
            need as f64 / 1e9,
            avail as f64 / 1e9
        );
    }
    if let Some((start, _)) = a.pass_range {
        s.first_pass = u32::try_from(start).context("--pass-range start is too large")?;
    }
    Ok(s)
}

pub fn run(args: RenderArgs) -> Result<()> {
    check_output_path(&args.output)?;
    if args.pass_range.is_some() && args.method != MethodArg::Pm {
        bail!("--pass-range needs --method pm");
    }
    let range_passes = args.pass_range.map(|(a, b)| b - a);
    let budget = match (range_passes.or(args.passes).or(args.spp), args.time) {
        (_, Some(t)) if !(t.is_finite() && t > 0.0) => {
            bail!("--time must be a positive number of seconds")
        }
        (_, Some(t)) => Budget::Time(Duration::from_secs_f64(t)),
        (Some(0), _) => bail!("--spp and --passes must be at least 1"),
        (Some(n), _) => Budget::Samples(n),
        (None, None) => Budget::Samples(64),
    };
    let mut builder = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("render-{i}"));
    if let Some(t) = args.threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        builder = builder.num_threads(t);
    }
    let pool = builder.build().context("starting worker threads")?;
    let mut scene = super::load_scene(args.scene.as_deref())?;
    if let Some(f) = args.fov
        && !(f > 0.0 && f < 180.0)
    {
        bail!("--fov must be between 0 and 180 degrees");
    }
    let fov = args.fov.map_or(scene.camera.yfov, f32::to_radians);
    scene.camera = match (args.look_from, args.look_at) {
        (Some(from), Some(at)) => {
            if from == at {
                bail!("--look-from and --look-at must be different points");
            }
            photonmap::scene::Camera::look_at(from.into(), at.into(), photonmap::glam::Vec3::Y, fov)
        }
        _ => photonmap::scene::Camera {
            yfov: fov,
            ..scene.camera
        },
    };
    let (dw, dh) = scene.default_image_size();
    let (width, height) = (args.width.unwrap_or(dw), args.height.unwrap_or(dh));
    if args.aov.is_some() && args.method != MethodArg::Pm {
        bail!("--aov needs --method pm");
    }
    if width == 0 || height == 0 || width as u64 * height as u64 > 1 << 28 {
        bail!("image size {width}x{height} is out of range");
    }
    let settings = RenderSettings {
        width,
        height,
        seed: args.seed,
        budget,
        path_tracer: PathTracerSettings {
            max_bounces: args.max_bounces.unwrap_or(PathTracerSettings::default().max_bounces),
            rr_start: args.rr_start,
        },
        method: match args.method {
            MethodArg::Pt => Method::PathTracer,
            MethodArg::Pm => Method::PhotonMapper,
        },
        photon_mapper: (args.method == MethodArg::Pm)
            .then(|| pm_settings(&scene, &args))
            .transpose()?,
    };
    let control = RenderControl::default();
    install_interrupt_handler();
    let bar = match budget {
        Budget::Samples(n) => ProgressBar::new(n * width as u64 * height as u64).with_style(
            ProgressStyle::with_template("{spinner} rendering [{bar:40}] {percent}% eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        ),
        Budget::Time(t) => ProgressBar::new(t.as_millis() as u64).with_style(
            ProgressStyle::with_template("{spinner} rendering [{bar:40}] {elapsed} of the time budget")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        ),
    };
    let output = std::thread::scope(|s| {
        let worker = s.spawn(|| pool.install(|| photonmap::render(&scene, &settings, &control)));
        let start = std::time::Instant::now();
        while !worker.is_finished() {
            if INTERRUPTED.load(Ordering::SeqCst) {
                control.cancel.store(true, Ordering::SeqCst);
            }
            match budget {
                Budget::Samples(_) => bar.set_position(control.samples_done.load(Ordering::Relaxed)),
                Budget::Time(t) => bar.set_position(start.elapsed().min(t).as_millis() as u64),
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        worker.join()
    })
    .map_err(|_| anyhow::anyhow!("the renderer crashed (a bug: please report it with the scene)"))?;
    bar.finish_and_clear();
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
    let image = output.film.image();
    if let Some(range) = args.pass_range {
        if output.cancelled || output.passes as u64 != range.1 - range.0 {
            bail!(
                "the render stopped after {} of {} passes; not writing a partial pass range",
                output.passes,
                range.1 - range.0
            );
        }
        if !args.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
            bail!("--pass-range output must be .exr (merge needs linear values)");
        }
    }
    if let (Some(dir), Some(c)) = (&args.aov, &output.components) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (name, film) in [
            ("emitted", &c.emitted),
            ("direct", &c.direct),
            ("caustic", &c.caustic),
            ("indirect", &c.indirect),
        ] {
            let p = dir.join(format!("{name}.exr"));
            photonmap::image_io::write_image(&p, &film.image(), 0.0).context("writing a component image")?;
        }
        eprintln!("components (they sum to the image) -> {}", dir.display());
    }
    photonmap::image_io::write_image(&args.output, &image, args.exposure).context("writing the image")?;
    if let Some(range) = args.pass_range {
        super::merge::write_sidecar(&args.output, range.1 - range.0, range, args.seed)?;
    }
    if let Some(st) = &output.pm_stats {
        eprintln!(
            "photon mapper: {} passes, {} global + {} caustic photon paths{}, gather radius {:.4} -> {:.4}, caustic radius {:.4} -> {:.4}, photons {:.2} s, render {:.2} s",
            output.passes,
            st.photons_global,
            st.photons_caustic,
            if st.caustics_skipped {
                " (caustic map skipped: no specular surfaces)"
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
        width,
        height,
        output.film.samples_per_pixel(),
        output.elapsed.as_secs_f64(),
        output.passes,
        args.output.display()
    );
    Ok(())
}
