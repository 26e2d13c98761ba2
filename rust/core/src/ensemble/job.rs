//! What the runner needs from a plan of any model: its layout, its identity
//! for checkpoints and distributed pieces, its target, a sampler, and how its
//! tables are finished. The pore `Plan` and the flow `FlowPlan` implement it
//! where they are made (the scene layer); the runner knows neither.

use super::mlmc::Spec;
use super::sampler::{Layout, Sampler};
use super::table::Tables;
use super::target::Target;
use crate::error::Result;

pub trait Job: Sync {
    /// Paths of the run (with a target: the cap).
    fn paths(&self) -> u64;

    /// The error a run of this plan must stop with, if any.
    fn check_runnable(&self) -> Result<()>;

    /// The layout of the run's output: the same as its sampler's.
    fn layout(&self) -> Result<Layout>;

    /// Identity of the run's paths and merges, for checkpoints and the
    /// pieces of a distributed run: equal for two plans of the same canonical
    /// scene that differ only in paths, chunk or target.
    fn fingerprint(&self) -> u64;

    /// The resolved standard-error target, if the scene has one.
    fn target(&self) -> Result<Option<Target>>;

    /// The (fine at dt/2, coarse at dt) runs of a weak Richardson
    /// extrapolation, when the plan asks for one.
    fn richardson_pair(&self) -> Option<(Self, Self)>
    where
        Self: Sized,
    {
        None
    }

    /// The multilevel Monte Carlo estimator the scene asks for, resolved
    /// against the layout; None for plain Monte Carlo.
    fn mlmc(&self) -> Result<Option<Spec>> {
        Ok(None)
    }

    /// One side of MLMC level pair: this plan with every step cut in
    /// 2^`halvings`, each path's streams under `seed`, and with `coarse` each
    /// step's increments the sums of its two halves' (so it follows the same
    /// Brownian path as the plan one halving finer). With it, the plan's
    /// steps per path. None: the model has no MLMC levels.
    fn level(&self, _halvings: u32, _seed: u64, _coarse: bool) -> Option<(Self, u64)>
    where
        Self: Sized,
    {
        None
    }

    /// The sampler of this plan's model and solver. Not generic, so that the
    /// samplers' kernels are compiled once, in this crate, and not again in
    /// every crate that runs a plan.
    fn sampler(&self) -> Result<Box<dyn Sampler + '_>>;

    /// Call `f` with the sampler of this plan's model and solver.
    fn with_sampler<T>(&self, f: impl FnOnce(&dyn Sampler) -> Result<T>) -> Result<T> {
        f(&*self.sampler()?)
    }

    /// The plan's tables from the sampler's (per-model rearrangements).
    fn finish_tables(&self, tables: Tables) -> Tables {
        tables
    }
}

/// FNV-1a (64 bit) of `bytes`: the same for every process and build, so a
/// fingerprint of a scene's canonical text can be compared across machines.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}
