//! `photonmap bench`: relMSE against wall time, per method and budget.
//! Each method renders once per repeat from scratch (load, BVH, photons and
//! render all counted), its image taken as each budget is spent: what a run
//! with that budget alone would have made, at the cost of the longest.

use super::plot::{Series, write_convergence_plot};
use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use photonmap::benchmark::{TimedRun, median, timed_runs};
use photonmap::{Budget, Image, Method};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scene to benchmark (or use --suite).
    #[arg(required_unless_present = "suite", conflicts_with = "suite")]
    pub scene: Option<PathBuf>,
    /// Reference image (EXR) for SCENE.
    #[arg(long, required_unless_present = "suite")]
    pub reference: Option<PathBuf>,
    /// Benchmark every `X.gltf` in DIR that has `X.ref.exr` beside it
    /// (and `X.json` for the noise floor).
    #[arg(long, value_name = "DIR")]
    pub suite: Option<PathBuf>,
    /// Comma-separated methods: vcm (vertex connection and merging, the default), ptc (path tracing + caustic map), ptlc (ptc + connections), pm (photon mapper), pt (path tracer).
    #[arg(long, default_value = photonmap::Method::DEFAULT.short_name(), value_delimiter = ',')]
    pub methods: Vec<String>,
    /// Comma-separated wall-time budgets in seconds, ascending: one render
    /// per method and repeat, its image taken as each budget is spent.
    #[arg(long, default_value = "1,2,4,8,16,32,64", value_delimiter = ',')]
    pub budgets: Vec<f64>,
    /// Render width; must divide the reference's (the reference is then box-filtered down).
    #[arg(long)]
    pub width: Option<u32>,
    /// Render height; must divide the reference's like --width.
    #[arg(long)]
    pub height: Option<u32>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Seed of the first repeat (repeat i uses seed + i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Runs per (method, budget): the table reports the median and the spread.
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
    /// CSV output (single-scene mode) [default: none].
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Convergence plot PNG (single-scene mode) [default: none].
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// The scene's JSON sidecar, for the reference's noise floor on the plot.
    #[arg(long)]
    pub sidecar: Option<PathBuf>,
    /// Also write every run's image as EXR into this folder
    /// (`<scene>-<method>-<budget>s-<repeat>.exr`), e.g. to inspect or `compare` it.
    #[arg(long, value_name = "DIR")]
    pub save_images: Option<PathBuf>,
    /// Output folder for --suite (CSV and plot per scene, summary.md).
    #[arg(long, default_value = "bench-out")]
    pub out_dir: PathBuf,
    #[command(flatten)]
    pub env: super::EnvArgs,
}

/// Median over the repeats of one (method, budget).
struct Row {
    scene: String,
    method: String,
    budget_s: f64,
    runs: Vec<TimedRun>,
}

impl Row {
    fn med(&self, f: impl Fn(&TimedRun) -> f64) -> f64 {
        median(&self.runs.iter().map(f).collect::<Vec<_>>())
    }
    fn relmse(&self) -> f64 {
        self.med(|r| r.error.relmse)
    }
}

/// Prints a table line above the progress bar (and to a pipe when there is no terminal).
fn say(bar: &ProgressBar, line: impl std::fmt::Display) {
    bar.suspend(|| {
        let _ = super::emit(&format!("{line}\n"));
    });
}

fn parse_method(m: &str) -> Result<Method> {
    Method::from_short_name(m.trim()).with_context(|| {
        let known: Vec<&str> = Method::ALL.iter().map(|m| m.short_name()).collect();
        format!("unknown method {:?} (known: {})", m.trim(), known.join(", "))
    })
}

fn method_name(m: Method) -> &'static str {
    m.short_name()
}

/// Reads the reference and box-filters it to the requested size.
fn load_reference(path: &Path, width: Option<u32>, height: Option<u32>) -> Result<(Image, u32)> {
    let r = photonmap::image_io::read_image(path).context("reading the reference")?;
    let w = width.unwrap_or(r.width);
    let h = height.unwrap_or(r.height);
    if w == 0 || h == 0 || r.width % w != 0 || r.height % h != 0 || r.width / w != r.height / h {
        bail!(
            "render size {w}x{h} must divide the reference {} ({}x{}) by the same integer factor",
            path.display(),
            r.width,
            r.height
        );
    }
    let f = r.width / w;
    Ok((if f == 1 { r } else { r.downsample(f) }, f))
}

