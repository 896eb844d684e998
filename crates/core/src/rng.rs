//! Deterministic random streams.
//!
//! Every sample's stream is derived from a key such as (seed, pixel, sample
//! index), never from thread identity, so an image depends only on the seed
//! and not on how rayon schedules work (pbrt-v4's approach).
//!
//! A camera sample's stream ([`Rng::for_pixel_sample`]) is quasi-random:
//! Owen-scrambled Sobol points (Burley 2020, "Practical Hash-based Owen
//! Scrambling", the `sobol_burley` crate) in 4-D sets, each with its own
//! per-pixel seed (padding), the sample index as the point index.
//! A pixel's first samples then stratify the pixel, the light and the
//! first bounces jointly, which lowers the error at equal samples wherever
//! those dimensions matter (direct light above all), and stays unbiased
//! (randomised QMC). Past 2¹⁶ samples a pixel, and past the first 16
//! dimensions of a sample (about two bounces), the stream is PCG.

/// Mixes a 64-bit value (splitmix64's finaliser): a bijection with good
/// avalanche, used to turn structured keys into independent-looking seeds.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// PCG32 (O'Neill 2014, XSH-RR output): small state, fast, statistically
/// solid; or, for a camera sample, scrambled Sobol dimensions (module docs).
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
    sobol: Option<Sobol>,
}

/// Where a quasi-random stream is: its point index, pixel scramble and
/// next dimension, and the current 4-D set's values.
#[derive(Clone, Copy, Debug)]
struct Sobol {
    index: u32,
    seed: u32,
    dim: u32,
    set: [f32; 4],
}

/// Quasi-random dimensions per camera sample; later ones come from PCG.
/// The first bounces are where stratification pays (pixel, light, first
/// directions). On cornell-diffuse at 64 spp, 16, 32 and 64 dimensions
/// gave the same error (1.96e-3–1.98e-3, against 4.33e-3 for PCG alone),
/// while Sobol points for every dimension of a closed room's 16+-bounce
/// paths cost 26 % of the path tracer's time.
const SOBOL_DIMENSIONS: u32 = 16;

impl Sobol {
    /// The next quasi-random value, `None` past [`SOBOL_DIMENSIONS`].
    #[inline]
    fn next(&mut self) -> Option<f32> {
        if self.dim >= SOBOL_DIMENSIONS {
            return None;
        }
        let d = self.dim % 4;
        if d == 0 {
            // A new 4-D set: Sobol's first four dimensions, with a seed of
            // its own, which shuffles the point order and the scramble
            // (Burley's padding): sets are independent, each stratified.
            let set = self.dim / 4;
            let seed = mix64(self.seed as u64 ^ ((set as u64) << 32)) as u32;
            self.set = sobol_burley::sample_4d(self.index, 0, seed);
        }
        self.dim += 1;
        Some(self.set[d as usize])
    }

    /// Moves to the start of the next 4-D set (unless at one), so a 2-D
    /// sample (a pixel position, a point on a light, a BSDF direction)
    /// takes a set's dimensions 0–1, a (0, 2)-sequence: jointly
    /// stratified. (Dimensions 2–3 are not: 16 points fell in 4 of 16
    /// cells.) Single values take the set's remaining dimensions.
    #[inline]
    fn align_pair(&mut self) {
        self.dim = self.dim.next_multiple_of(4);
    }
}

impl Rng {
    const MULT: u64 = 6_364_136_223_846_793_005;

    /// A stream for `(seed, a, b)`, e.g. `(seed, pixel index, sample index)`.
    pub fn for_key(seed: u64, a: u64, b: u64) -> Self {
        let s = mix64(seed ^ mix64(a.wrapping_add(0x9e37_79b9_7f4a_7c15) ^ mix64(b)));
        let stream = mix64(s ^ 0xda3e_39cb_94b9_5bdb);
        Self::new(s, stream)
    }

