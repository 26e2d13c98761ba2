//! What the ensemble needs from a model: the layout of its outputs and a way
//! to simulate a leaf of paths into a `Recorder`. The runner does the rest
//! (pilot leaf, chunks, threads, ordered merges, tables), the same for every
//! model.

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
    setup: &'a CellSetup,
    control: &'a Control,
    pub(super) moments: Vec<Moments>,
    acc: &'a mut ChunkAcc,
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
            setup,
            control,
            moments: vec![Moments::default(); layout.cells()],
            acc,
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
        self.moments[cell].push(x);
        self.acc.sketches[cell].push(x, &self.setup.specs[cell]);
        if let Some(h) = self.acc.hists.get_mut(cell) {
            h.push(x);
        }
        if path < self.layout.sample_paths {
            let s: Sample = (path, k as u32, var as u16, x);
            self.acc.samples.push(s);
        }
    }

    /// Path `path` first reached event `event` at time t (s). Call once per
    /// path and event, in path order; hits after the last output are ignored.
    pub fn event(&mut self, _path: u64, event: usize, t: f64) {
        if let Some(k) = self.layout.interval(t) {
            let slot = event * self.layout.times.len() + k;
            self.acc.hits[slot] += 1;
            self.moments[self.layout.value_cells() + slot].push(t);
            self.acc.hit_sketches[slot].push(t, &crate::stats::CellSpec::ZERO);
        }
    }
}
