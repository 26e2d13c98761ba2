//! One Brownian path per (seed, path, segment) at any dyadic resolution: a
//! bisection tree of increments W and space-time Levy areas
//! H = (1/h) int_s^u (W_r - W_s) dr - W/2 (s^0.5), which order-1.5 schemes
//! need as Delta Z = int (W_r - W_s) dr = h (H + W/2).
//!
//! A node of length h with (W, H) splits into halves (W1, H1), (W2, H2):
//!   W1 = W/2 + d,  W2 = W/2 - d,  H1 = e + f,  H2 = e - f,
//!   d = 3H/2 + (sqrt(h)/4) Z1,  e = H/4 - (sqrt(h)/8) Z1,  f = sqrt(h/48) Z2,
//! the Gaussian conditional law given W = W1 + W2 and
//! H = (H1 + H2)/2 + (W1 - W2)/4 (both halves N(0, h/2) and N(0, h/24),
//! independent). Refining a grid (more levels) refines the same path: a coarse
//! leaf is exactly the parent of its two fine leaves.
//!
//! Random numbers: ChaCha8 keyed by the seed on stream `path`; the split of
//! heap node n (root 1, children 2n and 2n + 1) reads 4 words at a fixed word
//! position of its segment, so a node's draws depend on nothing but (seed,
//! path, segment, n). Each level reads its nodes in time order through its
//! own generator, so a sweep over the leaves costs two normals per leaf.
//! Normals are Box-Muller on the crate's log and wide's sin/cos: the same bits
//! on every machine.

use crate::lanes::{Lanes, Real};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Deepest tree: 2^MAX_DEPTH leaves per segment.
pub const MAX_DEPTH: u32 = 40;

/// Brownian increment and space-time Levy area of one interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Increment {
    /// W(u) - W(s) (s^0.5).
    pub dw: f64,
    /// H (s^0.5): Delta Z = h (H + dW / 2).
    pub area: f64,
}

impl Increment {
    /// Delta Z = h (H + dW / 2) (s^1.5) over a step of h (s).
    #[inline(always)]
    pub fn delta_z(&self, h: f64) -> f64 {
        h * (self.area + 0.5 * self.dw)
    }
}

/// The leaves of one segment's tree at a fixed depth, in time order.
pub struct SegmentTree {
    seed: u64,
    path: u64,
    base: u128,
    /// Segment length (s).
    length: f64,
    depth: u32,
    /// Generators of the splits at each level, created on first use.
    levels: Vec<Option<ChaCha8Rng>>,
    /// (W, H) of the current node at each level 0..=depth.
    node: Vec<Increment>,
    /// The right half waiting at each level 1..=depth.
    right: Vec<Increment>,
    next: u64,
}

/// Segments a plan may have (ChaCha8 counts 2^68 words per stream).
pub const MAX_SEGMENTS: u64 = 1 << 17;

/// Word position of heap node n's draws in segment `segment` (4 words each;
/// node 0 is the root's own (W, H)). Each segment owns 2^50 words, and the
/// sequential stream of `PathNoise` stays below the first.
fn word_pos(segment: u64, node: u64) -> u128 {
    ((segment as u128 + 1) << 50) + 4 * node as u128
}

/// Two standard normals from two 64-bit words (Box-Muller).
fn normals(rng: &mut ChaCha8Rng) -> (f64, f64) {
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    let u1 = ((rng.next_u64() >> 11) as f64 + 0.5) * SCALE;
    let u2 = ((rng.next_u64() >> 11) as f64 + 0.5) * SCALE;
    let r = (-2.0 * Real::ln(u1)).sqrt();
    let (s, c) = Lanes::splat(std::f64::consts::TAU * u2).sin_cos();
    (r * c.to_array()[0], r * s.to_array()[0])
}

/// The halves of a node of length h (s) with increment and area `n`.
#[inline]
pub fn split(n: Increment, h: f64, z1: f64, z2: f64) -> (Increment, Increment) {
    let sh = h.sqrt();
    let d = 1.5 * n.area + 0.25 * sh * z1;
    let e = 0.25 * n.area - 0.125 * sh * z1;
    let f = (h / 48.0).sqrt() * z2;
    (
        Increment {
            dw: 0.5 * n.dw + d,
            area: e + f,
        },
        Increment {
            dw: 0.5 * n.dw - d,
            area: e - f,
        },
    )
}

