//! The schemes, written once against [`Model`]: each says which stages it
//! evaluates, where and with which weights; the model's `combine` and
//! `implicit` do the arithmetic of its components. Dry friction (the pore's
//! yield term Y sgn(-v)) is treated implicitly in every combination, as in
//! Moreau's time stepping: a pore below the threshold never moves and a
//! stopping pore stops exactly, with no chattering.

pub mod adaptive;
mod euler;
mod heun;
mod implicit;
mod method;
mod platen;

pub use euler::Euler;
pub use heun::Heun;
pub use implicit::Implicit;
pub use method::Method;
pub use platen::Platen15;

use crate::lanes::Real;
pub use crate::models::State;
use crate::models::{Model, loading::Linear};

/// What a plan reads off a scheme.
pub trait SchemeInfo: Copy + Send + Sync + 'static {
    const NAME: &'static str;
    /// Strong order for additive noise.
    const STRONG_ORDER: f64;
    const WEAK_ORDER: f64;
    /// The stochastic integral it converges to: "ito" or "stratonovich"
    /// (the same for the pore: g depends on a only and a carries no noise).
    const CALCULUS: &'static str;
    /// Order on deterministic (noise-free) problems.
    const DETERMINISTIC_ORDER: f64;
    /// Drift evaluations per step.
    const STAGES: usize;
    /// Whether the step uses the space-time integral Delta Z.
    const NEEDS_AREA: bool = false;
    /// Whether the step leaves an embedded lower-order solution in
    /// `Stages::lo` (its difference from `hi` estimates the local error).
    const EMBEDDED: bool = false;
}

/// One step to take: from time t (s) over h (s) with the Wiener increments
/// dw (s^0.5) and the space-time integral dz = int_t^(t+h) (W_r - W_t) dr
/// (s^1.5; schemes that do not need it ignore it), under the load piece
/// `load`.
#[derive(Debug, Clone, Copy)]
pub struct Step<D, R> {
    pub t: f64,
    pub h: f64,
    pub dw: D,
    pub dz: R,
    pub load: Linear,
}

impl<D, R: Real> Step<D, R> {
    /// The load at the step's start and end (Pa).
    #[inline(always)]
    pub fn p0(&self) -> R {
        R::splat(self.load.at(self.t))
    }

    #[inline(always)]
    pub fn p1(&self) -> R {
        R::splat(self.load.at(self.t + self.h))
    }
}

/// A scheme's unit type and what the plan reads off it.
macro_rules! scheme_info {
    ($(#[$doc:meta])* $name:ident: $text:literal, strong $s:expr, weak $w:expr,
     $calc:literal, deterministic $d:expr, stages $n:expr $(, $flag:ident)*) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, Default)]
        pub struct $name;

        impl $crate::solvers::SchemeInfo for $name {
            const NAME: &'static str = $text;
            const STRONG_ORDER: f64 = $s;
            const WEAK_ORDER: f64 = $w;
            const CALCULUS: &'static str = $calc;
            const DETERMINISTIC_ORDER: f64 = $d;
            const STAGES: usize = $n;
            $(const $flag: bool = true;)*
        }
    };
}
pub(crate) use scheme_info;

/// A model's buffers for one step: up to three stage rates, the step's
/// result `hi` and, for embedded schemes, the lower-order `lo`.
pub struct Stages<M: Model<R>, R: Real = f64> {
    pub rates: [M::Rates; 3],
    pub hi: M::State,
    pub lo: M::State,
}

impl<M: Model<R>, R: Real> Stages<M, R> {
    #[inline(always)]
    pub fn new(model: &M) -> Self {
        Stages {
            rates: std::array::from_fn(|_| model.blank_rates()),
            hi: model.blank_state(),
            lo: model.blank_state(),
        }
    }
}

pub trait Scheme<M: Model<R>, R: Real = f64>: SchemeInfo {
    /// Take step `k` from s into `ws.hi` (and, embedded, `ws.lo`).
    fn step_into(model: &M, s: &M::State, ws: &mut Stages<M, R>, k: Step<M::Dw, R>);

    /// The step and its embedded solution (the step twice without one).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn step_pair(
        model: &M,
        s: M::State,
        t: f64,
        h: f64,
        dw: M::Dw,
        dz: R,
        load: Linear,
    ) -> (M::State, M::State) {
        let mut ws = Stages::new(model);
        let k = Step { t, h, dw, dz, load };
        Self::step_into(model, &s, &mut ws, k);
        if Self::EMBEDDED {
            (ws.hi, ws.lo)
        } else {
            (ws.hi.clone(), ws.hi)
        }
    }

    /// The step without Delta Z: at its conditional mean h dw / 2 (a weakly
    /// consistent, strong order 1 use where a scheme needs it).
    #[inline(always)]
    fn step(model: &M, s: M::State, t: f64, h: f64, dw: R, load: Linear) -> M::State
    where
        M: Model<R, Dw = R>,
    {
        Self::step_pair(model, s, t, h, dw, dw * R::splat(0.5 * h), load).0
    }
}
