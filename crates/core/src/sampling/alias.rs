//! Walker/Vose alias table: O(1) sampling of a discrete distribution.

/// Samples index `i` with probability `weights[i] / Σ weights`.
#[derive(Clone, Debug, Default)]
pub struct AliasTable {
    /// Probability of keeping bin `i` (else take `alias[i]`).
    prob: Vec<f32>,
    alias: Vec<u32>,
    /// Normalised probabilities, for `pmf`.
    pmf: Vec<f32>,
    total: f64,
}

impl AliasTable {
    /// Builds the table. Negative, NaN and infinite weights count as zero.
    /// An all-zero input gives an empty table (`is_empty()`).
    pub fn new(weights: &[f32]) -> Self {
        let clean: Vec<f64> = weights
            .iter()
            .map(|&w| if w.is_finite() && w > 0.0 { w as f64 } else { 0.0 })
            .collect();
        let total: f64 = clean.iter().sum();
        let n = clean.len();
        if n == 0 || total <= 0.0 {
            return Self::default();
        }
        let pmf: Vec<f32> = clean.iter().map(|w| (w / total) as f32).collect();
        let mut scaled: Vec<f64> = clean.iter().map(|w| w / total * n as f64).collect();
        let mut prob = vec![1.0f32; n];
        let mut alias: Vec<u32> = (0..n as u32).collect();
        let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| scaled[i] < 1.0);
        while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
            small.pop();
            prob[s] = scaled[s] as f32;
            alias[s] = l as u32;
            scaled[l] = (scaled[l] + scaled[s]) - 1.0;
            if scaled[l] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        // Leftovers are 1 up to rounding.
        for i in small.into_iter().chain(large) {
            prob[i] = 1.0;
        }
        Self {
            prob,
            alias,
            pmf,
            total,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.prob.is_empty()
    }

    pub fn len(&self) -> usize {
        self.prob.len()
    }

    /// Sum of the (clean) input weights.
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Probability of drawing `i`.
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf.get(i).copied().unwrap_or(0.0)
    }

    /// Draws an index from one uniform number in `[0, 1)`; also returns the
    /// number's leftover, re-stretched to `[0, 1)`, for reuse.
    ///
    /// # Panics
    /// If the table is empty.
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let n = self.prob.len();
        let x = u * n as f32;
        let i = (x as usize).min(n - 1);
        let frac = (x - i as f32).clamp(0.0, 1.0 - f32::EPSILON);
        if frac < self.prob[i] {
            (i, (frac / self.prob[i]).min(1.0 - f32::EPSILON))
        } else {
            let j = self.alias[i] as usize;
            let rest = ((frac - self.prob[i]) / (1.0 - self.prob[i])).clamp(0.0, 1.0 - f32::EPSILON);
            (j, rest)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn frequencies_match_weights() {
        let w = [1.0, 0.0, 3.0, 0.5, 5.5, f32::NAN];
        let t = AliasTable::new(&w);
        let mut counts = [0usize; 6];
        let mut rng = Rng::for_key(3, 0, 0);
        let n = 1_000_000;
        for _ in 0..n {
            counts[t.sample(rng.uniform()).0] += 1;
        }
        for (i, &count) in counts.iter().enumerate() {
            let expected = t.pmf(i) as f64;
            let got = count as f64 / n as f64;
            assert!((got - expected).abs() < 0.003, "bin {i}: {got} vs {expected}");
        }
        assert_eq!(counts[1], 0);
        assert_eq!(counts[5], 0);
        assert!((t.pmf(4) - 0.55).abs() < 1e-6);
    }

    #[test]
    fn empty_when_all_zero() {
        assert!(AliasTable::new(&[0.0, -1.0]).is_empty());
        assert!(AliasTable::new(&[]).is_empty());
    }
}
