//! Run a sampler: chunks on a rayon pool of the requested size, merged in
//! order, then the tables. Also the pieces a distributed run or a
//! checkpointed one is made of: the pilot setup, a range of paths, the merge.

use super::accum::{CellSetup, ChunkAcc, RunAcc};
use super::iso_lanes::IsoLanes;
use super::monitor::Control;
use super::pore_path::{PathModel, PorePath};
use super::sampler::{Layout, Recorder, Sampler};
use super::table::{ColumnData, Table, Tables};
use super::{LEAF, quantile_column, wave_chunks};
use crate::error::{Error, Result};
use crate::scene::plan::{Plan, SemBound, Target};
use crate::solvers::Method;
use crate::solvers::{Euler, Heun, Implicit, Platen15};
use crate::stats::{CellSpec, Moments};
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// Run a pore `plan` on `threads` threads (0: all cores). Blocks; `control`
/// can cancel it from another thread and reports progress in paths.
pub fn run(plan: &Plan, threads: usize, control: &Control) -> Result<Tables> {
    run_plan(plan, threads, control, Drive::default()).map(|o| o.tables)
}

/// Call `f` with the sampler of `plan`'s model variant and solver.
pub fn with_sampler<T>(plan: &Plan, f: impl FnOnce(&dyn Sampler) -> T) -> T {
    let layout = plan.layout();
    if let Some(pm) = &plan.path_model {
        return f(&PorePath::new(plan, pm, layout));
    }
    match plan.method {
        Method::Euler => f(&IsoLanes::<Euler>::new(plan, layout)),
        Method::Heun => f(&IsoLanes::<Heun>::new(plan, layout)),
        Method::Implicit => f(&IsoLanes::<Implicit>::new(plan, layout)),
        Method::Platen15 => f(&IsoLanes::<Platen15>::new(plan, layout)),
        Method::Auto => unreachable!("the plan resolves method = \"auto\""),
    }
}

/// The plan's tables from the sampler's: thermal shell rows move to the
/// profiles table, with each shell's coordinates.
fn finish_tables(plan: &Plan, tables: Tables) -> Tables {
    let Some(pm) = &plan.path_model else {
        return tables;
    };
    let mut tables = split_profiles(tables);
    if let (Some(ColumnData::U64(shell)), PathModel::Shells(th) | PathModel::ClosedForm(th)) =
        (tables.profiles.column("shell").cloned(), pm)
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
    tables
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

/// Hook called after every merged wave with the run so far (a checkpoint
/// writer); an error from it stops the run.
pub type WaveHook<'a> = &'a mut (dyn FnMut(&RunAcc) -> Result<()> + Send);

/// How a run is driven beyond the plan: where it starts, what happens
/// between waves.
#[derive(Default)]
pub struct Drive<'a> {
    /// Continue from these accumulators (a checkpoint) instead of path 0.
    pub resume: Option<RunAcc>,
    pub on_wave: Option<WaveHook<'a>>,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    /// Paths simulated.
    pub paths: u64,
    /// With a target: whether it was met, and per checked cell t, variable,
    /// n, mean, sem, limit (the bound on sem) and met (1 or 0), at the stop.
    pub target_met: Option<bool>,
    pub target: Table,
}

pub struct Outcome {
    pub tables: Tables,
    pub stop: Stop,
    /// The final accumulators (what a checkpoint of the finished run holds).
    pub acc: RunAcc,
}

fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| {
            Error::invalid(
                "threads",
                threads,
                format!("cannot start the thread pool: {e}"),
            )
        })
}

/// Run a plan with its target (if any), resuming and checkpointing as
/// `drive` says.
pub fn run_plan(plan: &Plan, threads: usize, control: &Control, drive: Drive) -> Result<Outcome> {
    plan.check_runnable()?;
    if plan.richardson {
        if drive.resume.is_some() || drive.on_wave.is_some() {
            return Err(single_run("checkpoints and resumes"));
        }
        let (fine, coarse) = plan.richardson_pair();
        let f = run_plan(&fine, threads, control, Drive::default())?;
        let c = run_plan(&coarse, threads, control, Drive::default())?;
        return Ok(Outcome {
            tables: extrapolate(f.tables, &c.tables),
            ..f
        });
    }
    let target = plan.target()?;
    if let Some(acc) = &drive.resume {
        check_resumable(plan, acc)?;
    }
    pool(threads)?.install(|| {
        with_sampler(plan, |s| {
            let acc = drive_sampler(s, control, drive, target.as_ref())?;
            let all = acc.view();
            let stop = stop_report(s.layout(), &all, target.as_ref());
            let tables = finish_tables(plan, tables(s.layout(), &all));
            drop(all);
            Ok(Outcome { tables, stop, acc })
        })
    })
}

