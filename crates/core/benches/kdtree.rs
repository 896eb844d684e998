//! kd-tree build and k-NN throughput, ours against `kiddo`'s
//! `ImmutableKdTree`, side by side in one run on the same points.
//!
//! `cargo bench -p photonmap --bench kdtree` (set `KDTREE_BENCH_QUICK=1`
//! to skip the 10⁷-point cases, `KDTREE_BENCH_ONLY=uniform1e6` to run one
//! point set). Each timing is the median of 5 runs,
//! ours and kiddo interleaved. Ends with one line per case:
//! `kdtree <case> ours_ms=<x> kiddo_ms=<y> ratio=<x/y> heap_ms=<z>` (ours: the
//! bucketed tree the maps use; heap: the one-point-per-node reference).

use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use photonmap::Rgb;
use photonmap::glam::Vec3;
use photonmap::photon::{MapKind, Photon, PhotonMap, TraceSettings, trace_photons};
use photonmap::rng::Rng;
use photonmap::spatial::{BucketKdTree, KdTree, KnnHeap};
use rayon::prelude::*;
use std::hint::black_box;
use std::num::NonZero;
use std::path::Path;
use std::time::Instant;

type Kiddo = ImmutableKdTree<f32, u32, 3, 32>;

const REPEATS: usize = 5;
const QUERIES: usize = 100_000;

/// Times the closures interleaved, `REPEATS` rounds (so machine noise hits
/// all alike); returns each one's median in milliseconds.
fn side_by_side(fs: &mut [&mut dyn FnMut()]) -> Vec<f64> {
    let mut t = vec![Vec::new(); fs.len()];
    for _ in 0..REPEATS {
        for (i, f) in fs.iter_mut().enumerate() {
            let s = Instant::now();
            f();
            t[i].push(s.elapsed().as_secs_f64() * 1e3);
        }
    }
    t.into_iter()
        .map(|mut v| {
            v.sort_by(f64::total_cmp);
            v[REPEATS / 2]
        })
        .collect()
}

fn uniform_points(n: usize, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = Rng::for_key(seed, 0, 0);
    (0..n).map(|_| [rng.uniform(), rng.uniform(), rng.uniform()]).collect()
}

/// Photons of the global map of `cornell-glass` (a real, clustered set on
/// surfaces).
fn scene_photons(emitted: u64) -> Vec<[f32; 3]> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes/cornell-glass.gltf");
    let scene = photonmap::load_scene(&p).expect("cornell-glass loads");
    let out = trace_photons(
        &scene,
        MapKind::Global,
        &TraceSettings {
            emitted,
            max_bounces: 64,
            seed: 1,
            glossy_threshold: 0.0,
        },
    );
    out.photons.iter().map(|p| p.position).collect()
}

