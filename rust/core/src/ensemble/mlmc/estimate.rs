//! What the levels estimate: per cell the telescoping sums
//! E[P_L] = E[P_0] + sum_l E[P_l - P_{l-1}] of the first and second moments,
//! and, for a target quantity (a cell's mean or std), each level's
//! correction with its variance, its standard error and bias.

use super::level::LevelSums;

/// A quantity the target bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Quantity {
    /// The mean of value cell c.
    Mean(usize),
    /// The standard deviation of value cell c.
    Std(usize),
}

impl Quantity {
    pub fn cell(self) -> usize {
        match self {
            Quantity::Mean(c) | Quantity::Std(c) => c,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Quantity::Mean(_) => "mean",
            Quantity::Std(_) => "std",
        }
    }
}

/// The levels sampled so far.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Levels {
    pub sums: Vec<LevelSums>,
    /// Per cell the pilot mean every level's values are taken from.
    pub shift: Vec<f64>,
    /// Model steps per sample at each level (fine and coarse together).
    pub cost: Vec<f64>,
}

impl Levels {
    fn sampled(&self) -> impl Iterator<Item = &LevelSums> {
        self.sums.iter().filter(|s| s.n > 0)
    }

    /// E[P] - shift and E[(P - shift)^2] of cell c.
    fn raw(&self, c: usize) -> (f64, f64) {
        self.sampled()
            .fold((0.0, 0.0), |(a, b), s| (a + s.y(c).0, b + s.z(c).0))
    }

    pub fn mean(&self, c: usize) -> f64 {
        self.shift[c] + self.raw(c).0
    }

    /// The standard deviation sqrt(E[P^2] - E[P]^2), clipped at 0.
    pub fn std(&self, c: usize) -> f64 {
        let (m1, m2) = self.raw(c);
        let v = m2 - m1 * m1;
        // f64::max would turn an undefined cell's NaN into 0.
        if v.is_nan() { v } else { v.max(0.0).sqrt() }
    }

    pub fn estimate(&self, q: Quantity) -> f64 {
        match q {
            Quantity::Mean(c) => self.mean(c),
            Quantity::Std(c) => self.std(c),
        }
    }

    /// Per level: the mean and variance of q's correction. The std's is its
    /// first-order (delta-method) part (z - 2 m y) / (2 sigma).
    pub fn corrections(&self, q: Quantity) -> Vec<(f64, f64)> {
        match q {
            Quantity::Mean(c) => self.sums.iter().map(|s| s.y(c)).collect(),
            Quantity::Std(c) => {
                let m = self.raw(c).0;
                let sd = self.std(c);
                self.sums
                    .iter()
                    .map(|s| {
                        if sd == 0.0 {
                            return (0.0, 0.0);
                        }
                        let ((my, vy), (mz, vz)) = (s.y(c), s.z(c));
                        let v = vz + 4.0 * m * m * vy - 4.0 * m * s.cov_yz(c);
                        (
                            (mz - 2.0 * m * my) / (2.0 * sd),
                            v.max(0.0) / (4.0 * sd * sd),
                        )
                    })
                    .collect()
            }
        }
    }

    /// The standard error sqrt(sum_l V_l / N_l) of q.
    pub fn se(&self, q: Quantity) -> f64 {
        self.corrections(q)
            .iter()
            .zip(&self.sums)
            .filter(|(_, s)| s.n > 0)
            .map(|((_, v), s)| v / s.n as f64)
            .sum::<f64>()
            .sqrt()
    }

    /// The standard error of the mean of any cell (value or event).
    pub fn sem(&self, c: usize) -> f64 {
        self.se(Quantity::Mean(c))
    }

    /// Samples per level.
    pub fn counts(&self) -> Vec<u64> {
        self.sums.iter().map(|s| s.n).collect()
    }
}

/// Giles's (2015) remedy for corrections too small to trust at the finest
/// levels: from level 2 on, |E Y_l| and V_l are at least half the value the
/// rates carry over from the level below.
pub fn regularised(corr: &[(f64, f64)], alpha: f64, beta: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = corr.iter().map(|&(m, v)| (m.abs(), v)).collect();
    for l in 2..out.len() {
        let (m0, v0) = out[l - 1];
        out[l].0 = out[l].0.max(0.5 * m0 / 2f64.powf(alpha));
        out[l].1 = out[l].1.max(0.5 * v0 / 2f64.powf(beta));
    }
    out
}

/// The bias left beyond the finest level L from the last levels' mean
/// corrections and weak rate alpha: max_i |E Y_(L-i)| 2^(-alpha i) /
/// (2^alpha - 1) over i = 0, 1, 2 (levels >= 1 only).
pub fn bias(abs_means: &[f64], alpha: f64) -> f64 {
    let top = abs_means.len() - 1;
    (0..=2.min(top.saturating_sub(1)))
        .map(|i| abs_means[top - i] * 2f64.powf(-alpha * i as f64))
        .fold(0.0, f64::max)
        / (2f64.powf(alpha) - 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bias_of_exact_first_order_corrections() {
        // E Y_l = 2^-l: the remainder sum_{l > L} 2^-l = 2^-L.
        let m: Vec<f64> = (0..5).map(|l| 2f64.powi(-l)).collect();
        assert!((bias(&m, 1.0) - 2f64.powi(-4)).abs() < 1e-15);
    }
}
