//! Fixed-step schemes for `SecondOrder` models. Dry friction (the yield term
//! Y sgn(-v)) is treated implicitly, as in Moreau's time stepping: the friction
//! impulse over a step is whatever keeps v at 0 if it can, so a pore below the
//! threshold never moves and a stopping pore stops exactly, with no chattering.

mod euler;
mod heun;

pub use euler::Euler;
pub use heun::Heun;

use crate::models::{SecondOrder, loading::Linear};

/// One path's state: pore radius a (m) and velocity v (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    pub a: f64,
    pub v: f64,
}

pub trait Scheme: Copy + Send + Sync + 'static {
    const NAME: &'static str;
    /// Strong order for additive noise.
    const STRONG_ORDER: f64;
    const WEAK_ORDER: f64;
    /// Order on deterministic (noise-free) problems.
    const DETERMINISTIC_ORDER: f64;
    /// Drift evaluations per step.
    const STAGES: usize;

    /// Advance from time t over h (s) with Brownian increment dw (s^0.5);
    /// the pressure on the step is `load`.
    fn step<M: SecondOrder>(model: &M, s: State, t: f64, h: f64, dw: f64, load: Linear) -> State;
}

/// The velocity after a step whose friction-free update is `w` (m/s), given a
/// friction impulse capacity `cap` >= 0 (m/s): friction opposes the resulting
/// motion and cannot reverse it.
#[inline(always)]
pub fn coulomb(w: f64, cap: f64) -> f64 {
    if w > cap {
        w - cap
    } else if w < -cap {
        w + cap
    } else {
        0.0
    }
}
