//! `[solver]` as both models write it: the scheme (`method`, of each
//! model's own kind), `dt` and the step-control keys (`brownian`,
//! `adaptive`, `rtol`, `atol`, `dt_min`, `dt_max`, `richardson`), parsed
//! once, and their values and limits on a planned grid checked once.

use super::check::{num, positive};
use super::de::{strict_bool, strict_opt_bool};
use crate::brownian::BrownianKind;
use crate::brownian::tree::{MAX_DEPTH, MAX_REFINE, MAX_REFINED_STEPS, MAX_SEGMENTS};
use crate::ensemble::grid::Segment;
use crate::error::{Error, Result};
use crate::models::loading::Linear;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// `[solver]` as written: every key optional (a model that needs `method`
/// or `dt` says so when it converts the spec). Absent keys stay out of the
/// canonical text, so a scene's fingerprint does not change with them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec<M> {
    #[serde(default = "none", skip_serializing_if = "Option::is_none")]
    pub method: Option<M>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    #[serde(default, skip_serializing_if = "BrownianKind::is_stream")]
    pub brownian: BrownianKind,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "strict_opt_bool"
    )]
    pub adaptive: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<f64>,
    #[serde(
        default,
        skip_serializing_if = "std::ops::Not::not",
        deserialize_with = "strict_bool"
    )]
    pub richardson: bool,
}

/// No method given (serde's plain `default` would ask M: Default).
fn none<M>() -> Option<M> {
    None
}

impl<M> Default for SolverSpec<M> {
    fn default() -> Self {
        SolverSpec {
            method: None,
            dt: None,
            brownian: BrownianKind::Stream,
            adaptive: None,
            rtol: None,
            atol: None,
            dt_min: None,
            dt_max: None,
            richardson: false,
        }
    }
}

/// The scheme names of a model's `[solver].method`.
pub trait MethodKey: Copy + std::fmt::Debug + PartialEq + Serialize + DeserializeOwned {
    /// The method of a scene that gives none (None: the key is required).
    const DEFAULT: Option<Self>;
    /// Whether `dt` may be left out (the plan then chooses it).
    const AUTO_DT: bool;
    /// The unit of `atol` in messages.
    const ATOL_UNIT: &'static str;
}

impl MethodKey for crate::solvers::Method {
    const DEFAULT: Option<Self> = Some(crate::solvers::Method::Auto);
    const AUTO_DT: bool = true;
    const ATOL_UNIT: &'static str = "m";
}

/// `[solver]` of a model whose methods are `M`: the scheme, its step and
/// the step-control keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    try_from = "SolverSpec<M>",
    into = "SolverSpec<M>",
    bound = "M: MethodKey"
)]
pub struct Solver<M: MethodKey> {
    pub method: M,
    /// Largest step (s); each interval between knots is split evenly. 0
    /// with `dt_given = false`: not given, the plan chooses it.
    pub dt: f64,
    /// Where the Wiener increments come from: "stream", or "tree" (halving
    /// dt refines the same Brownian path).
    pub brownian: BrownianKind,
    /// Per-path adaptive steps: each base step of dt_max is halved where
    /// the embedded error estimate exceeds the tolerance, on the same path.
    pub adaptive: bool,
    /// Relative tolerance of adaptive steps (default 1e-3).
    pub rtol: Option<f64>,
    /// Absolute tolerance (`M::ATOL_UNIT`; each model's default).
    pub atol: Option<f64>,
    /// Smallest adaptive step (s; default dt_max / 2^16).
    pub dt_min: Option<f64>,
    /// Base step of adaptive runs (s; default dt).
    pub dt_max: Option<f64>,
    /// Weak Richardson extrapolation (Talay and Tubaro 1990): the run is made
    /// at dt and at dt/2 on the same Brownian paths, and the moments table
    /// reports 2 m(dt/2) - m(dt) and sqrt(2 var(dt/2) - var(dt)).
    pub richardson: bool,
    /// Whether the scene gave `dt` (else the plan chooses it).
    pub dt_given: bool,
    /// Whether the scene gave `adaptive` (a pore scene whose step the plan
    /// chooses takes adaptive steps unless it says `adaptive = false`).
    pub adaptive_given: bool,
}

