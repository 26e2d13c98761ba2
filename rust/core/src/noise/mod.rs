//! The random stress and how it enters the force balance. The model adds
//! `gain * dW` to the integrated stress 2 int s dr/r (Pa); dW is a standard
//! Wiener increment (s^0.5). Noise does no heating.

use crate::lanes::Real;
use crate::scene::{Noise, Spatial};

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum NoiseGain {
    /// No noise: the ensemble is one deterministic path.
    None,
    /// xi(r, t) = sigma dW/dt across the shell: gain = 2 ln(b/a) sigma.
    Uniform { sigma: f64 },
    /// xi independent at every radius: gain = 2 sigma sqrt(1/a - 1/b).
    White { sigma: f64 },
}

impl NoiseGain {
    pub fn new(n: &Noise) -> Self {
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
            NoiseGain::Uniform { sigma } => R::splat(2.0 * sigma) * ln_ba,
            // 1/a - 1/b = (1 - a/b)/a, with 1 - a/b = -expm1(-ln(b/a)).
            NoiseGain::White { sigma } => R::splat(2.0 * sigma) * (-((-ln_ba).exp_m1() / a)).sqrt(),
        }
    }
}
