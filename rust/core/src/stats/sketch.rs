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
/// (a tenth of an iso-bench run). The pages live in one buffer, in the order
/// they came: a heap block per page cost about 3 % of an iso-bench run in
/// malloc and free.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
#[serde(from = "StoreForm", into = "StoreForm")]
struct Store {
    /// Page number (key >> PAGE_BITS) of at[0].
    first: i32,
    /// Per page from `first`: its counts' start in `counts` / PAGE, or `NONE`.
    at: Vec<u32>,
    counts: Vec<u64>,
    count: u64,
    /// Decoded from pages of another length than `PAGE` (see `consistent`).
    malformed: bool,
}

const NONE: u32 = u32::MAX;

/// A store as it is written (format version 2): each page apart, absent
/// where no key came.
#[derive(serde::Serialize, serde::Deserialize)]
struct StoreForm {
    first: i32,
    pages: Vec<Option<Box<[u64]>>>,
    count: u64,
}

impl From<Store> for StoreForm {
    fn from(s: Store) -> Self {
        let pages = s.at.iter().map(|&i| s.page(i).map(Box::from)).collect();
        StoreForm {
            first: s.first,
            pages,
            count: s.count,
        }
    }
}

impl From<StoreForm> for Store {
    /// A page of another length than `PAGE` is cut or padded to it and
    /// the store marked, so that `consistent` refuses it.
    fn from(f: StoreForm) -> Self {
        let mut s = Store {
            first: f.first,
            at: Vec::with_capacity(f.pages.len()),
            counts: Vec::new(),
            count: f.count,
            malformed: false,
        };
        for page in &f.pages {
            match page {
                Some(p) => {
                    s.malformed |= p.len() != PAGE as usize;
                    s.at.push((s.counts.len() / PAGE as usize) as u32);
                    s.counts.extend(
                        p.iter()
                            .copied()
                            .chain(std::iter::repeat(0))
                            .take(PAGE as usize),
                    );
                }
                None => s.at.push(NONE),
            }
        }
        s
    }
}

impl PartialEq for Store {
    /// The same counts per key, however the keys came: wherever the pages
    /// sit in the buffer, whatever room is held around them.
    fn eq(&self, o: &Store) -> bool {
        fn held(s: &Store) -> Vec<(i32, &[u64])> {
            let pages = s.at.iter().enumerate();
            pages
                .filter_map(|(p, &i)| s.page(i).map(|c| (s.first + p as i32, c)))
                .collect()
        }
        self.count == o.count && self.malformed == o.malformed && held(self) == held(o)
    }
}

impl Store {
    /// The counts of the page at buffer index i (`NONE`: none).
    fn page(&self, i: u32) -> Option<&[u64]> {
        (i != NONE).then(|| &self.counts[i as usize * PAGE as usize..][..PAGE as usize])
    }

    /// The counts of the page in `slot` (from `first`), a new page of zeros
    /// at the buffer's end if it has none.
    #[inline]
    fn page_mut(&mut self, slot: usize) -> &mut [u64] {
        if self.at[slot] == NONE {
            self.at[slot] = (self.counts.len() / PAGE as usize) as u32;
            self.counts.resize(self.counts.len() + PAGE as usize, 0);
        }
        let at = self.at[slot] as usize * PAGE as usize;
        &mut self.counts[at..at + PAGE as usize]
    }

    #[inline]
    fn add(&mut self, key: i32) {
        self.add_keys(&[key]);
    }

    /// Count each of `keys`.
    fn add_keys(&mut self, keys: &[i32]) {
        for &k in keys {
            self.bump(k);
        }
        self.count += keys.len() as u64;
    }

    /// One more in the bucket of `key`, in its page.
    #[inline]
    fn bump(&mut self, key: i32) {
        let p = key >> PAGE_BITS;
        let i = i64::from(p) - i64::from(self.first);
        if i < 0 || i >= self.at.len() as i64 {
            self.cover(p, p);
        }
        let slot = (p - self.first) as usize;
        self.page_mut(slot)[(key & (PAGE - 1)) as usize] += 1;
    }

