//! DDSketch (Masson, Rim, Lee, VLDB 2019) with the logarithmic mapping and
//! unbounded stores, key for key as the `sketches-ddsketch` crate 0.4
//! (which this replaces) counts them: a value v > `MIN_MAGNITUDE` goes to
//! bucket floor(ln v / ln gamma), gamma = (1 + accuracy) / (1 - accuracy), a
//! value below -`MIN_MAGNITUDE` likewise by -v, the rest to a zero count;
//! bucket k reads back as gamma^k 2 gamma / (1 + gamma), within `accuracy`
//! of every value in it.
//!
//! Why not the crate: it takes every key from libm's scalar log as the value
//! arrives, and keeps dense stores that it grows by rotating them: together
//! a sixth of an iso-bench run. Here a batch's logs come from the lanes' `Pack::ln` (a
//! few ulps from libm's), and only a key whose quotient falls within `EDGE`
//! of a bucket edge is recomputed with libm's log as the crate computes it,
//! so every key, and so every quantile, is the crate's bit for bit.

use crate::lanes::Pack;
use crate::simd::Kernel;

/// Below this magnitude a value counts as exactly 0.
pub const MIN_MAGNITUDE: f64 = 1e-300;

/// A quotient ln|v| / ln gamma this close to a whole number gets its key
/// from libm's log. The lanes' log is within 4 ulps of libm's (tested), and
/// |ln v| <= 710, so 2.6e-13; at the finest accuracy (1e-4, ln gamma =
/// 2e-4) that moves the quotient by under 1.3e-9, its rounding by 1e-9 more.
const EDGE: f64 = 1e-6;

/// Keys are clamped to +-this: finite values stay within +-3.6e6 at the
/// finest accuracy, so only an infinite one (which recorders refuse before
/// it gets here) could reach it, and it cannot ask for 2^31 buckets.
const KEY_LIMIT: i32 = 1 << 23;

/// Values whose quotients one dispatched call computes (a stack buffer).
const BLOCK: usize = 256;

crate::simd::copies!(fn dispatch);

/// Keys per page of a store, as a shift.
const PAGE_BITS: u32 = 6;
const PAGE: i32 = 1 << PAGE_BITS;

/// Counts per key, in pages of `PAGE` consecutive keys allocated when a key
/// in them first comes. A cell's keys span thousands of buckets (|x - c|
/// from an ulp of x to the spread), most of the span sparse: a dense store
/// was mostly zeros, which every chunk allocated, cleared, grew and merged
/// (a tenth of an iso-bench run).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
struct Store {
    /// Page number (key >> PAGE_BITS) of pages[0].
    first: i32,
    pages: Vec<Option<Box<[u64]>>>,
    count: u64,
}

impl Store {
    #[inline]
    fn add(&mut self, key: i32) {
        let p = key >> PAGE_BITS;
        let i = i64::from(p) - i64::from(self.first);
        if i < 0 || i >= self.pages.len() as i64 {
            self.cover(p, p);
        }
        let page = self.pages[(p - self.first) as usize]
            .get_or_insert_with(|| vec![0; PAGE as usize].into_boxed_slice());
        page[(key & (PAGE - 1)) as usize] += 1;
        self.count += 1;
    }

    /// Room for pages lo..=hi, keeping those held. A side that grows gets
    /// slack as wide as the store was, so that a range widening step by
    /// step costs amortised O(1) per page.
    #[cold]
    fn cover(&mut self, lo: i32, hi: i32) {
        let len = self.pages.len() as i32;
        if len == 0 {
            self.first = lo;
            self.pages = vec![None; (hi - lo + 1) as usize];
            return;
        }
        let end = self.first + len;
        let slack = len.clamp(4, 1 << 16);
        let from = if lo < self.first {
            lo - slack
        } else {
            self.first
        };
        let to = if hi >= end { hi + 1 + slack } else { end };
        let mut pages = vec![None; (to - from) as usize];
        let at = (self.first - from) as usize;
        for (d, s) in pages[at..].iter_mut().zip(self.pages.drain(..)) {
            *d = s;
        }
        (self.pages, self.first) = (pages, from);
    }

