//! The flow plan as a runner `Job`, so that checkpoints, distributed pieces
//! `target_sem` and Richardson pairs work for flow scenes as for pore scenes.

use super::plan::FlowPlan;
use super::sampler::{FlowSampler, finish};
use crate::ensemble::job::{Job, fnv1a};
use crate::ensemble::{Layout, Sampler, Tables, Target};
use crate::error::Result;

impl FlowPlan {
    /// The resolved `[ensemble.target_sem]`, if the scene has one.
    pub fn target(&self) -> Result<Option<Target>> {
        crate::sections::target::resolve_opt(
            self.scene.ensemble.target_sem.as_ref(),
            self.scene.output.t_end,
            &self.times,
            &self.var_names,
            self.var_names.len(),
        )
    }
}

impl Job for FlowPlan {
    fn paths(&self) -> u64 {
        self.paths
    }

    fn check_runnable(&self) -> Result<()> {
        FlowPlan::check_runnable(self)
    }

    /// The sampler's: work-window histogram ranges come from its pilot leaf.
    fn layout(&self) -> Result<Layout> {
        Ok(FlowSampler::new(self)?.layout().clone())
    }

    /// The scene's TOML without paths, chunk and target.
    fn fingerprint(&self) -> u64 {
        let mut s = self.scene.clone();
        s.ensemble.blank_for_fingerprint();
        fnv1a(s.to_toml().as_bytes())
    }

    fn target(&self) -> Result<Option<Target>> {
        FlowPlan::target(self)
    }

    fn mlmc(&self) -> Result<Option<crate::ensemble::mlmc::Spec>> {
        crate::sections::mlmc::resolve(
            &self.scene.ensemble,
            self.scene.output.t_end,
            &self.times,
            &self.var_names,
            self.var_names.len(),
            self.scene
                .ensemble
                .level0_dt
                .unwrap_or(self.scene.solver.dt),
            self.method.weak_order(),
        )
    }

    /// The plan with every segment's steps 2^halvings times finer (exact:
    /// h / 2^k), under `seed`, the coarse side summing half steps.
    fn level(&self, halvings: u32, seed: u64, coarse: bool) -> Option<(FlowPlan, u64)> {
        let mut p = self.clone();
        let f = 1u64 << halvings;
        for s in &mut p.segments {
            s.steps *= f;
            s.h /= f as f64;
            s.sqrt_h = s.h.sqrt();
        }
        p.total_steps *= f;
        p.seed = seed;
        p.substeps = if coarse { 2 } else { 1 };
        let steps = p.total_steps;
        Some((p, steps))
    }

    fn richardson_pair(&self) -> Option<(FlowPlan, FlowPlan)> {
        self.richardson.then(|| FlowPlan::richardson_pair(self))
    }

    fn sampler(&self) -> Result<Box<dyn Sampler + '_>> {
        Ok(Box::new(FlowSampler::new(self)?))
    }

    /// The histograms the scene asked for, and the work table.
    fn finish_tables(&self, tables: Tables) -> Tables {
        let (mut tables, work) = finish(self, tables);
        tables.work = work;
        tables
    }
}
