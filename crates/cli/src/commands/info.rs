//! `photonmap info`.

use anyhow::Result;
use clap::Args;
use photonmap::integrator::ProgressiveRender;
use photonmap::scene::Light;
use photonmap::{Method, RenderSettings, Scene};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// glTF 2.0 scene (.gltf or .glb). Omit for the embedded default scene.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub env: super::EnvArgs,
}

/// A material in a few words.
fn material_kind(m: &photonmap::material::Material) -> String {
    if m.is_transmissive() {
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
    }
}

/// What `render --method pm` does on this scene by default: photons per
/// pass, the automatic first-pass radii (from pass 0's photons, seed 1) and
/// whether final gathering is needed.
fn photon_mapping_summary(o: &mut String, scene: &Scene) -> Result<()> {
    let settings = RenderSettings::for_scene(scene, Method::PhotonMapper);
    let budget = settings.photon_mapper.photons;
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
    if scene.lights.is_empty() || scene.stats.triangles == 0 {
        return Ok(());
    }
    let mut render = ProgressiveRender::new(scene, settings)?;
    let photons = render.prepare_photons();
    let (g, c) = photons.radii();
    let caustic = if scene.caustics_possible() {
        format!(", caustic {c:.4}")
    } else {
        String::new()
    };
    outln!(o, "pm initial radii (auto, seed 1): gather {g:.4}{caustic}");
    let gathering = if photons.gathering_skipped() {
        "skipped (no indirect diffuse light)"
    } else {
        "needed"
    };
    outln!(o, "final gathering: {gathering}");
    Ok(())
}

pub fn run(args: InfoArgs) -> Result<()> {
    let mut o = String::new();
    let scene = super::load_scene(args.scene.as_deref(), &args.env)?;
    geometry_summary(&mut o, &scene);
    light_summary(&mut o, &scene);
    view_summary(&mut o, &scene);
    photon_mapping_summary(&mut o, &scene)?;
    super::emit(&o)
}

/// Triangles, instancing, the BVH's size, materials.
fn geometry_summary(o: &mut String, scene: &Scene) {
    let s = &scene.stats;
    outln!(o, "scene: {}", scene.name);
    outln!(o, "triangles: {}", s.triangles);
    if s.instances > 0 {
        outln!(
            o,
            "instancing: {} of them are {} placements of shared meshes, stored once ({} triangles stored in all)",
            s.instanced_triangles,
            s.instances,
            scene.accel.len()
        );
    }
    let bvh = scene.accel.memory_bytes();
    outln!(
        o,
        "BVH with triangles: {:.1} MB ({:.0} B per stored triangle)",
        bvh as f64 / 1e6,
        bvh as f64 / scene.accel.len().max(1) as f64
    );
    if s.dropped_triangles > 0 {
        outln!(o, "dropped degenerate triangles: {}", s.dropped_triangles);
    }
    outln!(o, "materials: {}", scene.materials().len());
    for m in scene.materials() {
        outln!(o, "  {}: {}", m.name, material_kind(m));
    }
}

/// Lights, the environment, their power.
fn light_summary(o: &mut String, scene: &Scene) {
    let s = &scene.stats;
    outln!(
        o,
        "lights: {} ({} emissive triangles, {} point, {} spot, {} directional)",
        scene.lights.len(),
        s.emissive_triangles,
        s.point_lights,
        s.spot_lights,
        s.directional_lights
    );
    if let Some(env) = scene.light_sampler.environment() {
        let r = scene.bounds.radius().max(1e-3);
        let what = if scene.default_environment {
            "uniform white (the file has no light; --env none turns it off)"
        } else {
            "map"
        };
        outln!(o, "environment: {what}, power into the scene {:.4}", env.power(r));
    }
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
}

/// Bounds, cameras, image size, what the photon maps will find.
fn view_summary(o: &mut String, scene: &Scene) {
    let s = &scene.stats;
    let b = scene.bounds;
    if b.is_empty() {
        outln!(o, "bounds: empty");
    } else {
        outln!(o, "bounds: min {:.4?} max {:.4?}", b.min.to_array(), b.max.to_array());
    }
    // Every camera by the name `render --camera` and `slurm --cameras` take.
    for (name, c) in &scene.cameras {
        outln!(
            o,
            "camera {name:?}: position {:.4?}, looking along {:.4?}, vertical fov {:.2} deg",
            c.position.to_array(),
            c.forward().to_array(),
            c.yfov.to_degrees()
        );
    }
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
}
