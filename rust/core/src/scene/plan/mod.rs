//! Scene -> Plan: the one place that decides what a scene needs. It picks the
//! model variant (a noise-free scene is one deterministic path), resolves the
//! material, and lays the step grid so that every output time and every
//! loading breakpoint is a step boundary.

mod job;

use super::material::IsothermalMaterial;
use super::schema::{BrownianKind, Collapsed, Discretization, Inertia, Method, Noise, Scene, Var};
use super::validate::validate;
use crate::ensemble::LEAF;
use crate::ensemble::pore_path::PathModel;
use crate::error::Error;
use crate::error::Result;
use crate::models::loading::{Linear, PressureHistory};
use crate::models::pore_iso::PoreIso;
use crate::models::pore_quasi::PoreQuasi;
use crate::models::pore_thermal::{FieldNoise, PoreThermal, ThermalMaterial};
use crate::noise::NoiseGain;
use crate::solvers::adaptive::Tolerance;
use serde::Serialize;

pub use crate::sections::Overrides;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// Isothermal, inertial, no noise: one path stands for the ensemble.
    IsothermalDeterministic,
    /// Isothermal, inertial, with noise: state (a, v), one Wiener process.
    IsothermalStochastic,
    /// Isothermal, inertial, with work and heat integrated per path.
    IsothermalEnergy,
    /// Temperature shells with their heating ODEs.
    ThermalShells,
    /// eta = 0, monotone collapse: closed-form shell temperatures, state (a, v).
    ThermalClosedForm,
    /// Inertia-free: a first-order SDE in a.
    QuasiStatic,
}

/// A run of equal steps between two knots of the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub t0: f64,
    pub steps: u64,
    pub h: f64,
    pub sqrt_h: f64,
    pub load: Linear,
    /// Output index recorded at the end of the segment.
    pub record: Option<usize>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub segments: Vec<Segment>,
    /// Output times (s).
    pub times: Vec<f64>,
    /// Applied pressure at each output time (Pa), from the piece just before it.
    pub pressure: Vec<f64>,
    /// Whether output 0 is t = 0 (recorded before the first step).
    pub record_initial: bool,
    pub total_steps: u64,
}

impl Grid {
    /// (lowest P, largest |P|) (Pa) over the segments' ends: P(t) is
    /// linear within a segment, so these bound it.
    pub fn load_range(&self) -> (f64, f64) {
        self.segments
            .iter()
            .flat_map(|s| [s.load.at(s.t0), s.load.at(s.t0 + s.h * s.steps as f64)])
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), p| {
                (lo.min(p), hi.max(p.abs()))
            })
    }
}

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
    /// The per-path model of the variants beyond (a, v) in SIMD lanes.
    pub path_model: Option<PathModel>,
    /// Why the variant was chosen.
    pub reasons: Vec<String>,
    /// Hot-spot temperature of `hotspot_radius` (K).
    pub hotspot_t: f64,
    pub thermal_material: Option<ThermalMaterial>,
    /// The step control of adaptive runs.
    pub adaptive: Option<Tolerance>,
    /// Weak Richardson extrapolation: the runner runs `richardson_pair`.
    pub richardson: bool,
    /// Normals per step of the stream: 2 makes each step's increment the sum
    /// of the two half steps' of a run at dt/2 (the coarse Richardson run).
    pub substeps: u32,
}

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
    /// Base steps per path (adaptive runs refine them).
    pub steps: u64,
    pub output_times: usize,
    pub paths: u64,
    pub paths_requested: u64,
    pub seed: u64,
    pub chunk: u64,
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
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct AdaptiveInfo {
    pub rtol: f64,
    pub atol: f64,
    pub dt_min: f64,
    pub max_level: u32,
}

