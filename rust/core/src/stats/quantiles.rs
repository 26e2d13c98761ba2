//! Quantiles from DDSketch (Masson, Rim, Lee, VLDB 2019; see
//! `super::sketch`). The q-quantile is the order statistic x_(k),
//! k = floor(q (n - 1)) counted from 0, returned to relative accuracy
//! `accuracy`: |estimate - x_(k)| <= accuracy |x_(k)|. Values with
//! |x| < MIN_MAGNITUDE count as 0. The sketch keeps only bucket counts, so a
//! merge is exact and its result does not depend on the order of merging.
//!
//! A relative bound is useless for a radius that varies by 1e-5 of itself, so
//! a cell's sketch holds x - c, with c a per-cell reference (the median of the
//! first leaf of paths): the bound becomes accuracy |x_(k) - c|, a fraction of
//! the spread. Values many paths share exactly (atoms: a collapsed radius, a
//! stuck wall at v = 0) are counted apart, so quantiles that fall on them are
//! exact.

pub use super::sketch::{MIN_MAGNITUDE, QuantileSketch};

/// Most atoms a cell tracks exactly.
pub const MAX_ATOMS: usize = 3;

/// What a cell's quantile accumulator is fixed to before the run: the
/// reference its sketch is offset by, and atom values counted exactly.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CellSpec {
    pub reference: f64,
    pub atoms: [f64; MAX_ATOMS],
    pub n_atoms: usize,
}

impl CellSpec {
    /// No offset and no atoms: relative accuracy on the values themselves.
    pub const ZERO: CellSpec = CellSpec {
        reference: 0.0,
        atoms: [0.0; MAX_ATOMS],
        n_atoms: 0,
    };

    /// From a sample of the cell's values: the median as reference, and as
    /// atoms the values the sample repeats exactly (most frequent first) after
    /// the `known` ones (e.g. the state of a collapsed path).
    pub fn from_sample(sample: &[f64], known: &[f64]) -> Self {
        let mut sorted: Vec<f64> = sample.iter().copied().filter(|x| x.is_finite()).collect();
        sorted.sort_by(f64::total_cmp);
        let reference = if sorted.is_empty() {
            0.0
        } else {
            sorted[sorted.len() / 2]
        };
        let mut runs: Vec<(usize, f64)> = Vec::new();
        let mut i = 0;
        while i < sorted.len() {
            let j = sorted[i..].iter().take_while(|&&y| y == sorted[i]).count();
            if j >= 2 {
                runs.push((j, sorted[i]));
            }
            i += j;
        }
        runs.sort_by(|x, y| y.0.cmp(&x.0).then(x.1.total_cmp(&y.1)));
        let mut spec = CellSpec {
            reference,
            atoms: [0.0; MAX_ATOMS],
            n_atoms: 0,
        };
        for x in known.iter().copied().chain(runs.into_iter().map(|r| r.1)) {
            if spec.n_atoms < MAX_ATOMS && x.is_finite() && !spec.atoms[..spec.n_atoms].contains(&x)
            {
                spec.atoms[spec.n_atoms] = x;
                spec.n_atoms += 1;
            }
        }
        spec.atoms[..spec.n_atoms].sort_by(f64::total_cmp);
        spec
    }
}

/// Quantiles of one cell: exact counts at the atoms, a sketch of the rest.
/// Atoms make the common point masses of this model exact: a collapsed
/// radius, a stuck wall (v = 0), a loading held constant.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct CellQuantiles {
    counts: [u64; MAX_ATOMS],
    rest: QuantileSketch,
}

impl CellQuantiles {
    pub fn new(accuracy: f64) -> Self {
        CellQuantiles {
            counts: [0; MAX_ATOMS],
            rest: QuantileSketch::new(accuracy),
        }
    }

