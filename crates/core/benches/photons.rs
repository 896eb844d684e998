//! Photon tracing throughput, map build, and radiance-estimate cost.
//!
//! `cargo bench -p photonmap --bench photons`: criterion per case, then
//! summary lines `photons <scene> <map> photons_per_s=<x> stored=<n>`,
//! `photons <scene> <map> build_ms=<x> memory_mb=<y>` and
//! `estimate <scene> k=<k> ns_per_estimate=<x>` (all threads).
//! `PHOTONS_BENCH_ONLY=cornell-glass` runs one scene.

use criterion::{Criterion, Throughput};
use photonmap::Rgb;
use photonmap::estimate::{EstimateSettings, radiance_estimate};
use photonmap::glam::Vec3;
use photonmap::photon::{MapKind, PhotonMap, TraceSettings, trace_photons};
use photonmap::spatial::KnnHeap;
use rayon::prelude::*;
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

const EMITTED: u64 = 200_000;

fn best_secs(f: impl Fn()) -> f64 {
    (0..3)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500))
        .configure_from_args();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes");
    let mut summary = Vec::new();
    let only = std::env::var("PHOTONS_BENCH_ONLY").ok();
    for name in ["cornell-diffuse", "cornell-glass", "point-caustic", "sds"] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let scene = photonmap::load_scene(&dir.join(format!("{name}.gltf"))).expect("kit scene loads");
        let mut g = c.benchmark_group(format!("photons/{name}"));
        g.throughput(Throughput::Elements(EMITTED));
        for kind in [MapKind::Global, MapKind::Caustic] {
            let s = TraceSettings {
                emitted: EMITTED,
                max_bounces: 64,
                seed: 1,
                glossy_threshold: 0.0,
            };
            let label = format!("{kind:?}").to_lowercase();
            let out = trace_photons(&scene, kind, &s);
            if out.emitted == 0 {
                summary.push(format!("photons {name} {label} skipped (no specular surfaces)"));
                continue;
            }
            g.bench_function(format!("trace-{label}"), |b| {
                b.iter(|| black_box(trace_photons(&scene, kind, &s)))
            });
            let t = best_secs(|| {
                black_box(trace_photons(&scene, kind, &s));
            });
            summary.push(format!(
                "photons {name} {label} photons_per_s={:.0} stored={}",
                EMITTED as f64 / t,
                out.photons.len()
            ));
            let tb = best_secs(|| {
                black_box(PhotonMap::build(&out.photons, out.emitted));
            });
            let map = PhotonMap::build(&out.photons, out.emitted);
            summary.push(format!(
                "photons {name} {label} build_ms={:.2} memory_mb={:.2}",
                tb * 1e3,
                map.memory_bytes() as f64 / 1e6
            ));
            if kind == MapKind::Global {
                // Estimates at the stored photons' own positions (on surfaces).
                let queries: Vec<[f32; 3]> = out
                    .photons
                    .iter()
                    .step_by(out.photons.len().div_ceil(50_000).max(1))
                    .map(|p| p.position)
                    .collect();
                for k in [50usize, 100, 200] {
                    let settings = EstimateSettings {
                        k,
                        ..EstimateSettings::default()
                    };
                    let run = || {
                        let s: f32 = queries
                            .par_iter()
                            .map_init(
                                || KnnHeap::new(k),
                                |heap, q| {
                                    radiance_estimate(
                                        &map,
                                        Vec3::from(*q),
                                        Vec3::Y,
                                        |_| Rgb::splat(0.3),
                                        &settings,
                                        heap,
                                    )
                                    .radiance
                                    .x
                                },
                            )
                            .sum();
                        black_box(s);
                    };
                    g.bench_function(format!("estimate-k{k}"), |b| b.iter(run));
                    let t = best_secs(run);
                    summary.push(format!(
                        "estimate {name} k={k} ns_per_estimate={:.0}",
                        t * 1e9 / queries.len() as f64
                    ));
                }
            }
        }
        g.finish();
    }
    c.final_summary();
    for l in summary {
        println!("{l}");
    }
}
