//! The `model = "flow"` scene file as typed structs (keys and types only;
//! `validate` checks the values and resolves the model). SI units: Pa, s;
//! strains are dimensionless, angles in degrees.

pub use crate::brownian::BrownianKind;
use crate::sections::steps::{MethodKey, Solver};
use crate::sections::{Ensemble, Times};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlowModelKind {
    Flow,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowScene {
    pub model: FlowModelKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elasticity: Option<ElasticitySpec>,
    #[serde(rename = "yield")]
    pub yield_: YieldSpec,
    #[serde(default)]
    pub flow: FlowSpec,
    pub viscosity: ViscositySpec,
    pub loading: FlowLoadingSpec,
    #[serde(default)]
    pub noise: FlowNoiseSpec,
    pub solver: FlowSolver,
    /// `target_sem.variables` name flow output variables.
    #[serde(default)]
    pub ensemble: Ensemble<String>,
    pub output: FlowOutput,
}

/// Isotropic elasticity: E (Pa) and nu, or G and K (Pa).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElasticitySpec {
    #[serde(rename = "E", default, skip_serializing_if = "Option::is_none")]
    pub e: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nu: Option<f64>,
    #[serde(rename = "G", default, skip_serializing_if = "Option::is_none")]
    pub g: Option<f64>,
    #[serde(rename = "K", default, skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum YieldKind {
    VonMises,
    DruckerPrager,
}

pub use super::yield_surface::Cone;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YieldSpec {
    pub kind: YieldKind,
    /// von Mises initial yield stress (Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_y: Option<f64>,
    /// Linear hardening modulus (Pa per unit kappa).
    #[serde(rename = "H", default, skip_serializing_if = "Option::is_none")]
    pub h: Option<f64>,
    /// Drucker-Prager alpha (dimensionless) and k (Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// Mohr-Coulomb friction angle (degrees) and cohesion (Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_angle: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cohesion: Option<f64>,
    /// Which Mohr-Coulomb meridian the cone matches (default outer).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cone: Option<Cone>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PotentialKind {
    #[default]
    Associated,
    DruckerPrager,
}

/// `[flow]`: the plastic potential.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSpec {
    #[serde(default)]
    pub potential: PotentialKind,
    /// Dilatancy parameter beta (dimensionless) ...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
    /// ... or a dilatancy angle (degrees), matched on the yield's cone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dilatancy_angle: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViscosityLaw {
    Perzyna,
    /// The draft's J2 law eps_p' = (1/(2 eta)) <1 - k/sqrt(J2)> s.
    J2Draft,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViscositySpec {
    pub law: ViscosityLaw,
    /// Perzyna viscous time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta_v: Option<f64>,
    /// Perzyna exponent (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m: Option<f64>,
    /// Perzyna reference overstress (Pa; default: the initial strength).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_ref: Option<f64>,
    /// The draft law's viscosity (Pa s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta: Option<f64>,
}

