//! One pass over the image: every pixel's samples `first..first+spp`,
//! rows in parallel, each sample with its own random stream keyed by
//! (seed, pixel, sample index), so a pass's sums depend on neither the
//! thread count nor how passes are split. A method supplies the sample.

use crate::rng::Rng;
use crate::scene::Camera;
use glam::Vec2;
use rayon::prelude::*;
use std::ops::{AddAssign, Range};
use std::sync::atomic::{AtomicBool, Ordering};

/// A pass's observer of finished rows: `(y, row sums)`, called from the
/// worker threads as each row is done (in no set order).
pub(crate) type RowsDone<'a, T> = Option<&'a (dyn Fn(u32, &[T]) + Sync)>;

/// Per-pixel sums of `samples` seen by `camera` at `size`: for each sample,
/// `radiance(scratch, ray, rng)` with the ray through a jittered point of
/// the pixel. `None` if `stop()` turned true midway (checked once per row,
/// so a viewer's restart is felt within a row's time). `rows` sees each
/// row as it is done (a viewer draws a long pass's rows as they come).
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_image<T, S>(
    camera: &Camera,
    size: (u32, u32),
    seed: u64,
    samples: Range<u64>,
    stop: &(dyn Fn() -> bool + Sync),
    rows: RowsDone<T>,
    scratch: impl Fn() -> S + Sync + Send,
    radiance: impl Fn(&mut S, crate::geometry::Ray, &mut Rng) -> T + Sync + Send,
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
            for (x, sum) in row.iter_mut().enumerate() {
                let pixel = y as u64 * w as u64 + x as u64;
                for s in samples.clone() {
                    let mut rng = Rng::for_pixel_sample(seed, pixel, s);
                    let film = Vec2::new(x as f32, y as f32) + rng.uniform2();
                    let ray = camera.generate_ray(film, size);
                    *sum += radiance(scratch, ray, &mut rng);
                }
            }
            if let Some(done) = rows {
                done(y as u32, row);
            }
        });
    (!stopped.load(Ordering::Relaxed)).then_some(sums)
}
