//! The expected step count of an adaptive thermal plan, for `check`: one
//! noise-free path at the scene's own step control. The noise adds
//! refinements where it speeds the wall, so this is a floor per path.

use super::Plan;
use crate::ensemble::monitor::Control;
use crate::ensemble::table::ColumnData;
use crate::error::Result;
use crate::scene::schema::{NoiseSpec, Var};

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
    let mut s = plan.scene.clone();
    s.noise = NoiseSpec::default();
    s.ensemble = Default::default();
    s.ensemble.paths = 1;
    let o = &mut s.output;
    o.variables = vec![Var::Steps];
    o.quantiles.clear();
    o.histogram_bins = 0;
    o.histogram_range.clear();
    o.profiles = false;
    o.sample_paths = 0;
    let quiet = Plan::compile(s)?;
    let t = crate::ensemble::run(&quiet, 1, &Control::default())?;
    let (Some(ColumnData::Str(v)), Some(ColumnData::F64(m))) =
        (t.moments.column("variable"), t.moments.column("mean"))
    else {
        return Ok(None);
    };
    Ok(v.iter()
        .zip(m)
        .rfind(|(name, _)| name.as_str() == "steps")
        .map(|(_, &x)| x))
}
