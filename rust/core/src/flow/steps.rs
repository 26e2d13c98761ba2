//! One step of the flow rule from standard normals, by the solvers' Euler
//! and drift-implicit schemes: the one-step API the oracles and hard-case
//! tests drive directly (a path's sampler steps through `Scheme` itself).

use crate::models::flow::{DriftCache, FlowModel, NO_LOAD, State, StepInfo};
use crate::solvers::{Euler, Implicit, Scheme, Stages, Step};

pub trait Steps {
    /// Advance `s` from t to t + h by Euler-Maruyama with standard normals z
    /// (the increments are sqrt_h z).
    fn step_euler(&self, s: &mut State, t: f64, h: f64, sqrt_h: f64, z: &[f64; 6]) -> StepInfo;

    /// `step_euler` reusing the drift of the previous step when the stress
    /// (and, with hardening, kappa) has not changed: constant-stress creep
    /// then skips the invariants. The result is bitwise the same.
    fn step_euler_with(
        &self,
        s: &mut State,
        t: f64,
        h: f64,
        sqrt_h: f64,
        z: &[f64; 6],
        cache: &mut DriftCache,
    ) -> StepInfo;

    /// Advance `s` from t to t + h by the drift-implicit scheme with standard
    /// normals z.
    fn step_implicit(&self, s: &mut State, t: f64, h: f64, sqrt_h: f64, z: &[f64; 6]) -> StepInfo;
}

/// One step of scheme S from standard normals z, with `ws` holding its
/// buffers (and the drift cache of the last stress seen).
fn one<S: Scheme<FlowModel>>(
    m: &FlowModel,
    s: &mut State,
    ws: &mut Stages<FlowModel>,
    (t, h, sqrt_h): (f64, f64, f64),
    z: &[f64; 6],
) -> StepInfo {
    let before = s.eps_p;
    let dw = z.map(|x| sqrt_h * x);
    let (dz, load) = (0.0, NO_LOAD);
    S::step_into(m, s, ws, Step { t, h, dw, dz, load });
    *s = ws.hi;
    StepInfo {
        d_eps_p: s.eps_p - before,
    }
}

impl Steps for FlowModel {
    fn step_euler(&self, s: &mut State, t: f64, h: f64, sqrt_h: f64, z: &[f64; 6]) -> StepInfo {
        self.step_euler_with(s, t, h, sqrt_h, z, &mut DriftCache::default())
    }

    fn step_euler_with(
        &self,
        s: &mut State,
        t: f64,
        h: f64,
        sqrt_h: f64,
        z: &[f64; 6],
        cache: &mut DriftCache,
    ) -> StepInfo {
        let mut ws = Stages::new(self);
        ws.rates[0].cache = *cache;
        let info = one::<Euler>(self, s, &mut ws, (t, h, sqrt_h), z);
        *cache = ws.rates[0].cache;
        info
    }

    fn step_implicit(&self, s: &mut State, t: f64, h: f64, sqrt_h: f64, z: &[f64; 6]) -> StepInfo {
        one::<Implicit>(self, s, &mut Stages::new(self), (t, h, sqrt_h), z)
    }
}
