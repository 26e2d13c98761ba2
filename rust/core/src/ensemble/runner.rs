//! Run a plan: chunks on a rayon pool of the requested size, merged in order.

use super::accum::RunAcc;
use super::leaf::simulate_chunk;
use super::monitor::Control;
use super::table::{ColumnData, Table, Tables};
use super::{LEAF, quantile_column, wave_chunks};
use crate::error::{Error, Result};
use crate::models::SecondOrder;
use crate::scene::plan::Plan;
use crate::scene::{Collapsed, Method};
use crate::solvers::{Euler, Heun, Implicit, Scheme};
use crate::stats::CellSpec;
use rayon::prelude::*;

/// Run `plan` on `threads` threads (0: all cores). Blocks; `control` can
/// cancel it from another thread and reports progress in paths.
pub fn run(plan: &Plan, threads: usize, control: &Control) -> Result<Tables> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| {
            Error::invalid(
                "threads",
                threads,
                format!("cannot start the thread pool: {e}"),
            )
        })?;
    pool.install(|| match plan.method {
        Method::Euler => run_with::<Euler, _>(plan, &plan.model, control),
        Method::Heun => run_with::<Heun, _>(plan, &plan.model, control),
        Method::Implicit => run_with::<Implicit, _>(plan, &plan.model, control),
    })
}

fn run_with<S: Scheme, M: SecondOrder>(
    plan: &Plan,
    model: &M,
    control: &Control,
) -> Result<Tables> {
    let n_chunks = plan.paths.div_ceil(plan.chunk);
    let wave = wave_chunks(rayon::current_num_threads()) as u64;
    // The quantile accumulators' reference and atoms come from the first leaf
    // of paths, which depends on nothing but the plan.
    let acc = RunAcc::new(plan, cell_specs::<S, M>(plan, model, control)?);
    control.done.store(0, std::sync::atomic::Ordering::Relaxed);
    let mut acc = acc;
    let mut start = 0;
    while start < n_chunks {
        let end = (start + wave).min(n_chunks);
        let results: Vec<Result<_>> = (start..end)
            .into_par_iter()
            .map(|c| {
                let first = c * plan.chunk;
                let count = plan.chunk.min(plan.paths - first);
                simulate_chunk::<S, M>(plan, model, first, count, control, &acc.specs)
                    .map(|r| (r, count))
            })
            .collect();
        for r in results {
            let (chunk, count) = r?;
            acc.absorb(chunk, count);
        }
        start = end;
    }
    Ok(tables(plan, acc))
}

/// Per-cell quantile specs from a first pass over the first leaf: the median
/// as reference, repeated values and the collapsed state as atoms.
fn cell_specs<S: Scheme, M: SecondOrder>(
    plan: &Plan,
    model: &M,
    control: &Control,
) -> Result<Vec<CellSpec>> {
    let n = LEAF.min(plan.paths);
    let cells = plan.grid.times.len() * plan.vars.len();
    let mut probe = plan.clone();
    probe.sample_paths = n;
    let blank = vec![
        CellSpec {
            reference: 0.0,
            atoms: [0.0; crate::stats::quantiles::MAX_ATOMS],
            n_atoms: 0,
        };
        cells
    ];
    let first = simulate_chunk::<S, M>(&probe, model, 0, n, control, &blank)?;
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); cells];
    let nv = plan.vars.len();
    for &(_, k, vi, x) in &first.samples {
        values[k as usize * nv + vi as usize].push(x);
    }
    Ok((0..cells)
        .map(|cell| {
            let (k, vi) = (cell / nv, cell % nv);
            let collapsed = model.observe(
                model.collapse_radius(),
                0.0,
                plan.grid.pressure[k],
                plan.vars[vi],
            );
            let known = if plan.collapsed == Collapsed::Freeze {
                vec![collapsed]
            } else {
                vec![]
            };
            CellSpec::from_sample(&values[cell], &known)
        })
        .collect())
}

fn tables(plan: &Plan, mut acc: RunAcc) -> Tables {
    let times = &plan.grid.times;
    let nv = plan.vars.len();
    let mut t = Vec::new();
    let mut variable = Vec::new();
    let mut cols: [Vec<f64>; 8] = Default::default();
    let mut n = Vec::new();
    let mut qs: Vec<Vec<f64>> = vec![Vec::new(); plan.quantiles.len()];
    for (k, &tk) in times.iter().enumerate() {
        for (vi, var) in plan.vars.iter().enumerate() {
            let cell = k * nv + vi;
            let s = acc.moments[cell].summary();
            t.push(tk);
            variable.push(var.name());
            n.push(s.n);
            for (c, x) in cols
                .iter_mut()
                .zip([s.mean, s.std, s.sem, s.skew, s.kurt, s.min, s.max])
            {
                c.push(x);
            }
            for (qi, &q) in plan.quantiles.iter().enumerate() {
                // The exact quantile lies in [min, max]: clamping only reduces the error.
                let x = acc.sketches[cell].quantile(q, &acc.specs[cell]);
                qs[qi].push(if s.n == 0 {
                    f64::NAN
                } else {
                    x.clamp(s.min, s.max)
                });
            }
        }
    }
    let mut moments = Table::default();
    moments.push("t", ColumnData::F64(t));
    moments.push("variable", ColumnData::Str(variable));
    moments.push("n", ColumnData::U64(n));
    let [mean, std, sem, skew, kurt, min, max, _] = cols;
    for (name, c) in [
        ("mean", mean),
        ("std", std),
        ("sem", sem),
        ("skew", skew),
        ("kurt", kurt),
        ("min", min),
        ("max", max),
    ] {
        moments.push(name, ColumnData::F64(c));
    }
    for (q, c) in plan.quantiles.iter().zip(qs) {
        moments.push(quantile_column(*q), ColumnData::F64(c));
    }

    let total = acc.paths;
    let mut events = Table::default();
    let fraction: Vec<f64> = acc
        .collapsed
        .iter()
        .map(|&c| c as f64 / total as f64)
        .collect();
    let sem: Vec<f64> = fraction
        .iter()
        .map(|&p| (p * (1.0 - p) / total as f64).sqrt())
        .collect();
    events.push("t", ColumnData::F64(times.clone()));
    events.push("event", ColumnData::Str(vec!["collapse"; times.len()]));
    events.push("count", ColumnData::U64(acc.collapsed.clone()));
    events.push("n", ColumnData::U64(vec![total; times.len()]));
    events.push("fraction", ColumnData::F64(fraction));
    events.push("sem", ColumnData::F64(sem));

    acc.samples.sort_by_key(|&(p, k, vi, _)| (p, k, vi));
    let mut paths = Table::default();
    paths.push(
        "path",
        ColumnData::U64(acc.samples.iter().map(|s| s.0).collect()),
    );
    paths.push(
        "t",
        ColumnData::F64(acc.samples.iter().map(|s| times[s.1 as usize]).collect()),
    );
    paths.push(
        "variable",
        ColumnData::Str(
            acc.samples
                .iter()
                .map(|s| plan.vars[s.2 as usize].name())
                .collect(),
        ),
    );
    paths.push(
        "value",
        ColumnData::F64(acc.samples.iter().map(|s| s.3).collect()),
    );
    Tables {
        moments,
        events,
        paths,
    }
}