impl<M: MethodKey> TryFrom<SolverSpec<M>> for Solver<M> {
    type Error = String;
    fn try_from(s: SolverSpec<M>) -> std::result::Result<Self, String> {
        let dt = match s.dt {
            Some(dt) => dt,
            None if M::AUTO_DT => 0.0,
            None => return Err("missing field `dt`".into()),
        };
        Ok(Solver {
            method: s.method.or(M::DEFAULT).ok_or("missing field `method`")?,
            dt,
            brownian: s.brownian,
            adaptive: s.adaptive.unwrap_or(false),
            rtol: s.rtol,
            atol: s.atol,
            dt_min: s.dt_min,
            dt_max: s.dt_max,
            richardson: s.richardson,
            dt_given: s.dt.is_some(),
            adaptive_given: s.adaptive.is_some(),
        })
    }
}

impl<M: MethodKey> From<Solver<M>> for SolverSpec<M> {
    fn from(s: Solver<M>) -> Self {
        SolverSpec {
            method: Some(s.method),
            dt: (s.dt_given || s.dt != 0.0).then_some(s.dt),
            brownian: s.brownian,
            adaptive: (s.adaptive_given || s.adaptive).then_some(s.adaptive),
            rtol: s.rtol,
            atol: s.atol,
            dt_min: s.dt_min,
            dt_max: s.dt_max,
            richardson: s.richardson,
        }
    }
}

impl<M: MethodKey> Solver<M> {
    /// Whether the plan chooses dt (the scene gave none).
    pub fn dt_is_auto(&self) -> bool {
        !self.dt_given && self.dt == 0.0
    }

    /// The grid's step (s): dt, or dt_max for adaptive runs.
    pub fn base_dt(&self) -> f64 {
        if self.adaptive {
            self.dt_max.unwrap_or(self.dt)
        } else {
            self.dt
        }
    }

    /// The smallest step a run takes (s).
    pub fn smallest_dt(&self) -> f64 {
        if self.adaptive {
            self.dt_min.unwrap_or(self.base_dt() / 65536.0)
        } else {
            self.dt
        }
    }

    /// Halvings from the base step down to the smallest one, within what a
    /// Brownian path can refine.
    pub fn max_level(&self) -> u32 {
        ((self.base_dt() / self.smallest_dt()).log2().ceil().max(0.0) as u32).min(MAX_REFINE)
    }

    /// Steps of a segment of `span` (s) at the base step: a power of 2 on
    /// the tree, whose segments halve level by level.
    pub fn segment_steps(&self, span: f64) -> u64 {
        // A relative slack keeps dt that divides the span exactly from adding a step.
        let steps = ((span / self.base_dt()) * (1.0 - 1e-12)).ceil().max(1.0) as u64;
        if self.brownian == BrownianKind::Tree {
            steps.next_power_of_two()
        } else {
            steps
        }
    }

    /// The segment [t0, t1] (s) of a grid at the base step, with its load
    /// piece and the output it records, if any.
    pub fn segment(&self, t0: f64, t1: f64, load: Linear, record: Option<usize>) -> Segment {
        Segment::new(t0, t1, self.segment_steps(t1 - t0), load, record)
    }

