//! The scene file, as typed structs. Units are SI: Pa, m, s, K, kg.
//! Parsing checks keys and types; `validate` checks values; `plan` decides
//! what the scene needs.

pub use crate::brownian::BrownianKind;
pub use crate::models::pore_thermal::Discretization;
pub use crate::models::pressure::Loading;
pub use crate::models::var::{Collapsed, Var};
pub use crate::noise::spec::{Noise, NoiseKind, NoiseSpec, Spatial};
use crate::sections::de::{count_u32, count_u64, strict_bool};
pub use crate::sections::{Ensemble, TargetSem, Times, whole};
pub use crate::solvers::Method;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub model: ModelKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    pub material: Material,
    pub geometry: Geometry,
    pub loading: LoadingSpec,
    #[serde(default)]
    pub physics: Physics,
    #[serde(default)]
    pub noise: NoiseSpec,
    /// Optional: without it (or without `dt`) the plan chooses the step.
    #[serde(default)]
    pub solver: Solver,
    #[serde(default)]
    pub ensemble: Ensemble,
    pub output: Output,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    Pore,
}

/// Material constants. `name` loads a built-in set; any other key overrides it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Solid density rho_s (kg/m^3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho: Option<f64>,
    /// Isothermal yield stress Y (Pa).
    #[serde(rename = "Y", default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
    /// Isothermal viscosity eta (Pa s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta: Option<f64>,
    /// Cold yield stress Y1 of Y(T) = Y1 (1 - T/Tm) (Pa).
    #[serde(rename = "Y1", default, skip_serializing_if = "Option::is_none")]
    pub y1: Option<f64>,
    /// Melting temperature Tm (K).
    #[serde(rename = "Tm", default, skip_serializing_if = "Option::is_none")]
    pub tm: Option<f64>,
    /// Viscosity at the melting point eta_m (Pa s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta_m: Option<f64>,
    /// Arrhenius constant B of eta(T) = eta_m exp[B (1/T - 1/Tm)] (K).
    #[serde(rename = "B", default, skip_serializing_if = "Option::is_none")]
    pub b: Option<f64>,
    /// Specific heat Cv (J/(kg K)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cv: Option<f64>,
}

/// Initial pore radius a0 and either the outer radius b0 or the distension alpha0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Initial pore radius (m).
    pub a0: f64,
    /// Initial outer radius (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b0: Option<f64>,
    /// Initial distension b0^3 / (b0^3 - a0^3) (dimensionless, > 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha0: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LoadingKind {
    Step,
    Ramp,
    Pulse,
    Table,
}

/// `[loading]` as written: a kind and its keys. One flat table (rather than a
/// tagged enum) so that a bad key or value is reported with its full path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadingSpec {
    pub kind: LoadingKind,
    /// Pressure (Pa).
    #[serde(rename = "P", default, skip_serializing_if = "Option::is_none")]
    pub p: Option<f64>,
    /// Ramp rise time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rise: Option<f64>,
    /// Pulse duration (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    /// Table times (s) and values (Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub times: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<f64>>,
}

impl From<Loading> for LoadingSpec {
    fn from(l: Loading) -> Self {
        let mut s = LoadingSpec {
            kind: LoadingKind::Step,
            p: None,
            rise: None,
            duration: None,
            times: None,
            values: None,
        };
        match l {
            Loading::Step { p } => s.p = Some(p),
            Loading::Ramp { p, rise } => {
                (s.kind, s.p, s.rise) = (LoadingKind::Ramp, Some(p), Some(rise))
            }
            Loading::Pulse { p, duration } => {
                (s.kind, s.p, s.duration) = (LoadingKind::Pulse, Some(p), Some(duration))
            }
            Loading::Table { times, values } => {
                (s.kind, s.times, s.values) = (LoadingKind::Table, Some(times), Some(values))
            }
        }
        s
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Physics {
    /// Temperature shells: Y(T), eta(T) and adiabatic heating per shell.
    #[serde(default, deserialize_with = "strict_bool")]
    pub thermal: bool,
    /// Lagrangian shells of the thermal variant: cells, or nodal points
    /// (rounded up to whole 4-point panels, plus the surface node), or
    /// "auto": as few as keep the spatial error below `spatial_rtol`.
    #[serde(default)]
    pub shells: Shells,
    /// Relative spatial error in a and T_surface that `shells = "auto"`
    /// aims at (default 1e-3).
    #[serde(default = "default_spatial_rtol")]
    pub spatial_rtol: f64,
    /// The temperature field: Gauss-Legendre "nodes" (high order) or "cells".
    #[serde(default)]
    pub discretization: Discretization,
    #[serde(default)]
    pub inertia: Inertia,
    /// Initial (and, isothermal, constant) temperature (K).
    #[serde(rename = "T0", default = "room_temperature")]
    pub t0: f64,
}

impl Default for Physics {
    fn default() -> Self {
        Physics {
            thermal: false,
            shells: Shells::default(),
            spatial_rtol: default_spatial_rtol(),
            discretization: Discretization::default(),
            inertia: Inertia::Yes,
            t0: room_temperature(),
        }
    }
}

/// `inertia = true | false | "auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Inertia {
    #[default]
    Yes,
    No,
    /// Quasi-static when the plan's criterion says inertia is negligible.
    Auto,
}

impl Serialize for Inertia {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Inertia::Yes => s.serialize_bool(true),
            Inertia::No => s.serialize_bool(false),
            Inertia::Auto => s.serialize_str("auto"),
        }
    }
}

