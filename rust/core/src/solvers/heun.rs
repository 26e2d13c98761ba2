//! Stochastic Heun (predictor-corrector trapezoid). The pore's noise enters
//! only v and depends only on a, so Ito and Stratonovich coincide. Strong
//! order 1 for this additive noise, weak order 1 as declared (we claim no
//! more than we test), deterministic order 2.

use super::{Scheme, Stages, Step, scheme_info};
use crate::lanes::Real;
use crate::models::Model;

scheme_info!(
    /// The stochastic trapezoidal rule is weak order 2 when the noise enters
    /// v only with a gain free of v (Kloeden and Platen 1992, sec. 15.1); the
    /// plan lowers it under dry friction.
    Heun: "heun", strong 1.0, weak 2.0, "stratonovich", deterministic 2.0, stages 2, EMBEDDED
);

impl<M: Model<R>, R: Real> Scheme<M, R> for Heun {
    /// The corrector, and the Euler predictor as the embedded solution.
    #[inline(always)]
    fn step_into(model: &M, s: &M::State, ws: &mut Stages<M, R>, k: Step<M::Dw, R>) {
        let [r0, r1, _] = &mut ws.rates;
        let (t, h, p1) = (k.t, k.h, k.p1());
        model.rates(s, t, k.p0(), r0);
        model.combine(s, &[(1.0, &*r0)], t, h, k.dw, p1, &mut ws.lo);
        // A predictor at or below the absorbing radius is outside the model's
        // domain (1/a terms; its rates may be NaN): the step ends the path
        // there instead, lane by lane.
        if !model.any_inside(&ws.lo) {
            ws.hi.clone_from(&ws.lo);
            return;
        }
        model.rates(&ws.lo, t + h, p1, r1);
        let trapezoid = [(0.5, &*r0), (0.5, &*r1)];
        model.combine(s, &trapezoid, t, h, k.dw, p1, &mut ws.hi);
        model.keep_outside(&ws.lo, &mut ws.hi);
    }
}
