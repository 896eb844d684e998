//! Compact codes for what photons and shading records store: a unit
//! direction in two bytes (θ, φ bins, Jensen), a colour in shared-exponent
//! RGBE (Ward), a positive density in two bytes. Pure functions on plain
//! values, below both the scene and the photon maps.

use crate::Rgb;
use glam::Vec3;
use std::f32::consts::PI;
use std::sync::OnceLock;

/// Ward's RGBE: three 8-bit mantissas sharing one exponent (≈1% precision
/// relative to the largest channel).
pub fn encode_rgbe(c: Rgb) -> [u8; 4] {
    let c = c.max(Rgb::ZERO);
    let v = c.max_element();
    if !(v.is_finite() && v > 1e-32) {
        return [0; 4];
    }
    // v < 2^e, from the exponent bits (`log2` and `exp2` made this the
    // costliest part of storing a photon).
    let e = ((v.to_bits() >> 23) & 0xff) as i32 - 126;
    let scale = pow2i(8 - e);
    let m = |x: f32| (x * scale).min(255.0) as u8;
    [m(c.x), m(c.y), m(c.z), (e + 128).clamp(0, 255) as u8]
}

pub fn decode_rgbe(v: [u8; 4]) -> Rgb {
    if v[3] == 0 {
        return Rgb::ZERO;
    }
    let f = pow2i(v[3] as i32 - 128 - 8);
    Rgb::new(
        (v[0] as f32 + 0.5) * f,
        (v[1] as f32 + 0.5) * f,
        (v[2] as f32 + 0.5) * f,
    )
}

/// A positive density in two bytes: log₂ in steps of 1/256 (0.14%
/// relative precision over 2^±128), 0 for zero or NaN, `u16::MAX` for ∞.
/// Whoever compares its density with a photon's rounds it through here
/// too, so both sides of an MIS weight see the same number.
pub fn encode_density(d: f32) -> [u8; 2] {
    let v: u16 = if d == f32::INFINITY {
        u16::MAX
    } else if d > 0.0 {
        (d.log2() * 256.0 + 32768.0).round().clamp(1.0, 65534.0) as u16
    } else {
        0
    };
    v.to_le_bytes()
}

/// Inverse of [`encode_density`].
pub fn decode_density(v: [u8; 2]) -> f32 {
    match u16::from_le_bytes(v) {
        0 => 0.0,
        u16::MAX => f32::INFINITY,
        v => ((v as f32 - 32768.0) / 256.0).exp2(),
    }
}

/// `2^k` exactly, from the bits (`f32::exp2` of an integer goes through
/// `ldexpf`: 9 % of a photon estimate's instructions decoding fluxes).
#[inline]
fn pow2i(k: i32) -> f32 {
    if k > 127 {
        f32::INFINITY
    } else if k >= -126 {
        f32::from_bits(((k + 127) as u32) << 23)
    } else if k >= -149 {
        f32::from_bits(1 << (k + 149))
    } else {
        0.0
    }
}

/// Quantises a unit direction to (θ, φ) bytes: byte `t` is θ's 256th of
/// [0, π], byte `p` is φ's 256th of [−π, π) (from −π). Each bin is the
/// count of its axis's edges the direction lies past, compared against the
/// edges' cosines (θ) and edge directions (φ, by half-turns) rather than
/// through `acos` and `atan2`, which made encoding half the cost of storing
/// a photon. The count starts at a table's count for a cell of `z` (θ)
/// or of the pseudo-angle `x / (|x| + y)` (φ) — cells narrower than a
/// bin but for θ's polar caps — and is corrected by the exact
/// comparisons, so it is the count a search of the edges would give, at
/// one or two predictable comparisons instead of a search's eight
/// unpredictable ones (a binary search was 10 % of photon tracing; the
/// polynomial angle estimates the tables replaced, with their square
/// root and division, 175 instructions an encoding). `encode_direction_trig`
/// (a test) is the definition (the two differ only within float rounding
/// of a bin edge; tested), `encode_direction_search` the count by search
/// (tested identical).
pub fn encode_direction(d: Vec3) -> [u8; 2] {
    let d = d.try_normalize().unwrap_or(Vec3::Z);
    let l = lut();
    let t = count_from(&l.theta_edges, l.theta_start[z_cell(d.z)], |&c| past_theta_edge(d.z, c));
    // φ + π by half-turns: the upper half (y > 0) is bins 128..=255, the
    // lower half, turned by π onto the upper, is bins 0..=127. Within a
    // half, φ ≥ kπ/128 ⟺ the edge direction k is clockwise of (x, y).
    if d.y == 0.0 {
        // On the x axis `atan2` gives ±0 (bin 128) or ±π (bin 0: −π, or
        // +π wrapped around).
        return [t as u8, if d.x.is_sign_positive() { 128 } else { 0 }];
    }
    let (x, y, base) = if d.y > 0.0 { (d.x, d.y, 128) } else { (-d.x, -d.y, 0) };
    let q = count_from(&l.phi_edges, l.phi_start[pseudo_angle_cell(x, y)], |&e| {
        past_phi_edge(x, y, e)
    });
    [t as u8, (base + q) as u8]
}

