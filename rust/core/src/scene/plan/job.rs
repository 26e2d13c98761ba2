//! The pore plan as a runner `Job`: its sampler (SIMD lanes for the
//! isothermal (a, v) variants, one path at a time for the others), its
//! checkpoint fingerprint, and the thermal profiles table.

use super::{Plan, Target};
use crate::ensemble::iso_lanes::IsoLanes;
use crate::ensemble::job::{Job, fnv1a};
use crate::ensemble::pore_path::{PathModel, PorePath};
use crate::ensemble::pore_run::PoreRun;
use crate::ensemble::table::{Column, ColumnData, Table, Tables};
use crate::ensemble::thermal_lanes::ThermalLanes;
use crate::ensemble::{Layout, Sampler};
use crate::error::Result;
use crate::solvers::{Euler, Heun, Implicit, Method, Platen15};

impl Plan {
    /// What the pore samplers take from the plan.
    pub fn pore_run(&self) -> PoreRun<'_> {
        PoreRun {
            model: &self.model,
            path_model: self.path_model.as_ref(),
            grid: &self.grid,
            vars: &self.vars,
            collapsed: self.collapsed,
            method: self.method,
            paths: self.paths,
            seed: self.seed,
            brownian: self.scene.solver.brownian,
            substeps: self.substeps,
            adaptive: self.adaptive,
            dt_limit: self.stability.dt_limit_at_a0,
            noise_free: self.noise_free(),
            t0: self.scene.physics.t0,
            t_ign: self.scene.output.t_ign,
            profile_cells: if self.scene.output.profiles {
                self.cells()
            } else {
                0
            },
            hotspot_t: self.hotspot_t,
        }
    }
}

impl Plan {
    /// Whether the paths run in SIMD lanes across paths with the thermal
    /// field (`ensemble::thermal_lanes`).
    pub fn thermal_lanes(&self) -> bool {
        self.path_model
            .as_ref()
            .is_some_and(|pm| ThermalLanes::covers(&self.pore_run(), pm))
    }

    /// The one-path-at-a-time sampler of a per-path variant (None for the
    /// isothermal lanes): what the thermal lanes are held to, bit for bit.
    pub fn path_sampler(&self) -> Option<PorePath<'_>> {
        let pm = self.path_model.as_ref()?;
        Some(PorePath::new(self.pore_run(), pm, Plan::layout(self)))
    }
}

impl Job for Plan {
    fn paths(&self) -> u64 {
        self.paths
    }

    fn check_runnable(&self) -> Result<()> {
        Plan::check_runnable(self)
    }

    fn layout(&self) -> Result<Layout> {
        Ok(Plan::layout(self))
    }

    /// The scene's TOML without paths, chunk and target.
    fn fingerprint(&self) -> u64 {
        let mut s = self.scene.clone();
        s.ensemble.blank_for_fingerprint();
        fnv1a(s.to_toml().as_bytes())
    }

    fn target(&self) -> Result<Option<Target>> {
        Plan::target(self)
    }

    fn mlmc(&self) -> Result<Option<crate::ensemble::mlmc::Spec>> {
        self.mlmc_spec()
    }

    fn level(&self, halvings: u32, seed: u64, coarse: bool) -> Option<(Plan, u64)> {
        let p = self.mlmc_level(halvings, seed, coarse);
        let steps = p.grid.total_steps;
        Some((p, steps))
    }

    fn richardson_pair(&self) -> Option<(Plan, Plan)> {
        self.richardson.then(|| Plan::richardson_pair(self))
    }

    fn sampler(&self) -> Result<Box<dyn Sampler + '_>> {
        let layout = Plan::layout(self);
        if let Some(pm) = &self.path_model {
            let run = self.pore_run();
            if ThermalLanes::covers(&run, pm) {
                return Ok(Box::new(ThermalLanes::new(run, pm, layout)));
            }
            return Ok(Box::new(PorePath::new(run, pm, layout)));
        }
        Ok(match self.method {
            Method::Euler => Box::new(IsoLanes::<Euler>::new(self.pore_run(), layout)),
            Method::Heun => Box::new(IsoLanes::<Heun>::new(self.pore_run(), layout)),
            Method::Implicit => Box::new(IsoLanes::<Implicit>::new(self.pore_run(), layout)),
            Method::Platen15 => Box::new(IsoLanes::<Platen15>::new(self.pore_run(), layout)),
            Method::Auto => unreachable!("the plan resolves method = \"auto\""),
        })
    }

    fn finish_tables(&self, tables: Tables) -> Tables {
        profiles(self, tables)
    }
}

/// The plan's tables from the sampler's: thermal shell rows move to the
/// profiles table, with each shell's coordinates.
fn profiles(plan: &Plan, tables: Tables) -> Tables {
    let Some(pm) = &plan.path_model else {
        return tables;
    };
    let mut tables = split_profiles(tables);
    if let (Some(ColumnData::U64(shell)), PathModel::Shells(th) | PathModel::ClosedForm(th)) =
        (tables.profiles.column("shell").cloned(), pm)
    {
        let at = |f: &dyn Fn(usize) -> f64| {
            ColumnData::F64(shell.iter().map(|&i| f(i as usize)).collect())
        };
        let p = &mut tables.profiles;
        p.columns.insert(
            2,
            Column {
                name: "m".into(),
                data: at(&|i| th.cells.centres[i]),
            },
        );
        p.columns.insert(
            3,
            Column {
                name: "R0".into(),
                data: at(&|i| th.cells.r0[i]),
            },
        );
    }
    tables
}

/// Move the per-shell rows (variables `T[i]` and `r[i]`) of the moments
/// table into a profiles table: t, shell, then T's and r's statistics.
fn split_profiles(mut t: Tables) -> Tables {
    let vars = match t.moments.column("variable") {
        Some(ColumnData::Str(v)) => v.clone(),
        _ => return t,
    };
    let shell_of = |name: &str, prefix: &str| -> Option<u64> {
        name.strip_prefix(prefix)?.strip_suffix(']')?.parse().ok()
    };
    let keep: Vec<bool> = vars
        .iter()
        .map(|v| shell_of(v, "T[").is_none() && shell_of(v, "r[").is_none())
        .collect();
    let temp_rows: Vec<usize> = (0..vars.len())
        .filter(|&i| shell_of(&vars[i], "T[").is_some())
        .collect();
    if temp_rows.is_empty() {
        return t;
    }
    let mut profiles = Table::default();
    for c in &t.moments.columns {
        let pick = |rows: &[usize]| c.data.take(rows);
        match c.name.as_str() {
            "t" => profiles.push("t", pick(&temp_rows)),
            "variable" => profiles.push(
                "shell",
                ColumnData::U64(
                    temp_rows
                        .iter()
                        .map(|&i| shell_of(&vars[i], "T[").unwrap_or_default())
                        .collect(),
                ),
            ),
            name => {
                // T[i] sits right before r[i].
                let r_rows: Vec<usize> = temp_rows.iter().map(|&i| i + 1).collect();
                profiles.push(format!("T_{name}"), pick(&temp_rows));
                profiles.push(format!("r_{name}"), pick(&r_rows));
            }
        }
    }
    let rows: Vec<usize> = (0..vars.len()).filter(|&i| keep[i]).collect();
    for c in &mut t.moments.columns {
        c.data = c.data.take(&rows);
    }
    t.profiles = profiles;
    t
}
