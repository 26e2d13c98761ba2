//! The pore variants that carry more than (a, v), one path at a time: the
//! runner's sampler for the `PoreEnergy` model (energies booked, temperature
//! field stepped or in closed form, or the quasi-static SDE), on any scheme
//! written against `Model`. Events are located: a step that crosses the
//! collapse radius, Tm or T_ign is halved on the same Brownian path.

use super::grid::Segment;
use super::pore_run::PoreRun;
use super::sampler::{Layout, Recorder, Sampler};
use crate::brownian::PathBrownian;
use crate::error::{Error, Result};
use crate::models::SecondOrder;
use crate::models::pore_energy::{PoreEnergy, PoreState};
use crate::models::pore_thermal::{PoreThermal, cbrt, kinetic_energy};
use crate::models::var::{Collapsed, Var};
use crate::solvers::Method;
use crate::solvers::adaptive::{self, Counts, Stepper, Tolerance};
use crate::solvers::{Euler, Heun, Implicit, Scheme, Stages, State, Step};

pub use crate::models::pore_energy::PathModel;

/// Event indices in the layout.
pub const COLLAPSE: usize = 0;
pub const MELTING: usize = 1;
pub const IGNITION: usize = 2;

pub struct PorePath<'p> {
    pub(super) plan: PoreRun<'p>,
    pub(super) model: PoreEnergy<'p>,
    layout: Layout,
    /// Output variables, then (with profiles) T and r per cell.
    profile_cells: usize,
}

/// A path on its way: the model's state, the step's buffers and what the
/// sampler tracks besides (events, the collapse, step counts).
pub(super) struct PathState<'p> {
    pub(super) s: PoreState,
    ws: Stages<PoreEnergy<'p>>,
    pub(super) alive: bool,
    /// Kinetic energy the pore closed with (J): a collapsed path keeps it, so
    /// the balance still closes.
    impact: f64,
    /// T_surface (K) at the end of the last step, for event crossings.
    pub(super) t_surface: f64,
    pub(super) reached: [bool; 3],
    pub(super) counts: Counts,
}

/// How `PorePath::walk` steps a base step from time `t` (s): from `level`,
/// with `locate` only halving to find an event.
#[derive(Clone, Copy)]
struct Walk {
    t: f64,
    tol: Tolerance,
    level: u32,
    locate: bool,
}

/// Adaptive steps of one path (see `solvers::adaptive`), or with `locate`
/// fixed steps that halve only to locate an event inside a base step.
struct PathStepper<'s, 'p, 'r, S> {
    pp: &'s PorePath<'p>,
    path: u64,
    st: &'s mut PathState<'p>,
    /// The state a rejected step restarts from.
    committed: PoreState,
    load: crate::models::loading::Linear,
    tol: Tolerance,
    rec: &'s mut Recorder<'r>,
    failure: Option<Error>,
    locate: bool,
    scheme: std::marker::PhantomData<S>,
}

impl<'p, S: Scheme<PoreEnergy<'p>>> Stepper for PathStepper<'_, 'p, '_, S> {
    fn attempt(&mut self, t: f64, h: f64, n: crate::brownian::tree::Increment) -> f64 {
        let dw = n.dw;
        let st = &mut *self.st;
        S::step_into(
            &self.pp.model,
            &self.committed,
            &mut st.ws,
            Step {
                t,
                h,
                dw,
                dz: 0.0,
                load: self.load,
            },
        );
        // Every combination writes the whole state: ws.hi may take the old one.
        std::mem::swap(&mut st.s, &mut st.ws.hi);
        if self.pp.crosses_event(st) {
            return f64::INFINITY;
        }
        if self.locate || !S::EMBEDDED {
            return 0.0;
        }
        let (c, hi, lo) = (&self.committed, &st.s, &st.ws.lo);
        let e = self.tol.error(
            State::at(c.a, c.v),
            State::at(hi.a, hi.v),
            State::at(lo.a, lo.v),
            self.pp.plan.model.a_min,
        );
        // The field's embedded error: the largest relative gap between the
        // corrector's temperatures and the predictor's.
        let gap = hi
            .temps
            .iter()
            .zip(&lo.temps)
            .fold(0.0, |m, (t, p)| f64::max(m, (t - p).abs() / t.abs()));
        e.max(gap / self.tol.rtol)
    }

    fn accept(&mut self, t: f64, h: f64) -> bool {
        match self
            .pp
            .settle(self.path, self.st, &self.committed, t, h, self.rec)
        {
            Ok(true) => {
                self.committed.clone_from(&self.st.s);
                true
            }
            Ok(false) => false,
            Err(e) => {
                self.failure = Some(e);
                false
            }
        }
    }
}

