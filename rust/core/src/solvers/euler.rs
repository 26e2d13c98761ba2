//! Euler-Maruyama: strong order 1 for additive noise (g independent of v),
//! weak order 1, deterministic order 1.

use super::{Scheme, SchemeInfo, Stages};
use crate::lanes::Real;
use crate::models::{Model, loading::Linear};

#[derive(Debug, Clone, Copy, Default)]
pub struct Euler;

impl SchemeInfo for Euler {
    const NAME: &'static str = "euler";
    const STRONG_ORDER: f64 = 1.0;
    const WEAK_ORDER: f64 = 1.0;
    const CALCULUS: &'static str = "ito";
    const DETERMINISTIC_ORDER: f64 = 1.0;
    const STAGES: usize = 1;
}

impl<M: Model<R>, R: Real> Scheme<M, R> for Euler {
    #[inline(always)]
    fn step_into(
        model: &M,
        s: &M::State,
        ws: &mut Stages<M, R>,
        t: f64,
        h: f64,
        dw: M::Dw,
        _dz: R,
        load: Linear,
    ) {
        let [r0, ..] = &mut ws.rates;
        model.rates(s, t, R::splat(load.at(t)), r0);
        let p1 = R::splat(load.at(t + h));
        model.combine(s, &[(1.0, &*r0)], t, h, dw, p1, &mut ws.hi);
    }
}
