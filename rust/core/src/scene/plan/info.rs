//! What `check` prints and Python's `Result.plan` holds.

use super::{Plan, Stability, Variant};
use crate::ensemble::pore_path::PathModel;
use crate::models::pore_thermal::ThermalMaterial;
use crate::scene::material::IsothermalMaterial;
use crate::scene::schema::{BrownianKind, Method};
use crate::sections::RunSize;
use serde::Serialize;

/// What `check` prints and Python's `Result.plan` holds.
#[derive(Debug, Clone, Serialize)]
pub struct PlanInfo {
    pub variant: Variant,
    pub reasons: Vec<String>,
    pub state_size: usize,
    pub state: String,
    pub solver: Method,
    pub strong_order: f64,
    pub weak_order: f64,
    /// The stochastic integral the scheme converges to.
    pub calculus: &'static str,
    pub brownian: BrownianKind,
    pub dt_max: f64,
    /// Adaptive runs: whether on, rtol, atol (m), dt_min (s), the finest level.
    pub adaptive: Option<AdaptiveInfo>,
    /// Weak Richardson extrapolation from runs at dt and dt/2.
    pub richardson: bool,
    /// Steps, outputs, paths, seed and chunk.
    #[serde(flatten)]
    pub run: RunSize,
    pub material: IsothermalMaterial,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thermal_material: Option<ThermalMaterial>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shells: Option<usize>,
    pub noise: serde_json::Value,
    pub p_threshold: f64,
    pub t_inertial: f64,
    pub stability: Stability,
    pub memory_bytes: u64,
    pub warnings: Vec<String>,
    /// How the plan chose dt, when the scene gave none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt_rule: Option<String>,
    /// How the plan chose the shells, under `physics.shells = "auto"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shells_rule: Option<super::ShellChoice>,
    /// estimator = "mlmc": the level plan the run starts from.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mlmc: Option<crate::ensemble::mlmc::LevelPlan>,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct AdaptiveInfo {
    pub rtol: f64,
    pub atol: f64,
    pub dt_min: f64,
    pub max_level: u32,
}

impl Plan {
    pub fn info(&self, threads: usize) -> PlanInfo {
        PlanInfo {
            variant: self.variant,
            reasons: self.reasons.clone(),
            state_size: match self.variant {
                Variant::QuasiStatic => 1,
                Variant::IsothermalEnergy => 4,
                _ => 2 + self.cells() + usize::from(self.path_model.is_some()),
            },
            state: match self.variant {
                Variant::QuasiStatic => "a (m)".into(),
                Variant::IsothermalEnergy => "a (m), v (m/s), work (J), heat (J)".into(),
                Variant::ThermalShells => {
                    format!("a (m), v (m/s), T_1..T_{} (K), work (J)", self.cells())
                }
                Variant::ThermalClosedForm => "a (m), v (m/s), work (J)".into(),
                _ => "a (m), v (m/s)".into(),
            },
            solver: self.method,
            strong_order: self.orders().0,
            weak_order: self.orders().1,
            calculus: self.orders().2,
            brownian: self.scene.solver.brownian,
            dt_max: self.scene.solver.base_dt(),
            adaptive: self.adaptive.map(|t| AdaptiveInfo {
                rtol: t.rtol,
                atol: t.atol,
                dt_min: self.scene.solver.base_dt() / (1u64 << t.max_level) as f64,
                max_level: t.max_level,
            }),
            richardson: self.richardson,
            run: RunSize {
                steps: self.grid.total_steps,
                output_times: self.grid.times.len(),
                paths: self.paths,
                paths_requested: self.scene.ensemble.paths,
                seed: self.seed,
                chunk: self.chunk,
            },
            material: self.material,
            thermal_material: self.thermal_material,
            shells: (self.cells() > 0).then(|| self.cells()),
            noise: match &self.path_model {
                Some(PathModel::Shells(t) | PathModel::ClosedForm(t)) => {
                    serde_json::to_value(t.noise).unwrap_or_default()
                }
                _ => serde_json::to_value(self.model.noise).unwrap_or_default(),
            },
            p_threshold: self.p_threshold,
            t_inertial: self.t_inertial,
            stability: self.stability,
            memory_bytes: self.memory_bytes(threads),
            warnings: self.warnings.clone(),
            dt_rule: self.dt_rule.clone(),
            shells_rule: self.shells_rule.clone(),
            mlmc: self.mlmc_spec().ok().flatten().map(|spec| {
                crate::ensemble::mlmc::level_plan(
                    &spec,
                    &self.layout(),
                    self.grid.total_steps,
                    crate::sections::mlmc::omitted(),
                )
            }),
        }
    }
}
