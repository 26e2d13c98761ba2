//! What the ensemble needs from a model: the layout of its outputs and a way
//! to simulate a leaf of paths into a `Recorder`. The runner does the rest
//! (pilot leaf, chunks, threads, ordered merges, tables), the same for every
//! model.

use super::LEAF;
use super::accum::{CellSetup, ChunkAcc, Sample};
use super::monitor::Control;
use crate::error::{Error, Result};
use crate::stats::Moments;
use crate::stats::moments::GANG;
use std::sync::atomic::Ordering;

/// The shape of a run's output.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Output times (s), ascending.
    pub times: Vec<f64>,
    /// Output variables: the `variable` column of the tables.
    pub vars: Vec<String>,
    /// Events timed per path: the `event` column of the events table.
    pub events: Vec<String>,
    pub quantiles: Vec<f64>,
    /// Relative accuracy of the quantile sketches.
    pub quantile_accuracy: f64,
    /// The first `sample_paths` paths are kept whole in the paths table.
    pub sample_paths: u64,
    /// Bins per histogram; 0: no histograms.
    pub histogram_bins: u32,
    /// Per variable: a fixed histogram range, or None for the pilot's.
    pub histogram_range: Vec<Option<(f64, f64)>>,
    pub paths: u64,
    /// The most paths per parallel work item, a multiple of `LEAF` (the
    /// runner splits small runs finer: `runner::work_chunk`).
    pub chunk: u64,
    pub seed: u64,
}

impl Layout {
    pub fn value_cells(&self) -> usize {
        self.times.len() * self.vars.len()
    }

    /// Value cells, then one hitting-time cell per (event, output interval).
    pub fn cells(&self) -> usize {
        self.value_cells() + self.events.len() * self.times.len()
    }

    /// The output interval a hitting time t (s) falls in: the first k with
    /// t <= times[k]; None past the last output.
    pub fn interval(&self, t: f64) -> Option<usize> {
        let k = self.times.partition_point(|&tk| tk < t);
        (k < self.times.len()).then_some(k)
    }
}

pub trait Sampler: Sync {
    fn layout(&self) -> &Layout;

    /// Values known in advance to recur exactly at output k of variable
    /// `var` (quantile atoms), e.g. the frozen state of a collapsed pore.
    fn atoms(&self, _k: usize, _var: usize) -> Vec<f64> {
        Vec::new()
    }

    /// Simulate paths [first, first + count), count <= `LEAF`. Per (output,
    /// variable) cell, values must arrive in increasing path order.
    fn simulate(&self, first: u64, count: u64, rec: &mut Recorder<'_>) -> Result<()>;
}

/// Where a sampler writes one leaf of paths.
pub struct Recorder<'a> {
    layout: &'a Layout,
    control: &'a Control,
    pub(super) moments: Vec<Moments>,
    sink: Sink<'a>,
    /// Hitting times held back until `flush_events`, for a sampler whose
    /// paths reach their events out of path order (paths in lanes).
    deferred: Option<Vec<(u64, usize, f64)>>,
}

/// A leaf's values go into the run's accumulators, or are kept path by path
/// (MLMC pairs each path's values across two step sizes).
enum Sink<'a> {
    Acc {
        acc: &'a mut ChunkAcc,
        pending: &'a mut Pending,
    },
    Capture(&'a mut Capture),
}

/// Every value and first hitting time of the paths of one leaf.
#[derive(Debug, Clone)]
pub struct Capture {
    first: u64,
    /// Path i's value cell c at `i * value_cells + c`; NaN where none came.
    pub values: Vec<f64>,
    /// Path i's first time (s) at event e at `i * events + e`; NaN: never.
    pub hits: Vec<f64>,
}

impl Capture {
    /// Room for paths [first, first + count) of `layout`.
    pub fn new(layout: &Layout, first: u64, count: u64) -> Self {
        let n = count as usize;
        Capture {
            first,
            values: vec![f64::NAN; n * layout.value_cells()],
            hits: vec![f64::NAN; n * layout.events.len()],
        }
    }
}

