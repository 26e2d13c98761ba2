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
    /// Advance s from time t over h (s) with Brownian increment dw (s^0.5)
    /// and Delta Z = dz = int_t^(t+h) (W_r - W_t) dr (s^1.5; schemes that do
    /// not need it ignore it), under the load piece `load`, into `ws.hi`.
    #[allow(clippy::too_many_arguments)]
    fn step_into(
        model: &M,
        s: &M::State,
        ws: &mut Stages<M, R>,
        t: f64,
        h: f64,
        dw: M::Dw,
        dz: R,
        load: Linear,
    );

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
        Self::step_into(model, &s, &mut ws, t, h, dw, dz, load);
        if Self::EMBEDDED {
            (ws.hi, ws.lo)
        } else {
            (ws.hi.clone(), ws.hi)
        }
    }

    /// The step given the space-time integral too.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn step_area(
        model: &M,
        s: M::State,
        t: f64,
        h: f64,
        dw: M::Dw,
        dz: R,
        load: Linear,
    ) -> M::State {
        let mut ws = Stages::new(model);
        Self::step_into(model, &s, &mut ws, t, h, dw, dz, load);
        ws.hi
    }

    /// The step without Delta Z: at its conditional mean h dw / 2 (a weakly
    /// consistent, strong order 1 use where a scheme needs it).
    #[inline(always)]
    fn step(model: &M, s: M::State, t: f64, h: f64, dw: R, load: Linear) -> M::State
    where
        M: Model<R, Dw = R>,
    {
        Self::step_area(model, s, t, h, dw, dw * R::splat(0.5 * h), load)
    }
}
