//! The plan of a scene of either model, as one runner `Job`: the faces (the
//! binding and the CLI) run, checkpoint and split any scene through it.

use super::AnyScene;
use super::plan::{Overrides, Plan};
use crate::ensemble::job::Job;
use crate::ensemble::{Layout, Sampler, Tables, Target};
use crate::error::Result;
use crate::flow::plan::FlowPlan;

// One lives per run: boxing the larger plan would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum AnyPlan {
    Pore(Plan),
    Flow(FlowPlan),
}

impl AnyPlan {
    pub fn new(scene: &AnyScene, o: &Overrides) -> Result<AnyPlan> {
        Ok(match scene {
            AnyScene::Pore(s) => AnyPlan::Pore(Plan::new(s, o)?),
            AnyScene::Flow(f) => AnyPlan::Flow(FlowPlan::new(f, o)?),
        })
    }

    /// The plan a scene's check builds (no run-time overrides).
    pub fn checked(scene: &AnyScene) -> Result<AnyPlan> {
        Ok(match scene {
            AnyScene::Pore(s) => AnyPlan::Pore(s.check_plan()?),
            AnyScene::Flow(f) => AnyPlan::Flow(f.check_plan()?),
        })
    }

    /// The plan with the run's paths, seed and chunk: no planning again.
    pub fn overridden(self, o: &Overrides) -> Result<AnyPlan> {
        Ok(match self {
            AnyPlan::Pore(p) => AnyPlan::Pore(p.overridden(o)?),
            AnyPlan::Flow(p) => AnyPlan::Flow(p.overridden(o)?),
        })
    }

    pub fn warnings(&self) -> &[String] {
        match self {
            AnyPlan::Pore(p) => &p.warnings,
            AnyPlan::Flow(p) => &p.warnings,
        }
    }

    /// Fixed steps per path (adaptive pore runs count theirs in the tables).
    pub fn steps(&self) -> f64 {
        match self {
            AnyPlan::Pore(p) => (if p.richardson { 3 } else { 1 } * p.grid.total_steps) as f64,
            AnyPlan::Flow(p) => p.total_steps as f64,
        }
    }

    /// The plan's summary as a JSON value (`check` and result dicts).
    pub fn info_json(&self, threads: usize) -> serde_json::Value {
        match self {
            AnyPlan::Pore(p) => serde_json::to_value(p.info(threads)),
            AnyPlan::Flow(p) => serde_json::to_value(p.info(threads)),
        }
        .unwrap_or_default()
    }
}

impl Job for AnyPlan {
    fn paths(&self) -> u64 {
        match self {
            AnyPlan::Pore(p) => p.paths,
            AnyPlan::Flow(p) => p.paths,
        }
    }

    fn check_runnable(&self) -> Result<()> {
        match self {
            AnyPlan::Pore(p) => Job::check_runnable(p),
            AnyPlan::Flow(p) => Job::check_runnable(p),
        }
    }

    fn layout(&self) -> Result<Layout> {
        match self {
            AnyPlan::Pore(p) => Job::layout(p),
            AnyPlan::Flow(p) => Job::layout(p),
        }
    }

    fn fingerprint(&self) -> u64 {
        match self {
            AnyPlan::Pore(p) => Job::fingerprint(p),
            AnyPlan::Flow(p) => Job::fingerprint(p),
        }
    }

    fn target(&self) -> Result<Option<Target>> {
        match self {
            AnyPlan::Pore(p) => Job::target(p),
            AnyPlan::Flow(p) => Job::target(p),
        }
    }

    fn richardson_pair(&self) -> Option<(Self, Self)> {
        match self {
            AnyPlan::Pore(p) => {
                Job::richardson_pair(p).map(|(f, c)| (AnyPlan::Pore(f), AnyPlan::Pore(c)))
            }
            AnyPlan::Flow(p) => {
                Job::richardson_pair(p).map(|(f, c)| (AnyPlan::Flow(f), AnyPlan::Flow(c)))
            }
        }
    }

    fn mlmc(&self) -> Result<Option<crate::ensemble::mlmc::Spec>> {
        match self {
            AnyPlan::Pore(p) => Job::mlmc(p),
            AnyPlan::Flow(p) => Job::mlmc(p),
        }
    }

    fn level(&self, halvings: u32, seed: u64, coarse: bool) -> Option<(Self, u64)> {
        match self {
            AnyPlan::Pore(p) => {
                Job::level(p, halvings, seed, coarse).map(|(p, n)| (AnyPlan::Pore(p), n))
            }
            AnyPlan::Flow(p) => {
                Job::level(p, halvings, seed, coarse).map(|(p, n)| (AnyPlan::Flow(p), n))
            }
        }
    }

    fn sampler(&self) -> Result<Box<dyn Sampler + '_>> {
        match self {
            AnyPlan::Pore(p) => Job::sampler(p),
            AnyPlan::Flow(p) => Job::sampler(p),
        }
    }

    fn finish_tables(&self, tables: Tables) -> Tables {
        match self {
            AnyPlan::Pore(p) => Job::finish_tables(p, tables),
            AnyPlan::Flow(p) => Job::finish_tables(p, tables),
        }
    }
}
