//! The step grid a run follows: segments of equal steps between knots, with
//! a knot at every output time and loading breakpoint (the scene's plan
//! builds it).

use crate::models::loading::Linear;

/// A run of equal steps between two knots of the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub t0: f64,
    pub steps: u64,
    pub h: f64,
    pub sqrt_h: f64,
    pub load: Linear,
    /// Output index recorded at the end of the segment.
    pub record: Option<usize>,
}

impl Segment {
    /// [t0, t1] (s) in `steps` equal steps.
    pub fn new(t0: f64, t1: f64, steps: u64, load: Linear, record: Option<usize>) -> Segment {
        let h = (t1 - t0) / steps as f64;
        Segment {
            t0,
            steps,
            h,
            sqrt_h: h.sqrt(),
            load,
            record,
        }
    }

    /// Twice the steps at half the step (the fine run of a Richardson pair).
    pub fn halve(&mut self) {
        self.steps *= 2;
        self.h *= 0.5;
        self.sqrt_h = self.h.sqrt();
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub segments: Vec<Segment>,
    /// Output times (s).
    pub times: Vec<f64>,
    /// Applied pressure at each output time (Pa), from the piece just before it.
    pub pressure: Vec<f64>,
    /// Whether output 0 is t = 0 (recorded before the first step).
    pub record_initial: bool,
    pub total_steps: u64,
}

impl Grid {
    /// (lowest P, largest |P|) (Pa) over the segments' ends: P(t) is
    /// linear within a segment, so these bound it.
    pub fn load_range(&self) -> (f64, f64) {
        self.segments
            .iter()
            .flat_map(|s| [s.load.at(s.t0), s.load.at(s.t0 + s.h * s.steps as f64)])
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), p| {
                (lo.min(p), hi.max(p.abs()))
            })
    }
}