/// Whether a direction with this `z` lies past the θ edge `c =
/// cos(kπ/256)`: θ ≥ kπ/256 ⟺ z ≤ cos(kπ/256), for k = 1..=255.
#[inline(always)]
fn past_theta_edge(z: f32, c: f32) -> bool {
    z <= c
}

/// Whether `(x, y)`, `y > 0`, lies past the φ edge `(cos, sin)` of kπ/128
/// (k = 1..=127): the edge direction is clockwise of it.
#[inline(always)]
fn past_phi_edge(x: f32, y: f32, (c, s): (f32, f32)) -> bool {
    c * y - s * x >= 0.0
}

/// Cells of `z ∈ [−1, 1]` in the θ start table: 1/512 wide, no wider
/// than a bin's `Δz` wherever `sin θ > 0.16` (all but 1.3 % of the
/// sphere), so the count moves by at most one from its start there.
const Z_CELLS: usize = 1024;

/// Cells of the pseudo-angle `x / (|x| + y) ∈ [−1, 1]` (decreasing in
/// the angle of `(x, y)`, `y > 0`, with slope between 1/2 and 1 against
/// it) in the φ start table: 1/256 wide, under a third of a bin.
const PSEUDO_CELLS: usize = 512;

#[inline]
fn z_cell(z: f32) -> usize {
    // `as` saturates, NaN → 0; through i32, which is a few instructions
    // cheaper than the saturating cast to u64.
    (((z + 1.0) * (Z_CELLS as f32 / 2.0)) as i32).clamp(0, Z_CELLS as i32 - 1) as usize
}

/// The cell of `(x, y)`'s angle, `y > 0`: increasing with the angle.
#[inline]
fn pseudo_angle_cell(x: f32, y: f32) -> usize {
    let p = x / (x.abs() + y);
    (((1.0 - p) * (PSEUDO_CELLS as f32 / 2.0)) as i32).clamp(0, PSEUDO_CELLS as i32 - 1) as usize
}

/// How many of `edges` satisfy `past` (a prefix of them: `past` holds for
/// the first ones and fails for the rest), counting from `start` (any
/// count; the nearer, the fewer comparisons).
#[inline]
fn count_from<T>(edges: &[T], start: u8, past: impl Fn(&T) -> bool) -> usize {
    let mut k = usize::from(start).min(edges.len());
    while k < edges.len() && past(&edges[k]) {
        k += 1;
    }
    while k > 0 && !past(&edges[k - 1]) {
        k -= 1;
    }
    k
}

/// The count [`encode_direction`] computes, by binary search of the edges
/// (its test oracle).
#[cfg(test)]
fn encode_direction_search(d: Vec3) -> [u8; 2] {
    let d = d.try_normalize().unwrap_or(Vec3::Z);
    let l = lut();
    let t = l.theta_edges.partition_point(|&c| past_theta_edge(d.z, c));
    if d.y == 0.0 {
        return [t as u8, if d.x.is_sign_positive() { 128 } else { 0 }];
    }
    let (x, y, base) = if d.y > 0.0 { (d.x, d.y, 128) } else { (-d.x, -d.y, 0) };
    let q = l.phi_edges.partition_point(|&e| past_phi_edge(x, y, e));
    [t as u8, (base + q) as u8]
}

/// The definition [`encode_direction`] computes: θ and φ through `acos`
/// and `atan2` (the test oracle).
#[cfg(test)]
fn encode_direction_trig(d: Vec3) -> [u8; 2] {
    let d = d.try_normalize().unwrap_or(Vec3::Z);
    let theta = d.z.clamp(-1.0, 1.0).acos();
    let phi = d.y.atan2(d.x) + PI;
    let t = ((theta / PI) * 256.0).min(255.0) as u8;
    let p = ((phi / (2.0 * PI)) * 256.0) as u32 % 256;
    [t, p as u8]
}

