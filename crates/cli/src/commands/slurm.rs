//! `photonmap slurm`: one render split into pass ranges, rendered as a
//! Slurm job array and merged by a job that depends on it (or written as
//! Kubernetes Jobs, `--kubernetes`). Everything is checked here, on the
//! submitting machine, before anything is submitted: the render flags
//! exactly as `render` checks them, the scene and its cameras, the split
//! and the output folder. Text of the scripts: `job_scripts`.

use super::job_scripts::{self, Plan, View};
use super::render::{self, RenderArgs};
use super::writable_folder;
use anyhow::{Context, Result, bail};
use clap::parser::ValueSource;
use clap::{ArgMatches, Args};
use photonmap::Scene;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Args, Debug)]
pub struct SlurmArgs {
    /// The scene, `-o`, `--passes` and every flag of `render` (see
    /// `photonmap render --help`). `--threads` is the CPUs of each task
    /// [default: 1].
    #[command(flatten)]
    pub render: RenderArgs,
    /// Array tasks per camera: the passes are split into this many pass ranges.
    #[arg(long)]
    pub tasks: u64,
    /// Render every camera of the file (`all`) or those named (A,B,…), one
    /// output per camera (OUT-NAME.exr) [default: the scene's camera, to OUT].
    #[arg(long, value_name = "all|NAME,...", conflicts_with_all = ["camera", "look_from"])]
    pub cameras: Option<String>,
    /// Submit with `sbatch` and print the job ids [default: print the scripts].
    #[arg(long)]
    pub submit: bool,
    /// Slurm partition of both jobs.
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm time limit of each task (sbatch's --time, e.g. 2:00:00).
    #[arg(long, value_name = "TIME")]
    pub time_limit: Option<String>,
    /// Any other sbatch option for both jobs, e.g. `--sbatch=--mem=8G` (repeatable).
    #[arg(long = "sbatch", value_name = "OPTION", allow_hyphen_values = true)]
    pub sbatch_options: Vec<String>,
    /// Write Kubernetes Jobs (an Indexed Job and its merge) instead of Slurm scripts.
    #[arg(long, conflicts_with = "submit")]
    pub kubernetes: bool,
    /// Container image of the Kubernetes Jobs (it must have `photonmap` on PATH).
    #[arg(long, default_value = "photonmap:latest", requires = "kubernetes")]
    pub image: String,
}

/// `render` flags the plan sets per task or replaces.
const PLANNED: &[&str] = &[
    "scene",
    "output",
    "passes",
    "threads",
    "camera",
    "pass_range",
    "skip_existing",
];

/// The `render` flags given on the command line, as typed (so relative
/// paths keep meaning what they meant, run from the same folder), less
/// those the plan sets for each task.
fn common_render_flags(matches: &ArgMatches) -> Result<Vec<String>> {
    let mut flags = Vec::new();
    let command = <RenderArgs as Args>::augment_args(clap::Command::new("render"));
    for arg in command.get_arguments() {
        let id = arg.get_id().as_str();
        if PLANNED.contains(&id) || matches.value_source(id) != Some(ValueSource::CommandLine) {
            continue;
        }
        let long = arg
            .get_long()
            .with_context(|| format!("render flag {id} has no long name"))?;
        if !arg.get_action().takes_values() {
            flags.push(format!("--{long}"));
            continue;
        }
        for v in matches.get_raw(id).into_iter().flatten() {
            let v = v.to_str().with_context(|| format!("--{long}: not UTF-8"))?;
            flags.extend([format!("--{long}"), v.to_string()]);
        }
    }
    Ok(flags)
}

/// The refusals that need no scene.
fn check_split(a: &SlurmArgs) -> Result<u64> {
    let r = &a.render;
    for (set, flag) in [
        (r.settings.spp.is_some(), "--spp"),
        (r.settings.time.is_some(), "--time"),
        (r.pass_range.is_some(), "--pass-range"),
        (r.skip_existing, "--skip-existing"),
    ] {
        if set {
            bail!(
                "{flag} cannot be split into tasks: give the whole render's --passes (the path tracer's passes are its samples)"
            );
        }
    }
    let passes = r
        .settings
        .passes
        .context("--passes N is needed: the render's pass count, split among the tasks")?;
    if passes == 0 {
        bail!("--passes must be at least 1");
    }
    if a.tasks == 0 {
        bail!("--tasks must be at least 1");
    }
    if a.tasks > passes {
        bail!(
            "--tasks {} is more than --passes {passes}: every task needs a pass",
            a.tasks
        );
    }
    if !r.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        bail!("output {}: pieces merge as linear EXR, use .exr", r.output.display());
    }
    if a.submit && find_on_path("sbatch").is_none() {
        bail!("--submit: no sbatch on PATH (is this a Slurm login node?); without --submit the scripts are printed");
    }
    Ok(passes)
}

