//! Accumulators of a chunk and of the whole run, and their merge.

use super::sampler::Layout;
use crate::stats::{CellQuantiles, CellSpec, Histogram, Moments};

/// One sampled value: (path, output index, variable index, value).
pub type Sample = (u64, u32, u16, f64);

/// What every cell's accumulators are fixed to before the run (from the
/// scene and the pilot leaf): quantile reference and atoms, histogram range.
#[derive(Debug, Clone)]
pub struct CellSetup {
    pub specs: Vec<CellSpec>,
    pub ranges: Vec<(f64, f64)>,
}

/// Results of one chunk: moments per leaf (merged later in leaf order), one
/// sketch per cell, event hits per (event, output interval), sampled values.
pub struct ChunkAcc {
    /// Per leaf, `Layout::cells()` moments: values, then hitting times.
    pub leaves: Vec<Vec<Moments>>,
    pub sketches: Vec<CellQuantiles>,
    /// One per cell when the scene asks for histograms, else empty.
    pub hists: Vec<Histogram>,
    /// First hits of event e in output interval k, at e * times + k.
    pub hits: Vec<u64>,
    pub hit_sketches: Vec<CellQuantiles>,
    pub samples: Vec<Sample>,
}

impl ChunkAcc {
    pub fn new(layout: &Layout, setup: &CellSetup) -> Self {
        let slots = layout.events.len() * layout.times.len();
        let bins = layout.histogram_bins as usize;
        ChunkAcc {
            leaves: Vec::new(),
            sketches: vec![CellQuantiles::new(layout.quantile_accuracy); layout.value_cells()],
            hists: if bins == 0 {
                Vec::new()
            } else {
                setup
                    .ranges
                    .iter()
                    .map(|&(lo, hi)| Histogram::new(lo, hi, bins))
                    .collect()
            },
            hits: vec![0; slots],
            hit_sketches: vec![CellQuantiles::new(layout.quantile_accuracy); slots],
            samples: Vec::new(),
        }
    }
}

/// The whole run's accumulators.
pub struct RunAcc {
    pub moments: Vec<Moments>,
    pub sketches: Vec<CellQuantiles>,
    pub hists: Vec<Histogram>,
    pub hits: Vec<u64>,
    pub hit_sketches: Vec<CellQuantiles>,
    pub samples: Vec<Sample>,
    pub paths: u64,
    pub setup: CellSetup,
}

impl RunAcc {
    pub fn new(layout: &Layout, setup: CellSetup) -> Self {
        let c = ChunkAcc::new(layout, &setup);
        RunAcc {
            setup,
            moments: vec![Moments::default(); layout.cells()],
            sketches: c.sketches,
            hists: c.hists,
            hits: c.hits,
            hit_sketches: c.hit_sketches,
            samples: Vec::new(),
            paths: 0,
        }
    }

    /// Absorb chunks strictly in chunk order.
    pub fn absorb(&mut self, c: ChunkAcc, paths: u64) {
        for leaf in &c.leaves {
            for (g, m) in self.moments.iter_mut().zip(leaf) {
                g.merge(m);
            }
        }
        for (g, s) in self.sketches.iter_mut().zip(&c.sketches) {
            g.merge(s);
        }
        for (g, h) in self.hists.iter_mut().zip(&c.hists) {
            g.merge(h);
        }
        for (g, n) in self.hits.iter_mut().zip(&c.hits) {
            *g += n;
        }
        for (g, s) in self.hit_sketches.iter_mut().zip(&c.hit_sketches) {
            g.merge(s);
        }
        self.samples.extend(c.samples);
        self.paths += paths;
    }
}
