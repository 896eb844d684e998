//! Frame times of the real app while the worker renders the default scene
//! on all cores, and the time to its first image. A benchmark, not a test:
//! the numbers depend on the machine.
//!
//! `cargo bench -p photonmap-viewer --bench frame_time` (needs a Vulkan
//! driver: Mesa's lavapipe works). Prints one summary line per quantity.

use egui_kittest::Harness;
use photonmap_viewer::{LoadedScene, Startup, ViewerApp};
use std::time::{Duration, Instant};

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let frames: usize = std::env::var("FRAMES").ok().and_then(|s| s.parse().ok()).unwrap_or(300);
    let mut h: Harness<'static, ViewerApp> = Harness::builder()
        .with_size(eframe::egui::Vec2::new(1280.0, 800.0))
        .wgpu()
        .build_eframe(|cc| {
            ViewerApp::new(
                cc,
                Startup {
                    scene: LoadedScene::default_scene(),
                    render: true,
                    open: None,
                },
            )
        });
    // Time to first image: frames at display rate until a pass is shown.
    let start = Instant::now();
    while h.state().stats().first_image.is_none() {
        h.step();
        std::thread::sleep(Duration::from_millis(16));
        assert!(start.elapsed() < Duration::from_secs(120), "no image");
    }
    let first = h.state().stats().first_image.expect("set");
    // Frames while rendering: each step runs the app's UI and tessellates;
    // `render()` also draws it with wgpu as a window would.
    let mut step = Vec::with_capacity(frames);
    let mut draw = Vec::with_capacity(frames);
    let passes0 = h.state().stats().passes;
    let t0 = Instant::now();
    for i in 0..frames {
        let t = Instant::now();
        h.step();
        step.push(t.elapsed().as_secs_f64() * 1e3);
        if i % 10 == 0 {
            let t = Instant::now();
            let _ = h.render();
            draw.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let passes = h.state().stats().passes - passes0;
    println!(
        "time to first image (default scene, preview pass): {:.0} ms",
        first.as_secs_f64() * 1e3
    );
    println!(
        "UI frame while rendering ({} frames, {passes} passes finished meanwhile in {wall:.1} s): mean {:.2} ms, p50 {:.2}, p95 {:.2}, max {:.2}",
        step.len(),
        step.iter().sum::<f64>() / step.len() as f64,
        percentile(&mut step.clone(), 0.5),
        percentile(&mut step.clone(), 0.95),
        percentile(&mut step, 1.0),
    );
    println!(
        "wgpu draw of a frame (lavapipe, software): mean {:.1} ms, p95 {:.1}",
        draw.iter().sum::<f64>() / draw.len().max(1) as f64,
        percentile(&mut draw, 0.95),
    );
}
