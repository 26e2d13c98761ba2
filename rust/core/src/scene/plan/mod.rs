//! Scene -> Plan: the one place that decides what a scene needs. It picks the
//! model variant (a noise-free scene is one deterministic path), resolves the
//! material, and lays the step grid so that every output time and every
//! loading breakpoint is a step boundary.

pub(crate) mod adaptive;
mod auto;
mod expected;
mod grid;
mod info;
mod job;
mod memory;
mod orders;
mod quiet;
mod richardson;
mod shells;
pub use shells::{ShellChoice, distance as pilot_distance, pilot as shell_pilot};
mod stability;
mod structure;
mod variant;

use adaptive::adaptive_tolerance;
pub use auto::{
    AUTO_DT_INERTIAL_ADAPTIVE, AUTO_DT_INERTIAL_FIXED, AUTO_DT_LIMIT_FRACTION,
    AUTO_DT_OUTPUT_FRACTION, AUTO_DT_RELAX_FRACTION,
};
use auto::{auto_dt, auto_method};
use grid::grid;
pub use grid::{Grid, Segment};
pub use info::{AdaptiveInfo, PlanInfo};
pub use stability::Stability;
use stability::unstable_below;
use variant::choose_variant;
pub use variant::{AUTO_INERTIA_RATIO, Variant};

use super::material::IsothermalMaterial;
use super::schema::{Collapsed, Method, Scene, Shells, Var};
use super::validate::{planned, validate};
use crate::ensemble::LEAF;
use crate::ensemble::pore_path::PathModel;
use crate::error::Result;
use crate::models::loading::PressureHistory;
use crate::models::pore_iso::PoreIso;
use crate::models::pore_thermal::ThermalMaterial;
use crate::noise::PlanNoise;
use crate::solvers::adaptive::Tolerance;

pub use crate::sections::Overrides;

#[derive(Debug, Clone)]
pub struct Plan {
    pub scene: Scene,
    pub variant: Variant,
    pub material: IsothermalMaterial,
    pub model: PoreIso,
    pub method: Method,
    pub grid: Grid,
    /// Paths simulated (1 for a deterministic variant).
    pub paths: u64,
    pub seed: u64,
    /// Paths per parallel work item, a multiple of `LEAF`.
    pub chunk: u64,
    pub vars: Vec<Var>,
    pub quantiles: Vec<f64>,
    pub sample_paths: u64,
    pub collapsed: Collapsed,
    pub quantile_accuracy: f64,
    pub stability: Stability,
    /// Static Carroll-Holt collapse threshold at a0 (Pa).
    pub p_threshold: f64,
    /// Inertial time a0 sqrt(rho / |P|max) (s).
    pub t_inertial: f64,
    pub warnings: Vec<String>,
    /// Why this plan cannot run (a dt the chosen solver cannot take), if so.
    pub refusal: Option<String>,
    /// How the plan chose dt, when the scene gave none (`auto_dt`).
    pub dt_rule: Option<String>,
    /// How the plan chose the shells under `physics.shells = "auto"`.
    pub shells_rule: Option<ShellChoice>,
    /// The per-path model of the variants beyond (a, v) in SIMD lanes.
    pub path_model: Option<PathModel>,
    /// Why the variant was chosen.
    pub reasons: Vec<String>,
    /// Hot-spot temperature of `hotspot_radius` (K).
    pub hotspot_t: f64,
    pub thermal_material: Option<ThermalMaterial>,
    /// The scene's noise, resolved once (sigma0 and the other strengths).
    pub noise: PlanNoise,
    /// The step control of adaptive runs.
    pub adaptive: Option<Tolerance>,
    /// Weak Richardson extrapolation: the runner runs `richardson_pair`.
    pub richardson: bool,
    /// Normals per step of the stream: 2 makes each step's increment the sum
    /// of the two half steps' of a run at dt/2 (the coarse Richardson run).
    pub substeps: u32,
}

pub use crate::ensemble::target::{SemBound, Target};

impl Plan {
    /// Validate and plan `scene` with the run-time overrides applied first
    /// (so an override can mend the scene's own paths or chunk).
    pub fn new(scene: &Scene, o: &Overrides) -> Result<Plan> {
        let mut scene = scene.clone();
        o.apply(&mut scene.ensemble);
        Plan::compile(scene)
    }