fn single_run(what: &str) -> Error {
    Error::invalid(
        "solver.richardson",
        "true",
        format!("makes two runs (dt and dt/2); {what} take one: set richardson = false"),
    )
}

/// Weak Richardson extrapolation of the moments: mean 2 m_f - m_c and std
/// sqrt(2 s_f^2 - s_c^2) (clipped at 0), with sem = std / sqrt(n). The fine
/// run's other columns and tables stand (quantiles, extremes, events).
fn extrapolate(mut fine: Tables, coarse: &Tables) -> Tables {
    let col = |t: &Table, name: &str| match t.column(name) {
        Some(ColumnData::F64(v)) => v.clone(),
        _ => Vec::new(),
    };
    let (mf, sf, mc, sc) = (
        col(&fine.moments, "mean"),
        col(&fine.moments, "std"),
        col(&coarse.moments, "mean"),
        col(&coarse.moments, "std"),
    );
    let n: Vec<f64> = match fine.moments.column("n") {
        Some(ColumnData::U64(v)) => v.iter().map(|&x| x as f64).collect(),
        _ => Vec::new(),
    };
    let mean: Vec<f64> = mf.iter().zip(&mc).map(|(f, c)| 2.0 * f - c).collect();
    let std: Vec<f64> = sf
        .iter()
        .zip(&sc)
        .map(|(f, c)| (2.0 * f * f - c * c).max(0.0).sqrt())
        .collect();
    let sem: Vec<f64> = std.iter().zip(&n).map(|(s, n)| s / n.sqrt()).collect();
    for c in &mut fine.moments.columns {
        match c.name.as_str() {
            "mean" => c.data = ColumnData::F64(mean.clone()),
            "std" => c.data = ColumnData::F64(std.clone()),
            "sem" => c.data = ColumnData::F64(sem.clone()),
            _ => {}
        }
    }
    fine
}

/// A checkpoint continues this plan only if it has no more paths than the
/// plan, ends on a leaf boundary (or a kept tail), and came from the same pilot.
fn check_resumable(plan: &Plan, acc: &RunAcc) -> Result<()> {
    acc.check_layout(&plan.layout())?;
    let aligned = acc.paths - acc.tail.as_ref().map_or(0, |t| t.count);
    if aligned % LEAF != 0 && acc.paths < plan.paths {
        return Err(Error::invalid(
            "ensemble.paths",
            plan.paths,
            format!(
                "the checkpoint ends at path {} inside a leaf of {LEAF}; it cannot be extended",
                acc.paths
            ),
        ));
    }
    if acc.paths > plan.paths {
        return Err(Error::invalid(
            "ensemble.paths",
            plan.paths,
            format!(
                "the checkpoint already holds {} paths; ask for at least that many",
                acc.paths
            ),
        ));
    }
    if acc.setup.pilot != LEAF.min(plan.paths) {
        return Err(Error::invalid(
            "ensemble.paths",
            plan.paths,
            format!(
                "the checkpoint's run had {} paths, under one leaf of {LEAF}, so its quantile \
                 pilot differs from this run's; extend only runs of at least {LEAF} paths",
                acc.setup.pilot
            ),
        ));
    }
    Ok(())
}

/// Run any sampler on a pool of `threads` threads (0: all cores).
pub fn run_sampler<S: Sampler + ?Sized>(
    s: &S,
    threads: usize,
    control: &Control,
) -> Result<Tables> {
    pool(threads)?.install(|| {
        let acc = drive_sampler(s, control, Drive::default(), None)?;
        Ok(tables(s.layout(), &acc.view()))
    })
}

/// The per-cell setup of a plan's run (from its pilot leaf).
pub fn pilot_setup(plan: &Plan, control: &Control) -> Result<CellSetup> {
    plan.check_runnable()?;
    if plan.richardson {
        return Err(single_run("distributed runs"));
    }
    with_sampler(plan, |s| cell_setup(s, control))
}

/// Simulate paths [first, first + count) of `plan` on `threads` threads, as
/// one chunk accumulator. `first` must start a leaf (a multiple of `LEAF`).
pub fn run_range(
    plan: &Plan,
    setup: &CellSetup,
    first: u64,
    count: u64,
    threads: usize,
    control: &Control,
) -> Result<ChunkAcc> {
    plan.check_runnable()?;
    if first % LEAF != 0 {
        return Err(Error::invalid(
            "first",
            first,
            format!("a range must start at a multiple of the leaf size {LEAF}"),
        ));
    }
    if count == 0 || first + count > plan.paths {
        return Err(Error::invalid(
            "count",
            count,
            format!(
                "paths [{first}, {}) must be non-empty and within the run's {} paths",
                first + count,
                plan.paths
            ),
        ));
    }
    check_setup(plan, setup)?;
    pool(threads)?.install(|| {
        with_sampler(plan, |s| {
            let chunk = s.layout().chunk;
            let firsts: Vec<u64> = (first..first + count).step_by(chunk as usize).collect();
            let parts: Vec<Result<ChunkAcc>> = firsts
                .into_par_iter()
                .map(|f| simulate_chunk(s, f, chunk.min(first + count - f), control, setup))
                .collect();
            let mut acc = ChunkAcc::new(s.layout(), setup, first);
            for p in parts {
                acc.append(p?)?;
            }
            Ok(acc)
        })
    })
}

