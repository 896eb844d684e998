//! The `photonmap` binary end to end: output formats, error reporting.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_photonmap"))
}

/// Runs `cmd` and asserts that it succeeded (its stderr in the message).
fn succeeds(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes")
}

#[test]
fn render_then_compare_prints_relmse_and_rmse() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("x.exr");
    succeeds(
        bin()
            .args(["render"])
            .arg(scenes().join("cornell-diffuse.gltf"))
            .args([
                "--method",
                "pt",
                "--spp",
                "4",
                "--width",
                "320",
                "--height",
                "240",
                "--threads",
                "2",
                "-o",
            ])
            .arg(&exr),
    );
    let out = succeeds(
        bin()
            .arg("compare")
            .arg(&exr)
            .arg(scenes().join("cornell-diffuse.ref.exr"))
            .arg("--diff")
            .arg(dir.path().join("d.png"))
            .args(["--tiles", "16"]),
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let value = |key: &str| -> f64 {
        text.lines()
            .find_map(|l| l.strip_prefix(key))
            .unwrap_or_else(|| panic!("no {key} line in {text}"))
            .trim()
            .parse()
            .unwrap()
    };
    let relmse = value("relmse:");
    let rmse = value("rmse:");
    // 4 spp: Mitsuba gets 6.9e-2; anything far off means a broken render.
    assert!(relmse > 0.02 && relmse < 0.2, "relmse {relmse}");
    assert!(rmse > 0.0 && rmse < 0.5);
    // 16×16-pixel tile means average the noise of 256 pixels away.
    let tiles = value("tiles 16x16 relmse:");
    assert!(tiles > 0.0 && tiles < relmse / 20.0, "tiles {tiles} against {relmse}");
    assert!(dir.path().join("d.png").exists());
    // An image compared with itself has zero error.
    let out = bin().arg("compare").arg(&exr).arg(&exr).output().unwrap();
    assert!(String::from_utf8(out.stdout).unwrap().contains("relmse: 0\n"));
}

#[test]
fn png_output_and_time_budget() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("default.png");
    succeeds(
        bin()
            .args(["render", "--time", "0.5", "--width", "64", "--height", "48", "-o"])
            .arg(&png),
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

fn assert_clean_error(out: std::process::Output, must_contain: &str) {
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(must_contain), "stderr lacks {must_contain:?}: {err}");
    assert!(!err.contains("panicked") && !err.contains("RUST_BACKTRACE"), "{err}");
}

#[test]
fn bad_input_gives_a_clear_error_and_nonzero_exit() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.gltf");
    std::fs::write(&bad, "{ \"asset\": ").unwrap();
    let out = bin()
        .arg("render")
        .arg(&bad)
        .args(["-o"])
        .arg(dir.path().join("x.exr"))
        .output()
        .unwrap();
    assert_clean_error(out, "bad.gltf");
    let out = bin().arg("info").arg(dir.path().join("missing.glb")).output().unwrap();
    assert_clean_error(out, "missing.glb");
    let out = bin().arg("render").args(["-o", "x.bmp"]).output().unwrap();
    assert_clean_error(out, "x.bmp");
    let out = bin()
        .arg("compare")
        .arg(dir.path().join("a.exr"))
        .arg(scenes().join("cornell-diffuse.ref.exr"))
        .output()
        .unwrap();
    assert_clean_error(out, "a.exr");
    let reference = scenes().join("cornell-diffuse.ref.exr");
    let out = bin()
        .arg("compare")
        .args([&reference, &reference])
        .args(["--tiles", "0"])
        .output()
        .unwrap();
    assert_clean_error(out, "--tiles 0");
}

/// An output that cannot be written is refused before the scene loads or
/// a pass renders, naming the path: `render` (with a long time budget that
/// would otherwise be spent), `merge`, and `bench`'s CSV and plot.
#[test]
fn unwritable_outputs_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing-dir/x.exr");
    let out = bin()
        .arg("render")
        .args(["--time", "3600", "-o"])
        .arg(&missing)
        .output()
        .unwrap();
    assert_clean_error(out, "missing-dir");
    let a_file = dir.path().join("a-file");
    std::fs::write(&a_file, b"").unwrap();
    let out = bin()
        .arg("render")
        .arg("-o")
        .arg(a_file.join("x.png"))
        .output()
        .unwrap();
    assert_clean_error(out, "is not a folder");
    let out = bin()
        .arg("merge")
        .arg("whatever.exr")
        .arg("-o")
        .arg(&missing)
        .output()
        .unwrap();
    assert_clean_error(out, "missing-dir");
    let scene = scenes().join("cornell-diffuse.gltf");
    let reference = scenes().join("cornell-diffuse.ref.exr");
    for flag in ["--csv", "--plot"] {
        let out = bin()
            .arg("bench")
            .arg(&scene)
            .arg("--reference")
            .arg(&reference)
            .args(["--budgets", "3600", flag])
            .arg(&missing)
            .output()
            .unwrap();
        assert_clean_error(out, "missing-dir");
    }
}

