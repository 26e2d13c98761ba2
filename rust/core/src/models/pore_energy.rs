//! The pore variants that carry more than (a, v), one path at a time, as
//! `Model`s: the inertial pore with its energies booked (work of P, work of
//! the random stress, heat, kinetic energy), with or without a temperature
//! field (stepped or in closed form), and the quasi-static SDE in a.
//!
//! The energies are state components, integrated by the scheme's own
//! quadrature of their rates, so the balance work + noise work = kinetic +
//! heat closes to the scheme's order: the work of P at rate -4 pi a^2 v P
//! (W), the random stress's M g v o dW (Stratonovich, v at the step's
//! midpoint), and for the isothermal pore the dissipation
//! 4 pi a^2 |v| (friction + damping |v|) / inv_m (W).

use super::pore_iso::PoreIso;
use super::pore_quasi::PoreQuasi;
use super::pore_thermal::{PoreThermal, cbrt, kinetic_energy};
use super::{Forces, Model, SecondOrder, StageForces, Structure};
use crate::lanes::Real;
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

impl PathModel {
    pub fn thermal(&self) -> Option<&PoreThermal> {
        match self {
            PathModel::Shells(t) | PathModel::ClosedForm(t) => Some(t),
            _ => None,
        }
    }
}

/// A path's state: radius a (m), velocity v (m/s), the field's temperatures
/// (K), and the energies booked so far (J per pore).
#[derive(Debug, Default, PartialEq)]
pub struct PoreState {
    pub a: f64,
    pub v: f64,
    pub temps: Vec<f64>,
    /// Work done by P (J).
    pub work: f64,
    /// Work done by the random stress, int M g v o dW (J).
    pub noise_work: f64,
    /// Heat of an isothermal path: the dissipated energy (J).
    pub heat: f64,
}

impl Clone for PoreState {
    fn clone(&self) -> Self {
        PoreState {
            temps: self.temps.clone(),
            ..*self
        }
    }

    /// Field by field, keeping the temperatures' allocation: this runs
    /// every step.
    fn clone_from(&mut self, o: &Self) {
        (self.a, self.v, self.work) = (o.a, o.v, o.work);
        (self.noise_work, self.heat) = (o.noise_work, o.heat);
        self.temps.clone_from(&o.temps);
    }
}

/// The rates at one stage.
#[derive(Debug, Clone, Default)]
pub struct PoreRates {
    pub stage: StageForces<f64>,
    /// The stage's radius (m) and load (Pa).
    pub a: f64,
    pub p: f64,
    /// Heating rates of the field (K/s); empty without a stepped field.
    pub heating: Vec<f64>,
    /// a^2 v p (m^3 Pa / s) and the power of P, -4 pi a^2 v p (W).
    pub a2vp: f64,
    pub power: f64,
    /// The random stress's gain on v times the wall mass, M g (kg m s^-1.5).
    pub gain: f64,
    /// Dissipated power of the isothermal pore (W).
    pub dissipation: f64,
    /// Quasi-static: the drift (m/s) and diffusion (m s^-0.5) of a.
    pub mu: f64,
    pub sd: f64,
}

/// A pore variant with its per-path state (see `PathModel`).
#[derive(Debug, Clone, Copy)]
pub struct PoreEnergy<'m> {
    pub iso: &'m PoreIso,
    pub kind: &'m PathModel,
}

impl<'m> PoreEnergy<'m> {
    pub fn new(iso: &'m PoreIso, kind: &'m PathModel) -> Self {
        PoreEnergy { iso, kind }
    }

