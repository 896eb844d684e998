//! `photonmap info`.

use anyhow::Result;
use clap::Args;
use photonmap::scene::Light;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// glTF 2.0 scene (.gltf or .glb). Omit for the embedded default scene.
    pub scene: Option<PathBuf>,
}

pub fn run(args: InfoArgs) -> Result<()> {
    let scene = super::load_scene(args.scene.as_deref())?;
    let s = &scene.stats;
    println!("scene: {}", scene.name);
    println!("triangles: {}", s.triangles);
    if s.dropped_triangles > 0 {
        println!("dropped degenerate triangles: {}", s.dropped_triangles);
    }
    println!("materials: {}", scene.materials.len());
    for m in &scene.materials {
        let kind = if m.is_transmissive() {
            format!("glass (ior {})", m.ior)
        } else if m.is_ideal_specular() {
            "mirror (ideal specular)".to_string()
        } else if m.is_emissive() {
            format!("emitter (radiance {:.3?})", m.emission.to_array())
        } else if m.metallic <= 0.0 && m.specular <= 0.0 {
            format!("diffuse (albedo {:.3?})", m.base_color.to_array())
        } else {
            format!(
                "metallic-roughness (metallic {}, roughness {})",
                m.metallic, m.roughness
            )
        };
        println!("  {}: {kind}", m.name);
    }
    println!(
        "lights: {} ({} emissive triangles, {} point, {} spot, {} directional)",
        scene.lights.len(),
        s.emissive_triangles,
        s.point_lights,
        s.spot_lights,
        s.directional_lights
    );
    let total = scene.lights.iter().map(|l| l.power(&scene.bounds)).sum::<f32>() + 0.0;
    let emissive_power = scene
        .lights
        .iter()
        .filter(|l| matches!(l, Light::Triangle { .. }))
        .map(|l| l.power(&scene.bounds))
        .sum::<f32>()
        + 0.0;
    println!("total light power (luminance): {total:.4} (area lights {emissive_power:.4})");
    let b = scene.bounds;
    if b.is_empty() {
        println!("bounds: empty");
    } else {
        println!("bounds: min {:.4?} max {:.4?}", b.min.to_array(), b.max.to_array());
    }
    let c = &scene.camera;
    println!(
        "camera: position {:.4?}, looking along {:.4?}, vertical fov {:.2} deg",
        c.position.to_array(),
        c.forward().to_array(),
        c.yfov.to_degrees()
    );
    let (w, h) = scene.default_image_size();
    println!("image size: {w}x{h}");
    println!(
        "specular surfaces: {}",
        if scene.has_specular() {
            format!("yes ({} triangles)", s.specular_triangles)
        } else {
            "none (a caustic map would stay empty)".to_string()
        }
    );
    println!(
        "emitters: {}",
        if scene.lights.is_empty() {
            "none (the image will be black)"
        } else {
            "yes"
        }
    );
    Ok(())
}
