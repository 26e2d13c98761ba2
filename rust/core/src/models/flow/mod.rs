//! One step of the stochastic flow rule
//!     d eps_p = lambda dg/dtau dt + sigma_xi gate dW,  d kappa = lambda sqrt(2/3) |dg/dtau| dt,
//! under the three controls, by two schemes:
//!
//! - `euler`: Euler-Maruyama, everything at the start of the step. Exact in
//!   distribution under constant stress without hardening (the drift is then
//!   constant), any dt; unstable for dt above 2 / (stiffness rate).
//! - `implicit`: the drift at the end of the step (backward Euler), the noise
//!   explicit (strength, gate and structure at the start). The end stress is
//!   the trial stress minus Delta_gamma B, B the stress response to a unit
//!   plastic multiplier along dg/dtau; the scalar equation
//!   Delta_gamma = h lambda(tau(Delta_gamma), kappa + c Delta_gamma) is
//!   monotone and bracketed by [0, h lambda(trial)], and is solved to rounding.
//!   For eta_v -> 0 it is the radial return mapping of rate-independent
//!   plasticity, stable at any dt.
//!
//! The mixed (triaxial) control is solved exactly each step: shear stresses
//! stay 0 (the shear strains follow the plastic ones), the lateral stresses
//! stay -p_c (the lateral elastic strains are -nu times the axial one), and
//! sigma_zz changes by E (d eps_zz - d eps_p_zz).
//!
//! The plastic work is the left-point (Ito) sum W_p = sum tau_n : d eps_p.

pub mod loading;
pub mod noise;
pub mod perzyna;
pub mod potential;
pub mod tensor;
pub mod yield_surface;

use super::loading::Linear;
use super::{Model, Structure as NoiseStructure};
use loading::{Control, Elastic};
use noise::{FlowNoise, Strength};
use perzyna::Perzyna;
use potential::Potential;
use serde::Serialize;
use tensor::{Sym, ddot, deviator, identity};
use yield_surface::{Invariants, YieldSurface};

const SQRT_2_3: f64 = 0.816_496_580_927_726;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlowMethod {
    Euler,
    Implicit,
}

impl FlowMethod {
    /// Strong order: 1 when the noise increment does not depend on the state
    /// (`additive`: constant strength, gating always, isotropic or deviatoric
    /// structure; or no noise), else 1/2 (state-dependent noise: both schemes
    /// take the noise explicitly, Euler-Maruyama style). Measured in
    /// tests/flow_convergence.rs.
    pub fn strong_order(self, additive: bool) -> f64 {
        match (self, additive) {
            (FlowMethod::Euler | FlowMethod::Implicit, true) => 1.0,
            (FlowMethod::Euler | FlowMethod::Implicit, false) => 0.5,
        }
    }

    /// Weak order (moments of smooth functionals, smooth coefficients): 1 for
    /// both; one drift evaluation per step cannot do better.
    pub fn weak_order(self) -> f64 {
        match self {
            FlowMethod::Euler | FlowMethod::Implicit => 1.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct FlowModel {
    pub yield_surface: YieldSurface,
    pub potential: Potential,
    pub perzyna: Perzyna,
    pub noise: Option<FlowNoise>,
    pub control: Control,
}

/// The state of one path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Plastic strain (dimensionless).
    pub eps_p: Sym,
    /// Total strain (dimensionless; stress control: C^-1 : tau + eps_p when
    /// elastic constants are given, else eps_p).
    pub eps: Sym,
    /// Stress (Pa).
    pub tau: Sym,
    /// Hardening variable (equivalent plastic strain of the drift).
    pub kappa: f64,
    /// Plastic work per unit volume (J/m^3 = Pa).
    pub w_p: f64,
}

/// The drift of the last state seen, for `step_euler_with`.
#[derive(Debug, Clone, Copy, Default)]
pub struct DriftCache {
    valid: bool,
    tau: Sym,
    kappa: f64,
    f: f64,
    lam: f64,
    n: Sym,
    n_norm: f64,
}

/// The rates at one stage: the drift (cached while the stress stands
/// still) and the noise strength there.
#[derive(Debug, Clone, Copy, Default)]
pub struct FlowRates {
    pub cache: DriftCache,
    /// sigma_xi times the gate (1).
    pub gain: f64,
}

/// The flow rule's controls are functions of time: the pore's load piece
/// has no part in them.
pub const NO_LOAD: Linear = Linear { c0: 0.0, c1: 0.0 };

/// What a step also reports (for outputs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// The plastic increment of the step.
    pub d_eps_p: Sym,
}

impl FlowModel {
    pub fn initial(&self) -> State {
        let tau = match &self.control {
            Control::Stress(p) => p.at(0.0),
            Control::Strain { path, elastic } => elastic.stress(&path.at(0.0)),
            Control::Triaxial { confining, .. } => -confining * identity(),
        };
        let eps = match &self.control {
            Control::Strain { path, .. } => path.at(0.0),
            _ => Sym::zeros(),
        };
        State {
            eps_p: Sym::zeros(),
            eps,
            tau,
            kappa: 0.0,
            w_p: 0.0,
        }
    }

