//! Multilevel Monte Carlo (Giles, Oper. Res. 56, 2008; Acta Numer. 24,
//! 2015) on the engine's own samplers: level l steps at dt_0 / 2^l, and its
//! correction P_l - P_{l-1} is simulated on one Brownian path at both steps
//! (the coarse plan sums the fine increments). Most paths then run at the
//! coarse step and few pairs at the fine ones, for a target RMSE.
//!
//! Files: `level` (the coupled sampler and its sums), `estimate` (the
//! telescoping sums and the target quantities), `fit` (the rates alpha,
//! beta, gamma, and the cap on alpha), `checks` (consistency, kurtosis and
//! the notes on them), `driver` (the adaptive algorithm, round by round on a
//! `State`), `rounds` (a round's samples, here or as batches run elsewhere),
//! `resume` (checkpoints of the state), `tables` (output).
//!
//! A round's samples depend on nothing but (seed, level, path), and are
//! summed block by block in path order: the rounds can be farmed out (Dask)
//! or stopped and resumed, and the tables stay bitwise those of one run.
//!
//! Reproducibility: level l's paths draw their streams from
//! `level_seed(seed, l)` keyed by path; samples come in whole blocks of
//! `BLOCK` paths summed in path order, so the tables depend on the seed alone.

mod checks;
mod driver;
mod estimate;
mod fit;
mod level;
pub mod resume;
mod rounds;
mod tables;

pub use driver::{RoundHook, State, advance, run, run_with, start};
pub use estimate::{Levels, Quantity};
pub use level::{BLOCK, LevelSums};
pub use rounds::{Batch, absorb, batches, blocks, run_batch};
pub use tables::summary;

use super::target::SemBound;
use crate::error::Error;

/// The refusal of the plain-MC pieces (a range of paths, wave hooks) for an
/// MLMC run: its work comes in rounds of level batches instead.
pub fn single_machine(what: &str) -> Error {
    Error::invalid(
        "ensemble.estimator",
        "\"mlmc\"",
        format!(
            "runs in rounds of level batches chosen as it goes, not in one fixed range of \
             paths; {what} of MLMC go through its rounds (mlmc::batches and mlmc::resume, \
             stochpore.distributed.run, checkpoint=)"
        ),
    )
}

/// The MLMC estimator a scene asks for, resolved against its layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// The target RMSE: relative to |quantity|, or in the variable's unit.
    pub rmse: SemBound,
    /// The value cells whose moments must meet it.
    pub cells: Vec<usize>,
    pub mean: bool,
    pub std: bool,
    /// The finest level allowed.
    pub levels_max: u32,
    /// Samples of a level when it is first sampled (whole blocks).
    pub pilot: u64,
    /// Step of level 0 (s), for the tables.
    pub dt0: f64,
    /// The weak order the plan's scheme is known to reach (the solvers'
    /// `SchemeInfo::WEAK_ORDER`, lowered by the plan where dry friction or
    /// multiplicative noise limit it): the bias test extrapolates with the
    /// fitted alpha, but never faster than this.
    pub weak_order: f64,
}

impl Spec {
    /// The quantities the target bounds, cell by cell.
    pub fn quantities(&self) -> Vec<Quantity> {
        self.cells
            .iter()
            .flat_map(|&c| {
                let mean = self.mean.then_some(Quantity::Mean(c));
                let std = self.std.then_some(Quantity::Std(c));
                mean.into_iter().chain(std)
            })
            .collect()
    }

    /// Levels sampled before the first check: 0, 1, 2 (Giles's start), so
    /// the bias test always sees two corrections Y_L, Y_(L-1).
    pub fn first_levels(&self) -> u32 {
        self.levels_max.min(2)
    }
}

/// The seed of level l's streams: level 0 is the run's own seed (its paths
/// are a plain run's at dt_0), the others keys far from it and from the
/// Wiener components' (`brownian::component_seed`).
pub fn level_seed(seed: u64, level: u32) -> u64 {
    if level == 0 {
        return seed;
    }
    // splitmix64 of the level: well-spread keys for consecutive levels.
    let mut z = (level as u64).wrapping_add(0x6A09_E667_F3BC_C909);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    seed ^ z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    #[test]
    fn level_seeds_differ() {
        let s: Vec<u64> = (0..8).map(|l| super::level_seed(1, l)).collect();
        assert_eq!(s[0], 1);
        for i in 0..8 {
            for j in 0..i {
                assert_ne!(s[i], s[j]);
            }
        }
    }
}

/// The level plan an MLMC run starts from: what `check` prints.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LevelPlan {
    /// "relative" or "absolute", and its value.
    pub rmse: SemBound,
    /// "mean of a at t = 1e-9 s", ...
    pub targets: Vec<String>,
    /// Levels sampled first, with their step (s), steps per sample (fine
    /// and coarse) and pilot samples.
    pub start: Vec<StartLevel>,
    pub levels_max: u32,
    /// Step of the finest level allowed (s).
    pub dt_min: f64,
    /// The cap on the alpha of the bias test.
    pub weak_order: f64,
    /// What the tables omit, and why.
    pub omitted: String,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StartLevel {
    pub level: u32,
    pub dt: f64,
    pub steps_per_sample: u64,
    pub pilot: u64,
}

/// The level plan of `spec` on `layout`, with `steps` per path at level 0.
pub fn level_plan(spec: &Spec, layout: &super::Layout, steps: u64, omitted: &str) -> LevelPlan {
    let nv = layout.vars.len();
    let targets = spec
        .quantities()
        .iter()
        .map(|q| {
            let c = q.cell();
            format!(
                "{} of {} at t = {:e} s",
                q.name(),
                layout.vars[c % nv],
                layout.times[c / nv]
            )
        })
        .collect();
    let start = (0..=spec.first_levels())
        .map(|l| StartLevel {
            level: l,
            dt: spec.dt0 / 2f64.powi(l as i32),
            steps_per_sample: (steps << l) + if l > 0 { steps << (l - 1) } else { 0 },
            pilot: spec.pilot,
        })
        .collect();
    LevelPlan {
        rmse: spec.rmse,
        targets,
        start,
        levels_max: spec.levels_max,
        dt_min: spec.dt0 / 2f64.powi(spec.levels_max as i32),
        weak_order: spec.weak_order,
        omitted: omitted.to_string(),
    }
}

impl LevelPlan {
    /// The plan as `check` prints it.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        let mut line = |k: &str, v: String| s.push_str(&format!("{k:<22} {v}\n"));
        line(
            "estimator",
            format!(
                "mlmc (Giles 2015): rmse {}, on {}",
                match self.rmse {
                    SemBound::Relative(r) => format!("{r:e} relative"),
                    SemBound::Absolute(a) => format!("{a:e} absolute"),
                },
                self.targets.join("; ")
            ),
        );
        for l in &self.start {
            line(
                &format!("mlmc level {}", l.level),
                format!(
                    "dt {:.4e} s, {} steps per sample, {} pilot samples",
                    l.dt, l.steps_per_sample, l.pilot
                ),
            );
        }
        line(
            "mlmc levels_max",
            format!(
                "{} (dt {:.4e} s); levels are added while the bias estimate exceeds eps/sqrt 2",
                self.levels_max, self.dt_min
            ),
        );
        line(
            "mlmc bias test",
            format!(
                "max(|Y_L|, |Y_(L-1)| / 2^alpha, |Y_(L-2)| / 4^alpha) / (2^alpha - 1), alpha \
                 the fitted weak rate capped at the scheme's weak order {}",
                self.weak_order
            ),
        );
        line("mlmc omits", self.omitted.clone());
        s
    }
}