    /// The plan of a validated plan's scene under other run-time overrides,
    /// without planning again: overrides change only the ensemble's paths,
    /// seed and chunk, so only their checks run.
    pub fn overridden(mut self, o: &Overrides) -> Result<Plan> {
        if o.paths.is_none() && o.seed.is_none() && o.chunk.is_none() {
            return Ok(self);
        }
        o.apply(&mut self.scene.ensemble);
        super::validate::ensemble(&self.scene)?;
        let paths = if self.noise_free() {
            1
        } else {
            self.scene.ensemble.paths
        };
        self.paths = paths;
        self.seed = self.scene.ensemble.seed;
        self.chunk = self.scene.ensemble.chunk.div_ceil(LEAF) * LEAF;
        self.sample_paths = self.scene.output.sample_paths.min(paths);
        Ok(self)
    }

    /// Validate and plan a scene as given: every invalid-scene error comes
    /// from `validate` and its plan-stage checks (`validate::planned`).
    pub fn compile(mut scene: Scene) -> Result<Plan> {
        validate(&scene)?;
        let shells_rule = if scene.physics.thermal && scene.physics.shells == Shells::Auto {
            let c = shells::choose(&scene)?;
            scene.physics.shells = Shells::Count(c.shells);
            Some(c)
        } else {
            None
        };
        let t0 = scene.physics.t0;
        let material = super::material::at_t0(&scene.material, t0, scene.physics.thermal)?;
        let g = scene.geometry.clone();
        let vol = match (g.b0, g.alpha0) {
            (Some(b0), _) => b0.powi(3) - g.a0.powi(3),
            (None, Some(al)) => g.a0.powi(3) / (al - 1.0),
            (None, None) => unreachable!("validate requires b0 or alpha0"),
        };
        // sigma0 and the other strengths are resolved here, once.
        let plan_noise = PlanNoise::new(
            super::resolve::noise(&scene.noise)?,
            scene.physics.t0,
            material.eta,
        );
        let noise = plan_noise.gain();
        let model = PoreIso::new(
            material.rho,
            material.y,
            material.eta,
            vol,
            g.a0,
            scene.output.collapse * g.a0,
            noise,
        );
        if let (crate::sections::Estimator::Mlmc, Some(dt)) =
            (scene.ensemble.estimator, scene.ensemble.level0_dt)
        {
            // Level 0 steps at level0_dt: the plan is laid out at it.
            scene.solver.dt = dt;
            scene.solver.dt_given = true;
            super::validate::steps(&scene)?;
        }
        let history = PressureHistory::new(&super::resolve::loading(&scene.loading)?);
        let dt_rule = if scene.solver.dt_is_auto() {
            let rule = auto_dt(&mut scene, &model, &plan_noise, &history)?;
            super::validate::steps(&scene)?;
            Some(rule)
        } else {
            None
        };
        let grid = grid(&scene, &history);
        planned::tree_segments(&scene, grid.segments.len())?;
        let auto_reason = if scene.solver.method == Method::Auto {
            let mut probe = scene.clone();
            probe.solver.method = Method::Euler;
            let c = choose_variant(&probe, &model, &plan_noise, &grid)?;
            let (m, why) = auto_method(&c, &model, scene.solver.dt, scene.solver.adaptive);
            scene.solver.method = m;
            Some(why)
        } else {
            None
        };
        let mut choice = choose_variant(&scene, &model, &plan_noise, &grid)?;
        choice.reasons.extend(auto_reason);
        let variant = choice.variant;
        let rate_a0 = model.viscous_rate(g.a0);
        let rate_c = model.viscous_rate(model.a_min);
        let stability = Stability {
            rate_at_a0: rate_a0,
            rate_at_collapse: rate_c,
            dt_limit_at_a0: 2.0 / rate_a0,
            dt_limit_at_collapse: 2.0 / rate_c,
            unstable_below: unstable_below(&model, scene.solver.smallest_dt()),
        };
        let (_, p_max) = grid.load_range();
        let t_inertial = if p_max > 0.0 {
            g.a0 * (material.rho / p_max).sqrt()
        } else {
            f64::INFINITY
        };
        // Adaptive runs refine down to dt_min where needed: stability is
        // asked of the smallest step.
        let dt = scene.solver.smallest_dt();
        let adaptive = adaptive_tolerance(&scene, &choice, &grid, g.a0)?;
        let seg_steps = grid.segments.iter().map(|s| s.steps).max().unwrap_or(1);
        planned::mlmc(&scene, adaptive.is_some(), seg_steps)?;
        let mut warnings = Vec::new();
        // An explicit step beyond the viscous limit amplifies v every step: the
        // numbers would be noise or spurious collapses. `check` shows the plan
        // with this warning; `run` refuses it (see `refusal`). The implicit
        // method damps at the new v, stable at any dt; the quasi-static SDE has
        // no velocity and its own limit below.
        let quasi = variant == Variant::QuasiStatic;
        let explicit = scene.solver.method != Method::Implicit && !quasi;
        let mut refusal = (explicit && dt > stability.dt_limit_at_a0).then(|| {
            format!(
                "exceeds the explicit stability limit {:.3e} s at a0 (viscous rate {:.3e} 1/s, \
                 4 eta / (rho a0^2) times a geometric factor); the explicit solvers would blow up. \
                 Use dt <= {:.3e} s, or method = \"implicit\"",
                stability.dt_limit_at_a0, rate_a0, stability.dt_limit_at_a0
            )
        });
        if quasi {
            // Linearised rate of the quasi-static motion at a0 (1/s): u relaxes
            // at Y/(2 eta), and with Y = 0 alpha at 3P/(4 eta).
            let rate = (model.y / (2.0 * model.eta)).max(3.0 * p_max / (4.0 * model.eta));
            if dt * rate > 1.0 {
                refusal = Some(format!(
                    "exceeds 1 / rate = {:.3e} s, the quasi-static relaxation time at a0 \
                     (rate max(Y/(2 eta), 3|P|/(4 eta)) = {rate:.3e} 1/s); use dt <= {:.3e} s",
                    1.0 / rate,
                    0.05 / rate
                ));
            } else if dt * rate > 0.05 {
                warnings.push(format!(
                    "solver.dt = {dt:e} s is coarse against the quasi-static relaxation time \
                     {:.3e} s: expect O(dt) bias",
                    1.0 / rate
                ));
            }
        }
        if let Some(r) = &refusal {
            warnings.push(format!("solver.dt = {dt:e} {r}; `run` refuses this scene"));
        }
        if explicit && refusal.is_none() && stability.unstable_below > 2.0 * model.a_min {
            warnings.push(format!(
                "solver.dt = {dt:e} s exceeds the explicit stability limit for radii below {:.3e} m \
                 ({:.3} a0): paths that shrink that far are integrated unstably; reduce dt to \
                 {:.3e} s to cover collapse",
                stability.unstable_below,
                stability.unstable_below / g.a0,
                stability.dt_limit_at_collapse
            ));
        }
        if !quasi && dt > t_inertial / 20.0 {
            warnings.push(format!(
                "solver.dt = {dt:e} s is coarse against the inertial time {t_inertial:.3e} s: expect O(dt) bias"
            ));
        }
        let admitted = structure::admits(
            &structure::structure(&model, choice.path_model.as_ref()),
            scene.solver.method,
        );
        planned::platen_variant(choice.variant, admitted)?;
        warnings.extend(choice.warnings);
        let paths = if choice.noise_free {
            1
        } else {
            scene.ensemble.paths
        };
        let hotspot_t = scene
            .output
            .hotspot_t
            .or(choice.thermal.map(|t| t.tm))
            .unwrap_or(f64::INFINITY);
        let chunk = scene.ensemble.chunk.div_ceil(LEAF) * LEAF;
        let o = &scene.output;
        let mut vars = o.variables.clone();
        // Thermal runs always carry the energy balance, so drift is visible;
        // adaptive runs their step counts.
        let mut implied = Vec::new();
        if matches!(variant, Variant::ThermalShells | Variant::ThermalClosedForm) {
            implied.extend([Var::Work, Var::Balance]);
            // The random stress works on the wall: without it the balance
            // would read as an energy error.
            if !choice.noise_free {
                implied.push(Var::NoiseWork);
            }
        }
        if adaptive.is_some() {
            implied.extend([Var::Steps, Var::Rejected]);
        }
        for v in implied {
            if !vars.contains(&v) {
                vars.push(v);
            }
        }
        let mut plan = Plan {
            variant,
            material,
            model,
            method: scene.solver.method,
            grid,
            paths,
            seed: scene.ensemble.seed,
            chunk,
            vars,
            quantiles: o.quantiles.clone(),
            sample_paths: o.sample_paths.min(paths),
            collapsed: o.collapsed,
            quantile_accuracy: o.quantile_accuracy,
            stability,
            p_threshold: model.static_threshold(g.a0),
            t_inertial,
            warnings,
            refusal,
            dt_rule,
            shells_rule,
            path_model: choice.path_model,
            adaptive,
            richardson: scene.solver.richardson,
            substeps: 1,
            reasons: choice.reasons,
            hotspot_t,
            thermal_material: choice.thermal,
            noise: plan_noise,
            scene,
        };
        if plan.thermal_lanes() {
            plan.reasons.push(
                "lanes: the field's points in SIMD vectors across paths (groups of 16); a step \
                 that crosses an event or that the controller refines is taken by its path \
                 alone, with the same bits"
                    .into(),
            );
        }
        let why = plan.orders_reason();
        plan.reasons.push(why);
        Ok(plan)
    }

