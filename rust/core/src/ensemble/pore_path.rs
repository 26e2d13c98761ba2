//! The pore variants that carry more than (a, v), one path at a time:
//! energy accounting, temperature shells (stepped or closed form) and the
//! quasi-static SDE. Each path's state is (a, v, T_1..T_N, work, heat).

use super::sampler::{Layout, Recorder, Sampler};
use crate::brownian::PathBrownian;
use crate::error::{Error, Result};
use crate::lanes::Real;
use crate::models::pore_quasi::PoreQuasi;
use crate::models::pore_thermal::{PoreThermal, cbrt, kinetic_energy};
use crate::models::var::{Collapsed, Var};
use crate::models::{Forces, SecondOrder};
use crate::scene::plan::Plan;
use crate::solvers::Method;
use crate::solvers::State;
use crate::solvers::adaptive::{self, Counts, Stepper, Tolerance};
use std::f64::consts::PI;

/// Which equations a path follows.
#[derive(Debug, Clone, PartialEq)]
pub enum PathModel {
    /// Isothermal inertial, with work and heat integrated along the path.
    Isothermal,
    /// Temperature shells, each with its own heating ODE.
    Shells(PoreThermal),
    /// eta = 0 and monotone collapse: T = Tm - (Tm - T0) (r/R)^k per cell.
    ClosedForm(PoreThermal),
    /// First-order SDE in a.
    Quasi(PoreQuasi),
}

/// Event indices in the layout.
pub const COLLAPSE: usize = 0;
pub const MELTING: usize = 1;
pub const IGNITION: usize = 2;

pub struct PorePath<'p> {
    plan: &'p Plan,
    model: &'p PathModel,
    layout: Layout,
    /// Output variables, then (with profiles) T and r per cell.
    profile_cells: usize,
}

#[derive(Debug, Clone)]
struct PathState {
    a: f64,
    v: f64,
    temps: Vec<f64>,
    /// Work done by P (J).
    work: f64,
    /// Work done by the random stress, int M g v o dW (J).
    noise_work: f64,
    /// Heat of an isothermal path: the dissipated energy (J).
    heat: f64,
    alive: bool,
    /// Kinetic energy the pore closed with (J): a collapsed path keeps it, so
    /// the balance still closes.
    impact: f64,
    /// T_surface (K) at the end of the last step, for event crossings.
    t_surface: f64,
    reached: [bool; 3],
    /// Per-cell buffers reused by every step: heating rates at the two Heun
    /// stages and the predicted temperatures.
    scratch: [Vec<f64>; 3],
    /// The last Heun step's Euler predictor (a, v) and the largest relative
    /// gap between its temperatures and the corrector's: the embedded error.
    pred: (f64, f64),
    t_gap: f64,
    counts: Counts,
}

/// The part of a path's state a rejected adaptive step restores.
#[derive(Debug, Clone, Default)]
struct Committed {
    a: f64,
    v: f64,
    work: f64,
    noise_work: f64,
    heat: f64,
    temps: Vec<f64>,
}

impl Committed {
    fn save(&mut self, s: &PathState) {
        (self.a, self.v, self.work, self.heat) = (s.a, s.v, s.work, s.heat);
        self.noise_work = s.noise_work;
        self.temps.copy_from_slice(&s.temps);
    }

    fn restore(&self, s: &mut PathState) {
        (s.a, s.v, s.work, s.heat) = (self.a, self.v, self.work, self.heat);
        s.noise_work = self.noise_work;
        s.temps.copy_from_slice(&self.temps);
    }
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
struct PathStepper<'s, 'p, 'r> {
    pp: &'s PorePath<'p>,
    path: u64,
    s: &'s mut PathState,
    committed: Committed,
    load: crate::models::loading::Linear,
    tol: Tolerance,
    rec: &'s mut Recorder<'r>,
    failure: Option<Error>,
    locate: bool,
}