impl<'de> Deserialize<'de> for Inertia {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Inertia;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("true, false or \"auto\"")
            }
            fn visit_bool<E: serde::de::Error>(self, b: bool) -> Result<Inertia, E> {
                Ok(if b { Inertia::Yes } else { Inertia::No })
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Inertia, E> {
                match v {
                    "auto" => Ok(Inertia::Auto),
                    _ => Err(E::custom(format!(
                        "{}\"{v}\": must be true, false or \"auto\"",
                        super::parse::VALUE_MARK
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// `physics.shells = N | "auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Shells {
    /// The plan picks the count from pilot runs (`plan::shells`).
    #[default]
    Auto,
    Count(u32),
}

impl From<u32> for Shells {
    fn from(n: u32) -> Self {
        Shells::Count(n)
    }
}

impl Serialize for Shells {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Shells::Auto => s.serialize_str("auto"),
            Shells::Count(n) => s.serialize_u32(*n),
        }
    }
}

impl<'de> Deserialize<'de> for Shells {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Shells;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a whole number of shells or \"auto\"")
            }
            fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<Shells, E> {
                count_u32(serde::de::value::U64Deserializer::<E>::new(n)).map(Shells::Count)
            }
            fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<Shells, E> {
                count_u32(serde::de::value::I64Deserializer::<E>::new(n)).map(Shells::Count)
            }
            fn visit_f64<E: serde::de::Error>(self, x: f64) -> Result<Shells, E> {
                count_u32(serde::de::value::F64Deserializer::<E>::new(x)).map(Shells::Count)
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Shells, E> {
                match v {
                    "auto" => Ok(Shells::Auto),
                    _ => Err(E::custom(format!(
                        "{}\"{v}\": must be a whole number of shells or \"auto\"",
                        super::parse::VALUE_MARK
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

fn default_spatial_rtol() -> f64 {
    1e-3
}

fn room_temperature() -> f64 {
    300.0
}

/// `[solver]`. Every key is optional: `method` defaults to "auto" and a
/// missing `dt` is chosen by the plan from the scene's time scales
/// (`plan::auto_dt`). A scene that gives `dt` runs exactly as written.
pub type Solver = crate::sections::steps::Solver<Method>;

/// `[solver]` as written: every key optional.
pub type SolverSpec = crate::sections::steps::SolverSpec<Method>;

impl Default for Solver {
    fn default() -> Self {
        SolverSpec::default()
            .try_into()
            .unwrap_or_else(|e: String| unreachable!("a pore [solver] has defaults: {e}"))
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// End of the simulated window (s).
    pub t_end: f64,
    #[serde(default = "default_times")]
    pub times: Times,
    #[serde(default = "default_variables")]
    pub variables: Vec<Var>,
    #[serde(default = "default_quantiles")]
    pub quantiles: Vec<f64>,
    /// How many paths (the first ones by index) to record in full.
    #[serde(default, deserialize_with = "count_u64")]
    pub sample_paths: u64,
    /// Absorbing collapse at a <= collapse * a0 (dimensionless fraction).
    #[serde(default = "default_collapse")]
    pub collapse: f64,
    #[serde(default)]
    pub collapsed: Collapsed,
    /// Relative value accuracy of the quantile sketch (dimensionless).
    #[serde(default = "default_quantile_accuracy")]
    pub quantile_accuracy: f64,
    /// Bins of the per-(t, variable) histograms; 0 records none.
    #[serde(default, deserialize_with = "count_u32")]
    pub histogram_bins: u32,
    /// Fixed histogram ranges [lo, hi] per variable (its unit). A variable
    /// without one gets, per output time, the range of the first 64 paths
    /// widened by a quarter on each side (a pilot).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub histogram_range: BTreeMap<Var, [f64; 2]>,
    /// Temperature of a hot spot (K): `hotspot_radius` bounds the material
    /// above it. Default: the melting temperature.
    #[serde(rename = "hotspot_T", default, skip_serializing_if = "Option::is_none")]
    pub hotspot_t: Option<f64>,
    /// Ignition threshold on T_surface (K): adds the `ignition` event.
    #[serde(rename = "T_ign", default, skip_serializing_if = "Option::is_none")]
    pub t_ign: Option<f64>,
    /// Record temperature profiles T(shell) at the output times (thermal).
    #[serde(
        default,
        skip_serializing_if = "std::ops::Not::not",
        deserialize_with = "strict_bool"
    )]
    pub profiles: bool,
}

fn default_times() -> Times {
    Times::Count(51)
}
fn default_variables() -> Vec<Var> {
    vec![Var::A, Var::V, Var::Alpha]
}
fn default_quantiles() -> Vec<f64> {
    vec![0.05, 0.5, 0.95]
}
fn default_collapse() -> f64 {
    0.01
}
fn default_quantile_accuracy() -> f64 {
    0.005
}