    #[inline]
    pub fn f(&self, tau: &Sym, kappa: f64) -> f64 {
        self.yield_surface.value(tau, kappa)
    }

    /// dg/dtau at tau.
    #[inline]
    pub fn normal(&self, tau: &Sym) -> Sym {
        self.potential.gradient(&self.yield_surface, tau)
    }

    /// lambda (1/s) at (tau, kappa).
    #[inline]
    pub fn lambda(&self, tau: &Sym, kappa: f64) -> f64 {
        self.perzyna.rate(self.f(tau, kappa))
    }

    /// (f, lambda, dg/dtau) at (tau, kappa), from one set of invariants.
    #[inline]
    pub fn drift(&self, tau: &Sym, kappa: f64) -> (f64, f64, Sym) {
        let inv = Invariants::of(tau);
        let f = self.yield_surface.value_of(&inv, kappa);
        let n = self.potential.gradient_of(&self.yield_surface, &inv);
        (f, self.perzyna.rate(f), n)
    }

    /// The noise strength sigma_xi (1) at t, gated by the state's yield
    /// function f and rate lambda; 0 without noise.
    #[inline]
    fn noise_gain(&self, f: f64, lam: f64, t: f64) -> f64 {
        match &self.noise {
            None => 0.0,
            Some(nz) => {
                let strength = match nz.strength {
                    Strength::Constant { sigma } => sigma,
                    Strength::StressRate { .. } => nz.strength(self.control.stress_rate(t)),
                };
                strength * nz.gate(f, lam)
            }
        }
    }

    /// The noise increment sigma_xi gate dW of a stage's rates.
    #[inline]
    fn noise_increment(&self, r: &FlowRates, dw: &[f64; 6]) -> Sym {
        match &self.noise {
            Some(nz) if r.gain != 0.0 => r.gain * nz.increment(dw, &r.cache.n),
            _ => Sym::zeros(),
        }
    }

    /// Update eps_p, W_p, tau and eps for a plastic increment d over a step
    /// ending at t1, under the control (explicit in d).
    #[inline]
    pub(crate) fn apply(&self, s: &mut State, t1: f64, d: &Sym) {
        s.w_p += ddot(&s.tau, d);
        s.eps_p += d;
        match &self.control {
            Control::Stress(p) => {
                s.tau = p.at(t1);
                s.eps = s.eps_p;
            }
            Control::Strain { path, elastic } => {
                s.eps = path.at(t1);
                s.tau = elastic.stress(&(s.eps - s.eps_p));
            }
            Control::Triaxial { rate, elastic, .. } => {
                let ez = -rate * t1;
                let de_zz = (ez - s.eps[(2, 2)]) - d[(2, 2)];
                triaxial_update(s, elastic, d, de_zz, ez);
            }
        }
    }

