//! Run a plan: chunks on a rayon pool of the requested size, merged in order.

use super::accum::{CellSetup, RunAcc};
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
    plan.check_runnable()?;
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
    // The quantile references and atoms and the pilot histogram ranges come
    // from the first leaf of paths, which depends on nothing but the plan.
    let acc = RunAcc::new(plan, cell_setup::<S, M>(plan, model, control)?);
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
                simulate_chunk::<S, M>(plan, model, first, count, control, &acc.setup)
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

/// Per-cell setup from a pilot pass over the first leaf: for quantiles the
/// median as reference, repeated values and the collapsed state as atoms; for
/// histograms the scene's range, or the pilot's widened by a quarter a side.
fn cell_setup<S: Scheme, M: SecondOrder>(
    plan: &Plan,
    model: &M,
    control: &Control,
) -> Result<CellSetup> {
    let n = LEAF.min(plan.paths);
    let cells = plan.grid.times.len() * plan.vars.len();
    let mut probe = plan.clone();
    probe.sample_paths = n;
    let blank = CellSetup {
        specs: vec![
            CellSpec {
                reference: 0.0,
                atoms: [0.0; crate::stats::quantiles::MAX_ATOMS],
                n_atoms: 0,
            };
            cells
        ],
        ranges: vec![(0.0, 1.0); cells],
    };
    let first = simulate_chunk::<S, M>(&probe, model, 0, n, control, &blank)?;
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); cells];
    let nv = plan.vars.len();
    for &(_, k, vi, x) in &first.samples {
        values[k as usize * nv + vi as usize].push(x);
    }
    let specs = (0..cells)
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
        .collect();
    let ranges = (0..cells)
        .map(
            |cell| match plan.scene.output.histogram_range.get(&plan.vars[cell % nv]) {
                Some(&[lo, hi]) => (lo, hi),
                None => pilot_range(&values[cell]),
            },
        )
        .collect();
    Ok(CellSetup { specs, ranges })
}

/// The pilot's [min, max] widened by a quarter of its span on each side. A
/// point mass x gets a half-width of 1e-3 |x| (1 unit at x = 0), an empty
/// pilot [0, 1].
fn pilot_range(values: &[f64]) -> (f64, f64) {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.25 * (hi - lo)
    } else if lo != 0.0 {
        1e-3 * lo.abs()
    } else {
        1.0
    };
    (lo - pad, hi + pad)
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
                let x = acc.sketches[cell].quantile(q, &acc.setup.specs[cell]);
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

    let histograms = histogram_table(plan, &acc);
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
        histograms,
    }
}

/// Rows per (t, variable): the count below the range, each bin, the count
/// above. density = count / (n width) (1/unit), its sem from the binomial
/// sqrt(p (1 - p) / n) / width; NaN outside the range, where width is infinite.
fn histogram_table(plan: &Plan, acc: &RunAcc) -> Table {
    let mut table = Table::default();
    if acc.hists.is_empty() {
        return table;
    }
    let nv = plan.vars.len();
    let (mut t, mut var, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut count, mut density, mut sem) = (Vec::new(), Vec::new(), Vec::new());
    for (cell, h) in acc.hists.iter().enumerate() {
        let n = acc.moments[cell].n as f64;
        let nb = h.bins();
        for slot in 0..nb + 2 {
            let (l, r) = match slot {
                0 => (f64::NEG_INFINITY, h.lo),
                s if s == nb + 1 => (h.hi, f64::INFINITY),
                s => h.edges(s - 1),
            };
            let c = h.counts[slot];
            let p = if n > 0.0 { c as f64 / n } else { f64::NAN };
            let w = r - l;
            t.push(plan.grid.times[cell / nv]);
            var.push(plan.vars[cell % nv].name());
            lo.push(l);
            hi.push(r);
            count.push(c);
            density.push(if w.is_finite() { p / w } else { f64::NAN });
            sem.push(if w.is_finite() {
                (p * (1.0 - p) / n).sqrt() / w
            } else {
                f64::NAN
            });
        }
    }
    table.push("t", ColumnData::F64(t));
    table.push("variable", ColumnData::Str(var));
    table.push("bin_lo", ColumnData::F64(lo));
    table.push("bin_hi", ColumnData::F64(hi));
    table.push("count", ColumnData::U64(count));
    table.push("density", ColumnData::F64(density));
    table.push("sem", ColumnData::F64(sem));
    table
}
