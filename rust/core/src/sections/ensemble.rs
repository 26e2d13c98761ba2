//! `[ensemble]`: how many paths, the seed, the work-item size and the
//! optional standard-error target; and the run-time overrides of it.

use super::de::count_u64;
use crate::models::var::Var;
use serde::{Deserialize, Serialize};

/// `V`: the model's output variable (the pore `Var`, a flow variable's name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, bound(deserialize = "V: Deserialize<'de>"))]
pub struct Ensemble<V = Var> {
    #[serde(default = "default_paths", deserialize_with = "count_u64")]
    pub paths: u64,
    #[serde(default = "default_seed", deserialize_with = "count_u64")]
    pub seed: u64,
    /// Most paths per parallel work item (rounded up to a whole number of
    /// leaves): it bounds the memory in flight. The runner splits a run too
    /// small for several items per thread finer (`ensemble::runner`).
    #[serde(default = "default_chunk", deserialize_with = "count_u64")]
    pub chunk: u64,
    /// Stop adding paths once the standard error is this small; `paths` is
    /// then the cap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_sem: Option<TargetSem<V>>,
    /// "mc" (one step size, `paths` paths) or "mlmc" (multilevel Monte
    /// Carlo to a target RMSE; `paths` is ignored).
    #[serde(default, skip_serializing_if = "Estimator::is_mc")]
    pub estimator: Estimator,
    /// MLMC: target root-mean-square error relative to |quantity|.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rmse: Option<f64>,
    /// MLMC: target root-mean-square error in the variable's unit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rmse_abs: Option<f64>,
    /// MLMC: variables whose moments must meet the RMSE (default: the first
    /// output variable).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mlmc_target: Vec<V>,
    /// MLMC: which moments of the target variables must meet it: "mean",
    /// "std" (default ["mean"]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mlmc_moments: Vec<MlmcMoment>,
    /// MLMC: output times (s) of the target cells (default: all).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mlmc_times: Vec<f64>,
    /// MLMC: the finest level allowed (level l steps at level0_dt / 2^l).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub levels_max: Option<u32>,
    /// MLMC: the step of level 0 (s; default solver.dt).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level0_dt: Option<f64>,
    /// MLMC: pilot samples per new level, a multiple of 64 (default 512).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mlmc_pilot: Option<u64>,
}

/// How the ensemble estimates its moments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    /// Plain Monte Carlo at one step size.
    #[default]
    Mc,
    /// Multilevel Monte Carlo (Giles 2008, 2015) on coupled step sizes.
    Mlmc,
}

impl Estimator {
    pub fn is_mc(&self) -> bool {
        *self == Estimator::Mc
    }
}

/// A moment an MLMC target can bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MlmcMoment {
    Mean,
    Std,
}

impl<V> Default for Ensemble<V> {
    fn default() -> Self {
        Ensemble {
            paths: default_paths(),
            seed: default_seed(),
            chunk: default_chunk(),
            target_sem: None,
            estimator: Estimator::Mc,
            rmse: None,
            rmse_abs: None,
            mlmc_target: Vec::new(),
            mlmc_moments: Vec::new(),
            mlmc_times: Vec::new(),
            levels_max: None,
            level0_dt: None,
            mlmc_pilot: None,
        }
    }
}

/// `[ensemble.target_sem]`: the run stops at the first check where every
/// chosen (time, variable) cell has sem <= relative |mean| (or <= absolute,
/// in the variable's unit). Checks happen only after paths = batch, 2 batch,
/// ... so the stopping point depends on the seed alone, not on threads or chunk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, bound(deserialize = "V: Deserialize<'de>"))]
pub struct TargetSem<V = Var> {
    /// Bound on sem / |mean| (dimensionless).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative: Option<f64>,
    /// Bound on sem (each variable's own unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub absolute: Option<f64>,
    /// Variables checked (default: every output variable).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub variables: Vec<V>,
    /// Output times checked (s), each one of the output times (default: all).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub times: Vec<f64>,
    /// Paths between two checks, a multiple of 64.
    #[serde(default = "default_batch", deserialize_with = "count_u64")]
    pub batch: u64,
}

fn default_batch() -> u64 {
    1024
}

fn default_paths() -> u64 {
    1000
}
fn default_seed() -> u64 {
    1
}
// Fewer, larger items amortise each chunk's fresh quantile sketches (their
// stores grow and merge per chunk): iso-bench runs about 5% faster at 1024
// than at 256. Small runs still split finer (runner::work_chunk).
fn default_chunk() -> u64 {
    1024
}

impl<V> Ensemble<V> {
    /// This section as a checkpoint fingerprint sees it: paths, chunk and
    /// target change neither the paths nor how they merge, so they are blanked.
    pub fn blank_for_fingerprint(&mut self) {
        self.paths = 1;
        self.chunk = 1;
        self.target_sem = None;
    }
}

/// The size of a planned run, as both models' plan summaries report it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RunSize {
    /// Base steps per path (adaptive runs refine them).
    pub steps: u64,
    pub output_times: usize,
    pub paths: u64,
    pub paths_requested: u64,
    pub seed: u64,
    pub chunk: u64,
}

/// Run-time choices that override the scene's `[ensemble]`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Overrides {
    pub paths: Option<u64>,
    pub seed: Option<u64>,
    pub chunk: Option<u64>,
}

impl Overrides {
    /// Set the ensemble's paths, seed and chunk where given (checked by the
    /// caller, in each model's wording).
    pub fn apply<V>(&self, e: &mut Ensemble<V>) {
        if let Some(p) = self.paths {
            e.paths = p;
        }
        if let Some(s) = self.seed {
            e.seed = s;
        }
        if let Some(c) = self.chunk {
            e.chunk = c;
        }
    }
}
