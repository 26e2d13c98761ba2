//! Run a sampler: chunks on a rayon pool of the requested size, merged in
//! order, then the tables.

use super::accum::{CellSetup, ChunkAcc, RunAcc};
use super::iso_lanes::IsoLanes;
use super::monitor::Control;
use super::pore_path::{PathModel, PorePath};
use super::sampler::{Layout, Recorder, Sampler};
use super::table::{ColumnData, Table, Tables};
use super::{LEAF, quantile_column, wave_chunks};
use crate::error::{Error, Result};
use crate::scene::Method;
use crate::scene::plan::Plan;
use crate::solvers::{Euler, Heun, Implicit, Platen15};
use crate::stats::{CellSpec, Moments};
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// Run a pore `plan` on `threads` threads (0: all cores). Blocks; `control`
/// can cancel it from another thread and reports progress in paths.
pub fn run(plan: &Plan, threads: usize, control: &Control) -> Result<Tables> {
    plan.check_runnable()?;
    let layout = plan.layout();
    if let Some(pm) = &plan.path_model {
        let mut tables = split_profiles(run_sampler(
            &PorePath::new(plan, pm, layout),
            threads,
            control,
        )?);
        if let (
            Some(ColumnData::U64(shell)),
            Some(PathModel::Shells(th) | PathModel::ClosedForm(th)),
        ) = (tables.profiles.column("shell").cloned(), &plan.path_model)
        {
            let at = |f: &dyn Fn(usize) -> f64| {
                ColumnData::F64(shell.iter().map(|&i| f(i as usize)).collect())
            };
            let p = &mut tables.profiles;
            p.columns.insert(
                2,
                super::table::Column {
                    name: "m".into(),
                    data: at(&|i| th.cells.centres[i]),
                },
            );
            p.columns.insert(
                3,
                super::table::Column {
                    name: "R0".into(),
                    data: at(&|i| th.cells.r0[i]),
                },
            );
        }
        return Ok(tables);
    }
    match plan.method {
        Method::Euler => run_sampler(&IsoLanes::<Euler>::new(plan, layout), threads, control),
        Method::Heun => run_sampler(&IsoLanes::<Heun>::new(plan, layout), threads, control),
        Method::Implicit => run_sampler(&IsoLanes::<Implicit>::new(plan, layout), threads, control),
        Method::Platen15 => run_sampler(&IsoLanes::<Platen15>::new(plan, layout), threads, control),
    }
}

/// Move the per-shell rows (variables `T[i]` and `r[i]`) of the moments
/// table into a profiles table: t, shell, then T's and r's statistics.
fn split_profiles(mut t: Tables) -> Tables {
    let vars = match t.moments.column("variable") {
        Some(ColumnData::Str(v)) => v.clone(),
        _ => return t,
    };
    let shell_of = |name: &str, prefix: &str| -> Option<u64> {
        name.strip_prefix(prefix)?.strip_suffix(']')?.parse().ok()
    };
    let keep: Vec<bool> = vars
        .iter()
        .map(|v| shell_of(v, "T[").is_none() && shell_of(v, "r[").is_none())
        .collect();
    let temp_rows: Vec<usize> = (0..vars.len())
        .filter(|&i| shell_of(&vars[i], "T[").is_some())
        .collect();
    if temp_rows.is_empty() {
        return t;
    }
    let mut profiles = Table::default();
    for c in &t.moments.columns {
        let pick = |rows: &[usize]| c.data.take(rows);
        match c.name.as_str() {
            "t" => profiles.push("t", pick(&temp_rows)),
            "variable" => profiles.push(
                "shell",
                ColumnData::U64(
                    temp_rows
                        .iter()
                        .map(|&i| shell_of(&vars[i], "T[").unwrap_or_default())
                        .collect(),
                ),
            ),
            name => {
                // T[i] sits right before r[i].
                let r_rows: Vec<usize> = temp_rows.iter().map(|&i| i + 1).collect();
                profiles.push(format!("T_{name}"), pick(&temp_rows));
                profiles.push(format!("r_{name}"), pick(&r_rows));
            }
        }
    }
    let rows: Vec<usize> = (0..vars.len()).filter(|&i| keep[i]).collect();
    for c in &mut t.moments.columns {
        c.data = c.data.take(&rows);
    }
    t.profiles = profiles;
    t
}

/// Run any sampler on a pool of `threads` threads (0: all cores).
pub fn run_sampler<S: Sampler>(s: &S, threads: usize, control: &Control) -> Result<Tables> {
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
    pool.install(|| run_in_pool(s, control))
}