/// cornell-diffuse's glTF edited by `edit`, written into `dir` as
/// `NAME.gltf` beside a copy of its `.bin`.
fn edited_diffuse_box(dir: &Path, name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let src = std::fs::read_to_string(scenes().join("cornell-diffuse.gltf")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&src).unwrap();
    edit(&mut json);
    let scene = dir.join(format!("{name}.gltf"));
    std::fs::write(&scene, serde_json::to_string(&json).unwrap()).unwrap();
    std::fs::copy(scenes().join("cornell-diffuse.bin"), dir.join("cornell-diffuse.bin")).unwrap();
    scene
}

/// A missing texture: a warning naming the image, and the render goes on
/// with a placeholder; `--strict` refuses the file instead, naming it.
#[test]
fn a_missing_texture_warns_and_renders_unless_strict() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = edited_diffuse_box(d, "textured", |json| {
        json["images"] = serde_json::json!([{ "uri": "gone.png" }]);
        json["textures"] = serde_json::json!([{ "source": 0 }]);
        json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = serde_json::json!({ "index": 0 });
    });
    let render = |strict: bool| {
        let mut cmd = bin();
        cmd.arg("render")
            .arg(&scene)
            .args(["--spp", "1", "--width", "8", "--height", "6", "-o"]);
        cmd.arg(d.join("out.exr"));
        if strict {
            cmd.arg("--strict");
        }
        cmd.output().unwrap()
    };
    let out = render(false);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("gone.png") && err.contains("checker"), "{err}");
    assert_clean_error(render(true), "gone.png");
}

#[test]
fn info_reports_contents() {
    let out = bin()
        .arg("info")
        .arg(scenes().join("cornell-diffuse.gltf"))
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("triangles: 36"), "{text}");
    assert!(text.contains("specular surfaces: none"), "{text}");
    assert!(text.contains("caustic map: skipped"), "{text}");
    assert!(text.contains("pm initial radii"), "{text}");
    let out = bin()
        .arg("info")
        .arg(scenes().join("point-caustic.gltf"))
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("1 point"), "{text}");
    assert!(text.contains("specular surfaces: yes"), "{text}");
}