/// The step control of an adaptive scene, checked against the variant and
/// the method.
fn adaptive_tolerance(
    scene: &Scene,
    c: &Choice,
    grid: &Grid,
    a0: f64,
) -> Result<Option<Tolerance>> {
    let s = &scene.solver;
    if s.richardson && scene.ensemble.target_sem.is_some() {
        return Err(Error::invalid(
            "solver.richardson",
            "true",
            "makes two runs (dt and dt/2); ensemble.target_sem stops one: drop one of them",
        ));
    }
    if !s.adaptive {
        return Ok(None);
    }
    if c.variant == Variant::QuasiStatic {
        return Err(Error::invalid(
            "solver.adaptive",
            "true",
            "the quasi-static variant takes fixed Euler-Maruyama steps (its Ito drift has no \
             embedded pair here); set inertia = true or adaptive = false",
        ));
    }
    if !matches!(s.method, Method::Heun | Method::Platen15) {
        return Err(Error::invalid(
            "solver.method",
            format!("{:?}", s.method).to_lowercase(),
            "adaptive steps need an embedded error estimate: method = \"heun\" or \"platen15\" \
             (or \"auto\")",
        ));
    }
    if s.brownian == BrownianKind::Stream {
        if let Some(g) = grid
            .segments
            .iter()
            .find(|g| g.steps >= crate::brownian::tree::MAX_REFINED_STEPS)
        {
            return Err(Error::invalid(
                "solver.dt_max",
                super::validate::num(s.base_dt()),
                format!(
                    "gives {} base steps between two output times; adaptive steps on the stream \
                     path allow {}",
                    g.steps,
                    crate::brownian::tree::MAX_REFINED_STEPS
                ),
            ));
        }
    }
    let base = s.base_dt();
    let max_level = ((base / s.smallest_dt()).log2().ceil().max(0.0) as u32)
        .min(crate::brownian::tree::MAX_REFINE);
    // A tree's refined nodes must stay inside their segment's block of words.
    let deepest = grid.segments.iter().map(|g| g.steps.trailing_zeros()).max();
    if s.brownian == BrownianKind::Tree
        && deepest.is_some_and(|d| d + max_level > crate::brownian::tree::MAX_DEPTH)
    {
        return Err(Error::invalid(
            "solver.dt_min",
            super::validate::num(s.smallest_dt()),
            format!(
                "refines a tree of 2^{} steps per segment {max_level} more times; a tree path \
                 holds 2^{} levels: raise dt_min or dt_max",
                deepest.unwrap_or(0),
                crate::brownian::tree::MAX_DEPTH
            ),
        ));
    }
    let rtol = s.rtol.unwrap_or(1e-3);
    Ok(Some(Tolerance {
        rtol,
        atol: s.atol.unwrap_or(1e-3 * rtol * a0),
        tau: base,
        max_level,
        locate_level: max_level,
    }))
}

fn grid(s: &Scene, history: &PressureHistory) -> Grid {
    let times = s.output.times.resolve(s.output.t_end);
    let t_end = s.output.t_end;
    let last_output = times[times.len() - 1];
    // Knots: outputs and loading breakpoints; nothing past the last output.
    let mut knots: Vec<(f64, Option<usize>)> = times
        .iter()
        .enumerate()
        .map(|(i, &t)| (t, Some(i)))
        .collect();
    for &b in history.breakpoints() {
        if b > 0.0 && b < last_output.min(t_end) && !times.contains(&b) {
            knots.push((b, None));
        }
    }
    knots.sort_by(|x, y| x.0.total_cmp(&y.0));
    let record_initial = times[0] == 0.0;
    let dt = s.solver.base_dt();
    let mut segments = Vec::new();
    let mut t = 0.0;
    for (tk, rec) in knots {
        if tk <= t {
            continue;
        }
        let span = tk - t;
        // A relative slack keeps dt that divides the span exactly from adding a step.
        let mut steps = ((span / dt) * (1.0 - 1e-12)).ceil().max(1.0) as u64;
        if s.solver.brownian == BrownianKind::Tree {
            // A segment's tree halves its steps level by level.
            steps = steps.next_power_of_two();
        }
        let h = span / steps as f64;
        segments.push(Segment {
            t0: t,
            steps,
            h,
            sqrt_h: h.sqrt(),
            load: history.piece(0.5 * (t + tk)),
            record: rec,
        });
        t = tk;
    }
    let mut pressure = vec![0.0; times.len()];
    if record_initial {
        pressure[0] = history.piece(0.0).at(0.0);
    }
    for seg in &segments {
        if let Some(k) = seg.record {
            pressure[k] = seg.load.at(seg.t0 + seg.h * seg.steps as f64);
        }
    }
    let total_steps = segments.iter().map(|g| g.steps).sum();
    Grid {
        segments,
        times,
        pressure,
        record_initial,
        total_steps,
    }
}