impl<'p> PorePath<'p> {
    pub fn new(plan: PoreRun<'p>, model: &'p PathModel, layout: Layout) -> Self {
        PorePath {
            plan,
            model: PoreEnergy::new(plan.model, model),
            layout,
            profile_cells: plan.profile_cells,
        }
    }

    fn thermal(&self) -> Option<&'p PoreThermal> {
        self.model.thermal()
    }

    /// Whether the state just stepped to leaves the domain, is not finite,
    /// or has T_surface past a threshold it had not reached: an event inside
    /// the step, to be located rather than stepped over.
    fn crosses_event(&self, st: &PathState) -> bool {
        let s = &st.s;
        if !(s.a > self.plan.model.a_min && s.v.is_finite()) {
            return true;
        }
        let Some(th) = self.thermal() else {
            return false;
        };
        let ts = th.surface_temperature(&s.temps);
        (!st.reached[MELTING] && ts >= th.mat.tm)
            || self
                .plan
                .t_ign
                .is_some_and(|thr| !st.reached[IGNITION] && ts >= thr)
    }

    fn kinetic(&self, st: &PathState) -> f64 {
        if st.alive {
            self.model.kinetic(&st.s)
        } else {
            st.impact
        }
    }

    fn observe(&self, st: &PathState, p: f64, var: Var) -> f64 {
        let (th, s) = (self.thermal(), &st.s);
        match var {
            Var::TSurface => th.map_or(self.plan.t0, |t| t.surface_temperature(&s.temps)),
            Var::TMax => s.temps.iter().copied().fold(self.plan.t0, f64::max),
            Var::HotspotRadius => match th {
                Some(t) => t.hotspot_radius(s.a, &s.temps, self.plan.hotspot_t),
                None => s.a,
            },
            Var::Heat => self.model.heat(s),
            Var::Kinetic => self.kinetic(st),
            Var::Work => s.work,
            Var::NoiseWork => s.noise_work,
            Var::Balance => s.work + s.noise_work - self.kinetic(st) - self.model.heat(s),
            Var::Steps => st.counts.accepted as f64,
            Var::Rejected => st.counts.rejected as f64,
            _ => self.plan.model.observe(s.a, s.v, p, var),
        }
    }

    pub(super) fn record(
        &self,
        path: u64,
        st: &PathState,
        k: usize,
        rec: &mut Recorder<'_>,
    ) -> Result<()> {
        if !st.alive && self.plan.collapsed == Collapsed::Drop {
            return Ok(());
        }
        let (p, s) = (self.plan.grid.pressure[k], &st.s);
        for (vi, &var) in self.plan.vars.iter().enumerate() {
            let x = self.observe(st, p, var);
            if !x.is_finite() {
                return Err(Error::NonFinite {
                    path,
                    t: self.plan.grid.times[k],
                    what: format!("{} = {x} at a = {:e} m, v = {:e} m/s", var.name(), s.a, s.v),
                    limit: self.plan.dt_limit,
                });
            }
            rec.value(path, k, vi, x);
        }
        if self.profile_cells > 0 {
            let th = self.thermal().expect("profiles need a thermal plan");
            let nv = self.plan.vars.len();
            let a3 = s.a * s.a * s.a;
            for (i, t) in s.temps.iter().enumerate() {
                rec.value(path, k, nv + 2 * i, *t);
                rec.value(path, k, nv + 2 * i + 1, cbrt(a3 + th.cells.centres[i]));
            }
        }
        Ok(())
    }

    /// Record first crossings of T_surface over Tm and T_ign in the step
    /// (t, t + h), linear in time between the step's end values.
    fn temperature_events(
        &self,
        path: u64,
        st: &mut PathState,
        t: f64,
        h: f64,
        rec: &mut Recorder<'_>,
    ) {
        let Some(th) = self.thermal() else { return };
        let ts = th.surface_temperature(&st.s.temps);
        let thresholds = [(MELTING, Some(th.mat.tm)), (IGNITION, self.plan.t_ign)];
        for (e, thr) in thresholds {
            let Some(thr) = thr else { continue };
            if !st.reached[e] && ts >= thr {
                st.reached[e] = true;
                let f = if ts > st.t_surface {
                    ((thr - st.t_surface) / (ts - st.t_surface)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                rec.event(path, e, t + f * h);
            }
        }
        st.t_surface = ts;
    }

    /// After the step [t, t + h] from `before`: collapse (false: the path
    /// ends), a non-finite state (an error), or the temperature events.
    fn settle(
        &self,
        path: u64,
        st: &mut PathState,
        before: &PoreState,
        t: f64,
        h: f64,
        rec: &mut Recorder<'_>,
    ) -> Result<bool> {
        let plan = &self.plan;
        let a_min = plan.model.a_min;
        let s = &mut st.s;
        if s.a <= a_min {
            // The path stops at the crossing a = a_min (MODEL.md): its
            // temperatures and energies there, linear in a within the step,
            // which the caller has refined until it is short.
            let frac = ((before.a - a_min) / (before.a - s.a)).clamp(0.0, 1.0);
            PoreEnergy::interpolate(before, s, frac);
            st.impact = kinetic_energy(plan.model, a_min, s.v);
            self.temperature_events(path, st, t, frac * h, rec);
            rec.event(path, COLLAPSE, t + frac * h);
            st.alive = false;
            // Frozen at the collapse radius, with the impact energy kept.
            (st.s.a, st.s.v) = (a_min, 0.0);
            return Ok(false);
        }
        let thin = plan.model.thin_cube();
        if !(s.a.is_finite() && s.v.is_finite() && s.a * s.a * s.a < thin) {
            return Err(Error::NonFinite {
                path,
                t: t + h,
                what: super::iso_lanes::unbounded(s.a, s.v, thin),
                limit: plan.dt_limit,
            });
        }
        self.temperature_events(path, st, t, h, rec);
        Ok(true)
    }

    /// The base step from `t` by `adaptive::walk` on the Brownian path below
    /// it, from the committed state.
    #[allow(clippy::too_many_arguments)]
    fn walk<S: Scheme<PoreEnergy<'p>>>(
        &self,
        path: u64,
        st: &mut PathState<'p>,
        committed: &mut PoreState,
        seg: &Segment,
        noise: &PathBrownian,
        w: Walk,
        rec: &mut Recorder<'_>,
    ) -> Result<()> {
        let mut refiner = noise.refiner(seg.h);
        let mut counts = st.counts;
        let mut stepper = PathStepper::<S> {
            pp: self,
            path,
            st,
            // Moved in and back: no allocation per base step.
            committed: std::mem::take(committed),
            load: seg.load,
            tol: w.tol,
            rec,
            failure: None,
            locate: w.locate,
            scheme: std::marker::PhantomData,
        };
        adaptive::walk(
            &mut stepper,
            w.t,
            seg.h,
            &w.tol,
            &mut refiner,
            w.level,
            &mut counts,
        );
        let failure = stepper.failure.take();
        *committed = stepper.committed;
        st.counts = counts;
        failure.map_or(Ok(()), Err)
    }

    /// A path at rest at a0 with the field at the plan's T0 (K).
    pub(super) fn start(&self) -> PathState<'p> {
        let t0 = self.plan.t0;
        PathState {
            s: self.model.initial(t0),
            ws: Stages::new(&self.model),
            alive: true,
            impact: 0.0,
            t_surface: t0,
            reached: [false; 3],
            counts: Counts::default(),
        }
    }

    /// The plan's step control for this model (none for the quasi-static SDE).
    pub(super) fn tolerance(&self) -> Option<Tolerance> {
        self.plan
            .adaptive
            .filter(|_| !matches!(self.model.kind, PathModel::Quasi(_)))
    }

    /// Base step [t, t + seg.h] of an open path from `st.s`, whose Brownian
    /// increment `dw` (s^0.5) `noise` drew last: adaptive steps under `tol`,
    /// or one step, halved on the same Brownian path where it crosses an
    /// event. `committed` is scratch (the state a rejected step restarts from).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn base_step<S: Scheme<PoreEnergy<'p>>>(
        &self,
        path: u64,
        st: &mut PathState<'p>,
        committed: &mut PoreState,
        seg: &Segment,
        noise: &PathBrownian,
        (t, dw): (f64, f64),
        tol: Option<Tolerance>,
        rec: &mut Recorder<'_>,
    ) -> Result<()> {
        committed.clone_from(&st.s);
        if let Some(mut tol) = tol {
            tol.locate_level = noise.refine_levels().max(tol.max_level);
            let walk = Walk {
                t,
                tol,
                level: 0,
                locate: false,
            };
            return self.walk::<S>(path, st, committed, seg, noise, walk, rec);
        }
        S::step_into(
            &self.model,
            committed,
            &mut st.ws,
            Step {
                t,
                h: seg.h,
                dw,
                dz: 0.0,
                load: seg.load,
            },
        );
        std::mem::swap(&mut st.s, &mut st.ws.hi);
        if !self.crosses_event(st) {
            st.counts.accepted += 1;
            self.settle(path, st, committed, t, seg.h, rec)?;
            return Ok(());
        }
        // An event inside the step: halve it on the same Brownian path
        // until the crossing step is 2^-levels of it.
        let tol = Tolerance {
            rtol: 1.0,
            atol: 1.0,
            tau: seg.h,
            max_level: 0,
            locate_level: noise.refine_levels(),
        };
        let walk = Walk {
            t,
            tol,
            level: 1,
            locate: true,
        };
        self.walk::<S>(path, st, committed, seg, noise, walk, rec)
    }

    fn simulate_path<S: Scheme<PoreEnergy<'p>>>(
        &self,
        path: u64,
        rec: &mut Recorder<'_>,
    ) -> Result<()> {
        let plan = &self.plan;
        let stochastic = plan.paths > 1 || !plan.noise_free;
        let mut noise =
            PathBrownian::new(plan.brownian, plan.seed, path).with_substeps(plan.substeps);
        let mut st = self.start();
        let tol = self.tolerance();
        let mut committed = st.s.clone();
        if plan.grid.record_initial {
            self.record(path, &st, 0, rec)?;
        }
        for (si, seg) in plan.grid.segments.iter().enumerate() {
            rec.check_cancel()?;
            if stochastic {
                noise.start_segment(si, seg.h * seg.steps as f64, seg.steps);
            }
            for j in 0..seg.steps {
                if !st.alive {
                    break;
                }
                let t = seg.t0 + j as f64 * seg.h;
                let dw = if stochastic {
                    noise.increment(seg.h, seg.sqrt_h)
                } else {
                    0.0
                };
                let step = (t, dw);
                self.base_step::<S>(path, &mut st, &mut committed, seg, &noise, step, tol, rec)?;
            }
            if let Some(k) = seg.record {
                self.record(path, &st, k, rec)?;
            }
        }
        Ok(())
    }
}

