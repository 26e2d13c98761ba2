//! Weak Richardson extrapolation: the two plans it runs.

use super::Plan;

impl Plan {
    /// The two runs of a Richardson plan: (fine at dt/2, coarse at dt on
    /// the fine run's increments).
    pub fn richardson_pair(&self) -> (Plan, Plan) {
        let mut fine = self.clone();
        fine.richardson = false;
        for s in &mut fine.grid.segments {
            s.steps *= 2;
            s.h *= 0.5;
            s.sqrt_h = s.h.sqrt();
        }
        fine.grid.total_steps *= 2;
        let mut coarse = self.clone();
        coarse.richardson = false;
        coarse.substeps = 2;
        (fine, coarse)
    }
}