/// The radius (m) under which the viscous rate makes dt explicitly unstable,
/// found by bisection on the monotone rate; 0 when dt is stable down to collapse.
fn unstable_below(model: &PoreIso, dt: f64) -> f64 {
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

pub use crate::ensemble::target::{SemBound, Target};

/// What `choose_variant` decided, and why.
struct Choice {
    variant: Variant,
    path_model: Option<PathModel>,
    reasons: Vec<String>,
    warnings: Vec<String>,
    noise_free: bool,
    thermal: Option<ThermalMaterial>,
}

/// `method = "auto"`: stiff scenes (dt beyond the explicit viscous limit at
/// a0) take the drift-implicit step; otherwise the quasi-static SDE takes
/// Euler-Maruyama (Ito) with noise and Heun without, the per-path variants
/// Heun, and the isothermal (a, v) variant platen15 with noise (strong 1.5
/// for this additive noise) and Heun without (the same order, fewer stages).
fn auto_method(c: &Choice, model: &PoreIso, dt: f64, adaptive: bool) -> (Method, String) {
    let limit = 2.0 / model.viscous_rate(model.a0);
    let (m, why) = if adaptive && c.variant != Variant::QuasiStatic {
        if c.path_model.is_none() && !c.noise_free {
            (
                Method::Platen15,
                "adaptive steps with additive noise: platen15 with its embedded Euler step"
                    .to_string(),
            )
        } else {
            (
                Method::Heun,
                "adaptive steps: heun with its embedded Euler predictor".to_string(),
            )
        }
    } else if c.variant == Variant::QuasiStatic {
        if c.noise_free {
            (
                Method::Heun,
                "quasi-static without noise: deterministic order 2".to_string(),
            )
        } else {
            (
                Method::Euler,
                "quasi-static with noise: Euler-Maruyama reads the SDE as Ito".to_string(),
            )
        }
    } else if dt > limit {
        (
            Method::Implicit,
            format!("stiff: dt = {dt:e} s exceeds the explicit viscous limit {limit:.3e} s at a0"),
        )
    } else if c.path_model.is_some() {
        (
            Method::Heun,
            "per-path variant within the explicit limit: heun".to_string(),
        )
    } else if c.noise_free {
        (
            Method::Heun,
            "no noise within the explicit limit: heun (order 2)".to_string(),
        )
    } else {
        (
            Method::Platen15,
            "additive noise within the explicit limit: platen15 (strong order 1.5)".to_string(),
        )
    };
    (
        m,
        format!(
            "solver.method = \"auto\" chose {}: {why}",
            format!("{m:?}").to_lowercase()
        ),
    )
}

/// Fractions of the time scales that make the plan's dt (see `auto_dt`).
pub const AUTO_DT_LIMIT_FRACTION: f64 = 0.25;
pub const AUTO_DT_INERTIAL_FIXED: f64 = 1e-3;
pub const AUTO_DT_INERTIAL_ADAPTIVE: f64 = 1e-2;
pub const AUTO_DT_OUTPUT_FRACTION: f64 = 0.1;
pub const AUTO_DT_RELAX_FRACTION: f64 = 1e-3;

/// dt for a scene that gives none, from its stability limits and time
/// scales (written into `scene.solver`; the returned text says how):
///
/// - the explicit viscous limit at a0, 2 / lambda(a0), times 1/4;
/// - the inertial time a0 sqrt(rho / |P|max), times 1/1000 for fixed steps
///   (1/100 for the base step of adaptive runs, which refine themselves);
/// - the shortest interval between output times and loading breakpoints,
///   times 1/10 (at least ten steps per interval).
///
/// dt is the smallest of the three. A thermal scene that leaves
/// `adaptive` unset takes adaptive steps (heun, rtol 1e-3). A stiff scene,
/// where a quarter of the explicit limit is below the inertial resolution
/// (cold viscous creep), takes the implicit step instead (with method
/// "auto" or "implicit"), with dt the smallest of 1/1000 of the
/// quasi-static relaxation time 1 / max(Y/(2 eta), 3 |P|max/(4 eta)) and a
/// tenth of the output interval. The quasi-static variant takes 1/100 of
/// that relaxation time (and a tenth of the output interval).
fn auto_dt(
    scene: &mut Scene,
    model: &PoreIso,
    noise: &Noise,
    history: &PressureHistory,
) -> Result<String> {
    use super::validate::num;
    // A probe grid (one step per interval) for the knots, |P|max and the variant.
    let mut probe = scene.clone();
    probe.solver.dt = scene.output.t_end;
    probe.solver.dt_given = true;
    probe.solver.method = Method::Euler;
    probe.solver.adaptive = false;
    let g = grid(&probe, history);
    let interval = g
        .segments
        .iter()
        .map(|s| s.h * s.steps as f64)
        .fold(f64::INFINITY, f64::min);
    let (_, p_max) = g.load_range();
    let variant = choose_variant(&probe, model, noise, &g)?.variant;
    let limit = 2.0 / model.viscous_rate(model.a0);
    let t_in = if p_max > 0.0 {
        model.a0 * (model.rho / p_max).sqrt()
    } else {
        f64::INFINITY
    };
    let relax_rate = if model.eta > 0.0 {
        (model.y / (2.0 * model.eta)).max(3.0 * p_max / (4.0 * model.eta))
    } else {
        0.0
    };
    let t_relax = if relax_rate > 0.0 {
        1.0 / relax_rate
    } else {
        f64::INFINITY
    };
    let sv = &mut scene.solver;
    let out = AUTO_DT_OUTPUT_FRACTION * interval;
    let pick = |cands: &[(f64, String)]| -> (f64, String) {
        let mut best = (f64::INFINITY, String::new());
        for (x, why) in cands {
            if *x < best.0 {
                best = (*x, why.clone());
            }
        }
        best
    };
    let terms = |cands: &[(f64, String)]| -> String {
        cands
            .iter()
            .map(|(x, why)| format!("{why} = {x:.3e} s"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let explicit_ok = !matches!(sv.method, Method::Auto | Method::Implicit);
    let stiff = AUTO_DT_LIMIT_FRACTION * limit < AUTO_DT_INERTIAL_FIXED * t_in
        && !explicit_ok
        && variant != Variant::QuasiStatic;
    let cands: Vec<(f64, String)>;
    let mut how = String::new();
    if variant == Variant::QuasiStatic {
        cands = vec![
            (
                1e-2 * t_relax,
                "the quasi-static relaxation time / 100".to_string(),
            ),
            (out, "the output interval / 10".into()),
        ];
    } else if stiff {
        cands = vec![
            (
                AUTO_DT_RELAX_FRACTION * t_relax,
                "the quasi-static relaxation time / 1000".to_string(),
            ),
            (out, "the output interval / 10".into()),
        ];
        let (dt, _) = pick(&cands);
        if dt > limit && sv.method == Method::Auto {
            sv.method = Method::Implicit;
            how = format!(
                "; stiff (a quarter of the explicit viscous limit, {:.3e} s, is below the inertial resolution {:.3e} s): method implicit, fixed steps",
                AUTO_DT_LIMIT_FRACTION * limit,
                AUTO_DT_INERTIAL_FIXED * t_in
            );
        }
    } else {
        let adaptive = sv.adaptive
            || (scene.physics.thermal
                && !sv.adaptive_given
                && !sv.richardson
                && matches!(sv.method, Method::Auto | Method::Heun));
        if adaptive && !sv.adaptive {
            sv.adaptive = true;
            if sv.method == Method::Auto {
                sv.method = Method::Heun;
            }
            how = format!(
                "; thermal: adaptive steps ({}, rtol {}), base step dt",
                format!("{:?}", sv.method).to_lowercase(),
                num(sv.rtol.unwrap_or(1e-3))
            );
        }
        let (frac, words) = if adaptive {
            (AUTO_DT_INERTIAL_ADAPTIVE, "the inertial time / 100")
        } else {
            (AUTO_DT_INERTIAL_FIXED, "the inertial time / 1000")
        };
        cands = vec![
            (
                AUTO_DT_LIMIT_FRACTION * limit,
                "the explicit viscous limit at a0 / 4".to_string(),
            ),
            (frac * t_in, words.to_string()),
            (out, "the output interval / 10".into()),
        ];
    }
    let (dt, why) = pick(&cands);
    if !(dt.is_finite() && dt > 0.0 && dt >= f64::MIN_POSITIVE) {
        return Err(Error::invalid(
            "solver.dt",
            "not given",
            format!(
                "the plan cannot choose a step for this scene ({}); give solver.dt (s)",
                terms(&cands)
            ),
        ));
    }
    // Two significant digits, rounded down: a step that reads like a scene's.
    let e = dt.log10().floor() as i32;
    let mantissa = (dt / 10f64.powi(e) * 10.0 * (1.0 + 1e-9)).floor() / 10.0;
    let dt = format!("{mantissa:.1}e{e}").parse::<f64>().map_or(dt, |r| {
        if r > 0.0 && r <= dt * (1.0 + 1e-8) {
            r
        } else {
            dt
        }
    });
    sv.dt = dt;
    Ok(format!(
        "solver.dt not given: dt = {} s from {why} (rounded down to two digits), the smallest \
         of {}{how}",
        num(dt),
        terms(&cands)
    ))
}

/// Quasi-static under `inertia = "auto"` when the velocity relaxes this much
/// faster than the quasi-static motion evolves.
pub const AUTO_INERTIA_RATIO: f64 = 1e-3;

/// The cheapest model variant the scene's physics allows.
fn choose_variant(scene: &Scene, model: &PoreIso, noise: &Noise, grid: &Grid) -> Result<Choice> {
    let o = &scene.output;
    let vars = &o.variables;
    let energy = vars.iter().any(|v| v.is_energy());
    let noise_free = NoiseGain::new(noise, scene.physics.t0, model.eta).is_none()
        && FieldNoise::new(noise).is_none();
    let (p_min, p_max) = grid.load_range();
    let mut reasons = Vec::new();
    let mut warnings = Vec::new();
    let quasi = match scene.physics.inertia {
        Inertia::Yes => false,
        Inertia::No => {
            reasons.push("physics.inertia = false: the quasi-static SDE in a".into());
            true
        }
        Inertia::Auto => {
            let tau_v = 1.0 / model.viscous_rate(model.a0);
            let t_qs = if p_max > 0.0 && model.eta > 0.0 {
                4.0 * model.eta / (3.0 * p_max)
            } else {
                f64::INFINITY
            };
            let negligible = tau_v <= AUTO_INERTIA_RATIO * t_qs;
            let eligible = !scene.physics.thermal && !energy && (noise_free || model.y == 0.0);
            let verdict = if negligible && eligible {
                "inertia is negligible: quasi-static"
            } else if negligible {
                "inertia is negligible, but the scene is thermal, asks for energies, or has noise with Y > 0, which the quasi-static variant does not model: inertial"
            } else {
                "inertia matters: inertial"
            };
            reasons.push(format!(
                "physics.inertia = \"auto\": velocity relaxation time 1/lambda(a0) = {tau_v:.3e} s \
                 vs {AUTO_INERTIA_RATIO:e} x the quasi-static time 4 eta / (3 |P|max) = {t_qs:.3e} s; \
                 {verdict}"
            ));
            negligible && eligible
        }
    };
    if quasi {
        let refuse =
            |key: &str, value: String, why: &str| Err(Error::invalid(key, value, why.to_string()));
        if scene.physics.thermal {
            return refuse(
                "physics.inertia",
                "false".into(),
                "the quasi-static variant is isothermal; a thermal scene needs inertia = true",
            );
        }
        if model.eta <= 0.0 {
            return refuse(
                "physics.inertia",
                "false".into(),
                "the quasi-static variant needs a viscosity eta > 0 (it sets the rate of collapse)",
            );
        }
        if !noise_free && model.y > 0.0 {
            return refuse(
                "physics.inertia",
                "false".into(),
                "with noise the small-inertia limit erases the yield stress (the fast velocity's \
                 spread grows without bound, so <sgn a'> -> 0): a stochastic quasi-static scene \
                 needs Y = 0, or inertia = true",
            );
        }
        if let Some(v) = vars.iter().find(|v| v.is_energy()) {
            return refuse(
                "output.variables",
                v.name().into(),
                "energies need the inertial model (inertia = true)",
            );
        }
        match scene.solver.method {
            Method::Implicit => {
                return refuse(
                    "solver.method",
                    "implicit".into(),
                    "the quasi-static SDE takes euler (Euler-Maruyama, Ito) or heun (deterministic only)",
                );
            }
            Method::Heun if !noise_free => {
                return refuse(
                    "solver.method",
                    "heun".into(),
                    "stochastic Heun converges to the Stratonovich reading; the quasi-static SDE is Ito: \
                     use euler",
                );
            }
            _ => {}
        }
        if !noise_free {
            reasons.push(
                "Ito drift with the noise-induced term of the small-mass limit (state-dependent mass \
                 and friction); Y = 0"
                    .into(),
            );
        }
        return Ok(Choice {
            variant: Variant::QuasiStatic,
            path_model: Some(PathModel::Quasi(PoreQuasi::new(*model))),
            reasons,
            warnings,
            noise_free,
            thermal: None,
        });
    }
    if scene.physics.thermal {
        let mat = super::material::thermal(&scene.material)?;
        let shells = scene.physics.shells as usize;
        let field = FieldNoise::new(noise);
        let th = PoreThermal::new(
            mat,
            scene.physics.t0,
            model.vol,
            model.a0,
            model.a_min,
            (scene.physics.discretization, shells),
            field,
        );
        let closed = mat.eta_m == 0.0 && noise_free && p_min >= 0.0;
        let (variant, pm) = if closed {
            reasons.push(format!(
                "thermal, eta = 0, no noise and P(t) >= 0: the pore only shrinks, so each shell \
                 follows T = Tm - (Tm - T0) (r/R)^k with k = {:.4}: no temperature ODEs",
                mat.closed_form_exponent()
            ));
            (Variant::ThermalClosedForm, PathModel::ClosedForm(th))
        } else {
            let why = if mat.eta_m > 0.0 {
                "eta > 0"
            } else if !noise_free {
                "noise can reverse the motion"
            } else {
                "P(t) < 0 somewhere"
            };
            let field = match scene.physics.discretization {
                Discretization::Nodes => format!(
                    "{} Gauss-Legendre nodes ({} panels uniform in ln(m + a_min^3)) and the \
                     surface point",
                    th.cells.len() - 1,
                    (th.cells.len() - 1) / crate::models::pore_thermal::PANEL
                ),
                Discretization::Cells => {
                    format!("{shells} Lagrangian cells uniform in ln(m + a_min^3)")
                }
            };
            reasons.push(format!(
                "thermal: {field}, each point with its heating ODE ({why}, so no closed form)"
            ));
            (Variant::ThermalShells, PathModel::Shells(th))
        };
        if scene.output.t_ign.is_some_and(|t| t >= mat.tm) {
            warnings.push(format!(
                "output.T_ign = {} K is at or above Tm = {} K: the ignition event follows melting",
                scene.output.t_ign.unwrap_or_default(),
                mat.tm
            ));
        }
        return Ok(Choice {
            variant,
            path_model: Some(pm),
            reasons,
            warnings,
            noise_free,
            thermal: Some(mat),
        });
    }
    let variant = if energy {
        reasons.push(
            "isothermal with work and heat integrated per path (energy variables asked)".into(),
        );
        Variant::IsothermalEnergy
    } else if noise_free {
        reasons.push("isothermal, no noise: one deterministic path, closed-form integrals".into());
        Variant::IsothermalDeterministic
    } else {
        reasons.push("isothermal: closed-form integrals, state (a, v) in SIMD lanes".into());
        Variant::IsothermalStochastic
    };
    Ok(Choice {
        variant,
        path_model: energy.then_some(PathModel::Isothermal),
        reasons,
        warnings,
        noise_free,
        thermal: None,
    })
}

/// Typical size of one quantile sketch (B): a few thousand 8-byte buckets.
const SKETCH_BYTES: u64 = 16 * 1024;
const MOMENTS_BYTES: u64 = std::mem::size_of::<crate::stats::Moments>() as u64;

impl Plan {
    pub fn new(scene: &Scene, o: &Overrides) -> Result<Plan> {
        let mut scene = scene.clone();
        if let Some(p) = o.paths {
            scene.ensemble.paths = p;
        }
        if let Some(s) = o.seed {
            scene.ensemble.seed = s;
        }
        if let Some(c) = o.chunk {
            scene.ensemble.chunk = c;
        }
        validate(&scene)?;
        let t0 = scene.physics.t0;
        let material = super::material::at_t0(&scene.material, t0, scene.physics.thermal)?;
        let g = scene.geometry.clone();
        let vol = match (g.b0, g.alpha0) {
            (Some(b0), _) => b0.powi(3) - g.a0.powi(3),
            (None, Some(al)) => g.a0.powi(3) / (al - 1.0),
            (None, None) => unreachable!("validate requires b0 or alpha0"),
        };
        let noise_spec = super::resolve::noise(&scene.noise)?;
        let noise = NoiseGain::new(&noise_spec, scene.physics.t0, material.eta);
        let model = PoreIso::new(
            material.rho,
            material.y,
            material.eta,
            vol,
            g.a0,
            scene.output.collapse * g.a0,
            noise,
        );
        let history = PressureHistory::new(&super::resolve::loading(&scene.loading)?);
        let dt_rule = if scene.solver.dt_is_auto() {
            let rule = auto_dt(&mut scene, &model, &noise_spec, &history)?;
            super::validate::steps(&scene)?;
            Some(rule)
        } else {
            None
        };
        let grid = grid(&scene, &history);
        if scene.solver.brownian == BrownianKind::Tree
            && grid.segments.len() as u64 > crate::brownian::tree::MAX_SEGMENTS
        {
            return Err(Error::invalid(
                "solver.brownian",
                "tree",
                format!(
                    "the grid has {} segments (output times and loading breakpoints); a tree \
                     path supports {}",
                    grid.segments.len(),
                    crate::brownian::tree::MAX_SEGMENTS
                ),
            ));
        }
        let auto_reason = if scene.solver.method == Method::Auto {
            let mut probe = scene.clone();
            probe.solver.method = Method::Euler;
            let c = choose_variant(&probe, &model, &noise_spec, &grid)?;
            let (m, why) = auto_method(&c, &model, scene.solver.dt, scene.solver.adaptive);
            scene.solver.method = m;
            Some(why)
        } else {
            None
        };
        let mut choice = choose_variant(&scene, &model, &noise_spec, &grid)?;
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
        if scene.solver.method == Method::Platen15 && choice.path_model.is_some() {
            return Err(Error::invalid(
                "solver.method",
                "platen15",
                format!(
                    "runs the isothermal (a, v) variants; the {} variant takes euler, heun or \
                     implicit",
                    serde_json::to_value(choice.variant)
                        .ok()
                        .and_then(|v| v.as_str().map(String::from))
                        .unwrap_or_default()
                ),
            ));
        }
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
        // Resolved here so that `check` reports bad target times too.
        if let Some(t) = &scene.ensemble.target_sem {
            crate::sections::target::resolve(
                t,
                scene.output.t_end,
                &grid.times,
                &scene.output.variables,
                scene.output.variables.len(),
            )?;
        }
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
        Ok(Plan {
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
            path_model: choice.path_model,
            adaptive,
            richardson: scene.solver.richardson,
            substeps: 1,
            reasons: choice.reasons,
            hotspot_t,
            thermal_material: choice.thermal,
            scene,
        })
    }

    /// (strong order, weak order, calculus) of the plan's scheme. The noise
    /// enters v only and depends on a only, so Ito and Stratonovich agree for
    /// the inertial variants; the quasi-static SDE is Ito.
    pub fn orders(&self) -> (f64, f64, &'static str) {
        use crate::solvers::{Euler, Heun, Implicit, Platen15, Scheme};
        if self.variant == Variant::QuasiStatic {
            // Multiplicative noise in a: Euler-Maruyama is strong order 1/2.
            return match self.method {
                Method::Heun => (2.0, 2.0, "deterministic"),
                _ => (0.5, 1.0, "ito"),
            };
        }
        let declared = match self.method {
            Method::Euler => (Euler::STRONG_ORDER, Euler::WEAK_ORDER, Euler::CALCULUS),
            Method::Heun => (Heun::STRONG_ORDER, Heun::WEAK_ORDER, Heun::CALCULUS),
            Method::Implicit => (
                Implicit::STRONG_ORDER,
                Implicit::WEAK_ORDER,
                Implicit::CALCULUS,
            ),
            Method::Platen15 => (
                Platen15::STRONG_ORDER,
                Platen15::WEAK_ORDER,
                Platen15::CALCULUS,
            ),
            Method::Auto => unreachable!("the plan resolves method = \"auto\""),
        };
        // Dry friction under noise: v crosses 0 again and again, and each
        // crossing takes a first-order Moreau step (measured: weak order 1 on
        // a noisy pulse, tests/test_hard_cases.py). Strong order 1/2 is what
        // a set-valued drift at a Brownian zero set allows in general.
        let friction = self.material.y > 0.0 || self.thermal_material.is_some_and(|t| t.y1 > 0.0);
        let (strong, weak, calculus) = if friction && !self.noise_free() {
            (declared.0.min(0.5), declared.1.min(1.0), declared.2)
        } else {
            declared
        };
        // Richardson removes the leading term of the weak error's expansion.
        (
            strong,
            weak + f64::from(u8::from(self.richardson)),
            calculus,
        )
    }

    /// The two runs of a Richardson plan: (fine at dt/2, coarse at dt on
    /// the fine run's increments).
    pub fn richardson_pair(&self) -> (Plan, Plan) {
        let mut fine = self.clone();
        fine.richardson = false;
        for s in &mut fine.grid.segments {
            s.steps *= 2;
            s.h *= 0.5;
            s.sqrt_h = s.h.sqrt();
        }
        fine.grid.total_steps *= 2;
        let mut coarse = self.clone();
        coarse.richardson = false;
        coarse.substeps = 2;
        (fine, coarse)
    }

    /// Shells of a thermal plan (0 otherwise).
    pub fn cells(&self) -> usize {
        match &self.path_model {
            Some(PathModel::Shells(t) | PathModel::ClosedForm(t)) => t.cells.len(),
            _ => 0,
        }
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
        self.scene
            .ensemble
            .target_sem
            .as_ref()
            .map(|t| {
                crate::sections::target::resolve(
                    t,
                    self.scene.output.t_end,
                    &self.grid.times,
                    &self.vars,
                    self.layout().vars.len(),
                )
            })
            .transpose()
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

    /// Peak memory estimate (B) of a run on `threads` threads: the merged
    /// tables, the chunk results in flight, and the sampled paths. It does
    /// not grow with paths x times.
    pub fn memory_bytes(&self, threads: usize) -> u64 {
        let cells = (self.grid.times.len() * self.vars.len()) as u64;
        let per_chunk = cells * (SKETCH_BYTES + MOMENTS_BYTES * (self.chunk / LEAF))
            + 8 * self.grid.times.len() as u64;
        let in_flight = crate::ensemble::wave_chunks(threads) as u64 * per_chunk;
        let samples = self.sample_paths * cells * 40;
        cells * (SKETCH_BYTES + MOMENTS_BYTES) + in_flight + samples
    }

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
            steps: self.grid.total_steps,
            output_times: self.grid.times.len(),
            paths: self.paths,
            paths_requested: self.scene.ensemble.paths,
            seed: self.seed,
            chunk: self.chunk,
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
        }
    }
}
