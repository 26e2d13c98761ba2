//! Standard-error targets: which cells a run checks, when it stops, and the
//! report of how it ended.

use super::accum::RunAcc;
use super::sampler::Layout;
use super::table::{ColumnData, Table};
use crate::stats::Moments;
use serde::Serialize;

/// The bound of a standard-error target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SemBound {
    /// sem <= x |mean| (dimensionless).
    Relative(f64),
    /// sem <= x (the variable's unit).
    Absolute(f64),
}

/// `[ensemble.target_sem]` resolved against the output layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Value cells checked: output k, variable vi at k * vars + vi.
    pub cells: Vec<usize>,
    pub bound: SemBound,
    /// Paths between two checks (a multiple of `LEAF`).
    pub batch: u64,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    /// Paths simulated.
    pub paths: u64,
    /// With a target: whether it was met, and per checked cell t, variable,
    /// n, mean, sem, limit (the bound on sem) and met (1 or 0), at the stop.
    pub target_met: Option<bool>,
    pub target: Table,
}

/// One checked cell: (sem, limit, met). A cell with fewer than 2 paths is
/// not met (its sem says nothing), except in a one-path deterministic run.
fn cell_status(layout: &Layout, m: &Moments, bound: SemBound) -> (f64, f64, bool) {
    let s = m.summary();
    let limit = match bound {
        SemBound::Relative(r) => r * s.mean.abs(),
        SemBound::Absolute(a) => a,
    };
    let enough = s.n >= 2 || (layout.paths == 1 && s.n == 1);
    (s.sem, limit, enough && s.sem <= limit)
}

pub(super) fn target_met(layout: &Layout, acc: &RunAcc, t: &Target) -> bool {
    t.cells
        .iter()
        .all(|&c| cell_status(layout, &acc.moments[c], t.bound).2)
}

pub(super) fn stop_report(layout: &Layout, acc: &RunAcc, target: Option<&Target>) -> Stop {
    let mut table = Table::default();
    let Some(t) = target else {
        return Stop {
            paths: acc.paths,
            target_met: None,
            target: table,
        };
    };
    let nv = layout.vars.len();
    let (mut tk, mut var, mut n, mut mean) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut sem, mut limit, mut met) = (Vec::new(), Vec::new(), Vec::new());
    for &c in &t.cells {
        let m = &acc.moments[c];
        let (se, lim, ok) = cell_status(layout, m, t.bound);
        tk.push(layout.times[c / nv]);
        var.push(layout.vars[c % nv].clone());
        n.push(m.n);
        mean.push(m.summary().mean);
        sem.push(se);
        limit.push(lim);
        met.push(u64::from(ok));
    }
    let all = met.iter().all(|&x| x == 1);
    table.push("t", ColumnData::F64(tk));
    table.push("variable", ColumnData::Str(var));
    table.push("n", ColumnData::U64(n));
    table.push("mean", ColumnData::F64(mean));
    table.push("sem", ColumnData::F64(sem));
    table.push("limit", ColumnData::F64(limit));
    table.push("met", ColumnData::U64(met));
    Stop {
        paths: acc.paths,
        target_met: Some(all),
        target: table,
    }
}
