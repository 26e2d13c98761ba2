//! Models: drift and diffusion of a fixed-size state. Nothing outside this
//! folder knows their equations.
//!
//! Every model implements [`Model`], the interface the solvers are written
//! against once: its rates at a state (the smooth drift, the diffusion, the
//! set-valued friction's capacity and the stiff linear part, as the model
//! stores them) and how a weighted sum of stage rates advances its state.
//! A scheme chooses the stages and their weights; the model owns the
//! arithmetic of its components, so its set-valued and stiff terms are
//! treated where their structure is known.

pub mod flow;
pub mod loading;
pub mod pore_energy;
pub mod pore_iso;
pub mod pore_quasi;
pub mod pore_thermal;
pub mod pressure;
pub mod shell_grid;
pub mod var;

use crate::lanes::Real;

/// State of one path (`f64`) or of a lane group of the second-order pore:
/// radius a (m) and velocity v (m/s), with `hint`, a geometric factor at
/// the radius the model last evaluated (the pore's 1/b, 1/m), its starting
/// guess at the next: carried with the state, so a path's bits are a
/// function of its own history, alone or in lanes. NaN: no guess. Not part
/// of the physical state, so not compared.
#[derive(Debug, Clone, Copy)]
pub struct State<R = f64> {
    pub a: R,
    pub v: R,
    pub hint: R,
}

impl<R: Real> State<R> {
    /// The state (a, v) with no hint.
    #[inline(always)]
    pub fn at(a: R, v: R) -> Self {
        State {
            a,
            v,
            hint: R::splat(f64::NAN),
        }
    }
}

impl<R: PartialEq> PartialEq for State<R> {
    fn eq(&self, o: &Self) -> bool {
        self.a == o.a && self.v == o.v
    }
}

/// What a model's noise looks like to a plan choosing schemes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Structure {
    /// Independent Wiener components driving the state.
    pub wiener: usize,
    /// The diffusion does not depend on the components it drives (Ito and
    /// Stratonovich agree; Euler and Heun reach strong order 1).
    pub additive: bool,
    /// A set-valued (dry friction) term that the schemes project on.
    pub set_valued: bool,
    /// The second-order form da = v dt, dv = f dt + g dW with (a, v) the whole
    /// state, that Platen's order-1.5 scheme is written for.
    pub second_order: bool,
}

/// The interface of every model to the solvers, for one path (`R = f64`) or
/// a group of paths in SIMD lanes.
pub trait Model<R: Real = f64>: Sync {
    /// A path's state, or a group's; fixed size per scene.
    type State: Clone;
    /// One evaluation of the right-hand side, with any buffers it needs.
    type Rates;
    /// A step's Wiener increments, one per component (s^0.5).
    type Dw: Copy;

    fn structure(&self) -> Structure;
    /// A state and a rates buffer to write into (their values are unused).
    fn blank_state(&self) -> Self::State;
    fn blank_rates(&self) -> Self::Rates;

    /// The rates at state s at time t (s) under the applied load p (Pa)
    /// into `out`.
    fn rates(&self, s: &Self::State, t: f64, p: R, out: &mut Self::Rates);

    /// `out` = s + h sum w_i f_i + dw sum w_i g_i over the stages (w_i, rates
    /// f_i, g_i), with the set-valued term projected on with capacity
    /// h sum w_i c_i, for the step [t, t + h] (s). `p1` is the load at the
    /// step's end (Pa).
    #[allow(clippy::too_many_arguments)]
    fn combine(
        &self,
        s: &Self::State,
        stages: &[(f64, &Self::Rates)],
        t: f64,
        h: f64,
        dw: Self::Dw,
        p1: R,
        out: &mut Self::State,
    );

    /// The linearly drift-implicit step: the stiff linear part of the drift
    /// at the new state, the rest at s (rates `r` at s, load p0 and p1 at the
    /// step's ends; `r` may be reused as a buffer).
    #[allow(clippy::too_many_arguments)]
    fn implicit(
        &self,
        s: &Self::State,
        r: &mut Self::Rates,
        t: f64,
        p0: R,
        h: f64,
        dw: Self::Dw,
        p1: R,
        out: &mut Self::State,
    );

    /// Whether any lane of s lies inside the domain where the rates are
    /// defined (a > a_min for the pore).
    fn any_inside(&self, s: &Self::State) -> bool;

    /// Lane by lane: `keep` where it is outside the domain, else `out`.
    fn keep_outside(&self, keep: &Self::State, out: &mut Self::State);
}

/// The right-hand side of a second-order SDE with dry (Coulomb-like) friction
/// and linear damping,
///   da = v dt,  dv = (accel - damping v - friction sgn v) dt + noise dW,
/// split so that a solver can treat the set-valued friction implicitly, and
/// the damping too where it is stiff.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Forces<R = f64> {
    /// Smooth part of dv/dt without the linear damping (m/s^2).
    pub accel: R,
    /// Rate of the linear damping of v, >= 0 (1/s): the viscous term.
    pub damping: R,
    /// Magnitude of the yield deceleration, >= 0 (m/s^2).
    pub friction: R,
    /// Diffusion coefficient of v (m s^-1.5).
    pub noise: R,
}

impl<R: Real> Forces<R> {
    /// The whole smooth part of dv/dt at velocity v (m/s^2): accel - damping v.
    #[inline(always)]
    pub fn drift(&self, v: R) -> R {
        self.accel - self.damping * v
    }
}

