//! The streams of up to N paths stepped together: xoshiro256++ states held
//! word by word across the lanes (`s[k][lane]`), so one pass of shifts, xors
//! and adds advances every lane (four per AVX2 instruction inside a
//! `simd::dispatch` kernel), and the ziggurat's fast test reads all the words
//! at once (`ziggurat::fast`). The few draws it rejects finish on that
//! lane's own generator. A lane's normals are its `PathNoise`'s, bit for bit,
//! so tables do not depend on whether a path was drawn alone or in a group.

use super::{Normals, PathNoise, ziggurat};
use rand::{TryRng, rand_core::utils};
use std::convert::Infallible;

/// N lanes' streams; lane l is the stream it was built from, moved with
/// `move_lane`.
pub struct StreamLanes<const N: usize> {
    s: [[u64; N]; 4],
}

impl<const N: usize> StreamLanes<N> {
    /// The streams `from` (at most N) in lanes 0, 1, ...; lanes past them
    /// hold a copy of the first and must not be read.
    pub fn new<'a>(from: impl IntoIterator<Item = &'a PathNoise>) -> Self {
        let mut s = [[0u64; N]; 4];
        let mut n = 0;
        for (l, p) in from.into_iter().enumerate() {
            let w = p.words();
            for k in 0..4 {
                s[k][l] = w[k];
            }
            n = l + 1;
        }
        assert!(n > 0 && n <= N, "{n} streams for {N} lanes");
        for l in n..N {
            for row in s.iter_mut() {
                row[l] = row[0];
            }
        }
        StreamLanes { s }
    }

    /// Every lane's next 64-bit word (xoshiro256++, the reference C code's
    /// order: output from s0 and s3, then the state update).
    #[inline(always)]
    fn words(&mut self) -> [u64; N] {
        let mut out = [0u64; N];
        for (l, w) in out.iter_mut().enumerate() {
            *w = self.step(l);
        }
        out
    }

    /// Lane l's next word.
    #[inline(always)]
    fn step(&mut self, l: usize) -> u64 {
        let [s0, s1, s2, s3] = &mut self.s;
        let out = s0[l]
            .wrapping_add(s3[l])
            .rotate_left(23)
            .wrapping_add(s0[l]);
        let t = s1[l] << 17;
        s2[l] ^= s0[l];
        s3[l] ^= s1[l];
        s1[l] ^= s2[l];
        s0[l] ^= s3[l];
        s2[l] ^= t;
        s3[l] = s3[l].rotate_left(45);
        out
    }

    /// The next standard normal of lanes 0..n; the other lanes advance too
    /// and their values are not normals.
    #[inline(always)]
    pub fn normals(&mut self, n: usize) -> [f64; N] {
        let w = self.words();
        let mut z = [0.0; N];
        let mut rejected = ziggurat::fast(&w, n, &mut z);
        while rejected != 0 {
            let l = rejected.trailing_zeros() as usize;
            rejected &= rejected - 1;
            z[l] = self.finish(l, w[l]);
        }
        z
    }

    /// Lane l's normal whose first word `w` the fast test rejected, drawn on
    /// the lane's own generator (about 1 draw in 100).
    #[cold]
    #[inline(never)]
    fn finish(&mut self, l: usize, w: u64) -> f64 {
        ziggurat::finish(&mut Lane { lanes: self, l }, w)
    }

    /// Lane `from`'s stream now in lane `to` (a lane group packing its open
    /// paths to the front).
    #[inline(always)]
    pub fn move_lane(&mut self, from: usize, to: usize) {
        for row in self.s.iter_mut() {
            row[to] = row[from];
        }
    }
}

/// One lane's generator, stepped in place: the same words as the
/// `Xoshiro256PlusPlus` the lane was built from (tested below).
struct Lane<'a, const N: usize> {
    lanes: &'a mut StreamLanes<N>,
    l: usize,
}

impl<const N: usize> TryRng for Lane<'_, N> {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        // rand_xoshiro's: the upper half, whose bits are the best.
        Ok((self.lanes.step(self.l) >> 32) as u32)
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.lanes.step(self.l))
    }

    fn try_fill_bytes(&mut self, dest: &mut [u8]) -> Result<(), Infallible> {
        utils::fill_bytes_via_next_word(dest, || self.try_next_u64())
    }
}

/// The normals rows[0][lane], rows[1][lane], ... of one lane, in order: what
/// a lane group drew for one of its paths over a step.
pub struct Drawn<'a, const N: usize> {
    pub rows: &'a [[f64; N]],
    pub lane: usize,
    pub next: usize,
}

impl<const N: usize> Normals for Drawn<'_, N> {
    #[inline(always)]
    fn normal(&mut self) -> f64 {
        let z = self.rows[self.next][self.lane];
        self.next += 1;
        z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_draw_each_paths_own_normals() {
        // Enough draws for the wedges and the tail (the slow path) in every
        // lane, with lanes dropping out as a group's collapsed paths do.
        let mut solo: Vec<PathNoise> = (0..11).map(|p| PathNoise::new(9, p)).collect();
        let mut lanes = StreamLanes::<16>::new(solo.iter());
        let mut path: Vec<usize> = (0..11).collect();
        for step in 0..200_000 {
            if step % 40_000 == 39_999 {
                // Drop the path in slot 3, keep the order.
                path.remove(3);
                for s in 3..path.len() {
                    lanes.move_lane(s + 1, s);
                }
            }
            let z = lanes.normals(path.len());
            for (s, &p) in path.iter().enumerate() {
                assert_eq!(z[s].to_bits(), solo[p].normal().to_bits(), "step {step}");
            }
        }
    }

    #[test]
    fn the_words_are_rand_xoshiro_words() {
        use rand::Rng;
        let p = PathNoise::new(2, 5);
        let mut lib = p.rng.clone();
        let mut lanes = StreamLanes::<4>::new([&p]);
        for i in 0..3000 {
            let w = match i % 3 {
                0 => lanes.words()[0],
                1 => Lane {
                    lanes: &mut lanes,
                    l: 0,
                }
                .next_u64(),
                _ => {
                    u64::from(
                        Lane {
                            lanes: &mut lanes,
                            l: 0,
                        }
                        .next_u32(),
                    ) << 32
                }
            };
            let want = lib.next_u64();
            assert_eq!(w, if i % 3 == 2 { want >> 32 << 32 } else { want });
        }
    }
}
