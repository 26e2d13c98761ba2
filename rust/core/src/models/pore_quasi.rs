//! Quasi-static (inertia-free) isothermal pore: the force balance without
//! the kinetic terms is a first-order SDE in a,
//!   da = mu(a) dt + s(a) dW   (Ito),
//!   s  = a G(a) / (4 eta (1 - x^3)),   x = a/b, G the noise gain (Pa s^0.5),
//!   mu = a coulomb(-P, 2 Y ln(b/a)) / (4 eta (1 - x^3)) + s^2 c(a).
//!
//! The noise-induced drift s^2 c(a) makes this the small-mass limit of the
//! inertial model. Write that model with a as generalised coordinate:
//! M(a) a'' + M'(a) a'^2 / 2 = F(a) - Gamma(a) a' + Sigma(a) xi, with
//! M = 4 pi rho a^3 (1 - x), Gamma = 16 pi eta a (1 - x^3), Sigma = 4 pi a^2 G.
//! Solving for a' dt and integrating the inertial term by parts,
//!   a' dt = (F dt + Sigma dW)/Gamma - d(M a'/Gamma) + [(M/Gamma)' - M'/(2 Gamma)] a'^2 dt.
//! As M -> 0 the middle term vanishes and the fast velocity equilibrates at
//! M a'^2 -> Sigma^2 / (2 Gamma) for each a, so
//!   mu = F/Gamma + (Sigma/Gamma)^2 [ (ln M)'/4 - (ln Gamma)'/2 ]
//! (Hottovy, McKinley, Volpe, Wehr 2015 for constant M; the M' term is the
//! Lagrangian kinetic term). With (ln M)' = 3/a - (1 + x + x^2)/b and
//! (ln Gamma)' = (1 - 3 x^3)/a,
//!   c(a) = 3/(4a) - (1 + x + x^2)/(4b) - (1 - 3 x^3)/(2a).
//! Check: for Sigma^2 = 2 Theta Gamma the stationary density of this SDE is
//! sqrt(M) exp(-U/Theta), the a-marginal of the Gibbs measure.
//!
//! Dry friction has no such limit under noise: the fast velocity's spread
//! grows like M^(-1/2), so <sgn a'> -> 0 and the yield stress drops out. A
//! stochastic quasi-static scene therefore needs Y = 0 (the plan refuses
//! others); a deterministic one keeps the set-valued yield.

use super::pore_iso::PoreIso;
use crate::lanes::Real;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoreQuasi {
    /// The geometry and the constants (its rho is unused).
    pub iso: PoreIso,
}

impl PoreQuasi {
    pub fn new(iso: PoreIso) -> Self {
        PoreQuasi { iso }
    }

    /// (mu (m/s), s (m s^-0.5)) at radius a (m) under pressure p (Pa).
    #[inline]
    pub fn drift_diffusion(&self, a: f64, p: f64) -> (f64, f64) {
        let m = &self.iso;
        let sh = m.shell(a);
        let x = sh.x;
        let x3 = x * x * x;
        // 1 - x^3 = -expm1(-3 ln(b/a)): no cancellation when a << b.
        let one_m_x3 = -Real::exp_m1(-3.0 * sh.ln_ba);
        let mobility = a / (4.0 * m.eta * one_m_x3);
        let drive = (-p).coulomb(2.0 * m.y * sh.ln_ba);
        let g = m.noise.gain(a, sh.ln_ba);
        let s = mobility * g;
        let b = a / x;
        let c = 0.75 / a - (1.0 + x + x * x) / (4.0 * b) - (1.0 - 3.0 * x3) / (2.0 * a);
        (mobility * drive + s * s * c, s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::NoiseGain;

    #[test]
    fn noise_induced_drift_matches_finite_differences() {
        // c(a) = (ln M)'/4 - (ln Gamma)'/2 with M = a^3 (1 - a/b), Gamma = a (1 - a^3/b^3).
        let vol = 2e-18;
        let iso = PoreIso::new(
            1900.0,
            0.0,
            1.0,
            vol,
            1e-6,
            1e-8,
            NoiseGain::Uniform { sigma: 1.0 },
        );
        let q = PoreQuasi::new(iso);
        for a in [3e-8, 4e-7, 1e-6, 2e-6] {
            let b = |a: f64| (a * a * a + vol).cbrt();
            let ln_m = |a: f64| (a.powi(3) * (1.0 - a / b(a))).ln();
            let ln_g = |a: f64| (a * (1.0 - (a / b(a)).powi(3))).ln();
            let h = a * 1e-5;
            let d = |f: &dyn Fn(f64) -> f64| (f(a + h) - f(a - h)) / (2.0 * h);
            let c_fd = d(&ln_m) / 4.0 - d(&ln_g) / 2.0;
            let (mu, s) = q.drift_diffusion(a, 0.0);
            let c = mu / (s * s);
            assert!((c - c_fd).abs() <= 1e-6 * c_fd.abs(), "{a}: {c} vs {c_fd}");
        }
    }
}