    pub fn thermal(&self) -> Option<&'m PoreThermal> {
        self.kind.thermal()
    }

    /// The state at rest at a0 with the field at t0 (K).
    pub fn initial(&self, t0: f64) -> PoreState {
        PoreState {
            a: self.iso.a0,
            v: 0.0,
            temps: vec![t0; self.thermal().map_or(0, |t| t.cells.len())],
            ..PoreState::default()
        }
    }

    /// Effective mass of the shell M (kg), kinetic energy M v^2 / 2.
    fn wall_mass(&self, a: f64) -> f64 {
        4.0 * PI * a * a / self.iso.shell(a).inv_m
    }

    /// Dissipated power of the isothermal model (W): a^2 |v| 2 int s dr/r.
    fn iso_dissipation(&self, f: &Forces<f64>, a: f64, v: f64) -> f64 {
        let mass = 1.0 / self.iso.shell(a).inv_m;
        4.0 * PI * a * a * v.abs() * (f.friction + f.damping * v.abs()) * mass
    }

    /// Closed-form cell temperatures at radius a (K), clipped at Tm.
    fn closed_form(th: &PoreThermal, a: f64, out: &mut [f64]) {
        let k = th.mat.closed_form_exponent();
        let a3 = a * a * a;
        for (i, t) in out.iter_mut().enumerate() {
            let r = cbrt(a3 + th.cells.centres[i]);
            let ratio = (r / th.cells.r0[i]).min(1.0);
            *t = th.mat.tm - (th.mat.tm - th.t0) * Real::exp(k * Real::ln(ratio));
        }
    }

    /// Heat (J): stored in the field, or dissipated by the isothermal pore.
    pub fn heat(&self, s: &PoreState) -> f64 {
        match self.thermal() {
            Some(th) => th.heat(&s.temps),
            None => s.heat,
        }
    }

    /// Kinetic energy (J); the quasi-static pore has none.
    pub fn kinetic(&self, s: &PoreState) -> f64 {
        match self.kind {
            PathModel::Quasi(_) => 0.0,
            _ => kinetic_energy(self.iso, s.a, s.v),
        }
    }

    /// The state linear in a between `before` and `after` at the fraction
    /// `frac` of the step: where a path that crossed a = a_min stops.
    pub fn interpolate(before: &PoreState, after: &mut PoreState, frac: f64) {
        let at = |x0: f64, x1: f64| x0 + frac * (x1 - x0);
        after.v = at(before.v, after.v);
        after.work = at(before.work, after.work);
        after.noise_work = at(before.noise_work, after.noise_work);
        after.heat = at(before.heat, after.heat);
        for (x, x0) in after.temps.iter_mut().zip(&before.temps) {
            *x = at(*x0, *x);
        }
    }
}

/// The weighted sum over the stages of one quantity; one stage of weight 1
/// as it is, and the trapezoid as (x0 + x1) / 2 (weights 1/2 scale exactly).
#[inline]
fn sum(stages: &[(f64, &PoreRates)], part: impl Fn(&PoreRates) -> f64) -> f64 {
    match stages {
        [(w, r)] if *w == 1.0 => part(r),
        [(w0, r0), (w1, r1)] if *w0 == 0.5 && *w1 == 0.5 => 0.5 * (part(r0) + part(r1)),
        _ => stages.iter().map(|(w, r)| w * part(r)).sum(),
    }
}

