//! Streaming central moments to fourth order: Welford/Pebay single-value
//! updates and the Chan-Pebay pairwise merge (Pebay, Sandia report
//! SAND2008-6212). Merging is exact in arithmetic but not in floating point,
//! so the ensemble merges in a fixed order (see `ensemble`).

use crate::lanes::Pack;
use crate::simd::Kernel;

crate::simd::copies!(fn dispatch);

/// Cells [`Moments::push_gang`] updates side by side.
pub const GANG: usize = 8;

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

    /// `ms[j].push(x)` for every x of `xs[j]` in order, all the same length,
    /// the cells in lanes: each lane does `push`'s operations in `push`'s
    /// order, so the same bits, while the GANG chains of dependent divisions
    /// overlap (one cell's stalled the next when pushed one by one).
    pub fn push_gang(ms: &mut [Moments; GANG], xs: [&[f64]; GANG]) {
        dispatch(Gang { ms, xs });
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

struct Gang<'a> {
    ms: &'a mut [Moments; GANG],
    xs: [&'a [f64]; GANG],
}

impl Kernel for Gang<'_> {
    type Output = ();

    /// Eight lanes whatever the copy's width: the gang is the cells.
    #[inline(always)]
    fn run<const W: usize>(self) {
        let Gang { ms, xs } = self;
        let len = xs[0].len();
        assert!(
            xs.iter().all(|x| x.len() == len),
            "a gang's cells hold as many values"
        );
        // Each slice cut to `len`, so that the loop's loads need no checks.
        let xs = xs.map(|x| &x[..len]);
        let field = |f: fn(&Moments) -> f64| Pack::<GANG>(std::array::from_fn(|j| f(&ms[j])));
        // Counts as f64 from here: exact below 2^53, as `n as f64` is.
        let mut count = field(|m| m.n as f64);
        let (mut mean, mut m2) = (field(|m| m.mean), field(|m| m.m2));
        let (mut m3, mut m4) = (field(|m| m.m3), field(|m| m.m4));
        let (mut lo, mut hi) = (field(|m| m.min), field(|m| m.max));
        let c = Pack::<GANG>::splat;
        // The values in lanes: value i of every cell.
        let rows = (0..len).map(|i| Pack::<GANG>(std::array::from_fn(|j| xs[j][i])));
        for x in rows {
            let n1 = count;
            count += c(1.0);
            let n = count;
            let delta = x - mean;
            let dn = delta / n;
            let dn2 = dn * dn;
            let term1 = delta * dn * n1;
            mean += dn;
            m4 +=
                term1 * dn2 * (n * n - c(3.0) * n + c(3.0)) + c(6.0) * dn2 * m2 - c(4.0) * dn * m3;
            m3 += term1 * dn * (n - c(2.0)) - c(3.0) * dn * m2;
            m2 += term1;
            // f64::min and max as selects: x where it is beyond the bound or
            // the bound is NaN (what `push` keeps), in lanes, not branches.
            lo = (x.simd_lt(lo) | lo.is_nan()).select(x, lo);
            hi = (x.simd_gt(hi) | hi.is_nan()).select(x, hi);
        }
        // Stored side by side before they go to the cells: without a store
        // of whole vectors to start from, LLVM's SLP vectoriser left the
        // loop scalar (every value stays in registers), at five times the
        // instructions.
        let out = std::hint::black_box([mean, m2, m3, m4, lo, hi].map(|p| p.0));
        for (j, m) in ms.iter_mut().enumerate() {
            m.n += len as u64;
            (m.mean, m.m2, m.m3, m.m4) = (out[0][j], out[1][j], out[2][j], out[3][j]);
            (m.min, m.max) = (out[4][j], out[5][j]);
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
    fn a_gang_pushes_each_cell_as_push_does() {
        // Cells with different histories (counts, offsets, a NaN-free spread
        // of signs and zeros) get the bits of one push at a time.
        let xs = data();
        let mut single: [Moments; GANG] = std::array::from_fn(|_| Moments::default());
        for (j, m) in single.iter_mut().enumerate() {
            xs[..j * 3]
                .iter()
                .for_each(|&x| m.push(x * (j as f64 - 3.0)));
        }
        let mut gang = single;
        let vals: Vec<Vec<f64>> = (0..GANG)
            .map(|j| {
                xs[500..]
                    .iter()
                    .map(|&x| (x - 1e6) * (j as f64 - 4.0) + 0.0 * x)
                    .collect()
            })
            .collect();
        // One cell of zeros of both signs: min and max keep the first of a tie.
        let mut vals = vals;
        for (i, x) in vals[4].iter_mut().enumerate() {
            *x = if i % 3 == 0 { -0.0 } else { 0.0 };
        }
        for (m, v) in single.iter_mut().zip(&vals) {
            v.iter().for_each(|&x| m.push(x));
        }
        Moments::push_gang(&mut gang, std::array::from_fn(|j| &vals[j][..]));
        for (g, s) in gang.iter().zip(&single) {
            assert_eq!(g.n, s.n);
            for (a, b) in [(g.mean, s.mean), (g.m2, s.m2), (g.m3, s.m3), (g.m4, s.m4)] {
                assert_eq!(a.to_bits(), b.to_bits());
            }
            assert_eq!(
                (g.min.to_bits(), g.max.to_bits()),
                (s.min.to_bits(), s.max.to_bits())
            );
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
