//! BSDF test harness: χ² goodness of fit of `sample` against `pdf` (as
//! Mitsuba's `chi2` tests), white-furnace energy checks and reciprocity.

use super::{Bsdf, Dielectric, Lambertian, MetallicRoughness, Mirror};
use crate::Rgb;
use crate::rng::Rng;
use glam::Vec3;
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f32::consts::PI;

const THETA_BINS: usize = 20;
const PHI_BINS: usize = 40;

fn dir(cos_theta: f32, phi: f32) -> Vec3 {
    let s = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    Vec3::new(s * phi.cos(), s * phi.sin(), cos_theta)
}

fn bin_of(w: Vec3) -> usize {
    let c = ((w.z.clamp(-1.0, 1.0) + 1.0) * 0.5 * THETA_BINS as f32) as usize;
    let mut phi = w.y.atan2(w.x);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    let p = (phi / (2.0 * PI) * PHI_BINS as f32) as usize;
    c.min(THETA_BINS - 1) * PHI_BINS + p.min(PHI_BINS - 1)
}

/// χ² test of `bsdf.sample` against `bsdf.pdf` for direction `wo`; returns
/// the p-value. Bins are equal-area cells in (cos θ, φ); expected counts
/// integrate the pdf over each cell (`integrate_cells`).
pub fn chi2_p_value(bsdf: &Bsdf, wo: Vec3, samples: usize, seed: u64) -> f64 {
    let mut observed = vec![0.0f64; THETA_BINS * PHI_BINS];
    let mut rng = Rng::for_key(seed, 0, 0);
    for _ in 0..samples {
        let (ul, u) = (rng.uniform(), rng.uniform2());
        if let Some(s) = bsdf.sample(wo, ul, u) {
            // Weight must agree with eval/pdf for every sample.
            let expected = bsdf.eval(wo, s.wi) * s.wi.z.abs() / bsdf.pdf(wo, s.wi);
            let err = (s.weight - expected).abs().max_element();
            assert!(
                err <= 1e-3 * expected.max_element().max(1.0),
                "weight {:?} vs {:?}",
                s.weight,
                expected
            );
            assert!((s.pdf - bsdf.pdf(wo, s.wi)).abs() <= 1e-3 * s.pdf.max(1.0));
            observed[bin_of(s.wi)] += 1.0;
        }
    }
    let expected: Vec<f64> = integrate_cells(|w| bsdf.pdf(wo, w) as f64)
        .into_iter()
        .map(|e| e * samples as f64)
        .collect();
    // Pool cells with small expectations (Mitsuba's rule: expected < 5).
    let mut order: Vec<usize> = (0..expected.len()).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let (mut pooled_e, mut pooled_o) = (0.0, 0.0);
    let mut chi2 = 0.0;
    let mut dof = 0usize;
    for i in order {
        if expected[i] < 5.0 {
            pooled_e += expected[i];
            pooled_o += observed[i];
            if observed[i] > 0.0 && expected[i] == 0.0 {
                panic!("sample landed where pdf is zero (cell {i})");
            }
            continue;
        }
        let c = (observed[i] - expected[i]).powi(2) / expected[i];
        chi2 += c;
        dof += 1;
    }
    if pooled_e >= 5.0 {
        chi2 += (pooled_o - pooled_e).powi(2) / pooled_e;
        dof += 1;
    }
    let dist = ChiSquared::new((dof.max(2) - 1) as f64).unwrap();
    1.0 - dist.cdf(chi2)
}

/// Integral of `g` over each (cos θ, φ) cell: midpoint rule refined until
/// two resolutions agree (sharp lobes at grazing angles need it).
fn integrate_cells(g: impl Fn(Vec3) -> f64) -> Vec<f64> {
    let dc = 2.0 / THETA_BINS as f64;
    let dp = 2.0 * std::f64::consts::PI / PHI_BINS as f64;
    let cell = |ti: usize, pi: usize, sub: usize| {
        let mut acc = 0.0f64;
        for a in 0..sub {
            for b in 0..sub {
                let c = -1.0 + dc * (ti as f64 + (a as f64 + 0.5) / sub as f64);
                let p = dp * (pi as f64 + (b as f64 + 0.5) / sub as f64);
                acc += g(dir(c as f32, p as f32));
            }
        }
        acc / (sub * sub) as f64 * dc * dp
    };
    let mut out = Vec::with_capacity(THETA_BINS * PHI_BINS);
    for ti in 0..THETA_BINS {
        for pi in 0..PHI_BINS {
            let mut sub = 8;
            let mut prev = cell(ti, pi, sub);
            loop {
                sub *= 2;
                let next = cell(ti, pi, sub);
                let converged = (next - prev).abs() <= 1e-4 * next.abs().max(1e-9) + 1e-9;
                prev = next;
                if converged || sub >= 256 {
                    break;
                }
            }
            out.push(prev);
        }
    }
    out
}

/// Albedo `∫ f |cos| dω` at `wo` by importance sampling (mean sample weight).
pub fn albedo_sampled(bsdf: &Bsdf, wo: Vec3, n: usize, seed: u64) -> Rgb {
    let mut rng = Rng::for_key(seed, 1, 0);
    let mut s = Rgb::ZERO;
    for _ in 0..n {
        if let Some(b) = bsdf.sample(wo, rng.uniform(), rng.uniform2()) {
            s += b.weight;
        }
    }
    s / n as f32
}

