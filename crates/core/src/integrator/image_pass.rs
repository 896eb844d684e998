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

/// How many of a row's samples one call of a pass's radiance function
/// takes at most: enough that the path tracer's lanes stay full (it refills
/// a lane as its path ends), few enough to keep the call's streams small.
const SAMPLES_PER_CALL: usize = 256;

/// Per-pixel sums of `samples` seen by `camera` at `size`: for each sample,
/// the radiance along a ray through a jittered point of the pixel.
/// `radiance(scratch, samples)` takes a row's (pixel, sample) pairs in
/// order, up to [`SAMPLES_PER_CALL`] at a time, each as its ray and its
/// stream, and returns each one's value; the sums add them in sample order,
/// so they are a one-at-a-time pass's bit for bit. `None` if `stop()`
/// turned true midway (checked once per row, so a viewer's restart is felt
/// within a row's time). `rows` sees each row as it is done (a viewer draws
/// a long pass's rows as they come).
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_image<T, S>(
    camera: &Camera,
    size: (u32, u32),
    seed: u64,
    samples: Range<u64>,
    stop: &(dyn Fn() -> bool + Sync),
    rows: RowsDone<T>,
    scratch: impl Fn() -> S + Sync + Send,
    radiance: impl Fn(&mut S, &mut [(Ray, Rng)]) -> Vec<T> + Sync + Send,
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
            for chunk in pairs.chunks(SAMPLES_PER_CALL) {
                let mut work: Vec<(Ray, Rng)> = chunk
                    .iter()
                    .map(|&(x, s)| {
                        let mut rng = Rng::for_pixel_sample(seed, y as u64 * w as u64 + x as u64, s);
                        let film = Vec2::new(x as f32, y as f32) + rng.uniform2();
                        (camera.generate_ray(film, size), rng)
                    })
                    .collect();
                let values = radiance(scratch, &mut work);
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
/// time: `f(ray, rng)` for each sample, in order.
pub(crate) fn each_sample<T>(samples: &mut [(Ray, Rng)], mut f: impl FnMut(Ray, &mut Rng) -> T) -> Vec<T> {
    samples.iter_mut().map(|(ray, rng)| f(*ray, rng)).collect()
}
