//! The step control of an adaptive scene (checked against the variant and
//! the method by `validate::planned::adaptive`).

use super::Grid;
use super::variant::Choice;
use crate::error::Result;
use crate::scene::schema::Scene;
use crate::solvers::adaptive::Tolerance;

/// The step control of an adaptive scene, after its checks.
pub(super) fn adaptive_tolerance(
    scene: &Scene,
    c: &Choice,
    grid: &Grid,
    a0: f64,
) -> Result<Option<Tolerance>> {
    crate::scene::validate::planned::adaptive(scene, c.variant, grid)?;
    let s = &scene.solver;
    if !s.adaptive {
        return Ok(None);
    }
    let base = s.base_dt();
    let max_level = s.max_level();
    let rtol = s.rtol.unwrap_or(1e-3);
    Ok(Some(Tolerance {
        rtol,
        atol: s.atol.unwrap_or(1e-3 * rtol * a0),
        tau: base,
        max_level,
        locate_level: max_level,
    }))
}
