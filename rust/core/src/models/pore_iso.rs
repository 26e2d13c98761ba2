//! Isothermal Carroll-Holt hollow sphere with inertia (MODEL.md section 1):
//! uniform yield stress Y and viscosity eta, so the stress integral is closed
//! form and the state is (a, v).
//!
//!   a'' = { 2 Y ln(b/a) sgn(-a') - 4 eta (a'/a)(1 - a^3/b^3) - P
//!           - rho a'^2 [2 (1 - a/b) - (1 - a^4/b^4)/2] } / (rho a (1 - a/b))
//!         + g dW/dt,  g = -gain / (rho a (1 - a/b)),   b^3 = a^3 + V.

use super::var::Var;
use super::{Forces, SecondOrder};
use crate::lanes::Real;
use crate::noise::NoiseGain;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoreIso {
    /// Solid density (kg/m^3).
    pub rho: f64,
    /// Yield stress (Pa).
    pub y: f64,
    /// Viscosity (Pa s).
    pub eta: f64,
    /// Solid volume per 4 pi / 3: V = b0^3 - a0^3 (m^3).
    pub vol: f64,
    pub a0: f64,
    /// Collapse radius (m).
    pub a_min: f64,
    pub noise: NoiseGain,
    /// 1 / (rho V), cached (m^0 / kg).
    pub inv_rho_vol: f64,
    /// 4 eta / rho, cached (m^2/s).
    pub visc_rate: f64,
}

/// Geometric factors at radius a (m), from u = V/a^3 = b^3/a^3 - 1 so that
/// nothing cancels: one division, one log, and x = (1 + u)^(-1/3) by
/// multiplications.
#[derive(Debug, Clone, Copy)]
pub struct Shell<R = f64> {
    /// 1 / a (1/m).
    pub r: R,
    /// ln(b/a).
    pub ln_ba: R,
    /// x = a / b.
    pub x: R,
    /// 1 / (rho a (1 - a/b)) = (1 + x + x^2) b^3 / (rho a V) (m^2/kg).
    pub inv_m: R,
}

impl PoreIso {
    pub fn new(
        rho: f64,
        y: f64,
        eta: f64,
        vol: f64,
        a0: f64,
        a_min: f64,
        noise: NoiseGain,
    ) -> Self {
        PoreIso {
            rho,
            y,
            eta,
            vol,
            a0,
            a_min,
            noise,
            inv_rho_vol: 1.0 / (rho * vol),
            visc_rate: 4.0 * eta / rho,
        }
    }

    #[inline(always)]
    pub fn shell<R: Real>(&self, a: R) -> Shell<R> {
        self.shell_by(a, None)
    }

    /// `shell` with x = a/b refined in one step (`Real::inv_cbrt_near`) from
    /// a inv_b, where inv_b is 1/b at a nearby radius (1/m; NaN: none). A
    /// step moves b far less than a: d(ln b) = x^3 d(ln a), so the guess is
    /// off by v h a^2 / b^3 (1e-4 in iso-bench), least near collapse.
    #[inline(always)]
    pub fn shell_near<R: Real>(&self, a: R, inv_b: R) -> Shell<R> {
        self.shell_by(a, Some(inv_b))
    }

    /// The factors, x refined from a inv_b if given (a closure choosing the
    /// root was left out of line, outside the SIMD copies).
    #[inline(always)]
    fn shell_by<R: Real>(&self, a: R, inv_b: Option<R>) -> Shell<R> {
        let one = R::splat(1.0);
        let r = one / a;
        let a3 = a * a * a;
        let u = R::splat(self.vol) * r * r * r;
        // ln(1 + u) = 3 ln(b/a), and x^3 = a^3/b^3 = 1/(1 + u).
        let ln_ba = u.ln_one_plus() * R::splat(1.0 / 3.0);
        let x = match inv_b {
            Some(inv_b) => (one + u).inv_cbrt_near(a * inv_b),
            None => (one + u).inv_cbrt(),
        };
        Shell {
            r,
            ln_ba,
            x,
            inv_m: (one + x + x * x) * r * (a3 + R::splat(self.vol)) * R::splat(self.inv_rho_vol),
        }
    }

    /// Out of line: inlined into a recorder's variable match, its cube root
    /// was computed for every recorded value, whatever the variable.
    #[inline(never)]
    pub fn outer_radius(&self, a: f64) -> f64 {
        a / self.shell(a).x
    }

    /// Distension alpha = b^3 / V.
    pub fn distension(&self, a: f64) -> f64 {
        (a * a * a + self.vol) / self.vol
    }

    /// Static Carroll-Holt threshold 2 Y ln(b/a) at radius a (Pa).
    pub fn static_threshold(&self, a: f64) -> f64 {
        2.0 * self.y * self.shell(a).ln_ba
    }