/// Query points: data points jittered by a small offset (queries happen on surfaces).
fn queries(points: &[[f32; 3]], scale: f32) -> Vec<[f32; 3]> {
    let mut rng = Rng::for_key(77, 0, 0);
    (0..QUERIES)
        .map(|_| {
            let p = points[(rng.next_u32() as usize) % points.len()];
            [
                p[0] + (rng.uniform() - 0.5) * scale,
                p[1] + (rng.uniform() - 0.5) * scale,
                p[2] + (rng.uniform() - 0.5) * scale,
            ]
        })
        .collect()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

/// Build, single- and multi-threaded (kiddo's build is single-threaded).
fn bench_build(name: &str, points: &[[f32; 3]], threads: usize, summary: &mut Vec<Row>) {
    for t in [1, threads] {
        let p = pool(t);
        let r = side_by_side(&mut [
            &mut || {
                black_box(p.install(|| BucketKdTree::build(points)));
            },
            &mut || {
                black_box(p.install(|| Kiddo::new_from_slice(points)));
            },
            &mut || {
                black_box(p.install(|| KdTree::build(points)));
            },
        ]);
        println!(
            "build {t}t: ours {:.1} ms, kiddo {:.1} ms, heap-order reference {:.1} ms",
            r[0], r[1], r[2]
        );
        summary.push((format!("{name}/build/{t}t"), r[0], r[1], r[2]));
    }
}

/// The sum over `qs` of the k-th nearest distance that `nearest_k` (ours
/// or the heap-order tree's, into a heap per thread) finds, on pool `p`.
fn knn_sum(p: &rayon::ThreadPool, qs: &[[f32; 3]], k: usize, nearest_k: impl Fn([f32; 3], &mut KnnHeap) + Sync) -> f32 {
    p.install(|| {
        qs.par_iter()
            .map_init(
                || KnnHeap::new(k),
                |heap, q| {
                    nearest_k(*q, heap);
                    heap.max_dist2()
                },
            )
            .sum()
    })
}

/// k nearest neighbours for k = 20, 50, 100, 200, 1 and `threads` threads.
fn bench_knn(name: &str, points: &[[f32; 3]], jitter: f32, threads: usize, summary: &mut Vec<Row>) {
    let n = points.len();
    let (ours_tree, _) = BucketKdTree::build(points);
    let (heap_tree, _) = KdTree::build(points);
    let kiddo_tree = Kiddo::new_from_slice(points);
    let mem = ours_tree.memory_bytes();
    println!(
        "memory: ours {:.1} MB for {n} points ({:.1} B/point)",
        mem as f64 / 1e6,
        mem as f64 / n as f64
    );
    let qs = queries(points, jitter);
    for k in [20usize, 50, 100, 200] {
        for t in [1, threads] {
            let p = pool(t);
            let r = side_by_side(&mut [
                &mut || {
                    black_box(knn_sum(&p, &qs, k, |q, heap| {
                        ours_tree.nearest_k(q, k, f32::INFINITY, heap)
                    }));
                },
                &mut || {
                    let s: f32 = p.install(|| {
                        qs.par_iter()
                            .map(|q| {
                                let r = kiddo_tree.nearest_n::<SquaredEuclidean>(q, NonZero::new(k).unwrap());
                                r.last().map_or(0.0, |n| n.distance)
                            })
                            .sum()
                    });
                    black_box(s);
                },
                &mut || {
                    black_box(knn_sum(&p, &qs, k, |q, heap| {
                        heap_tree.nearest_k(q, k, f32::INFINITY, heap)
                    }));
                },
            ]);
            let (ours, theirs) = (r[0], r[1]);
            let qps = |ms: f64| QUERIES as f64 / (ms / 1e3) / 1e6;
            println!(
                "knn k={k} {t}t: ours {ours:.1} ms ({:.2} Mq/s), kiddo {theirs:.1} ms ({:.2} Mq/s), heap-order reference {:.1} ms",
                qps(ours),
                qps(theirs),
                r[2]
            );
            summary.push((format!("{name}/knn{k}/{t}t"), ours, theirs, r[2]));
        }
    }
}

/// Memory of a full photon map (tree + payloads) with 10⁷ photons.
fn photon_map_memory() {
    let pts = uniform_points(10_000_000, 3);
    let photons: Vec<Photon> = pts
        .iter()
        .map(|&p| Photon::new(p.into(), Vec3::Y, Vec3::Y, Rgb::splat(1e-7)))
        .collect();
    drop(pts);
    let map = PhotonMap::build(&photons, 10_000_000);
    println!(
        "memory: photon map of {} photons with its tree: {:.1} MB",
        map.len(),
        map.memory_bytes() as f64 / 1e6
    );
}

/// One summary line: case, ours, kiddo's and the heap-order tree's ms.
type Row = (String, f64, f64, f64);

fn main() {
    let quick = std::env::var("KDTREE_BENCH_QUICK").is_ok();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let mut sets: Vec<(String, Vec<[f32; 3]>, f32)> = vec![
        ("scene".to_string(), scene_photons(1_000_000), 1e-3),
        ("uniform1e6".to_string(), uniform_points(1_000_000, 1), 1e-3),
    ];
    if !quick {
        sets.push(("uniform1e7".to_string(), uniform_points(10_000_000, 2), 5e-4));
    }
    if let Ok(only) = std::env::var("KDTREE_BENCH_ONLY") {
        sets.retain(|s| s.0 == only);
    }
    let mut summary = Vec::new();
    for (name, points, jitter) in &sets {
        println!("== {name}: {} points", points.len());
        bench_build(name, points, threads, &mut summary);
        bench_knn(name, points, *jitter, threads, &mut summary);
    }
    if !quick {
        photon_map_memory();
    }
    println!();
    // `ours` is the bucketed tree the photon maps use; `heap_ms` is the
    // one-point-per-node reference tree.
    for (case, ours, theirs, heap) in summary {
        println!(
            "kdtree {case} ours_ms={ours:.3} kiddo_ms={theirs:.3} ratio={:.3} heap_ms={heap:.3}",
            ours / theirs
        );
    }
}