    /// The drift-implicit step from the rates `r0` at s: the plastic drift at
    /// the end of the step (the return mapping), the noise at the start.
    fn return_mapping(&self, s: &mut State, r0: &FlowRates, t: f64, h: f64, dw: &[f64; 6]) {
        let xi = self.noise_increment(r0, dw);
        let t1 = t + h;
        // Trial stress (noise applied elastically) and the response B.
        let (trial, elastic) = match &self.control {
            Control::Stress(p) => (p.at(t1), None),
            Control::Strain { path, elastic } => (
                elastic.stress(&(path.at(t1) - s.eps_p - xi)),
                Some(*elastic),
            ),
            Control::Triaxial { rate, elastic, .. } => {
                let mut tr = s.tau;
                let de_zz = (-rate * t1 - s.eps[(2, 2)]) - xi[(2, 2)];
                tr[(2, 2)] += elastic.young() * de_zz;
                (tr, Some(*elastic))
            }
        };
        let n = self.normal(&trial);
        let b = match (&self.control, elastic) {
            (Control::Strain { .. }, Some(el)) => el.stress(&n),
            (Control::Triaxial { .. }, Some(el)) => {
                let mut b = Sym::zeros();
                b[(2, 2)] = el.young() * n[(2, 2)];
                b
            }
            _ => Sym::zeros(),
        };
        let c = SQRT_2_3 * n.norm();
        // Past the apex the deviator would reverse: the return stops at s = 0
        // (dev B is parallel to the trial deviator for these surfaces).
        let s_trial = deviator(&trial);
        let along = ddot(&s_trial, &deviator(&b));
        let dg_apex = if along > 0.0 {
            ddot(&s_trial, &s_trial) / along
        } else {
            f64::INFINITY
        };
        // Under strain control the volumetric return continues past the apex;
        // under the triaxial control B acts on sigma_zz alone and stops there.
        let (b_dev, b_vol) = match &self.control {
            Control::Strain { .. } => (deviator(&b), b - deviator(&b)),
            _ => (b, Sym::zeros()),
        };
        let stress_at = |dg: f64| -> Sym { trial - dg.min(dg_apex) * b_dev - dg * b_vol };
        let resid = |dg: f64| dg - h * self.lambda(&stress_at(dg), s.kappa + c * dg);
        let hi0 = h * self.lambda(&trial, s.kappa);
        let dg = if hi0 <= 0.0 {
            0.0
        } else {
            solve_bracketed(resid, 0.0, hi0)
        };
        let tau1 = stress_at(dg);
        s.kappa += c * dg;
        let tau0 = s.tau;
        // The plastic increment consistent with the end stress.
        let d = match (&self.control, elastic) {
            (Control::Stress(_), _) => dg * n + xi,
            (Control::Strain { .. }, _) if dg == 0.0 => xi,
            (Control::Strain { path, .. }, Some(el)) => {
                let eps1 = path.at(t1);
                eps1 - el.strain(&tau1) - s.eps_p
            }
            (Control::Triaxial { rate, .. }, Some(el)) => {
                let mut d = dg * n + xi;
                let d_eps_zz = -rate * t1 - s.eps[(2, 2)];
                d[(2, 2)] = d_eps_zz - (tau1[(2, 2)] - tau0[(2, 2)]) / el.young();
                d
            }
            _ => dg * n + xi,
        };
        s.w_p += ddot(&tau0, &d);
        s.eps_p += d;
        match &self.control {
            Control::Stress(_) => {
                s.tau = tau1;
                s.eps = s.eps_p;
            }
            Control::Strain { path, .. } => {
                s.eps = path.at(t1);
                s.tau = tau1;
            }
            Control::Triaxial { rate, elastic, .. } => {
                let de_zz = (tau1[(2, 2)] - tau0[(2, 2)]) / elastic.young();
                triaxial_update(s, elastic, &d, de_zz, -rate * t1);
            }
        }
    }

    /// The stiffness rate of the explicit scheme (1/s) at overstress f (Pa):
    /// d lambda/d f times the rate at which plastic flow lowers f (the
    /// elastic response plus hardening). Euler is stable for h < 2 / rate.
    pub fn stiffness_rate(&self, f: f64) -> f64 {
        // A representative state off the apex: triaxial compression for the
        // triaxial test, pure shear otherwise (the J2 and Drucker-Prager
        // families give the same value on every meridian off the apex).
        let tau = match &self.control {
            Control::Triaxial { .. } => {
                let mut t = -identity();
                t[(2, 2)] = -2.0;
                t
            }
            _ => {
                let mut t = Sym::zeros();
                t[(0, 1)] = 1.0;
                t[(1, 0)] = 1.0;
                t
            }
        };
        let n = self.normal(&tau);
        let df = self.yield_surface.gradient(&tau);
        let elastic = match &self.control {
            Control::Stress(_) => 0.0,
            Control::Strain { elastic, .. } => ddot(&df, &elastic.stress(&n)),
            Control::Triaxial { elastic, .. } => df[(2, 2)] * elastic.young() * n[(2, 2)],
        };
        let hard = self.yield_surface.hardening() * SQRT_2_3 * n.norm();
        self.perzyna.slope(f) * (elastic + hard).max(0.0)
    }
}

impl FlowModel {
    /// Whether the noise increment is free of the state: constant strength,
    /// always on, isotropic or deviatoric (or no noise).
    pub fn additive_noise(&self) -> bool {
        match self.noise {
            None => true,
            Some(n) => {
                n.gating == noise::Gating::Always
                    && matches!(n.strength, Strength::Constant { .. })
                    && n.structure != noise::Structure::NormalPlane
            }
        }
    }
}

/// The flow rule on the solvers: d eps_p = lambda n dt + sigma_xi gate dW,
/// kappa with it, then the control's stress and strain at the step's end.
impl Model<f64> for FlowModel {
    type State = State;
    type Rates = FlowRates;
    type Dw = [f64; 6];

