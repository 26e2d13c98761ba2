//! The stream's normal generator (ChaCha8 words, SIMD Box-Muller in batches):
//! normal n of path p is a function of (seed, p, n) alone, and the draws have
//! the standard normal law: raw moments to the fourth, the
//! Kolmogorov-Smirnov distance, and the tail frequency beyond 4 sigma, each
//! within 5 standard errors (fixed seeds). The tail out to 8.6 sigma rests on
//! the radius map, checked to double precision in `brownian::normal`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use stochpore_core::brownian::{PathNoise, normal};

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
fn normal_n_is_box_muller_on_words_n_and_n_plus_1() {
    for (seed, path) in [(1, 0), (7, 12345), (u64::MAX, 3)] {
        let mut s = PathNoise::new(seed, path);
        let stream: Vec<f64> = (0..300).map(|_| s.normal()).collect();
        // Any pair, read directly at its word position (2 u32 words per u64).
        for pair in [0u64, 1, 31, 32, 33, 77, 149] {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(path);
            rng.set_word_pos(4 * pair as u128);
            let w1 = rng.next_u64();
            let (x, y) = normal::pair(w1, rng.next_u64());
            let n = 2 * pair as usize;
            assert_eq!(
                x.to_bits(),
                stream[n].to_bits(),
                "seed {seed} path {path} n {n}"
            );
            assert_eq!(y.to_bits(), stream[n + 1].to_bits());
        }
    }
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
fn pairs_are_uncorrelated_within_and_across_batches() {
    // Lag-1 correlation (the two normals of a pair, and pair to pair across
    // the batch boundary): E z_n z_(n+1) = 0 with sd 1 / sqrt(n).
    let n = 1usize << 21;
    let z = draws(9, 8, n);
    let c: f64 = z.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n - 1) as f64;
    assert!(c.abs() < 5.0 / (n as f64).sqrt(), "lag-1 correlation {c}");
}