/// Simulate paths [first, first + count) leaf by leaf into one chunk.
pub fn simulate_chunk<S: Sampler>(
    s: &S,
    first: u64,
    count: u64,
    control: &Control,
    setup: &CellSetup,
) -> Result<ChunkAcc> {
    let layout = s.layout();
    let mut acc = ChunkAcc::new(layout, setup);
    let mut leaf_start = first;
    while leaf_start < first + count {
        if control.cancel.load(Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        let leaf_len = LEAF.min(first + count - leaf_start);
        let mut rec = Recorder::new(layout, setup, control, &mut acc);
        s.simulate(leaf_start, leaf_len, &mut rec)?;
        let moments = std::mem::take(&mut rec.moments);
        acc.leaves.push(moments);
        control.done.fetch_add(leaf_len, Ordering::Relaxed);
        leaf_start += leaf_len;
    }
    Ok(acc)
}

fn run_in_pool<S: Sampler>(s: &S, control: &Control) -> Result<Tables> {
    let layout = s.layout();
    let n_chunks = layout.paths.div_ceil(layout.chunk);
    let wave = wave_chunks(rayon::current_num_threads()) as u64;
    // The quantile references and atoms and the pilot histogram ranges come
    // from the first leaf of paths, which depends on nothing but the plan.
    let mut acc = RunAcc::new(layout, cell_setup(s, control)?);
    control.done.store(0, Ordering::Relaxed);
    let mut start = 0;
    while start < n_chunks {
        let end = (start + wave).min(n_chunks);
        let results: Vec<Result<_>> = (start..end)
            .into_par_iter()
            .map(|c| {
                let first = c * layout.chunk;
                let count = layout.chunk.min(layout.paths - first);
                simulate_chunk(s, first, count, control, &acc.setup).map(|r| (r, count))
            })
            .collect();
        for r in results {
            let (chunk, count) = r?;
            acc.absorb(chunk, count);
        }
        start = end;
    }
    Ok(tables(layout, acc))
}

/// Per-cell setup from a pilot pass over the first leaf: for quantiles the
/// median as reference, repeated values and the sampler's known atoms as
/// atoms; for histograms the scene's range, or the pilot's widened by a
/// quarter a side.
fn cell_setup<S: Sampler>(s: &S, control: &Control) -> Result<CellSetup> {
    let layout = s.layout();
    let n = LEAF.min(layout.paths);
    let cells = layout.value_cells();
    let blank = CellSetup {
        specs: vec![CellSpec::ZERO; cells],
        ranges: vec![(0.0, 1.0); cells],
    };
    let pilot = Pilot(
        s,
        Layout {
            sample_paths: n,
            ..layout.clone()
        },
    );
    let first = simulate_chunk(&pilot, 0, n, control, &blank)?;
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); cells];
    let nv = layout.vars.len();
    for &(_, k, vi, x) in &first.samples {
        values[k as usize * nv + vi as usize].push(x);
    }
    let specs = (0..cells)
        .map(|cell| CellSpec::from_sample(&values[cell], &s.atoms(cell / nv, cell % nv)))
        .collect();
    let ranges = (0..cells)
        .map(|cell| match layout.histogram_range[cell % nv] {
            Some(r) => r,
            None => pilot_range(&values[cell]),
        })
        .collect();
    Ok(CellSetup { specs, ranges })
}

/// A sampler seen through a layout that keeps every pilot path.
struct Pilot<'s, S>(&'s S, Layout);

impl<S: Sampler> Sampler for Pilot<'_, S> {
    fn layout(&self) -> &Layout {
        &self.1
    }

    fn simulate(&self, first: u64, count: u64, rec: &mut Recorder<'_>) -> Result<()> {
        self.0.simulate(first, count, rec)
    }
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

fn tables(layout: &Layout, mut acc: RunAcc) -> Tables {
    let times = &layout.times;
    let nv = layout.vars.len();
    let mut t = Vec::new();
    let mut variable = Vec::new();
    let mut cols = SummaryColumns::new(layout.quantiles.len());
    for (k, &tk) in times.iter().enumerate() {
        for (vi, var) in layout.vars.iter().enumerate() {
            let cell = k * nv + vi;
            t.push(tk);
            variable.push(var.clone());
            cols.push(&acc.moments[cell], &layout.quantiles, |q| {
                acc.sketches[cell].quantile(q, &acc.setup.specs[cell])
            });
        }
    }
    let mut moments = Table::default();
    moments.push("t", ColumnData::F64(t));
    moments.push("variable", ColumnData::Str(variable));
    cols.write(&mut moments, "", &layout.quantiles, true);

    let events = event_table(layout, &acc);
    let histograms = histogram_table(layout, &acc);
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
                .map(|s| layout.vars[s.2 as usize].clone())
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
        profiles: Table::default(),
    }
}