    /// The key of the value of rank `rank` (from 0), rank < count.
    fn key_at_rank(&self, rank: u64) -> i32 {
        let mut n = 0;
        let mut last = self.first << PAGE_BITS;
        for (p, page) in self.pages.iter().enumerate() {
            let Some(page) = page else { continue };
            let first = (self.first + p as i32) << PAGE_BITS;
            let total: u64 = page.iter().sum();
            if n + total <= rank {
                n += total;
                last = first + PAGE - 1;
                continue;
            }
            for (i, &b) in page.iter().enumerate() {
                n += b;
                if n > rank {
                    return first + i as i32;
                }
            }
        }
        last
    }

    fn merge(&mut self, o: &Store) {
        let (Some(lo), Some(hi)) = (
            o.pages.iter().position(Option::is_some),
            o.pages.iter().rposition(Option::is_some),
        ) else {
            return;
        };
        let (lo, hi) = (o.first + lo as i32, o.first + hi as i32);
        let end = self.first + self.pages.len() as i32;
        if self.pages.is_empty() || lo < self.first || hi >= end {
            self.cover(lo, hi);
        }
        for (p, page) in o.pages.iter().enumerate() {
            let Some(page) = page else { continue };
            match &mut self.pages[(o.first + p as i32 - self.first) as usize] {
                Some(mine) => {
                    for (m, &b) in mine.iter_mut().zip(page.iter()) {
                        *m += b;
                    }
                }
                slot => *slot = Some(page.clone()),
            }
        }
        self.count += o.count;
    }

    /// Whether decoded bytes made a store this code could have made.
    fn consistent(&self) -> bool {
        let limit = (KEY_LIMIT >> PAGE_BITS) + 1;
        let pages = self.pages.iter().flatten();
        self.first >= -limit
            && i64::from(self.first) + self.pages.len() as i64 <= i64::from(limit) + 1
            && pages.clone().all(|p| p.len() == PAGE as usize)
            && pages
                .flat_map(|p| p.iter())
                .try_fold(0u64, |n, &b| n.checked_add(b))
                == Some(self.count)
    }
}

/// A relative-accuracy quantile sketch. Its counts do not depend on the
/// order values arrive or sketches merge in, so neither do its quantiles.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct QuantileSketch {
    gamma: f64,
    gamma_ln: f64,
    /// Values above `MIN_MAGNITUDE`, then those below -`MIN_MAGNITUDE` by
    /// magnitude: indexed by the sign bit, as a branch on the sign of
    /// x - c, a coin flip near the median, was mispredicted half the time.
    stores: [Store; 2],
    zeros: u64,
    min: f64,
    max: f64,
}

impl QuantileSketch {
    pub fn new(accuracy: f64) -> Self {
        let gamma = (1.0 + accuracy) / (1.0 - accuracy);
        QuantileSketch {
            gamma,
            gamma_ln: gamma.ln(),
            stores: [Store::default(), Store::default()],
            zeros: 0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        }
    }

    /// The crate's key of v > 0: libm's log.
    fn exact_key(&self, v: f64) -> i32 {
        ((v.ln() / self.gamma_ln).floor() as i32).clamp(-KEY_LIMIT, KEY_LIMIT)
    }

    /// The key of v > 0 from q, close to ln v / ln gamma (NaN: none).
    #[inline]
    fn key_near(&self, v: f64, q: f64) -> i32 {
        // floor(q) for |q| < 2^31, without libm's floor (a call in the
        // baseline build); NaN and the infinities take the exact path.
        let k = q as i32;
        let k = k - i32::from(f64::from(k) > q);
        let d = q - f64::from(k);
        if d > EDGE && d < 1.0 - EDGE {
            k
        } else {
            self.exact_key(v)
        }
    }

    /// Count v, given q close to ln|v| / ln gamma (or NaN).
    #[inline(always)]
    fn add(&mut self, v: f64, q: f64) {
        let m = v.abs();
        if m > MIN_MAGNITUDE {
            let k = self.key_near(m, q);
            self.stores[usize::from(v.is_sign_negative())].add(k);
        } else {
            // Zeros, tiny values and NaN, as the crate counts them.
            self.zeros += 1;
        }
        if v < self.min {
            self.min = v;
        }
        if self.max < v {
            self.max = v;
        }
    }

    pub fn push(&mut self, x: f64) {
        self.add(x, f64::NAN);
    }

