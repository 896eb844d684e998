//! `photonmap info`.

use anyhow::Result;
use clap::Args;
use photonmap::scene::Light;
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// glTF 2.0 scene (.gltf or .glb). Omit for the embedded default scene.
    pub scene: Option<PathBuf>,
}

pub fn run(args: InfoArgs) -> Result<()> {
    let mut o = String::new();
    let scene = super::load_scene(args.scene.as_deref())?;
    let s = &scene.stats;
    outln!(o, "scene: {}", scene.name);
    outln!(o, "triangles: {}", s.triangles);
    if s.dropped_triangles > 0 {
        outln!(o, "dropped degenerate triangles: {}", s.dropped_triangles);
    }
    outln!(o, "materials: {}", scene.materials.len());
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
        outln!(o, "  {}: {kind}", m.name);
    }
    outln!(
        o,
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
    outln!(
        o,
        "total light power (luminance): {total:.4} (area lights {emissive_power:.4})"
    );
    let b = scene.bounds;
    if b.is_empty() {
        outln!(o, "bounds: empty");
    } else {
        outln!(o, "bounds: min {:.4?} max {:.4?}", b.min.to_array(), b.max.to_array());
    }
    let c = &scene.camera;
    outln!(
        o,
        "camera: position {:.4?}, looking along {:.4?}, vertical fov {:.2} deg",
        c.position.to_array(),
        c.forward().to_array(),
        c.yfov.to_degrees()
    );
    let (w, h) = scene.default_image_size();
    outln!(o, "image size: {w}x{h}");
    outln!(
        o,
        "specular surfaces: {}",
        if scene.has_specular() {
            format!("yes ({} triangles)", s.specular_triangles)
        } else {
            "none (a caustic map would stay empty)".to_string()
        }
    );
    outln!(
        o,
        "emitters: {}",
        if scene.lights.is_empty() {
            "none (the image will be black)"
        } else {
            "yes"
        }
    );
    // What `render --method pm` traces each pass by default.
    let budget = photonmap::integrator::PhotonMapperSettings::for_scene(&scene).photons;
    outln!(
        o,
        "pm photons per pass (default): global {} photon paths",
        budget.global_photons
    );
    if scene.caustics_possible() {
        outln!(
            o,
            "caustic map: {} photon paths per pass, aimed at {} specular object(s)",
            budget.caustic_photons,
            scene.specular_bounds.len()
        );
    } else {
        outln!(
            o,
            "caustic map: skipped (no specular surface reachable from a light): no caustic photons traced"
        );
    }
    if !scene.lights.is_empty() && s.triangles > 0 {
        // One pilot pass of photons (as `render --method pm` traces first).
        let pm = photonmap::integrator::PhotonMapperSettings::for_scene(&scene);
        let pilot = photonmap::integrator::trace_pass_maps(&scene, &pm, 1, 0);
        let (g, c) = photonmap::integrator::initial_radii(&scene, &pm, 1, scene.default_image_size(), &pilot);
        outln!(
            o,
            "pm initial radii (auto, seed 1): gather {g:.4}{}",
            if scene.caustics_possible() {
                format!(", caustic {c:.4}")
            } else {
                String::new()
            }
        );
        outln!(
            o,
            "final gathering: {}",
            if pilot.no_indirect_light() {
                "skipped (no indirect diffuse light)"
            } else {
                "needed"
            }
        );
    }
    super::emit(&o)
}