/// `expected_relmse_of_reference` from the sidecar, scaled for a reference
/// box-filtered down by `factor` (averaging factor² pixels divides the noise
/// variance by about factor²).
fn noise_floor(sidecar: &Path, factor: u32) -> Result<f64> {
    let text = std::fs::read_to_string(sidecar).with_context(|| format!("reading sidecar {}", sidecar.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing sidecar {}", sidecar.display()))?;
    let f = v["reference"]["noise_floor"]["expected_relmse_of_reference"]
        .as_f64()
        .with_context(|| {
            format!(
                "{}: no reference.noise_floor.expected_relmse_of_reference",
                sidecar.display()
            )
        })?;
    Ok(f / (factor * factor) as f64)
}

struct Job {
    name: String,
    scene: PathBuf,
    reference: PathBuf,
    sidecar: Option<PathBuf>,
    csv: Option<PathBuf>,
    plot: Option<PathBuf>,
}

/// The jobs the flags ask for: one scene, or every scene of a suite.
fn jobs(args: &BenchArgs) -> Result<Vec<Job>> {
    if let Some(dir) = &args.suite {
        return suite_jobs(dir, &args.out_dir);
    }
    let scene = args.scene.clone().expect("clap requires SCENE without --suite");
    Ok(vec![Job {
        name: scene
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        reference: args
            .reference
            .clone()
            .expect("clap requires --reference without --suite"),
        scene,
        sidecar: args.sidecar.clone(),
        csv: args.csv.clone(),
        plot: args.plot.clone(),
    }])
}

/// What every run of a bench shares.
struct Bench<'a> {
    args: &'a BenchArgs,
    methods: Vec<Method>,
    pool: rayon::ThreadPool,
    bar: ProgressBar,
}

impl Bench<'_> {
    /// Every budget of `m` on `job`, all repeats: one render per repeat,
    /// its image taken as each budget is spent (`timed_runs`).
    fn rows(&self, job: &Job, reference: &Image, m: Method) -> Result<Vec<Row>> {
        let budgets: Vec<Budget> = self
            .args
            .budgets
            .iter()
            .map(|&b| Budget::Time(Duration::from_secs_f64(b)))
            .collect();
        let mut rows: Vec<Row> = self
            .args
            .budgets
            .iter()
            .map(|&b| Row {
                scene: job.name.clone(),
                method: method_name(m).to_string(),
                budget_s: b,
                runs: Vec::new(),
            })
            .collect();
        for rep in 0..self.args.repeat {
            let last = self.args.budgets.last().copied().unwrap_or(0.0);
            self.bar
                .set_message(format!("{} {} to {last}s", job.name, method_name(m)));
            let seed = self.args.seed + rep as u64;
            let runs = self
                .pool
                .install(|| timed_runs(&job.scene, reference, m, &budgets, seed, &self.args.env.choice()))
                .with_context(|| format!("benchmarking scene {}", job.scene.display()))?;
            for (row, run) in rows.iter_mut().zip(runs) {
                if let Some(dir) = &self.args.save_images {
                    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
                    let p = dir.join(format!("{}-{}-{}s-{rep}.exr", job.name, method_name(m), row.budget_s));
                    photonmap::image_io::write_image(&p, &run.image, 0.0).context("saving a run's image")?;
                }
                row.runs.push(run);
            }
            self.bar.inc(1);
        }
        Ok(rows)
    }

    fn print_row(&self, row: &Row) {
        let spread = if self.args.repeat > 1 {
            let v: Vec<f64> = row.runs.iter().map(|r| r.error.relmse).collect();
            format!(
                "  [{:.3e} … {:.3e}]",
                v.iter().cloned().fold(f64::INFINITY, f64::min),
                v.iter().cloned().fold(0.0, f64::max)
            )
        } else {
            String::new()
        };
        say(
            &self.bar,
            format!(
                "{:<8} {:>9.2} {:>9.2} {:>7} {:>10} {:>11.4e} {:>10.4e}{spread}",
                row.method,
                row.budget_s,
                row.med(|r| r.elapsed_s),
                row.med(|r| r.passes as f64),
                row.med(|r| r.samples_or_photons as f64),
                row.relmse(),
                row.med(|r| r.error.rmse)
            ),
        );
    }

    /// Every method and budget on `job`, with its table, CSV and plot.
    fn job(&self, job: &Job) -> Result<Vec<Row>> {
        let (reference, factor) = load_reference(&job.reference, self.args.width, self.args.height)?;
        let floor = job.sidecar.as_deref().map(|s| noise_floor(s, factor)).transpose()?;
        let threads = self.pool.current_num_threads();
        let floor_note = floor.map_or(String::new(), |f| format!(", reference noise floor {f:.2e}"));
        say(
            &self.bar,
            format!(
                "{}: {}x{}, {threads} threads{floor_note}",
                job.name, reference.width, reference.height
            ),
        );
        say(
            &self.bar,
            format!(
                "{:<8} {:>9} {:>9} {:>7} {:>10} {:>11} {:>10}",
                "method", "budget_s", "elapsed", "passes", "spp/phot", "relMSE", "RMSE"
            ),
        );
        let mut rows = Vec::new();
        for &m in &self.methods {
            for row in self.rows(job, &reference, m)? {
                self.print_row(&row);
                rows.push(row);
            }
        }
        let series = self.series(&rows);
        for s in &series {
            say(&self.bar, slope_line(s, floor));
        }
        if let Some(csv) = &job.csv {
            write_csv(csv, &rows)?;
            say(&self.bar, format!("csv -> {}", csv.display()));
        }
        if let Some(plot) = &job.plot {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let title = format!("{}: relMSE vs time ({threads} threads, {cores} cores)", job.name);
            write_convergence_plot(plot, &title, &series, floor)?;
            say(&self.bar, format!("plot -> {}", plot.display()));
        }
        Ok(rows)
    }

    /// One (elapsed, relMSE) curve per method.
    fn series(&self, rows: &[Row]) -> Vec<Series> {
        self.methods
            .iter()
            .map(|&m| Series {
                label: method_name(m).to_string(),
                points: rows
                    .iter()
                    .filter(|r| r.method == method_name(m))
                    .map(|r| (r.med(|x| x.elapsed_s), r.relmse()))
                    .collect(),
            })
            .collect()
    }
}

