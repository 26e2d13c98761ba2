//! The samples of a round: a level's paths [n_l, n_l + dn) as whole blocks,
//! computed here on the rayon pool or as batches elsewhere (Dask tasks),
//! and added to the level's sums block by block in path order, so the sums
//! are the same whoever computed which block.

use super::super::job::Job;
use super::super::monitor::Control;
use super::driver::State;
use super::level::{BLOCK, Coupled, LevelSums};
use super::level_seed;
use crate::error::{Error, Result};
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// Blocks simulated between two ordered merges: bounds memory in flight.
const WAVE: u64 = 256;

/// A level's fine plan and its coarse partner (none at level 0), with the
/// steps per sample of both.
pub(super) fn level_jobs<J: Job>(job: &J, seed: u64, l: u32) -> Result<(J, Option<J>, f64)> {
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

/// The sums of level l's blocks of paths [first, first + count) (whole
/// blocks from a block boundary), one per block, in path order. The
/// control's `done` counts model path-steps.
pub fn blocks<J: Job>(
    job: &J,
    l: u32,
    shift: &[f64],
    first: u64,
    count: u64,
    control: &Control,
) -> Result<Vec<LevelSums>> {
    let mut out = Vec::new();
    each_wave(job, l, shift, first, count, control, &mut |part| {
        out.extend(part);
        Ok(())
    })?;
    Ok(out)
}

/// `blocks` of batch `b` on a pool of `threads` threads (0: all cores).
pub fn run_batch<J: Job>(
    job: &J,
    b: &Batch,
    shift: &[f64],
    threads: usize,
    control: &Control,
) -> Result<Vec<LevelSums>> {
    super::super::runner::pool(threads)?
        .install(|| blocks(job, b.level, shift, b.first, b.count, control))
}

/// Run level l's blocks of [first, first + count) wave by wave, handing
/// each wave's sums (in block order) to `sink`.
fn each_wave<J: Job>(
    job: &J,
    l: u32,
    shift: &[f64],
    first: u64,
    count: u64,
    control: &Control,
    sink: &mut dyn FnMut(Vec<LevelSums>) -> Result<()>,
) -> Result<()> {
    if first % BLOCK != 0 || count % BLOCK != 0 {
        return Err(Error::invalid(
            "mlmc batch",
            format!("paths [{first}, {})", first + count),
            format!("a level's batch is whole blocks of {BLOCK} paths from a block boundary"),
        ));
    }
    let seed = job.layout()?.seed;
    let (fine, coarse, cost) = level_jobs(job, seed, l)?;
    let steps = (BLOCK as f64 * cost) as u64;
    let run = |f: &dyn super::super::Sampler,
               c: Option<&dyn super::super::Sampler>,
               sink: &mut dyn FnMut(Vec<LevelSums>) -> Result<()>| {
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
                .map(|b| {
                    let s = pair.block(first + b * BLOCK, BLOCK, control)?;
                    control.done.fetch_add(steps, Ordering::Relaxed);
                    Ok(s)
                })
                .collect::<Result<_>>()?;
            sink(part)?;
            b0 = b1;
        }
        Ok(())
    };
    fine.with_sampler(|f| match &coarse {
        None => run(f, None, sink),
        Some(c) => c.with_sampler(|c| run(f, Some(c), sink)),
    })
}

/// Samples [n, n + count) of level l (whole blocks) added to `sums`.
pub(super) fn sample<J: Job>(
    job: &J,
    l: u32,
    shift: &[f64],
    sums: &mut LevelSums,
    count: u64,
    control: &Control,
) -> Result<()> {
    let from = sums.n;
    each_wave(job, l, shift, from, count, control, &mut |part| {
        // In block order: the sums do not depend on who computed them.
        for p in &part {
            sums.add(p);
        }
        Ok(())
    })
}

/// One batch of a round: level l's paths [first, first + count).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Batch {
    pub level: u32,
    pub first: u64,
    pub count: u64,
}

/// The round's todo as batches of about `size` model path-steps each
/// (whole blocks; at least one block), level by level in path order.
pub fn batches(st: &State, size: f64) -> Vec<Batch> {
    let mut out = Vec::new();
    for (l, &dn) in st.todo.iter().enumerate() {
        let cost = st.levels.cost[l];
        let per = ((size / (cost * BLOCK as f64)).floor() as u64).max(1) * BLOCK;
        let mut first = st.levels.sums[l].n;
        let end = first + dn;
        while first < end {
            let count = per.min(end - first);
            out.push(Batch {
                level: l as u32,
                first,
                count,
            });
            first += count;
        }
    }
    out
}

/// Add a batch's block sums (from `blocks`) to the state: it must be the
/// level's next paths, within its todo.
pub fn absorb(st: &mut State, b: &Batch, sums: &[LevelSums]) -> Result<()> {
    let l = b.level as usize;
    let bad = |why: String| {
        Error::invalid(
            "mlmc batch",
            format!(
                "level {} paths [{}, {})",
                b.level,
                b.first,
                b.first + b.count
            ),
            why,
        )
    };
    let (Some(todo), Some(have)) = (st.todo.get(l).copied(), st.levels.sums.get(l)) else {
        return Err(bad(format!("the run has {} levels", st.todo.len())));
    };
    if b.first != have.n || b.count > todo {
        return Err(bad(format!(
            "the level's next paths are [{}, {})",
            have.n,
            have.n + todo
        )));
    }
    let ncell = have.s.len();
    let whole = sums.iter().all(|s| s.n == BLOCK && s.s.len() == ncell);
    if !whole || sums.len() as u64 * BLOCK != b.count {
        return Err(bad(format!(
            "{} block sums given, {} blocks of {BLOCK} paths and {ncell} cells expected",
            sums.len(),
            b.count / BLOCK
        )));
    }
    for s in sums {
        st.levels.sums[l].add(s);
    }
    st.todo[l] -= b.count;
    Ok(())
}
