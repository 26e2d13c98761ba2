//! The adaptive MLMC algorithm (Giles 2015, section 3.2): pilot samples on
//! levels 0..2; the optimal samples N_l = (2 / eps^2) sqrt(V_l / C_l)
//! sum_k sqrt(V_k C_k) (so the variance sum_l V_l / N_l <= eps^2 / 2); once
//! no level needs more than 1% more samples, the bias beyond the finest
//! level is estimated from its last mean corrections (at least two: levels
//! start at 0..=2) and the fitted weak rate, capped at the scheme's weak
//! order, and a level is added while it exceeds eps / sqrt 2. Every
//! quantity of the target must meet its eps: a level takes the largest N_l
//! any asks for.

use super::super::job::Job;
use super::super::monitor::Control;
use super::super::runner::pool;
use super::super::sampler::{Capture, Recorder};
use super::super::target::SemBound;
use super::super::{LEAF, Outcome};
use super::estimate::{Levels, Quantity, bias, regularised};
use super::fit::{decay, planning, weak_rate};
use super::level::{BLOCK, LevelSums, cells};
use super::rounds::{level_jobs, sample};
use super::{Spec, tables};
use crate::error::{Error, Result};
use std::sync::atomic::Ordering;

/// More samples than this at one level is a target no run can meet.
const MAX_SAMPLES: u64 = 1 << 40;

/// Where an MLMC run stands between two rounds: the levels sampled so far,
/// the finest one, and the samples each level is still to get. A function
/// of the seed and the rounds done, so a checkpoint of it, or its rounds
/// farmed out, continue exactly as one uninterrupted run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct State {
    pub levels: Levels,
    pub top: u32,
    /// Samples each level gets next, appended at its path n_l.
    pub todo: Vec<u64>,
    /// Rounds finished (a round samples the todo, then decides).
    pub rounds: u64,
}

impl State {
    /// Model path-steps simulated so far, and after the todo.
    pub fn work(&self) -> (u64, u64) {
        let lv = &self.levels;
        let done: f64 = lv
            .sums
            .iter()
            .zip(&lv.cost)
            .map(|(s, c)| s.n as f64 * c)
            .sum();
        let todo: f64 = self
            .todo
            .iter()
            .zip(&lv.cost)
            .map(|(n, c)| *n as f64 * c)
            .sum();
        (done as u64, (done + todo) as u64)
    }

    /// Samples over all levels so far.
    pub fn samples(&self) -> u64 {
        self.levels.counts().iter().sum()
    }
}

/// Run `job` by MLMC to `spec` on `threads` threads (0: all cores).
pub fn run<J: Job>(job: &J, spec: &Spec, threads: usize, control: &Control) -> Result<Outcome> {
    run_with(job, spec, threads, control, None, None).map(|r| r.0)
}

/// Called after every round with the state (a checkpoint writer); an error
/// from it stops the run.
pub type RoundHook<'a> = &'a mut (dyn FnMut(&State) -> Result<()> + Send);

/// `run`, continuing from `resume` (a checkpoint's state) if given, with
/// `on_round` after every round; also returns the final state.
pub fn run_with<J: Job>(
    job: &J,
    spec: &Spec,
    threads: usize,
    control: &Control,
    resume: Option<State>,
    mut on_round: Option<RoundHook<'_>>,
) -> Result<(Outcome, State)> {
    job.check_runnable()?;
    pool(threads)?.install(|| {
        let mut st = match resume {
            Some(st) => {
                check_resumable(job, spec, &st)?;
                st
            }
            None => start(job, spec, control)?,
        };
        control.done.store(st.work().0, Ordering::Relaxed);
        loop {
            control.total.store(st.work().1, Ordering::Relaxed);
            for l in 0..st.todo.len() {
                let dn = std::mem::take(&mut st.todo[l]);
                if dn > 0 {
                    let lv = &mut st.levels;
                    sample(job, l as u32, &lv.shift, &mut lv.sums[l], dn, control)?;
                }
            }
            let done = advance(job, spec, &mut st)?;
            if let Some(hook) = on_round.as_mut() {
                hook(&st)?;
            }
            if let Some(out) = done {
                return Ok((out, st));
            }
        }
    })
}

