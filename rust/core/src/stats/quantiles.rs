//! Quantiles from DDSketch (Masson, Rim, Lee, VLDB 2019; crate
//! `sketches-ddsketch`). The q-quantile is the order statistic x_(k),
//! k = floor(q (n - 1)) counted from 0, returned to relative accuracy
//! `accuracy`: |estimate - x_(k)| <= accuracy |x_(k)|. Values with
//! |x| < MIN_MAGNITUDE count as 0. The sketch keeps only bucket counts, so a
//! merge is exact and its result does not depend on the order of merging.
//!
//! A relative bound is useless for a radius that varies by 1e-5 of itself, so
//! the ensemble feeds x - c, with c a per-cell reference (the mean of the
//! first leaf of paths): the bound becomes accuracy |x_(k) - c|, a fraction
//! of the spread.

use sketches_ddsketch::{Config, DDSketch};

/// Below this magnitude a value is stored as exactly 0.
pub const MIN_MAGNITUDE: f64 = 1e-300;
/// Enough buckets that the store never collapses (which would break the
/// bound and order independence): 2^20 buckets span e^(2e4) at accuracy 0.01.
const MAX_BINS: u32 = 1 << 20;

#[derive(Clone)]
pub struct QuantileSketch {
    sketch: DDSketch,
}

impl QuantileSketch {
    pub fn new(accuracy: f64) -> Self {
        QuantileSketch {
            sketch: DDSketch::new(Config::new(accuracy, MAX_BINS, MIN_MAGNITUDE)),
        }
    }

    #[inline]
    pub fn push(&mut self, x: f64) {
        self.sketch.add(x);
    }

    pub fn merge(&mut self, o: &QuantileSketch) {
        // Same config by construction; a mismatch is a programming error.
        self.sketch
            .merge(&o.sketch)
            .expect("quantile sketches share one configuration");
    }

    pub fn count(&self) -> u64 {
        self.sketch.count() as u64
    }

    /// The q-quantile, or NaN for an empty sketch.
    pub fn quantile(&self, q: f64) -> f64 {
        self.sketch.quantile(q).ok().flatten().unwrap_or(f64::NAN)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn within_bound_of_exact_order_statistic() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for accuracy in [0.001, 0.005, 0.02] {
            // Mixed signs, zeros and a wide dynamic range.
            let xs: Vec<f64> = (0..20_001)
                .map(|i| {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    if i % 50 == 0 {
                        0.0
                    } else {
                        z.signum() * (4.0 * z).exp() * 1e-6
                    }
                })
                .collect();
            let mut parts: Vec<QuantileSketch> =
                (0..7).map(|_| QuantileSketch::new(accuracy)).collect();
            for (i, x) in xs.iter().enumerate() {
                parts[i % 7].push(*x);
            }
            let mut merged = QuantileSketch::new(accuracy);
            parts.iter().for_each(|p| merged.merge(p));
            let mut sorted = xs.clone();
            sorted.sort_by(f64::total_cmp);
            for q in [0.001, 0.05, 0.25, 0.5, 0.75, 0.95, 0.999] {
                let k = (q * (sorted.len() - 1) as f64).floor() as usize;
                let exact = sorted[k];
                let est = merged.quantile(q);
                assert!(
                    (est - exact).abs() <= accuracy * exact.abs() * (1.0 + 1e-12),
                    "accuracy {accuracy} q {q}: {est} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn merge_order_does_not_matter() {
        let mut a = QuantileSketch::new(0.01);
        let mut b = QuantileSketch::new(0.01);
        (0..100).for_each(|i| a.push(i as f64 - 30.0));
        (0..57).for_each(|i| b.push((i as f64).powi(2)));
        let mut ab = a.clone();
        ab.merge(&b);
        let mut ba = b.clone();
        ba.merge(&a);
        for q in [0.1, 0.5, 0.9] {
            assert_eq!(ab.quantile(q).to_bits(), ba.quantile(q).to_bits());
        }
    }
}