    /// `push(x - shift)` for every x of xs that `keep` accepts, in order.
    pub fn push_shifted(&mut self, xs: &[f64], shift: f64, mut keep: impl FnMut(f64) -> bool) {
        let mut q = [0.0; BLOCK];
        for block in xs.chunks(BLOCK) {
            let out = &mut q[..block.len()];
            dispatch(Quotients {
                xs: block,
                shift,
                scale: 1.0 / self.gamma_ln,
                out,
            });
            for (&x, &q) in block.iter().zip(out.iter()) {
                if keep(x) {
                    self.add(x - shift, q);
                }
            }
        }
    }

    pub fn merge(&mut self, o: &QuantileSketch) {
        // One configuration by construction; a mismatch is a programming error.
        assert_eq!(self.gamma, o.gamma, "quantile sketches share one accuracy");
        for (s, o) in self.stores.iter_mut().zip(&o.stores) {
            s.merge(o);
        }
        self.zeros += o.zeros;
        if o.min < self.min {
            self.min = o.min;
        }
        if o.max > self.max {
            self.max = o.max;
        }
    }

    /// Whether this could be a sketch of accuracy `accuracy` (bytes decoded
    /// from elsewhere are checked before they are merged).
    pub fn consistent(&self, accuracy: f64) -> bool {
        let like = QuantileSketch::new(accuracy);
        self.gamma == like.gamma
            && self.gamma_ln == like.gamma_ln
            && self.stores.iter().all(Store::consistent)
    }

    pub fn count(&self) -> u64 {
        self.stores[0].count + self.stores[1].count + self.zeros
    }

    fn value(&self, key: i32) -> f64 {
        ((key as f64) * self.gamma_ln).exp() * (2.0 * self.gamma / (1.0 + self.gamma))
    }

    /// The q-quantile: the value of rank floor(q (n - 1)) to the sketch's
    /// accuracy, the exact minimum at q = 0 and maximum at q = 1; NaN for an
    /// empty sketch or q outside [0, 1].
    pub fn quantile(&self, q: f64) -> f64 {
        let n = self.count();
        if n == 0 || !(0.0..=1.0).contains(&q) {
            return f64::NAN;
        }
        if q == 0.0 {
            return self.min;
        }
        if q == 1.0 {
            return self.max;
        }
        let rank = (q * (n as f64 - 1.0)) as u64;
        let [pos, neg] = &self.stores;
        if rank < neg.count {
            -self.value(neg.key_at_rank(neg.count - rank - 1))
        } else if rank < neg.count + self.zeros {
            0.0
        } else {
            self.value(pos.key_at_rank(rank - neg.count - self.zeros))
        }
    }
}

/// ln|x - shift| / ln gamma for each x (`scale` = 1 / ln gamma), in lanes.
/// Lanes of zero, tiny or non-finite values give garbage that `add` never
/// reads (or checks against libm's).
struct Quotients<'a> {
    xs: &'a [f64],
    shift: f64,
    scale: f64,
    out: &'a mut [f64],
}

