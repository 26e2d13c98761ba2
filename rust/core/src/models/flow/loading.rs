//! Loading of the flow model: a stress path, a strain path with isotropic
//! elasticity, or the triaxial test (lateral stress held at a confining
//! pressure, axial strain rate prescribed; the axis is z).
//!
//! Paths are piecewise linear through (time, tensor) knots and held
//! constant outside them; the constant, ramp and cyclic helpers build such
//! knots.

use super::tensor::{Sym, deviator, identity, trace};
use serde::Serialize;

/// Piecewise-linear tensor history (Pa for stress, dimensionless for strain).
#[derive(Debug, Clone, PartialEq)]
pub struct TensorPath {
    pub times: Vec<f64>,
    pub values: Vec<Sym>,
}

impl TensorPath {
    pub fn constant(v: Sym) -> TensorPath {
        TensorPath {
            times: vec![0.0],
            values: vec![v],
        }
    }

    /// From `from` at t = 0 linearly to `to` at t = rise (s), then held.
    pub fn ramp(from: Sym, to: Sym, rise: f64) -> TensorPath {
        TensorPath {
            times: vec![0.0, rise],
            values: vec![from, to],
        }
    }

    /// A triangle wave: `from` at t = 0, `to` at period/2, `from` at period,
    /// ... up to t_end (s).
    pub fn cyclic(from: Sym, to: Sym, period: f64, t_end: f64) -> TensorPath {
        let half = 0.5 * period;
        let n = (t_end / half).ceil().max(1.0) as usize;
        let times = (0..=n).map(|i| i as f64 * half).collect();
        let values = (0..=n)
            .map(|i| if i % 2 == 0 { from } else { to })
            .collect();
        TensorPath { times, values }
    }

    /// The segment index i with times[i] <= t < times[i+1], clamped.
    fn segment(&self, t: f64) -> Option<usize> {
        let n = self.times.len();
        if n < 2 || t < self.times[0] || t >= self.times[n - 1] {
            return None;
        }
        Some(self.times.partition_point(|&x| x <= t) - 1)
    }

    pub fn at(&self, t: f64) -> Sym {
        let n = self.times.len();
        if t <= self.times[0] {
            return self.values[0];
        }
        if t >= self.times[n - 1] {
            return self.values[n - 1];
        }
        let i = self.segment(t).unwrap_or(0);
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        let w = (t - t0) / (t1 - t0);
        self.values[i] * (1.0 - w) + self.values[i + 1] * w
    }

    /// d/dt on the piece that starts at or contains t (per second).
    pub fn rate(&self, t: f64) -> Sym {
        match self.segment(t) {
            Some(i) => (self.values[i + 1] - self.values[i]) / (self.times[i + 1] - self.times[i]),
            None => Sym::zeros(),
        }
    }
}

/// Isotropic linear elasticity: shear modulus G and bulk modulus K (Pa).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Elastic {
    pub g: f64,
    pub k: f64,
}

impl Elastic {
    pub fn from_e_nu(e: f64, nu: f64) -> Elastic {
        Elastic {
            g: e / (2.0 * (1.0 + nu)),
            k: e / (3.0 * (1.0 - 2.0 * nu)),
        }
    }

    /// Young's modulus E = 9 K G / (3 K + G) (Pa).
    pub fn young(&self) -> f64 {
        9.0 * self.k * self.g / (3.0 * self.k + self.g)
    }

    /// Poisson's ratio nu = (3 K - 2 G) / (2 (3 K + G)).
    pub fn poisson(&self) -> f64 {
        (3.0 * self.k - 2.0 * self.g) / (2.0 * (3.0 * self.k + self.g))
    }

    /// C : e = 2 G dev(e) + K tr(e) I (Pa).
    #[inline]
    pub fn stress(&self, e: &Sym) -> Sym {
        2.0 * self.g * deviator(e) + (self.k * trace(e)) * identity()
    }

    /// C^-1 : tau = dev(tau) / (2 G) + tr(tau) / (9 K) I.
    #[inline]
    pub fn strain(&self, tau: &Sym) -> Sym {
        deviator(tau) / (2.0 * self.g) + (trace(tau) / (9.0 * self.k)) * identity()
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum Control {
    /// tau(t) prescribed (Pa).
    Stress(TensorPath),
    /// eps(t) prescribed; tau = C : (eps - eps_p).
    Strain { path: TensorPath, elastic: Elastic },
    /// sigma_xx = sigma_yy = -confining, shear stresses 0, eps_zz = -rate t.
    /// Starts from the consolidated state tau = -confining I with eps = eps_p = 0.
    Triaxial {
        /// Confining pressure p_c (Pa, compression positive).
        confining: f64,
        /// Axial strain rate (1/s, compression positive).
        rate: f64,
        elastic: Elastic,
    },
}

impl Control {
    /// Times where the loading changes slope (s): step boundaries of the grid.
    pub fn breakpoints(&self) -> Vec<f64> {
        match self {
            Control::Stress(p) | Control::Strain { path: p, .. } => p.times.clone(),
            Control::Triaxial { .. } => vec![],
        }
    }

    pub fn elastic(&self) -> Option<Elastic> {
        match self {
            Control::Stress(_) => None,
            Control::Strain { elastic, .. } | Control::Triaxial { elastic, .. } => Some(*elastic),
        }
    }

    /// The loading (elastic trial) stress rate magnitude |d tau/dt| (Pa/s) on
    /// the piece starting at t: what a stress-rate noise strength reads. For
    /// strain control C : eps', for the triaxial test E eps_zz'.
    pub fn stress_rate(&self, t: f64) -> f64 {
        match self {
            Control::Stress(p) => p.rate(t).norm(),
            Control::Strain { path, elastic } => elastic.stress(&path.rate(t)).norm(),
            Control::Triaxial { rate, elastic, .. } => elastic.young() * rate.abs(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tensor::from_voigt;
    use super::*;

    #[test]
    fn elastic_inverse_and_constants() {
        let el = Elastic::from_e_nu(200e9, 0.3);
        assert!((el.young() - 200e9).abs() < 1e-3);
        assert!((el.poisson() - 0.3).abs() < 1e-14);
        let e = from_voigt([1e-3, -2e-4, 5e-4, 1e-4, 0.0, -3e-4]);
        assert!((el.strain(&el.stress(&e)) - e).norm() < 1e-18);
    }

    #[test]
    fn paths_interpolate_and_hold() {
        let a = from_voigt([0.0; 6]);
        let b = from_voigt([2.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let r = TensorPath::ramp(a, b, 2.0);
        assert_eq!(r.at(1.0)[(0, 0)], 1.0);
        assert_eq!(r.at(5.0)[(0, 0)], 2.0);
        assert_eq!(r.rate(0.5)[(0, 0)], 1.0);
        assert_eq!(r.rate(3.0)[(0, 0)], 0.0);
        let c = TensorPath::cyclic(a, b, 2.0, 3.0);
        assert_eq!(c.times, vec![0.0, 1.0, 2.0, 3.0]);
        assert_eq!(c.at(2.5)[(0, 0)], 1.0);
    }
}
