//! The scene file, as typed structs. Units are SI: Pa, m, s, K, kg.
//! Parsing checks keys and types; `validate` checks values; `plan` decides
//! what the scene needs.

pub use crate::models::pore_thermal::Discretization;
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
    /// (rounded up to whole 4-point panels, plus the surface node).
    #[serde(default = "default_shells", deserialize_with = "count_u32")]
    pub shells: u32,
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
            shells: default_shells(),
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

fn default_shells() -> u32 {
    64
}

fn room_temperature() -> f64 {
    300.0
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Spatial {
    /// One random stress across the whole shell.
    #[default]
    Uniform,
    /// Independent at every radius (white in r and t).
    White,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseKind {
    #[default]
    None,
    Constant,
    /// The draft's fluctuation-dissipation strength, from the shell temperatures.
    DraftFd,
    /// Consistent fluctuation-dissipation: a random pressure at "temperature" theta.
    Fdt,
}

/// `[noise]` as written (flat, like `[loading]`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    pub kind: NoiseKind,
    /// Pa s^0.5 (uniform) or Pa m^0.5 s^0.5 (white).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma0: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spatial: Option<Spatial>,
    /// draft_fd: coefficient of sigma^2 = c_fd int 2 T eta dr + sigma_m^2
    /// (Pa s / (K m), so that sigma is in Pa s^0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c_fd: Option<f64>,
    /// draft_fd: floor strength (Pa s^0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<f64>,
    /// fdt: the fluctuation energy Theta (J); k_B T is thermal noise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta: Option<f64>,
}

/// The noise model, resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Noise {
    None,
    /// Constant strength sigma0: Pa s^0.5 (uniform) or Pa m^0.5 s^0.5 (white).
    Constant {
        sigma0: f64,
        spatial: Spatial,
    },
    /// sigma^2 = c_fd int_a^b 2 T eta(T) dr + sigma_m^2, with the given structure.
    DraftFd {
        c_fd: f64,
        sigma_m: f64,
        spatial: Spatial,
    },
    /// Random pressure of intensity 2 theta gamma / (16 pi^2 a^4), theta in J.
    Fdt {
        theta: f64,
    },
}

impl From<Noise> for NoiseSpec {
    fn from(n: Noise) -> Self {
        match n {
            Noise::None => NoiseSpec::default(),
            Noise::Constant { sigma0, spatial } => NoiseSpec {
                kind: NoiseKind::Constant,
                sigma0: Some(sigma0),
                spatial: Some(spatial),
                ..NoiseSpec::default()
            },
            Noise::DraftFd {
                c_fd,
                sigma_m,
                spatial,
            } => NoiseSpec {
                kind: NoiseKind::DraftFd,
                c_fd: Some(c_fd),
                sigma_m: Some(sigma_m),
                spatial: Some(spatial),
                ..NoiseSpec::default()
            },
            Noise::Fdt { theta } => NoiseSpec {
                kind: NoiseKind::Fdt,
                theta: Some(theta),
                ..NoiseSpec::default()
            },
        }
    }
}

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

/// `[solver]`. Every key is optional: `method` defaults to "auto" and a
/// missing `dt` is chosen by the plan from the scene's time scales
/// (`plan::auto_dt`). A scene that gives `dt` runs exactly as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "SolverSpec", into = "SolverSpec")]
pub struct Solver {
    /// "euler" | "heun" | "implicit" | "platen15" | "auto".
    pub method: Method,
    /// Largest step (s); each interval between output times is split evenly.
    /// 0 with `dt_given = false`: not given, the plan chooses it.
    pub dt: f64,
    /// Where the Wiener increments come from.
    pub brownian: BrownianKind,
    /// Per-path adaptive steps: each base step of dt_max is halved where
    /// the embedded error estimate exceeds the tolerance, on the same path.
    pub adaptive: bool,
    /// Relative tolerance of adaptive steps (default 1e-3).
    pub rtol: Option<f64>,
    /// Absolute tolerance on a (m; default 1e-3 rtol a0).
    pub atol: Option<f64>,
    /// Smallest adaptive step (s; default dt_max / 2^16).
    pub dt_min: Option<f64>,
    /// Base step of adaptive runs (s; default dt).
    pub dt_max: Option<f64>,
    /// Weak Richardson extrapolation (Talay and Tubaro 1990): the run is made
    /// at dt and at dt/2 on the same Brownian paths, and the moments table
    /// reports 2 m(dt/2) - m(dt) and sqrt(2 var(dt/2) - var(dt)).
    pub richardson: bool,
    /// Whether the scene gave `dt` (else the plan chooses it).
    pub dt_given: bool,
    /// Whether the scene gave `adaptive` (a thermal scene whose step the
    /// plan chooses takes adaptive steps unless it says `adaptive = false`).
    pub adaptive_given: bool,
}

