//! The text of a distributed render: a Slurm job array whose task `i`
//! renders one pass range of one camera, the merge job that runs after
//! it, and the same two as Kubernetes Jobs. Pure functions of a [`Plan`]
//! (`slurm` builds the plan, checks it and submits); each task's shell
//! code is written once, [`task_dispatch`], for both schedulers.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One camera's part of the render: its output and its pieces.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// `--camera NAME` of its tasks; `None` renders the scene's camera.
    pub camera: Option<String>,
    pub output: PathBuf,
    /// Piece `j` holds passes [`Plan::range`]`(j)`.
    pub pieces: Vec<PathBuf>,
}

/// Everything the scripts say.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The `photonmap` binary the tasks run (the same path on every node).
    pub binary: String,
    /// Where the tasks run: relative paths in `flags` are relative to it.
    pub workdir: PathBuf,
    /// For names of jobs and of files.
    pub name: String,
    pub scene: Option<String>,
    /// `render` flags common to every task, as typed.
    pub flags: Vec<String>,
    pub passes: u64,
    /// Tasks (pieces) per view.
    pub tasks: u64,
    /// CPUs per task (the render's `--threads`).
    pub threads: usize,
    pub views: Vec<View>,
    /// Where the logs go.
    pub log_dir: PathBuf,
    /// `#SBATCH` options: `--partition`, `--time` and any `--sbatch`.
    pub sbatch_options: Vec<String>,
}

/// Passes of piece `j` when `tasks` pieces split `0..passes`.
pub fn piece_range(passes: u64, tasks: u64, j: u64) -> (u64, u64) {
    (j * passes / tasks, (j + 1) * passes / tasks)
}

impl Plan {
    /// Passes of piece `j`: the `tasks` pieces split `0..passes` as evenly
    /// as whole passes allow (each holds ⌊passes/tasks⌋ or one more).
    pub fn range(&self, j: u64) -> (u64, u64) {
        piece_range(self.passes, self.tasks, j)
    }

    /// Array tasks in all: every view's pieces.
    pub fn task_count(&self) -> u64 {
        self.tasks * self.views.len() as u64
    }

    /// The `render` arguments of array task `i` (view `i / tasks`, piece `i % tasks`).
    pub fn task_args(&self, i: u64) -> Vec<String> {
        let view = &self.views[(i / self.tasks) as usize];
        let j = i % self.tasks;
        let (a, b) = self.range(j);
        let mut args = Vec::new();
        if let Some(c) = &view.camera {
            args.extend(["--camera".to_string(), c.clone()]);
        }
        args.extend([
            "--pass-range".to_string(),
            format!("{a}..{b}"),
            "-o".to_string(),
            path_arg(&view.pieces[j as usize]),
        ]);
        args
    }

    /// The merge commands, one per view.
    pub fn merge_commands(&self) -> Vec<Vec<String>> {
        self.views
            .iter()
            .map(|v| {
                let mut c = vec![
                    self.binary.clone(),
                    "merge".into(),
                    "--passes".into(),
                    self.passes.to_string(),
                ];
                c.extend(v.pieces.iter().map(|p| path_arg(p)));
                c.extend(["-o".to_string(), path_arg(&v.output)]);
                c
            })
            .collect()
    }
}

fn path_arg(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

fn quote(s: &str) -> String {
    shlex::try_quote(s).map_or_else(|_| format!("'{}'", s.replace('\0', "")), |q| q.into_owned())
}

fn quoted(words: &[String]) -> String {
    words.iter().map(|w| quote(w)).collect::<Vec<_>>().join(" ")
}

/// Shell code that runs the task numbered by `$index_var`: a table of every
/// task's pass range and file, then `photonmap render` with the common
/// flags. `--skip-existing` makes a re-submitted array re-render only the
/// pieces that are missing or broken.
pub fn task_dispatch(plan: &Plan, index_var: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "set -euo pipefail");
    let _ = writeln!(s, "task=${{{index_var}:?not set: run this as a job array task}}");
    let mut common = vec!["render".to_string()];
    common.extend(plan.scene.clone());
    common.extend(plan.flags.iter().cloned());
    common.extend(["--threads".into(), plan.threads.to_string(), "--skip-existing".into()]);
    let _ = writeln!(s, "common=({})", quoted(&common));
    let _ = writeln!(s, "case \"$task\" in");
    for i in 0..plan.task_count() {
        let _ = writeln!(s, "  {i}) piece=({}) ;;", quoted(&plan.task_args(i)));
    }
    let _ = writeln!(
        s,
        "  *) echo \"no task $task in this render (0..{})\" >&2; exit 2 ;;",
        plan.task_count()
    );
    let _ = writeln!(s, "esac");
    let _ = writeln!(s, "echo \"task $task on $(hostname): ${{piece[*]}}\"");
    let _ = writeln!(s, "exec {} \"${{common[@]}}\" \"${{piece[@]}}\"", quote(&plan.binary));
    s
}

