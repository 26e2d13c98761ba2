//! The coupled sampler of one MLMC level: every path at the level's step
//! and, from level 1 on, at twice that step on the same Brownian path (the
//! coarse plan sums the fine increments), with the sums over paths of
//! P_l and Y_l = P_l - P_{l-1} and of their squares, per cell.
//!
//! Both sides are the model's own single-level samplers, so collapse, dry
//! friction and event location act on each level exactly as in a plain run.

use super::super::LEAF;
use super::super::monitor::Control;
use super::super::sampler::{Capture, Layout, Recorder, Sampler};
use crate::error::{Error, Result};

/// Paths per block: a level's samples are added and summed in whole blocks
/// at fixed path offsets, so the sums depend on the seed alone.
pub const BLOCK: u64 = 4 * LEAF;

/// Sums kept per cell, with p = P_l - shift and q = P_{l-1} - shift:
/// p, p^2, y, y^2, z, z^2, y z for y = p - q and z = p^2 - q^2 (at level 0
/// y = p, z = p^2), and y^3, y^4 for the kurtosis of Y_l. The shift (a
/// pilot mean) keeps the squares well conditioned.
pub const SUMS: usize = 9;
const P: usize = 0;
const P2: usize = 1;
const Y: usize = 2;
const Y2: usize = 3;
const Z: usize = 4;
const Z2: usize = 5;
const YZ: usize = 6;
const Y3: usize = 7;
const Y4: usize = 8;

/// One level's sums over paths [0, n).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LevelSums {
    pub n: u64,
    pub s: Vec<[f64; SUMS]>,
    /// Per cell the paths where it is undefined on both sides (a flow work
    /// window longer than its time): 0 or every path, else the block fails.
    pub undefined: Vec<u64>,
}

/// Sample mean and variance (n - 1) from a sum and a sum of squares.
fn mean_var(n: u64, sum: f64, sq: f64) -> (f64, f64) {
    let nf = n as f64;
    let m = sum / nf;
    let v = if n > 1 {
        ((sq - sum * m) / (nf - 1.0)).max(0.0)
    } else {
        0.0
    };
    (m, v)
}

impl LevelSums {
    pub fn new(cells: usize) -> Self {
        LevelSums {
            n: 0,
            s: vec![[0.0; SUMS]; cells],
            undefined: vec![0; cells],
        }
    }

    /// Append the sums of the next paths (merged in path order).
    pub fn add(&mut self, o: &LevelSums) {
        self.n += o.n;
        for (a, b) in self.undefined.iter_mut().zip(&o.undefined) {
            *a += b;
        }
        for (a, b) in self.s.iter_mut().zip(&o.s) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }

    /// Whether cell c is undefined (NaN moments, as a plain run's n = 0).
    pub fn is_undefined(&self, c: usize) -> bool {
        self.undefined[c] > 0
    }

    fn mv(&self, c: usize, sum: usize, sq: usize) -> (f64, f64) {
        if self.is_undefined(c) {
            return (f64::NAN, f64::NAN);
        }
        mean_var(self.n, self.s[c][sum], self.s[c][sq])
    }

    /// Mean and variance of P_l - shift in cell c.
    pub fn p(&self, c: usize) -> (f64, f64) {
        self.mv(c, P, P2)
    }

    /// Mean and variance of Y_l (the first-moment correction).
    pub fn y(&self, c: usize) -> (f64, f64) {
        self.mv(c, Y, Y2)
    }

    /// Mean and variance of the second-moment correction z.
    pub fn z(&self, c: usize) -> (f64, f64) {
        self.mv(c, Z, Z2)
    }

    /// The kurtosis E(y - E y)^4 / Var(y)^2 of Y_l in cell c (NaN without
    /// spread). Giles (2015, sec. 3.3): a large one means a few rare paths
    /// carry Var Y_l, and its estimate from N_l samples is unreliable.
    pub fn kurt_y(&self, c: usize) -> f64 {
        let s = &self.s[c];
        if self.is_undefined(c) || self.n < 2 {
            return f64::NAN;
        }
        let nf = self.n as f64;
        let (m1, m2, m3, m4) = (s[Y] / nf, s[Y2] / nf, s[Y3] / nf, s[Y4] / nf);
        let var = m2 - m1 * m1;
        let c4 = m4 - 4.0 * m1 * m3 + 6.0 * m1 * m1 * m2 - 3.0 * m1 * m1 * m1 * m1;
        if var > 0.0 {
            c4 / (var * var)
        } else {
            f64::NAN
        }
    }