    fn structure(&self) -> NoiseStructure {
        NoiseStructure {
            wiener: 6,
            additive: self.additive_noise(),
            set_valued: false,
            second_order: false,
        }
    }

    fn blank_state(&self) -> State {
        self.initial()
    }

    fn blank_rates(&self) -> FlowRates {
        FlowRates::default()
    }

    #[inline]
    fn rates(&self, s: &State, t: f64, _p: f64, out: &mut FlowRates) {
        let hardening = self.yield_surface.hardening() != 0.0;
        let c = &mut out.cache;
        let fresh = c.valid && c.tau == s.tau && (!hardening || c.kappa == s.kappa);
        if !fresh {
            let (f, lam, n) = self.drift(&s.tau, s.kappa);
            *c = DriftCache {
                valid: true,
                tau: s.tau,
                kappa: s.kappa,
                f,
                lam,
                n,
                n_norm: n.norm(),
            };
        }
        out.gain = self.noise_gain(c.f, c.lam, t);
    }

    #[inline]
    fn combine(
        &self,
        s: &State,
        stages: &[(f64, &FlowRates)],
        t: f64,
        h: f64,
        dw: [f64; 6],
        _p1: f64,
        out: &mut State,
    ) {
        *out = *s;
        // A stage's plastic increment; kappa takes its drift part.
        let stage = |r: &FlowRates, kappa: &mut f64, w: f64| {
            let mut d = self.noise_increment(r, &dw);
            let c = &r.cache;
            if c.lam > 0.0 {
                d += (c.lam * h) * c.n;
                *kappa += w * (c.lam * h * SQRT_2_3 * c.n_norm);
            }
            d
        };
        let d = match stages {
            [(w, r)] if *w == 1.0 => stage(r, &mut out.kappa, 1.0),
            _ => stages.iter().fold(Sym::zeros(), |d, &(w, r)| {
                d + w * stage(r, &mut out.kappa, w)
            }),
        };
        self.apply(out, t + h, &d);
    }

    #[inline]
    fn implicit(
        &self,
        s: &State,
        r: &mut FlowRates,
        t: f64,
        _p0: f64,
        h: f64,
        dw: [f64; 6],
        _p1: f64,
        out: &mut State,
    ) {
        *out = *s;
        self.return_mapping(out, r, t, h, &dw);
    }

    fn any_inside(&self, _s: &State) -> bool {
        true
    }

    fn keep_outside(&self, _keep: &State, _out: &mut State) {}
}

/// Triaxial update for plastic increment d and axial elastic strain
/// increment de_zz: stresses, then strains (the lateral elastic strain is
/// -nu de_zz, the shear strains follow the plastic ones).
#[inline]
fn triaxial_update(s: &mut State, el: &Elastic, d: &Sym, de_zz: f64, ez: f64) {
    s.tau[(2, 2)] += el.young() * de_zz;
    let nu = el.poisson();
    let mut de = *d;
    de[(0, 0)] += -nu * de_zz;
    de[(1, 1)] += -nu * de_zz;
    s.eps += de;
    s.eps[(2, 2)] = ez;
}

/// The root of an increasing function r on [lo, hi] with r(lo) <= 0 <= r(hi)
/// (Illinois regula falsi; exact in one step for an affine r).
fn solve_bracketed(r: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let (mut rlo, mut rhi) = (r(lo), r(hi));
    if rlo >= 0.0 {
        return lo;
    }
    if rhi <= 0.0 {
        return hi;
    }
    let mut side = 0;
    for _ in 0..200 {
        let x = (lo * rhi - hi * rlo) / (rhi - rlo);
        let x = if x > lo && x < hi { x } else { 0.5 * (lo + hi) };
        let rx = r(x);
        if rx == 0.0 || (hi - lo) <= 4.0 * f64::EPSILON * hi.abs() {
            return x;
        }
        if rx < 0.0 {
            lo = x;
            rlo = rx;
            if side == -1 {
                rhi *= 0.5;
            }
            side = -1;
        } else {
            hi = x;
            rhi = rx;
            if side == 1 {
                rlo *= 0.5;
            }
            side = 1;
        }
        if rx.abs() <= 1e-15 * hi.abs() {
            return x;
        }
    }
    0.5 * (lo + hi)
}