/// The (θ, φ) bins' tables: their centres for [`decode_direction`], their
/// edges for [`encode_direction`].
struct DirectionLut {
    sin_theta: [f32; 256],
    cos_theta: [f32; 256],
    cos_phi: [f32; 256],
    sin_phi: [f32; 256],
    /// `cos(kπ/256)` for k = 1..=255 (decreasing).
    theta_edges: [f32; 255],
    /// `(cos, sin)` of `kπ/128` for k = 1..=127.
    phi_edges: [(f32, f32); 127],
    /// The θ count at each [`z_cell`]'s centre: where counting starts.
    theta_start: [u8; Z_CELLS],
    /// The φ count (within a half-turn) at each [`pseudo_angle_cell`]'s
    /// centre.
    phi_start: [u8; PSEUDO_CELLS],
}

fn lut() -> &'static DirectionLut {
    static LUT: OnceLock<DirectionLut> = OnceLock::new();
    LUT.get_or_init(|| {
        let theta = |i: usize| (i as f32 + 0.5) / 256.0 * PI;
        let phi = |i: usize| (i as f32 + 0.5) / 256.0 * 2.0 * PI - PI;
        let theta_edges: [f32; 255] = std::array::from_fn(|i| ((i + 1) as f32 / 256.0 * PI).cos());
        let phi_edges: [(f32, f32); 127] = std::array::from_fn(|i| {
            let a = (i + 1) as f32 / 128.0 * PI;
            (a.cos(), a.sin())
        });
        // The end cells start at the poles themselves: the normals of
        // axis-aligned walls are common, and count there at once.
        let theta_start = std::array::from_fn(|i| {
            let z = match i {
                0 => -1.0,
                i if i == Z_CELLS - 1 => 1.0,
                i => -1.0 + (i as f32 + 0.5) * (2.0 / Z_CELLS as f32),
            };
            theta_edges.partition_point(|&c| past_theta_edge(z, c)) as u8
        });
        // The cell's centre pseudo-angle p is that of (p, 1 − |p|).
        let phi_start = std::array::from_fn(|j| {
            let p = 1.0 - (j as f32 + 0.5) * (2.0 / PSEUDO_CELLS as f32);
            phi_edges.partition_point(|&e| past_phi_edge(p, 1.0 - p.abs(), e)) as u8
        });
        DirectionLut {
            sin_theta: std::array::from_fn(|i| theta(i).sin()),
            cos_theta: std::array::from_fn(|i| theta(i).cos()),
            cos_phi: std::array::from_fn(|i| phi(i).cos()),
            sin_phi: std::array::from_fn(|i| phi(i).sin()),
            theta_edges,
            phi_edges,
            theta_start,
            phi_start,
        }
    })
}