/// The curve's log-log slope over its budgets, on relMSE less the
/// reference's own noise floor where known (what long budgets must
/// compare: an unbiased method keeps −1).
fn slope_line(s: &Series, floor: Option<f64>) -> String {
    let excess: Vec<(f64, f64)> = s.points.iter().map(|&(t, e)| (t, e - floor.unwrap_or(0.0))).collect();
    let span = match (excess.first(), excess.last()) {
        (Some(a), Some(b)) => format!("{:.0}–{:.0} s", a.0, b.0),
        _ => String::new(),
    };
    let what = if floor.is_some() { "excess relMSE" } else { "relMSE" };
    match photonmap::benchmark::log_log_slope(&excess) {
        Some(k) => format!("slope {}: {k:.2} ({what}, {span})", s.label),
        None => format!("slope {}: – (needs two budgets above the floor)", s.label),
    }
}

pub fn run(args: BenchArgs) -> Result<()> {
    let methods: Vec<Method> = args.methods.iter().map(|m| parse_method(m)).collect::<Result<_>>()?;
    if args.budgets.is_empty() || args.budgets.iter().any(|b| !(b.is_finite() && *b > 0.0)) {
        bail!("--budgets must be positive numbers of seconds");
    }
    if args.repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    let jobs = jobs(&args)?;
    for job in &jobs {
        for (path, what) in [(&job.csv, "--csv"), (&job.plot, "--plot")] {
            if let Some(p) = path {
                super::writable_file(p, what)?;
            }
        }
    }
    let mut builder = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("bench-{i}"));
    if let Some(t) = args.threads {
        builder = builder.num_threads(t.max(1));
    }
    let pool = builder.build().context("starting worker threads")?;
    if args.budgets.windows(2).any(|w| w[1] <= w[0]) {
        bail!("--budgets must be ascending (one render per method takes its image at each)");
    }
    let total_runs = jobs.len() * methods.len() * args.repeat as usize;
    let bar = ProgressBar::new(total_runs as u64).with_style(
        ProgressStyle::with_template("{spinner} bench [{bar:30}] {pos}/{len} runs, elapsed {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let bench = Bench {
        args: &args,
        methods,
        pool,
        bar,
    };
    let mut all_rows: Vec<Row> = Vec::new();
    for job in &jobs {
        all_rows.extend(bench.job(job)?);
    }
    bench.bar.finish_and_clear();
    if args.suite.is_some() {
        let summary = summary_table(&all_rows, &bench.methods, &args.budgets);
        super::emit(&format!("{summary}\n"))?;
        let path = args.out_dir.join("summary.md");
        std::fs::write(&path, &summary).with_context(|| format!("writing {}", path.display()))?;
        super::emit(&format!("summary -> {}\n", path.display()))?;
    }
    Ok(())
}

