//! The expected step count of an adaptive thermal plan, for `check`: one
//! noise-free path at the scene's own step control. The noise adds
//! refinements where it speeds the wall, so this is a floor per path.

use super::Plan;
use super::quiet::{means, quiet};
use crate::ensemble::monitor::Control;
use crate::error::Result;
use crate::scene::schema::Var;

/// Base steps beyond which `check` skips the estimate (it would cost a
/// path's run time).
const MOST_BASE_STEPS: u64 = 200_000;

impl Plan {
    /// Accepted steps per path of an adaptive thermal plan's noise-free path
    /// (None for other plans, or one too long to estimate).
    pub fn expected_steps(&self) -> Option<f64> {
        noise_free_steps(self).ok().flatten()
    }
}

fn noise_free_steps(plan: &Plan) -> Result<Option<f64>> {
    if plan.adaptive.is_none()
        || plan.thermal_material.is_none()
        || plan.noise_free()
        || plan.grid.total_steps > MOST_BASE_STEPS
    {
        return Ok(None);
    }
    let quiet = Plan::compile(quiet(&plan.scene, vec![Var::Steps]))?;
    let t = crate::ensemble::run(&quiet, 1, &Control::default())?;
    Ok(means(&t.moments, "steps").last().copied())
}