    /// The stream of camera sample `sample` of pixel `pixel`: quasi-random
    /// (module docs) for the first 2¹⁶ samples of a pixel, then PCG.
    pub fn for_pixel_sample(seed: u64, pixel: u64, sample: u64) -> Self {
        let mut rng = Self::for_key(seed, pixel, sample);
        if sample < 1 << 16 {
            let scramble = mix64(seed ^ mix64(pixel ^ 0x50b0_1000_0000_0000)) as u32;
            rng.sobol = Some(Sobol {
                index: sample as u32,
                seed: scramble,
                dim: 0,
                set: [0.0; 4],
            });
        }
        rng
    }

    /// PCG32 seeded with `state` on stream `stream`.
    pub fn new(state: u64, stream: u64) -> Self {
        let mut rng = Rng {
            state: 0,
            inc: (stream << 1) | 1,
            sobol: None,
        };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(state);
        rng.next_u32();
        rng
    }

    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(Self::MULT).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in `[0, 1)`; never returns 1.0.
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        if let Some(u) = self.sobol.as_mut().and_then(Sobol::next) {
            return u;
        }
        // 24 random mantissa bits: exactly representable, strictly below 1.
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// A point in `[0, 1)²` (for a quasi-random stream, a jointly
    /// stratified pair of dimensions).
    #[inline]
    pub fn uniform2(&mut self) -> glam::Vec2 {
        if let Some(s) = &mut self.sobol {
            s.align_pair();
        }
        glam::Vec2::new(self.uniform(), self.uniform())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_is_in_unit_interval_and_roughly_uniform() {
        let mut rng = Rng::for_key(7, 1, 2);
        let n = 200_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let u = rng.uniform();
            assert!((0.0..1.0).contains(&u));
            sum += u as f64;
        }
        let mean = sum / n as f64;
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
    }

    #[test]
    fn streams_differ_by_key() {
        let a: Vec<u32> = (0..4).map(|_| Rng::for_key(1, 2, 3).next_u32()).collect();
        let b = Rng::for_key(1, 2, 4).next_u32();
        let c = Rng::for_key(1, 3, 3).next_u32();
        assert!(a.iter().all(|&x| x == a[0]));
        assert_ne!(a[0], b);
        assert_ne!(a[0], c);
    }

    #[test]
    fn a_pixels_first_samples_stratify_the_pixel_and_each_pair() {
        // Scrambled Sobol pairs are (0, 2)-sequences: 16 consecutive samples
        // put exactly one point in each cell of a 4×4 grid, for the pixel
        // position and for each later aligned pair (here a light sample
        // after one single dimension, as the path tracer draws them).
        for pixel in [0u64, 17, 123_456] {
            let mut cells = [[0u32; 16]; 3];
            for sample in 0..16 {
                let mut rng = Rng::for_pixel_sample(3, pixel, sample);
                let film = rng.uniform2();
                let _lobe = rng.uniform();
                let light = rng.uniform2();
                let bsdf = rng.uniform2();
                for (c, p) in cells.iter_mut().zip([film, light, bsdf]) {
                    c[(p.x * 4.0) as usize * 4 + (p.y * 4.0) as usize] += 1;
                }
            }
            assert_eq!(cells, [[1; 16]; 3], "pixel {pixel}");
        }
    }

    #[test]
    fn quasi_random_streams_are_uniform_and_independent_across_pixels() {
        // Randomised QMC is unbiased: over pixels every dimension, the
        // ones past the quasi-random prefix included, averages 1/2.
        let n = 20_000;
        let mut sums = [0.0f64; 40];
        for pixel in 0..n {
            let mut rng = Rng::for_pixel_sample(9, pixel, 5);
            for s in sums.iter_mut() {
                let u = rng.uniform();
                assert!((0.0..1.0).contains(&u));
                *s += u as f64;
            }
        }
        for (d, s) in sums.iter().enumerate() {
            // σ of the mean = 1/√(12 n) ≈ 0.002.
            assert!(
                (s / n as f64 - 0.5).abs() < 0.01,
                "dimension {d}: mean {}",
                s / n as f64
            );
        }
    }
}
