//! Models: drift and diffusion of a fixed-size state. Nothing outside this
//! folder knows their equations.

pub mod loading;
pub mod pore_iso;
pub mod pore_quasi;
pub mod pore_thermal;
pub mod pressure;
pub mod var;

use crate::lanes::Real;

/// The right-hand side of a second-order SDE with dry (Coulomb-like) friction
/// and linear damping,
///   da = v dt,  dv = (accel - damping v - friction sgn v) dt + noise dW,
/// split so that a solver can treat the set-valued friction implicitly, and
/// the damping too where it is stiff.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forces<R = f64> {
    /// Smooth part of dv/dt without the linear damping (m/s^2).
    pub accel: R,
    /// Rate of the linear damping of v, >= 0 (1/s): the viscous term.
    pub damping: R,
    /// Magnitude of the yield deceleration, >= 0 (m/s^2).
    pub friction: R,
    /// Diffusion coefficient of v (m s^-1.5).
    pub noise: R,
}

impl<R: Real> Forces<R> {
    /// The whole smooth part of dv/dt at velocity v (m/s^2): accel - damping v.
    #[inline(always)]
    pub fn drift(&self, v: R) -> R {
        self.accel - self.damping * v
    }
}

/// A model with a position-like coordinate a (m) and its rate v (m/s).
pub trait SecondOrder: Sync {
    /// Forces at radius a (m), velocity v (m/s) and applied pressure p (Pa),
    /// for one path (`f64`) or a group of paths in SIMD lanes.
    fn forces<R: Real>(&self, a: R, v: R, p: R) -> Forces<R>;
    /// The absorbing radius (m): a path that reaches it has collapsed.
    fn collapse_radius(&self) -> f64;
    /// a^3 (m^3) beyond which the shell is thinner than double precision
    /// resolves (b - a < 2^-40 a): an expanding pore has left the model.
    fn thin_cube(&self) -> f64 {
        f64::INFINITY
    }
    /// An output variable of state (a, v) under applied pressure p (Pa).
    fn observe(&self, a: f64, v: f64, p: f64, var: var::Var) -> f64;
}
