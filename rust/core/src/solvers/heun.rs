//! Stochastic Heun (predictor-corrector trapezoid). The noise enters only v and
//! depends only on a, so Ito and Stratonovich coincide. Strong order 1 for this
//! additive noise, weak order 1 as declared (we claim no more than we test),
//! deterministic order 2.

use super::{Scheme, State, explicit_stage};
use crate::lanes::Real;
use crate::models::{SecondOrder, loading::Linear};

#[derive(Debug, Clone, Copy, Default)]
pub struct Heun;

impl Scheme for Heun {
    const NAME: &'static str = "heun";
    const STRONG_ORDER: f64 = 1.0;
    /// The stochastic trapezoidal rule is weak order 2 when the noise enters
    /// v only with a gain free of v (Kloeden and Platen 1992, sec. 15.1); the
    /// plan lowers it under dry friction.
    const WEAK_ORDER: f64 = 2.0;
    const CALCULUS: &'static str = "stratonovich";
    const DETERMINISTIC_ORDER: f64 = 2.0;
    const STAGES: usize = 2;

    #[inline(always)]
    fn step<M: SecondOrder, R: Real>(
        model: &M,
        s: State<R>,
        t: f64,
        h: f64,
        dw: R,
        load: Linear,
    ) -> State<R> {
        Self::step_pair(model, s, t, h, dw, dw, load).0
    }

    /// The corrector, and the Euler predictor as the embedded solution.
    #[inline(always)]
    fn step_pair<M: SecondOrder, R: Real>(
        model: &M,
        s: State<R>,
        t: f64,
        h: f64,
        dw: R,
        _dz: R,
        load: Linear,
    ) -> (State<R>, State<R>) {
        let (hr, half) = (R::splat(h), R::splat(0.5));
        let f0 = model.forces(s.a, s.v, R::splat(load.at(t)));
        let pred = explicit_stage(s, &f0, hr, dw);
        let f1 = model.forces(pred.a, pred.v, R::splat(load.at(t + h)));
        let corr = State {
            a: s.a + half * (s.v + pred.v) * hr,
            v: (s.v
                + half * (f0.drift(s.v) + f1.drift(pred.v)) * hr
                + half * (f0.noise + f1.noise) * dw)
                .coulomb(half * (f0.friction + f1.friction) * hr),
        };
        // A predictor at or below the absorbing radius is outside the model's
        // domain (1/a terms; its forces may be NaN): the step ends the path
        // there instead, lane by lane.
        let amin = R::splat(model.collapse_radius());
        (
            State {
                a: pred.a.select_le(amin, pred.a, corr.a),
                v: pred.a.select_le(amin, pred.v, corr.v),
            },
            pred,
        )
    }
}
