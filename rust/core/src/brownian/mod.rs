//! Brownian increments of one path. The stream of path `i` under seed `s` is
//! a PCG64-DXSM generator (O'Neill's permuted LCG with the "double xorshift
//! multiply" output, numpy's PCG64DXSM) whose 128-bit state and
//! stream constant are four words of ChaCha8 keyed by `s` on stream `i`,
//! read in step order: the increments are a function of (seed, path index,
//! step time) alone, whatever thread or chunk simulates the path. ChaCha8
//! only keys the stream (one block per path); the per-step words come from
//! the PCG (see `PathNoise` for why).

mod kind;
pub mod tree;

pub use kind::BrownianKind;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The seed of Wiener component c of a model with several: component 0 is
/// the run's seed itself, the others keys far from it (ChaCha8 hashes the
/// seed into its key), so the components are independent streams of the
/// same (seed, path).
pub fn component_seed(seed: u64, c: usize) -> u64 {
    if c == 0 {
        seed
    } else {
        seed ^ (c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
    }
}

/// The sequential stream of one path. The words come from PCG64-DXSM, not
/// from ChaCha8 itself: ChaCha8's block function took 2.4 ns per 64-bit
/// word here, PCG's multiply 1.5 ns (16 paths interleaved), so the flow
/// rule's six normals per step ran 20 % faster. A distinct 128-bit state
/// and stream constant per (seed, path), both from the ChaCha8 key, keep
/// two paths' streams apart (streams that differ only in the constant are
/// known to be correlated).
pub struct PathNoise {
    rng: rand_pcg::Pcg64Dxsm,
}

/// The Wiener increments of one path on the plan's grid, from the scene's
/// source: the sequential stream, or the segment trees.
pub struct PathBrownian {
    seed: u64,
    path: u64,
    stream: PathNoise,
    tree: Option<tree::SegmentTree>,
    kind: BrownianKind,
    /// The segment and the index of the next step in it.
    segment: u64,
    step: u64,
    /// The last step drawn: (W, H); H is NaN when the stream did not draw it.
    last: tree::Increment,
    /// Stream normals per step: 2 draws each step as its two halves.
    substeps: u32,
    /// With 2 substeps, the last step's halves (area NaN when not drawn).
    halves: [tree::Increment; 2],
}

impl PathBrownian {
    pub fn new(kind: BrownianKind, seed: u64, path: u64) -> Self {
        PathBrownian {
            seed,
            path,
            stream: PathNoise::new(seed, path),
            tree: None,
            kind,
            segment: 0,
            step: 0,
            last: tree::Increment { dw: 0.0, area: 0.0 },
            substeps: 1,
            halves: [tree::Increment { dw: 0.0, area: 0.0 }; 2],
        }
    }

    /// Draw each stream step as the sum of its two halves' increments (and
    /// their combined area), exactly as a run at half the step draws them, so
    /// the two runs follow the same Brownian path (Richardson pairs).
    pub fn with_substeps(mut self, substeps: u32) -> Self {
        debug_assert!(substeps == 1 || substeps == 2);
        self.substeps = substeps;
        self
    }

    /// The Brownian path below the step drawn last (of length h, s): its
    /// halves, quarters, ... for adaptive steps. With the tree these are its
    /// deeper levels; with the stream, a bridge keyed by (segment, step), or
    /// for a step drawn as two halves, those halves and their own bridges (so
    /// a located event follows the path of the run at half the step).
    pub fn refiner(&self, h: f64) -> tree::Refiner {
        let Some(step) = self.step.checked_sub(1) else {
            // Nothing drawn: a noise-free path.
            return tree::Refiner::quiet(h);
        };
        match &self.tree {
            Some(t) => tree::Refiner::below_leaf(
                self.seed,
                self.path,
                self.segment,
                h,
                t.depth(),
                step,
                self.last,
            ),
            None if self.substeps == 2 => tree::Refiner::below_pair(
                self.seed,
                self.path,
                self.segment,
                2 * step,
                h,
                self.halves,
            ),
            None => tree::Refiner::below_step(
                self.seed,
                self.path,
                self.segment,
                step,
                h,
                self.last.dw,
                (!self.last.area.is_nan()).then_some(self.last.area),
            ),
        }
    }

    /// How many times the refiner of a step may halve it: the stream's
    /// per-step block, or what the segment tree's depth leaves.
    pub fn refine_levels(&self) -> u32 {
        match &self.tree {
            Some(t) => tree::MAX_REFINE.min(tree::MAX_DEPTH.saturating_sub(t.depth())),
            None => tree::MAX_REFINE,
        }
    }

    /// Start grid segment `index` of `length` (s) in `steps` equal steps (a
    /// power of 2 for the tree).
    pub fn start_segment(&mut self, index: usize, length: f64, steps: u64) {
        self.segment = index as u64;
        self.step = 0;
        if self.kind == BrownianKind::Tree {
            debug_assert!(steps.is_power_of_two());
            self.tree = Some(tree::SegmentTree::new(
                self.seed,
                self.path,
                index as u64,
                length,
                steps.trailing_zeros(),
            ));
        }
    }

    /// The next step's increment and space-time integral
    /// (Delta W (s^0.5), Delta Z = int (W_r - W_t) dr (s^1.5)) for step h (s).
    /// The stream draws Delta Z from a second normal:
    /// Delta Z = h^1.5 (xi1 + xi2 / sqrt 3) / 2, the exact joint law.
    #[inline(always)]
    pub fn increment_area(&mut self, h: f64, sqrt_h: f64) -> (f64, f64) {
        self.step += 1;
        self.last = match &mut self.tree {
            None if self.substeps == 2 => {
                let half = (0.5 * h).sqrt();
                let a = self.stream_pair(half);
                let b = self.stream_pair(half);
                self.halves = [a, b];
                // The parent of two halves (brownian::tree).
                tree::Increment {
                    dw: a.dw + b.dw,
                    area: 0.5 * (a.area + b.area) + 0.25 * (a.dw - b.dw),
                }
            }
            None => self.stream_pair(sqrt_h),
            Some(t) => t
                .next_leaf()
                .unwrap_or(tree::Increment { dw: 0.0, area: 0.0 }),
        };
        (self.last.dw, h * (self.last.area + 0.5 * self.last.dw))
    }

    /// A step's (W, H) from two stream normals, given sqrt(h):
    /// H = sqrt(h / 12) x2, so Delta Z = h (H + dW / 2).
    #[inline(always)]
    fn stream_pair(&mut self, sqrt_h: f64) -> tree::Increment {
        let (x1, x2) = (self.stream.normal(), self.stream.normal());
        tree::Increment {
            dw: sqrt_h * x1,
            area: 0.5 * sqrt_h * x2 * (1.0 / 3f64.sqrt()),
        }
    }

    /// The next step's increment W(t + h) - W(t) (s^0.5) over h (s), given
    /// sqrt(h).
    #[inline(always)]
    pub fn increment(&mut self, h: f64, sqrt_h: f64) -> f64 {
        self.step += 1;
        self.last = match &mut self.tree {
            None if self.substeps == 2 => {
                let half = (0.5 * h).sqrt();
                let a = self.stream.increment(half);
                let b = self.stream.increment(half);
                self.halves = [
                    tree::Increment {
                        dw: a,
                        area: f64::NAN,
                    },
                    tree::Increment {
                        dw: b,
                        area: f64::NAN,
                    },
                ];
                tree::Increment {
                    dw: a + b,
                    area: f64::NAN,
                }
            }
            None => tree::Increment {
                dw: self.stream.increment(sqrt_h),
                area: f64::NAN,
            },
            Some(t) => t
                .next_leaf()
                .unwrap_or(tree::Increment { dw: 0.0, area: 0.0 }),
        };
        self.last.dw
    }
}

impl PathNoise {
    pub fn new(seed: u64, path: u64) -> Self {
        let mut key = ChaCha8Rng::seed_from_u64(seed);
        key.set_stream(path);
        let mut word = || u128::from(key.next_u64()) | u128::from(key.next_u64()) << 64;
        let (state, stream) = (word(), word());
        PathNoise {
            rng: rand_pcg::Pcg64Dxsm::new(state, stream),
        }
    }

    /// A standard normal variate (the increment over a step of 1 s).
    #[inline(always)]
    pub fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// An increment W(t + h) - W(t) given sqrt(h) (s^0.5).
    #[inline(always)]
    pub fn increment(&mut self, sqrt_h: f64) -> f64 {
        sqrt_h * self.normal()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_depend_only_on_seed_and_path() {
        let a: Vec<f64> = (0..5)
            .map(|_| 0.0)
            .scan(PathNoise::new(3, 17), |n, _| Some(n.normal()))
            .collect();
        let b: Vec<f64> = (0..5)
            .map(|_| 0.0)
            .scan(PathNoise::new(3, 17), |n, _| Some(n.normal()))
            .collect();
        let c: Vec<f64> = (0..5)
            .map(|_| 0.0)
            .scan(PathNoise::new(3, 18), |n, _| Some(n.normal()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn increments_have_unit_variance() {
        let mut n = PathNoise::new(1, 0);
        let m = 200_000;
        let xs: Vec<f64> = (0..m).map(|_| n.normal()).collect();
        let mean = xs.iter().sum::<f64>() / m as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1) as f64;
        // 5 standard errors: sd(mean) = 1/sqrt(m), sd(var) = sqrt(2/m).
        assert!(mean.abs() < 5.0 / (m as f64).sqrt(), "mean {mean}");
        assert!(
            (var - 1.0).abs() < 5.0 * (2.0 / m as f64).sqrt(),
            "var {var}"
        );
    }

    #[test]
    fn a_coarse_step_refines_along_the_fine_path() {
        // The coarse side of an MLMC pair (2 substeps at h) and the fine run
        // (h / 2): refining coarse step k gives fine steps 2k, 2k + 1 and
        // their own refinements, bit for bit, with and without areas.
        let h = 1e-10;
        for with_area in [true, false] {
            let mut coarse = PathBrownian::new(BrownianKind::Stream, 5, 3).with_substeps(2);
            let mut fine = PathBrownian::new(BrownianKind::Stream, 5, 3);
            coarse.start_segment(0, 8.0 * h, 8);
            fine.start_segment(0, 8.0 * h, 16);
            for _ in 0..4 {
                let mut halves = Vec::new();
                if with_area {
                    coarse.increment_area(h, h.sqrt());
                } else {
                    coarse.increment(h, h.sqrt());
                }
                for _ in 0..2 {
                    if with_area {
                        fine.increment_area(h / 2.0, (h / 2.0).sqrt());
                    } else {
                        fine.increment(h / 2.0, (h / 2.0).sqrt());
                    }
                    halves.push(fine.refiner(h / 2.0));
                }
                let mut c = coarse.refiner(h);
                for l in 1..5u32 {
                    for i in 0..(1u64 << l) {
                        let rest = i & ((1 << (l - 1)) - 1);
                        let f = halves[(i >> (l - 1)) as usize].node(l - 1, rest);
                        assert_eq!(c.node(l, i), f, "{with_area}: ({l}, {i})");
                    }
                }
            }
        }
    }
}