    #[inline]
    pub fn push(&mut self, x: f64, spec: &CellSpec) {
        match spec.atoms[..spec.n_atoms].iter().position(|&a| a == x) {
            Some(i) => self.counts[i] += 1,
            None => self.rest.push(x - spec.reference),
        }
    }

    /// `push` of every x in xs, in order, the sketch's logs taken in lanes.
    pub fn push_all(&mut self, xs: &[f64], spec: &CellSpec) {
        let (atoms, counts) = (&spec.atoms[..spec.n_atoms], &mut self.counts);
        self.rest.push_shifted(xs, spec.reference, |x| {
            match atoms.iter().position(|&a| a == x) {
                Some(i) => {
                    counts[i] += 1;
                    false
                }
                None => true,
            }
        });
    }

    /// Whether decoded bytes made a cell of accuracy `accuracy`.
    pub fn consistent(&self, accuracy: f64) -> bool {
        self.rest.consistent(accuracy)
    }

    pub fn merge(&mut self, o: &CellQuantiles) {
        for (c, d) in self.counts.iter_mut().zip(o.counts) {
            *c += d;
        }
        self.rest.merge(&o.rest);
    }

    /// The estimate of x_(j) among the non-atom values, j < rest count.
    fn rest_at(&self, j: u64, spec: &CellSpec) -> f64 {
        let m = self.rest.count();
        let q = if m <= 1 || j + 1 >= m {
            if j == 0 { 0.0 } else { 1.0 }
        } else {
            (j as f64 + 0.5) / (m - 1) as f64
        };
        spec.reference + self.rest.quantile(q)
    }

    /// The q-quantile x_(k), k = floor(q (n - 1)), of atoms and rest together;
    /// exact when it falls on an atom, else within the sketch's bound.
    pub fn quantile(&self, q: f64, spec: &CellSpec) -> f64 {
        let m = self.rest.count();
        let n = m + self.counts.iter().sum::<u64>();
        if n == 0 {
            return f64::NAN;
        }
        let k = (q * (n - 1) as f64).floor() as u64;
        let (mut pos, mut below) = (0u64, 0u64);
        for (i, &atom) in spec.atoms[..spec.n_atoms].iter().enumerate() {
            // Rest values below the atom: a binary search on the monotone estimates.
            let (mut lo, mut hi) = (below, m);
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if self.rest_at(mid, spec) < atom {
                    lo = mid + 1
                } else {
                    hi = mid
                }
            }
            let seg = lo - below;
            if k < pos + seg {
                return self.rest_at(below + (k - pos), spec);
            }
            pos += seg;
            if k < pos + self.counts[i] {
                return atom;
            }
            pos += self.counts[i];
            below = lo;
        }
        self.rest_at(below + (k - pos).min(m.saturating_sub(below + 1)), spec)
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
    fn atoms_are_exact_and_the_rest_within_bound() {
        // Half the values sit exactly on an atom (a collapsed radius).
        let atom = 1e-8;
        let xs: Vec<f64> = (0..1001)
            .map(|i| {
                if i % 2 == 0 {
                    atom
                } else {
                    1e-7 + 1e-9 * i as f64
                }
            })
            .collect();
        let spec = CellSpec::from_sample(&xs[..64], &[atom]);
        assert_eq!(&spec.atoms[..spec.n_atoms], &[atom]);
        let mut c = CellQuantiles::new(0.005);
        xs.iter().for_each(|&x| c.push(x, &spec));
        let mut sorted = xs.clone();
        sorted.sort_by(f64::total_cmp);
        for q in [0.05, 0.3, 0.49, 0.5, 0.51, 0.75, 0.95] {
            let exact = sorted[(q * 1000.0_f64).floor() as usize];
            let est = c.quantile(q, &spec);
            if exact == atom {
                assert_eq!(est, atom, "q {q}");
            } else {
                assert!(
                    (est - exact).abs()
                        <= 0.005 * (exact - spec.reference).abs() * (1.0 + 1e-9) + 1e-22,
                    "q {q}: {est} vs {exact}"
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
