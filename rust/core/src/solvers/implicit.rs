//! Linearly drift-implicit Euler-Maruyama: the stiff linear part of the drift
//! (the pore's viscous damping -lambda v, and da = v dt) at the new state,
//! everything else as in Euler. Cold, viscous solids have lambda ~ 1e13 1/s,
//! so an explicit step must stay under 2 / lambda ~ 0.2 ps although the pore
//! creeps on nanoseconds; this step is stable for any dt
//! (1 / (1 + lambda h) < 1). Strong order 1 for additive noise, weak order 1,
//! deterministic order 1.
//!
//! For the pore, a moves with the new v (semi-implicit, symplectic Euler): in
//! the creep regime v relaxes to the slaved rate within a step, and a must
//! follow that damped v, not the stale one (which would carry an already
//! damped transient or noise kick into a). For lambda = 0 it is symplectic
//! Euler, which does not pump energy into the inertial motion as explicit
//! Euler does. The set-valued friction stays exact (`Model::implicit`).

use super::{Scheme, Stages, Step, scheme_info};
use crate::lanes::Real;
use crate::models::Model;

scheme_info!(Implicit: "implicit", strong 1.0, weak 1.0, "ito", deterministic 1.0, stages 1);

impl<M: Model<R>, R: Real> Scheme<M, R> for Implicit {
    #[inline(always)]
    fn step_into(model: &M, s: &M::State, ws: &mut Stages<M, R>, k: Step<M::Dw, R>) {
        let [r0, ..] = &mut ws.rates;
        let p0 = k.p0();
        model.rates(s, k.t, p0, r0);
        model.implicit(s, r0, k.t, p0, k.h, k.dw, k.p1(), &mut ws.hi);
    }
}
