//! The pieces a distributed run is made of: the pilot setup, a range of
//! paths as one chunk accumulator, and the ordered merge into the tables.
//! Merged in path order they give bitwise what one local run gives.

use super::LEAF;
use super::accum::{CellSetup, ChunkAcc, RunAcc};
use super::job::Job;
use super::monitor::Control;
use super::richardson::single_run;
use super::runner::{Outcome, cell_setup, pool, simulate_chunk, work_chunk};
use super::sampler::Layout;
use super::summary::tables;
use super::target::stop_report;
use crate::error::{Error, Result};
use rayon::prelude::*;

/// The per-cell setup of a job's run (from its pilot leaf).
pub fn pilot_setup<J: Job>(job: &J, control: &Control) -> Result<CellSetup> {
    job.check_runnable()?;
    if job.richardson_pair().is_some() {
        return Err(single_run("distributed runs"));
    }
    if job.mlmc()?.is_some() {
        return Err(super::mlmc::single_machine("distributed runs"));
    }
    job.with_sampler(|s| cell_setup(s, control))
}

/// Simulate paths [first, first + count) of `job` on `threads` threads, as
/// one chunk accumulator. `first` must start a leaf (a multiple of `LEAF`).
pub fn run_range<J: Job>(
    job: &J,
    setup: &CellSetup,
    first: u64,
    count: u64,
    threads: usize,
    control: &Control,
) -> Result<ChunkAcc> {
    job.check_runnable()?;
    if job.mlmc()?.is_some() {
        return Err(super::mlmc::single_machine("distributed runs"));
    }
    if first % LEAF != 0 {
        return Err(Error::invalid(
            "first",
            first,
            format!("a range must start at a multiple of the leaf size {LEAF}"),
        ));
    }
    let paths = job.paths();
    if count == 0 || first + count > paths {
        return Err(Error::invalid(
            "count",
            count,
            format!(
                "paths [{first}, {}) must be non-empty and within the run's {} paths",
                first + count,
                paths
            ),
        ));
    }
    pool(threads)?.install(|| {
        job.with_sampler(|s| {
            check_setup(s.layout(), setup)?;
            let chunk = work_chunk(s.layout().chunk, count, rayon::current_num_threads(), None);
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

fn check_setup(layout: &Layout, setup: &CellSetup) -> Result<()> {
    let cells = layout.value_cells();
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
/// job's tables: bitwise what `run` gives. With a target the chunks may
/// stop early at a check (a multiple of its batch): the stop report then
/// says whether a local run would have stopped there.
pub fn merge_chunks<J: Job>(
    job: &J,
    setup: CellSetup,
    chunks: impl IntoIterator<Item = ChunkAcc>,
) -> Result<Outcome> {
    let layout = job.layout()?;
    check_setup(&layout, &setup)?;
    let mut acc = RunAcc::new(&layout, setup);
    for c in chunks {
        c.check_layout(&layout)?;
        acc.absorb(c)?;
    }
    let target = job.target()?;
    let at_check = target
        .as_ref()
        .is_some_and(|t| acc.paths > 0 && acc.paths % t.batch == 0 && acc.paths < layout.paths);
    if acc.paths != layout.paths && !at_check {
        return Err(Error::invalid(
            "accumulator",
            format!("paths [0, {})", acc.paths),
            format!("the run has {} paths", layout.paths),
        ));
    }
    let all = acc.view();
    let stop = stop_report(&layout, &all, target.as_ref());
    let tables = job.finish_tables(tables(&layout, &all));
    drop(all);
    Ok(Outcome { tables, stop, acc })
}
