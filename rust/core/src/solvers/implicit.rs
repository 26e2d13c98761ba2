//! Linearly drift-implicit Euler-Maruyama: the viscous damping -lambda v is
//! taken at the new velocity, everything else as in Euler. Cold, viscous
//! solids have lambda ~ 1e13 1/s, so an explicit step must stay under
//! 2 / lambda ~ 0.2 ps although the pore creeps on nanoseconds; this step is
//! stable for any dt (1 / (1 + lambda h) < 1). Strong order 1 for this
//! additive noise, weak order 1, deterministic order 1.
//!
//! v solves v_new (1 + lambda h) in w - c Sgn(v_new), with w the update without
//! damping and friction and c = friction * h. As 1 + lambda h > 0, v_new and
//! v_new (1 + lambda h) have the same sign, so the product is coulomb(w, c):
//! the set-valued friction stays exact (below the threshold nothing moves).
//!
//! a moves with the new v (semi-implicit, symplectic Euler): in the creep
//! regime v relaxes to the slaved rate within a step, and a must follow that
//! damped v, not the stale one (which would carry an already damped transient
//! or noise kick into a). For lambda = 0 it is symplectic Euler, which does not
//! pump energy into the inertial motion as explicit Euler does.

use super::{Scheme, State};
use crate::lanes::Real;
use crate::models::{SecondOrder, loading::Linear};

#[derive(Debug, Clone, Copy, Default)]
pub struct Implicit;

impl Scheme for Implicit {
    const NAME: &'static str = "implicit";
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
        let hr = R::splat(h);
        let f = model.forces(s.a, s.v, R::splat(load.at(t)));
        let w = s.v + f.accel * hr + f.noise * dw;
        let v = w.coulomb(f.friction * hr) / (R::splat(1.0) + f.damping * hr);
        State { a: s.a + v * hr, v }
    }
}