/// A chunk's values per cell, in path order: each leaf's go into the leaf's
/// moments at its end ([`Recorder::finish`]), and a batch of leaves' into
/// the cells' quantile sketches and histograms at once ([`Pending::flush`]).
/// A cell's sketch is about ten kilobytes of buckets, and the run's cells
/// together overflow the L2 cache: fed a leaf (64 values) at a time, nearly
/// every value missed it; fed a thousand, the cell's buckets are loaded
/// once. Sketch and histogram counts do not depend on the order or grouping
/// of their values, so the tables keep their bits.
pub(super) struct Pending {
    /// Cell c's n-th value at `c * stride + n`.
    values: Vec<f64>,
    /// Values a cell holds: `batch` paths, padded by a cache line so that
    /// one path's cells do not all fall in one L1 set.
    stride: usize,
    /// Paths between flushes, a whole number of leaves.
    batch: u64,
    /// Per cell: values held, and those of them in finished leaves.
    filled: Vec<u32>,
    finished: Vec<u32>,
    /// Paths of finished leaves since the last flush.
    paths: u64,
}

/// Most values a `Pending` holds (2 MiB per chunk in flight): the batch
/// shrinks for a run with many cells.
const PENDING_VALUES: u64 = 1 << 18;

impl Pending {
    /// Room for a chunk of `count` paths, or fewer when the layout has many
    /// cells (never under a leaf).
    pub(super) fn new(layout: &Layout, count: u64) -> Self {
        let cells = layout.value_cells();
        let fit = (PENDING_VALUES / cells.max(1) as u64) / LEAF * LEAF;
        let batch = fit.clamp(LEAF, count.div_ceil(LEAF).max(1) * LEAF);
        let stride = batch as usize + 8;
        Pending {
            values: vec![0.0; cells * stride],
            stride,
            batch,
            filled: vec![0; cells],
            finished: vec![0; cells],
            paths: 0,
        }
    }

    /// Room for `len` more values of `cell`, after those it holds.
    #[inline]
    fn append(&mut self, cell: usize, len: usize) -> &mut [f64] {
        let n = self.filled[cell] as usize;
        // The contract: each path gives a cell one value, so a batch of
        // paths never overflows its cells.
        assert!(
            (n + len) as u64 <= self.batch,
            "more values in a cell than paths in its batch"
        );
        self.filled[cell] += len as u32;
        &mut self.values[cell * self.stride + n..][..len]
    }

    /// A leaf of `paths` paths has ended; flush when the next could overflow.
    pub(super) fn leaf_done(&mut self, paths: u64, setup: &CellSetup, acc: &mut ChunkAcc) {
        self.paths += paths;
        if self.paths + LEAF > self.batch {
            self.flush(setup, acc);
        }
    }

    /// The finished leaves' values into the cells' sketches and histograms.
    /// Values of a leaf that was recorded but not finished never reach them.
    pub(super) fn flush(&mut self, setup: &CellSetup, acc: &mut ChunkAcc) {
        for (c, n) in self.finished.iter_mut().enumerate() {
            let held = &self.values[c * self.stride..][..*n as usize];
            acc.sketches[c].push_all(held, &setup.specs[c]);
            if let Some(h) = acc.hists.get_mut(c) {
                for &x in held {
                    h.push(x);
                }
            }
            *n = 0;
        }
        self.filled.fill(0);
        self.paths = 0;
    }

    /// Each cell's values of the leaf that ended into its moments, in path
    /// order as before, so the same bits: `GANG` cells whose counts agree at
    /// a time, in lanes (`Moments::push_gang`), so that their chains of
    /// dependent divisions overlap.
    fn push_moments(&mut self, moments: &mut [Moments]) {
        let cells = self.filled.len();
        fn leaf(p: &Pending, c: usize) -> &[f64] {
            let (from, to) = (p.finished[c] as usize, p.filled[c] as usize);
            &p.values[c * p.stride + from..c * p.stride + to]
        }
        let mut c = 0;
        while c < cells {
            let n = leaf(self, c).len();
            let agree = c + GANG <= cells && (c + 1..c + GANG).all(|d| leaf(self, d).len() == n);
            if agree {
                let ms: &mut [Moments; GANG] = (&mut moments[c..c + GANG]).try_into().unwrap();
                Moments::push_gang(ms, std::array::from_fn(|j| leaf(self, c + j)));
                c += GANG;
            } else {
                for &x in leaf(self, c) {
                    moments[c].push(x);
                }
                c += 1;
            }
        }
        self.finished.copy_from_slice(&self.filled);
    }
}

impl<'a> Recorder<'a> {
    pub(super) fn new(
        layout: &'a Layout,
        control: &'a Control,
        acc: &'a mut ChunkAcc,
        pending: &'a mut Pending,
    ) -> Self {
        Recorder {
            layout,
            control,
            moments: vec![Moments::default(); layout.cells()],
            deferred: None,
            sink: Sink::Acc { acc, pending },
        }
    }

