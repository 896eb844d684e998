//! The real binary in a real X window (Xvfb), drawn by wgpu on Mesa's
//! lavapipe: it must show a rendered image, and a click on a view button
//! must change it. Needs `Xvfb`, `xdotool` and ImageMagick's `import`
//! (Debian: `apt-get install xvfb xauth xdotool imagemagick
//! mesa-vulkan-drivers`, or `scripts/install-test-packages.sh`). Without
//! them the test says so and passes, unless `PHOTONMAP_REQUIRE_SYSTEM_TESTS`
//! is set (CI sets it), where a missing tool fails it.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn tool(name: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {name}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn output(cmd: &mut Command) -> Option<String> {
    let out = cmd.output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// Mean and standard deviation of luminance over the central part of
/// the image area (between the side panels).
fn centre_stats(png: &Path) -> (f64, f64) {
    let img = image::open(png).expect("screenshot readable").to_rgb8();
    let (w, h) = img.dimensions();
    let (x0, x1, y0, y1) = (w * 45 / 100, w * 55 / 100, h * 30 / 100, h * 80 / 100);
    let mut v = Vec::new();
    for y in y0..y1 {
        for x in x0..x1 {
            let p = img.get_pixel(x, y);
            v.push(0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64);
        }
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
    (mean, var.sqrt())
}

#[test]
fn the_window_shows_a_render_and_a_view_button_changes_it() {
    let missing: Vec<&str> = ["Xvfb", "xdotool", "import"].into_iter().filter(|t| !tool(t)).collect();
    if !missing.is_empty() {
        let msg = format!(
            "window smoke test needs {} (Debian packages: xvfb xauth xdotool imagemagick mesa-vulkan-drivers; \
             scripts/install-test-packages.sh installs them)",
            missing.join(", ")
        );
        assert!(std::env::var_os("PHOTONMAP_REQUIRE_SYSTEM_TESTS").is_none(), "{msg}");
        // Past the test harness's output capture, so a plain `cargo test` shows it.
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "SKIPPED: {msg}");
        return;
    }
    let display = format!(":{}", 40 + std::process::id() % 50);
    let _xvfb = Killed(
        Command::new("Xvfb")
            .args([display.as_str(), "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("starting Xvfb"),
    );
    std::thread::sleep(Duration::from_millis(500));
    let _viewer = Killed(
        Command::new(env!("CARGO_BIN_EXE_photonmap-viewer"))
            .args(["--window", "1100x700"])
            .env("DISPLAY", &display)
            .env_remove("WAYLAND_DISPLAY")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("starting the viewer"),
    );
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let shot = |name: &str, wid: &str| -> PathBuf {
        let p = dir.join(name);
        let ok = Command::new("import")
            .args(["-window", wid, p.to_str().expect("utf-8 path")])
            .env("DISPLAY", &display)
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "screenshot failed");
        p
    };
    let deadline = Instant::now() + Duration::from_secs(120);
    let wid = loop {
        assert!(Instant::now() < deadline, "the viewer window never appeared");
        if let Some(w) = output(
            Command::new("xdotool")
                .args(["search", "--name", "photonmap viewer"])
                .env("DISPLAY", &display),
        )
        .and_then(|s| s.lines().next().map(str::to_string))
        {
            break w;
        }
        std::thread::sleep(Duration::from_millis(250));
    };
    // Wait for a rendered image: the centre is not the flat background.
    let beauty = loop {
        assert!(Instant::now() < deadline, "no rendered image in the window");
        std::thread::sleep(Duration::from_secs(2));
        let p = shot("smoke-beauty.png", &wid);
        let (mean, sd) = centre_stats(&p);
        if sd > 3.0 && mean > 40.0 {
            break (mean, sd);
        }
    };
    // The "Caustic" quick view button (fixed layout: left panel, second row).
    let click = Command::new("xdotool")
        .args(["mousemove", "--window", &wid, "101", "84", "click", "1"])
        .env("DISPLAY", &display)
        .status()
        .is_ok_and(|s| s.success());
    assert!(click, "xdotool click failed");
    let caustic = loop {
        assert!(Instant::now() < deadline, "the view did not change after the click");
        std::thread::sleep(Duration::from_secs(1));
        let p = shot("smoke-caustic.png", &wid);
        let (mean, sd) = centre_stats(&p);
        // The caustic component alone is much darker than the beauty image.
        if mean < beauty.0 * 0.6 {
            break (mean, sd);
        }
    };
    eprintln!(
        "beauty centre mean {:.1} sd {:.1}; caustic view mean {:.1}",
        beauty.0, beauty.1, caustic.0
    );
}
