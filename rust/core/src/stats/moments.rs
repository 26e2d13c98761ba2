//! Streaming central moments to fourth order: Welford/Pebay single-value
//! updates and the Chan-Pebay pairwise merge (Pebay, Sandia report
//! SAND2008-6212). Merging is exact in arithmetic but not in floating point,
//! so the ensemble merges in a fixed order (see `ensemble`).

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Moments {
    pub n: u64,
    pub mean: f64,
    /// Sums of powers of deviations from the mean, orders 2..4.
    pub m2: f64,
    pub m3: f64,
    pub m4: f64,
    pub min: f64,
    pub max: f64,
}

impl Default for Moments {
    fn default() -> Self {
        Moments {
            n: 0,
            mean: 0.0,
            m2: 0.0,
            m3: 0.0,
            m4: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        }
    }
}

/// Summary of a `Moments`: sample variance with n - 1, population-moment
/// skewness g1 = sqrt(n) M3 / M2^1.5 and excess kurtosis g2 = n M4 / M2^2 - 3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    pub n: u64,
    pub mean: f64,
    pub std: f64,
    pub sem: f64,
    pub skew: f64,
    pub kurt: f64,
    pub min: f64,
    pub max: f64,
}

impl Moments {
    #[inline]
    pub fn push(&mut self, x: f64) {
        let n1 = self.n as f64;
        self.n += 1;
        let n = self.n as f64;
        let delta = x - self.mean;
        let dn = delta / n;
        let dn2 = dn * dn;
        let term1 = delta * dn * n1;
        self.mean += dn;
        self.m4 += term1 * dn2 * (n * n - 3.0 * n + 3.0) + 6.0 * dn2 * self.m2 - 4.0 * dn * self.m3;
        self.m3 += term1 * dn * (n - 2.0) - 3.0 * dn * self.m2;
        self.m2 += term1;
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }

    pub fn merge(&mut self, o: &Moments) {
        if o.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *o;
            return;
        }
        let (na, nb) = (self.n as f64, o.n as f64);
        let n = na + nb;
        let d = o.mean - self.mean;
        let d2 = d * d;
        let d3 = d2 * d;
        let d4 = d2 * d2;
        let m2 = self.m2 + o.m2 + d2 * na * nb / n;
        let m3 = self.m3
            + o.m3
            + d3 * na * nb * (na - nb) / (n * n)
            + 3.0 * d * (na * o.m2 - nb * self.m2) / n;
        let m4 = self.m4
            + o.m4
            + d4 * na * nb * (na * na - na * nb + nb * nb) / (n * n * n)
            + 6.0 * d2 * (na * na * o.m2 + nb * nb * self.m2) / (n * n)
            + 4.0 * d * (na * o.m3 - nb * self.m3) / n;
        self.mean += d * nb / n;
        self.m2 = m2;
        self.m3 = m3;
        self.m4 = m4;
        self.n += o.n;
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
    }

    /// Undefined entries (no data, or zero spread for skew and kurtosis) are NaN.
    pub fn summary(&self) -> Summary {
        let n = self.n as f64;
        let var = if self.n > 1 {
            (self.m2 / (n - 1.0)).max(0.0)
        } else {
            f64::NAN
        };
        let std = if self.n == 1 { 0.0 } else { var.sqrt() };
        let (skew, kurt) = if self.n > 1 && self.m2 > 0.0 {
            (
                // m2^1.5 as m2 sqrt(m2): IEEE sqrt is exact everywhere, pow is not.
                n.sqrt() * self.m3 / (self.m2 * self.m2.sqrt()),
                n * self.m4 / (self.m2 * self.m2) - 3.0,
            )
        } else {
            (f64::NAN, f64::NAN)
        };
        let empty = self.n == 0;
        Summary {
            n: self.n,
            mean: if empty { f64::NAN } else { self.mean },
            std: if empty { f64::NAN } else { std },
            sem: if empty { f64::NAN } else { std / n.sqrt() },
            skew,
            kurt,
            min: if empty { f64::NAN } else { self.min },
            max: if empty { f64::NAN } else { self.max },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_pass(xs: &[f64]) -> (f64, f64, f64, f64) {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let c = |k: i32| xs.iter().map(|x| (x - mean).powi(k)).sum::<f64>();
        let (m2, m3, m4) = (c(2), c(3), c(4));
        (
            mean,
            (m2 / (n - 1.0)).sqrt(),
            n.sqrt() * m3 / m2.powf(1.5),
            n * m4 / (m2 * m2) - 3.0,
        )
    }

    fn data() -> Vec<f64> {
        // A skewed, heavy-ish sample with a large offset (tests cancellation).
        (0..1000)
            .map(|i| 1e6 + ((i * 7919) % 1000) as f64 / 1000.0)
            .map(|u: f64| u + (u - 1e6).powi(3))
            .collect()
    }

    #[test]
    fn push_matches_two_pass() {
        let xs = data();
        let mut m = Moments::default();
        xs.iter().for_each(|&x| m.push(x));
        let s = m.summary();
        let (mean, std, skew, kurt) = two_pass(&xs);
        assert!((s.mean - mean).abs() < 1e-12 * mean.abs());
        assert!((s.std - std).abs() < 1e-9 * std);
        assert!((s.skew - skew).abs() < 1e-7);
        assert!((s.kurt - kurt).abs() < 1e-7);
    }

    #[test]
    fn merge_matches_single_stream() {
        let xs = data();
        let mut whole = Moments::default();
        xs.iter().for_each(|&x| whole.push(x));
        for split in [1, 10, 333, 999] {
            let (mut a, mut b) = (Moments::default(), Moments::default());
            xs[..split].iter().for_each(|&x| a.push(x));
            xs[split..].iter().for_each(|&x| b.push(x));
            a.merge(&b);
            let (s, w) = (a.summary(), whole.summary());
            assert_eq!(s.n, w.n);
            assert!((s.mean - w.mean).abs() < 1e-12 * w.mean.abs());
            assert!((s.std - w.std).abs() < 1e-9 * w.std);
            assert!((s.skew - w.skew).abs() < 1e-7);
            assert!((s.kurt - w.kurt).abs() < 1e-7);
            assert_eq!((s.min, s.max), (w.min, w.max));
        }
    }

    #[test]
    fn degenerate_cases_are_explicit() {
        let mut m = Moments::default();
        assert!(m.summary().mean.is_nan());
        m.push(2.0);
        let s = m.summary();
        assert_eq!((s.mean, s.std, s.sem), (2.0, 0.0, 0.0));
        m.push(2.0);
        assert!(m.summary().skew.is_nan());
    }
}
