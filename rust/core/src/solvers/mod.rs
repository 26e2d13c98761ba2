//! Fixed-step schemes for `SecondOrder` models. Dry friction (the yield term
//! Y sgn(-v)) is treated implicitly, as in Moreau's time stepping: the friction
//! impulse over a step is whatever keeps v at 0 if it can, so a pore below the
//! threshold never moves and a stopping pore stops exactly, with no chattering.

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
use crate::models::{Forces, SecondOrder, loading::Linear};

/// State of one path (`f64`) or of a lane group: pore radius a (m) and
/// velocity v (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<R = f64> {
    pub a: R,
    pub v: R,
}

pub trait Scheme: Copy + Send + Sync + 'static {
    const NAME: &'static str;
    /// Strong order for additive noise.
    const STRONG_ORDER: f64;
    const WEAK_ORDER: f64;
    /// The stochastic integral it converges to: "ito" or "stratonovich"
    /// (the same here: g depends on a only and a carries no noise).
    const CALCULUS: &'static str;
    /// Order on deterministic (noise-free) problems.
    const DETERMINISTIC_ORDER: f64;
    /// Drift evaluations per step.
    const STAGES: usize;
    /// Whether the step uses the space-time integral Delta Z.
    const NEEDS_AREA: bool = false;

    /// Advance from time t over h (s) with Brownian increment dw (s^0.5);
    /// the pressure on the step is `load`. The velocity update goes through
    /// `Real::coulomb`: given the friction-free update w (m/s) and the friction
    /// impulse capacity (m/s), friction opposes the resulting motion and cannot
    /// reverse it.
    fn step<M: SecondOrder, R: Real>(
        model: &M,
        s: State<R>,
        t: f64,
        h: f64,
        dw: R,
        load: Linear,
    ) -> State<R>;

    /// The step and an embedded lower-order solution from the same stages
    /// (their difference estimates the local error); schemes without one
    /// return the step twice.
    #[inline(always)]
    fn step_pair<M: SecondOrder, R: Real>(
        model: &M,
        s: State<R>,
        t: f64,
        h: f64,
        dw: R,
        dz: R,
        load: Linear,
    ) -> (State<R>, State<R>) {
        let x = Self::step_area(model, s, t, h, dw, dz, load);
        (x, x)
    }

    /// The step given also Delta Z = int_t^(t+h) (W_r - W_t) dr (s^1.5); the
    /// schemes that do not need it ignore it.
    #[inline(always)]
    fn step_area<M: SecondOrder, R: Real>(
        model: &M,
        s: State<R>,
        t: f64,
        h: f64,
        dw: R,
        _dz: R,
        load: Linear,
    ) -> State<R> {
        Self::step(model, s, t, h, dw, load)
    }
}

/// One explicit stage: a moves with the old v, v takes the friction-free
/// update (the damping at the old v too) and then the implicit Coulomb
/// projection with capacity friction * h.
#[inline(always)]
pub(crate) fn explicit_stage<R: Real>(s: State<R>, f: &Forces<R>, h: R, dw: R) -> State<R> {
    State {
        a: s.a + s.v * h,
        v: (s.v + f.drift(s.v) * h + f.noise * dw).coulomb(f.friction * h),
    }
}
