//! What the ensemble needs from a model: the layout of its outputs and a way
//! to simulate a leaf of paths into a `Recorder`. The runner does the rest
//! (pilot leaf, chunks, threads, ordered merges, tables), the same for every
//! model.

use super::LEAF;
use super::accum::{CellSetup, ChunkAcc, Sample};
use super::monitor::Control;
use crate::error::{Error, Result};
use crate::stats::Moments;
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
        setup: &'a CellSetup,
        acc: &'a mut ChunkAcc,
        pending: Pending,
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

/// A leaf's values per cell, in path order, for the cell's quantile sketch
/// and histogram. Fed cell by cell at the leaf's end ([`Recorder::finish`])
/// rather than value by value as they come (cell after cell for each lane
/// group), each cell's sketch stays in cache while it takes its values:
/// the scattered sketch updates were a fifth of an isothermal run. Sketch
/// and histogram counts do not depend on the order of their values, so the
/// tables keep their bits.
struct Pending {
    /// Cell c's n-th value at `c * LEAF + n`.
    values: Vec<f64>,
    filled: Vec<u32>,
}

/// Each value cell's leaf values into its moments at the leaf's end, in path
/// order as before, so the same bits: four cells whose counts agree at a time,
/// interleaved, so that their four chains of dependent divisions overlap
/// (value by value as they came, one cell's chain stalled the next).
fn push_moments(moments: &mut [Moments], pending: &Pending) {
    let leaf = LEAF as usize;
    let cells = pending.filled.len();
    let mut c = 0;
    while c < cells {
        let n = pending.filled[c] as usize;
        let agree = c + 4 <= cells && pending.filled[c..c + 4].iter().all(|&m| m as usize == n);
        if let (true, [m0, m1, m2, m3]) = (agree, &mut moments[c..(c + 4).min(cells)]) {
            let v = &pending.values[c * leaf..(c + 4) * leaf];
            for i in 0..n {
                m0.push(v[i]);
                m1.push(v[leaf + i]);
                m2.push(v[2 * leaf + i]);
                m3.push(v[3 * leaf + i]);
            }
            c += 4;
        } else {
            for &x in &pending.values[c * leaf..][..n] {
                moments[c].push(x);
            }
            c += 1;
        }
    }
}

impl<'a> Recorder<'a> {
    pub(super) fn new(
        layout: &'a Layout,
        setup: &'a CellSetup,
        control: &'a Control,
        acc: &'a mut ChunkAcc,
    ) -> Self {
        Recorder {
            layout,
            control,
            moments: vec![Moments::default(); layout.cells()],
            deferred: None,
            sink: Sink::Acc {
                setup,
                acc,
                pending: Pending {
                    values: vec![0.0; layout.value_cells() * LEAF as usize],
                    filled: vec![0; layout.value_cells()],
                },
            },
        }
    }

    /// The leaf's end: its values into the cells' sketches and histograms.
    /// A leaf's values that were recorded but not finished never reach them.
    pub(super) fn finish(&mut self) {
        if let Sink::Acc {
            setup,
            acc,
            pending,
        } = &mut self.sink
        {
            push_moments(&mut self.moments, pending);
            for (c, n) in pending.filled.iter_mut().enumerate() {
                let leaf = &pending.values[c * LEAF as usize..][..*n as usize];
                let (sketch, spec) = (&mut acc.sketches[c], &setup.specs[c]);
                for &x in leaf {
                    sketch.push(x, spec);
                }
                if let Some(h) = acc.hists.get_mut(c) {
                    for &x in leaf {
                        h.push(x);
                    }
                }
                *n = 0;
            }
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
        let cell = k * self.layout.vars.len() + var;
        let acc = match &mut self.sink {
            Sink::Capture(c) => {
                let i = (path - c.first) as usize * self.layout.value_cells() + cell;
                c.values[i] = x;
                return;
            }
            Sink::Acc { acc, pending, .. } => {
                let n = &mut pending.filled[cell];
                // The contract: a leaf has at most LEAF paths, and each path
                // gives a cell one value.
                assert!(u64::from(*n) < LEAF, "more than LEAF values in a cell");
                pending.values[cell * LEAF as usize + *n as usize] = x;
                *n += 1;
                acc
            }
        };
        if path < self.layout.sample_paths {
            let s: Sample = (path, k as u32, var as u16, x);
            acc.samples.push(s);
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
