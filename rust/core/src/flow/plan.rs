//! Flow scene -> plan: the model, the step grid (every output time, loading
//! breakpoint and work-window start is a step boundary), the recorded
//! variables, and the explicit stability estimate.

use super::scene::FlowScene;
use super::solver::{FlowMethod, FlowModel, NO_LOAD};
use super::tensor::COMPONENTS;
use super::validate::resolve;
use crate::brownian::BrownianKind;
use crate::ensemble::LEAF;
use crate::error::{Error, Result};
use crate::sections::Overrides;
use crate::sections::RunSize;
use crate::sections::check::num;
use crate::solvers::adaptive::Tolerance;
use serde::Serialize;

/// A recorded quantity of one path at an output time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlowVar {
    EpsP(usize),
    Eps(usize),
    Sigma(usize),
    EpsPV,
    EpsPEq,
    EpsV,
    Kappa,
    P,
    Q,
    F,
    Lambda,
    Wp,
    Angle,
    /// W_p(t) - W_p(t - w) for window i (Pa).
    WorkOver(usize),
    /// 1 if the plastic work over window i is negative, else 0.
    NegWork(usize),
    /// Steps the path has taken so far (accepted ones).
    Steps,
    /// Steps its adaptive control has rejected so far.
    Rejected,
}

impl FlowVar {
    pub fn parse(name: &str) -> Option<FlowVar> {
        for (i, c) in COMPONENTS.iter().enumerate() {
            if name.strip_prefix("eps_p_") == Some(c) {
                return Some(FlowVar::EpsP(i));
            }
            if name.strip_prefix("eps_") == Some(c) {
                return Some(FlowVar::Eps(i));
            }
            if name.strip_prefix("sigma_") == Some(c) {
                return Some(FlowVar::Sigma(i));
            }
        }
        Some(match name {
            "eps_p_v" => FlowVar::EpsPV,
            "eps_p_eq" => FlowVar::EpsPEq,
            "eps_v" => FlowVar::EpsV,
            "kappa" => FlowVar::Kappa,
            "p" => FlowVar::P,
            "q" => FlowVar::Q,
            "f" => FlowVar::F,
            "lambda" => FlowVar::Lambda,
            "W_p" => FlowVar::Wp,
            "angle" => FlowVar::Angle,
            "steps" => FlowVar::Steps,
            "rejected" => FlowVar::Rejected,
            _ => return None,
        })
    }
}

/// Column names of the window variables.
pub fn work_name(w: f64) -> String {
    format!("dW_p[{}]", num(w))
}
pub fn neg_work_name(w: f64) -> String {
    format!("neg_W_p[{}]", num(w))
}

/// Equal steps from the previous knot to the next: segment i ends at knot
/// i and records `knot_output[i]` (the load piece is unused: the flow
/// controls are functions of time).
pub use crate::ensemble::grid::Segment as FlowSegment;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FlowStability {
    /// Linearised relaxation rate of the explicit scheme (1/s), at f = f_ref for m != 1.
    pub stiffness_rate: f64,
    /// 2 / stiffness_rate (s); infinite without stiffness.
    pub dt_limit: f64,
}

#[derive(Debug, Clone)]
pub struct FlowPlan {
    pub scene: FlowScene,
    pub model: FlowModel,
    pub method: FlowMethod,
    /// Knot times (s), ascending, starting after 0; `knot_output[i]` is the
    /// output recorded at knot i, if any.
    pub knots: Vec<f64>,
    pub knot_output: Vec<Option<usize>>,
    pub segments: Vec<FlowSegment>,
    pub times: Vec<f64>,
    pub record_initial: bool,
    pub total_steps: u64,
    pub vars: Vec<FlowVar>,
    pub var_names: Vec<String>,
    pub windows: Vec<f64>,
    /// For window i and output k: the knot index of t_k - w (None: t_k < w;
    /// Some(usize::MAX): t_k - w = 0, the start).
    pub window_start: Vec<Vec<Option<usize>>>,
    pub paths: u64,
    pub paths_requested: u64,
    pub seed: u64,
    pub chunk: u64,
    pub stability: FlowStability,
    pub warnings: Vec<String>,
    pub refusal: Option<String>,
    /// Where the Wiener increments come from.
    pub brownian: BrownianKind,
    /// Stream normals per step (2: each step's increment is the sum of its
    /// halves', the coarse run of a Richardson pair or of an MLMC level).
    pub substeps: u32,
    /// The step control of adaptive runs.
    pub adaptive: Option<Tolerance>,
    /// Weak Richardson extrapolation: the runner runs `richardson_pair`.
    pub richardson: bool,
    /// Step Euler paths on fixed steps in SIMD lanes (`flow::lanes`); false
    /// keeps every path on the scalar step (the same bits, slower).
    pub lanes: bool,
}