/// A state continues this run only if its levels are this run's: the same
/// cells, no level past levels_max, and one cost per level.
fn check_resumable<J: Job>(job: &J, spec: &Spec, st: &State) -> Result<()> {
    let ncell = cells(&job.layout()?);
    let lv = &st.levels;
    let n = lv.sums.len();
    let ok = n == st.top as usize + 1
        && st.top <= spec.levels_max
        && lv.cost.len() == n
        && st.todo.len() == n
        && lv.shift.len() == ncell
        && lv
            .sums
            .iter()
            .all(|s| s.s.len() == ncell && s.n % BLOCK == 0);
    if ok {
        return Ok(());
    }
    Err(Error::invalid(
        "checkpoint",
        format!("{n} levels, {} cells", lv.shift.len()),
        format!(
            "is not a state of this MLMC run ({ncell} cells, levels_max {})",
            spec.levels_max
        ),
    ))
}

/// The state before the first round: the pilot shift, levels 0..=2 and
/// their pilot samples to take.
pub fn start<J: Job>(job: &J, spec: &Spec, control: &Control) -> Result<State> {
    let layout = job.layout()?;
    let seed = layout.seed;
    let ncell = cells(&layout);
    let top = spec.first_levels();
    let mut levels = Levels {
        sums: Vec::new(),
        shift: pilot_shift(job, seed, control)?,
        cost: Vec::new(),
    };
    for l in 0..=top {
        levels.sums.push(LevelSums::new(ncell));
        levels.cost.push(level_jobs(job, seed, l)?.2);
    }
    Ok(State {
        levels,
        top,
        todo: vec![spec.pilot; top as usize + 1],
        rounds: 0,
    })
}

/// Per cell, the mean over level 0's first leaf (events: 0).
fn pilot_shift<J: Job>(job: &J, seed: u64, control: &Control) -> Result<Vec<f64>> {
    let (fine, _, _) = level_jobs(job, seed, 0)?;
    fine.with_sampler(|s| {
        let layout = s.layout();
        let mut cap = Capture::new(layout, 0, LEAF);
        let mut rec = Recorder::capture(layout, control, &mut cap);
        s.simulate(0, LEAF, &mut rec)?;
        let vc = layout.value_cells();
        let mut shift = vec![0.0; cells(layout)];
        for (c, x) in shift.iter_mut().enumerate().take(vc) {
            let (sum, n) = (0..LEAF as usize)
                .map(|i| cap.values[i * vc + c])
                .filter(|v| v.is_finite())
                .fold((0.0, 0.0), |(s, n), v| (s + v, n + 1.0));
            *x = if n > 0.0 { sum / n } else { 0.0 };
        }
        Ok(shift)
    })
}

/// What the last check found for one quantity.
#[derive(Debug, Clone)]
pub(super) struct Status {
    pub q: Quantity,
    pub estimate: f64,
    pub se: f64,
    pub bias: f64,
    pub eps: f64,
    /// The fitted rates.
    pub alpha: Option<f64>,
    pub beta: Option<f64>,
    /// The weak rate the bias and the planning used (`fit::weak_rate`).
    pub alpha_bias: f64,
}

fn eps_of(spec: &Spec, estimate: f64) -> f64 {
    match spec.rmse {
        SemBound::Relative(r) => r * estimate.abs(),
        SemBound::Absolute(a) => a,
    }
}

/// The quantity's fitted rates, regularised corrections and status.
fn status(levels: &Levels, spec: &Spec, q: Quantity) -> (Status, Vec<(f64, f64)>) {
    let corr = levels.corrections(q);
    let abs: Vec<f64> = corr.iter().map(|c| c.0.abs()).collect();
    let var: Vec<f64> = corr.iter().map(|c| c.1).collect();
    let (alpha, beta) = (decay(&abs), decay(&var));
    let alpha_bias = weak_rate(alpha, spec.weak_order);
    let reg = regularised(&corr, alpha_bias, planning(beta));
    let means: Vec<f64> = reg.iter().map(|r| r.0).collect();
    let estimate = levels.estimate(q);
    let st = Status {
        q,
        estimate,
        se: levels.se(q),
        bias: bias(&means, alpha_bias),
        eps: eps_of(spec, estimate),
        alpha,
        beta,
        alpha_bias,
    };
    (st, reg)
}

/// The samples each level needs for every quantity (whole blocks).
fn optimal(reg: &[(Status, Vec<(f64, f64)>)], cost: &[f64], spec: &Spec) -> Result<Vec<u64>> {
    let mut want = vec![0u64; cost.len()];
    for (st, r) in reg {
        let v: Vec<f64> = r.iter().map(|x| x.1).collect();
        if v.iter().all(|&x| x == 0.0) {
            continue;
        }
        if st.eps == 0.0 {
            return Err(zero_quantity(spec, st));
        }
        let sum: f64 = v.iter().zip(cost).map(|(v, c)| (v * c).sqrt()).sum();
        for (l, w) in want.iter_mut().enumerate() {
            let n = (2.0 / (st.eps * st.eps) * (v[l] / cost[l]).sqrt() * sum).ceil();
            // NaN (a NaN variance) is no sample count either.
            if n.is_nan() || n > MAX_SAMPLES as f64 {
                return Err(Error::invalid(
                    "ensemble.rmse",
                    rmse_text(spec),
                    format!(
                        "needs {n:.3e} samples at level {l} for the {} of cell {} (estimate \
                         {:e}); loosen the target",
                        st.q.name(),
                        st.q.cell(),
                        st.estimate
                    ),
                ));
            }
            *w = (*w).max(n as u64);
        }
    }
    Ok(want.iter().map(|w| w.div_ceil(BLOCK) * BLOCK).collect())
}

