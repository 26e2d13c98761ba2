//! The scene checks that need a planned quantity (the step grid, the chosen
//! variant). The plan calls them as it computes those quantities, so that
//! `Scene::check` reports them with the other value checks.

use crate::brownian::BrownianKind;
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

/// MLMC levels refine fixed steps on one Brownian path: no adaptive steps,
/// no Richardson pair, every path in every cell (collapsed paths frozen),
/// and a tree deep enough for the finest level (`steps`: the most steps of
/// a grid segment at level 0).
pub fn mlmc(scene: &Scene, adaptive: bool, steps: u64) -> Result<()> {
    use crate::sections::Estimator;
    let e = &scene.ensemble;
    if e.estimator != Estimator::Mlmc {
        return Ok(());
    }
    crate::sections::mlmc::fixed_steps(e, adaptive, scene.solver.richardson)?;
    if scene.output.collapsed == crate::scene::schema::Collapsed::Drop {
        return Err(Error::invalid(
            "output.collapsed",
            "drop",
            "estimator = \"mlmc\" needs every path in every cell (a mean over surviving paths \
             is a ratio of expectations, not a telescoping sum); use collapsed = \"freeze\"",
        ));
    }
    let levels = e
        .levels_max
        .unwrap_or(crate::sections::mlmc::DEFAULT_LEVELS_MAX);
    let depth = 64 - steps.max(1).leading_zeros() + levels;
    if scene.solver.brownian == BrownianKind::Tree && depth > crate::brownian::tree::MAX_DEPTH {
        return Err(Error::invalid(
            "ensemble.levels_max",
            levels,
            format!(
                "a tree path of a segment of {steps} steps refined {levels} times is {depth} \
                 levels deep, past the tree's {}; lower levels_max or use brownian = \"stream\"",
                crate::brownian::tree::MAX_DEPTH
            ),
        ));
    }
    Ok(())
}