fn sbatch_header(s: &mut String, plan: &Plan, job: &str, log: &str) {
    let _ = writeln!(s, "#!/bin/bash");
    let _ = writeln!(s, "#SBATCH --job-name={job}");
    let _ = writeln!(s, "#SBATCH --chdir={}", plan.workdir.display());
    let _ = writeln!(s, "#SBATCH --output={}", plan.log_dir.join(log).display());
    for o in &plan.sbatch_options {
        let _ = writeln!(s, "#SBATCH {o}");
    }
}

/// The job array: task `i` renders one piece.
pub fn render_script(plan: &Plan) -> String {
    let mut s = String::new();
    sbatch_header(&mut s, plan, &format!("photonmap-{}", plan.name), "render-%A_%a.log");
    let _ = writeln!(s, "#SBATCH --array=0-{}", plan.task_count() - 1);
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", plan.threads);
    let _ = writeln!(
        s,
        "# Written by `photonmap slurm`: {} passes of {} view(s) in {} pieces each. Each",
        plan.passes,
        plan.views.len(),
        plan.tasks
    );
    let _ = writeln!(
        s,
        "# piece has its passes' own seeds, so the merged image is the one-machine image."
    );
    s.push_str(&task_dispatch(plan, "SLURM_ARRAY_TASK_ID"));
    s
}

/// The merge job, submitted with `--dependency=afterok:<array>`.
pub fn merge_script(plan: &Plan) -> String {
    let mut s = String::new();
    sbatch_header(&mut s, plan, &format!("photonmap-merge-{}", plan.name), "merge-%j.log");
    let _ = writeln!(s, "#SBATCH --cpus-per-task=1");
    let _ = writeln!(s, "# Merges the array's pieces (`photonmap merge` checks they are");
    let _ = writeln!(s, "# pieces of one render and cover every pass).");
    let _ = writeln!(s, "set -euo pipefail");
    for c in plan.merge_commands() {
        let _ = writeln!(s, "{}", quoted(&c));
    }
    s
}

/// `text` as a YAML block scalar indented by `indent` spaces.
fn yaml_block(text: &str, indent: usize) -> String {
    let pad = " ".repeat(indent);
    text.lines().map(|l| format!("{pad}{l}\n")).collect()
}

fn kubernetes_job(plan: &Plan, name: &str, image: &str, indexed: bool, script: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "apiVersion: batch/v1\nkind: Job\nmetadata:\n  name: {name}\nspec:");
    if indexed {
        let n = plan.task_count();
        let _ = writeln!(s, "  completionMode: Indexed\n  completions: {n}\n  parallelism: {n}");
        let _ = writeln!(s, "  backoffLimit: {}", 2 * n);
    } else {
        let _ = writeln!(s, "  backoffLimit: 2");
    }
    let cpus = if indexed { plan.threads } else { 1 };
    let _ = writeln!(
        s,
        "  template:\n    spec:\n      restartPolicy: Never\n      containers:\n        - name: photonmap\n          image: {image}\n          workingDir: {wd}\n          resources:\n            requests:\n              cpu: \"{cpus}\"\n          volumeMounts:\n            - name: work\n              mountPath: {wd}\n          command: [\"bash\", \"-c\"]\n          args:\n            - |",
        wd = plan.workdir.display()
    );
    s.push_str(&yaml_block(script, 14));
    let _ = writeln!(
        s,
        "      volumes:\n        - name: work\n          persistentVolumeClaim:\n            claimName: photonmap-work"
    );
    s
}