/// Albedo by deterministic quadrature of `eval` (independent of `sample`).
pub fn albedo_quadrature(bsdf: &Bsdf, wo: Vec3) -> Rgb {
    let c = |ch: usize| {
        integrate_cells(|w| (bsdf.eval(wo, w)[ch] * w.z.abs()) as f64)
            .iter()
            .sum::<f64>() as f32
    };
    Rgb::new(c(0), c(1), c(2))
}

fn smooth_bsdfs() -> Vec<(&'static str, Bsdf)> {
    let base = Rgb::new(0.9, 0.6, 0.3);
    vec![
        ("lambertian", Bsdf::Lambertian(Lambertian { albedo: base })),
        (
            "metal r=0.3",
            Bsdf::MetallicRoughness(MetallicRoughness::new(base, 1.0, 0.3, 1.5, 1.0, Rgb::ONE)),
        ),
        (
            "metal r=0.7",
            Bsdf::MetallicRoughness(MetallicRoughness::new(base, 1.0, 0.7, 1.5, 1.0, Rgb::ONE)),
        ),
        (
            "plastic r=0.2",
            Bsdf::MetallicRoughness(MetallicRoughness::new(base, 0.0, 0.2, 1.5, 1.0, Rgb::ONE)),
        ),
        (
            "plastic r=0.9",
            Bsdf::MetallicRoughness(MetallicRoughness::new(base, 0.0, 0.9, 1.5, 1.0, Rgb::ONE)),
        ),
        (
            "half-metal r=0.5",
            Bsdf::MetallicRoughness(MetallicRoughness::new(base, 0.5, 0.5, 1.4, 0.8, Rgb::ONE)),
        ),
    ]
}

fn outgoing_dirs() -> Vec<Vec3> {
    [0.95f32, 0.6, 0.25, 0.05].iter().map(|&c| dir(c, 0.7)).collect()
}

#[test]
fn chi2_sample_matches_pdf() {
    let mut tests = 0;
    let mut results = Vec::new();
    for (name, b) in smooth_bsdfs() {
        for (k, wo) in outgoing_dirs().into_iter().enumerate() {
            let p = chi2_p_value(&b, wo, 400_000, 100 + k as u64);
            results.push((name, wo.z, p));
            tests += 1;
        }
    }
    // Šidák-corrected significance 1% over all tests.
    let alpha = 1.0 - (1.0 - 0.01f64).powf(1.0 / tests as f64);
    for (name, cos, p) in &results {
        assert!(*p > alpha, "{name} at cos θo = {cos}: p = {p} < {alpha}");
    }
}

#[test]
fn white_furnace_energy_conservation() {
    for (name, b) in smooth_bsdfs() {
        for wo in outgoing_dirs() {
            let a = albedo_sampled(&b, wo, 200_000, 5);
            assert!(a.max_element() <= 1.0 + 0.01, "{name}: albedo {a:?} > 1");
            let q = albedo_quadrature(&b, wo);
            let tol = 0.01 * a.max_element().max(0.2);
            assert!(
                (a - q).abs().max_element() < tol,
                "{name} cos {}: sampled {a:?} vs quadrature {q:?}",
                wo.z
            );
        }
    }
    // Lambertian: exactly its albedo.
    let l = Bsdf::Lambertian(Lambertian {
        albedo: Rgb::splat(0.8),
    });
    let a = albedo_sampled(&l, dir(0.5, 0.1), 10_000, 1);
    assert!((a - Rgb::splat(0.8)).abs().max_element() < 1e-4, "{a:?}");
    // A white metal with α→0 loses energy only to single-scattering shadowing, never gains.
    let white = Bsdf::MetallicRoughness(MetallicRoughness::new(Rgb::ONE, 1.0, 0.05, 1.5, 1.0, Rgb::ONE));
    let a = albedo_sampled(&white, dir(0.9, 0.0), 100_000, 2);
    assert!(a.x > 0.97 && a.x <= 1.001, "smooth white metal albedo {a:?}");
}

#[test]
fn ideal_specular_conserves_energy() {
    let m = Bsdf::Mirror(Mirror { f0: Rgb::ONE });
    let d = Bsdf::Dielectric(Dielectric::new(1.5));
    assert!(m.is_delta() && d.is_delta());
    for c in [1.0f32, 0.7, 0.2, 0.01] {
        let wo = dir(c, 0.3);
        let s = m.sample(wo, 0.5, glam::Vec2::splat(0.5)).unwrap();
        assert_eq!(s.weight, Rgb::ONE);
        assert!((s.wi.z - wo.z).abs() < 1e-6);
        // Dielectric: reflection + refraction probabilities sum to one,
        // each with weight one (flux is conserved), from both sides.
        for side in [1.0f32, -1.0] {
            let w = Vec3::new(wo.x, wo.y, side * wo.z);
            let a = albedo_sampled(&d, w, 20_000, 3);
            assert!((a - Rgb::ONE).abs().max_element() < 1e-5, "dielectric albedo {a:?}");
        }
    }
}

#[test]
fn reciprocity() {
    let mut rng = Rng::for_key(9, 0, 0);
    for (name, b) in smooth_bsdfs() {
        for _ in 0..2000 {
            let a = crate::sampling::cosine_hemisphere(rng.uniform2());
            let c = crate::sampling::cosine_hemisphere(rng.uniform2());
            let f1 = b.eval(a, c);
            let f2 = b.eval(c, a);
            assert!(
                (f1 - f2).abs().max_element() <= 1e-4 * f1.max_element().max(1.0),
                "{name}: {f1:?} vs {f2:?}"
            );
        }
    }
}