/// Summary columns (n, mean, std, sem, skew, kurt, min, max, quantiles) built
/// row by row.
struct SummaryColumns {
    n: Vec<u64>,
    cols: [Vec<f64>; 7],
    qs: Vec<Vec<f64>>,
}

impl SummaryColumns {
    fn new(quantiles: usize) -> Self {
        SummaryColumns {
            n: Vec::new(),
            cols: Default::default(),
            qs: vec![Vec::new(); quantiles],
        }
    }

    fn push(&mut self, m: &Moments, quantiles: &[f64], quantile: impl Fn(f64) -> f64) {
        let s = m.summary();
        self.n.push(s.n);
        for (c, x) in self
            .cols
            .iter_mut()
            .zip([s.mean, s.std, s.sem, s.skew, s.kurt, s.min, s.max])
        {
            c.push(x);
        }
        for (qi, &q) in quantiles.iter().enumerate() {
            // The exact quantile lies in [min, max]: clamping only reduces the error.
            self.qs[qi].push(if s.n == 0 {
                f64::NAN
            } else {
                quantile(q).clamp(s.min, s.max)
            });
        }
    }

    /// Columns named prefix + (n, mean, ...); `all` adds skew, kurt, min, max.
    fn write(self, table: &mut Table, prefix: &str, quantiles: &[f64], all: bool) {
        table.push(format!("{prefix}n"), ColumnData::U64(self.n));
        let names = ["mean", "std", "sem", "skew", "kurt", "min", "max"];
        for (name, c) in names.iter().zip(self.cols) {
            if all || matches!(*name, "mean" | "std" | "sem") {
                table.push(format!("{prefix}{name}"), ColumnData::F64(c));
            }
        }
        for (q, c) in quantiles.iter().zip(self.qs) {
            table.push(
                format!("{prefix}{}", quantile_column(*q)),
                ColumnData::F64(c),
            );
        }
    }
}

/// Rows per (event, t): paths that reached the event by t, of all paths;
/// the fraction and its binomial sem; and the hitting time among those
/// paths: mean, std, sem and quantiles (NaN while no path reached it).
fn event_table(layout: &Layout, acc: &RunAcc) -> Table {
    let times = &layout.times;
    let nk = times.len();
    let total = acc.paths;
    let (mut t, mut event, mut count, mut fraction, mut sem) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut hit = SummaryColumns::new(layout.quantiles.len());
    for (e, name) in layout.events.iter().enumerate() {
        let mut reached = 0u64;
        let mut m = Moments::default();
        let mut sk = crate::stats::CellQuantiles::new(layout.quantile_accuracy);
        for (k, &tk) in times.iter().enumerate() {
            let slot = e * nk + k;
            reached += acc.hits[slot];
            m.merge(&acc.moments[layout.value_cells() + slot]);
            sk.merge(&acc.hit_sketches[slot]);
            let p = reached as f64 / total as f64;
            t.push(tk);
            event.push(name.clone());
            count.push(reached);
            fraction.push(p);
            sem.push((p * (1.0 - p) / total as f64).sqrt());
            hit.push(&m, &layout.quantiles, |q| sk.quantile(q, &CellSpec::ZERO));
        }
    }
    let mut table = Table::default();
    table.push("t", ColumnData::F64(t));
    table.push("event", ColumnData::Str(event));
    table.push("count", ColumnData::U64(count));
    table.push("n", ColumnData::U64(vec![total; layout.events.len() * nk]));
    table.push("fraction", ColumnData::F64(fraction));
    table.push("sem", ColumnData::F64(sem));
    let mut cols = Table::default();
    hit.write(&mut cols, "t_hit_", &layout.quantiles, false);
    // The hit count duplicates `count`.
    table.columns.extend(cols.columns.into_iter().skip(1));
    table
}

/// Rows per (t, variable): the count below the range, each bin, the count
/// above. density = count / (n width) (1/unit), its sem from the binomial
/// sqrt(p (1 - p) / n) / width; NaN outside the range, where width is infinite.
fn histogram_table(layout: &Layout, acc: &RunAcc) -> Table {
    let mut table = Table::default();
    if acc.hists.is_empty() {
        return table;
    }
    let nv = layout.vars.len();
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
            t.push(layout.times[cell / nv]);
            var.push(layout.vars[cell % nv].clone());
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
