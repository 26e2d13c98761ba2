//! `[ensemble.target_sem]` for any model: its value checks and its
//! resolution into the cells the runner checks.

use super::check::num;
use super::ensemble::TargetSem;
use crate::ensemble::{LEAF, SemBound, Target};
use crate::error::{Error, Result};

/// `[ensemble.target_sem]`'s values: one bound, positive; variables among
/// the recorded ones (`name` spells one); a batch of whole leaves.
pub fn check<V: PartialEq>(
    t: &TargetSem<V>,
    recorded: &[V],
    name: impl Fn(&V) -> &str,
) -> Result<()> {
    let leaf = LEAF;
    match (t.relative, t.absolute) {
        (Some(_), Some(_)) => {
            return Err(Error::invalid(
                "ensemble.target_sem",
                "{relative, absolute}",
                "give one of relative or absolute, not both",
            ));
        }
        (None, None) => {
            return Err(Error::invalid(
                "ensemble.target_sem",
                "{}",
                "needs relative (sem / |mean|) or absolute (sem in the variable's unit)",
            ));
        }
        (Some(x), None) | (None, Some(x)) => {
            let key = if t.relative.is_some() {
                "ensemble.target_sem.relative"
            } else {
                "ensemble.target_sem.absolute"
            };
            if !(x.is_finite() && x > 0.0) {
                return Err(Error::invalid(key, num(x), "must be positive and finite"));
            }
        }
    }
    for v in &t.variables {
        if !recorded.contains(v) {
            return Err(Error::invalid(
                "ensemble.target_sem.variables",
                name(v),
                format!(
                    "is not an output variable; output.variables = [{}]",
                    recorded.iter().map(&name).collect::<Vec<_>>().join(", ")
                ),
            ));
        }
    }
    if t.batch == 0 || t.batch % leaf != 0 {
        return Err(Error::invalid(
            "ensemble.target_sem.batch",
            t.batch,
            format!("must be a positive multiple of {leaf} paths"),
        ));
    }
    Ok(())
}

/// Indices in `vars` of the `wanted` variables; the first `default` when
/// none are named.
pub fn var_indices<V: PartialEq>(wanted: &[V], vars: &[V], default: usize) -> Vec<usize> {
    if wanted.is_empty() {
        (0..default.min(vars.len())).collect()
    } else {
        wanted
            .iter()
            .filter_map(|v| vars.iter().position(|w| w == v))
            .collect()
    }
}

/// Indices in `times` (s) of the `wanted` times, every one when none are
/// given. A listed time matches an output time within 1e-9 of t_end, so
/// that 1.5e-9 finds the last of `times = 51` however it was rounded; `key`
/// names the list in the error for a time that is not an output time.
pub fn time_indices(key: &str, wanted: &[f64], times: &[f64], t_end: f64) -> Result<Vec<usize>> {
    if wanted.is_empty() {
        return Ok((0..times.len()).collect());
    }
    let tol = 1e-9 * t_end.abs();
    wanted
        .iter()
        .map(|&x| {
            times
                .iter()
                .position(|&tk| (tk - x).abs() <= tol)
                .ok_or_else(|| {
                    Error::invalid(
                        key,
                        num(x),
                        format!(
                            "is not an output time; output times run from {:e} to {:e} s ({} of them)",
                            times[0],
                            times[times.len() - 1],
                            times.len()
                        ),
                    )
                })
        })
        .collect()
}

/// Layout cells of the given output times and variables (`stride`:
/// variables per output time).
pub fn cells(ks: &[usize], var_idx: &[usize], stride: usize) -> Vec<usize> {
    ks.iter()
        .flat_map(|&k| var_idx.iter().map(move |&v| k * stride + v))
        .collect()
}

/// `[ensemble.target_sem]` against the run's output `times` (s) and recorded
/// `vars`; `stride`: variables per output time in the layout (the recorded
/// ones, then any the model adds, such as per-shell profiles).
pub fn resolve<V: PartialEq>(
    t: &TargetSem<V>,
    t_end: f64,
    times: &[f64],
    vars: &[V],
    stride: usize,
) -> Result<Target> {
    let bound = match (t.relative, t.absolute) {
        (Some(r), _) => SemBound::Relative(r),
        (None, Some(a)) => SemBound::Absolute(a),
        // validate() requires one of them.
        (None, None) => unreachable!("validate requires relative or absolute"),
    };
    let default = vars.len();
    let var_idx = var_indices(&t.variables, vars, default);
    let ks = time_indices("ensemble.target_sem.times", &t.times, times, t_end)?;
    let cells = cells(&ks, &var_idx, stride);
    Ok(Target {
        cells,
        bound,
        batch: t.batch,
    })
}

/// The scene's `target_sem`, if any, resolved as `resolve` does.
pub fn resolve_opt<V: PartialEq>(
    t: Option<&TargetSem<V>>,
    t_end: f64,
    times: &[f64],
    vars: &[V],
    stride: usize,
) -> Result<Option<Target>> {
    t.map(|t| resolve(t, t_end, times, vars, stride))
        .transpose()
}