impl Sampler for PorePath<'_> {
    fn layout(&self) -> &Layout {
        &self.layout
    }

    fn atoms(&self, k: usize, var: usize) -> Vec<f64> {
        let plan = &self.plan;
        if plan.collapsed != Collapsed::Freeze || var >= plan.vars.len() {
            return Vec::new();
        }
        match plan.vars[var] {
            Var::A | Var::V | Var::Alpha | Var::B | Var::Porosity | Var::P => {
                let m = &plan.model;
                vec![m.observe(
                    m.collapse_radius(),
                    0.0,
                    plan.grid.pressure[k],
                    plan.vars[var],
                )]
            }
            _ => Vec::new(),
        }
    }

    fn simulate(&self, first: u64, count: u64, rec: &mut Recorder<'_>) -> Result<()> {
        for path in first..first + count {
            match self.plan.method {
                Method::Euler => self.simulate_path::<Euler>(path, rec)?,
                Method::Heun => self.simulate_path::<Heun>(path, rec)?,
                Method::Implicit => self.simulate_path::<Implicit>(path, rec)?,
                Method::Platen15 => {
                    unreachable!("the plan refuses platen15 for per-path variants")
                }
                Method::Auto => unreachable!("the plan resolves method = \"auto\""),
            }
        }
        Ok(())
    }
}