    /// Room for pages lo..=hi, keeping those held. A side that grows gets
    /// slack as wide as the store was, so that a range widening step by
    /// step costs amortised O(1) per page.
    #[cold]
    fn cover(&mut self, lo: i32, hi: i32) {
        let len = self.at.len() as i32;
        if len == 0 {
            self.first = lo;
            self.at = vec![NONE; (hi - lo + 1) as usize];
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
        let mut at = vec![NONE; (to - from) as usize];
        let off = (self.first - from) as usize;
        at[off..off + self.at.len()].copy_from_slice(&self.at);
        (self.at, self.first) = (at, from);
    }

    /// The key of the value of rank `rank` (from 0), rank < count.
    fn key_at_rank(&self, rank: u64) -> i32 {
        let mut n = 0;
        let mut last = self.first << PAGE_BITS;
        for (p, &i) in self.at.iter().enumerate() {
            let Some(page) = self.page(i) else { continue };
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
        self.count += o.count;
        let (Some(lo), Some(hi)) = (
            o.at.iter().position(|&i| i != NONE),
            o.at.iter().rposition(|&i| i != NONE),
        ) else {
            return;
        };
        let (lo, hi) = (o.first + lo as i32, o.first + hi as i32);
        let end = self.first + self.at.len() as i32;
        if self.at.is_empty() || lo < self.first || hi >= end {
            self.cover(lo, hi);
        }
        for (p, &j) in o.at.iter().enumerate() {
            let Some(page) = o.page(j) else { continue };
            let slot = (o.first + p as i32 - self.first) as usize;
            for (m, &b) in self.page_mut(slot).iter_mut().zip(page) {
                *m += b;
            }
        }
    }

    /// Whether decoded bytes made a store this code could have made.
    fn consistent(&self) -> bool {
        let limit = (KEY_LIMIT >> PAGE_BITS) + 1;
        !self.malformed
            && self.first >= -limit
            && i64::from(self.first) + self.at.len() as i64 <= i64::from(limit) + 1
            && self.counts.iter().try_fold(0u64, |n, &b| n.checked_add(b)) == Some(self.count)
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

    /// Count v as the crate does: the key from libm's log.
    fn add(&mut self, v: f64) {
        self.file_exact(v);
        widen(&mut self.min, &mut self.max, v);
    }

    /// v into its bucket by libm's log, or the zero count; min and max are
    /// the caller's.
    fn file_exact(&mut self, v: f64) {
        let m = v.abs();
        if m > MIN_MAGNITUDE {
            let k = self.exact_key(m);
            self.stores[usize::from(v.is_sign_negative())].add(k);
        } else {
            // Zeros, tiny values and NaN, as the crate counts them.
            self.zeros += 1;
        }
    }

    pub fn push(&mut self, x: f64) {
        self.add(x);
    }

    /// `push(x - shift)` for every x of xs that `keep` accepts, in order.
    pub fn push_shifted(&mut self, xs: &[f64], shift: f64, mut keep: impl FnMut(f64) -> bool) {
        let mut keys = [0.0; BLOCK];
        // A block's keys by sign: positive values' from the front, negative
        // values' from the back, then into the stores at once.
        let mut signed = [0i32; BLOCK];
        for block in xs.chunks(BLOCK) {
            let out = &mut keys[..block.len()];
            dispatch(Keys {
                xs: block,
                shift,
                scale: 1.0 / self.gamma_ln,
                out,
            });
            // Counts and bounds in registers for the block: in the sketch,
            // each value's update waited on the last one's store (the
            // compiler cannot tell them apart from the keys' buffer).
            let (mut front, mut back) = (0, BLOCK);
            let (mut lo, mut hi) = (self.min, self.max);
            for (&x, &k) in block.iter().zip(out.iter()) {
                if !keep(x) {
                    continue;
                }
                let v = x - shift;
                widen(&mut lo, &mut hi, v);
                if k.is_nan() {
                    self.file_exact(v);
                    continue;
                }
                let negative = v.is_sign_negative();
                signed[if negative { back - 1 } else { front }] = k as i32;
                (front, back) = (front + usize::from(!negative), back - usize::from(negative));
            }
            (self.min, self.max) = (lo, hi);
            self.stores[0].add_keys(&signed[..front]);
            self.stores[1].add_keys(&signed[back..]);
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

/// [lo, hi] widened to hold v (a NaN v leaves it as it is).
#[inline(always)]
fn widen(lo: &mut f64, hi: &mut f64, v: f64) {
    if v < *lo {
        *lo = v;
    }
    if *hi < v {
        *hi = v;
    }
}

/// The key of each v = x - shift from the lanes' log
/// (`scale` = 1 / ln gamma), as a whole f64; NaN where that needs libm's log
/// (a quotient within `EDGE` of an edge) or v is no bucket's (zero, tiny or
/// not finite): `add` settles those.
struct Keys<'a> {
    xs: &'a [f64],
    shift: f64,
    scale: f64,
    out: &'a mut [f64],
}

impl Kernel for Keys<'_> {
    type Output = ();

    #[inline(always)]
    fn run<const W: usize>(self) {
        let (shift, scale) = (Pack::<W>::splat(self.shift), Pack::<W>::splat(self.scale));
        let n = self.xs.len();
        // A fn, not a closure: a closure was left out of line, in baseline code.
        #[inline(always)]
        fn key<const W: usize>(x: Pack<W>, shift: Pack<W>, scale: Pack<W>) -> Pack<W> {
            let c = Pack::<W>::splat;
            let m = (x - shift).abs();
            let q = m.ln() * scale;
            // floor(q), |q| < 2^51: q rounded to a whole number by adding and
            // taking away 1.5 2^52, less one where that rounded up.
            let magic = c(6755399441055744.0);
            let r = q + magic - magic;
            let k = r - r.simd_gt(q).select(c(1.0), c(0.0));
            let d = q - k;
            let fast = m.simd_gt(c(MIN_MAGNITUDE)) & d.simd_gt(c(EDGE)) & d.simd_lt(c(1.0 - EDGE));
            fast.select(k, c(f64::NAN))
        }
        let mut i = 0;
        while i + W <= n {
            key(Pack::load(self.xs, i), shift, scale).store(self.out, i);
            i += W;
        }
        if i < n {
            let mut x = [1.0 + self.shift; W];
            x[..n - i].copy_from_slice(&self.xs[i..]);
            self.out[i..].copy_from_slice(&key(Pack(x), shift, scale).0[..n - i]);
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
                // Inside the bucket, from just past EDGE to just short of the next edge.
                for f in [3e-6, 0.3, 0.5, 1.0 - 3e-6] {
                    xs.push(((k + f) * s.gamma_ln).exp());
                }
                k += if accuracy < 1e-3 { 97.0 } else { 1.0 };
            }
            let mut keys = vec![0.0; xs.len()];
            for (b, o) in xs.chunks(BLOCK).zip(keys.chunks_mut(BLOCK)) {
                Keys {
                    xs: b,
                    shift: 0.0,
                    scale: 1.0 / s.gamma_ln,
                    out: o,
                }
                .run::<4>();
            }
            for (&x, &k) in xs.iter().zip(&keys) {
                // A key from the lanes is libm's; one libm puts clear of an
                // edge comes from the lanes (the rest are libm's by `add`).
                let q = x.ln() / s.gamma_ln;
                let d = q - q.floor();
                if k.is_nan() {
                    let clear = x > MIN_MAGNITUDE && d > 2e-6 && d < 1.0 - 2e-6;
                    assert!(!clear, "accuracy {accuracy}, x = {x:e}");
                } else {
                    assert_eq!(k as i32, s.exact_key(x), "accuracy {accuracy}, x = {x:e}");
                }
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
        let mut form = StoreForm::from(t.stores[1].clone());
        let page = form.pages.iter_mut().flatten().next().unwrap();
        *page = vec![1; 3].into_boxed_slice();
        t.stores[1] = Store::from(form);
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
        // Pages in another order in the buffer, the same counts per key.
        assert_eq!(a, all);
    }

    #[test]
    fn stores_round_trip_page_by_page() {
        let mut s = QuantileSketch::new(0.01);
        for i in 0..500 {
            s.push((i as f64 - 250.0) * 1e-3 * (1.0 + (i % 7) as f64));
        }
        let bytes = postcard::to_allocvec(&s).unwrap();
        let back: QuantileSketch = postcard::from_bytes(&bytes).unwrap();
        assert!(back == s && back.consistent(0.01));
        assert_eq!(postcard::to_allocvec(&back).unwrap(), bytes);
    }
}