#[test]
fn bench_csv_relmse_equals_compare() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("b.csv");
    let plot = dir.path().join("b.png");
    succeeds(
        bin()
            .arg("bench")
            .arg(scenes().join("cornell-diffuse.gltf"))
            .arg("--reference")
            .arg(scenes().join("cornell-diffuse.ref.exr"))
            .args(["--budgets", "0.3", "--width", "80", "--height", "60", "--csv"])
            .arg(&csv)
            .arg("--plot")
            .arg(&plot)
            .arg("--sidecar")
            .arg(scenes().join("cornell-diffuse.json"))
            .arg("--save-images")
            .arg(dir.path()),
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..8],
        [
            "scene",
            "method",
            "budget_s",
            "elapsed_s",
            "passes",
            "samples_or_photons",
            "relmse",
            "rmse"
        ]
    );
    assert!(header.contains(&"load_s") && header.contains(&"render_s") && header.contains(&"photon_trace_s"));
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    let csv_relmse: f64 = row[6].parse().unwrap();
    // The same image through `compare`, against the same (downsampled) reference.
    let reference = photonmap::image_io::read_image(&scenes().join("cornell-diffuse.ref.exr"))
        .unwrap()
        .downsample(4);
    let ref_path = dir.path().join("ref80.exr");
    photonmap::image_io::write_image(&ref_path, &reference, 0.0).unwrap();
    let out = bin()
        .arg("compare")
        .arg(dir.path().join(format!(
            "cornell-diffuse-{}-0.3s-0.exr",
            photonmap::Method::DEFAULT.short_name()
        )))
        .arg(&ref_path)
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let compare_relmse: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("relmse:"))
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!(
        (csv_relmse - compare_relmse).abs() <= 1e-6 * compare_relmse,
        "csv {csv_relmse} vs compare {compare_relmse}"
    );
    let png = std::fs::read(&plot).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn merged_pass_ranges_equal_a_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let common = [
        "--method",
        "pm",
        "--width",
        "40",
        "--height",
        "30",
        "--seed",
        "4",
        "--global-photons",
        "20000",
        "--caustic-photons",
        "20000",
    ];
    let render = |extra: &[&str], out: &str| {
        succeeds(bin().arg("render").args(common).args(extra).arg("-o").arg(d.join(out)));
    };
    render(&["--pass-range", "0..4"], "whole.exr");
    render(&["--pass-range", "0..2"], "a.exr");
    render(&["--pass-range", "2..4"], "b.exr");
    succeeds(
        bin()
            .arg("merge")
            .arg(d.join("a.exr"))
            .arg(d.join("b.exr"))
            .arg("-o")
            .arg(d.join("merged.exr")),
    );
    let whole = photonmap::image_io::read_image(&d.join("whole.exr")).unwrap();
    let merged = photonmap::image_io::read_image(&d.join("merged.exr")).unwrap();
    // Equal up to float rounding of the intermediate EXRs.
    for (a, b) in whole.pixels.iter().zip(&merged.pixels) {
        assert!(
            (*a - *b).abs().max_element() <= 1e-5 * a.max_element().max(1e-3),
            "{a:?} vs {b:?}"
        );
    }
    assert!(
        std::fs::read_to_string(d.join("merged.exr.json"))
            .unwrap()
            .contains("\"passes\": 4")
    );
    // Overlapping ranges are refused.
    let o = bin()
        .arg("merge")
        .arg(d.join("a.exr"))
        .arg(d.join("whole.exr"))
        .arg("-o")
        .arg(d.join("bad.exr"))
        .output()
        .unwrap();
    assert!(!o.status.success());
}

#[test]
fn closed_stdout_is_not_a_crash() {
    use std::process::Stdio;
    let mut child = bin()
        .arg("info")
        .arg(scenes().join("cornell-glass.gltf"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // like `photonmap info x | head -0`
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.status.success());
}

#[test]
fn ctrl_c_stops_cleanly_and_writes_what_was_rendered() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("interrupted.exr");
    let child = bin()
        .args([
            "render", "--method", "pt", "--spp", "100000", "--width", "32", "--height", "24", "-o",
        ])
        .arg(&out_path)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Let a few passes finish, then SIGINT as a terminal's Ctrl-C would.
    std::thread::sleep(std::time::Duration::from_secs(3));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}: {err}", out.status);
    assert!(err.contains("writing what was accumulated"), "{err}");
    let img = photonmap::image_io::read_image(&out_path).expect("a complete image was written");
    assert_eq!((img.width, img.height), (32, 24));
    assert!(img.mean().x > 0.0 && img.pixels.iter().all(|p| p.is_finite()));
    // No temporary file is left beside it.
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

#[test]
fn photon_budgets_that_cannot_fit_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin()
        .args([
            "render",
            "--method",
            "pm",
            "--global-photons",
            "100000000000",
            "--passes",
            "1",
            "-o",
        ])
        .arg(dir.path().join("x.exr"))
        .output()
        .unwrap();
    assert_clean_error(out, "more than the");
}

#[test]
fn aov_files_are_every_component_and_sum_to_the_image() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    succeeds(
        bin()
            .args([
                "render", "--method", "pm", "--passes", "2", "--width", "40", "--height", "30",
            ])
            .args(["--global-photons", "20000", "--caustic-photons", "20000", "--aov"])
            .arg(d.join("aov"))
            .arg("-o")
            .arg(d.join("beauty.exr")),
    );
    let beauty = photonmap::image_io::read_image(&d.join("beauty.exr")).unwrap();
    let parts: Vec<_> = photonmap::integrator::Component::ALL
        .iter()
        .map(|c| {
            let p = d.join("aov").join(format!("{}.exr", c.name()));
            photonmap::image_io::read_image(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        })
        .collect();
    // The default scene has a mirror and glass: the specular chain is not empty.
    assert!(parts[4].mean().max_element() > 0.0, "specular_chain is black");
    for (i, b) in beauty.pixels.iter().enumerate() {
        let sum: photonmap::Rgb = parts.iter().map(|p| p.pixels[i]).sum();
        assert!(
            (sum - *b).abs().max_element() <= 1e-4 * b.max_element().max(1e-3),
            "pixel {i}: components {sum:?} vs image {b:?}"
        );
    }
}