fn find_on_path(program: &str) -> Option<PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// The cameras `--cameras` names (all of them for `all`), each checked.
fn cameras(scene: &Scene, choice: &str) -> Result<Vec<Option<String>>> {
    if choice == "all" {
        return Ok(scene.cameras.iter().map(|(n, _)| Some(n.clone())).collect());
    }
    choice
        .split(',')
        .map(|name| render::named_camera(scene, name).map(|_| Some(name.to_string())))
        .collect()
}

/// A camera name as part of a file name.
fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The plan of the whole render, from checked arguments.
fn plan(a: &SlurmArgs, passes: u64, scene: &Scene, flags: Vec<String>) -> Result<(Plan, PathBuf)> {
    let workdir = std::env::current_dir().context("reading the current folder")?;
    let output = workdir.join(&a.render.output);
    let out_dir = output.parent().context("output has no folder")?.to_path_buf();
    let stem = output
        .file_stem()
        .context("output has no file name")?
        .to_string_lossy()
        .into_owned();
    let parts = out_dir.join(format!("{stem}.parts"));
    if a.kubernetes {
        // Each pod sees the working folder only (the shared volume).
        let scene = a.render.scene.as_ref().map(|s| workdir.join(s));
        for (what, p) in [("output", Some(&out_dir)), ("scene", scene.as_ref())] {
            let escapes = |p: &Path| p.components().any(|c| c == std::path::Component::ParentDir);
            if let Some(p) = p
                && (!p.starts_with(&workdir) || escapes(p))
            {
                bail!(
                    "--kubernetes: the {what} {} is outside the working folder {}, the volume each pod mounts; run from a folder that holds both",
                    p.display(),
                    workdir.display()
                );
            }
        }
    }
    // With --cameras each camera's image is OUT-NAME.exr; else OUT, seen
    // through `render`'s --camera if given.
    let named = a.cameras.is_some();
    let cameras = match a.cameras.as_deref() {
        Some(choice) => cameras(scene, choice)?,
        None => vec![a.render.camera.clone()],
    };
    let views = cameras
        .into_iter()
        .map(|camera| {
            let tag = match (&camera, named) {
                (Some(c), true) => format!("-{}", file_safe(c)),
                _ => String::new(),
            };
            let pieces = (0..a.tasks)
                .map(|j| {
                    let (s, e) = job_scripts::piece_range(passes, a.tasks, j);
                    parts.join(format!("{stem}{tag}.passes-{s}-{e}.exr"))
                })
                .collect();
            let output = match tag.is_empty() {
                true => output.clone(),
                false => out_dir.join(format!("{stem}{tag}.exr")),
            };
            View { camera, output, pieces }
        })
        .collect();
    let binary = match a.kubernetes {
        true => "photonmap".into(),
        false => std::env::current_exe()
            .context("finding this photonmap binary")?
            .to_string_lossy()
            .into_owned(),
    };
    let mut sbatch_options: Vec<String> = a.partition.iter().map(|p| format!("--partition={p}")).collect();
    sbatch_options.extend(a.time_limit.iter().map(|t| format!("--time={t}")));
    sbatch_options.extend(a.sbatch_options.iter().cloned());
    let plan = Plan {
        binary,
        workdir,
        name: file_safe(&stem),
        scene: a.render.scene.as_ref().map(|p| p.to_string_lossy().into_owned()),
        flags,
        passes,
        tasks: a.tasks,
        threads: a.render.threads.unwrap_or(1),
        views,
        log_dir: parts.join("logs"),
        sbatch_options,
    };
    Ok((plan, parts))
}