impl Default for Solver {
    fn default() -> Self {
        SolverSpec::default().into()
    }
}

/// `[solver]` as written: every key optional.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<Method>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    #[serde(default, skip_serializing_if = "BrownianKind::is_stream")]
    pub brownian: BrownianKind,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "strict_opt_bool"
    )]
    pub adaptive: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<f64>,
    #[serde(
        default,
        skip_serializing_if = "std::ops::Not::not",
        deserialize_with = "strict_bool"
    )]
    pub richardson: bool,
}

impl From<SolverSpec> for Solver {
    fn from(s: SolverSpec) -> Self {
        Solver {
            method: s.method.unwrap_or(Method::Auto),
            dt: s.dt.unwrap_or(0.0),
            brownian: s.brownian,
            adaptive: s.adaptive.unwrap_or(false),
            rtol: s.rtol,
            atol: s.atol,
            dt_min: s.dt_min,
            dt_max: s.dt_max,
            richardson: s.richardson,
            dt_given: s.dt.is_some(),
            adaptive_given: s.adaptive.is_some(),
        }
    }
}

impl From<Solver> for SolverSpec {
    fn from(s: Solver) -> Self {
        SolverSpec {
            method: Some(s.method),
            dt: (s.dt_given || s.dt != 0.0).then_some(s.dt),
            brownian: s.brownian,
            adaptive: (s.adaptive_given || s.adaptive).then_some(s.adaptive),
            rtol: s.rtol,
            atol: s.atol,
            dt_min: s.dt_min,
            dt_max: s.dt_max,
            richardson: s.richardson,
        }
    }
}

impl Solver {
    /// Whether the plan chooses dt (the scene gave none).
    pub fn dt_is_auto(&self) -> bool {
        !self.dt_given && self.dt == 0.0
    }

    /// The grid's step (s): dt, or dt_max for adaptive runs.
    pub fn base_dt(&self) -> f64 {
        if self.adaptive {
            self.dt_max.unwrap_or(self.dt)
        } else {
            self.dt
        }
    }

    /// The smallest step a run takes (s).
    pub fn smallest_dt(&self) -> f64 {
        if self.adaptive {
            self.dt_min.unwrap_or(self.base_dt() / 65536.0)
        } else {
            self.dt
        }
    }
}

/// `stream`: one normal per step in step order (fastest; changing dt draws
/// a new path). `tree`: a bisection tree per segment between output times, so
/// halving dt refines the same path (steps per segment become powers of 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BrownianKind {
    #[default]
    Stream,
    Tree,
}

