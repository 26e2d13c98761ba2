//! Euler-Maruyama: strong order 1 for additive noise (g independent of v),
//! weak order 1, deterministic order 1.

use super::{Scheme, State, explicit_stage};
use crate::lanes::Real;
use crate::models::{SecondOrder, loading::Linear};

#[derive(Debug, Clone, Copy, Default)]
pub struct Euler;

impl Scheme for Euler {
    const NAME: &'static str = "euler";
    const STRONG_ORDER: f64 = 1.0;
    const WEAK_ORDER: f64 = 1.0;
    const CALCULUS: &'static str = "ito";
    const DETERMINISTIC_ORDER: f64 = 1.0;
    const STAGES: usize = 1;

    #[inline(always)]
    fn step<M: SecondOrder, R: Real>(
        model: &M,
        s: State<R>,
        t: f64,
        h: f64,
        dw: R,
        load: Linear,
    ) -> State<R> {
        let f = model.forces(s.a, s.v, R::splat(load.at(t)));
        explicit_stage(s, &f, R::splat(h), dw)
    }
}
