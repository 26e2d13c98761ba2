//! Euler-Maruyama: strong order 1 for additive noise (g independent of v),
//! weak order 1, deterministic order 1.

use super::{Scheme, State, coulomb};
use crate::models::{SecondOrder, loading::Linear};

#[derive(Debug, Clone, Copy, Default)]
pub struct Euler;

impl Scheme for Euler {
    const NAME: &'static str = "euler";
    const STRONG_ORDER: f64 = 1.0;
    const WEAK_ORDER: f64 = 1.0;
    const DETERMINISTIC_ORDER: f64 = 1.0;
    const STAGES: usize = 1;

    #[inline(always)]
    fn step<M: SecondOrder>(model: &M, s: State, t: f64, h: f64, dw: f64, load: Linear) -> State {
        let f = model.forces(s.a, s.v, load.at(t));
        State {
            a: s.a + s.v * h,
            v: coulomb(s.v + f.accel * h + f.noise * dw, f.friction * h),
        }
    }
}