    /// Viscous damping rate of v at radius a (1/s): an explicit scheme is
    /// stable for dt < 2 / rate.
    pub fn viscous_rate(&self, a: f64) -> f64 {
        let s = self.shell(a);
        self.visc_rate * s.r * s.r * (1.0 + s.x + s.x * s.x)
    }
}

impl PoreIso {
    /// The forces at (a, v, p) from a's shell factors `s` (`self.shell(a)`),
    /// for a caller that needs the shell too.
    #[inline(always)]
    pub fn forces_at<R: Real>(&self, s: &Shell<R>, a: R, v: R, p: R) -> Forces<R> {
        let (x, one) = (s.x, R::splat(1.0));
        // Divided by rho a (1 - x): the viscous term -4 eta (v/a)(1 - x^3) gives
        // -lambda v with lambda = 4 eta (1 + x + x^2) / (rho a^2), returned apart
        // as the damping (stiff for cold, viscous solids); the kinetic term
        // rho v^2 [2 (1 - x) - (1 - x^4)/2] gives v^2 [2 - (1 + x)(1 + x^2)/2] / a.
        let kinetic = v * v * s.r * (R::splat(2.0) - R::splat(0.5) * (one + x) * (one + x * x));
        Forces {
            accel: -kinetic - p * s.inv_m,
            damping: R::splat(self.visc_rate) * s.r * s.r * (one + x + x * x),
            friction: R::splat(2.0 * self.y) * s.ln_ba * s.inv_m,
            noise: -(self.noise.gain(a, s.ln_ba) * s.inv_m),
        }
    }
}

impl SecondOrder for PoreIso {
    #[inline(always)]
    fn forces<R: Real>(&self, a: R, v: R, p: R) -> Forces<R> {
        self.forces_at(&self.shell(a), a, v, p)
    }

    /// The hint is 1/b (1/m): x = a/b refined from the last radius's b, not
    /// a cube root from scratch (a third of iso-bench's kernel on AVX2).
    #[inline(always)]
    fn forces_near<R: Real>(&self, a: R, v: R, p: R, hint: R) -> (Forces<R>, R) {
        let s = self.shell_near(a, hint);
        (self.forces_at(&s, a, v, p), s.x * s.r)
    }

    fn collapse_radius(&self) -> f64 {
        self.a_min
    }

    fn thin_cube(&self) -> f64 {
        self.vol * (1u64 << 40) as f64
    }

    fn observe(&self, a: f64, v: f64, p: f64, var: Var) -> f64 {
        match var {
            Var::A => a,
            Var::V => v,
            Var::Alpha => self.distension(a),
            Var::B => self.outer_radius(a),
            Var::Porosity => 1.0 - self.vol / (a * a * a + self.vol),
            Var::P => p,
            // Temperatures and energies live in the per-path variants; the
            // plan never asks this model for them.
            _ => f64::NAN,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pore() -> PoreIso {
        PoreIso::new(1900.0, 1e8, 0.1, 7e-18, 1e-6, 1e-8, NoiseGain::None)
    }

    #[test]
    fn forces_match_the_draft_formula() {
        // MODEL.md's a'' written out directly, with b from cbrt.
        let m = pore();
        for (a, v, p) in [
            (1e-8, -3e3, 1e9),
            (1e-7, 50.0, 2e8),
            (1e-6, -400.0, 1e9),
            (3e-6, 20.0, -1e8),
        ] {
            let b = (a * a * a + m.vol).cbrt();
            let mass = m.rho * a * (1.0 - a / b);
            let visc = -4.0 * m.eta * (v / a) * (1.0 - (a / b).powi(3));
            let kin = m.rho * v * v * (2.0 * (1.0 - a / b) - 0.5 * (1.0 - (a / b).powi(4)));
            let f = m.forces(a, v, p);
            let expect = (visc - p - kin) / mass;
            assert!(
                (f.drift(v) - expect).abs() <= 1e-11 * expect.abs(),
                "{a} {v}: {} vs {expect}",
                f.drift(v)
            );
            let rate = -visc / (mass * v);
            assert!((f.damping - rate).abs() <= 1e-12 * rate);
            assert!((m.viscous_rate(a) - rate).abs() <= 1e-12 * rate);
            let fric = 2.0 * m.y * (b / a).ln() / mass;
            assert!((f.friction - fric).abs() <= 1e-12 * fric);
            assert!((m.outer_radius(a) - b).abs() <= 1e-15 * b);
        }
    }

    #[test]
    fn static_threshold_is_carroll_holt() {
        // 2 Y ln(b/a) = (2Y/3) ln(alpha/(alpha-1))
        let m = pore();
        let alpha = m.distension(m.a0);
        let expect = 2.0 * m.y / 3.0 * (alpha / (alpha - 1.0)).ln();
        assert!((m.static_threshold(m.a0) - expect).abs() < 1e-6 * expect);
    }
}