/// A model with a position-like coordinate a (m) and its rate v (m/s).
pub trait SecondOrder: Sync {
    /// Forces at radius a (m), velocity v (m/s) and applied pressure p (Pa),
    /// for one path (`f64`) or a group of paths in SIMD lanes.
    fn forces<R: Real>(&self, a: R, v: R, p: R) -> Forces<R>;
    /// `forces` from `hint` (see `State::hint`), and the hint at a: the
    /// model's to use or pass on.
    #[inline(always)]
    fn forces_near<R: Real>(&self, a: R, v: R, p: R, hint: R) -> (Forces<R>, R) {
        (self.forces(a, v, p), hint)
    }
    /// The absorbing radius (m): a path that reaches it has collapsed.
    fn collapse_radius(&self) -> f64;
    /// a^3 (m^3) beyond which the shell is thinner than double precision
    /// resolves (b - a < 2^-40 a): an expanding pore has left the model.
    fn thin_cube(&self) -> f64 {
        f64::INFINITY
    }
    /// An output variable of state (a, v) under applied pressure p (Pa).
    fn observe(&self, a: f64, v: f64, p: f64, var: var::Var) -> f64;
}

/// The rates of a second-order model at a stage: the forces, and the stage's
/// velocity (m/s, the drift of a) and smooth dv/dt (m/s^2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageForces<R> {
    pub f: Forces<R>,
    pub v: R,
    pub drift: R,
    /// The stage's `State::hint` for the state it leads to.
    pub hint: R,
}

/// Every second-order model is a `Model` on the state (a, v).
impl<M: SecondOrder, R: Real> Model<R> for M {
    type State = State<R>;
    type Rates = StageForces<R>;
    type Dw = R;

    fn structure(&self) -> Structure {
        Structure {
            wiener: 1,
            additive: true,
            set_valued: true,
            second_order: true,
        }
    }

    #[inline(always)]
    fn blank_state(&self) -> State<R> {
        State::at(R::splat(0.0), R::splat(0.0))
    }

    #[inline(always)]
    fn blank_rates(&self) -> StageForces<R> {
        let z = R::splat(0.0);
        StageForces {
            f: Forces {
                accel: z,
                damping: z,
                friction: z,
                noise: z,
            },
            v: z,
            drift: z,
            hint: R::splat(f64::NAN),
        }
    }

    #[inline(always)]
    fn rates(&self, s: &State<R>, _t: f64, p: R, out: &mut StageForces<R>) {
        let (f, hint) = self.forces_near(s.a, s.v, p, s.hint);
        *out = StageForces {
            f,
            v: s.v,
            drift: f.drift(s.v),
            hint,
        };
    }

    /// a moves with the stages' velocities; v takes the friction-free update
    /// and then the implicit Coulomb projection (Moreau): friction opposes the
    /// resulting motion and cannot reverse it.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn combine(
        &self,
        s: &State<R>,
        stages: &[(f64, &StageForces<R>)],
        _t: f64,
        h: f64,
        dw: R,
        _p1: R,
        out: &mut State<R>,
    ) {
        let hr = R::splat(h);
        let (va, dv, g, c) = weighted(stages, |r| (r.v, r.drift, r.f.noise, r.f.friction));
        // The last stage's factor: at the stage nearest the new state.
        let hint = stages.last().map_or(s.hint, |(_, r)| r.hint);
        *out = State {
            a: s.a + va * hr,
            v: (s.v + dv * hr + g * dw).coulomb(c * hr),
            hint,
        };
    }

    /// The damping at the new velocity: v_new (1 + lambda h) in w - c Sgn(v_new)
    /// with w the update without damping and friction and c = friction h; as
    /// 1 + lambda h > 0 the projection is coulomb(w, c). a moves with the new
    /// v (semi-implicit: da = v dt is the linear part too).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn implicit(
        &self,
        s: &State<R>,
        r: &mut StageForces<R>,
        _t: f64,
        _p0: R,
        h: f64,
        dw: R,
        _p1: R,
        out: &mut State<R>,
    ) {
        let (hr, f) = (R::splat(h), r.f);
        let w = s.v + f.accel * hr + f.noise * dw;
        let v = w.coulomb(f.friction * hr) / (R::splat(1.0) + f.damping * hr);
        *out = State {
            a: s.a + v * hr,
            v,
            hint: r.hint,
        };
    }

    #[inline(always)]
    fn any_inside(&self, _s: &State<R>) -> bool {
        // Lanes evaluate every lane and select after (`keep_outside`).
        true
    }

    #[inline(always)]
    fn keep_outside(&self, keep: &State<R>, out: &mut State<R>) {
        let amin = R::splat(self.collapse_radius());
        *out = State {
            a: keep.a.select_le(amin, keep.a, out.a),
            v: keep.a.select_le(amin, keep.v, out.v),
            hint: keep.a.select_le(amin, keep.hint, out.hint),
        };
    }
}

/// The weighted sums of four per-stage quantities. A single stage of weight
/// 1 is taken as it is; weights 1/2 scale exactly, so a trapezoid's sum
/// rounds as (x0 + x1) / 2 does.
#[inline(always)]
pub fn weighted<R: Real, T>(
    stages: &[(f64, &T)],
    part: impl Fn(&T) -> (R, R, R, R),
) -> (R, R, R, R) {
    match stages {
        [(w, r)] if *w == 1.0 => part(r),
        [(w0, r0), (w1, r1)] if *w0 == 0.5 && *w1 == 0.5 => {
            let (x, y) = (part(r0), part(r1));
            let half = R::splat(0.5);
            (
                half * (x.0 + y.0),
                half * (x.1 + y.1),
                half * (x.2 + y.2),
                half * (x.3 + y.3),
            )
        }
        _ => {
            let z = R::splat(0.0);
            stages.iter().fold((z, z, z, z), |acc, (w, r)| {
                let (x, w) = (part(r), R::splat(*w));
                (
                    acc.0 + w * x.0,
                    acc.1 + w * x.1,
                    acc.2 + w * x.2,
                    acc.3 + w * x.3,
                )
            })
        }
    }
}
