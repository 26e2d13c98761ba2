//! The `[ensemble]` keys of the MLMC estimator for any model: their value
//! checks, and their resolution into the cells and bounds the driver meets.

use super::check::num;
use super::ensemble::{Ensemble, Estimator, MlmcMoment};
use crate::ensemble::LEAF;
use crate::ensemble::SemBound;
use crate::ensemble::mlmc::{BLOCK, Spec};
use crate::error::{Error, Result};

/// Finest level a scene may allow: 2^30 steps per level-0 step.
pub const MAX_LEVELS: u32 = 30;
pub const DEFAULT_LEVELS_MAX: u32 = 10;
pub const DEFAULT_PILOT: u64 = 512;
const MAX_PILOT: u64 = 1 << 24;

/// The MLMC keys a scene gave, as (key, value) for messages.
fn given<V>(e: &Ensemble<V>) -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    let mut put = |k, v: Option<String>| {
        if let Some(v) = v {
            out.push((k, v));
        }
    };
    put("ensemble.rmse", e.rmse.map(num));
    put("ensemble.rmse_abs", e.rmse_abs.map(num));
    put(
        "ensemble.mlmc_target",
        (!e.mlmc_target.is_empty()).then(|| format!("[{} names]", e.mlmc_target.len())),
    );
    put(
        "ensemble.mlmc_moments",
        (!e.mlmc_moments.is_empty()).then(|| format!("{:?}", e.mlmc_moments)),
    );
    put(
        "ensemble.mlmc_times",
        (!e.mlmc_times.is_empty()).then(|| format!("{:?}", e.mlmc_times)),
    );
    put("ensemble.levels_max", e.levels_max.map(|x| x.to_string()));
    put("ensemble.level0_dt", e.level0_dt.map(num));
    put("ensemble.mlmc_pilot", e.mlmc_pilot.map(|x| x.to_string()));
    out
}

/// The MLMC keys' values: only with estimator = "mlmc"; one RMSE bound,
/// positive; target variables among the recorded ones (`name` spells one).
pub fn check<V: PartialEq>(
    e: &Ensemble<V>,
    recorded: &[V],
    name: impl Fn(&V) -> &str,
) -> Result<()> {
    if e.estimator == Estimator::Mc {
        if let Some((k, v)) = given(e).into_iter().next() {
            return Err(Error::invalid(
                k,
                v,
                "is a key of the MLMC estimator: set ensemble.estimator = \"mlmc\" or remove it",
            ));
        }
        return Ok(());
    }
    if e.target_sem.is_some() {
        return Err(Error::invalid(
            "ensemble.target_sem",
            "{...}",
            "estimator = \"mlmc\" stops at its own RMSE target (ensemble.rmse); a standard-error \
             target belongs to estimator = \"mc\"",
        ));
    }
    match (e.rmse, e.rmse_abs) {
        (Some(_), Some(_)) => {
            return Err(Error::invalid(
                "ensemble.rmse",
                num(e.rmse.unwrap_or_default()),
                "give one of rmse (relative) or rmse_abs (in the variable's unit), not both",
            ));
        }
        (None, None) => {
            return Err(Error::invalid(
                "ensemble.estimator",
                "\"mlmc\"",
                "needs a target: ensemble.rmse (relative to |quantity|) or ensemble.rmse_abs \
                 (in the variable's unit)",
            ));
        }
        (Some(r), None) if !(r.is_finite() && r > 0.0 && r < 1.0) => {
            return Err(Error::invalid(
                "ensemble.rmse",
                num(r),
                "a relative RMSE must lie in (0, 1)",
            ));
        }
        (None, Some(a)) if !(a.is_finite() && a > 0.0) => {
            return Err(Error::invalid(
                "ensemble.rmse_abs",
                num(a),
                "must be positive and finite (the variable's unit)",
            ));
        }
        _ => {}
    }
    for v in &e.mlmc_target {
        if !recorded.contains(v) {
            return Err(Error::invalid(
                "ensemble.mlmc_target",
                name(v),
                format!(
                    "is not an output variable; output.variables = [{}]",
                    recorded.iter().map(&name).collect::<Vec<_>>().join(", ")
                ),
            ));
        }
    }
    for (i, m) in e.mlmc_moments.iter().enumerate() {
        if e.mlmc_moments[..i].contains(m) {
            return Err(Error::invalid(
                format!("ensemble.mlmc_moments[{i}]"),
                format!("{m:?}").to_lowercase(),
                "is listed twice",
            ));
        }
    }
    if let Some(l) = e.levels_max
        && !(2..=MAX_LEVELS).contains(&l)
    {
        return Err(Error::invalid(
            "ensemble.levels_max",
            l,
            format!("must lie in [2, {MAX_LEVELS}] (level l steps at level0_dt / 2^l)"),
        ));
    }
    if let Some(dt) = e.level0_dt
        && !(dt.is_finite() && dt > 0.0)
    {
        return Err(Error::invalid(
            "ensemble.level0_dt",
            num(dt),
            "must be > 0 (s)",
        ));
    }
    if let Some(p) = e.mlmc_pilot
        && (p == 0 || p % LEAF != 0 || p > MAX_PILOT)
    {
        return Err(Error::invalid(
            "ensemble.mlmc_pilot",
            p,
            format!("must be a positive multiple of {LEAF} paths, at most {MAX_PILOT}"),
        ));
    }
    Ok(())
}