#[test]
fn out_of_range_settings_are_refused_with_the_shared_message() {
    for (flag, value, message) in [
        ("--alpha", "1.5", "--alpha"),
        ("--k-global", "0", "--k-global"),
        ("--global-radius=-1", "", "--global-radius"),
        ("--glossy-threshold", "2", "--glossy-threshold"),
    ] {
        let out = bin()
            .args(["render", "--method", "pm", flag])
            .args((!value.is_empty()).then_some(value))
            .args(["-o", "x.exr"])
            .output()
            .unwrap();
        assert_clean_error(out, message);
    }
    let out = bin().args(["render", "--spp", "0", "-o", "x.exr"]).output().unwrap();
    assert_clean_error(out, "at least 1 sample");
}

/// Renders `scene` with pt at 32×24, 16 spp, plus `extra` flags; returns
/// stderr and the image.
fn render_with(dir: &Path, scene: &Path, extra: &[&std::ffi::OsStr]) -> (String, photonmap::Image) {
    let exr = dir.join("env-test.exr");
    let out = succeeds(
        bin()
            .arg("render")
            .arg(scene)
            .args(["--method", "pt", "--spp", "16", "--width", "32", "--height", "24", "-o"])
            .arg(&exr)
            .args(extra),
    );
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    (err, photonmap::image_io::read_image(&exr).unwrap())
}

#[test]
fn a_file_without_lights_is_lit_by_a_white_environment_unless_told_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // cornell-diffuse with its emitter turned off.
    let scene = edited_diffuse_box(d, "dark", |json| {
        for m in json["materials"].as_array_mut().unwrap() {
            m["emissiveFactor"] = serde_json::json!([0.0, 0.0, 0.0]);
        }
    });

    let (err, lit) = render_with(d, &scene, &[]);
    assert!(err.contains("no light") && err.contains("--env none"), "{err}");
    assert!(lit.mean().min_element() > 0.0);
    let (_, dark) = render_with(d, &scene, &["--env".as_ref(), "none".as_ref()]);
    assert_eq!(dark.mean().max_element(), 0.0);

    // A constant map of 2 at strength ½ is the white default again.
    let map = d.join("grey.exr");
    let texels = photonmap::Image {
        width: 8,
        height: 4,
        pixels: vec![photonmap::glam::Vec3::splat(2.0); 32],
    };
    photonmap::image_io::write_image(&map, &texels, 0.0).unwrap();
    let (_, mapped) = render_with(
        d,
        &scene,
        &[
            "--env".as_ref(),
            map.as_os_str(),
            "--env-strength".as_ref(),
            "0.5".as_ref(),
        ],
    );
    let ratio = mapped.mean() / lit.mean();
    assert!((ratio - 1.0).abs().max_element() < 0.1, "{ratio}");

    // A missing map is a clear error naming it.
    let out = bin()
        .arg("render")
        .arg(&scene)
        .args(["--spp", "1", "--env"])
        .arg(d.join("missing.hdr"))
        .args(["-o"])
        .arg(d.join("x.exr"))
        .output()
        .unwrap();
    assert_clean_error(out, "missing.hdr");

    // The built-in sun and sky lights it through its open front; a sun
    // below the horizon is refused, naming the flag.
    let (_, sky) = render_with(d, &scene, &["--env".as_ref(), "sky".as_ref()]);
    assert!(sky.mean().min_element() > 0.0, "{}", sky.mean());
    let out = bin()
        .arg("render")
        .arg(&scene)
        .args(["--spp", "1", "--env", "sky", "--sun-elevation", "-5", "-o"])
        .arg(d.join("x.exr"))
        .output()
        .unwrap();
    assert_clean_error(out, "--sun-elevation");
}

/// cornell-diffuse with a second camera ("side"), written into `dir`.
fn two_camera_scene(dir: &Path) -> PathBuf {
    let src = scenes().join("cornell-diffuse.gltf");
    let mut doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&src).unwrap()).unwrap();
    let node = doc["nodes"].as_array().unwrap().len();
    doc["nodes"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"name": "side", "camera": 0, "translation": [0.6, 1.0, 3.9]}));
    doc["scenes"][0]["nodes"].as_array_mut().unwrap().push(node.into());
    let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
    std::fs::copy(scenes().join(&uri), dir.join(&uri)).unwrap();
    let out = dir.join("two.gltf");
    std::fs::write(&out, serde_json::to_vec(&doc).unwrap()).unwrap();
    out
}