/// The start of the path (time 0) as a knot marker.
pub const START: usize = usize::MAX;

#[derive(Debug, Clone, Serialize)]
pub struct FlowPlanInfo {
    pub model: &'static str,
    pub variant: &'static str,
    pub state_size: usize,
    pub state: &'static str,
    pub solver: FlowMethod,
    pub strong_order: f64,
    pub weak_order: f64,
    pub dt_max: f64,
    /// Steps, outputs, paths, seed and chunk.
    #[serde(flatten)]
    pub run: RunSize,
    pub yield_surface: super::yield_surface::YieldSurface,
    pub potential: super::potential::Potential,
    pub perzyna: super::perzyna::Perzyna,
    pub noise: Option<super::noise::FlowNoise>,
    pub elastic: Option<super::loading::Elastic>,
    pub control: &'static str,
    pub stability: FlowStability,
    pub variables: Vec<String>,
    pub work_windows: Vec<f64>,
    pub memory_bytes: u64,
    pub brownian: BrownianKind,
    pub adaptive: bool,
    pub richardson: bool,
    pub warnings: Vec<String>,
    /// Why the scheme has its orders (the model's noise structure).
    pub reasons: Vec<String>,
    /// estimator = "mlmc": the level plan the run starts from.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mlmc: Option<crate::ensemble::mlmc::LevelPlan>,
}

const NO_NOISE: &str = "the scene has no noise: ";

/// Adaptive tolerances on the plastic strain when the scene gives none.
pub const DEFAULT_RTOL: f64 = 1e-3;
pub const DEFAULT_ATOL: f64 = 1e-6;

fn no_noise(paths_requested: u64) -> String {
    format!("{NO_NOISE}one deterministic path stands for the {paths_requested} requested")
}

/// Run-time overrides, checked here where they are applied (the scene's own
/// values passed validation).
fn apply(scene: &mut FlowScene, ov: &Overrides) -> Result<()> {
    ov.apply(&mut scene.ensemble);
    if scene.ensemble.paths == 0 {
        return Err(Error::invalid("paths", 0, "must be >= 1"));
    }
    if scene.ensemble.chunk == 0 {
        return Err(Error::invalid("chunk", 0, "must be >= 1"));
    }
    Ok(())
}

