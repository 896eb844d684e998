//! Deterministic random streams.
//!
//! Every sample's stream is derived from a key such as (seed, pixel, sample
//! index), never from thread identity, so an image depends only on the seed
//! and not on how rayon schedules work (pbrt-v4's approach).
//!
//! A camera sample's stream ([`Rng::for_pixel_sample`]) is quasi-random:
//! Owen-scrambled Sobol points (Burley 2020, "Practical Hash-based Owen
//! Scrambling", the `sobol_burley` crate) in 4-D sets padded with
//! independent per-pixel scrambles, the sample index as the point index.
//! A pixel's first samples then stratify the pixel, the light and the
//! first bounces jointly, which lowers the error at equal samples wherever
//! those dimensions matter (direct light above all), and stays unbiased
//! (randomised QMC). Past 2¹⁶ samples a pixel falls back to PCG.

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

impl Sobol {
    #[inline]
    fn next(&mut self) -> f32 {
        let d = self.dim % 4;
        if d == 0 {
            // A new 4-D set: Sobol dimensions 4k..4k+3 (wrapping past the
            // crate's 256), each set with its own scramble.
            let set = self.dim / 4;
            let seed = mix64(self.seed as u64 ^ ((set as u64) << 32)) as u32;
            self.set = sobol_burley::sample_4d(self.index, set % sobol_burley::NUM_DIMENSION_SETS_4D, seed);
        }
        self.dim += 1;
        self.set[d as usize]
    }

    /// Aligns to a pair within one 4-D set (dimensions 0–1 or 2–3), so a
    /// 2-D sample (a pixel position, a point on a light, a BSDF direction)
    /// is stratified jointly.
    #[inline]
    fn align_pair(&mut self) {
        if self.dim % 2 == 1 {
            self.dim += 1;
        }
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
        if let Some(s) = &mut self.sobol {
            return s.next();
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
}
