//! Brownian increments of one path. The stream of path `i` under seed `s` is
//! a xoshiro256++ generator (Blackman and Vigna; crate `rand_xoshiro`) whose
//! 256-bit state is four words of ChaCha8 keyed by `s` on stream `i`, read in
//! step order: the increments are a function of (seed, path index, step time)
//! alone, whatever thread or chunk simulates the path. ChaCha8 only keys the
//! stream (one block per path); the per-step words come from xoshiro (see
//! `PathNoise` for why), and a lane group steps its paths' xoshiro states
//! together in SIMD (`StreamLanes`), with the same bits.

mod kind;
mod stream_lanes;
pub mod tree;
pub mod ziggurat;
mod ziggurat_tables;

pub use kind::BrownianKind;
pub use stream_lanes::{Drawn, StreamLanes};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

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

/// The sequential stream of one path. The words come from xoshiro256++, not
/// from ChaCha8 itself: ChaCha8's block function cost 2.4 ns per 64-bit word
/// here and PCG64's multiplies 1.5 ns, while xoshiro's shifts and xors step
/// four paths per AVX2 instruction (`StreamLanes`). Its 256-bit state, drawn
/// from the ChaCha8 key of (seed, path), keeps two paths' streams apart (the
/// period is 2^256 - 1, and `jump_n` seeks within it).
#[derive(Clone)]
pub struct PathNoise {
    rng: Xoshiro256PlusPlus,
}

/// The next standard normals of a path's stream, wherever they are drawn: by
/// the path's own `PathNoise`, or by its lane group for it (`StreamLanes`).
pub trait Normals {
    fn normal(&mut self) -> f64;
}

/// The Wiener increments of one path on the plan's grid, from the scene's
/// source: the sequential stream, or the segment trees.
pub struct PathBrownian {
    stream: PathNoise,
    walk: Walk,
}

