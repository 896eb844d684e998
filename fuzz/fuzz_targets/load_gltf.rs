//! The glTF/GLB loader on arbitrary bytes: it must return `Ok` or a
//! `LoadError`, never panic, and what loads must build into a `Scene`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(desc) = photonmap::scene::load_gltf_slice(data, None, Path::new("fuzz.glb"), "fuzz") {
        let _ = photonmap::Scene::build(desc);
    }
});