fn rmse_text(spec: &Spec) -> String {
    match spec.rmse {
        SemBound::Relative(r) => format!("{r:e}"),
        SemBound::Absolute(a) => format!("{a:e} (rmse_abs)"),
    }
}

fn zero_quantity(spec: &Spec, st: &Status) -> Error {
    Error::invalid(
        "ensemble.rmse",
        rmse_text(spec),
        format!(
            "a relative target of the {} of cell {}, whose estimate is 0, is no bound: use \
             ensemble.rmse_abs",
            st.q.name(),
            st.q.cell()
        ),
    )
}

/// After a round's samples (the todo all taken): the tables if every
/// quantity meets its target, else the next round's todo (more samples, or
/// a new finest level), or the levels_max error.
pub fn advance<J: Job>(job: &J, spec: &Spec, st: &mut State) -> Result<Option<Outcome>> {
    if st.todo.iter().any(|&n| n > 0) {
        return Err(Error::invalid(
            "mlmc state",
            format!("{:?} samples to take", st.todo),
            "a round is decided only after all its samples are in",
        ));
    }
    st.rounds += 1;
    let layout = job.layout()?;
    let levels = &mut st.levels;
    let quantities = spec.quantities();
    let reg: Vec<_> = quantities
        .iter()
        .map(|&q| status(levels, spec, q))
        .collect();
    let n = levels.counts();
    let todo = shortfall(&optimal(&reg, &levels.cost, spec)?, &n);
    if todo
        .iter()
        .zip(&n)
        .any(|(&d, &n)| d as f64 > 0.01 * n as f64)
    {
        st.todo = todo;
        return Ok(None);
    }
    let short: Vec<&Status> = reg
        .iter()
        .map(|r| &r.0)
        .filter(|s| s.bias > s.eps / std::f64::consts::SQRT_2)
        .collect();
    if short.is_empty() {
        let status = reg.into_iter().map(|r| r.0).collect();
        return Ok(Some(tables::outcome(job, &layout, spec, levels, status)));
    }
    let top = st.top;
    if top >= spec.levels_max {
        let s = short[0];
        return Err(Error::invalid(
            "ensemble.levels_max",
            spec.levels_max,
            format!(
                "the target is not met: at level {top} (dt {:e} s) the bias estimate {:e} of \
                 the {} of {} still exceeds eps / sqrt 2 = {:e}; raise levels_max, or loosen \
                 ensemble.rmse",
                spec.dt0 / 2f64.powi(top as i32),
                s.bias,
                s.q.name(),
                cell_name(&layout, s.q.cell()),
                s.eps / std::f64::consts::SQRT_2
            ),
        ));
    }
    st.top += 1;
    levels.sums.push(LevelSums::new(cells(&layout)));
    levels.cost.push(level_jobs(job, layout.seed, st.top)?.2);
    // The new level's variance from the fitted strong rate, until sampled.
    let reg: Vec<_> = reg
        .into_iter()
        .map(|(st, mut r)| {
            let last = r[r.len() - 1];
            let b = planning(st.beta);
            r.push((last.0 / 2f64.powf(st.alpha_bias), last.1 / 2f64.powf(b)));
            (st, r)
        })
        .collect();
    let n = levels.counts();
    let mut todo = shortfall(&optimal(&reg, &levels.cost, spec)?, &n);
    let new = st.top as usize;
    todo[new] = todo[new].max(BLOCK);
    st.todo = todo;
    Ok(None)
}

/// "a at t = 1e-9 s" for value cell c.
pub(super) fn cell_name(layout: &super::super::Layout, c: usize) -> String {
    let nv = layout.vars.len();
    format!(
        "{} at t = {:e} s",
        layout.vars[c % nv],
        layout.times[c / nv]
    )
}

/// Samples each level still needs to reach `want`.
fn shortfall(want: &[u64], have: &[u64]) -> Vec<u64> {
    want.iter()
        .zip(have)
        .map(|(w, n)| w.saturating_sub(*n))
        .collect()
}