/// Where a path is on the grid, apart from its stream.
struct Walk {
    seed: u64,
    path: u64,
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
            stream: PathNoise::new(seed, path),
            walk: Walk {
                seed,
                path,
                tree: None,
                kind,
                segment: 0,
                step: 0,
                last: tree::Increment { dw: 0.0, area: 0.0 },
                substeps: 1,
                halves: [tree::Increment { dw: 0.0, area: 0.0 }; 2],
            },
        }
    }

    /// Draw each stream step as the sum of its two halves' increments (and
    /// their combined area), exactly as a run at half the step draws them, so
    /// the two runs follow the same Brownian path (Richardson pairs).
    pub fn with_substeps(mut self, substeps: u32) -> Self {
        debug_assert!(substeps == 1 || substeps == 2);
        self.walk.substeps = substeps;
        self
    }

    /// This path's stream, for a lane group to draw from (`StreamLanes`).
    pub fn stream(&self) -> &PathNoise {
        &self.stream
    }

    /// Stream normals one step reads: one per substep, two with the area;
    /// none from a segment tree.
    pub fn stream_normals(&self, with_area: bool) -> usize {
        if self.walk.kind == BrownianKind::Tree {
            0
        } else {
            self.walk.substeps as usize * if with_area { 2 } else { 1 }
        }
    }

    /// The Brownian path below the step drawn last (of length h, s): its
    /// halves, quarters, ... for adaptive steps. With the tree these are its
    /// deeper levels; with the stream, a bridge keyed by (segment, step), or
    /// for a step drawn as two halves, those halves and their own bridges (so
    /// a located event follows the path of the run at half the step).
    pub fn refiner(&self, h: f64) -> tree::Refiner {
        let w = &self.walk;
        let Some(step) = w.step.checked_sub(1) else {
            // Nothing drawn: a noise-free path.
            return tree::Refiner::quiet(h);
        };
        match &w.tree {
            Some(t) => {
                tree::Refiner::below_leaf(w.seed, w.path, w.segment, h, t.depth(), step, w.last)
            }
            None if w.substeps == 2 => {
                tree::Refiner::below_pair(w.seed, w.path, w.segment, 2 * step, h, w.halves)
            }
            None => tree::Refiner::below_step(
                w.seed,
                w.path,
                w.segment,
                step,
                h,
                w.last.dw,
                (!w.last.area.is_nan()).then_some(w.last.area),
            ),
        }
    }

    /// How many times the refiner of a step may halve it: the stream's
    /// per-step block, or what the segment tree's depth leaves.
    pub fn refine_levels(&self) -> u32 {
        match &self.walk.tree {
            Some(t) => tree::MAX_REFINE.min(tree::MAX_DEPTH.saturating_sub(t.depth())),
            None => tree::MAX_REFINE,
        }
    }

    /// Start grid segment `index` of `length` (s) in `steps` equal steps (a
    /// power of 2 for the tree).
    pub fn start_segment(&mut self, index: usize, length: f64, steps: u64) {
        let w = &mut self.walk;
        w.segment = index as u64;
        w.step = 0;
        if w.kind == BrownianKind::Tree {
            debug_assert!(steps.is_power_of_two());
            w.tree = Some(tree::SegmentTree::new(
                w.seed,
                w.path,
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
        self.walk.increment_area(&mut self.stream, h, sqrt_h)
    }

    /// `increment_area` with the stream's normals drawn by the lane group.
    #[inline(always)]
    pub fn increment_area_from<N: Normals>(
        &mut self,
        drawn: &mut N,
        h: f64,
        sqrt_h: f64,
    ) -> (f64, f64) {
        self.walk.increment_area(drawn, h, sqrt_h)
    }

    /// The next step's increment W(t + h) - W(t) (s^0.5) over h (s), given
    /// sqrt(h).
    #[inline(always)]
    pub fn increment(&mut self, h: f64, sqrt_h: f64) -> f64 {
        self.walk.increment(&mut self.stream, h, sqrt_h)
    }

    /// `increment` with the stream's normals drawn by the lane group.
    #[inline(always)]
    pub fn increment_from<N: Normals>(&mut self, drawn: &mut N, h: f64, sqrt_h: f64) -> f64 {
        self.walk.increment(drawn, h, sqrt_h)
    }
}

impl Walk {
    #[inline(always)]
    fn increment_area<N: Normals>(&mut self, src: &mut N, h: f64, sqrt_h: f64) -> (f64, f64) {
        self.step += 1;
        self.last = match &mut self.tree {
            None if self.substeps == 2 => {
                let half = (0.5 * h).sqrt();
                let a = stream_pair(src, half);
                let b = stream_pair(src, half);
                self.halves = [a, b];
                // The parent of two halves (brownian::tree).
                tree::Increment {
                    dw: a.dw + b.dw,
                    area: 0.5 * (a.area + b.area) + 0.25 * (a.dw - b.dw),
                }
            }
            None => stream_pair(src, sqrt_h),
            Some(t) => t
                .next_leaf()
                .unwrap_or(tree::Increment { dw: 0.0, area: 0.0 }),
        };
        (self.last.dw, self.last.delta_z(h))
    }

    #[inline(always)]
    fn increment<N: Normals>(&mut self, src: &mut N, h: f64, sqrt_h: f64) -> f64 {
        self.step += 1;
        self.last = match &mut self.tree {
            None if self.substeps == 2 => {
                let half = (0.5 * h).sqrt();
                let a = half * src.normal();
                let b = half * src.normal();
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
                dw: sqrt_h * src.normal(),
                area: f64::NAN,
            },
            Some(t) => t
                .next_leaf()
                .unwrap_or(tree::Increment { dw: 0.0, area: 0.0 }),
        };
        self.last.dw
    }
}

/// One stream step's (Delta W, Delta Z) over h (s) from the normals drawn
/// for it, booked on no path's walk: what `PathBrownian::increment_area`
/// returns without substeps. For fixed steps, which never refine a step (so
/// never ask a walk for its last one).
#[inline(always)]
pub fn stream_step_area<N: Normals>(src: &mut N, h: f64, sqrt_h: f64) -> (f64, f64) {
    let inc = stream_pair(src, sqrt_h);
    (inc.dw, inc.delta_z(h))
}

/// A step's (W, H) from two stream normals, given sqrt(h):
/// H = sqrt(h / 12) x2, so Delta Z = h (H + dW / 2).
#[inline(always)]
fn stream_pair<N: Normals>(src: &mut N, sqrt_h: f64) -> tree::Increment {
    let x1 = src.normal();
    let x2 = src.normal();
    tree::Increment {
        dw: sqrt_h * x1,
        area: 0.5 * sqrt_h * x2 * (1.0 / 3f64.sqrt()),
    }
}

impl PathNoise {
    pub fn new(seed: u64, path: u64) -> Self {
        let mut key = ChaCha8Rng::seed_from_u64(seed);
        key.set_stream(path);
        let mut state = [0u8; 32];
        for w in state.chunks_exact_mut(8) {
            w.copy_from_slice(&key.next_u64().to_le_bytes());
        }
        PathNoise {
            rng: Xoshiro256PlusPlus::from_seed(state),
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

    /// The generator's state words s0..s3, as its `from_seed` reads them.
    pub(crate) fn words(&self) -> [u64; 4] {
        let b = self.rng.state();
        std::array::from_fn(|i| u64::from_le_bytes(b[8 * i..8 * i + 8].try_into().unwrap()))
    }
}

impl Normals for PathNoise {
    #[inline(always)]
    fn normal(&mut self) -> f64 {
        PathNoise::normal(self)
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
