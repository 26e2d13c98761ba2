//! Euler-Maruyama: strong order 1 for additive noise (g independent of v),
//! weak order 1, deterministic order 1.

use super::{Scheme, Stages, Step, scheme_info};
use crate::lanes::Real;
use crate::models::Model;

scheme_info!(Euler: "euler", strong 1.0, weak 1.0, "ito", deterministic 1.0, stages 1);

impl<M: Model<R>, R: Real> Scheme<M, R> for Euler {
    #[inline(always)]
    fn step_into(model: &M, s: &M::State, ws: &mut Stages<M, R>, k: Step<M::Dw, R>) {
        let [r0, ..] = &mut ws.rates;
        model.rates(s, k.t, k.p0(), r0);
        model.combine(s, &[(1.0, &*r0)], k.t, k.h, k.dw, k.p1(), &mut ws.hi);
    }
}
