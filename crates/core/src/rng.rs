//! Deterministic random streams.
//!
//! Every sample's stream is derived from a key such as (seed, pixel, sample
//! index), never from thread identity, so an image depends only on the seed
//! and not on how rayon schedules work (pbrt-v4's approach).

/// Mixes a 64-bit value (splitmix64's finaliser): a bijection with good
/// avalanche, used to turn structured keys into independent-looking seeds.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// PCG32 (O'Neill 2014, XSH-RR output): small state, fast, statistically solid.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

impl Rng {
    const MULT: u64 = 6_364_136_223_846_793_005;

    /// A stream for `(seed, a, b)`, e.g. `(seed, pixel index, sample index)`.
    pub fn for_key(seed: u64, a: u64, b: u64) -> Self {
        let s = mix64(seed ^ mix64(a.wrapping_add(0x9e37_79b9_7f4a_7c15) ^ mix64(b)));
        let stream = mix64(s ^ 0xda3e_39cb_94b9_5bdb);
        Self::new(s, stream)
    }

    /// PCG32 seeded with `state` on stream `stream`.
    pub fn new(state: u64, stream: u64) -> Self {
        let mut rng = Rng {
            state: 0,
            inc: (stream << 1) | 1,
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
        // 24 random mantissa bits: exactly representable, strictly below 1.
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    #[inline]
    pub fn uniform2(&mut self) -> glam::Vec2 {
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
