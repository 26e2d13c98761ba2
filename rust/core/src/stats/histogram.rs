//! Fixed-bin histograms: integer counts, so a merge is exact and order-free.
//! Values below or above the range are counted apart, never clipped into
//! the edge bins (which would bias the density there).

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Histogram {
    /// Range [lo, hi] (the variable's unit); hi falls in the last bin.
    pub lo: f64,
    pub hi: f64,
    /// counts[0] is below lo, counts[bins + 1] above hi.
    pub counts: Vec<u64>,
}

impl Histogram {
    pub fn new(lo: f64, hi: f64, bins: usize) -> Self {
        Histogram {
            lo,
            hi,
            counts: vec![0; bins + 2],
        }
    }

    pub fn bins(&self) -> usize {
        self.counts.len() - 2
    }

    #[inline]
    pub fn push(&mut self, x: f64) {
        let nb = self.bins();
        let slot = if x < self.lo {
            0
        } else if x > self.hi {
            nb + 1
        } else {
            let k = ((x - self.lo) / (self.hi - self.lo) * nb as f64) as usize;
            1 + k.min(nb - 1)
        };
        self.counts[slot] += 1;
    }

    pub fn merge(&mut self, o: &Histogram) {
        for (c, d) in self.counts.iter_mut().zip(&o.counts) {
            *c += d;
        }
    }

    /// Edges of bin k (0-based, inside the range).
    pub fn edges(&self, k: usize) -> (f64, f64) {
        let w = (self.hi - self.lo) / self.bins() as f64;
        let lo = self.lo + w * k as f64;
        let hi = if k + 1 == self.bins() {
            self.hi
        } else {
            self.lo + w * (k + 1) as f64
        };
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_every_value_once() {
        let mut h = Histogram::new(0.0, 1.0, 4);
        for x in [-0.1, 0.0, 0.24, 0.25, 0.99, 1.0, 1.5] {
            h.push(x);
        }
        assert_eq!(h.counts, vec![1, 2, 1, 0, 2, 1]);
        assert_eq!(h.edges(3), (0.75, 1.0));
    }
}
