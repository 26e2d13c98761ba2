//! Stochastic Heun (predictor-corrector trapezoid). The noise enters only v and
//! depends only on a, so Ito and Stratonovich coincide. Strong order 1 for this
//! additive noise, weak order 1 as declared (we claim no more than we test),
//! deterministic order 2.

use super::{Scheme, State, coulomb};
use crate::models::{SecondOrder, loading::Linear};

#[derive(Debug, Clone, Copy, Default)]
pub struct Heun;

impl Scheme for Heun {
    const NAME: &'static str = "heun";
    const STRONG_ORDER: f64 = 1.0;
    const WEAK_ORDER: f64 = 1.0;
    const DETERMINISTIC_ORDER: f64 = 2.0;
    const STAGES: usize = 2;

    #[inline(always)]
    fn step<M: SecondOrder>(model: &M, s: State, t: f64, h: f64, dw: f64, load: Linear) -> State {
        let f0 = model.forces(s.a, s.v, load.at(t));
        let pred = State {
            a: s.a + s.v * h,
            v: coulomb(s.v + f0.accel * h + f0.noise * dw, f0.friction * h),
        };
        // A predictor at or below the absorbing radius is outside the model's
        // domain (1/a terms); the step ends the path there instead.
        if pred.a <= model.collapse_radius() {
            return pred;
        }
        let f1 = model.forces(pred.a, pred.v, load.at(t + h));
        State {
            a: s.a + 0.5 * (s.v + pred.v) * h,
            v: coulomb(
                s.v + 0.5 * (f0.accel + f1.accel) * h + 0.5 * (f0.noise + f1.noise) * dw,
                0.5 * (f0.friction + f1.friction) * h,
            ),
        }
    }
}