/// Runs `sbatch --parsable ARGS SCRIPT` and returns the job id.
fn sbatch(args: &[String], script: &Path) -> Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .context("running sbatch")?;
    if !out.status.success() {
        bail!(
            "sbatch {} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    // `--parsable` prints "id" or "id;cluster".
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() {
        bail!("sbatch {} printed no job id", script.display());
    }
    Ok(id)
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

pub fn run(a: SlurmArgs, matches: &ArgMatches) -> Result<()> {
    let passes = check_split(&a)?;
    let flags = common_render_flags(matches)?;
    // Task 0's render, checked as `render` would check it.
    let mut first = a.render.clone();
    (first.settings.passes, first.pass_range) = (None, Some((0, passes / a.tasks)));
    // The tasks write into the output's folder: made now, as the log folder is.
    if let Some(dir) = a.render.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        writable_folder(dir)?;
    }
    render::check_flag_combinations(&first)?;
    let (scene, _) = render::prepare(&first)?;
    let (plan, parts) = plan(&a, passes, &scene, flags)?;
    writable_folder(&plan.log_dir)?;
    if a.kubernetes {
        let (render, merge) = job_scripts::kubernetes_manifests(&plan, &a.image);
        let (rp, mp) = (
            parts.join("kubernetes-render.yaml"),
            parts.join("kubernetes-merge.yaml"),
        );
        write(&rp, &render)?;
        write(&mp, &merge)?;
        super::emit(&format!("{render}---\n{merge}"))?;
        eprintln!(
            "wrote {} and {}: `kubectl apply -f` the first, `kubectl wait --for=condition=complete --timeout=-1s job/photonmap-{}`, then apply the second (docs/cluster.md)",
            rp.display(),
            mp.display(),
            plan.name
        );
        return Ok(());
    }
    let (rp, mp) = (parts.join("render.sbatch"), parts.join("merge.sbatch"));
    let (render_script, merge_script) = (job_scripts::render_script(&plan), job_scripts::merge_script(&plan));
    write(&rp, &render_script)?;
    write(&mp, &merge_script)?;
    if !a.submit {
        super::emit(&format!(
            "{}\n# ---- {} (submit after the array: sbatch --dependency=afterok:ARRAY_ID --kill-on-invalid-dep=yes)\n{}",
            render_script,
            mp.display(),
            merge_script
        ))?;
        eprintln!(
            "wrote {} and {}; submit both with --submit (docs/cluster.md)",
            rp.display(),
            mp.display()
        );
        return Ok(());
    }
    let array = sbatch(&[], &rp)?;
    let merge = sbatch(
        &[
            format!("--dependency=afterok:{array}"),
            "--kill-on-invalid-dep=yes".into(),
        ],
        &mp,
    )?;
    super::emit(&format!("render {array}\nmerge {merge}\n"))?;
    eprintln!(
        "submitted: array job {array} ({} tasks, logs in {}), merge job {merge} after it; outputs: {}",
        plan.task_count(),
        plan.log_dir.display(),
        plan.views
            .iter()
            .map(|v| v.output.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{CommandFactory, FromArgMatches, Parser};

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        slurm: SlurmArgs,
    }

    fn parse(args: &[&str]) -> (SlurmArgs, ArgMatches) {
        let m = Wrap::command()
            .try_get_matches_from(std::iter::once("slurm").chain(args.iter().copied()))
            .unwrap();
        (Wrap::from_arg_matches(&m).unwrap().slurm, m)
    }

    #[test]
    fn tasks_get_the_render_flags_as_typed_less_what_the_plan_sets() {
        let (_, m) = parse(&[
            "s.gltf",
            "-o",
            "o.exr",
            "--passes",
            "8",
            "--tasks",
            "2",
            "--method",
            "pm",
            "--seed",
            "3",
            "--threads",
            "4",
            "--env",
            "sky.hdr",
            "--env-rotate",
            "-90",
            "--look-from",
            "1,2,3",
            "--look-at",
            "0,0,0",
            "--submit",
        ]);
        assert_eq!(
            common_render_flags(&m).unwrap(),
            [
                "--env",
                "sky.hdr",
                "--env-rotate",
                "-90",
                "--method",
                "pm",
                "--seed",
                "3",
                "--look-from",
                "1,2,3",
                "--look-at",
                "0,0,0"
            ]
        );
    }

    /// Every render flag the plan does not set travels to the tasks: a
    /// flag added to `render` is passed on without touching this module.
    #[test]
    fn every_render_flag_reaches_the_tasks() {
        let command = <RenderArgs as Args>::augment_args(clap::Command::new("render"));
        for arg in command.get_arguments() {
            let id = arg.get_id().as_str();
            // --spp and --time are refused (a render split by passes).
            if PLANNED.contains(&id) || id == "spp" || id == "time" {
                continue;
            }
            let long = format!("--{}", arg.get_long().unwrap());
            let value = match id {
                "look_from" | "look_at" => "1,2,3",
                "method" => "pm",
                "preset" => "preview",
                _ => "1",
            };
            let mut args = vec!["s.gltf", "-o", "o.exr", "--passes", "8", "--tasks", "2", long.as_str()];
            if arg.get_action().takes_values() {
                args.push(value);
            }
            let partner = ["--look-at", "0,0,0"];
            let partner2 = ["--look-from", "0,0,0"];
            match id {
                "look_from" => args.extend(partner),
                "look_at" => args.extend(partner2),
                _ => {}
            }
            let (_, m) = parse(&args);
            let flags = common_render_flags(&m).unwrap();
            assert!(flags.contains(&long), "{long} is not passed to the tasks: {flags:?}");
        }
    }

    fn refusal(args: &[&str]) -> String {
        let (a, _) = parse(args);
        format!("{:#}", check_split(&a).unwrap_err())
    }

    #[test]
    fn splits_that_cannot_work_are_refused_before_anything_is_written() {
        let base = ["s.gltf", "-o", "o.exr"];
        let with = |extra: &[&'static str]| base.iter().copied().chain(extra.iter().copied()).collect::<Vec<_>>();
        assert!(refusal(&with(&["--passes", "2", "--tasks", "3"])).contains("more than --passes 2"));
        assert!(refusal(&with(&["--passes", "0", "--tasks", "1"])).contains("--passes must be at least 1"));
        assert!(refusal(&with(&["--tasks", "1"])).contains("--passes N is needed"));
        assert!(refusal(&with(&["--spp", "8", "--tasks", "1"])).contains("--spp cannot be split"));
        assert!(refusal(&["s.gltf", "-o", "o.png", "--passes", "2", "--tasks", "1"]).contains("use .exr"));
    }

    #[test]
    fn an_unwritable_folder_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a-file");
        std::fs::write(&file, b"").unwrap();
        let e = writable_folder(&file.join("parts")).unwrap_err();
        assert!(format!("{e:#}").contains("cannot be created"), "{e:#}");
    }

    #[test]
    fn camera_names_become_file_names() {
        assert_eq!(file_safe("Camera.001 left/"), "Camera_001_left_");
    }
}
