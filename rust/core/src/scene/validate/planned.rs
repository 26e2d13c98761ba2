//! The scene checks that need a planned quantity (the step grid, the chosen
//! variant). The plan calls them as it computes those quantities, so that
//! `Scene::check` reports them with the other value checks.

use crate::error::{Error, Result};
use crate::scene::plan::{Grid, Variant};
use crate::scene::schema::{BrownianKind, Method, Scene};

/// A tree Brownian path stores a bridge per grid segment, so it bounds them.
pub fn tree_segments(scene: &Scene, segments: usize) -> Result<()> {
    if scene.solver.brownian == BrownianKind::Tree
        && segments as u64 > crate::brownian::tree::MAX_SEGMENTS
    {
        return Err(Error::invalid(
            "solver.brownian",
            "tree",
            format!(
                "the grid has {segments} segments (output times and loading breakpoints); a tree \
                 path supports {}",
                crate::brownian::tree::MAX_SEGMENTS
            ),
        ));
    }
    Ok(())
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
    if s.richardson && scene.ensemble.target_sem.is_some() {
        return Err(Error::invalid(
            "solver.richardson",
            "true",
            "makes two runs (dt and dt/2); ensemble.target_sem stops one: drop one of them",
        ));
    }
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
    if s.brownian == BrownianKind::Stream {
        if let Some(g) = grid
            .segments
            .iter()
            .find(|g| g.steps >= crate::brownian::tree::MAX_REFINED_STEPS)
        {
            return Err(Error::invalid(
                "solver.dt_max",
                crate::scene::validate::num(s.base_dt()),
                format!(
                    "gives {} base steps between two output times; adaptive steps on the stream \
                     path allow {}",
                    g.steps,
                    crate::brownian::tree::MAX_REFINED_STEPS
                ),
            ));
        }
    }
    let max_level = crate::scene::plan::adaptive::max_level(s);
    // A tree's refined nodes must stay inside their segment's block of words.
    let deepest = grid.segments.iter().map(|g| g.steps.trailing_zeros()).max();
    if s.brownian == BrownianKind::Tree
        && deepest.is_some_and(|d| d + max_level > crate::brownian::tree::MAX_DEPTH)
    {
        return Err(Error::invalid(
            "solver.dt_min",
            crate::scene::validate::num(s.smallest_dt()),
            format!(
                "refines a tree of 2^{} steps per segment {max_level} more times; a tree path \
                 holds 2^{} levels: raise dt_min or dt_max",
                deepest.unwrap_or(0),
                crate::brownian::tree::MAX_DEPTH
            ),
        ));
    }
    Ok(())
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
    if adaptive {
        return Err(Error::invalid(
            "solver.adaptive",
            "true",
            "estimator = \"mlmc\" couples fixed steps dt0 / 2^l on one Brownian path; set \
             solver.adaptive = false (and give solver.dt or ensemble.level0_dt)",
        ));
    }
    if scene.solver.richardson {
        return Err(Error::invalid(
            "solver.richardson",
            "true",
            "estimator = \"mlmc\" removes the bias level by level; set richardson = false",
        ));
    }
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
