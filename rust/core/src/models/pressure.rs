//! The applied pore pressure history as a scene resolves it.

/// The applied pore pressure P(t) (Pa, compression positive), resolved.
#[derive(Debug, Clone, PartialEq)]
pub enum Loading {
    /// P for t >= 0.
    Step { p: f64 },
    /// Linear rise from 0 to P over `rise` seconds, then held.
    Ramp { p: f64, rise: f64 },
    /// P for 0 <= t < duration, then 0.
    Pulse { p: f64, duration: f64 },
    /// Piecewise-linear through (times, values), held constant outside.
    Table { times: Vec<f64>, values: Vec<f64> },
}