fn check_setup(plan: &Plan, setup: &CellSetup) -> Result<()> {
    let cells = plan.layout().value_cells();
    if setup.specs.len() != cells || setup.ranges.len() != cells {
        return Err(Error::invalid(
            "setup",
            format!("{} cells", setup.specs.len()),
            format!("does not match this scene's {cells} cells"),
        ));
    }
    Ok(())
}

/// Merge chunks (in path order, together covering [0, paths)) into the
/// plan's tables: bitwise what `run` gives. With a target the chunks may
/// stop early at a check (a multiple of its batch): the stop report then
/// says whether a local run would have stopped there.
pub fn merge_chunks(
    plan: &Plan,
    setup: CellSetup,
    chunks: impl IntoIterator<Item = ChunkAcc>,
) -> Result<Outcome> {
    check_setup(plan, &setup)?;
    let layout = plan.layout();
    let mut acc = RunAcc::new(&layout, setup);
    for c in chunks {
        c.check_layout(&layout)?;
        acc.absorb(c)?;
    }
    let target = plan.target()?;
    let at_check = target
        .as_ref()
        .is_some_and(|t| acc.paths > 0 && acc.paths % t.batch == 0 && acc.paths < plan.paths);
    if acc.paths != plan.paths && !at_check {
        return Err(Error::invalid(
            "accumulator",
            format!("paths [0, {})", acc.paths),
            format!("the run has {} paths", plan.paths),
        ));
    }
    let all = acc.view();
    let stop = stop_report(&layout, &all, target.as_ref());
    let tables = finish_tables(plan, tables(&layout, &all));
    drop(all);
    Ok(Outcome { tables, stop, acc })
}

/// Simulate paths [first, first + count) leaf by leaf into one chunk.
pub fn simulate_chunk<S: Sampler + ?Sized>(
    s: &S,
    first: u64,
    count: u64,
    control: &Control,
    setup: &CellSetup,
) -> Result<ChunkAcc> {
    let layout = s.layout();
    let mut acc = ChunkAcc::new(layout, setup, first);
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
        acc.count += leaf_len;
        control.done.fetch_add(leaf_len, Ordering::Relaxed);
        leaf_start += leaf_len;
    }
    Ok(acc)
}

/// The run loop. Paths go in batches; with a target, each batch ends at a
/// multiple of its `batch` paths and the target is checked only there (and
/// at the cap), after the merge in path order, so the stopping point is a
/// function of the seed alone. Within a batch, waves of chunks run in
/// parallel and merge in order.
fn drive_sampler<S: Sampler + ?Sized>(
    s: &S,
    control: &Control,
    mut drive: Drive,
    target: Option<&Target>,
) -> Result<RunAcc> {
    let layout = s.layout();
    let wave = wave_chunks(rayon::current_num_threads()) as u64;
    // The quantile references and atoms and the pilot histogram ranges come
    // from the first leaf of paths, which depends on nothing but the plan.
    let mut acc = match drive.resume.take() {
        Some(mut acc) => {
            // A partial last leaf is simulated anew as part of a full one.
            if acc.paths < layout.paths {
                acc.drop_tail();
            }
            acc
        }
        None => RunAcc::new(layout, cell_setup(s, control)?),
    };
    control.done.store(acc.paths, Ordering::Relaxed);
    let cap = layout.paths;
    loop {
        if let Some(t) = target {
            // A resumed run re-checks at a boundary: an uninterrupted one
            // would have stopped there if the target was met.
            let at_check = acc.paths > 0 && (acc.paths % t.batch == 0 || acc.paths == cap);
            if at_check && target_met(layout, &acc.view(), t) {
                break;
            }
        }
        if acc.paths >= cap {
            break;
        }
        let end = target.map_or(cap, |t| ((acc.paths / t.batch + 1) * t.batch).min(cap));
        while acc.paths < end {
            let start = acc.paths;
            let ranges = wave_ranges(start, end, layout.chunk, wave);
            let results: Vec<Result<ChunkAcc>> = ranges
                .into_par_iter()
                .map(|(f, n)| simulate_chunk(s, f, n, control, &acc.setup))
                .collect();
            for r in results {
                acc.absorb(r?)?;
            }
            if let Some(hook) = drive.on_wave.as_mut() {
                hook(&acc)?;
            }
        }
    }
    Ok(acc)
}