    /// The keys' own values: the adaptive keys only with `adaptive = true`,
    /// no Richardson with adaptive steps, and a finest step the refinement
    /// can reach.
    pub fn check(&self) -> Result<()> {
        let keys = [
            ("solver.rtol", self.rtol),
            ("solver.atol", self.atol),
            ("solver.dt_min", self.dt_min),
            ("solver.dt_max", self.dt_max),
        ];
        if self.richardson && self.adaptive {
            return Err(Error::invalid(
                "solver.richardson",
                "true",
                "extrapolates in a fixed dt: it cannot go with solver.adaptive = true",
            ));
        }
        if !self.adaptive {
            if let Some((key, Some(x))) = keys.iter().find(|(_, x)| x.is_some()) {
                return Err(Error::invalid(
                    *key,
                    num(*x),
                    "applies to adaptive steps only: set solver.adaptive = true",
                ));
            }
            return Ok(());
        }
        if let Some(r) = self.rtol {
            positive("solver.rtol", r, "")?;
            if r >= 1.0 {
                return Err(Error::invalid("solver.rtol", num(r), "must be < 1"));
            }
        }
        if let Some(a) = self.atol {
            positive("solver.atol", a, M::ATOL_UNIT)?;
        }
        if let Some(d) = self.dt_max {
            positive("solver.dt_max", d, "s")?;
        }
        let base = self.base_dt();
        if let Some(d) = self.dt_min {
            positive("solver.dt_min", d, "s")?;
            if d > base {
                return Err(Error::invalid(
                    "solver.dt_min",
                    num(d),
                    format!("exceeds the largest step dt_max = {} s", num(base)),
                ));
            }
        }
        let levels = (base / self.smallest_dt()).log2().ceil();
        if levels > MAX_REFINE as f64 {
            return Err(Error::invalid(
                "solver.dt_min",
                num(self.smallest_dt()),
                format!(
                    "is dt_max / 2^{levels}: adaptive steps halve at most {MAX_REFINE} times \
                     (dt_min >= {} s)",
                    num(base / (1u64 << MAX_REFINE) as f64)
                ),
            ));
        }
        Ok(())
    }

    /// A tree Brownian path keys a bridge per grid segment, so it bounds
    /// their number.
    pub fn check_segments(&self, segments: usize) -> Result<()> {
        if self.brownian == BrownianKind::Tree && segments as u64 > MAX_SEGMENTS {
            return Err(Error::invalid(
                "solver.brownian",
                "tree",
                format!(
                    "the grid has {segments} segments (output times and loading breakpoints); a \
                     tree path supports {MAX_SEGMENTS}"
                ),
            ));
        }
        Ok(())
    }

    /// Richardson makes two runs, which a standard-error target cannot stop.
    pub fn check_target(&self, has_target: bool) -> Result<()> {
        if self.richardson && has_target {
            return Err(Error::invalid(
                "solver.richardson",
                "true",
                "makes two runs (dt and dt/2); ensemble.target_sem stops one: drop one of them",
            ));
        }
        Ok(())
    }

    /// Adaptive steps on the planned grid (steps per segment): the stream
    /// keys its bridges per base step, a tree holds MAX_DEPTH levels.
    pub fn check_refinement(&self, steps: impl Iterator<Item = u64> + Clone) -> Result<()> {
        if !self.adaptive {
            return Ok(());
        }
        if self.brownian == BrownianKind::Stream {
            if let Some(n) = steps.clone().find(|&n| n >= MAX_REFINED_STEPS) {
                return Err(Error::invalid(
                    "solver.dt_max",
                    num(self.base_dt()),
                    format!(
                        "gives {n} base steps between two output times; adaptive steps on the \
                         stream path allow {MAX_REFINED_STEPS}"
                    ),
                ));
            }
        }
        let max_level = self.max_level();
        // A tree's refined nodes must stay inside their segment's block of words.
        let deepest = steps.map(|n| n.trailing_zeros()).max();
        if self.brownian == BrownianKind::Tree && deepest.is_some_and(|d| d + max_level > MAX_DEPTH)
        {
            return Err(Error::invalid(
                "solver.dt_min",
                num(self.smallest_dt()),
                format!(
                    "refines a tree of 2^{} steps per segment {max_level} more times; a tree \
                     path holds 2^{MAX_DEPTH} levels: raise dt_min or dt_max",
                    deepest.unwrap_or(0),
                ),
            ));
        }
        Ok(())
    }
}
