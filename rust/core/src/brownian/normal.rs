//! Standard normals from ChaCha8 words by Box-Muller, `WIDTH` pairs at a
//! time in SIMD lanes: two words give two normals through the crate's log and
//! wide's sin/cos (branch-free, no FMA), so a pair's bits depend on its two
//! words alone, whether it is computed alone or in a batch, on any x86-64.
//!
//! Uniforms are u = (k + 1/2) 2^-53 for the word's top 53 bits k, rounded to
//! double: in (0, 1] (the top k rounds to 1, radius 0, probability 2^-53).
//! The radius sqrt(-2 ln u1) is finite and reaches 8.6 sigma, and
//! P(R > r) = exp(-r^2/2) holds to 2^-53 absolute wherever the radius map is
//! accurate.

use crate::lanes::{Lanes, WIDTH};

const SCALE: f64 = 1.0 / (1u64 << 53) as f64;

/// The uniform in (0, 1] of a 64-bit word (its top 53 bits).
#[inline(always)]
pub fn uniform(w: u64) -> f64 {
    ((w >> 11) as f64 + 0.5) * SCALE
}

/// The radius sqrt(-2 ln u1) and the angle 2 pi u2 of a pair, lane-wise.
#[inline(always)]
fn polar(u1: Lanes, u2: Lanes) -> (Lanes, Lanes, Lanes) {
    let r = (Lanes::splat(-2.0) * u1.ln()).sqrt();
    let (s, c) = (Lanes::splat(std::f64::consts::TAU) * u2).sin_cos();
    (r, c, s)
}

/// Two standard normals (r cos theta, r sin theta) from two words: bitwise
/// one lane of [`fill`].
#[inline(always)]
pub fn pair(w1: u64, w2: u64) -> (f64, f64) {
    let (r, c, s) = polar(Lanes::splat(uniform(w1)), Lanes::splat(uniform(w2)));
    let (r, c, s) = (r.to_array()[0], c.to_array()[0], s.to_array()[0]);
    (r * c, r * s)
}

/// Normals 2i and 2i + 1 of `out` from words 2i and 2i + 1, `WIDTH` pairs
/// per SIMD step (`words` and `out` of equal length, a multiple of
/// 2 `WIDTH`).
pub fn fill(words: &[u64], out: &mut [f64]) {
    debug_assert!(words.len() == out.len() && words.len() % (2 * WIDTH) == 0);
    for (w, o) in words
        .chunks_exact(2 * WIDTH)
        .zip(out.chunks_exact_mut(2 * WIDTH))
    {
        let u1 = Lanes::new(std::array::from_fn(|i| uniform(w[2 * i])));
        let u2 = Lanes::new(std::array::from_fn(|i| uniform(w[2 * i + 1])));
        let (r, c, s) = polar(u1, u2);
        let (x, y) = ((r * c).to_array(), (r * s).to_array());
        for i in 0..WIDTH {
            o[2 * i] = x[i];
            o[2 * i + 1] = y[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_batch_is_bitwise_its_pairs() {
        let words: Vec<u64> = (0..64u64)
            .map(|i| i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (i << 7))
            .collect();
        let mut out = vec![0.0; 64];
        fill(&words, &mut out);
        for i in 0..32 {
            let (x, y) = pair(words[2 * i], words[2 * i + 1]);
            assert_eq!(x.to_bits(), out[2 * i].to_bits());
            assert_eq!(y.to_bits(), out[2 * i + 1].to_bits());
        }
    }

    /// The tail law rests on the radius map: P(R > r) = P(U1 < exp(-r^2 / 2))
    /// is exact for a uniform U1, so the map must hold to double precision
    /// out to the largest radius (smallest u1), 6 sigma and beyond.
    #[test]
    fn the_radius_is_accurate_deep_into_the_tails() {
        let mut worst: f64 = 0.0;
        // u1 from 2^-54 (8.6 sigma) to 1 - 2^-54, log-spaced and near 1.
        let mut us: Vec<f64> = (0..=4000)
            .map(|i| uniform(((1u64 << 53) as f64 * 2f64.powf(-53.0 * i as f64 / 4000.0)) as u64))
            .collect();
        us.extend((1..1000).map(|i| uniform(u64::MAX - (i << 20))));
        for u in us {
            let (r, _, _) = polar(Lanes::splat(u), Lanes::splat(0.0));
            let exact = (-2.0 * u.ln()).sqrt();
            worst = worst.max((r.to_array()[0] - exact).abs() / exact);
        }
        assert!(
            worst < 1e-15,
            "worst relative error of the radius {worst:e}"
        );
        // The extreme radii: the law reaches past 6 sigma, and stays finite.
        let (r, _, _) = polar(Lanes::splat(uniform(0)), Lanes::splat(0.0));
        let r = r.to_array()[0];
        assert!(r.is_finite() && r > 8.5, "largest radius {r}");
        let (r, _, _) = polar(Lanes::splat(uniform(u64::MAX)), Lanes::splat(0.0));
        assert_eq!(r.to_array()[0], 0.0);
    }

    #[test]
    fn the_angle_is_accurate() {
        let mut worst: f64 = 0.0;
        for i in 0..10_000u64 {
            let u = uniform(i.wrapping_mul(0x2545_F491_4F6C_DD1D));
            let (_, c, s) = polar(Lanes::splat(0.5), Lanes::splat(u));
            let t = std::f64::consts::TAU * u;
            worst = worst
                .max((c.to_array()[0] - t.cos()).abs())
                .max((s.to_array()[0] - t.sin()).abs());
        }
        assert!(worst < 4e-16, "worst absolute error of cos, sin {worst:e}");
    }
}
