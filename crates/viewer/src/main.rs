//! `photonmap-viewer [SCENE]`: opens the interactive viewer.

use anyhow::Result;
use clap::Parser;
use photonmap_viewer::{LoadedScene, Startup, ViewerApp};
use std::path::PathBuf;

/// Interactive progressive photon-mapping viewer.
///
/// Opens SCENE (a glTF 2.0 .gltf or .glb file), or the embedded default
/// scene, and refines the image while you watch. Drag to orbit, right-drag
/// to pan, scroll to zoom, WASD/QE to fly; File → Open or drop a file on the
/// window to load another scene.
#[derive(Parser)]
#[command(name = "photonmap-viewer", version)]
struct Args {
    /// Scene to open (.gltf or .glb); the embedded default scene if absent.
    scene: Option<PathBuf>,
    /// Window size in logical pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x800", value_parser = parse_size)]
    window: (f32, f32),
}

fn parse_size(s: &str) -> Result<(f32, f32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, got {s:?}"))?;
    let w: f32 = w.trim().parse().map_err(|_| format!("bad width in {s:?}"))?;
    let h: f32 = h.trim().parse().map_err(|_| format!("bad height in {s:?}"))?;
    if !(w >= 200.0 && h >= 150.0 && w <= 16384.0 && h <= 16384.0) {
        return Err(format!("window size {s:?} out of range (200x150 to 16384x16384)"));
    }
    Ok((w, h))
}

fn main() -> Result<()> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let args = Args::parse();
    // A scene given on the command line that fails to load is reported in
    // the window, over the default scene, like a failed File → Open.
    let startup = Startup {
        scene: LoadedScene::default_scene(),
        render: true,
        open: args.scene,
    };
    let options = eframe::NativeOptions {
        viewport: eframe::egui::ViewportBuilder::default()
            .with_inner_size([args.window.0, args.window.1])
            .with_title("photonmap viewer")
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "photonmap-viewer",
        options,
        Box::new(|cc| Ok(Box::new(ViewerApp::new(cc, startup)))),
    )
    .map_err(|e| anyhow::anyhow!("could not open the viewer window: {e}"))
}