impl SegmentTree {
    /// Segment `segment` (its index in the plan's grid) of length `length` (s),
    /// cut into 2^depth leaves.
    pub fn new(seed: u64, path: u64, segment: u64, length: f64, depth: u32) -> Self {
        assert!(depth <= MAX_DEPTH, "tree depth {depth} > {MAX_DEPTH}");
        assert!(
            segment < MAX_SEGMENTS,
            "segment {segment} >= {MAX_SEGMENTS}"
        );
        let base = word_pos(segment, 0);
        let mut rng = Self::generator(seed, path, base);
        let (z1, z2) = normals(&mut rng);
        let root = Increment {
            dw: length.sqrt() * z1,
            area: (length / 12.0).sqrt() * z2,
        };
        let d = depth as usize;
        SegmentTree {
            seed,
            path,
            base,
            length,
            depth,
            levels: (0..d).map(|_| None).collect(),
            node: std::iter::once(root)
                .chain(std::iter::repeat_n(root, d))
                .collect(),
            right: vec![root; d + 1],
            next: 0,
        }
    }

    fn generator(seed: u64, path: u64, pos: u128) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(path);
        rng.set_word_pos(pos);
        rng
    }

    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// The whole segment's (W, H).
    pub fn root(&self) -> Increment {
        self.node[0]
    }

    /// Leaf length (s).
    pub fn leaf_length(&self) -> f64 {
        self.length / (1u64 << self.depth) as f64
    }

    /// The next leaf in time order; None after the last.
    pub fn next_leaf(&mut self) -> Option<Increment> {
        let k = self.next;
        let j = self.depth;
        if k >= 1u64 << j {
            return None;
        }
        self.next += 1;
        // Levels below the deepest common ancestor of leaves k - 1 and k change.
        let first = if k == 0 { 1 } else { j - k.trailing_zeros() };
        for level in first..=j {
            let l = level as usize;
            if (k >> (j - level)) & 1 == 1 {
                self.node[l] = self.right[l];
                continue;
            }
            let parent = self.node[l - 1];
            let h = self.length / (1u64 << (level - 1)) as f64;
            // Parent index within its level: the leading bits of k.
            let index = k >> (j - level + 1);
            let heap = (1u64 << (level - 1)) + index;
            let (seed, path, base) = (self.seed, self.path, self.base);
            let rng = self.levels[l - 1]
                .get_or_insert_with(|| Self::generator(seed, path, base + 4 * heap as u128));
            let (z1, z2) = normals(rng);
            let (left, right) = split(parent, h, z1, z2);
            self.node[l] = left;
            self.right[l] = right;
        }
        Some(self.node[j as usize])
    }
}

/// Random access to the nodes below one interval (the root: a grid step of
/// length `length` s with known W and H), for adaptive steps: node (l, i) is
/// the i-th of the 2^l equal parts of the root, and its split draws sit at a
/// fixed word position. Any order of queries gives the same nodes, so a
/// rejected step's halves are the same Brownian path as the step itself.
pub struct Refiner {
    base: u128,
    /// Heap index of the root in the tree its positions count from.
    heap0: u64,
    length: f64,
    root: Increment,
    /// Per level: the index of the left child held, and the pair.
    cache: [Option<(u64, Increment, Increment)>; MAX_REFINE as usize + 1],
    rng: ChaCha8Rng,
    quiet: bool,
    /// A stream step drawn as two half steps (`below_pair`): the refiners
    /// of its halves, so refining it follows the path the run at half the
    /// step refines (an MLMC coarse side locating an event).
    pair: Option<Box<[Refiner; 2]>>,
}

/// Refinement levels below a stream step: its nodes' words stay inside the
/// step's own block of 2^REFINE_BITS words.
pub const MAX_REFINE: u32 = 21;
const REFINE_BITS: u32 = 24;

/// Steps per segment the stream's refinement blocks can key.
pub const MAX_REFINED_STEPS: u64 = 1 << (50 - REFINE_BITS);

