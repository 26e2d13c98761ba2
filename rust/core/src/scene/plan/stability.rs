//! The explicit schemes' viscous stability limit along the collapse.

use crate::models::pore_iso::PoreIso;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stability {
    /// Viscous damping rate of v at a0 and at the collapse radius (1/s).
    pub rate_at_a0: f64,
    pub rate_at_collapse: f64,
    /// Largest stable explicit step, 2 / rate (s).
    pub dt_limit_at_a0: f64,
    pub dt_limit_at_collapse: f64,
    /// Radius below which dt exceeds the explicit limit (m); 0 if never.
    pub unstable_below: f64,
}

/// The radius (m) under which the viscous rate makes dt explicitly unstable,
/// found by bisection on the monotone rate; 0 when dt is stable down to collapse.
pub(super) fn unstable_below(model: &PoreIso, dt: f64) -> f64 {
    let unstable = |a: f64| dt * model.viscous_rate(a) > 2.0;
    if !unstable(model.a_min) {
        return 0.0;
    }
    if unstable(model.a0) {
        return model.a0;
    }
    let (mut lo, mut hi) = (model.a_min, model.a0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if unstable(mid) { lo = mid } else { hi = mid }
    }
    hi
}