impl Kernel for Quotients<'_> {
    type Output = ();

    #[inline(always)]
    fn run<const W: usize>(self) {
        let (shift, scale) = (Pack::<W>::splat(self.shift), Pack::<W>::splat(self.scale));
        let n = self.xs.len();
        // A fn, not a closure: a closure was left out of line, in baseline code.
        #[inline(always)]
        fn q<const W: usize>(x: Pack<W>, shift: Pack<W>, scale: Pack<W>) -> Pack<W> {
            (x - shift).abs().ln() * scale
        }
        let mut i = 0;
        while i + W <= n {
            q(Pack::load(self.xs, i), shift, scale).store(self.out, i);
            i += W;
        }
        if i < n {
            let mut x = [1.0 + self.shift; W];
            x[..n - i].copy_from_slice(&self.xs[i..]);
            self.out[i..].copy_from_slice(&q(Pack(x), shift, scale).0[..n - i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_libms_at_and_around_every_edge() {
        // Values at each bucket edge gamma^k and a few ulps either side, over
        // the whole finite range, at the finest and the coarsest accuracy.
        for accuracy in [1e-4, 0.01, 0.1] {
            let s = QuantileSketch::new(accuracy);
            let mut xs = Vec::new();
            let mut k = (MIN_MAGNITUDE.ln() / s.gamma_ln).floor();
            while k * s.gamma_ln < 709.0 {
                let edge = (k * s.gamma_ln).exp();
                let mut lo = edge;
                let mut hi = edge;
                for _ in 0..4 {
                    xs.extend([lo, hi]);
                    (lo, hi) = (lo.next_down(), hi.next_up());
                }
                k += if accuracy < 1e-3 { 97.0 } else { 1.0 };
            }
            let mut q = vec![0.0; xs.len()];
            for (b, o) in xs.chunks(BLOCK).zip(q.chunks_mut(BLOCK)) {
                Quotients {
                    xs: b,
                    shift: 0.0,
                    scale: 1.0 / s.gamma_ln,
                    out: o,
                }
                .run::<4>();
            }
            for (&x, &q) in xs.iter().zip(&q) {
                assert_eq!(
                    s.key_near(x, q),
                    s.exact_key(x),
                    "accuracy {accuracy}, x = {x:e}"
                );
            }
        }
    }

    #[test]
    fn a_batch_counts_what_single_pushes_count() {
        let xs: Vec<f64> = (0..1000)
            .map(|i| {
                let t = i as f64 * 0.37;
                (t.sin() * 1e-6 * (t * 0.1).exp()) + if i % 7 == 0 { 0.0 } else { 1e-9 }
            })
            .collect();
        let mut one = QuantileSketch::new(0.005);
        let mut batch = QuantileSketch::new(0.005);
        for &x in &xs {
            if x != xs[3] {
                one.push(x - 2e-7);
            }
        }
        batch.push_shifted(&xs, 2e-7, |x| x != xs[3]);
        assert_eq!(one, batch);
    }

    #[test]
    fn quantiles_are_the_crates_bit_for_bit() {
        // The crate this replaces, as the oracle: mixed signs, zeros, tiny
        // values and twelve decades, fed in batches and merged.
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for accuracy in [1e-4, 0.003, 0.05] {
            let cfg = sketches_ddsketch::Config::new(accuracy, 1 << 20, MIN_MAGNITUDE);
            let mut theirs = sketches_ddsketch::DDSketch::new(cfg);
            let mut ours = QuantileSketch::new(accuracy);
            let mut part = QuantileSketch::new(accuracy);
            for i in 0..40_000 {
                let z: f64 = StandardNormal.sample(&mut rng);
                let x = match i % 41 {
                    0 => 0.0,
                    1 => 1e-301,
                    _ => z.signum() * (6.0 * z).exp() * 1e-3,
                };
                theirs.add(x);
                if i % 5 == 0 { &mut part } else { &mut ours }.push_shifted(&[x], 0.0, |_| true);
            }
            ours.merge(&part);
            assert_eq!(ours.count(), theirs.count() as u64);
            for k in 0..=1000 {
                let q = k as f64 / 1000.0;
                let want = theirs.quantile(q).unwrap().unwrap();
                assert_eq!(
                    ours.quantile(q).to_bits(),
                    want.to_bits(),
                    "accuracy {accuracy} q {q}"
                );
            }
        }
    }

    #[test]
    fn decoded_nonsense_is_told_apart() {
        let mut s = QuantileSketch::new(0.01);
        (1..500).for_each(|i| s.push(f64::from(i).powi(5) - 3e10));
        assert!(s.consistent(0.01));
        assert!(!s.consistent(0.02), "another accuracy");
        let mut t = s.clone();
        t.stores[0].count += 1;
        assert!(!t.consistent(0.01), "a count that is not the bins' sum");
        let mut t = s.clone();
        let page = t.stores[1].pages.iter_mut().flatten().next().unwrap();
        *page = vec![1; 3].into_boxed_slice();
        assert!(!t.consistent(0.01), "a short page");
    }

    #[test]
    fn merging_is_counting_together() {
        let (mut a, mut b, mut all) = (
            QuantileSketch::new(0.01),
            QuantileSketch::new(0.01),
            QuantileSketch::new(0.01),
        );
        for i in 0..3000 {
            let x = (i as f64 - 1500.0) * (1.0 + (i % 13) as f64).powi(3);
            all.push(x);
            if i % 3 == 0 { &mut a } else { &mut b }.push(x);
        }
        a.merge(&b);
        for q in [0.0, 0.01, 0.3, 0.5, 0.77, 0.999, 1.0] {
            assert_eq!(a.quantile(q).to_bits(), all.quantile(q).to_bits(), "q {q}");
        }
        assert_eq!(a.count(), 3000);
    }
}
