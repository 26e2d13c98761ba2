//! Plastic potentials g: the flow direction dg/dtau of d eps_p = lambda dg/dtau dt.
//!
//! Associated flow takes g = f. The Drucker-Prager potential
//! g = sqrt(J2) + beta I1 has its own dilatancy parameter beta: tr(dg/dtau) =
//! 3 beta, so beta > 0 dilates (tension positive) and beta != alpha is
//! non-associated.

use super::tensor::{Sym, identity};
use super::yield_surface::{Invariants, YieldSurface};

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Potential {
    Associated,
    /// beta (dimensionless).
    DruckerPrager {
        beta: f64,
    },
}

impl Potential {
    /// dg/dtau (dimensionless). At the apex s = 0 the deviatoric part is the
    /// least-norm subgradient 0, so the direction is beta I (or 0).
    #[inline]
    pub fn gradient(&self, y: &YieldSurface, tau: &Sym) -> Sym {
        self.gradient_of(y, &Invariants::of(tau))
    }

    /// dg/dtau from precomputed invariants.
    #[inline]
    pub fn gradient_of(&self, y: &YieldSurface, inv: &Invariants) -> Sym {
        match *self {
            Potential::Associated => y.gradient_of(inv),
            Potential::DruckerPrager { beta } => inv.d_sqrt_j2() + beta * identity(),
        }
    }

    pub fn is_associated(&self) -> bool {
        matches!(self, Potential::Associated)
    }
}
