//! The random stress and how it enters the force balance. The model adds
//! `gain * dW` to the integrated stress 2 int s dr/r (Pa); dW is a standard
//! Wiener increment (s^0.5). Noise does no heating: the temperature equation
//! sees only the deterministic dissipation s : e of the sampled motion.

use crate::lanes::Real;
pub mod spec;

pub use spec::{Noise, NoiseKind, NoiseSpec, Spatial};

/// The scene's noise, resolved once by the plan at the initial temperature
/// and the material's viscosity there: the one value the isothermal gain,
/// the thermal field noise and the variant choice all take. Zero strengths
/// fold to `Noise::None` here, so "noise-free" has one definition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanNoise {
    noise: Noise,
    /// Initial temperature T0 (K).
    t0: f64,
    /// Viscosity eta(T0) (Pa s).
    eta: f64,
}

impl PlanNoise {
    pub fn new(noise: Noise, t0: f64, eta: f64) -> Self {
        let noise = match noise {
            Noise::Constant { sigma0: 0.0, .. } | Noise::Fdt { theta: 0.0 } => Noise::None,
            n => n,
        };
        PlanNoise { noise, t0, eta }
    }

    /// The resolved model (zero strengths folded to `None`).
    pub fn noise(&self) -> Noise {
        self.noise
    }

    /// No random stress at any temperature: one path stands for the ensemble.
    pub fn is_none(&self) -> bool {
        self.noise == Noise::None
    }

    /// The gain at uniform temperature T0 (the isothermal variants).
    pub fn gain(&self) -> NoiseGain {
        NoiseGain::new(&self.noise, self.t0, self.eta)
    }

    /// The model in words, with its strengths in SI units. A thermal plan
    /// evaluates the strength on the shell temperatures; an isothermal one
    /// at T0, where a fluctuation-dissipation strength can vanish with eta.
    pub fn describe(&self, thermal: bool) -> String {
        let unit = |spatial| match spatial {
            Spatial::White => ("white", "Pa m^0.5 s^0.5"),
            Spatial::Uniform => ("uniform", "Pa s^0.5"),
        };
        if !thermal && self.gain().is_none() {
            return "none (one deterministic path)".into();
        }
        match self.noise {
            Noise::None => "none (one deterministic path)".into(),
            Noise::Constant { sigma0, spatial } => {
                let (structure, unit) = unit(spatial);
                format!("{structure}, sigma0 = {sigma0:e} {unit}")
            }
            Noise::DraftFd {
                c_fd,
                sigma_m,
                spatial,
            } => format!(
                "draft fluctuation-dissipation ({}): c_fd = {c_fd:e}, sigma_m = {sigma_m:e} Pa s^0.5",
                unit(spatial).0
            ),
            Noise::Fdt { theta } => {
                format!("consistent fluctuation-dissipation: theta = {theta:e} J")
            }
        }
    }
}

/// The gain as a function of the pore radius alone: uniform temperature
/// (isothermal scenes), so every strength model has a closed form.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum NoiseGain {
    /// No noise: the ensemble is one deterministic path.
    None,
    /// xi(r, t) = sigma dW/dt across the shell: gain = 2 ln(b/a) sigma.
    Uniform { sigma: f64 },
    /// xi independent at every radius: gain = 2 sigma sqrt(1/a - 1/b).
    White { sigma: f64 },
    /// The draft's strength at uniform T0: sigma^2 = c_fd 2 T0 eta (b - a)
    /// + sigma_m^2, with the uniform or white structure.
    DraftFd {
        c_fd: f64,
        sigma_m: f64,
        /// 2 T0 eta(T0) (K Pa s).
        two_t_eta: f64,
        white: bool,
    },
    /// Random pressure with gain^2 = 2 theta eta (1/a^3 - 1/b^3) / pi.
    Fdt { theta: f64, eta: f64 },
}

impl NoiseGain {
    /// At uniform temperature T0 (K) with viscosity eta (Pa s).
    pub fn new(n: &Noise, t0: f64, eta: f64) -> Self {
        match *n {
            Noise::None => NoiseGain::None,
            Noise::Constant { sigma0: 0.0, .. } => NoiseGain::None,
            Noise::Constant {
                sigma0,
                spatial: Spatial::Uniform,
            } => NoiseGain::Uniform { sigma: sigma0 },
            Noise::Constant {
                sigma0,
                spatial: Spatial::White,
            } => NoiseGain::White { sigma: sigma0 },
            Noise::DraftFd { c_fd, sigma_m, .. } if c_fd * eta == 0.0 && sigma_m == 0.0 => {
                NoiseGain::None
            }
            Noise::DraftFd {
                c_fd,
                sigma_m,
                spatial,
            } => NoiseGain::DraftFd {
                c_fd,
                sigma_m,
                two_t_eta: 2.0 * t0 * eta,
                white: spatial == Spatial::White,
            },
            Noise::Fdt { theta } if theta * eta == 0.0 => NoiseGain::None,
            Noise::Fdt { theta } => NoiseGain::Fdt { theta, eta },
        }
    }

    pub fn is_none(&self) -> bool {
        matches!(self, NoiseGain::None)
    }

    /// Gain (Pa s^0.5) at pore radius a (m), given ln(b/a).
    #[inline(always)]
    pub fn gain<R: Real>(&self, a: R, ln_ba: R) -> R {
        match *self {
            NoiseGain::None => R::splat(0.0),
            NoiseGain::Uniform { sigma } => structure(false, R::splat(sigma), a, ln_ba),
            NoiseGain::White { sigma } => structure(true, R::splat(sigma), a, ln_ba),
            NoiseGain::DraftFd {
                c_fd,
                sigma_m,
                two_t_eta,
                white,
            } => {
                // b - a = a (b/a - 1) = a expm1(ln(b/a))
                let s2 =
                    R::splat(c_fd * two_t_eta) * a * ln_ba.exp_m1() + R::splat(sigma_m * sigma_m);
                structure(white, s2.sqrt(), a, ln_ba)
            }
            NoiseGain::Fdt { theta, eta } => {
                // 1/a^3 - 1/b^3 = (1 - (a/b)^3) / a^3
                let r = R::splat(1.0) / a;
                let span = -(R::splat(-3.0) * ln_ba).exp_m1() * r * r * r;
                (R::splat(2.0 * theta * eta / std::f64::consts::PI) * span).sqrt()
            }
        }
    }
}

/// The gain of a random stress of strength sigma with the uniform or white
/// spatial structure (MODEL.md section 1).
#[inline(always)]
pub fn structure<R: Real>(white: bool, sigma: R, a: R, ln_ba: R) -> R {
    if white {
        // 1/a - 1/b = (1 - a/b)/a, with 1 - a/b = -expm1(-ln(b/a)).
        R::splat(2.0) * sigma * (-((-ln_ba).exp_m1() / a)).sqrt()
    } else {
        R::splat(2.0) * sigma * ln_ba
    }
}