/// A symmetric tensor as written: six numbers in Voigt order
/// [xx, yy, zz, yz, xz, xy], or three rows of three.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    untagged,
    expecting = "a tensor: 6 numbers [xx, yy, zz, yz, xz, xy] or 3 rows of 3 numbers"
)]
pub enum TensorSpec {
    Voigt(Vec<f64>),
    Rows(Vec<Vec<f64>>),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlKind {
    Stress,
    Strain,
    Triaxial,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PathKind {
    Constant,
    Ramp,
    Cyclic,
    Path,
}

/// `[loading]`, flat like the pore model's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowLoadingSpec {
    pub control: ControlKind,
    /// Shape of a stress or strain history.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<PathKind>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<TensorSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<TensorSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<TensorSpec>,
    /// Ramp rise time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rise: Option<f64>,
    /// Cycle period (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period: Option<f64>,
    /// Path knots (s) and tensors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub times: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<TensorSpec>>,
    /// Triaxial confining pressure (Pa, compression positive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confining: Option<f64>,
    /// Triaxial axial strain rate (1/s, compression positive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_rate: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StructureSpec {
    #[default]
    None,
    Isotropic,
    Deviatoric,
    NormalPlane,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GatingSpec {
    #[default]
    Always,
    Yielding,
    Rate,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StrengthSpec {
    #[default]
    Constant,
    StressRate,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowNoiseSpec {
    #[serde(default)]
    pub structure: StructureSpec,
    #[serde(default)]
    pub gating: GatingSpec,
    #[serde(default)]
    pub strength: StrengthSpec,
    /// sigma_xi (s^-1/2; for stress_rate: at |stress rate| = rate_ref).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
    /// Reference stress rate (Pa/s) and exponent of the stress_rate strength.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_ref: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m: Option<f64>,
    /// Reference plastic rate of the rate gate (1/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda_ref: Option<f64>,
}

pub use super::solver::FlowMethod;

/// `[solver]`: the scheme (required), its step `dt` (required) and the
/// step-control keys the pore scene has too, parsed and checked by
/// `sections::steps`.
pub type FlowSolver = Solver<FlowMethod>;

impl MethodKey for FlowMethod {
    const DEFAULT: Option<Self> = None;
    const AUTO_DT: bool = false;
    const ATOL_UNIT: &'static str = "1, a plastic strain";
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowOutput {
    /// End of the simulated window (s).
    pub t_end: f64,
    #[serde(default = "default_times")]
    pub times: Times,
    #[serde(default = "default_variables")]
    pub variables: Vec<String>,
    #[serde(default = "default_quantiles")]
    pub quantiles: Vec<f64>,
    #[serde(default)]
    pub sample_paths: u64,
    #[serde(default = "default_quantile_accuracy")]
    pub quantile_accuracy: f64,
    #[serde(default)]
    pub histogram_bins: u32,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub histogram_range: BTreeMap<String, [f64; 2]>,
    /// Windows w (s) for the statistics of the plastic work over w.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub work_windows: Vec<f64>,
}

fn default_times() -> Times {
    Times::Count(51)
}

pub fn default_variables() -> Vec<String> {
    [
        "eps_p_xx", "eps_p_yy", "eps_p_zz", "eps_p_v", "kappa", "p", "q", "f", "W_p",
    ]
    .map(String::from)
    .to_vec()
}

fn default_quantiles() -> Vec<f64> {
    vec![0.05, 0.5, 0.95]
}

fn default_quantile_accuracy() -> f64 {
    0.005
}

impl FlowScene {
    /// Parse and validate TOML text; `origin` prefixes parse errors.
    pub fn from_toml(text: &str, origin: &str) -> crate::Result<FlowScene> {
        let de = toml::Deserializer::parse(text)
            .map_err(|e| crate::Error::Parse(format!("{origin}: {e}")))?;
        let s = Self::from_deserializer(de).map_err(|e| match e {
            crate::Error::Parse(m) => crate::Error::Parse(format!("{origin}: {m}")),
            other => other,
        })?;
        super::validate::resolve(&s)?;
        Ok(s)
    }

    /// Validate and plan the scene: a run takes this plan (with
    /// `FlowPlan::overridden` for run-time overrides) instead of planning again.
    pub fn check_plan(&self) -> crate::Result<super::plan::FlowPlan> {
        super::plan::FlowPlan::new(self, &crate::sections::Overrides::default())
    }

    /// Deserialize (not validate) from any serde source, naming the key path.
    pub fn from_deserializer<'de, D>(de: D) -> crate::Result<FlowScene>
    where
        D: serde::Deserializer<'de>,
        D::Error: std::fmt::Display,
    {
        crate::sections::de::with_key_path(de, |path, inner| {
            if path == "." || path.is_empty() {
                format!("scene: {inner}")
            } else {
                format!("scene key `{path}`: {inner}")
            }
        })
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialize scene: {e}\n"))
    }
}

/// Whether TOML text declares `model = "flow"` (anything else, including
/// text that does not parse, goes to the pore model's parser and its errors).
pub fn declares_flow(text: &str) -> bool {
    toml::from_str::<toml::Table>(text)
        .ok()
        .and_then(|t| t.get("model").and_then(|v| v.as_str().map(|s| s == "flow")))
        .unwrap_or(false)
}
