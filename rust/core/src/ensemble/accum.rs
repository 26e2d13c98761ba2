//! Accumulators of a chunk and of the whole run, and their merge.

use crate::scene::plan::Plan;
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
/// sketch per cell, collapse counts per output time, sampled values.
pub struct ChunkAcc {
    pub leaves: Vec<Vec<Moments>>,
    pub sketches: Vec<CellQuantiles>,
    /// One per cell when the scene asks for histograms, else empty.
    pub hists: Vec<Histogram>,
    pub collapsed: Vec<u64>,
    pub samples: Vec<Sample>,
}

impl ChunkAcc {
    pub fn new(plan: &Plan, setup: &CellSetup) -> Self {
        let cells = plan.grid.times.len() * plan.vars.len();
        let bins = plan.scene.output.histogram_bins as usize;
        ChunkAcc {
            leaves: Vec::new(),
            sketches: vec![CellQuantiles::new(plan.quantile_accuracy); cells],
            hists: if bins == 0 {
                Vec::new()
            } else {
                setup
                    .ranges
                    .iter()
                    .map(|&(lo, hi)| Histogram::new(lo, hi, bins))
                    .collect()
            },
            collapsed: vec![0; plan.grid.times.len()],
            samples: Vec::new(),
        }
    }
}

/// The whole run's accumulators.
pub struct RunAcc {
    pub moments: Vec<Moments>,
    pub sketches: Vec<CellQuantiles>,
    pub hists: Vec<Histogram>,
    pub collapsed: Vec<u64>,
    pub samples: Vec<Sample>,
    pub paths: u64,
    pub setup: CellSetup,
}

impl RunAcc {
    pub fn new(plan: &Plan, setup: CellSetup) -> Self {
        let c = ChunkAcc::new(plan, &setup);
        RunAcc {
            setup,
            moments: vec![Moments::default(); c.sketches.len()],
            sketches: c.sketches,
            hists: c.hists,
            collapsed: c.collapsed,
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
        for (g, n) in self.collapsed.iter_mut().zip(&c.collapsed) {
            *g += n;
        }
        self.samples.extend(c.samples);
        self.paths += paths;
    }
}
