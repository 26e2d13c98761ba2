//! The step grid: segments of equal steps between knots, with a knot at
//! every output time and loading breakpoint.

use crate::models::loading::PressureHistory;
use crate::scene::schema::Scene;

pub use crate::ensemble::grid::{Grid, Segment};

pub(super) fn grid(s: &Scene, history: &PressureHistory) -> Grid {
    let times = s.output.times.resolve(s.output.t_end);
    let t_end = s.output.t_end;
    let last_output = times[times.len() - 1];
    // Knots: outputs and loading breakpoints; nothing past the last output.
    let mut knots: Vec<(f64, Option<usize>)> = times
        .iter()
        .enumerate()
        .map(|(i, &t)| (t, Some(i)))
        .collect();
    for &b in history.breakpoints() {
        if b > 0.0 && b < last_output.min(t_end) && !times.contains(&b) {
            knots.push((b, None));
        }
    }
    knots.sort_by(|x, y| x.0.total_cmp(&y.0));
    let record_initial = times[0] == 0.0;
    let keys = &s.solver;
    let mut segments = Vec::new();
    let mut t = 0.0;
    for (tk, rec) in knots {
        if tk <= t {
            continue;
        }
        segments.push(keys.segment(t, tk, history.piece(0.5 * (t + tk)), rec));
        t = tk;
    }
    let mut pressure = vec![0.0; times.len()];
    if record_initial {
        pressure[0] = history.piece(0.0).at(0.0);
    }
    for seg in &segments {
        if let Some(k) = seg.record {
            pressure[k] = seg.load.at(seg.t0 + seg.h * seg.steps as f64);
        }
    }
    let total_steps = segments.iter().map(|g| g.steps).sum();
    Grid {
        segments,
        times,
        pressure,
        record_initial,
        total_steps,
    }
}