/// `photonmap slurm --cameras all` without Slurm: the array script, run by
/// bash for each task index as sbatch would, and then the merge script,
/// give one image per camera, each equal to that camera's one-machine
/// render of the same passes (scripts/slurm-smoke.sh runs them on Slurm).
#[test]
fn slurm_scripts_render_every_camera_in_pieces_that_merge_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = two_camera_scene(d);
    let flags = ["--method", "pt", "--width", "32", "--height", "24", "--seed", "9"];
    let o = succeeds(
        bin()
            .arg("slurm")
            .arg(&scene)
            .args(flags)
            .args(["--passes", "6", "--tasks", "3", "--cameras", "all", "-o"])
            .arg(d.join("f.exr")),
    );
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(printed.contains("#SBATCH --array=0-5"), "{printed}");
    let parts = d.join("f.parts");
    for task in 0..6 {
        succeeds(
            Command::new("bash")
                .arg(parts.join("render.sbatch"))
                .env("SLURM_ARRAY_TASK_ID", task.to_string()),
        );
    }
    succeeds(Command::new("bash").arg(parts.join("merge.sbatch")));
    let mut images = Vec::new();
    for camera in ["camera", "side"] {
        let one = d.join(format!("one-{camera}.exr"));
        succeeds(
            bin()
                .arg("render")
                .arg(&scene)
                .args(flags)
                .args(["--camera", camera, "--spp", "6", "-o"])
                .arg(&one),
        );
        let whole = photonmap::image_io::read_image(&one).unwrap();
        let merged = photonmap::image_io::read_image(&d.join(format!("f-{camera}.exr"))).unwrap();
        for (a, b) in whole.pixels.iter().zip(&merged.pixels) {
            assert!(
                (*a - *b).abs().max_element() <= 1e-5 * a.max_element().max(1e-3),
                "{camera}: {a:?} vs {b:?}"
            );
        }
        images.push(merged.pixels);
    }
    assert_ne!(images[0], images[1], "each camera has its own view");
    // Run again, every piece is there: each task skips.
    let o = Command::new("bash")
        .arg(parts.join("render.sbatch"))
        .env("SLURM_ARRAY_TASK_ID", "4")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("of this render: skipped"));
    // One named camera without --cameras: its tasks render through it, to -o.
    let o = bin()
        .arg("slurm")
        .arg(&scene)
        .args(["--camera", "side", "--passes", "2", "--tasks", "1", "-o"])
        .arg(d.join("g.exr"))
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(
        printed.contains("0) piece=(--camera side --pass-range 0..2"),
        "{printed}"
    );
    let merged_to = format!("-o {}\n", d.join("g.exr").display());
    assert!(printed.contains(&merged_to), "merged to -o itself: {printed}");
}

fn slurm_error(args: &[&str], path: &str) -> String {
    let o = bin()
        .arg("slurm")
        .arg(scenes().join("cornell-diffuse.gltf"))
        .args(args)
        .env("PATH", path)
        .output()
        .unwrap();
    assert!(!o.status.success(), "{args:?} was accepted");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn slurm_refuses_what_cannot_run_before_submitting() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.exr");
    let out = out.to_str().unwrap();
    let path = std::env::var("PATH").unwrap();
    let e = slurm_error(&["--passes", "3", "--tasks", "4", "-o", out], &path);
    assert!(e.contains("--tasks 4 is more than --passes 3"), "{e}");
    let e = slurm_error(&["--passes", "0", "--tasks", "1", "-o", out], &path);
    assert!(e.contains("--passes must be at least 1"), "{e}");
    let e = slurm_error(
        &["--passes", "4", "--tasks", "2", "--submit", "-o", out],
        "/nonexistent",
    );
    assert!(e.contains("no sbatch on PATH"), "{e}");
    let e = slurm_error(
        &["--passes", "4", "--tasks", "2", "--cameras", "nope", "-o", out],
        &path,
    );
    assert!(e.contains("no such camera"), "{e}");
    let e = slurm_error(&["--passes", "4", "--tasks", "2", "--alpha", "2", "-o", out], &path);
    assert!(e.contains("alpha"), "render's own checks run first: {e}");
    std::fs::write(dir.path().join("file"), b"").unwrap();
    let inside_a_file = dir.path().join("file/o.exr");
    let e = slurm_error(
        &["--passes", "4", "--tasks", "2", "-o", inside_a_file.to_str().unwrap()],
        &path,
    );
    assert!(e.contains("cannot be created"), "{e}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing was written");
}

