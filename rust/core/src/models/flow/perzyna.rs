//! Perzyna overstress viscoplasticity: lambda = <f / f_ref>^m / eta_v (1/s),
//! with the Macaulay bracket <x> = max(x, 0).
//!
//! The draft's J2 law eps_p' = (1 / (2 eta)) <1 - k / sqrt(J2)> s (eta in
//! Pa s, k = sigma_y / sqrt(3) in Pa) is the case m = 1 with the von Mises
//! yield and associated flow: there dq/dtau = (3/2) s / q, so
//! lambda dq/dtau = (3 / (2 f_ref eta_v)) (1 - sigma_y / q) s, equal to the
//! draft's rate when f_ref eta_v = 3 eta.

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Perzyna {
    /// Viscous time (s).
    pub eta_v: f64,
    /// Rate exponent (dimensionless, > 0).
    pub m: f64,
    /// Reference overstress (Pa).
    pub f_ref: f64,
}

impl Perzyna {
    /// The draft's J2 law with viscosity eta (Pa s) on a von Mises surface of
    /// initial strength sigma_y (Pa): f_ref = sigma_y, eta_v = 3 eta / sigma_y.
    pub fn draft_j2(eta: f64, sigma_y: f64) -> Perzyna {
        Perzyna {
            eta_v: 3.0 * eta / sigma_y,
            m: 1.0,
            f_ref: sigma_y,
        }
    }

    /// The plastic multiplier lambda (1/s) at overstress f (Pa).
    #[inline]
    pub fn rate(&self, f: f64) -> f64 {
        if f <= 0.0 {
            0.0
        } else if self.m == 1.0 {
            f / (self.f_ref * self.eta_v)
        } else {
            (f / self.f_ref).powf(self.m) / self.eta_v
        }
    }

    /// d lambda / d f (1/(Pa s)).
    #[inline]
    pub fn slope(&self, f: f64) -> f64 {
        if f <= 0.0 {
            0.0
        } else if self.m == 1.0 {
            1.0 / (self.f_ref * self.eta_v)
        } else {
            self.m * (f / self.f_ref).powf(self.m - 1.0) / (self.f_ref * self.eta_v)
        }
    }
}