    /// Shells of a thermal plan (0 otherwise).
    pub fn cells(&self) -> usize {
        match &self.path_model {
            Some(PathModel::Shells(t) | PathModel::ClosedForm(t)) => t.cells.len(),
            _ => 0,
        }
    }

    /// The noise model in words, as `check` prints it (from the resolved
    /// noise, not the plan's JSON).
    pub fn describe_noise(&self) -> String {
        self.noise.describe(self.cells() > 0)
    }

    /// No noise: one path stands for the ensemble.
    pub fn noise_free(&self) -> bool {
        self.noise_is_none()
    }

    fn noise_is_none(&self) -> bool {
        match &self.path_model {
            Some(PathModel::Shells(t) | PathModel::ClosedForm(t)) => t.noise.is_none(),
            _ => self.model.noise.is_none(),
        }
    }

    /// The output layout of a run of this plan.
    pub fn layout(&self) -> crate::ensemble::Layout {
        let o = &self.scene.output;
        let mut vars: Vec<String> = self.vars.iter().map(|v| v.name().to_string()).collect();
        if o.profiles {
            for i in 0..self.cells() {
                vars.push(format!("T[{i}]"));
                vars.push(format!("r[{i}]"));
            }
        }
        let mut events = vec!["collapse".to_string()];
        if self.cells() > 0 {
            events.push("melting".into());
            if o.t_ign.is_some() {
                events.push("ignition".into());
            }
        }
        let mut histogram_range: Vec<Option<(f64, f64)>> = self
            .vars
            .iter()
            .map(|v| o.histogram_range.get(v).map(|&[lo, hi]| (lo, hi)))
            .collect();
        histogram_range.resize(vars.len(), None);
        crate::ensemble::Layout {
            times: self.grid.times.clone(),
            vars,
            events,
            quantiles: self.quantiles.clone(),
            quantile_accuracy: self.quantile_accuracy,
            sample_paths: self.sample_paths,
            histogram_bins: o.histogram_bins,
            histogram_range,
            paths: self.paths,
            chunk: self.chunk,
            seed: self.seed,
        }
    }