/// The scene's MLMC estimator against the run's output `times` (s) and
/// recorded `vars`; `stride`: variables per output time in the layout;
/// `dt0`: the step of level 0 (s); `weak_order`: the plan's scheme's (the
/// cap on the bias test's alpha). None for estimator = "mc".
pub fn resolve<V: PartialEq>(
    e: &Ensemble<V>,
    t_end: f64,
    times: &[f64],
    vars: &[V],
    stride: usize,
    dt0: f64,
    weak_order: f64,
) -> Result<Option<Spec>> {
    if e.estimator == Estimator::Mc {
        return Ok(None);
    }
    let rmse = match (e.rmse, e.rmse_abs) {
        (Some(r), _) => SemBound::Relative(r),
        (None, Some(a)) => SemBound::Absolute(a),
        (None, None) => unreachable!("validate requires rmse or rmse_abs"),
    };
    // Default: the first output variable.
    let var_idx = super::target::var_indices(&e.mlmc_target, vars, 1);
    let ks = super::target::time_indices("ensemble.mlmc_times", &e.mlmc_times, times, t_end)?;
    let moments = if e.mlmc_moments.is_empty() {
        vec![MlmcMoment::Mean]
    } else {
        e.mlmc_moments.clone()
    };
    let pilot = e.mlmc_pilot.unwrap_or(DEFAULT_PILOT).div_ceil(BLOCK) * BLOCK;
    Ok(Some(Spec {
        rmse,
        cells: super::target::cells(&ks, &var_idx, stride),
        mean: moments.contains(&MlmcMoment::Mean),
        std: moments.contains(&MlmcMoment::Std),
        levels_max: e.levels_max.unwrap_or(DEFAULT_LEVELS_MAX),
        pilot,
        dt0,
        weak_order,
    }))
}

/// MLMC levels refine fixed steps on one Brownian path: no adaptive steps
/// and no Richardson pair (either model).
pub fn fixed_steps<V>(e: &Ensemble<V>, adaptive: bool, richardson: bool) -> Result<()> {
    if e.estimator != Estimator::Mlmc {
        return Ok(());
    }
    if adaptive {
        return Err(Error::invalid(
            "solver.adaptive",
            "true",
            "estimator = \"mlmc\" couples fixed steps dt0 / 2^l on one Brownian path; set \
             solver.adaptive = false (and give solver.dt or ensemble.level0_dt)",
        ));
    }
    if richardson {
        return Err(Error::invalid(
            "solver.richardson",
            "true",
            "estimator = \"mlmc\" removes the bias level by level; set richardson = false",
        ));
    }
    Ok(())
}

/// Why the MLMC tables hold what they hold: `check` and the plan show it.
pub fn omitted() -> &'static str {
    "estimator = \"mlmc\" estimates means and second moments (mean, std, sem; event fractions) \
     by telescoping sums over levels; quantiles, histograms, sampled paths and hitting-time \
     statistics are not expectations of one payoff per path, so the run omits them; so is \
     a flow scene's work table (its fluctuation-theorem slope needs the work histograms): \
     the work moments and P(dW_p < 0) (variables dW_p[w], neg_W_p[w]) are in the moments \
     with their MLMC sem. Thermal profiles are MLMC means per time and shell"
}
