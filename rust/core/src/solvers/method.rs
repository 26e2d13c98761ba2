//! The solver methods a plan can choose.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Euler-Maruyama; explicit, dt below the viscous limit 2 / lambda.
    Euler,
    /// Stochastic Heun; explicit, deterministic order 2.
    Heun,
    /// Euler with the viscous damping implicit: any dt is stable (stiff,
    /// cold-viscous creep); order 1.
    Implicit,
    /// Platen's explicit strong order 1.5 / weak order 2 scheme for additive
    /// noise, with the space-time integral of W.
    Platen15,
    /// The plan picks one from the variant, the noise and the stiffness.
    Auto,
}
