//! The noise of the stochastic flow rule d eps_p = ... + sigma_xi dW, dW a
//! symmetric-tensor Wiener increment. Six standard normals z per step make
//! one increment; the structure decides its covariance (all per unit time):
//!
//! - isotropic: <dW_ij dW_kl> = (d_ik d_jl + d_il d_jk)/2 dt (diagonal
//!   variance dt, off-diagonal dt/2);
//! - deviatoric: P^dev_ijkl dt = [(d_ik d_jl + d_il d_jk)/2 - d_ij d_kl/3] dt
//!   (trace free: plastic incompressibility kept);
//! - normal_plane: (I^sym - n (x) n) dt with n = (dg/dtau)/|dg/dtau|: no
//!   component along the flow direction, so it tilts the direction only
//!   (isotropic where dg/dtau = 0).
//!
//! The strength sigma_xi (s^-1/2) is constant, or sigma0 (|stress rate| /
//! rate_ref)^m; the gate multiplies it by 1 (always), by 1 where f >= 0 and 0
//! elsewhere (yielding), or by sqrt(lambda / lambda_ref) (rate: the variance
//! grows in proportion to the plastic rate).

use super::tensor::{Sym, ddot, from_voigt, identity, trace};
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Structure {
    Isotropic,
    Deviatoric,
    NormalPlane,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Gating {
    Always,
    Yielding,
    /// lambda_ref (1/s).
    Rate {
        lambda_ref: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Strength {
    /// sigma (s^-1/2).
    Constant { sigma: f64 },
    /// sigma (s^-1/2) at |stress rate| = rate_ref (Pa/s), exponent m.
    StressRate { sigma: f64, rate_ref: f64, m: f64 },
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FlowNoise {
    pub structure: Structure,
    pub gating: Gating,
    pub strength: Strength,
}

/// sqrt(1/2): the standard deviation of an off-diagonal isotropic component per sqrt(dt).
const HALF_SQRT: f64 = std::f64::consts::FRAC_1_SQRT_2;

impl FlowNoise {
    /// sigma_xi (s^-1/2) at the given loading stress rate magnitude (Pa/s).
    #[inline]
    pub fn strength(&self, stress_rate: f64) -> f64 {
        match self.strength {
            Strength::Constant { sigma } => sigma,
            Strength::StressRate { sigma, rate_ref, m } => {
                sigma * (stress_rate.abs() / rate_ref).powf(m)
            }
        }
    }

    /// The gate factor (dimensionless) at yield function f (Pa) and rate lambda (1/s).
    #[inline]
    pub fn gate(&self, f: f64, lambda: f64) -> f64 {
        match self.gating {
            Gating::Always => 1.0,
            Gating::Yielding => {
                if f >= 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Gating::Rate { lambda_ref } => (lambda / lambda_ref).sqrt(),
        }
    }

    /// The increment dW for standard normals z and sqrt(h) (s^1/2); `normal`
    /// is dg/dtau (used by normal_plane only).
    /// The unit-strength tensor increment of the Wiener increments dw (one
    /// per Voigt component, s^0.5): shear components carry 1/sqrt 2 so the
    /// isotropic tensor has E[dW_ij dW_kl] = h (d_ik d_jl + d_il d_jk) / 2.
    #[inline]
    pub fn increment(&self, dw: &[f64; 6], normal: &Sym) -> Sym {
        let w = from_voigt([
            dw[0],
            dw[1],
            dw[2],
            HALF_SQRT * dw[3],
            HALF_SQRT * dw[4],
            HALF_SQRT * dw[5],
        ]);
        match self.structure {
            Structure::Isotropic => w,
            Structure::Deviatoric => w - (trace(&w) / 3.0) * identity(),
            Structure::NormalPlane => {
                let n2 = ddot(normal, normal);
                if n2 > 0.0 {
                    w - (ddot(normal, &w) / n2) * normal
                } else {
                    w
                }
            }
        }
    }

    /// The covariance <dW_ij dW_kl> / dt as a 6x6 matrix on Voigt components
    /// (the oracle of the tests and the docs).
    pub fn covariance(&self, normal: &Sym) -> [[f64; 6]; 6] {
        use super::tensor::VOIGT;
        let d = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
        let mut c = [[0.0; 6]; 6];
        let n2 = ddot(normal, normal);
        for (r, &(i, j)) in VOIGT.iter().enumerate() {
            for (s, &(k, l)) in VOIGT.iter().enumerate() {
                let iso = 0.5 * (d(i, k) * d(j, l) + d(i, l) * d(j, k));
                c[r][s] = match self.structure {
                    Structure::Isotropic => iso,
                    Structure::Deviatoric => iso - d(i, j) * d(k, l) / 3.0,
                    Structure::NormalPlane if n2 > 0.0 => {
                        iso - normal[(i, j)] * normal[(k, l)] / n2
                    }
                    Structure::NormalPlane => iso,
                };
            }
        }
        c
    }
}