impl Stepper for PathStepper<'_, '_, '_> {
    fn attempt(&mut self, t: f64, h: f64, dw: f64, _dz: f64) -> f64 {
        self.committed.restore(self.s);
        self.pp
            .full_step(self.s, t, h, dw, self.load.at(t), self.load.at(t + h));
        if self.pp.crosses_event(self.s) {
            return f64::INFINITY;
        }
        if self.locate {
            return 0.0;
        }
        let c = &self.committed;
        let e = self.tol.error(
            State { a: c.a, v: c.v },
            State {
                a: self.s.a,
                v: self.s.v,
            },
            State {
                a: self.s.pred.0,
                v: self.s.pred.1,
            },
            self.pp.plan.model.a_min,
        );
        e.max(self.s.t_gap / self.tol.rtol)
    }

    fn accept(&mut self, t: f64, h: f64) -> bool {
        match self
            .pp
            .settle(self.path, self.s, &self.committed, t, h, self.rec)
        {
            Ok(true) => {
                self.committed.save(self.s);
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
    pub fn new(plan: &'p Plan, model: &'p PathModel, layout: Layout) -> Self {
        let profile_cells = if plan.scene.output.profiles {
            plan.cells()
        } else {
            0
        };
        PorePath {
            plan,
            model,
            layout,
            profile_cells,
        }
    }

    fn thermal(&self) -> Option<&PoreThermal> {
        match self.model {
            PathModel::Shells(t) | PathModel::ClosedForm(t) => Some(t),
            _ => None,
        }
    }

    /// Closed-form cell temperatures at radius a (K), clipped at Tm.
    fn closed_form(&self, th: &PoreThermal, a: f64, out: &mut [f64]) {
        let k = th.mat.closed_form_exponent();
        let a3 = a * a * a;
        for (i, t) in out.iter_mut().enumerate() {
            let r = cbrt(a3 + th.cells.centres[i]);
            let ratio = (r / th.cells.r0[i]).min(1.0);
            *t = th.mat.tm - (th.mat.tm - th.t0) * Real::exp(k * Real::ln(ratio));
        }
    }

    /// Forces at a state; heating rates (K/s) into `heating` (left empty
    /// unless the cells carry heating ODEs).
    fn rates(&self, a: f64, v: f64, p: f64, temps: &[f64], heating: &mut Vec<f64>) -> Forces<f64> {
        match self.model {
            PathModel::Isothermal => self.plan.model.forces(a, v, p),
            PathModel::Shells(th) => th.rates(a, v, p, temps, heating),
            PathModel::ClosedForm(th) => {
                let f = th.rates(a, v, p, temps, heating);
                heating.clear();
                f
            }
            PathModel::Quasi(_) => unreachable!("the quasi-static path has no forces"),
        }
    }

    /// Effective mass of the shell M (kg), kinetic energy M v^2 / 2.
    fn wall_mass(&self, a: f64) -> f64 {
        4.0 * PI * a * a / self.plan.model.shell(a).inv_m
    }

    /// Whether the state just stepped to leaves the domain, is not finite,
    /// or has T_surface past a threshold it had not reached: an event inside
    /// the step, to be located rather than stepped over.
    fn crosses_event(&self, s: &PathState) -> bool {
        if !(s.a > self.plan.model.a_min && s.v.is_finite()) {
            return true;
        }
        let Some(th) = self.thermal() else {
            return false;
        };
        let ts = th.surface_temperature(&s.temps);
        (!s.reached[MELTING] && ts >= th.mat.tm)
            || self
                .plan
                .scene
                .output
                .t_ign
                .is_some_and(|thr| !s.reached[IGNITION] && ts >= thr)
    }

    /// Dissipated power of the isothermal model (W): a^2 |v| 2 int s dr/r.
    fn iso_dissipation(&self, f: &Forces<f64>, a: f64, v: f64) -> f64 {
        let mass = 1.0 / self.plan.model.shell(a).inv_m;
        4.0 * PI * a * a * v.abs() * (f.friction + f.damping * v.abs()) * mass
    }

    fn step(&self, s: &mut PathState, t: f64, h: f64, dw: f64, p0: f64, p1: f64) {
        if let PathModel::Quasi(q) = self.model {
            let (mu0, sd0) = q.drift_diffusion(s.a, p0);
            let a_pred = s.a + mu0 * h + sd0 * dw;
            let a_new = if self.plan.method == Method::Heun && a_pred > self.plan.model.a_min {
                // Deterministic Heun (the plan allows it only without noise).
                let (mu1, _) = q.drift_diffusion(a_pred, p1);
                s.a + 0.5 * (mu0 + mu1) * h
            } else {
                a_pred
            };
            let v = (a_new - s.a) / h;
            s.work += -4.0 * PI * s.a * s.a * v * h * 0.5 * (p0 + p1);
            s.v = v;
            s.a = a_new;
            let _ = t;
            return;
        }
        let mut heat0 = std::mem::take(&mut s.scratch[0]);
        let f0 = self.rates(s.a, s.v, p0, &s.temps, &mut heat0);
        let hr = h;
        let old = (s.a, s.v);
        match self.plan.method {
            Method::Euler => {
                let v = (s.v + f0.drift(s.v) * hr + f0.noise * dw).coulomb(f0.friction * hr);
                s.a += s.v * hr;
                s.work += -4.0 * PI * old.0 * old.0 * old.1 * p0 * hr;
                // Stratonovich: the velocity at the step's midpoint.
                s.noise_work += self.wall_mass(old.0) * f0.noise * 0.5 * (old.1 + v) * dw;
                if matches!(self.model, PathModel::Isothermal) {
                    s.heat += self.iso_dissipation(&f0, old.0, old.1) * hr;
                }
                for (t, r) in s.temps.iter_mut().zip(&heat0) {
                    *t += r * hr;
                }
                s.v = v;
            }
            Method::Platen15 => unreachable!("the plan refuses platen15 for per-path variants"),
            Method::Auto => unreachable!("the plan resolves method = \"auto\""),
            Method::Implicit => {
                let w = s.v + f0.accel * hr + f0.noise * dw;
                let v = w.coulomb(f0.friction * hr) / (1.0 + f0.damping * hr);
                s.a += v * hr;
                s.work += -4.0 * PI * old.0 * old.0 * v * p0 * hr;
                s.noise_work += self.wall_mass(old.0) * f0.noise * 0.5 * (old.1 + v) * dw;
                // Heating at the new (damped) velocity: the step's motion.
                match self.model {
                    PathModel::Isothermal => {
                        s.heat += self.iso_dissipation(&f0, old.0, v) * hr;
                    }
                    PathModel::Shells(th) => {
                        th.rates(old.0, v, p0, &s.temps, &mut heat0);
                        for (t, r) in s.temps.iter_mut().zip(&heat0) {
                            *t += r * hr;
                        }
                    }
                    _ => {}
                }
                s.v = v;
            }
            Method::Heun => {
                let v_pred = (s.v + f0.drift(s.v) * hr + f0.noise * dw).coulomb(f0.friction * hr);
                let a_pred = s.a + s.v * hr;
                if a_pred <= self.plan.model.a_min {
                    // Outside the domain, where the rates are singular: end
                    // with the Euler step, which the collapse interpolates.
                    s.a = a_pred;
                    s.v = v_pred;
                    s.pred = (a_pred, v_pred);
                    s.work += -4.0 * PI * old.0 * old.0 * old.1 * p0 * hr;
                    s.noise_work += self.wall_mass(old.0) * f0.noise * 0.5 * (old.1 + v_pred) * dw;
                    if matches!(self.model, PathModel::Isothermal) {
                        s.heat += self.iso_dissipation(&f0, old.0, old.1) * hr;
                    }
                    for (t, r) in s.temps.iter_mut().zip(&heat0) {
                        *t += r * hr;
                    }
                    s.scratch[0] = heat0;
                    return;
                }
                let mut t_pred = std::mem::take(&mut s.scratch[1]);
                t_pred.clear();
                match self.model {
                    PathModel::ClosedForm(th) => {
                        t_pred.resize(s.temps.len(), 0.0);
                        self.closed_form(th, a_pred, &mut t_pred);
                    }
                    _ => t_pred.extend(s.temps.iter().zip(&heat0).map(|(t, r)| t + r * hr)),
                }
                let mut heat1 = std::mem::take(&mut s.scratch[2]);
                let f1 = self.rates(a_pred, v_pred, p1, &t_pred, &mut heat1);
                let v = (s.v
                    + 0.5 * (f0.drift(s.v) + f1.drift(v_pred)) * hr
                    + 0.5 * (f0.noise + f1.noise) * dw)
                    .coulomb(0.5 * (f0.friction + f1.friction) * hr);
                s.a += 0.5 * (s.v + v_pred) * hr;
                s.work +=
                    -2.0 * PI * (old.0 * old.0 * old.1 * p0 + a_pred * a_pred * v_pred * p1) * hr;
                let gain =
                    0.5 * (self.wall_mass(old.0) * f0.noise + self.wall_mass(a_pred) * f1.noise);
                s.noise_work += gain * 0.5 * (old.1 + v) * dw;
                if matches!(self.model, PathModel::Isothermal) {
                    s.heat += 0.5
                        * (self.iso_dissipation(&f0, old.0, old.1)
                            + self.iso_dissipation(&f1, a_pred, v_pred))
                        * hr;
                }
                for ((t, r0), r1) in s.temps.iter_mut().zip(&heat0).zip(&heat1) {
                    *t += 0.5 * (r0 + r1) * hr;
                }
                s.t_gap = s
                    .temps
                    .iter()
                    .zip(&t_pred)
                    .fold(0.0, |m, (t, p)| f64::max(m, (t - p).abs() / t.abs()));
                s.pred = (a_pred, v_pred);
                s.v = v;
                s.scratch[1] = t_pred;
                s.scratch[2] = heat1;
            }
        }
        s.scratch[0] = heat0;
    }

    fn heat(&self, s: &PathState) -> f64 {
        match self.thermal() {
            Some(th) => th.heat(&s.temps),
            None => s.heat,
        }
    }

    fn kinetic(&self, s: &PathState) -> f64 {
        match self.model {
            PathModel::Quasi(_) => 0.0,
            _ if !s.alive => s.impact,
            _ => kinetic_energy(&self.plan.model, s.a, s.v),
        }
    }

    fn observe(&self, s: &PathState, p: f64, var: Var) -> f64 {
        let th = self.thermal();
        match var {
            Var::TSurface => th.map_or(self.plan.scene.physics.t0, |t| {
                t.surface_temperature(&s.temps)
            }),
            Var::TMax => s
                .temps
                .iter()
                .copied()
                .fold(self.plan.scene.physics.t0, f64::max),
            Var::HotspotRadius => match th {
                Some(t) => t.hotspot_radius(s.a, &s.temps, self.plan.hotspot_t),
                None => s.a,
            },
            Var::Heat => self.heat(s),
            Var::Kinetic => self.kinetic(s),
            Var::Work => s.work,
            Var::NoiseWork => s.noise_work,
            Var::Balance => s.work + s.noise_work - self.kinetic(s) - self.heat(s),
            Var::Steps => s.counts.accepted as f64,
            Var::Rejected => s.counts.rejected as f64,
            _ => self.plan.model.observe(s.a, s.v, p, var),
        }
    }

    fn record(&self, path: u64, s: &PathState, k: usize, rec: &mut Recorder<'_>) -> Result<()> {
        if !s.alive && self.plan.collapsed == Collapsed::Drop {
            return Ok(());
        }
        let p = self.plan.grid.pressure[k];
        for (vi, &var) in self.plan.vars.iter().enumerate() {
            let x = self.observe(s, p, var);
            if !x.is_finite() {
                return Err(Error::NonFinite {
                    path,
                    t: self.plan.grid.times[k],
                    what: format!("{} = {x} at a = {:e} m, v = {:e} m/s", var.name(), s.a, s.v),
                    limit: self.plan.stability.dt_limit_at_a0,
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
        s: &mut PathState,
        t: f64,
        h: f64,
        rec: &mut Recorder<'_>,
    ) {
        let Some(th) = self.thermal() else { return };
        let ts = th.surface_temperature(&s.temps);
        let thresholds = [
            (MELTING, Some(th.mat.tm)),
            (IGNITION, self.plan.scene.output.t_ign),
        ];
        for (e, thr) in thresholds {
            let Some(thr) = thr else { continue };
            if !s.reached[e] && ts >= thr {
                s.reached[e] = true;
                let f = if ts > s.t_surface {
                    ((thr - s.t_surface) / (ts - s.t_surface)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                rec.event(path, e, t + f * h);
            }
        }
        s.t_surface = ts;
    }

    /// A step, with the closed-form temperatures of its end state.
    fn full_step(&self, s: &mut PathState, t: f64, h: f64, dw: f64, p0: f64, p1: f64) {
        self.step(s, t, h, dw, p0, p1);
        if let PathModel::ClosedForm(th) = self.model {
            let mut temps = std::mem::take(&mut s.temps);
            self.closed_form(th, s.a.max(self.plan.model.a_min), &mut temps);
            s.temps = temps;
        }
    }

    /// After the step [t, t + h] from `before`: collapse (false: the path
    /// ends), a non-finite state (an error), or the temperature events.
    fn settle(
        &self,
        path: u64,
        s: &mut PathState,
        before: &Committed,
        t: f64,
        h: f64,
        rec: &mut Recorder<'_>,
    ) -> Result<bool> {
        let plan = self.plan;
        let a_min = plan.model.a_min;
        if s.a <= a_min {
            // The path stops at the crossing a = a_min (MODEL.md): its
            // temperatures and energies there, linear in a within the step,
            // which the caller has refined until it is short.
            let frac = ((before.a - a_min) / (before.a - s.a)).clamp(0.0, 1.0);
            let at = |x0: f64, x1: f64| x0 + frac * (x1 - x0);
            let v = at(before.v, s.v);
            s.work = at(before.work, s.work);
            s.noise_work = at(before.noise_work, s.noise_work);
            s.heat = at(before.heat, s.heat);
            for (x, x0) in s.temps.iter_mut().zip(&before.temps) {
                *x = at(*x0, *x);
            }
            s.impact = kinetic_energy(&plan.model, a_min, v);
            self.temperature_events(path, s, t, frac * h, rec);
            rec.event(path, COLLAPSE, t + frac * h);
            s.alive = false;
            // Frozen at the collapse radius, with the impact energy kept.
            s.a = a_min;
            s.v = 0.0;
            return Ok(false);
        }
        let thin = plan.model.thin_cube();
        if !(s.a.is_finite() && s.v.is_finite() && s.a * s.a * s.a < thin) {
            return Err(Error::NonFinite {
                path,
                t: t + h,
                what: super::iso_lanes::unbounded(s.a, s.v, thin),
                limit: plan.stability.dt_limit_at_a0,
            });
        }
        self.temperature_events(path, s, t, h, rec);
        Ok(true)
    }

    /// The base step from `t` by `adaptive::walk` on the Brownian path below
    /// it, from the committed state.
    #[allow(clippy::too_many_arguments)]
    fn walk(
        &self,
        path: u64,
        s: &mut PathState,
        committed: &mut Committed,
        seg: &crate::scene::plan::Segment,
        noise: &PathBrownian,
        w: Walk,
        rec: &mut Recorder<'_>,
    ) -> Result<()> {
        let mut refiner = noise.refiner(seg.h);
        let mut counts = s.counts;
        let mut st = PathStepper {
            pp: self,
            path,
            s,
            // Moved in and back: no allocation per base step.
            committed: std::mem::take(committed),
            load: seg.load,
            tol: w.tol,
            rec,
            failure: None,
            locate: w.locate,
        };
        adaptive::walk(
            &mut st,
            w.t,
            seg.h,
            &w.tol,
            &mut refiner,
            w.level,
            &mut counts,
        );
        let failure = st.failure.take();
        *committed = st.committed;
        s.counts = counts;
        failure.map_or(Ok(()), Err)
    }

    fn simulate_path(&self, path: u64, rec: &mut Recorder<'_>) -> Result<()> {
        let plan = self.plan;
        let stochastic = plan.paths > 1 || !plan.noise_free();
        let mut noise = PathBrownian::new(plan.scene.solver.brownian, plan.seed, path)
            .with_substeps(plan.substeps);
        let n = self.thermal().map_or(0, |t| t.cells.len());
        let mut s = PathState {
            a: plan.model.a0,
            v: 0.0,
            temps: vec![plan.scene.physics.t0; n],
            work: 0.0,
            noise_work: 0.0,
            heat: 0.0,
            alive: true,
            impact: 0.0,
            t_surface: plan.scene.physics.t0,
            reached: [false; 3],
            scratch: std::array::from_fn(|_| Vec::with_capacity(n)),
            pred: (0.0, 0.0),
            t_gap: 0.0,
            counts: Counts::default(),
        };
        let tol = plan
            .adaptive
            .filter(|_| !matches!(self.model, PathModel::Quasi(_)));
        let mut committed = Committed {
            a: s.a,
            v: s.v,
            work: 0.0,
            noise_work: 0.0,
            heat: 0.0,
            temps: s.temps.clone(),
        };
        if plan.grid.record_initial {
            self.record(path, &s, 0, rec)?;
        }
        for (si, seg) in plan.grid.segments.iter().enumerate() {
            rec.check_cancel()?;
            if stochastic {
                noise.start_segment(si, seg.h * seg.steps as f64, seg.steps);
            }
            for j in 0..seg.steps {
                if !s.alive {
                    break;
                }
                let t = seg.t0 + j as f64 * seg.h;
                let dw = if stochastic {
                    noise.increment(seg.h, seg.sqrt_h)
                } else {
                    0.0
                };
                let (p0, p1) = (seg.load.at(t), seg.load.at(t + seg.h));
                if let Some(mut tol) = tol {
                    tol.locate_level = noise.refine_levels().max(tol.max_level);
                    committed.save(&s);
                    let walk = Walk {
                        t,
                        tol,
                        level: 0,
                        locate: false,
                    };
                    self.walk(path, &mut s, &mut committed, seg, &noise, walk, rec)?;
                    continue;
                }
                committed.save(&s);
                self.full_step(&mut s, t, seg.h, dw, p0, p1);
                if !self.crosses_event(&s) {
                    s.counts.accepted += 1;
                    self.settle(path, &mut s, &committed, t, seg.h, rec)?;
                    continue;
                }
                // An event inside the step: halve it on the same Brownian
                // path until the crossing step is 2^-levels of it.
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
                self.walk(path, &mut s, &mut committed, seg, &noise, walk, rec)?;
            }
            if let Some(k) = seg.record {
                self.record(path, &s, k, rec)?;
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
        let plan = self.plan;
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
            self.simulate_path(path, rec)?;
        }
        Ok(())
    }
}
