//! The adaptive MLMC algorithm (Giles 2015, section 3.2): pilot samples on
//! levels 0..2; the optimal samples N_l = (2 / eps^2) sqrt(V_l / C_l)
//! sum_k sqrt(V_k C_k) (so the variance sum_l V_l / N_l <= eps^2 / 2); once
//! no level needs more than 1% more samples, the bias beyond the finest
//! level is estimated from its last mean corrections and fitted weak rate,
//! and a level is added while it exceeds eps / sqrt 2. Every quantity of the
//! target must meet its eps: a level takes the largest N_l any asks for.

use super::super::job::Job;
use super::super::monitor::Control;
use super::super::runner::pool;
use super::super::sampler::{Capture, Recorder, Sampler};
use super::super::target::SemBound;
use super::super::{LEAF, Outcome};
use super::estimate::{Levels, Quantity, bias, regularised};
use super::fit::{decay, planning};
use super::level::{BLOCK, Coupled, LevelSums, cells};
use super::{Spec, level_seed, tables};
use crate::error::{Error, Result};
use rayon::prelude::*;

/// Blocks simulated between two ordered merges: bounds memory in flight.
const WAVE: u64 = 256;
/// More samples than this at one level is a target no run can meet.
const MAX_SAMPLES: u64 = 1 << 40;

/// Run `job` by MLMC to `spec` on `threads` threads (0: all cores).
pub fn run<J: Job>(job: &J, spec: &Spec, threads: usize, control: &Control) -> Result<Outcome> {
    job.check_runnable()?;
    pool(threads)?.install(|| drive(job, spec, control))
}

/// A level's fine plan and its coarse partner (none at level 0), with the
/// steps per sample of both.
fn level_jobs<J: Job>(job: &J, seed: u64, l: u32) -> Result<(J, Option<J>, f64)> {
    let none = || {
        Error::invalid(
            "ensemble.estimator",
            "\"mlmc\"",
            "this model's plan has no MLMC levels",
        )
    };
    let s = level_seed(seed, l);
    let (fine, nf) = job.level(l, s, false).ok_or_else(none)?;
    if l == 0 {
        return Ok((fine, None, nf as f64));
    }
    let (coarse, nc) = job.level(l - 1, s, true).ok_or_else(none)?;
    Ok((fine, Some(coarse), (nf + nc) as f64))
}

/// Samples [from, from + count) of level l (whole blocks) added to `sums`.
fn sample<J: Job>(
    job: &J,
    seed: u64,
    l: u32,
    shift: &[f64],
    sums: &mut LevelSums,
    count: u64,
    control: &Control,
) -> Result<()> {
    let (fine, coarse, _) = level_jobs(job, seed, l)?;
    let from = sums.n;
    let blocks = |f: &dyn Sampler, c: Option<&dyn Sampler>, sums: &mut LevelSums| {
        let pair = Coupled {
            fine: f,
            coarse: c,
            shift,
        };
        let nb = count / BLOCK;
        let mut b0 = 0;
        while b0 < nb {
            let b1 = (b0 + WAVE).min(nb);
            let part: Vec<LevelSums> = (b0..b1)
                .into_par_iter()
                .map(|b| pair.block(from + b * BLOCK, BLOCK, control))
                .collect::<Result<_>>()?;
            // In block order: the sums do not depend on who computed them.
            for p in &part {
                sums.add(p);
            }
            b0 = b1;
        }
        Ok(())
    };
    fine.with_sampler(|f| match &coarse {
        None => blocks(f, None, sums),
        Some(c) => c.with_sampler(|c| blocks(f, Some(c), sums)),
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
    pub alpha: Option<f64>,
    pub beta: Option<f64>,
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
    let reg = regularised(&corr, planning(alpha), planning(beta));
    let means: Vec<f64> = reg.iter().map(|r| r.0).collect();
    let estimate = levels.estimate(q);
    let st = Status {
        q,
        estimate,
        se: levels.se(q),
        bias: bias(&means, planning(alpha)),
        eps: eps_of(spec, estimate),
        alpha,
        beta,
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

fn drive<J: Job>(job: &J, spec: &Spec, control: &Control) -> Result<Outcome> {
    let layout = job.layout()?;
    let seed = layout.seed;
    let ncell = cells(&layout);
    let shift = pilot_shift(job, seed, control)?;
    let mut top = spec.first_levels();
    let mut levels = Levels {
        sums: Vec::new(),
        shift,
        cost: Vec::new(),
    };
    for l in 0..=top {
        levels.sums.push(LevelSums::new(ncell));
        levels.cost.push(level_jobs(job, seed, l)?.2);
    }
    let quantities = spec.quantities();
    let mut todo: Vec<u64> = vec![spec.pilot; top as usize + 1];
    loop {
        for (l, &dn) in todo.iter().enumerate() {
            if dn > 0 {
                let s = &mut levels.sums[l];
                sample(job, seed, l as u32, &levels.shift, s, dn, control)?;
            }
        }
        let reg: Vec<_> = quantities
            .iter()
            .map(|&q| status(&levels, spec, q))
            .collect();
        let n = levels.counts();
        todo = shortfall(&optimal(&reg, &levels.cost, spec)?, &n);
        if todo
            .iter()
            .zip(&n)
            .any(|(&d, &n)| d as f64 > 0.01 * n as f64)
        {
            continue;
        }
        let short: Vec<&Status> = reg
            .iter()
            .map(|r| &r.0)
            .filter(|s| s.bias > s.eps / std::f64::consts::SQRT_2)
            .collect();
        if short.is_empty() {
            let status = reg.into_iter().map(|r| r.0).collect();
            return Ok(tables::outcome(&layout, spec, &levels, status));
        }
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
        top += 1;
        levels.sums.push(LevelSums::new(ncell));
        levels.cost.push(level_jobs(job, seed, top)?.2);
        // The new level's variance from the fitted strong rate, until sampled.
        let reg: Vec<_> = reg
            .into_iter()
            .map(|(st, mut r)| {
                let last = r[r.len() - 1];
                let b = planning(st.beta);
                r.push((
                    last.0 / 2f64.powf(planning(st.alpha)),
                    last.1 / 2f64.powf(b),
                ));
                (st, r)
            })
            .collect();
        let n = levels.counts();
        todo = shortfall(&optimal(&reg, &levels.cost, spec)?, &n);
        let new = top as usize;
        todo[new] = todo[new].max(BLOCK);
    }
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