    /// The leaf's end: its values into the leaf's moments (and, batch by
    /// batch, [`Pending::flush`] takes them into the sketches).
    pub(super) fn finish(&mut self) {
        if let Sink::Acc { pending, .. } = &mut self.sink {
            pending.push_moments(&mut self.moments);
        }
    }

    /// A recorder that keeps each path's values in `capture` (and nothing
    /// else: no moments, sketches or samples).
    pub fn capture(layout: &'a Layout, control: &'a Control, capture: &'a mut Capture) -> Self {
        Recorder {
            layout,
            control,
            moments: Vec::new(),
            sink: Sink::Capture(capture),
            deferred: None,
        }
    }

    pub fn layout(&self) -> &Layout {
        self.layout
    }

    /// Whether the run was cancelled: a sampler checks now and then and
    /// returns `Err(Error::Cancelled)`.
    pub fn cancelled(&self) -> bool {
        self.control.cancel.load(Ordering::Relaxed)
    }

    pub fn check_cancel(&self) -> Result<()> {
        if self.cancelled() {
            Err(Error::Cancelled)
        } else {
            Ok(())
        }
    }

    /// Value x of variable `var` at output k on `path`.
    #[inline]
    pub fn value(&mut self, path: u64, k: usize, var: usize, x: f64) {
        self.values(k, var, &[(path, x)]);
    }

    /// Values of variable `var` at output k, (path, x) in path order, with
    /// one look at the sink for all (a lane group's values of a cell).
    #[inline]
    pub fn values(&mut self, k: usize, var: usize, items: &[(u64, f64)]) {
        let cell = k * self.layout.vars.len() + var;
        match &mut self.sink {
            Sink::Capture(c) => {
                for &(path, x) in items {
                    let i = (path - c.first) as usize * self.layout.value_cells() + cell;
                    c.values[i] = x;
                }
            }
            Sink::Acc { acc, pending } => {
                for (t, &(_, x)) in pending.append(cell, items.len()).iter_mut().zip(items) {
                    *t = x;
                }
                let sampled = items.iter().take_while(|i| i.0 < self.layout.sample_paths);
                acc.samples.extend(
                    sampled.map(|&(path, x)| -> Sample { (path, k as u32, var as u16, x) }),
                );
            }
        }
    }

    /// Values of variable `var` at output k of the paths first, first + 1,
    /// ... in order: `values` without the path beside each value (the lane
    /// groups' common case, a plain copy).
    #[inline]
    pub fn values_from(&mut self, k: usize, var: usize, first: u64, xs: &[f64]) {
        let cell = k * self.layout.vars.len() + var;
        match &mut self.sink {
            Sink::Capture(c) => {
                let cells = self.layout.value_cells();
                let from = (first - c.first) as usize;
                for (i, &x) in xs.iter().enumerate() {
                    c.values[(from + i) * cells + cell] = x;
                }
            }
            Sink::Acc { acc, pending } => {
                pending.append(cell, xs.len()).copy_from_slice(xs);
                let sampled = (first..)
                    .zip(xs)
                    .take_while(|i| i.0 < self.layout.sample_paths);
                acc.samples.extend(
                    sampled.map(|(path, &x)| -> Sample { (path, k as u32, var as u16, x) }),
                );
            }
        }
    }

    /// Hold events back from now on until [`Recorder::flush_events`].
    pub fn defer_events(&mut self) {
        self.deferred.get_or_insert_with(Vec::new);
    }

    /// The held events, in path order (each path's in the order they came),
    /// as if every path had been simulated to its end before the next; then
    /// events go straight in again.
    pub fn flush_events(&mut self) {
        if let Some(mut held) = self.deferred.take() {
            held.sort_by_key(|e| e.0);
            for (path, event, t) in held {
                self.event(path, event, t);
            }
        }
    }

    /// Path `path` first reached event `event` at time t (s). Call once per
    /// path and event, in path order; hits after the last output are ignored.
    pub fn event(&mut self, path: u64, event: usize, t: f64) {
        if let Some(held) = &mut self.deferred {
            held.push((path, event, t));
            return;
        }
        if let Some(k) = self.layout.interval(t) {
            let acc = match &mut self.sink {
                Sink::Capture(c) => {
                    let i = (path - c.first) as usize * self.layout.events.len() + event;
                    c.hits[i] = t;
                    return;
                }
                Sink::Acc { acc, .. } => acc,
            };
            let slot = event * self.layout.times.len() + k;
            acc.hits[slot] += 1;
            self.moments[self.layout.value_cells() + slot].push(t);
            acc.hit_sketches[slot].push(t, &crate::stats::CellSpec::ZERO);
        }
    }
}
