//! The scene checks that need a planned quantity (the step grid, the chosen
//! variant). The plan calls them as it computes those quantities, so that
//! `Scene::check` reports them with the other value checks.

use crate::error::{Error, Result};
use crate::scene::plan::{Grid, Variant};
use crate::scene::schema::{Method, Scene};

/// A tree Brownian path stores a bridge per grid segment, so it bounds them.
pub fn tree_segments(scene: &Scene, segments: usize) -> Result<()> {
    scene.solver.check_segments(segments)
}

/// Platen's order-1.5 scheme needs the second-order (a, v) form, which the
/// per-path variants do not have (`admitted`: the plan's model admits the
/// scene's method).
pub fn platen_variant(variant: Variant, admitted: bool) -> Result<()> {
    if !admitted {
        return Err(Error::invalid(
            "solver.method",
            "platen15",
            format!(
                "runs the isothermal (a, v) variants; the {} variant takes euler, heun or \
                 implicit",
                serde_json::to_value(variant)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default()
            ),
        ));
    }
    Ok(())
}

/// An adaptive (or Richardson) scene against the variant, the method and
/// the Brownian path's limits on the grid.
pub fn adaptive(scene: &Scene, variant: Variant, grid: &Grid) -> Result<()> {
    let s = &scene.solver;
    s.check_target(scene.ensemble.target_sem.is_some())?;
    if !s.adaptive {
        return Ok(());
    }
    if variant == Variant::QuasiStatic {
        return Err(Error::invalid(
            "solver.adaptive",
            "true",
            "the quasi-static variant takes fixed Euler-Maruyama steps (its Ito drift has no \
             embedded pair here); set inertia = true or adaptive = false",
        ));
    }
    if !matches!(s.method, Method::Heun | Method::Platen15) {
        return Err(Error::invalid(
            "solver.method",
            format!("{:?}", s.method).to_lowercase(),
            "adaptive steps need an embedded error estimate: method = \"heun\" or \"platen15\" \
             (or \"auto\")",
        ));
    }
    s.check_refinement(grid.segments.iter().map(|g| g.steps))
}
