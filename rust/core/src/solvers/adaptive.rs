//! Adaptive steps per path that keep the Brownian path. A base step of the
//! grid is tried whole; where its embedded error estimate is too large it is
//! halved, and the halves' increments come from the Brownian bridge below the
//! step (`brownian::tree::Refiner`), so a rejected step is retried on the same
//! path: no bias from rejection (Gaines and Lyons 1997; Rackauckas and Nie
//! 2017 keep the same rule with a stack of future increments). Steps stay
//! dyadic parts of the base step, so they land on output times and loading
//! breakpoints exactly, and after an accepted step the next one doubles
//! (while aligned) when the error leaves room.
//!
//! A step that ends at or below the collapse radius (or that a stepper
//! marks as crossing an event, by an infinite error) counts as rejected down
//! to `locate_level`, which may lie below `dt_min`: events are located on
//! the same Brownian path, not stepped over.

use super::{Scheme, Stages, State, Step};
use crate::brownian::tree::{Increment, Refiner};
use crate::lanes::Real;
use crate::models::{Model, SecondOrder, loading::Linear};

/// Error per step growth: the local error of the embedded pair scales at
/// least like h^1.5 (noise-driven terms), so doubling multiplies it by 2^1.5.
const GROWTH: f64 = 2.828_427_124_746_190_3;
/// Grow only while the predicted error stays below this (a safety margin).
const GROW_BELOW: f64 = 0.7;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance on a and v.
    pub rtol: f64,
    /// Absolute tolerance on a (m).
    pub atol: f64,
    /// Velocity errors count as the displacement they make over tau (s), so
    /// atol / tau is the absolute tolerance on v (m/s). tau is the base step.
    pub tau: f64,
    /// Finest level: steps never go below base / 2^max_level for accuracy.
    pub max_level: u32,
    /// Finest level for a step that leaves the domain or crosses an event
    /// (infinite error), >= max_level: events are located below dt_min.
    pub locate_level: u32,
}

/// Steps of a path or a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    pub accepted: u64,
    pub rejected: u64,
    /// Accepted at the finest level with the error still above tolerance.
    pub at_min: u64,
}

impl Tolerance {
    /// The weighted local error of a step from `s0` whose embedded pair is
    /// (hi, lo); at most 1 accepts. A step that leaves the domain (a <= a_min)
    /// or is not finite has infinite error.
    #[inline]
    pub fn error(&self, s0: State, hi: State, lo: State, a_min: f64) -> f64 {
        if !(hi.a > a_min && hi.v.is_finite()) {
            return f64::INFINITY;
        }
        // (A shell thinned to nothing is caught by the caller's check.)
        self.weighted(s0, hi, lo)
    }

    /// |hi - lo| over atol + rtol |a| for a and atol / tau + rtol |v| for v,
    /// the larger of the two; per lane for a lane group.
    #[inline(always)]
    pub fn weighted<R: Real>(&self, s0: State<R>, hi: State<R>, lo: State<R>) -> R {
        let (rtol, atol) = (R::splat(self.rtol), R::splat(self.atol));
        let scale_a = atol + rtol * s0.a.abs().max(hi.a.abs());
        let scale_v = R::splat(self.atol / self.tau) + rtol * s0.v.abs().max(hi.v.abs());
        ((hi.a - lo.a).abs() / scale_a).max((hi.v - lo.v).abs() / scale_v)
    }
}

/// The Brownian path below a base step at any dyadic part of it: one
/// Wiener component's `Refiner`, or one per component of a model with
/// several (each keyed by its own seed, so they stay independent).
pub trait Bridge {
    /// The increments of a part: `Increment` per component.
    type Node: Copy;
    /// Part `index` of the 2^level equal parts of the base step.
    fn node(&mut self, level: u32, index: u64) -> Self::Node;
}

impl Bridge for Refiner {
    type Node = Increment;
    #[inline]
    fn node(&mut self, level: u32, index: u64) -> Increment {
        Refiner::node(self, level, index)
    }
}

impl<const N: usize> Bridge for [Refiner; N] {
    type Node = [Increment; N];
    #[inline]
    fn node(&mut self, level: u32, index: u64) -> [Increment; N] {
        std::array::from_fn(|c| self[c].node(level, index))
    }
}

/// Delta Z = int (W_r - W_t) dr (s^1.5) of a part of length h (s).
#[inline(always)]
pub fn space_time(n: Increment, h: f64) -> f64 {
    h * (n.area + 0.5 * n.dw)
}

/// What a stepper does with adaptive steps: try a step from its current
/// state (kept pending), then take or drop it. `N` is its bridge's node.
pub trait Stepper<N = Increment> {
    /// Try the step [t, t + h] with the Brownian increments and areas `n` of
    /// [t, t + h]; return its weighted error (infinite outside the domain).
    fn attempt(&mut self, t: f64, h: f64, n: N) -> f64;
    /// Take the pending step; false ends the path (collapse, or a state that
    /// is not finite).
    fn accept(&mut self, t: f64, h: f64) -> bool;
}

