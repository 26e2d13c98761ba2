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

impl Steps for FlowModel {
    /// Advance `s` from t to t + h by Euler-Maruyama with standard normals z
    /// (the increments are sqrt_h z).
    #[inline]
    fn step_euler(&self, s: &mut State, t: f64, h: f64, sqrt_h: f64, z: &[f64; 6]) -> StepInfo {
        self.step_euler_with(s, t, h, sqrt_h, z, &mut DriftCache::default())
    }

    /// `step_euler` reusing the drift of the previous step when the stress
    /// (and, with hardening, kappa) has not changed: constant-stress creep
    /// then skips the invariants. The result is bitwise the same.
    #[inline]
    fn step_euler_with(
        &self,
        s: &mut State,
        t: f64,
        h: f64,
        sqrt_h: f64,
        z: &[f64; 6],
        cache: &mut DriftCache,
    ) -> StepInfo {
        let mut ws = Stages::<FlowModel>::new(self);
        ws.rates[0].cache = *cache;
        let before = s.eps_p;
        Euler::step_into(
            self,
            s,
            &mut ws,
            Step {
                t,
                h,
                dw: z.map(|x| sqrt_h * x),
                dz: 0.0,
                load: NO_LOAD,
            },
        );
        *cache = ws.rates[0].cache;
        *s = ws.hi;
        StepInfo {
            d_eps_p: s.eps_p - before,
        }
    }

    /// Advance `s` from t to t + h by the drift-implicit scheme with standard
    /// normals z.
    fn step_implicit(&self, s: &mut State, t: f64, h: f64, sqrt_h: f64, z: &[f64; 6]) -> StepInfo {
        let mut ws = Stages::<FlowModel>::new(self);
        let before = s.eps_p;
        Implicit::step_into(
            self,
            s,
            &mut ws,
            Step {
                t,
                h,
                dw: z.map(|x| sqrt_h * x),
                dz: 0.0,
                load: NO_LOAD,
            },
        );
        *s = ws.hi;
        StepInfo {
            d_eps_p: s.eps_p - before,
        }
    }
}
