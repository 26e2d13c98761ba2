//! The step control of an adaptive scene, checked against the variant and
//! the method.

use super::variant::Choice;
use super::{Grid, Variant};
use crate::error::{Error, Result};
use crate::scene::schema::{BrownianKind, Method, Scene};
use crate::solvers::adaptive::Tolerance;

/// The step control of an adaptive scene, checked against the variant and
/// the method.
pub(super) fn adaptive_tolerance(
    scene: &Scene,
    c: &Choice,
    grid: &Grid,
    a0: f64,
) -> Result<Option<Tolerance>> {
    let s = &scene.solver;
    if s.richardson && scene.ensemble.target_sem.is_some() {
        return Err(Error::invalid(
            "solver.richardson",
            "true",
            "makes two runs (dt and dt/2); ensemble.target_sem stops one: drop one of them",
        ));
    }
    if !s.adaptive {
        return Ok(None);
    }
    if c.variant == Variant::QuasiStatic {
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
    let base = s.base_dt();
    let max_level = ((base / s.smallest_dt()).log2().ceil().max(0.0) as u32)
        .min(crate::brownian::tree::MAX_REFINE);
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
    let rtol = s.rtol.unwrap_or(1e-3);
    Ok(Some(Tolerance {
        rtol,
        atol: s.atol.unwrap_or(1e-3 * rtol * a0),
        tau: base,
        max_level,
        locate_level: max_level,
    }))
}
