//! Weak Richardson extrapolation: the two plans it runs.

use super::Plan;

impl Plan {
    /// The two runs of a Richardson plan: (fine at dt/2, coarse at dt on
    /// the fine run's increments).
    pub fn richardson_pair(&self) -> (Plan, Plan) {
        let mut fine = self.clone();
        fine.richardson = false;
        fine.grid.segments.iter_mut().for_each(|s| s.halve());
        fine.grid.total_steps *= 2;
        let mut coarse = self.clone();
        coarse.richardson = false;
        coarse.substeps = 2;
        (fine, coarse)
    }
}
