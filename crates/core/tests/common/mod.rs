//! Helpers the core's integration tests share.

use photonmap::{Image, Scene};
use std::path::Path;

/// A kit scene from `tests/scenes` and its reference box-filtered down by
/// `factor` (the tests render small images).
pub fn kit(name: &str, factor: u32) -> (Scene, Image) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes");
    let scene = photonmap::load_scene(&dir.join(format!("{name}.gltf"))).unwrap();
    let reference = photonmap::image_io::read_image(&dir.join(format!("{name}.ref.exr")))
        .unwrap()
        .downsample(factor);
    (scene, reference)
}

/// Largest per-channel relative difference of the image means.
pub fn mean_error(a: &Image, b: &Image) -> f64 {
    let (ma, mb) = (a.mean(), b.mean());
    ((ma - mb).abs() / mb).max_element()
}
