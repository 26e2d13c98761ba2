//! Yield functions f(tau, kappa) (Pa) and their gradients df/dtau.
//!
//! - von Mises with linear hardening: f = q - (sigma_y + H kappa);
//! - Drucker-Prager: f = sqrt(J2) + alpha I1 - (k + H kappa), with alpha and k
//!   given, or matched to a Mohr-Coulomb friction angle and cohesion on its
//!   outer (compression) or inner (extension) meridian.
//!
//! kappa is the equivalent plastic strain driven by the drift (dimensionless).

use super::tensor::{Sym, identity, trace};

/// sqrt(J2) below this fraction of |tau| counts as s = 0 (the cone apex,
/// where d sqrt(J2)/d tau = s / (2 sqrt(J2)) is undefined).
pub const APEX_TOL: f64 = 1e-12;

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Cone {
    /// Through the compression meridian of Mohr-Coulomb (circumscribes it).
    Outer,
    /// Through the extension meridian (inscribed in the compression corners).
    Inner,
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum YieldSurface {
    /// sigma_y (Pa), H (Pa).
    VonMises { sigma_y: f64, h: f64 },
    /// alpha (dimensionless), k (Pa), H (Pa).
    DruckerPrager { alpha: f64, k: f64, h: f64 },
}

/// Drucker-Prager (alpha, k) of a Mohr-Coulomb friction angle phi (rad) and
/// cohesion c (Pa): alpha = 2 sin(phi) / (sqrt(3) (3 -+ sin(phi))),
/// k = 6 c cos(phi) / (sqrt(3) (3 -+ sin(phi))), minus for the outer cone.
pub fn mohr_coulomb_match(phi: f64, c: f64, cone: Cone) -> (f64, f64) {
    let s = phi.sin();
    let d = 3.0_f64.sqrt()
        * match cone {
            Cone::Outer => 3.0 - s,
            Cone::Inner => 3.0 + s,
        };
    (2.0 * s / d, 6.0 * c * phi.cos() / d)
}

/// The invariants a step needs, computed once per state.
#[derive(Debug, Clone, Copy)]
pub struct Invariants {
    /// Deviator s (Pa).
    pub s: Sym,
    pub sqrt_j2: f64,
    pub i1: f64,
    /// s = 0 to rounding: sqrt(J2) <= APEX_TOL |tau|.
    pub apex: bool,
}

impl Invariants {
    #[inline]
    pub fn of(tau: &Sym) -> Invariants {
        let i1 = trace(tau);
        let mut s = *tau;
        let m = i1 / 3.0;
        for i in 0..3 {
            s[(i, i)] -= m;
        }
        let j2 = 0.5 * s.norm_squared();
        Invariants {
            s,
            sqrt_j2: j2.sqrt(),
            i1,
            apex: j2 <= APEX_TOL * APEX_TOL * tau.norm_squared(),
        }
    }

    /// d sqrt(J2)/d tau, 0 at the apex (see `d_sqrt_j2`).
    #[inline]
    pub fn d_sqrt_j2(&self) -> Sym {
        if self.apex || self.sqrt_j2 == 0.0 {
            Sym::zeros()
        } else {
            self.s / (2.0 * self.sqrt_j2)
        }
    }
}

/// sqrt(J2) and whether tau is at the apex (s = 0 to rounding).
#[inline]
pub fn sqrt_j2(tau: &Sym) -> (f64, bool) {
    let inv = Invariants::of(tau);
    (inv.sqrt_j2, inv.apex)
}

/// d sqrt(J2) / d tau = s / (2 sqrt(J2)); at s = 0 the least-norm
/// subgradient, 0, so that the apex has a defined (purely volumetric) normal.
#[inline]
pub fn d_sqrt_j2(tau: &Sym) -> Sym {
    Invariants::of(tau).d_sqrt_j2()
}

impl YieldSurface {
    /// f (Pa) from precomputed invariants.
    #[inline]
    pub fn value_of(&self, inv: &Invariants, kappa: f64) -> f64 {
        match *self {
            YieldSurface::VonMises { sigma_y, h } => {
                3.0_f64.sqrt() * inv.sqrt_j2 - (sigma_y + h * kappa)
            }
            YieldSurface::DruckerPrager { alpha, k, h } => {
                inv.sqrt_j2 + alpha * inv.i1 - (k + h * kappa)
            }
        }
    }

    /// df/dtau from precomputed invariants.
    #[inline]
    pub fn gradient_of(&self, inv: &Invariants) -> Sym {
        match *self {
            YieldSurface::VonMises { .. } => 3.0_f64.sqrt() * inv.d_sqrt_j2(),
            YieldSurface::DruckerPrager { alpha, .. } => inv.d_sqrt_j2() + alpha * identity(),
        }
    }

    /// f (Pa): > 0 outside the elastic domain.
    #[inline]
    pub fn value(&self, tau: &Sym, kappa: f64) -> f64 {
        self.value_of(&Invariants::of(tau), kappa)
    }

    /// df/dtau (dimensionless), defined everywhere (apex: subgradient).
    #[inline]
    pub fn gradient(&self, tau: &Sym) -> Sym {
        self.gradient_of(&Invariants::of(tau))
    }

    /// Hardening modulus H (Pa per unit kappa).
    pub fn hardening(&self) -> f64 {
        match *self {
            YieldSurface::VonMises { h, .. } | YieldSurface::DruckerPrager { h, .. } => h,
        }
    }

    /// The strength at kappa = 0 in the yield function's own measure (Pa):
    /// sigma_y (von Mises) or k (Drucker-Prager).
    pub fn strength(&self) -> f64 {
        match *self {
            YieldSurface::VonMises { sigma_y, .. } => sigma_y,
            YieldSurface::DruckerPrager { k, .. } => k,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tensor::from_voigt;
    use super::*;

    #[test]
    fn outer_cone_matches_triaxial_compression() {
        // In triaxial compression (sigma_1 = sigma_2 = -p_c, sigma_3 = -p_c - q
        // tension positive) Mohr-Coulomb fails at q = 2 (c cos phi + p_c sin phi)
        // / (1 - sin phi); the outer cone must fail at the same q.
        let (phi, c, pc) = (35f64.to_radians(), 1e4, 1e5);
        let (alpha, k) = mohr_coulomb_match(phi, c, Cone::Outer);
        let q = 2.0 * (c * phi.cos() + pc * phi.sin()) / (1.0 - phi.sin());
        let tau = from_voigt([-pc, -pc, -pc - q, 0.0, 0.0, 0.0]);
        let f = YieldSurface::DruckerPrager { alpha, k, h: 0.0 }.value(&tau, 0.0);
        assert!(f.abs() < 1e-9 * q, "f = {f}");
        // The inner cone is smaller: the same state is outside it.
        let (ai, ki) = mohr_coulomb_match(phi, c, Cone::Inner);
        assert!(ai < alpha && ki < k);
    }

    #[test]
    fn inner_cone_matches_triaxial_extension() {
        // Extension: sigma_min = sigma_mid = -p_c, sigma_max = -p_c + q; Mohr-Coulomb
        // fails at q = 2 (c cos phi + p_c sin phi) / (1 + sin phi), on the inner cone.
        let (phi, c, pc) = (30f64.to_radians(), 2e4, 1e5);
        let (alpha, k) = mohr_coulomb_match(phi, c, Cone::Inner);
        let q = 2.0 * (c * phi.cos() + pc * phi.sin()) / (1.0 + phi.sin());
        let tau = from_voigt([-pc, -pc, -pc + q, 0.0, 0.0, 0.0]);
        let f = YieldSurface::DruckerPrager { alpha, k, h: 0.0 }.value(&tau, 0.0);
        assert!(f.abs() < 1e-9 * q, "f = {f}");
    }

    #[test]
    fn apex_gradient_is_finite() {
        let y = YieldSurface::DruckerPrager {
            alpha: 0.2,
            k: 1.0,
            h: 0.0,
        };
        let tau = from_voigt([5.0, 5.0, 5.0, 0.0, 0.0, 0.0]);
        let g = y.gradient(&tau);
        assert!(g.iter().all(|x| x.is_finite()));
        assert!((g - 0.2 * identity()).norm() < 1e-15);
        let z = YieldSurface::VonMises {
            sigma_y: 1.0,
            h: 0.0,
        }
        .gradient(&Sym::zeros());
        assert_eq!(z, Sym::zeros());
    }
}