impl FlowPlan {
    pub fn new(scene: &FlowScene, ov: &Overrides) -> Result<FlowPlan> {
        let model = resolve(scene)?;
        let mut scene = scene.clone();
        apply(&mut scene, ov)?;
        let times = scene.output.times.resolve(scene.output.t_end);
        let last = times[times.len() - 1];
        let tol = 1e-12 * last.max(f64::MIN_POSITIVE);
        let windows = scene.output.work_windows.clone();
        // Knots: outputs, loading breakpoints and window starts, in (0, last].
        let mut cand: Vec<(f64, Option<usize>)> = times
            .iter()
            .enumerate()
            .filter(|(_, t)| **t > 0.0)
            .map(|(i, &t)| (t, Some(i)))
            .collect();
        for b in model.control.breakpoints() {
            if b > 0.0 && b < last {
                cand.push((b, None));
            }
        }
        for &w in &windows {
            for &t in &times {
                if t - w > tol {
                    cand.push((t - w, None));
                }
            }
        }
        cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.is_some().cmp(&a.1.is_some())));
        let mut knots: Vec<f64> = Vec::new();
        let mut knot_output: Vec<Option<usize>> = Vec::new();
        for (t, out) in cand {
            match knots.last() {
                Some(&prev) if (t - prev).abs() <= tol => {
                    let last_out = knot_output.len() - 1;
                    if knot_output[last_out].is_none() {
                        knot_output[last_out] = out;
                        if out.is_some() {
                            let i = knots.len() - 1;
                            knots[i] = t;
                        }
                    }
                }
                _ => {
                    knots.push(t);
                    knot_output.push(out);
                }
            }
        }
        let mut keys = scene.solver.clone();
        // MLMC's level 0 steps at level0_dt.
        if scene.ensemble.estimator == crate::sections::Estimator::Mlmc {
            if let Some(d) = scene.ensemble.level0_dt {
                keys.dt = d;
            }
        }
        let mut segments = Vec::with_capacity(knots.len());
        let mut t = 0.0;
        for (&tk, &out) in knots.iter().zip(&knot_output) {
            segments.push(keys.segment(t, tk, NO_LOAD, out));
            t = tk;
        }
        let total_steps = segments.iter().map(|s| s.steps).sum();
        keys.check_segments(segments.len())?;
        keys.check_refinement(segments.iter().map(|s| s.steps))?;
        let adaptive = keys.adaptive.then(|| {
            let max_level = keys.max_level();
            Tolerance {
                rtol: keys.rtol.unwrap_or(DEFAULT_RTOL),
                atol: keys.atol.unwrap_or(DEFAULT_ATOL),
                tau: keys.base_dt(),
                max_level,
                locate_level: max_level,
            }
        });
        let window_start = windows
            .iter()
            .map(|&w| {
                times
                    .iter()
                    .map(|&tk| {
                        let t0 = tk - w;
                        if t0 < -tol {
                            None
                        } else if t0.abs() <= tol {
                            Some(START)
                        } else {
                            knots.iter().position(|&k| (k - t0).abs() <= tol)
                        }
                    })
                    .collect()
            })
            .collect();
        let mut vars = Vec::new();
        let mut var_names = Vec::new();
        for v in &scene.output.variables {
            vars.push(
                FlowVar::parse(v)
                    .ok_or_else(|| Error::invalid("output.variables", v, "unknown variable"))?,
            );
            var_names.push(v.clone());
        }
        for (i, &w) in windows.iter().enumerate() {
            vars.push(FlowVar::WorkOver(i));
            var_names.push(work_name(w));
            vars.push(FlowVar::NegWork(i));
            var_names.push(neg_work_name(w));
        }
        let stochastic = model.noise.is_some();
        let paths_requested = scene.ensemble.paths;
        let paths = if stochastic { paths_requested } else { 1 };
        let chunk = scene.ensemble.chunk.div_ceil(LEAF) * LEAF;
        let rate = model.stiffness_rate(model.perzyna.f_ref);
        let stability = FlowStability {
            stiffness_rate: rate,
            dt_limit: if rate > 0.0 {
                2.0 / rate
            } else {
                f64::INFINITY
            },
        };
        let method = scene.solver.method;
        let mut warnings = Vec::new();
        // Adaptive steps may shrink below the limit but start at the base step.
        let refusal =
            (method == FlowMethod::Euler && keys.base_dt() > stability.dt_limit).then(|| {
                format!(
                    "exceeds the explicit stability limit {:.3e} s of the Perzyna relaxation \
                 (rate {:.3e} 1/s = d lambda/d f times the elastic and hardening stiffness{}); \
                 explicit Euler would oscillate and blow up. Use dt <= {:.3e} s, or \
                 method = \"implicit\" (drift-implicit, return-mapping-like, any dt)",
                    stability.dt_limit,
                    rate,
                    if model.perzyna.m != 1.0 {
                        ", at f = f_ref"
                    } else {
                        ""
                    },
                    stability.dt_limit
                )
            });
        if let Some(r) = &refusal {
            warnings.push(format!(
                "solver.dt = {:e} {r}; `run` refuses this scene",
                keys.base_dt()
            ));
        }
        if !stochastic && paths_requested > 1 {
            warnings.push(no_noise(paths_requested));
        }
        Ok(FlowPlan {
            record_initial: times[0] == 0.0,
            scene,
            model,
            method,
            knots,
            knot_output,
            segments,
            times,
            total_steps,
            vars,
            var_names,
            windows,
            window_start,
            paths,
            paths_requested,
            seed: 0,
            chunk,
            stability,
            warnings,
            refusal,
            brownian: keys.brownian,
            substeps: 1,
            adaptive,
            richardson: keys.richardson,
            lanes: true,
        }
        .with_seed())
    }

    /// The plan under other run-time overrides, without planning again:
    /// they change only the ensemble's paths, seed and chunk.
    pub fn overridden(mut self, ov: &Overrides) -> Result<FlowPlan> {
        apply(&mut self.scene, ov)?;
        self.paths_requested = self.scene.ensemble.paths;
        self.paths = if self.model.noise.is_some() {
            self.paths_requested
        } else {
            1
        };
        self.chunk = self.scene.ensemble.chunk.div_ceil(LEAF) * LEAF;
        self.warnings.retain(|w| !w.starts_with(NO_NOISE));
        if self.model.noise.is_none() && self.paths_requested > 1 {
            self.warnings.push(no_noise(self.paths_requested));
        }
        Ok(self.with_seed())
    }

    fn with_seed(mut self) -> Self {
        self.seed = self.scene.ensemble.seed;
        self
    }

    pub fn check_runnable(&self) -> Result<()> {
        match &self.refusal {
            None => Ok(()),
            Some(r) => Err(Error::invalid(
                "solver.dt",
                format!("{:e}", self.scene.solver.base_dt()),
                r.clone(),
            )),
        }
    }

    /// Whether the noise increment is independent of the state (or there is
    /// no noise): the model's noise structure decides.
    pub fn additive_noise(&self) -> bool {
        self.structure().additive
    }

    /// The noise structure of the plan's model.
    pub fn structure(&self) -> crate::models::Structure {
        crate::models::Model::<f64>::structure(&self.model)
    }

    /// Why the plan's scheme has the orders `info` reports.
    pub fn reasons(&self) -> Vec<String> {
        let s = self.structure();
        let why = if self.model.noise.is_none() {
            "no noise"
        } else if s.additive {
            "additive noise (constant strength, always on, a fixed covariance): strong order 1"
        } else {
            "state-dependent noise (a stress-dependent strength, gating or the normal-plane \
             structure): strong order 1/2"
        };
        let mut out = vec![format!(
            "{}: strong order {}, weak order {}, {} Wiener components: {why}",
            serde_json::to_value(self.method)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            self.method.strong_order(s.additive),
            self.method.weak_order(),
            s.wiener
        )];
        if self.adaptive.is_some() {
            out.push(
                "adaptive: each base step is halved on the same Brownian path (tree levels or \
                 the bridge below a stream step) where the gap between the step and its \
                 trapezoid (start and end rates averaged) exceeds atol + rtol |eps_p|"
                    .to_string(),
            );
        }
        out.push(if super::lanes::eligible(self) {
            format!(
                "lanes: {} paths per SIMD vector (euler on fixed steps), each with the \
                 scalar step's bits",
                crate::lanes::WIDTH
            )
        } else {
            "lanes: none, one path at a time (the lanes take euler on fixed steps only)".to_string()
        });
        if self.richardson {
            out.push(format!(
                "richardson: 2 m(dt/2) - m(dt) on the same Brownian paths cancels the h term of \
                 the weak error (weak order {} for smooth coefficients; gating and the \
                 yield kink are not smooth)",
                self.method.weak_order() + 1.0
            ));
        }
        out
    }

    /// The two runs of a Richardson plan: (fine at dt/2, coarse at dt
    /// drawing each step as its two halves, so both follow one Brownian
    /// path; on the tree the coarse leaves are the fine leaves' parents).
    pub fn richardson_pair(&self) -> (FlowPlan, FlowPlan) {
        let mut fine = self.clone();
        fine.richardson = false;
        fine.segments.iter_mut().for_each(|s| s.halve());
        fine.total_steps *= 2;
        let mut coarse = self.clone();
        coarse.richardson = false;
        coarse.substeps = 2;
        (fine, coarse)
    }

    pub fn info(&self, threads: usize) -> FlowPlanInfo {
        let cells = (self.times.len() * self.vars.len()) as u64;
        let per_cell = 96 + 8 * self.scene.output.quantiles.len() as u64 * 64;
        FlowPlanInfo {
            model: "flow",
            variant: if self.model.noise.is_some() {
                "flow-stochastic"
            } else {
                "flow-deterministic"
            },
            state_size: 15,
            state: "eps_p (6), eps (6), kappa, W_p, and the stress (6) from the control",
            solver: self.method,
            // Additive noise (constant strength, always on, fixed covariance)
            // keeps Euler-Maruyama at strong order 1; state-dependent noise 0.5.
            strong_order: self.method.strong_order(self.additive_noise()),
            // The extrapolation cancels the leading h term of the weak error.
            weak_order: self.method.weak_order() + f64::from(u8::from(self.richardson)),
            dt_max: self.scene.solver.base_dt(),
            run: RunSize {
                steps: self.total_steps,
                output_times: self.times.len(),
                paths: self.paths,
                paths_requested: self.paths_requested,
                seed: self.seed,
                chunk: self.chunk,
            },
            yield_surface: self.model.yield_surface,
            potential: self.model.potential,
            perzyna: self.model.perzyna,
            noise: self.model.noise,
            elastic: self.model.control.elastic(),
            control: match self.model.control {
                super::loading::Control::Stress(_) => "stress",
                super::loading::Control::Strain { .. } => "strain",
                super::loading::Control::Triaxial { .. } => "triaxial",
            },
            stability: self.stability,
            variables: self.var_names.clone(),
            work_windows: self.windows.clone(),
            memory_bytes: cells * per_cell * (threads as u64 * 4 + 1),
            brownian: self.brownian,
            adaptive: self.adaptive.is_some(),
            richardson: self.richardson,
            warnings: self.warnings.clone(),
            reasons: self.reasons(),
            mlmc: crate::ensemble::Job::mlmc(self)
                .ok()
                .flatten()
                .and_then(|spec| {
                    let layout = crate::ensemble::Job::layout(self).ok()?;
                    let omitted = crate::sections::mlmc::omitted();
                    Some(crate::ensemble::mlmc::level_plan(
                        &spec,
                        &layout,
                        self.total_steps,
                        omitted,
                    ))
                }),
        }
    }
}