    /// The resolved `[ensemble.target_sem]`, if the scene has one.
    pub fn target(&self) -> Result<Option<Target>> {
        crate::sections::target::resolve_opt(
            self.scene.ensemble.target_sem.as_ref(),
            self.scene.output.t_end,
            &self.grid.times,
            &self.vars,
            self.layout().vars.len(),
        )
    }

    /// The scene's MLMC estimator resolved against the layout, if it asks
    /// for one.
    pub fn mlmc_spec(&self) -> Result<Option<crate::ensemble::mlmc::Spec>> {
        crate::sections::mlmc::resolve(
            &self.scene.ensemble,
            self.scene.output.t_end,
            &self.grid.times,
            &self.vars,
            self.layout().vars.len(),
            self.scene.solver.base_dt(),
            self.orders().1,
        )
    }

    /// One side of an MLMC level pair (`ensemble::Job::level`).
    pub fn mlmc_level(&self, halvings: u32, seed: u64, coarse: bool) -> Plan {
        let mut p = self.clone();
        let f = 1u64 << halvings;
        for s in &mut p.grid.segments {
            s.steps *= f;
            // Exact: a power of 2.
            s.h /= f as f64;
            s.sqrt_h = s.h.sqrt();
        }
        p.grid.total_steps *= f;
        p.seed = seed;
        p.substeps = if coarse { 2 } else { 1 };
        p.richardson = false;
        p.sample_paths = 0;
        p
    }

    /// The error a run of this plan must stop with, if any.
    pub fn check_runnable(&self) -> Result<()> {
        match &self.refusal {
            None => Ok(()),
            Some(r) => Err(crate::error::Error::invalid(
                if self.adaptive.is_some() {
                    "solver.dt_min"
                } else {
                    "solver.dt"
                },
                format!("{:e}", self.scene.solver.smallest_dt()),
                r.clone(),
            )),
        }
    }
}
