//! rand_distr's `StandardNormal` (Marsaglia and Tsang's ziggurat, 256 layers)
//! split in two so that a lane group draws its paths' normals together: each
//! stream gives its next 64-bit word, the fast test (about 99 % of draws) runs
//! on all lanes at once in SIMD (`fast`), and a lane it rejects finishes on
//! its own generator as the library would (`finish`). A lane's normal is the
//! library's from the same stream, bit for bit (tested below), so the tables
//! do not change whether paths are drawn alone or in groups.

use super::ziggurat_tables::{ZIG_NORM_F as F, ZIG_NORM_R, ZIG_NORM_X as X};
use rand::distr::Open01;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};

/// The layer and the signed abscissa in [-1, 1) of a word, as rand_distr
/// reads them: the low 8 bits pick the layer, the top 52 the abscissa.
#[inline(always)]
fn layer(w: u64) -> (usize, f64) {
    let i = (w & 0xFF) as usize;
    let u = f64::from_bits(0x4000_0000_0000_0000 | w >> 12) - 3.0;
    (i, u)
}

/// The fast test on the first words `w` of `n` lanes (n <= N <= 32):
/// `out[l]` is lane l's normal where bit l of the result is clear; a set bit
/// is a lane `finish` must complete on its stream. Lanes from n on are
/// neither drawn nor flagged.
#[inline(always)]
pub fn fast<const N: usize>(w: &[u64; N], n: usize, out: &mut [f64; N]) -> u32 {
    let mut rejected = 0u32;
    for l in 0..N {
        let (i, u) = layer(w[l]);
        let x = u * X[i];
        out[l] = x;
        rejected |= u32::from(x.abs() >= X[i + 1]) << l;
    }
    rejected & if n >= 32 { u32::MAX } else { (1 << n) - 1 }
}

/// The rest of rand_distr's ziggurat for a first word `w` the fast test
/// rejected: the tail beyond R (layer 0) or the wedge test, then a fresh draw.
#[inline(never)]
pub fn finish<R: Rng + ?Sized>(rng: &mut R, w: u64) -> f64 {
    let (i, u) = layer(w);
    let x = u * X[i];
    if i == 0 {
        return tail(rng, u);
    }
    if F[i + 1] + (F[i] - F[i + 1]) * rng.random::<f64>() < (-x * x / 2.0).exp() {
        return x;
    }
    // The library's loop starts over: a fresh sample is the same draw.
    StandardNormal.sample(rng)
}

/// Marsaglia's tail beyond R, rand_distr's `zero_case`.
fn tail<R: Rng + ?Sized>(rng: &mut R, u: f64) -> f64 {
    let mut x = 1.0f64;
    let mut y = 0.0f64;
    while -2.0 * y < x * x {
        let x_: f64 = rng.sample(Open01);
        let y_: f64 = rng.sample(Open01);
        x = x_.ln() / ZIG_NORM_R;
        y = y_.ln();
    }
    if u < 0.0 {
        x - ZIG_NORM_R
    } else {
        ZIG_NORM_R - x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn split_draws_are_the_library_draws() {
        // Through the wedges and the tail too: 2^20 draws hit both often.
        let mut lib = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut ours = lib.clone();
        let (mut slow, mut tails) = (0, 0);
        for _ in 0..(1 << 20) {
            let want: f64 = StandardNormal.sample(&mut lib);
            let w = [ours.next_u64()];
            let mut z = [0.0];
            if fast(&w, 1, &mut z) != 0 {
                slow += 1;
                tails += usize::from(w[0] & 0xFF == 0);
                z[0] = finish(&mut ours, w[0]);
            }
            assert_eq!(z[0].to_bits(), want.to_bits());
        }
        assert!(
            slow > 5000 && tails > 100,
            "{slow} slow, {tails} in the tail"
        );
    }

    #[test]
    fn lanes_past_n_are_not_flagged() {
        let w = [0u64; 8]; // layer 0, u = -1: always rejected
        let mut z = [0.0; 8];
        assert_eq!(fast(&w, 8, &mut z), 0xFF);
        assert_eq!(fast(&w, 3, &mut z), 0b111);
        assert_eq!(fast(&w, 0, &mut z), 0);
    }
}
