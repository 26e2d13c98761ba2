//! Adaptive steps of one flow path: `solvers::adaptive::walk` over the six
//! Wiener components' bridges, with the scheme's step and its trapezoid
//! embedding (`adaptive::embed`) as the error estimate, weighted on the
//! plastic strain (the state the noise and the drift move; the stress and
//! the total strain follow from it through the control).

use super::solver::{FlowModel, NO_LOAD, State};
use crate::brownian::PathBrownian;
use crate::brownian::tree::{Increment, Refiner};
use crate::solvers::adaptive::{self, Counts, Stepper, Tolerance};
use crate::solvers::{Scheme, Stages, Step};

/// |eps_p,hi - eps_p,lo| over atol + rtol max(|eps_p,0|, |eps_p,hi|)
/// (Frobenius norms); infinite for a state that is not finite.
pub fn weighted_error(tol: &Tolerance, s0: &State, hi: &State, lo: &State) -> f64 {
    let finite = hi.eps_p.iter().chain(hi.tau.iter()).all(|x| x.is_finite());
    if !finite {
        return f64::INFINITY;
    }
    let scale = tol.atol + tol.rtol * s0.eps_p.norm().max(hi.eps_p.norm());
    (hi.eps_p - lo.eps_p).norm() / scale
}

/// A path's state within one base step, with its step buffers.
pub struct FlowStepper<'a, S> {
    pub model: &'a FlowModel,
    pub tol: Tolerance,
    /// The state after the last accepted step.
    pub state: State,
    pub ws: &'a mut Stages<FlowModel>,
    /// Called with the end time and state of each accepted step.
    pub on_accept: &'a mut dyn FnMut(f64, &State),
    pub scheme: std::marker::PhantomData<S>,
}

impl<S: Scheme<FlowModel>> Stepper<[Increment; 6]> for FlowStepper<'_, S> {
    fn attempt(&mut self, t: f64, h: f64, n: [Increment; 6]) -> f64 {
        let k = Step {
            t,
            h,
            dw: n.map(|x| x.dw),
            dz: 0.0,
            load: NO_LOAD,
        };
        S::step_into(self.model, &self.state, self.ws, k);
        adaptive::embed::<S, _>(self.model, &self.state, self.ws, k);
        weighted_error(&self.tol, &self.state, &self.ws.hi, &self.ws.lo)
    }

    fn accept(&mut self, t: f64, h: f64) -> bool {
        self.state = self.ws.hi;
        (self.on_accept)(t + h, &self.state);
        self.state.eps_p.iter().all(|x| x.is_finite())
    }
}

/// A base step of the grid: [t, t + base] (s), under the tolerance.
pub struct BaseStep<'a> {
    pub t: f64,
    pub base: f64,
    pub tol: &'a Tolerance,
}

/// The base step from `ws.hi` by adaptive steps on the Brownian bridges
/// below the increments `noise` drew last (one per Wiener component; quiet
/// ones without noise). Out of line: the fixed-step loop stays small.
#[inline(never)]
pub fn advance<S: Scheme<FlowModel>>(
    model: &FlowModel,
    ws: &mut Stages<FlowModel>,
    noise: Option<&[PathBrownian; 6]>,
    k: BaseStep<'_>,
    counts: &mut Counts,
    on_accept: &mut dyn FnMut(f64, &State),
) -> State {
    let mut bridges: [Refiner; 6] = match noise {
        Some(n) => std::array::from_fn(|c| n[c].refiner(k.base)),
        None => std::array::from_fn(|_| Refiner::quiet(k.base)),
    };
    let mut stepper = FlowStepper::<S> {
        model,
        tol: *k.tol,
        state: ws.hi,
        ws,
        on_accept,
        scheme: std::marker::PhantomData,
    };
    adaptive::walk(&mut stepper, k.t, k.base, k.tol, &mut bridges, 0, counts);
    stepper.state
}