impl Model<f64> for PoreEnergy<'_> {
    type State = PoreState;
    type Rates = PoreRates;
    type Dw = f64;

    fn structure(&self) -> Structure {
        let quasi = matches!(self.kind, PathModel::Quasi(_));
        Structure {
            wiener: 1,
            // The quasi-static diffusion depends on a, the noisy component.
            additive: !quasi,
            set_valued: !quasi,
            second_order: false,
        }
    }

    fn blank_state(&self) -> PoreState {
        self.initial(0.0)
    }

    fn blank_rates(&self) -> PoreRates {
        PoreRates {
            heating: Vec::with_capacity(self.thermal().map_or(0, |t| t.cells.len())),
            ..PoreRates::default()
        }
    }

    fn rates(&self, s: &PoreState, _t: f64, p: f64, out: &mut PoreRates) {
        out.a = s.a;
        out.p = p;
        if let PathModel::Quasi(q) = self.kind {
            (out.mu, out.sd) = q.drift_diffusion(s.a, p);
            return;
        }
        let (f, mass) = match self.kind {
            PathModel::Shells(th) => th.rates_and_mass(s.a, s.v, p, &s.temps, &mut out.heating),
            PathModel::ClosedForm(th) => {
                let fm = th.rates_and_mass(s.a, s.v, p, &s.temps, &mut out.heating);
                out.heating.clear();
                fm
            }
            _ => (self.iso.forces(s.a, s.v, p), self.wall_mass(s.a)),
        };
        // The energy path keeps no hint: its factors come from scratch.
        out.stage = StageForces {
            f,
            v: s.v,
            drift: f.drift(s.v),
            hint: f64::NAN,
        };
        out.a2vp = s.a * s.a * s.v * p;
        out.power = -4.0 * PI * s.a * s.a * s.v * p;
        out.gain = mass * f.noise;
        if matches!(self.kind, PathModel::Isothermal) {
            out.dissipation = self.iso_dissipation(&f, s.a, s.v);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn combine(
        &self,
        s: &PoreState,
        stages: &[(f64, &PoreRates)],
        _t: f64,
        h: f64,
        dw: f64,
        p1: f64,
        out: &mut PoreState,
    ) {
        if let PathModel::Quasi(_) = self.kind {
            let a = s.a + sum(stages, |r| r.mu) * h + sum(stages, |r| r.sd) * dw;
            let v = (a - s.a) / h;
            let p0 = stages[0].1.p;
            out.work = s.work + -4.0 * PI * s.a * s.a * v * h * 0.5 * (p0 + p1);
            (out.a, out.v) = (a, v);
            (out.noise_work, out.heat) = (s.noise_work, s.heat);
            out.temps.clear();
            return;
        }
        let v = (s.v + sum(stages, |r| r.stage.drift) * h + sum(stages, |r| r.stage.f.noise) * dw)
            .coulomb(sum(stages, |r| r.stage.f.friction) * h);
        out.a = s.a + sum(stages, |r| r.stage.v) * h;
        // The trapezoid's power rounds as -2 pi (x0 + x1) (-4 pi times half the
        // sum is the same real number).
        let power = match stages {
            [(w, r)] if *w == 1.0 => r.power,
            _ => -4.0 * PI * sum(stages, |r| r.a2vp),
        };
        out.work = s.work + power * h;
        // Stratonovich: the velocity at the step's midpoint.
        out.noise_work = s.noise_work + sum(stages, |r| r.gain) * 0.5 * (s.v + v) * dw;
        out.heat = s.heat + sum(stages, |r| r.dissipation) * h;
        out.v = v;
        match self.kind {
            PathModel::ClosedForm(th) => {
                out.temps.resize(s.temps.len(), 0.0);
                Self::closed_form(th, out.a.max(self.iso.a_min), &mut out.temps);
            }
            _ => {
                out.temps.resize(s.temps.len(), 0.0);
                let temps = out.temps.iter_mut().zip(&s.temps);
                match stages {
                    [(w, r)] if *w == 1.0 => {
                        for ((x, t), q) in temps.zip(&r.heating) {
                            *x = t + q * h;
                        }
                    }
                    [(w0, r0), (w1, r1)] if *w0 == 0.5 && *w1 == 0.5 => {
                        for (((x, t), q0), q1) in temps.zip(&r0.heating).zip(&r1.heating) {
                            *x = t + 0.5 * (q0 + q1) * h;
                        }
                    }
                    _ => {
                        for (i, (x, t)) in temps.enumerate() {
                            *x = t + sum(stages, |r| r.heating[i]) * h;
                        }
                    }
                }
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn implicit(
        &self,
        s: &PoreState,
        r: &mut PoreRates,
        t: f64,
        p0: f64,
        h: f64,
        dw: f64,
        p1: f64,
        out: &mut PoreState,
    ) {
        if let PathModel::Quasi(_) = self.kind {
            // No stiff linear part in a: the Euler step.
            return self.combine(s, &[(1.0, r)], t, h, dw, p1, out);
        }
        let f = r.stage.f;
        let w = s.v + f.accel * h + f.noise * dw;
        let v = w.coulomb(f.friction * h) / (1.0 + f.damping * h);
        out.a = s.a + v * h;
        out.work = s.work + -4.0 * PI * s.a * s.a * v * p0 * h;
        out.noise_work = s.noise_work + r.gain * 0.5 * (s.v + v) * dw;
        out.v = v;
        out.heat = s.heat;
        out.temps.clone_from(&s.temps);
        // Heating at the new (damped) velocity: the step's motion.
        match self.kind {
            PathModel::Isothermal => out.heat += self.iso_dissipation(&f, s.a, v) * h,
            PathModel::Shells(th) => {
                th.rates(s.a, v, p0, &s.temps, &mut r.heating);
                for (t, q) in out.temps.iter_mut().zip(&r.heating) {
                    *t += q * h;
                }
            }
            PathModel::ClosedForm(th) => {
                Self::closed_form(th, out.a.max(self.iso.a_min), &mut out.temps)
            }
            PathModel::Quasi(_) => {}
        }
    }

    fn any_inside(&self, s: &PoreState) -> bool {
        s.a > self.iso.a_min
    }

    fn keep_outside(&self, keep: &PoreState, out: &mut PoreState) {
        if keep.a <= self.iso.a_min {
            out.clone_from(keep);
        }
    }
}