impl Refiner {
    /// Below a leaf (of length `length` s) of a segment tree: its subtree, so refining
    /// continues the path the tree's deeper levels give.
    pub fn below_leaf(
        seed: u64,
        path: u64,
        segment: u64,
        length: f64,
        depth: u32,
        index: u64,
        leaf: Increment,
    ) -> Self {
        Self::build(
            seed,
            path,
            word_pos(segment, 0),
            (1u64 << depth) + index,
            length,
            leaf,
        )
    }

    /// Below step `step` of segment `segment` of the sequential stream, whose
    /// increment is `dw` (s^0.5) and area `area` (None: not drawn by the
    /// scheme; it is independent of dw, so it is drawn here).
    pub fn below_step(
        seed: u64,
        path: u64,
        segment: u64,
        step: u64,
        length: f64,
        dw: f64,
        area: Option<f64>,
    ) -> Self {
        debug_assert!(step < MAX_REFINED_STEPS);
        let base = word_pos(segment, 0) + ((step as u128) << REFINE_BITS);
        let mut r = Self::build(seed, path, base, 1, length, Increment { dw, area: 0.0 });
        r.root.area = match area {
            Some(h) => h,
            None => {
                // Word 0..4 of the block: heap node 0 is never split.
                r.rng.set_word_pos(base);
                (length / 12.0).sqrt() * normals(&mut r.rng).1
            }
        };
        r
    }

    fn build(seed: u64, path: u64, base: u128, heap0: u64, length: f64, root: Increment) -> Self {
        Refiner {
            base,
            heap0,
            length,
            root,
            cache: [None; MAX_REFINE as usize + 1],
            rng: SegmentTree::generator(seed, path, base),
            quiet: false,
            pair: None,
        }
    }

    /// Below a stream step of length `length` (s) drawn as the sum of the
    /// half steps `first` and `first + 1` of segment `segment` with
    /// increments `halves` (area NaN: not drawn by the scheme): level 1 is
    /// those halves, each refined exactly as `below_step` refines it in the
    /// run at half the step.
    pub fn below_pair(
        seed: u64,
        path: u64,
        segment: u64,
        first: u64,
        length: f64,
        halves: [Increment; 2],
    ) -> Self {
        let half = |i: usize| {
            let h = halves[i];
            let area = (!h.area.is_nan()).then_some(h.area);
            Self::below_step(
                seed,
                path,
                segment,
                first + i as u64,
                0.5 * length,
                h.dw,
                area,
            )
        };
        let pair = [half(0), half(1)];
        let (a, b) = (pair[0].root, pair[1].root);
        let mut r = Self::build(
            seed,
            path,
            0,
            1,
            length,
            Increment {
                dw: a.dw + b.dw,
                area: 0.5 * (a.area + b.area) + 0.25 * (a.dw - b.dw),
            },
        );
        r.pair = Some(Box::new(pair));
        r
    }

    /// A path with no noise: every node is zero.
    pub fn quiet(length: f64) -> Self {
        let mut r = Self::build(0, 0, 0, 1, length, Increment { dw: 0.0, area: 0.0 });
        r.quiet = true;
        r
    }

    /// The root's (W, H).
    pub fn root(&self) -> Increment {
        self.root
    }

