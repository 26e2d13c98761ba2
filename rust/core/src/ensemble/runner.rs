//! Run a job: chunks of its sampler on a rayon pool of the requested size,
//! merged in order, then the tables. The pieces a distributed run is made of
//! are in `pieces`; the tables in `summary`.

use super::accum::{CellSetup, ChunkAcc, RunAcc};
use super::job::Job;
use super::monitor::Control;
use super::richardson::{extrapolate, single_run};
use super::sampler::{Layout, Pending, Recorder, Sampler};
use super::summary::tables;
use super::table::Tables;
use super::target::{Stop, Target, stop_report, target_met};
use super::{LEAF, wave_chunks};
use crate::error::{Error, Result};
use crate::stats::CellSpec;
use rayon::prelude::*;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// Run `job` on `threads` threads (0: all cores). Blocks; `control` can
/// cancel it from another thread and reports progress in paths.
pub fn run<J: Job>(job: &J, threads: usize, control: &Control) -> Result<Tables> {
    run_plan(job, threads, control, Drive::default()).map(|o| o.tables)
}

/// Call `f` with the sampler of `job`'s model and solver.
pub fn with_sampler<J: Job, T>(job: &J, f: impl FnOnce(&dyn Sampler) -> Result<T>) -> Result<T> {
    job.with_sampler(f)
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

/// What a finished run hands back.
pub struct Outcome {
    pub tables: Tables,
    pub stop: Stop,
    /// The final accumulators (what a checkpoint of the finished run holds).
    pub acc: RunAcc,
}

pub(super) fn pool(threads: usize) -> Result<rayon::ThreadPool> {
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

/// Run a job with its target (if any), resuming and checkpointing as
/// `drive` says.
pub fn run_plan<J: Job>(
    job: &J,
    threads: usize,
    control: &Control,
    drive: Drive,
) -> Result<Outcome> {
    job.check_runnable()?;
    if let Some(spec) = job.mlmc()? {
        if drive.resume.is_some() || drive.on_wave.is_some() {
            return Err(super::mlmc::single_machine("checkpoints and resumes"));
        }
        return super::mlmc::run(job, &spec, threads, control);
    }
    if let Some((fine, coarse)) = job.richardson_pair() {
        if drive.resume.is_some() || drive.on_wave.is_some() {
            return Err(single_run("checkpoints and resumes"));
        }
        let f = run_plan(&fine, threads, control, Drive::default())?;
        let c = run_plan(&coarse, threads, control, Drive::default())?;
        return Ok(Outcome {
            tables: extrapolate(f.tables, &c.tables),
            ..f
        });
    }
    let target = job.target()?;
    if let Some(acc) = &drive.resume {
        check_resumable(&job.layout()?, acc)?;
    }
    pool(threads)?.install(|| {
        job.with_sampler(|s| {
            let acc = drive_sampler(s, control, drive, target.as_ref())?;
            let all = acc.view();
            let stop = stop_report(s.layout(), &all, target.as_ref());
            let tables = job.finish_tables(tables(s.layout(), &all));
            drop(all);
            Ok(Outcome { tables, stop, acc })
        })
    })
}

/// A checkpoint continues a run of `layout` only if it has no more paths
/// than the run, ends on a leaf boundary (or a kept tail), and came from the
/// same pilot.
fn check_resumable(layout: &Layout, acc: &RunAcc) -> Result<()> {
    acc.check_layout(layout)?;
    let paths = layout.paths;
    let aligned = acc.paths - acc.tail.as_ref().map_or(0, |t| t.count);
    if aligned % LEAF != 0 && acc.paths < paths {
        return Err(Error::invalid(
            "ensemble.paths",
            paths,
            format!(
                "the checkpoint ends at path {} inside a leaf of {LEAF}; it cannot be extended",
                acc.paths
            ),
        ));
    }
    if acc.paths > paths {
        return Err(Error::invalid(
            "ensemble.paths",
            paths,
            format!(
                "the checkpoint already holds {} paths; ask for at least that many",
                acc.paths
            ),
        ));
    }
    if acc.setup.pilot != LEAF.min(paths) {
        return Err(Error::invalid(
            "ensemble.paths",
            paths,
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
    let mut pending = Pending::new(layout, count);
    let mut leaf_start = first;
    while leaf_start < first + count {
        if control.cancel.load(Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        let leaf_len = LEAF.min(first + count - leaf_start);
        let mut rec = Recorder::new(layout, control, &mut acc, &mut pending);
        s.simulate(leaf_start, leaf_len, &mut rec)?;
        rec.finish();
        let moments = std::mem::take(&mut rec.moments);
        acc.leaves.push(moments);
        pending.leaf_done(leaf_len, setup, &mut acc);
        acc.count += leaf_len;
        control.done.fetch_add(leaf_len, Ordering::Relaxed);
        leaf_start += leaf_len;
    }
    pending.flush(setup, &mut acc);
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
    let threads = rayon::current_num_threads();
    let wave = wave_chunks(threads) as u64;
    // The quantile references and atoms and the pilot histogram ranges come
    // from the first leaf of paths, which depends on nothing but the plan.
    // Its time gives the cost of a path (thread-seconds), for the chunk size.
    let mut path_seconds = None;
    let mut acc = match drive.resume.take() {
        Some(mut acc) => {
            // A partial last leaf is simulated anew as part of a full one.
            if acc.paths < layout.paths {
                acc.drop_tail();
            }
            acc
        }
        None => {
            let clock = Instant::now();
            let setup = cell_setup(s, control)?;
            let pieces = pilot_pieces(setup.pilot, threads).len() as f64;
            path_seconds = Some(clock.elapsed().as_secs_f64() * pieces / setup.pilot as f64);
            RunAcc::new(layout, setup)
        }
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
        // Each wave's merge (in path order, on this thread) runs while the
        // pool simulates the next: merged between waves, it left the other
        // cores idle. A wave is planned as it was without the overlap (from
        // the first path not yet handed out), so the chunks are the same.
        let setup = acc.setup.clone();
        let mut next = acc.paths;
        let mut merging: Vec<Result<ChunkAcc>> = Vec::new();
        loop {
            let ranges = if next < end {
                let chunk = work_chunk(layout.chunk, end - next, threads, path_seconds);
                wave_ranges(next, end, chunk, wave)
            } else {
                Vec::new()
            };
            next = ranges.last().map_or(next, |&(f, n)| f + n);
            let mut wave_out = Vec::new();
            let merged = rayon::scope(|sc| {
                if !ranges.is_empty() {
                    let (out, setup) = (&mut wave_out, &setup);
                    sc.spawn(move |_| {
                        *out = ranges
                            .into_par_iter()
                            .map(|(f, n)| simulate_chunk(s, f, n, control, setup))
                            .collect();
                    });
                }
                absorb_wave(&mut acc, std::mem::take(&mut merging), &mut drive)
            });
            merged?;
            if wave_out.is_empty() {
                break;
            }
            merging = wave_out;
        }
    }
    Ok(acc)
}

/// A wave's chunks into the run, in path order, then the hook; none: nothing.
fn absorb_wave(acc: &mut RunAcc, wave: Vec<Result<ChunkAcc>>, drive: &mut Drive) -> Result<()> {
    if wave.is_empty() {
        return Ok(());
    }
    for r in wave {
        acc.absorb(r?)?;
    }
    match drive.on_wave.as_mut() {
        Some(hook) => hook(acc),
        None => Ok(()),
    }
}

/// Work items per thread when the paths left allow it: several, so that a
/// thread that drew cheap paths (early collapses) takes another item instead
/// of idling while the last one runs.
const ITEMS_PER_THREAD: u64 = 4;

/// The least work per item (thread-seconds): below it the item's
/// accumulators and merge cost more than the finer balance gains.
const MIN_ITEM_SECONDS: f64 = 2e-3;

/// Paths per work item for `paths` paths left on `threads` threads, each
/// path costing `path_seconds` (unknown on a resumed run): enough items for
/// every thread to have several, no item cheaper than `MIN_ITEM_SECONDS`,
/// none over `cap` (the scene's chunk: it bounds the memory in flight). A
/// whole number of leaves. Tables do not depend on it: it changes only who
/// computes a leaf.
pub(super) fn work_chunk(cap: u64, paths: u64, threads: usize, path_seconds: Option<f64>) -> u64 {
    let balance = paths.div_ceil(ITEMS_PER_THREAD * threads.max(1) as u64);
    // A NaN or zero cost saturates the cast to 0 or u64::MAX, both clamped.
    let least = path_seconds.map_or(0, |s| (MIN_ITEM_SECONDS / s).ceil() as u64);
    let chunk = balance.max(least).min(cap).div_ceil(LEAF) * LEAF;
    chunk.clamp(LEAF, cap.max(LEAF))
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

/// Per-cell setup from a pilot pass over the first leaf: for quantiles the
/// median as reference, repeated values and the sampler's known atoms as
/// atoms; for histograms the scene's range, or the pilot's widened by a
/// quarter a side.
pub(super) fn cell_setup<S: Sampler + ?Sized>(s: &S, control: &Control) -> Result<CellSetup> {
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
    // The pilot leaf in one piece per thread, so that no core idles on it;
    // its values are sorted (references, atoms) or bounded (ranges), so
    // their order does not matter.
    let parts: Vec<Result<ChunkAcc>> = pilot_pieces(n, rayon::current_num_threads())
        .into_par_iter()
        .map(|(f, c)| simulate_chunk(&pilot, f, c, control, &blank))
        .collect();
    control.done.store(0, Ordering::Relaxed);
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); cells];
    let nv = layout.vars.len();
    for part in parts {
        for &(_, k, vi, x) in &part?.samples {
            values[k as usize * nv + vi as usize].push(x);
        }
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

/// The pilot's `n` paths as up to `threads` ranges of whole lane groups (8
/// paths, the SIMD samplers' group).
fn pilot_pieces(n: u64, threads: usize) -> Vec<(u64, u64)> {
    let size = n.div_ceil(threads.max(1) as u64).div_ceil(8) * 8;
    (0..n)
        .step_by(size.max(1) as usize)
        .map(|f| (f, size.min(n - f)))
        .collect()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_runs_give_every_thread_several_items() {
        // hmx-hotspot at 256 paths on 2 threads: 4 items of one leaf, not 1.
        assert_eq!(work_chunk(256, 256, 2, Some(0.01)), 64);
        // 1000 paths on 2 threads: 8 items of 128 (rounded to leaves).
        assert_eq!(work_chunk(256, 1000, 2, None), 128);
        // Large runs stay at the scene's cap.
        assert_eq!(work_chunk(256, 1_000_000, 2, Some(1e-3)), 256);
        assert_eq!(work_chunk(1024, 1_000_000, 64, None), 1024);
        // Cheap paths: no item under ~2 ms of work.
        assert_eq!(work_chunk(256, 1000, 2, Some(1e-5)), 256);
        assert_eq!(work_chunk(256, 10, 2, Some(0.0)), 256);
        // Never under one leaf, always whole leaves.
        assert_eq!(work_chunk(64, 5, 8, Some(1.0)), 64);
        for paths in [1, 63, 65, 700, 5000] {
            for threads in [1, 2, 3, 16] {
                let c = work_chunk(320, paths, threads, Some(1e-4));
                assert!(
                    c % LEAF == 0 && (LEAF..=320).contains(&c),
                    "{paths} {threads}: {c}"
                );
            }
        }
    }

    #[test]
    fn pilot_pieces_cover_the_leaf_in_lane_groups() {
        for (n, threads) in [(64, 2), (64, 3), (64, 1), (5, 2), (64, 64), (17, 4)] {
            let p = pilot_pieces(n, threads);
            assert!(p.len() <= threads);
            assert_eq!(p[0].0, 0);
            for w in p.windows(2) {
                assert_eq!(w[0].0 + w[0].1, w[1].0);
                assert_eq!(w[0].1 % 8, 0);
            }
            let last = p.last().unwrap();
            assert_eq!(last.0 + last.1, n);
        }
    }
}