/// The same render as two Kubernetes Jobs: an Indexed Job (task `i` =
/// `$JOB_COMPLETION_INDEX`) and the merge, to apply once the first is
/// complete (`kubectl wait --for=condition=complete`). The working folder
/// is a shared volume (claim `photonmap-work`) mounted at the same path.
pub fn kubernetes_manifests(plan: &Plan, image: &str) -> (String, String) {
    let render = kubernetes_job(
        plan,
        &format!("photonmap-{}", plan.name),
        image,
        true,
        &task_dispatch(plan, "JOB_COMPLETION_INDEX"),
    );
    let mut merge = String::from("set -euo pipefail\n");
    for c in plan.merge_commands() {
        merge.push_str(&quoted(&c));
        merge.push('\n');
    }
    let merge = kubernetes_job(plan, &format!("photonmap-merge-{}", plan.name), image, false, &merge);
    (render, merge)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(passes: u64, tasks: u64, cameras: &[&str]) -> Plan {
        let views = if cameras.is_empty() {
            vec![View {
                camera: None,
                output: "out/frame.exr".into(),
                pieces: (0..tasks).map(|j| format!("out/frame.parts/{j}.exr").into()).collect(),
            }]
        } else {
            cameras
                .iter()
                .map(|c| View {
                    camera: Some(c.to_string()),
                    output: format!("out/frame-{c}.exr").into(),
                    pieces: (0..tasks)
                        .map(|j| format!("out/frame.parts/{c}-{j}.exr").into())
                        .collect(),
                })
                .collect()
        };
        Plan {
            binary: "/opt/bin/photonmap".into(),
            workdir: "/home/me/project".into(),
            name: "frame".into(),
            scene: Some("scenes/my scene.gltf".into()),
            flags: vec!["--method".into(), "pm".into()],
            passes,
            tasks,
            threads: 4,
            views,
            log_dir: "out/frame.parts/logs".into(),
            sbatch_options: vec!["--partition=gpu".into()],
        }
    }

    #[test]
    fn pieces_cover_every_pass_once_and_differ_by_at_most_one() {
        for passes in 1..40 {
            for tasks in 1..=passes {
                let p = plan(passes, tasks, &[]);
                let ranges: Vec<_> = (0..tasks).map(|j| p.range(j)).collect();
                assert_eq!(ranges[0].0, 0);
                assert_eq!(ranges[tasks as usize - 1].1, passes);
                for w in ranges.windows(2) {
                    assert_eq!(w[0].1, w[1].0);
                }
                let sizes: Vec<u64> = ranges.iter().map(|r| r.1 - r.0).collect();
                assert!(sizes.iter().all(|&n| n == passes / tasks || n == passes / tasks + 1));
            }
        }
    }

    #[test]
    fn the_array_has_one_task_per_piece_of_every_view() {
        let p = plan(10, 4, &["front", "side"]);
        assert_eq!(p.task_count(), 8);
        let s = render_script(&p);
        assert!(s.contains("#SBATCH --array=0-7\n"), "{s}");
        assert!(s.contains("#SBATCH --cpus-per-task=4\n"));
        assert!(s.contains("#SBATCH --partition=gpu\n"));
        assert!(s.contains("#SBATCH --chdir=/home/me/project\n"));
        // Task 6 is the side camera's piece 2: passes 5..7.
        assert_eq!(
            p.task_args(6),
            [
                "--camera",
                "side",
                "--pass-range",
                "5..7",
                "-o",
                "out/frame.parts/side-2.exr"
            ]
        );
        assert!(s.contains("  6) piece=(--camera side --pass-range 5..7 -o out/frame.parts/side-2.exr) ;;"));
        // The scene name with a space is quoted once, in the common flags.
        assert!(s.contains("common=(render 'scenes/my scene.gltf' --method pm --threads 4 --skip-existing)"));
        let m = merge_script(&p);
        assert!(m.contains(
            "/opt/bin/photonmap merge --passes 10 out/frame.parts/front-0.exr out/frame.parts/front-1.exr \
             out/frame.parts/front-2.exr out/frame.parts/front-3.exr -o out/frame-front.exr"
        ));
        assert_eq!(m.matches(" merge ").count(), 2);
    }

    /// The generated task code, run by bash for every index, asks for
    /// exactly the plan's pieces (a stand-in binary prints its arguments).
    #[test]
    fn bash_runs_each_task_as_planned() {
        let dir = tempfile::tempdir().unwrap();
        let fake = dir.path().join("photonmap");
        std::fs::write(&fake, "#!/bin/sh\nfor a in \"$@\"; do echo \"$a\"; done\n").unwrap();
        let mut p = plan(7, 3, &["a b"]);
        p.binary = fake.to_string_lossy().into_owned();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
        let script = task_dispatch(&p, "IDX");
        for i in 0..=p.task_count() {
            let out = std::process::Command::new("bash")
                .arg("-c")
                .arg(&script)
                .env("IDX", i.to_string())
                .output()
                .unwrap();
            if i == p.task_count() {
                assert!(!out.status.success(), "an index past the array is refused");
                continue;
            }
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            let args: Vec<String> = String::from_utf8(out.stdout)
                .unwrap()
                .lines()
                .skip(1)
                .map(String::from)
                .collect();
            let mut expected = vec![
                "render",
                "scenes/my scene.gltf",
                "--method",
                "pm",
                "--threads",
                "4",
                "--skip-existing",
            ]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>();
            expected.extend(p.task_args(i));
            assert_eq!(args, expected, "task {i}");
        }
    }

    #[test]
    fn kubernetes_runs_the_same_tasks_as_an_indexed_job() {
        let p = plan(8, 4, &[]);
        let (render, merge) = kubernetes_manifests(&p, "registry/photonmap:1");
        assert!(render.contains("completionMode: Indexed\n  completions: 4\n  parallelism: 4\n"));
        assert!(render.contains(&yaml_block(&task_dispatch(&p, "JOB_COMPLETION_INDEX"), 14)));
        assert!(render.contains("image: registry/photonmap:1\n"));
        assert!(merge.contains("merge --passes 8"));
        assert!(!merge.contains("Indexed"));
    }
}
