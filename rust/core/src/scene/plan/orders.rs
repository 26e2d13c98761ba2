//! The convergence orders of the plan's scheme.

use super::Plan;
use crate::scene::schema::Method;

impl Plan {
    /// (strong order, weak order, calculus) of the plan's scheme. The noise
    /// enters v only and depends on a only, so Ito and Stratonovich agree for
    /// the inertial variants; the quasi-static SDE is Ito.
    pub fn orders(&self) -> (f64, f64, &'static str) {
        use crate::solvers::{Euler, Heun, Implicit, Platen15, SchemeInfo};
        if !self.structure().additive {
            // Multiplicative noise in a (the quasi-static variant):
            // Euler-Maruyama is strong order 1/2.
            return match self.method {
                Method::Heun => (2.0, 2.0, "deterministic"),
                _ => (0.5, 1.0, "ito"),
            };
        }
        let declared = match self.method {
            Method::Euler => (Euler::STRONG_ORDER, Euler::WEAK_ORDER, Euler::CALCULUS),
            Method::Heun => (Heun::STRONG_ORDER, Heun::WEAK_ORDER, Heun::CALCULUS),
            Method::Implicit => (
                Implicit::STRONG_ORDER,
                Implicit::WEAK_ORDER,
                Implicit::CALCULUS,
            ),
            Method::Platen15 => (
                Platen15::STRONG_ORDER,
                Platen15::WEAK_ORDER,
                Platen15::CALCULUS,
            ),
            Method::Auto => unreachable!("the plan resolves method = \"auto\""),
        };
        // Dry friction under noise: v crosses 0 again and again, and each
        // crossing takes a first-order Moreau step (measured: weak order 1 on
        // a noisy pulse, tests/test_hard_cases.py). Strong order 1/2 is what
        // a set-valued drift at a Brownian zero set allows in general.
        let (strong, weak, calculus) = if self.friction() {
            (declared.0.min(0.5), declared.1.min(1.0), declared.2)
        } else {
            declared
        };
        // Richardson removes the leading term of the weak error's expansion.
        (
            strong,
            weak + f64::from(u8::from(self.richardson)),
            calculus,
        )
    }
}