/// Inverse of [`encode_direction`], through a lookup table.
#[inline]
pub fn decode_direction(v: [u8; 2]) -> Vec3 {
    let l = lut();
    let (t, p) = (v[0] as usize, v[1] as usize);
    Vec3::new(
        l.sin_theta[t] * l.cos_phi[p],
        l.sin_theta[t] * l.sin_phi[p],
        l.cos_theta[t],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn density_round_trip_within_a_seventh_of_a_percent() {
        for d in [1e-30f32, 1e-6, 0.37, 1.0, 25.0, 3e7, 1e30] {
            let e = decode_density(encode_density(d));
            assert!((e / d - 1.0).abs() < 1.4e-3, "{d} -> {e}");
            assert_eq!(decode_density(encode_density(e)), e, "rounding twice changes nothing");
        }
        assert_eq!(decode_density(encode_density(0.0)), 0.0);
        assert_eq!(decode_density(encode_density(f32::NAN)), 0.0);
        assert_eq!(decode_density(encode_density(-1.0)), 0.0);
        assert_eq!(decode_density(encode_density(f32::INFINITY)), f32::INFINITY);
    }

    #[test]
    fn rgbe_round_trip_within_one_percent_of_max() {
        for c in [
            Rgb::new(1.0, 0.5, 0.25),
            Rgb::new(1e-6, 3e-7, 0.0),
            Rgb::new(123.0, 0.01, 45.0),
            Rgb::splat(0.999_999),
        ] {
            let d = decode_rgbe(encode_rgbe(c));
            assert!((d - c).abs().max_element() <= 0.01 * c.max_element(), "{c:?} -> {d:?}");
        }
        assert_eq!(decode_rgbe(encode_rgbe(Rgb::ZERO)), Rgb::ZERO);
        assert_eq!(decode_rgbe(encode_rgbe(Rgb::splat(f32::NAN))), Rgb::ZERO);
    }

    /// The search finds the bins `acos`/`atan2` define, but for
    /// directions within float rounding of a bin edge (one bin off).
    #[test]
    fn direction_bins_are_the_trigonometric_definitions() {
        let mut rng = Rng::for_key(9, 0, 0);
        let mut differ = 0;
        let n = 200_000;
        for i in 0..n {
            let d = match i {
                0 => Vec3::X,
                1 => -Vec3::X,
                2 => Vec3::Y,
                3 => -Vec3::Y,
                4 => Vec3::Z,
                5 => -Vec3::Z,
                _ => crate::sampling::uniform_sphere(rng.uniform2()),
            };
            let (a, b) = (encode_direction(d), encode_direction_trig(d));
            if a != b {
                differ += 1;
                // θ's bins end at the poles; φ's wrap around.
                let theta_off = (a[0] as i32 - b[0] as i32).abs();
                let phi_off = (a[1] as i32 - b[1] as i32).rem_euclid(256);
                assert!(theta_off <= 1 && phi_off.min(256 - phi_off) <= 1, "{d}: {a:?} vs {b:?}");
            }
        }
        assert!(differ * 1000 < n, "{differ} of {n} differ");
    }

    /// Counting from the start tables finds the bins a search of
    /// the edges finds, for every direction: random ones, the axes, and
    /// directions on and beside every bin edge.
    #[test]
    fn direction_bins_counted_from_the_start_tables_are_the_searched_bins() {
        let mut rng = Rng::for_key(5, 0, 0);
        let mut dirs: Vec<Vec3> = (0..200_000)
            .map(|_| crate::sampling::uniform_sphere(rng.uniform2()))
            .collect();
        dirs.extend([Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z]);
        for k in 0..=256 {
            for eps in [-1e-6f32, 0.0, 1e-6] {
                let theta = k as f32 / 256.0 * PI + eps;
                let phi = k as f32 / 128.0 * PI + eps;
                dirs.push(Vec3::new(theta.sin() * 0.6, theta.sin() * 0.8, theta.cos()));
                dirs.push(Vec3::new(phi.cos(), phi.sin(), 0.3));
            }
        }
        for d in dirs {
            assert_eq!(encode_direction(d), encode_direction_search(d), "{d}");
        }
    }

    /// The start tables are what makes counting cheap: away from θ's
    /// polar caps (sin θ ≤ 0.16) every direction's bin is within one of
    /// its cell's start, so the count takes at most one step.
    #[test]
    fn start_cells_are_within_a_bin_but_at_the_poles() {
        let l = lut();
        let mut rng = Rng::for_key(6, 0, 0);
        for _ in 0..200_000 {
            let d = crate::sampling::uniform_sphere(rng.uniform2());
            let b = encode_direction_search(d);
            if d.z.abs() < 0.987 {
                let start = l.theta_start[z_cell(d.z)];
                assert!(
                    (b[0] as i32 - start as i32).abs() <= 1,
                    "θ {d}: bin {} start {start}",
                    b[0]
                );
            }
            if d.y != 0.0 {
                let (x, y) = if d.y > 0.0 { (d.x, d.y) } else { (-d.x, -d.y) };
                let start = l.phi_start[pseudo_angle_cell(x, y)];
                let q = b[1] as i32 % 128;
                assert!((q - start as i32).abs() <= 1, "φ {d}: bin {} start {start}", b[1]);
            }
        }
    }

    #[test]
    fn powers_of_two_are_exact() {
        for k in -160..=130 {
            assert_eq!(pow2i(k), (k as f32).exp2(), "2^{k}");
        }
    }

    #[test]
    fn direction_round_trip_within_a_degree() {
        let mut rng = Rng::for_key(4, 0, 0);
        for _ in 0..10_000 {
            let d = crate::sampling::uniform_sphere(rng.uniform2());
            let e = decode_direction(encode_direction(d));
            assert!(d.dot(e) > (1.3f32).to_radians().cos(), "{d:?} {e:?}");
        }
        for d in [Vec3::Z, -Vec3::Z, Vec3::X, -Vec3::Y] {
            assert!(decode_direction(encode_direction(d)).dot(d) > 0.999);
        }
    }
}