#[test]
fn merge_refuses_gaps_and_pieces_of_other_renders_naming_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let render = |extra: &[&str], out: &str| {
        succeeds(
            bin()
                .arg("render")
                .arg(scenes().join("cornell-diffuse.gltf"))
                .args(["--method", "pt", "--width", "16", "--height", "12"])
                .args(extra)
                .arg("-o")
                .arg(d.join(out)),
        );
    };
    render(&["--pass-range", "0..2"], "a.exr");
    render(&["--pass-range", "3..4"], "c.exr");
    render(&["--pass-range", "2..3", "--seed", "7"], "b-seed7.exr");
    render(&["--pass-range", "2..3", "--max-bounces", "2"], "b-bounces.exr");
    render(&["--pass-range", "2..3"], "b.exr");
    let merge = |inputs: &[&str], extra: &[&str]| {
        let o = bin()
            .arg("merge")
            .args(inputs.iter().map(|i| d.join(i)))
            .args(extra)
            .arg("-o")
            .arg(d.join("m.exr"))
            .output()
            .unwrap();
        (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (ok, e) = merge(&["a.exr", "c.exr"], &[]);
    assert!(
        !ok && e.contains("passes 2..3 are missing") && e.contains("a.exr") && e.contains("c.exr"),
        "{e}"
    );
    let (ok, e) = merge(&["a.exr", "b-seed7.exr", "c.exr"], &[]);
    assert!(
        !ok && e.contains("b-seed7.exr is a piece of another render") && e.contains("seed 7"),
        "{e}"
    );
    let (ok, e) = merge(&["a.exr", "b-bounces.exr", "c.exr"], &[]);
    assert!(
        !ok && e.contains("b-bounces.exr") && e.contains("other settings"),
        "{e}"
    );
    let (ok, e) = merge(&["a.exr", "b.exr", "c.exr"], &["--passes", "6"]);
    assert!(!ok && e.contains("passes 4..6 are missing"), "{e}");
    let (ok, e) = merge(&["a.exr", "b.exr", "c.exr"], &["--passes", "3"]);
    assert!(!ok && e.contains("lies outside the render's passes 0..3"), "{e}");
    let (ok, e) = merge(&["c.exr", "a.exr", "b.exr"], &["--passes", "4"]);
    assert!(ok, "{e}");
}

/// `--skip-existing` as a re-submitted cluster job uses it: a piece these
/// very flags wrote over the same files is skipped before the scene loads;
/// the same piece asked for by other flags that make the same settings
/// (an exposure, which EXR pieces ignore) is skipped after the load's full
/// check; a scene file changed since is rendered again.
#[test]
fn skip_existing_skips_a_piece_without_loading_when_its_flags_and_files_match() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for f in ["cornell-diffuse.gltf", "cornell-diffuse.bin"] {
        std::fs::copy(scenes().join(f), d.join(f)).unwrap();
    }
    let scene = d.join("cornell-diffuse.gltf");
    let out = d.join("piece.exr");
    let render = |extra: &[&str]| {
        let o = succeeds(
            bin()
                .arg("render")
                .arg(&scene)
                .args([
                    "--method",
                    "pt",
                    "--width",
                    "16",
                    "--height",
                    "12",
                    "--pass-range",
                    "0..2",
                ])
                .args(extra)
                .arg("-o")
                .arg(&out),
        );
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    render(&[]);
    let first = std::fs::read(&out).unwrap();
    let e = render(&["--skip-existing", "--threads", "1"]);
    assert!(
        e.contains("of this render: skipped") && e.contains("the scene was not loaded"),
        "{e}"
    );
    let e = render(&["--skip-existing", "--exposure", "1"]);
    assert!(
        e.contains("of this render: skipped") && !e.contains("not loaded"),
        "another flag that leaves the settings alone: skipped by the full check, {e}"
    );
    assert_eq!(
        std::fs::read(&out).unwrap(),
        first,
        "skipping leaves the piece as it was"
    );
    let mut text = std::fs::read_to_string(&scene).unwrap();
    text.push('\n');
    std::fs::write(&scene, text).unwrap();
    let e = render(&["--skip-existing"]);
    assert!(
        e.contains("rendering again") && e.contains("another render") && !e.contains("skipped"),
        "{e}"
    );
}
