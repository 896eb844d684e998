//! Ray-casting throughput on each kit scene: closest hit and occlusion, for
//! coherent camera rays and incoherent photon-like rays (random origins on
//! surfaces, uniformly random directions).
//!
//! `cargo bench -p photonmap --bench rays`: criterion reports per case, then
//! one line per case `rays <scene> <kind> mrays_per_s=<x>` (single thread,
//! best of 5 timed batches). `RAYS_BENCH_ONLY=cornell-glass` runs one scene.
//!
//! `bounds-accel-closest` is `../shared/tools/embree_rays.py`'s workload
//! (origins uniform in the scene's bounds, uniform directions, the BVH's
//! closest hit and nothing else): the like-for-like comparison with Embree.
//! The other cases go through `Scene::intersect`, which also builds the
//! surface attributes a renderer needs at a hit.

use criterion::{Criterion, Throughput};
use photonmap::Scene;
use photonmap::geometry::{Ray, offset_ray_origin};
use photonmap::glam::Vec2;
use photonmap::rng::Rng;
use photonmap::sampling::uniform_sphere;
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

const RAYS: usize = 100_000;

fn camera_rays(scene: &Scene) -> Vec<Ray> {
    let (w, h) = (320u32, 240u32);
    let mut rng = Rng::for_key(1, 0, 0);
    (0..RAYS)
        .map(|i| {
            let (x, y) = ((i as u32) % w, (i as u32 / w) % h);
            scene
                .camera
                .generate_ray(Vec2::new(x as f32, y as f32) + rng.uniform2(), (w, h))
        })
        .collect()
}

/// Rays from surface points (first hits of camera rays, offset) in random directions.
fn incoherent_rays(scene: &Scene) -> Vec<Ray> {
    let mut rng = Rng::for_key(2, 0, 0);
    let cams = camera_rays(scene);
    let mut out = Vec::with_capacity(RAYS);
    let mut i = 0;
    while out.len() < RAYS && i < 10 * RAYS {
        let r = cams[(rng.next_u32() as usize) % cams.len()];
        i += 1;
        if let Some(hit) = scene.intersect(&r) {
            let mut d = uniform_sphere(rng.uniform2());
            if d.dot(hit.n_geo) * r.dir.dot(hit.n_geo) > 0.0 {
                d = -d; // leave on the side the camera ray came from
            }
            let n = if d.dot(hit.n_geo) > 0.0 { hit.n_geo } else { -hit.n_geo };
            out.push(Ray::new(offset_ray_origin(hit.p, n, hit.offset_scale), d));
        }
    }
    out
}

/// Origins uniform in the scene's bounds, directions uniform on the sphere.
fn bounds_rays(scene: &Scene) -> Vec<Ray> {
    let mut rng = Rng::for_key(3, 0, 0);
    let b = scene.bounds;
    (0..RAYS)
        .map(|_| {
            let u = photonmap::glam::Vec3::new(rng.uniform(), rng.uniform(), rng.uniform());
            Ray::new(b.min + (b.max - b.min) * u, uniform_sphere(rng.uniform2()))
        })
        .collect()
}

fn accel_closest(scene: &Scene, rays: &[Ray]) -> usize {
    rays.iter().filter(|r| scene.accel.intersect(r).is_some()).count()
}

fn closest(scene: &Scene, rays: &[Ray]) -> usize {
    rays.iter().filter(|r| scene.intersect(r).is_some()).count()
}

fn occlusion(scene: &Scene, rays: &[Ray]) -> usize {
    rays.iter().filter(|r| scene.occluded(r.origin, r.dir, 10.0)).count()
}

fn mrays_per_s(f: impl Fn() -> usize, n: usize) -> f64 {
    let best = (0..5)
        .map(|_| {
            let s = Instant::now();
            black_box(f());
            s.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    n as f64 / best / 1e6
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500))
        .configure_from_args();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes");
    let mut summary = Vec::new();
    let only = std::env::var("RAYS_BENCH_ONLY").ok();
    for name in ["cornell-diffuse", "cornell-glass", "point-caustic", "sds"] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let scene = photonmap::load_scene(&dir.join(format!("{name}.gltf"))).expect("kit scene loads");
        let sets = [("camera", camera_rays(&scene)), ("incoherent", incoherent_rays(&scene))];
        let mut g = c.benchmark_group(format!("rays/{name}"));
        for (kind, rays) in &sets {
            g.throughput(Throughput::Elements(rays.len() as u64));
            g.bench_function(format!("{kind}-closest"), |b| b.iter(|| closest(&scene, rays)));
            g.bench_function(format!("{kind}-occlusion"), |b| b.iter(|| occlusion(&scene, rays)));
            summary.push((
                name,
                format!("{kind}-closest"),
                mrays_per_s(|| closest(&scene, rays), rays.len()),
            ));
            summary.push((
                name,
                format!("{kind}-occlusion"),
                mrays_per_s(|| occlusion(&scene, rays), rays.len()),
            ));
            summary.push((
                name,
                format!("{kind}-accel-closest"),
                mrays_per_s(|| accel_closest(&scene, rays), rays.len()),
            ));
        }
        let bounds = bounds_rays(&scene);
        g.throughput(Throughput::Elements(bounds.len() as u64));
        g.bench_function("bounds-accel-closest", |b| b.iter(|| accel_closest(&scene, &bounds)));
        summary.push((
            name,
            "bounds-accel-closest".to_string(),
            mrays_per_s(|| accel_closest(&scene, &bounds), bounds.len()),
        ));
        g.finish();
    }
    c.final_summary();
    for (scene, kind, m) in summary {
        println!("rays {scene} {kind} mrays_per_s={m:.2}");
    }
}