    /// Sample covariance of y and z.
    pub fn cov_yz(&self, c: usize) -> f64 {
        let s = &self.s[c];
        let nf = self.n as f64;
        if self.is_undefined(c) {
            f64::NAN
        } else if self.n > 1 {
            (s[YZ] - s[Y] * s[Z] / nf) / (nf - 1.0)
        } else {
            0.0
        }
    }
}

/// Cells MLMC estimates: the layout's value cells, then per (event, output
/// k) the indicator that the path reached the event by times[k].
pub fn cells(layout: &Layout) -> usize {
    layout.value_cells() + layout.events.len() * layout.times.len()
}

/// The two samplers of a level (no coarse one at level 0) and the shift of
/// each cell.
pub struct Coupled<'a> {
    pub fine: &'a dyn Sampler,
    pub coarse: Option<&'a dyn Sampler>,
    pub shift: &'a [f64],
}

impl Coupled<'_> {
    /// The sums over paths [first, first + count), leaf by leaf in path order.
    pub fn block(&self, first: u64, count: u64, control: &Control) -> Result<LevelSums> {
        let layout = self.fine.layout();
        let mut sums = LevelSums::new(cells(layout));
        let mut leaf = first;
        while leaf < first + count {
            let n = LEAF.min(first + count - leaf);
            let f = capture(self.fine, leaf, n, control)?;
            let c = self
                .coarse
                .map(|c| capture(c, leaf, n, control))
                .transpose()?;
            for i in 0..n as usize {
                self.push(&mut sums, layout, &f, c.as_ref(), i, leaf)?;
            }
            sums.n += n;
            leaf += n;
        }
        // A cell undefined on some paths only: their mean would be conditional.
        if let Some(c) = (0..layout.value_cells()).find(|&c| {
            let u = sums.undefined[c];
            u > 0 && u < count
        }) {
            return Err(missing(layout, c, first));
        }
        Ok(sums)
    }

    fn push(
        &self,
        sums: &mut LevelSums,
        layout: &Layout,
        f: &Capture,
        c: Option<&Capture>,
        i: usize,
        leaf: u64,
    ) -> Result<()> {
        let vc = layout.value_cells();
        for cell in 0..vc {
            let at = i * vc + cell;
            let q = c.map(|c| c.values[at]);
            let (pf, pc) = (f.values[at], q.unwrap_or(0.0));
            if pf.is_nan() && q.is_none_or(f64::is_nan) {
                sums.undefined[cell] += 1;
                continue;
            }
            if pf.is_nan() || pc.is_nan() {
                return Err(missing(layout, cell, leaf + i as u64));
            }
            let s = self.shift[cell];
            accumulate(&mut sums.s[cell], pf - s, q.map(|_| pc - s));
        }
        let (ne, nt) = (layout.events.len(), layout.times.len());
        for e in 0..ne {
            let hf = f.hits[i * ne + e];
            let hc = c.map(|c| c.hits[i * ne + e]);
            for (k, &tk) in layout.times.iter().enumerate() {
                // NaN (never reached) compares false.
                let ind = |h: f64| f64::from(u8::from(h <= tk));
                accumulate(&mut sums.s[vc + e * nt + k], ind(hf), hc.map(ind));
            }
        }
        Ok(())
    }
}

#[inline]
fn accumulate(s: &mut [f64; SUMS], p: f64, q: Option<f64>) {
    let (y, z) = match q {
        Some(q) => (p - q, p * p - q * q),
        None => (p, p * p),
    };
    s[P] += p;
    s[P2] += p * p;
    s[Y] += y;
    s[Y2] += y * y;
    s[Z] += z;
    s[Z2] += z * z;
    s[YZ] += y * z;
    let y2 = y * y;
    s[Y3] += y2 * y;
    s[Y4] += y2 * y2;
}

/// Paths [first, first + count) of `s`, kept path by path.
fn capture(s: &dyn Sampler, first: u64, count: u64, control: &Control) -> Result<Capture> {
    let layout = s.layout();
    let mut cap = Capture::new(layout, first, count);
    let mut rec = Recorder::capture(layout, control, &mut cap);
    s.simulate(first, count, &mut rec)?;
    Ok(cap)
}

fn missing(layout: &Layout, cell: usize, path: u64) -> Error {
    let nv = layout.vars.len();
    Error::invalid(
        "ensemble.estimator",
        "\"mlmc\"",
        format!(
            "a path from {path} on recorded no {} at t = {:e} s where others did: MLMC needs \
             every path's value in every cell (a dropped path makes the mean conditional on \
             survival)",
            layout.vars[cell % nv],
            layout.times[cell / nv]
        ),
    )
}