    /// Node i of level l (length / 2^l long).
    pub fn node(&mut self, level: u32, index: u64) -> Increment {
        if level == 0 || self.quiet {
            return self.root;
        }
        if let Some(p) = self.pair.as_mut() {
            let below = level - 1;
            return p[(index >> below) as usize].node(below, index & ((1 << below) - 1));
        }
        let l = level as usize;
        if let Some((left, a, b)) = self.cache[l] {
            if left == index & !1 {
                return if index & 1 == 0 { a } else { b };
            }
        }
        let parent = self.node(level - 1, index >> 1);
        let heap = (self.heap0 << (level - 1)) + (index >> 1);
        self.rng.set_word_pos(self.base + 4 * heap as u128);
        let (z1, z2) = normals(&mut self.rng);
        let h = self.length / (1u64 << (level - 1)) as f64;
        let (a, b) = split(parent, h, z1, z2);
        self.cache[l] = Some((index & !1, a, b));
        if index & 1 == 0 { a } else { b }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leaves(seed: u64, path: u64, seg: u64, len: f64, depth: u32) -> Vec<Increment> {
        let mut t = SegmentTree::new(seed, path, seg, len, depth);
        std::iter::from_fn(|| t.next_leaf()).collect()
    }

    #[test]
    fn refining_keeps_the_path() {
        // A coarse leaf is the parent of its two fine leaves: W adds up and
        // H = (H1 + H2)/2 + (W1 - W2)/4, to rounding.
        let len = 3e-9;
        for depth in 0..7 {
            let coarse = leaves(7, 11, 2, len, depth);
            let fine = leaves(7, 11, 2, len, depth + 1);
            assert_eq!(coarse.len() * 2, fine.len());
            for (c, f) in coarse.iter().zip(fine.chunks(2)) {
                let w = f[0].dw + f[1].dw;
                let h = 0.5 * (f[0].area + f[1].area) + 0.25 * (f[0].dw - f[1].dw);
                assert!(
                    (w - c.dw).abs() <= 1e-15 * len.sqrt(),
                    "{depth}: W {w} vs {}",
                    c.dw
                );
                assert!(
                    (h - c.area).abs() <= 1e-15 * len.sqrt(),
                    "{depth}: H {h} vs {}",
                    c.area
                );
            }
        }
    }

    #[test]
    fn the_space_time_area_is_the_integral_of_the_path() {
        // Rebuild the root's H from 256 leaves: int_0^S (W_r - W_0) dr is the
        // sum over leaves of h (W at the leaf start + H_leaf + dW_leaf / 2).
        let (len, depth) = (2.0, 8);
        let mut t = SegmentTree::new(1, 5, 0, len, depth);
        let h = t.leaf_length();
        let (mut w, mut integral) = (0.0, 0.0);
        while let Some(l) = t.next_leaf() {
            integral += h * (w + l.area + 0.5 * l.dw);
            w += l.dw;
        }
        let root = t.root();
        assert!((w - root.dw).abs() < 1e-12);
        assert!((integral / len - 0.5 * root.dw - root.area).abs() < 1e-12);
    }

    #[test]
    fn leaves_and_bridges_have_the_brownian_law() {
        // Over many paths: leaves N(0, h) and H N(0, h/12), uncorrelated; the
        // midpoint bridge W(S/2) - W(S)/2 has variance S/4 whatever H is.
        let (len, depth, n) = (4.0, 3, 40_000);
        let h = len / 8.0;
        let (mut s_w, mut s_ww, mut s_hh, mut s_wh, mut s_lag, mut s_b) =
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for p in 0..n {
            let l = leaves(3, p, 0, len, depth);
            for (i, x) in l.iter().enumerate() {
                s_w += x.dw;
                s_ww += x.dw * x.dw;
                s_hh += x.area * x.area;
                s_wh += x.dw * x.area;
                if i > 0 {
                    s_lag += x.dw * l[i - 1].dw;
                }
            }
            let half: f64 = l[..4].iter().map(|x| x.dw).sum();
            let all: f64 = l.iter().map(|x| x.dw).sum();
            let b = half - 0.5 * all;
            s_b += b * b;
        }
        let m = (n * 8) as f64;
        // 5 standard errors of each estimate (Gaussian fourth moments).
        let tol = |var: f64, count: f64| 5.0 * var * (2.0 / count).sqrt();
        assert!((s_w / m).abs() < 5.0 * (h / m).sqrt());
        assert!((s_ww / m - h).abs() < tol(h, m), "var W {}", s_ww / m);
        assert!(
            (s_hh / m - h / 12.0).abs() < tol(h / 12.0, m),
            "var H {}",
            s_hh / m
        );
        assert!(
            (s_wh / m).abs() < 5.0 * (h * h / 12.0 / m).sqrt(),
            "cov W H"
        );
        let lags = (n * 7) as f64;
        assert!(
            (s_lag / lags).abs() < 5.0 * h / lags.sqrt(),
            "lag covariance"
        );
        let bv = s_b / n as f64;
        assert!(
            (bv - len / 4.0).abs() < tol(len / 4.0, n as f64),
            "bridge var {bv}"
        );
    }

    #[test]
    fn draws_depend_only_on_seed_path_and_segment() {
        let a = leaves(9, 4, 3, 1.0, 5);
        assert_eq!(a, leaves(9, 4, 3, 1.0, 5));
        assert_ne!(a, leaves(9, 5, 3, 1.0, 5));
        assert_ne!(a, leaves(9, 4, 4, 1.0, 5));
        assert_ne!(a, leaves(10, 4, 3, 1.0, 5));
    }

    #[test]
    fn refiner_nodes_are_the_trees_deeper_leaves() {
        // Below leaf j of a depth-3 tree, level l of the refiner is the depth
        // 3 + l tree's leaves 2^l j .. 2^l (j + 1), in any query order.
        let (len, depth) = (2e-9, 3);
        let coarse = leaves(5, 9, 1, len, depth);
        let fine = leaves(5, 9, 1, len, depth + 4);
        for (j, leaf) in coarse.iter().enumerate() {
            let mut r = Refiner::below_leaf(5, 9, 1, len / 8.0, depth, j as u64, *leaf);
            for &(l, i) in &[(4u32, 15u64), (1, 0), (4, 3), (2, 1), (3, 7), (4, 0)] {
                let n = r.node(l, i);
                let f = fine[(j << 4) + (i << (4 - l)) as usize..][..1 << (4 - l)].to_vec();
                let w: f64 = f.iter().map(|x| x.dw).sum();
                assert!((n.dw - w).abs() < 1e-15 * len.sqrt(), "{l} {i}");
                if l == 4 {
                    assert_eq!(n, f[0]);
                }
            }
        }
    }

    #[test]
    fn refiner_below_a_stream_step_has_the_bridge_law() {
        // W = 1 over the step: the midpoint W(h/2) has mean 1/2 and variance
        // h/4; the halves' areas are N(0, h/24) each.
        let (h, n) = (1.0, 40_000);
        let (mut s1, mut s2, mut sa) = (0.0, 0.0, 0.0);
        for p in 0..n {
            let mut r = Refiner::below_step(2, p, 0, 7, h, 1.0, None);
            let w = r.node(1, 0).dw;
            s1 += w;
            s2 += (w - 0.5) * (w - 0.5);
            sa += r.node(1, 1).area.powi(2);
            assert!((r.node(1, 0).dw + r.node(1, 1).dw - 1.0).abs() < 1e-15);
        }
        let m = n as f64;
        assert!((s1 / m - 0.5).abs() < 5.0 * (0.25 / m).sqrt());
        assert!((s2 / m - 0.25).abs() < 5.0 * 0.25 * (2.0 / m).sqrt());
        assert!((sa / m - h / 24.0).abs() < 5.0 * (h / 24.0) * (2.0 / m).sqrt());
    }

    #[test]
    fn a_paired_step_refines_as_its_halves_do() {
        // Level 1 is the halves; below, node (l, i) is half i >> (l - 1)'s
        // node (l - 1, rest): bit for bit, with and without drawn areas.
        let h = 2e-10;
        for area in [0.3, f64::NAN] {
            let halves = [
                Increment {
                    dw: 0.7e-5,
                    area: area * 1e-5,
                },
                Increment {
                    dw: -0.2e-5,
                    area: -area * 2e-5,
                },
            ];
            let mut pair = Refiner::below_pair(3, 9, 1, 10, h, halves);
            for l in 1..6u32 {
                for i in 0..(1u64 << l) {
                    let (j, rest) = (i >> (l - 1), i & ((1 << (l - 1)) - 1));
                    let hj = halves[j as usize];
                    let a = (!hj.area.is_nan()).then_some(hj.area);
                    let mut half = Refiner::below_step(3, 9, 1, 10 + j, h / 2.0, hj.dw, a);
                    assert_eq!(pair.node(l, i), half.node(l - 1, rest), "({l}, {i})");
                }
            }
            let r = pair.root();
            assert_eq!(r.dw, halves[0].dw + halves[1].dw);
        }
    }
}
