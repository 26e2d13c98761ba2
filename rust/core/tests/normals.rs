//! The stream's normals (rand_distr's ziggurat on xoshiro256++, one stream per
//! (seed, path)) have the standard normal law: raw moments to the fourth, the
//! Kolmogorov-Smirnov distance, the tail frequency beyond 4 sigma and the
//! lag-1 correlation, each within 5 standard errors (fixed seeds).

use stochpore_core::brownian::PathNoise;

/// `n` normals: `paths` streams of seed `seed`, `n / paths` each.
fn draws(seed: u64, paths: u64, n: usize) -> Vec<f64> {
    let per = n / paths as usize;
    (0..paths)
        .flat_map(|p| {
            let mut s = PathNoise::new(seed, p);
            (0..per).map(move |_| s.normal())
        })
        .collect()
}

#[test]
fn raw_moments_to_the_fourth() {
    let n = 1usize << 22;
    let z = draws(11, 64, n);
    let mut m = [0.0f64; 4];
    for &x in &z {
        let x2 = x * x;
        m[0] += x;
        m[1] += x2;
        m[2] += x2 * x;
        m[3] += x2 * x2;
    }
    let exact = [0.0, 1.0, 0.0, 3.0];
    // sd of z^k: sqrt(E z^2k - (E z^k)^2) = 1, sqrt 2, sqrt 15, sqrt 96.
    let sd = [1.0, 2f64.sqrt(), 15f64.sqrt(), 96f64.sqrt()];
    for k in 0..4 {
        let mean = m[k] / n as f64;
        let se = sd[k] / (n as f64).sqrt();
        assert!(
            (mean - exact[k]).abs() < 5.0 * se,
            "E z^{} = {mean}, expected {} +- 5 x {se:e}",
            k + 1,
            exact[k]
        );
    }
}

fn phi(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

#[test]
fn kolmogorov_smirnov_distance() {
    let n = 1usize << 20;
    let mut z = draws(3, 16, n);
    z.sort_by(f64::total_cmp);
    let d = z
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = phi(x);
            (f - i as f64 / n as f64).max((i + 1) as f64 / n as f64 - f)
        })
        .fold(0.0, f64::max);
    // P(sqrt(n) D > 2.6) ~ 2 exp(-2 x 2.6^2) = 3e-6 (Kolmogorov's limit law).
    assert!(
        (n as f64).sqrt() * d < 2.6,
        "sqrt(n) D = {}",
        (n as f64).sqrt() * d
    );
}

#[test]
fn tail_frequency_beyond_four_sigma() {
    let n = 1usize << 22;
    let z = draws(5, 32, n);
    let p = libm::erfc(4.0 / std::f64::consts::SQRT_2);
    for (side, count) in [
        ("upper", z.iter().filter(|&&x| x > 4.0).count()),
        ("lower", z.iter().filter(|&&x| x < -4.0).count()),
    ] {
        let (mean, se) = (0.5 * p * n as f64, (0.5 * p * n as f64).sqrt());
        assert!(
            (count as f64 - mean).abs() < 5.0 * se,
            "{side} tail: {count} beyond 4 sigma, expected {mean:.1} +- 5 x {se:.1}"
        );
    }
}

#[test]
fn successive_normals_are_uncorrelated() {
    // Lag-1 correlation: E z_n z_(n+1) = 0 with sd 1 / sqrt(n).
    let n = 1usize << 21;
    let z = draws(9, 8, n);
    let c: f64 = z.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n - 1) as f64;
    assert!(c.abs() < 5.0 / (n as f64).sqrt(), "lag-1 correlation {c}");
}

#[test]
fn lane_draws_tail_beyond_five_sigma() {
    // The lane groups' draws (`StreamLanes`, the kernels' source; each lane
    // its path's `PathNoise` bit for bit): 2^27 normals put about 77 beyond
    // 5 sigma, counted against 1 - Phi(5) = 2.87e-7 per side, within 5
    // Poisson standard errors.
    use stochpore_core::brownian::StreamLanes;
    let (paths, rows) = (16usize, 1usize << 23);
    let streams: Vec<PathNoise> = (0..paths as u64).map(|p| PathNoise::new(21, p)).collect();
    let mut lanes = StreamLanes::<16>::new(streams.iter());
    let (mut upper, mut lower) = (0usize, 0usize);
    for _ in 0..rows {
        for z in lanes.normals(paths) {
            upper += usize::from(z > 5.0);
            lower += usize::from(z < -5.0);
        }
    }
    let n = (paths * rows) as f64;
    let p = 0.5 * libm::erfc(5.0 / std::f64::consts::SQRT_2);
    for (side, count) in [("upper", upper), ("lower", lower)] {
        let (mean, se) = (p * n, (p * n).sqrt());
        assert!(
            (count as f64 - mean).abs() < 5.0 * se,
            "{side} tail: {count} beyond 5 sigma, expected {mean:.1} +- 5 x {se:.1}"
        );
    }
}
