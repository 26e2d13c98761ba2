//! The rounds of an MLMC run as separate calls, for `stochpore.distributed`:
//! the driver keeps the state (bytes), asks for the round's batches, has
//! each batch's block sums computed anywhere (`mlmc_blocks`, a Dask task),
//! and hands them back in path order (`mlmc_advance`). The tables are
//! bitwise those of a local run.

use super::errors::{Res, SceneError};
use super::{Job, NativeScene, info, outcome_dict, threads_arg};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use stochpore_core::ensemble::Control;
use stochpore_core::ensemble::Job as _;
use stochpore_core::ensemble::accum::{Kind, decode, encode};
use stochpore_core::ensemble::mlmc::{self, Batch, LevelSums, Spec, State};

fn mlmc_plan(scene: &NativeScene, seed: Option<u64>) -> Res<(Job, Spec)> {
    let plan = scene.runnable(None, seed, None)?;
    match plan.mlmc()? {
        Some(spec) => Ok((plan, spec)),
        None => Err(SceneError::new_err(
            "the scene's [ensemble] estimator is \"mc\": its rounds are not MLMC rounds",
        )
        .into()),
    }
}

fn state_of(plan: &Job, bytes: &[u8]) -> Res<State> {
    let (fp, st): (u64, State) = decode(bytes, Kind::MlmcState, "mlmc state")?;
    super::check_fp(plan, fp, "mlmc state")?;
    Ok(st)
}

fn state_bytes<'py>(py: Python<'py>, plan: &Job, st: &State) -> Bound<'py, PyBytes> {
    PyBytes::new(py, &encode(Kind::MlmcState, plan.fingerprint(), st))
}

/// The state before the first round (the pilot shift is computed here).
#[pyfunction]
#[pyo3(signature = (scene, seed = None))]
pub fn mlmc_start<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    seed: Option<u64>,
) -> Res<Bound<'py, PyBytes>> {
    let (plan, spec) = mlmc_plan(scene, seed)?;
    let st = py.detach(|| mlmc::start(&plan, &spec, &Control::default()))?;
    Ok(state_bytes(py, &plan, &st))
}

/// The round's batches [(level, first, count)], about `tasks` of them by
/// model path-steps (whole blocks), level by level in path order.
#[pyfunction]
#[pyo3(signature = (scene, state, tasks, seed = None))]
pub fn mlmc_batches(
    scene: &NativeScene,
    state: &[u8],
    tasks: u64,
    seed: Option<u64>,
) -> Res<Vec<(u32, u64, u64)>> {
    let (plan, _) = mlmc_plan(scene, seed)?;
    let st = state_of(&plan, state)?;
    let (done, all) = st.work();
    let size = (all - done) as f64 / tasks.max(1) as f64;
    Ok(mlmc::batches(&st, size)
        .into_iter()
        .map(|b| (b.level, b.first, b.count))
        .collect())
}

/// One batch's block sums as bytes (the GIL is released meanwhile).
#[pyfunction]
#[pyo3(signature = (scene, state, level, first, count, seed = None, threads = 1))]
#[allow(clippy::too_many_arguments)]
pub fn mlmc_blocks<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    state: &[u8],
    level: u32,
    first: u64,
    count: u64,
    seed: Option<u64>,
    threads: Option<usize>,
) -> Res<Bound<'py, PyBytes>> {
    let threads = threads_arg(threads)?;
    let (plan, spec) = mlmc_plan(scene, seed)?;
    let st = state_of(&plan, state)?;
    if level > spec.levels_max {
        return Err(SceneError::new_err(format!(
            "level = {level}: past the scene's levels_max {}",
            spec.levels_max
        ))
        .into());
    }
    let fp = plan.fingerprint();
    let b = Batch {
        level,
        first,
        count,
    };
    let bytes = py.detach(|| {
        mlmc::run_batch(&plan, &b, &st.levels.shift, threads, &Control::default())
            .map(|sums| encode(Kind::MlmcBatch, fp, &(b, sums)))
    })?;
    Ok(PyBytes::new(py, &bytes))
}

/// Absorb the round's batch results (bytes from `mlmc_blocks`, in path
/// order) and decide: (new state, None) for another round, or (final state,
/// the result dict `run` returns).
#[pyfunction]
#[pyo3(signature = (scene, state, results, seed = None))]
pub fn mlmc_advance<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    state: &[u8],
    results: Vec<Bound<'py, PyBytes>>,
    seed: Option<u64>,
) -> Res<(Bound<'py, PyBytes>, Option<Bound<'py, PyDict>>)> {
    let (plan, spec) = mlmc_plan(scene, seed)?;
    let mut st = state_of(&plan, state)?;
    for (i, r) in results.iter().enumerate() {
        let what = format!("mlmc batch {i}");
        let (fp, (b, sums)): (u64, (Batch, Vec<LevelSums>)) =
            decode(r.as_bytes(), Kind::MlmcBatch, &what)?;
        super::check_fp(&plan, fp, &what)?;
        mlmc::absorb(&mut st, &b, &sums)?;
    }
    let done = py.detach(|| mlmc::advance(&plan, &spec, &mut st))?;
    let bytes = state_bytes(py, &plan, &st);
    match done {
        None => Ok((bytes, None)),
        Some(o) => {
            let info = info(py, &plan, 1)?;
            Ok((bytes, Some(outcome_dict(py, info, o)?)))
        }
    }
}
