//! The pore model's output variables and how a collapsed path is counted.

use serde::{Deserialize, Serialize};

/// What is recorded about each path at the output times.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Var {
    /// Pore radius (m).
    #[serde(rename = "a")]
    A,
    /// Pore wall velocity da/dt (m/s).
    #[serde(rename = "v")]
    V,
    /// Distension b^3/(b^3 - a^3) (dimensionless).
    #[serde(rename = "alpha")]
    Alpha,
    /// Outer radius (m).
    #[serde(rename = "b")]
    B,
    /// Porosity a^3/b^3 (dimensionless).
    #[serde(rename = "porosity")]
    Porosity,
    /// Applied pressure (Pa).
    #[serde(rename = "P")]
    P,
    /// Pore-surface temperature (K), extrapolated from the innermost shells.
    #[serde(rename = "T_surface")]
    TSurface,
    /// Hottest shell temperature (K).
    #[serde(rename = "T_max")]
    TMax,
    /// Outer radius of the material hotter than `output.hotspot_T` (m).
    #[serde(rename = "hotspot_radius")]
    HotspotRadius,
    /// Heat stored in the shell, int rho Cv (T - T0) dV (J per pore).
    #[serde(rename = "heat")]
    Heat,
    /// Kinetic energy of the shell (J per pore).
    #[serde(rename = "kinetic")]
    Kinetic,
    /// Work done by the applied pressure on the pore (J per pore).
    #[serde(rename = "work")]
    Work,
    /// Work of the random stress on the pore wall, a Stratonovich integral
    /// (J per pore).
    #[serde(rename = "noise_work")]
    NoiseWork,
    /// Energy balance residual work + noise_work - kinetic - heat (J per pore).
    #[serde(rename = "balance")]
    Balance,
    /// Steps the path has taken so far (accepted ones).
    #[serde(rename = "steps")]
    Steps,
    /// Steps the path's adaptive control has rejected so far.
    #[serde(rename = "rejected")]
    Rejected,
}

impl Var {
    pub const ALL: [Var; 16] = [
        Var::A,
        Var::V,
        Var::Alpha,
        Var::B,
        Var::Porosity,
        Var::P,
        Var::TSurface,
        Var::TMax,
        Var::HotspotRadius,
        Var::Heat,
        Var::Kinetic,
        Var::Work,
        Var::NoiseWork,
        Var::Balance,
        Var::Steps,
        Var::Rejected,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Var::A => "a",
            Var::V => "v",
            Var::Alpha => "alpha",
            Var::B => "b",
            Var::Porosity => "porosity",
            Var::P => "P",
            Var::TSurface => "T_surface",
            Var::TMax => "T_max",
            Var::HotspotRadius => "hotspot_radius",
            Var::Heat => "heat",
            Var::Kinetic => "kinetic",
            Var::Work => "work",
            Var::NoiseWork => "noise_work",
            Var::Balance => "balance",
            Var::Steps => "steps",
            Var::Rejected => "rejected",
        }
    }

    /// Needs the temperature field (a thermal scene).
    pub fn is_thermal(self) -> bool {
        matches!(self, Var::TSurface | Var::TMax | Var::HotspotRadius)
    }

    /// Needs per-path energy accounting.
    pub fn is_energy(self) -> bool {
        matches!(
            self,
            Var::Heat | Var::Kinetic | Var::Work | Var::NoiseWork | Var::Balance
        )
    }
}

/// How a collapsed (absorbed) path enters the statistics after its collapse.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Collapsed {
    /// It stays in the ensemble at a = collapse * a0, v = 0.
    #[default]
    Freeze,
    /// It leaves the ensemble: moments are over open paths (n shrinks).
    Drop,
}