impl BrownianKind {
    pub fn is_stream(&self) -> bool {
        *self == BrownianKind::Stream
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ensemble {
    #[serde(default = "default_paths", deserialize_with = "count_u64")]
    pub paths: u64,
    #[serde(default = "default_seed", deserialize_with = "count_u64")]
    pub seed: u64,
    /// Paths per parallel work item (rounded up to a whole number of leaves).
    #[serde(default = "default_chunk", deserialize_with = "count_u64")]
    pub chunk: u64,
    /// Stop adding paths once the standard error is this small; `paths` is
    /// then the cap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_sem: Option<TargetSem>,
}

impl Default for Ensemble {
    fn default() -> Self {
        Ensemble {
            paths: default_paths(),
            seed: default_seed(),
            chunk: default_chunk(),
            target_sem: None,
        }
    }
}

/// `[ensemble.target_sem]`: the run stops at the first check where every
/// chosen (time, variable) cell has sem <= relative |mean| (or <= absolute,
/// in the variable's unit). Checks happen only after paths = batch, 2 batch,
/// ... so the stopping point depends on the seed alone, not on threads or chunk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSem {
    /// Bound on sem / |mean| (dimensionless).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative: Option<f64>,
    /// Bound on sem (each variable's own unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub absolute: Option<f64>,
    /// Variables checked (default: every output variable).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub variables: Vec<Var>,
    /// Output times checked (s), each one of the output times (default: all).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub times: Vec<f64>,
    /// Paths between two checks, a multiple of 64.
    #[serde(default = "default_batch", deserialize_with = "count_u64")]
    pub batch: u64,
}

fn default_batch() -> u64 {
    1024
}

fn default_paths() -> u64 {
    1000
}
fn default_seed() -> u64 {
    1
}
fn default_chunk() -> u64 {
    256
}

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

/// Output times: a count of uniform times over [0, t_end], or an explicit list (s).
#[derive(Debug, Clone, PartialEq)]
pub enum Times {
    Count(u64),
    List(Vec<f64>),
}

impl Times {
    /// The output times (s) over [0, t_end]: a count is uniform and ends
    /// exactly at t_end; a list is taken as written.
    pub fn resolve(&self, t_end: f64) -> Vec<f64> {
        match self {
            Times::Count(n) => {
                let n = *n as usize;
                (0..n)
                    .map(|i| {
                        if i + 1 == n {
                            t_end
                        } else {
                            t_end * i as f64 / (n - 1) as f64
                        }
                    })
                    .collect()
            }
            Times::List(v) => v.clone(),
        }
    }
}

impl Serialize for Times {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Times::Count(n) => s.serialize_u64(*n),
            Times::List(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Times {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Times;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a count of output times (integer >= 2) or a list of times in s")
            }
            fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<Times, E> {
                Ok(Times::Count(n))
            }
            fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<Times, E> {
                u64::try_from(n).map(Times::Count).map_err(|_| {
                    E::custom(format!(
                        "{}{n}: a count of output times must be >= 2 (it includes 0 and t_end)",
                        super::parse::VALUE_MARK
                    ))
                })
            }
            fn visit_f64<E: serde::de::Error>(self, x: f64) -> Result<Times, E> {
                whole(x).map(Times::Count).ok_or_else(|| {
                    E::custom(format!(
                        "{}{x}: must be a count of output times (a whole number >= 2) or a \
                         list of times (s)",
                        super::parse::VALUE_MARK
                    ))
                })
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Times, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(Times::List(v))
            }
        }
        d.deserialize_any(V)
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

/// `x` as a whole number >= 0 if it is one (1e5 is a count; 1.5 is not).
pub fn whole(x: f64) -> Option<u64> {
    (x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x < 1.8e19).then_some(x as u64)
}

/// A count: a whole number >= 0, given as an integer or as an integral float
/// (`paths = 1e5`).
fn count_u64<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    struct V;
    impl serde::de::Visitor<'_> for V {
        type Value = u64;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a whole number")
        }
        fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<u64, E> {
            Ok(n)
        }
        fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<u64, E> {
            u64::try_from(n).map_err(|_| {
                E::invalid_value(serde::de::Unexpected::Signed(n), &"a whole number >= 0")
            })
        }
        fn visit_f64<E: serde::de::Error>(self, x: f64) -> Result<u64, E> {
            whole(x)
                .ok_or_else(|| E::invalid_value(serde::de::Unexpected::Float(x), &"a whole number"))
        }
    }
    d.deserialize_any(V)
}

fn count_u32<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let n = count_u64(d)?;
    u32::try_from(n).map_err(|_| {
        serde::de::Error::invalid_value(serde::de::Unexpected::Unsigned(n), &"a smaller number")
    })
}

/// true or false only: a Python dict's "no" or 1 is not a boolean (pythonize
/// would take any object's truth value).
fn strict_bool<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
    struct V;
    impl serde::de::Visitor<'_> for V {
        type Value = bool;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("true or false")
        }
        fn visit_bool<E: serde::de::Error>(self, b: bool) -> Result<bool, E> {
            Ok(b)
        }
    }
    d.deserialize_any(V)
}

fn strict_opt_bool<'de, D: Deserializer<'de>>(d: D) -> Result<Option<bool>, D::Error> {
    strict_bool(d).map(Some)
}
