//! The scene checks that need a planned quantity (the step grid, the chosen
//! variant). The plan calls them as it computes those quantities, so that
//! `Scene::check` reports them with the other value checks.

use crate::error::{Error, Result};
use crate::scene::plan::Variant;
use crate::scene::schema::{BrownianKind, Scene};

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