/// Up to `wave` chunks of `chunk` paths from `start`, not past `end`. A
/// partial last leaf is a chunk of its own, so that the run accumulators
/// keep it apart (`RunAcc::tail`) and the run can be extended exactly.
fn wave_ranges(start: u64, end: u64, chunk: u64, wave: u64) -> Vec<(u64, u64)> {
    let mut out = Vec::new();
    let mut f = start;
    while f < end && (out.len() as u64) < wave {
        let n = chunk.min(end - f);
        let part = n % LEAF;
        if n > LEAF && part != 0 {
            out.push((f, n - part));
            out.push((f + n - part, part));
        } else {
            out.push((f, n));
        }
        f += n;
    }
    out
}

/// One checked cell: (sem, limit, met). A cell with fewer than 2 paths is
/// not met (its sem says nothing), except in a one-path deterministic run.
fn cell_status(layout: &Layout, m: &Moments, bound: SemBound) -> (f64, f64, bool) {
    let s = m.summary();
    let limit = match bound {
        SemBound::Relative(r) => r * s.mean.abs(),
        SemBound::Absolute(a) => a,
    };
    let enough = s.n >= 2 || (layout.paths == 1 && s.n == 1);
    (s.sem, limit, enough && s.sem <= limit)
}

fn target_met(layout: &Layout, acc: &RunAcc, t: &Target) -> bool {
    t.cells
        .iter()
        .all(|&c| cell_status(layout, &acc.moments[c], t.bound).2)
}

fn stop_report(layout: &Layout, acc: &RunAcc, target: Option<&Target>) -> Stop {
    let mut table = Table::default();
    let Some(t) = target else {
        return Stop {
            paths: acc.paths,
            target_met: None,
            target: table,
        };
    };
    let nv = layout.vars.len();
    let (mut tk, mut var, mut n, mut mean) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut sem, mut limit, mut met) = (Vec::new(), Vec::new(), Vec::new());
    for &c in &t.cells {
        let m = &acc.moments[c];
        let (se, lim, ok) = cell_status(layout, m, t.bound);
        tk.push(layout.times[c / nv]);
        var.push(layout.vars[c % nv].clone());
        n.push(m.n);
        mean.push(m.summary().mean);
        sem.push(se);
        limit.push(lim);
        met.push(u64::from(ok));
    }
    let all = met.iter().all(|&x| x == 1);
    table.push("t", ColumnData::F64(tk));
    table.push("variable", ColumnData::Str(var));
    table.push("n", ColumnData::U64(n));
    table.push("mean", ColumnData::F64(mean));
    table.push("sem", ColumnData::F64(sem));
    table.push("limit", ColumnData::F64(limit));
    table.push("met", ColumnData::U64(met));
    Stop {
        paths: acc.paths,
        target_met: Some(all),
        target: table,
    }
}

/// Per-cell setup from a pilot pass over the first leaf: for quantiles the
/// median as reference, repeated values and the sampler's known atoms as
/// atoms; for histograms the scene's range, or the pilot's widened by a
/// quarter a side.
fn cell_setup<S: Sampler + ?Sized>(s: &S, control: &Control) -> Result<CellSetup> {
    let layout = s.layout();
    let n = LEAF.min(layout.paths);
    let cells = layout.value_cells();
    let blank = CellSetup {
        specs: vec![CellSpec::ZERO; cells],
        ranges: vec![(0.0, 1.0); cells],
        pilot: n,
    };
    let pilot = Pilot(
        s,
        Layout {
            sample_paths: n,
            ..layout.clone()
        },
    );
    let first = simulate_chunk(&pilot, 0, n, control, &blank)?;
    control.done.store(0, Ordering::Relaxed);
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
    Ok(CellSetup {
        specs,
        ranges,
        pilot: n,
    })
}

/// A sampler seen through a layout that keeps every pilot path.
struct Pilot<'s, S: ?Sized>(&'s S, Layout);

impl<S: Sampler + ?Sized> Sampler for Pilot<'_, S> {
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

fn tables(layout: &Layout, acc: &RunAcc) -> Tables {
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

    let events = event_table(layout, acc);
    let histograms = histogram_table(layout, acc);
    let mut samples = acc.samples.clone();
    samples.sort_by_key(|&(p, k, vi, _)| (p, k, vi));
    let mut paths = Table::default();
    paths.push(
        "path",
        ColumnData::U64(samples.iter().map(|s| s.0).collect()),
    );
    paths.push(
        "t",
        ColumnData::F64(samples.iter().map(|s| times[s.1 as usize]).collect()),
    );
    paths.push(
        "variable",
        ColumnData::Str(
            samples
                .iter()
                .map(|s| layout.vars[s.2 as usize].clone())
                .collect(),
        ),
    );
    paths.push(
        "value",
        ColumnData::F64(samples.iter().map(|s| s.3).collect()),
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
