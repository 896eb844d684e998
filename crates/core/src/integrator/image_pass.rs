//! One pass over the image: every pixel's samples `first..first+spp`,
//! rows in parallel, each sample with its own random stream keyed by
//! (seed, pixel, sample index), so a pass's sums depend on neither the
//! thread count nor how passes are split. A method supplies the sample.

use crate::geometry::Ray;
use crate::rng::Rng;
use crate::scene::Camera;
use glam::Vec2;
use rayon::prelude::*;
use std::ops::{AddAssign, Range};
use std::sync::atomic::{AtomicBool, Ordering};

/// A pass's observer of finished rows: `(y, row sums)`, called from the
/// worker threads as each row is done (in no set order).
pub(crate) type RowsDone<'a, T> = Option<&'a (dyn Fn(u32, &[T]) + Sync)>;

/// How many samples one call of a pass's radiance function takes: a row's
/// (pixel, sample) pairs in order, eight at a time, so the path tracer can
/// trace them side by side ([`super::path_tracer::trace_paths`]).
pub(crate) const LANES: usize = 8;

/// Per-pixel sums of `samples` seen by `camera` at `size`: for each sample,
/// the radiance along a ray through a jittered point of the pixel.
/// `radiance(scratch, rays, rngs)` takes a row's (pixel, sample) pairs
/// [`LANES`] at a time (`None` past the row's end) with each pair's stream,
/// and returns each one's value; the sums add them in sample order, so they
/// are a one-at-a-time pass's bit for bit. `None` if `stop()` turned true
/// midway (checked once per row, so a viewer's restart is felt within a
/// row's time). `rows` sees each row as it is done (a viewer draws a long
/// pass's rows as they come).
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_image<T, S>(
    camera: &Camera,
    size: (u32, u32),
    seed: u64,
    samples: Range<u64>,
    stop: &(dyn Fn() -> bool + Sync),
    rows: RowsDone<T>,
    scratch: impl Fn() -> S + Sync + Send,
    radiance: impl Fn(&mut S, [Option<Ray>; LANES], &mut [Rng; LANES]) -> [T; LANES] + Sync + Send,
) -> Option<Vec<T>>
where
    T: Default + Clone + Send + AddAssign,
{
    let (w, h) = size;
    let mut sums = vec![T::default(); w as usize * h as usize];
    let stopped = AtomicBool::new(false);
    sums.par_chunks_mut(w as usize)
        .enumerate()
        .for_each_init(&scratch, |scratch, (y, row)| {
            if stopped.load(Ordering::Relaxed) || stop() {
                stopped.store(true, Ordering::Relaxed);
                return;
            }
            let pairs: Vec<(usize, u64)> = (0..row.len())
                .flat_map(|x| samples.clone().map(move |s| (x, s)))
                .collect();
            for chunk in pairs.chunks(LANES) {
                let lane = |i: usize| chunk.get(i).copied();
                let mut rngs: [Rng; LANES] = std::array::from_fn(|i| {
                    let (x, s) = lane(i).unwrap_or((0, 0));
                    Rng::for_pixel_sample(seed, y as u64 * w as u64 + x as u64, s)
                });
                let rays: [Option<Ray>; LANES] = std::array::from_fn(|i| {
                    let (x, _) = lane(i)?;
                    let film = Vec2::new(x as f32, y as f32) + rngs[i].uniform2();
                    Some(camera.generate_ray(film, size))
                });
                let values = radiance(scratch, rays, &mut rngs);
                for (&(x, _), v) in chunk.iter().zip(values) {
                    row[x] += v;
                }
            }
            if let Some(done) = rows {
                done(y as u32, row);
            }
        });
    (!stopped.load(Ordering::Relaxed)).then_some(sums)
}

/// A pass's radiance function for a method that traces one sample at a
/// time: `f(ray, rng)` for each lane that has a sample.
pub(crate) fn each_lane<T: Default>(
    rays: [Option<Ray>; LANES],
    rngs: &mut [Rng; LANES],
    mut f: impl FnMut(Ray, &mut Rng) -> T,
) -> [T; LANES] {
    let mut rngs = rngs.iter_mut();
    rays.map(|ray| {
        let rng = rngs.next().expect("a stream per lane");
        ray.map_or_else(T::default, |ray| f(ray, rng))
    })
}