/// Integrate over the base step [t, t + base] (s), starting with steps of
/// base / 2^level, on the Brownian path below the step held by `bridge`.
/// Returns false if the stepper ended the path.
#[allow(clippy::too_many_arguments)]
pub fn walk<B: Bridge>(
    stepper: &mut impl Stepper<B::Node>,
    t: f64,
    base: f64,
    tol: &Tolerance,
    bridge: &mut B,
    level: u32,
    counts: &mut Counts,
) -> bool {
    let (mut l, mut i) = (level.min(tol.max_level), 0u64);
    loop {
        let h = base / (1u64 << l) as f64;
        let ts = t + i as f64 * h;
        let e = stepper.attempt(ts, h, bridge.node(l, i));
        let deepest = if e.is_infinite() {
            tol.locate_level.max(tol.max_level)
        } else {
            tol.max_level
        };
        if e > 1.0 && l < deepest {
            counts.rejected += 1;
            l += 1;
            i *= 2;
            continue;
        }
        counts.accepted += 1;
        if e > 1.0 {
            counts.at_min += 1;
        }
        if !stepper.accept(ts, h) {
            return false;
        }
        i += 1;
        if i == 1u64 << l {
            return true;
        }
        // Below dt_min only to locate an event: back up as soon as aligned.
        while l > tol.max_level && i % 2 == 0 {
            l -= 1;
            i /= 2;
        }
        let mut grown = e * GROWTH;
        while l > 0 && i % 2 == 0 && grown < GROW_BELOW {
            l -= 1;
            i /= 2;
            grown *= GROWTH;
        }
    }
}

/// The embedded solution of a step whose scheme has none (Euler, the
/// drift-implicit step), into `ws.lo`: the same step from `s` with its
/// start and end rates averaged. To leading order hi - lo is
/// h/2 (a(X1) - a(X0)) + (b(X1) - b(X0)) dW / 2, the local error of an
/// Euler-type step (the embedding Rackauckas and Nie 2017 use for
/// Euler-Maruyama). A scheme with its own embedded pair keeps it. Needs
/// `ws.rates[0]` at `s`, as every one-stage scheme leaves it.
#[inline]
pub fn embed<S: Scheme<M>, M: Model>(
    model: &M,
    s: &M::State,
    ws: &mut Stages<M>,
    k: Step<M::Dw, f64>,
) {
    if S::EMBEDDED {
        return;
    }
    let [r0, r1, _] = &mut ws.rates;
    let p1 = k.p1();
    model.rates(&ws.hi, k.t + k.h, p1, r1);
    let trapezoid = [(0.5, &*r0), (0.5, &*r1)];
    model.combine(s, &trapezoid, k.t, k.h, k.dw, p1, &mut ws.lo);
}

/// Where a base step of a `SecondOrder` model ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    pub state: State,
    /// The collapse time (s), linear in a within the last step, if the path
    /// reached the collapse radius.
    pub collapse: Option<f64>,
}

struct Pair<'m, S, M> {
    model: &'m M,
    load: Linear,
    tol: &'m Tolerance,
    state: State,
    pending: State,
    collapse: Option<f64>,
    scheme: std::marker::PhantomData<S>,
}

impl<S: Scheme<M>, M: SecondOrder> Stepper for Pair<'_, S, M> {
    fn attempt(&mut self, t: f64, h: f64, n: Increment) -> f64 {
        let dz = space_time(n, h);
        let (hi, lo) = S::step_pair(self.model, self.state, t, h, n.dw, dz, self.load);
        self.pending = hi;
        self.tol
            .error(self.state, hi, lo, self.model.collapse_radius())
    }

    fn accept(&mut self, t: f64, h: f64) -> bool {
        let (s, new, a_min) = (self.state, self.pending, self.model.collapse_radius());
        self.state = new;
        if new.a <= a_min {
            let frac = ((s.a - a_min) / (s.a - new.a)).clamp(0.0, 1.0);
            self.collapse = Some(t + frac * h);
            return false;
        }
        new.a.is_finite() && new.v.is_finite()
    }
}

/// `walk` for a scheme on a `SecondOrder` model from state `s` with the
/// loading piece `load` over the base step.
#[allow(clippy::too_many_arguments)]
pub fn advance<S: Scheme<M>, M: SecondOrder>(
    model: &M,
    s: State,
    t: f64,
    base: f64,
    load: Linear,
    tol: &Tolerance,
    refiner: &mut Refiner,
    level: u32,
    counts: &mut Counts,
) -> Outcome {
    let mut pair = Pair::<S, M> {
        model,
        load,
        tol,
        state: s,
        pending: s,
        collapse: None,
        scheme: std::marker::PhantomData,
    };
    walk(&mut pair, t, base, tol, refiner, level, counts);
    Outcome {
        state: pair.state,
        collapse: pair.collapse,
    }
}