fn suite_jobs(dir: &Path, out_dir: &Path) -> Result<Vec<Job>> {
    let mut jobs = Vec::new();
    let entries = std::fs::read_dir(dir).with_context(|| format!("reading suite folder {}", dir.display()))?;
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    std::fs::create_dir_all(out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    for p in paths {
        if p.extension().and_then(|e| e.to_str()) != Some("gltf") {
            continue;
        }
        let stem = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let reference = dir.join(format!("{stem}.ref.exr"));
        if !reference.exists() {
            continue;
        }
        let sidecar = Some(dir.join(format!("{stem}.json"))).filter(|s| s.exists());
        jobs.push(Job {
            csv: Some(out_dir.join(format!("{stem}.csv"))),
            plot: Some(out_dir.join(format!("{stem}.png"))),
            name: stem,
            scene: p,
            reference,
            sidecar,
        });
    }
    if jobs.is_empty() {
        bail!("{}: no X.gltf with X.ref.exr beside it", dir.display());
    }
    Ok(jobs)
}

fn write_csv(path: &Path, rows: &[Row]) -> Result<()> {
    let mut w = csv::Writer::from_path(path).with_context(|| format!("writing {}", path.display()))?;
    w.write_record([
        "scene",
        "method",
        "budget_s",
        "elapsed_s",
        "passes",
        "samples_or_photons",
        "relmse",
        "rmse",
        "load_s",
        "accel_s",
        "photon_trace_s",
        "map_build_s",
        "render_s",
        "repeats",
        "relmse_min",
        "relmse_max",
    ])?;
    for r in rows {
        let rel: Vec<f64> = r.runs.iter().map(|x| x.error.relmse).collect();
        let fields = [
            r.scene.clone(),
            r.method.clone(),
            format!("{}", r.budget_s),
            format!("{:.4}", r.med(|x| x.elapsed_s)),
            format!("{}", r.med(|x| x.passes as f64)),
            format!("{}", r.med(|x| x.samples_or_photons as f64)),
            format!("{:.6e}", r.relmse()),
            format!("{:.6e}", r.med(|x| x.error.rmse)),
            format!("{:.4}", r.med(|x| x.phases.load_s)),
            format!("{:.4}", r.med(|x| x.phases.accel_s)),
            format!("{:.4}", r.med(|x| x.phases.photon_trace_s)),
            format!("{:.4}", r.med(|x| x.phases.map_build_s)),
            format!("{:.4}", r.med(|x| x.phases.render_s)),
            format!("{}", r.runs.len()),
            format!("{:.6e}", rel.iter().cloned().fold(f64::INFINITY, f64::min)),
            format!("{:.6e}", rel.iter().cloned().fold(0.0, f64::max)),
        ];
        w.write_record(&fields)?;
    }
    w.flush().with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Markdown table: relMSE per scene, budget and method, and the ratio of
/// each later method to the first at equal budget.
fn summary_table(rows: &[Row], methods: &[Method], budgets: &[f64]) -> String {
    let names: Vec<&str> = methods.iter().map(|&m| method_name(m)).collect();
    let mut s = String::new();
    let mut header = "| scene | budget s |".to_string();
    for n in &names {
        let _ = write!(header, " {n} relMSE |");
    }
    for n in names.iter().skip(1) {
        let _ = write!(header, " {n}/{} |", names[0]);
    }
    let _ = writeln!(s, "{header}");
    let _ = writeln!(s, "|{}", "---|".repeat(2 + names.len() + names.len().saturating_sub(1)));
    let mut scenes: Vec<&str> = rows.iter().map(|r| r.scene.as_str()).collect();
    scenes.dedup();
    for sc in scenes {
        for &b in budgets {
            let get = |m: &str| {
                rows.iter()
                    .find(|r| r.scene == sc && r.method == m && r.budget_s == b)
                    .map(|r| r.relmse())
            };
            let mut line = format!("| {sc} | {b} |");
            for n in &names {
                let _ = write!(line, " {} |", get(n).map_or("-".into(), |v| format!("{v:.3e}")));
            }
            for n in names.iter().skip(1) {
                let ratio = get(n).zip(get(names[0])).map(|(a, z)| a / z);
                let _ = write!(line, " {} |", ratio.map_or("-".into(), |v| format!("{v:.2}")));
            }
            let _ = writeln!(s, "{line}");
        }
    }
    s
}
