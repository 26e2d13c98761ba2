//! The tables of an MLMC run: moments (mean, std and their MLMC standard
//! errors per cell), event fractions, the level table (samples, cost, and
//! the mean and variance of P_l and Y_l, the kurtosis of Y_l and Giles's
//! consistency check per target cell and event), and the estimator's
//! diagnostics (per target quantity: estimate, SE, bias, eps, the fitted
//! rates alpha, beta, gamma, the alpha the bias used, the worst check and
//! kurtosis, and notes).

use super::super::Outcome;
use super::super::accum::{CellSetup, RunAcc};
use super::super::job::Job;
use super::super::sampler::Layout;
use super::super::table::{ColumnData, Table, Tables};
use super::super::target::Stop;
use super::Spec;
use super::checks::{consistency, consistency_at, kurtosis, kurtosis_at, notes, worst};
use super::driver::{Status, cell_name};
use super::estimate::{Levels, Quantity};
use super::fit::decay;

fn f64s(v: Vec<f64>) -> ColumnData {
    ColumnData::F64(v)
}

fn strs(v: Vec<String>) -> ColumnData {
    ColumnData::Str(v)
}

fn moments(layout: &Layout, lv: &Levels) -> Table {
    let nv = layout.vars.len();
    let cells = 0..layout.value_cells();
    let n0 = lv.sums[0].n;
    let mut t = Table::default();
    t.push(
        "t",
        f64s(cells.clone().map(|c| layout.times[c / nv]).collect()),
    );
    t.push(
        "variable",
        strs(cells.clone().map(|c| layout.vars[c % nv].clone()).collect()),
    );
    // An undefined cell (a work window longer than its time) has no samples.
    t.push(
        "n",
        ColumnData::U64(
            cells
                .clone()
                .map(|c| if lv.sums[0].is_undefined(c) { 0 } else { n0 })
                .collect(),
        ),
    );
    t.push("mean", f64s(cells.clone().map(|c| lv.mean(c)).collect()));
    t.push("std", f64s(cells.clone().map(|c| lv.std(c)).collect()));
    t.push("sem", f64s(cells.clone().map(|c| lv.sem(c)).collect()));
    t.push(
        "std_sem",
        f64s(cells.map(|c| lv.se(Quantity::Std(c))).collect()),
    );
    t
}

/// Event e's indicator by output k is cell value_cells + e * times + k.
fn event_cells(layout: &Layout) -> Vec<(usize, usize, usize)> {
    let nt = layout.times.len();
    (0..layout.events.len())
        .flat_map(|e| (0..nt).map(move |k| (e, k, layout.value_cells() + e * nt + k)))
        .collect()
}

fn events(layout: &Layout, lv: &Levels) -> Table {
    let cells = event_cells(layout);
    let mut t = Table::default();
    t.push("t", f64s(cells.iter().map(|c| layout.times[c.1]).collect()));
    t.push(
        "event",
        strs(cells.iter().map(|c| layout.events[c.0].clone()).collect()),
    );
    t.push("n", ColumnData::U64(vec![lv.sums[0].n; cells.len()]));
    t.push(
        "fraction",
        f64s(cells.iter().map(|c| lv.mean(c.2)).collect()),
    );
    t.push("sem", f64s(cells.iter().map(|c| lv.sem(c.2)).collect()));
    t
}

/// The cells the level table shows: the target's, then every event's.
fn shown(layout: &Layout, spec: &Spec) -> Vec<(f64, String, usize)> {
    let nv = layout.vars.len();
    let targets = spec
        .cells
        .iter()
        .map(|&c| (layout.times[c / nv], layout.vars[c % nv].clone(), c));
    let evs = event_cells(layout)
        .into_iter()
        .map(|(e, k, c)| (layout.times[k], layout.events[e].clone(), c));
    targets.chain(evs).collect()
}

fn level_table(layout: &Layout, spec: &Spec, lv: &Levels) -> Table {
    let cells = shown(layout, spec);
    let rows: Vec<(usize, &(f64, String, usize))> = (0..lv.sums.len())
        .flat_map(|l| cells.iter().map(move |c| (l, c)))
        .collect();
    let col =
        |f: &dyn Fn(usize, usize) -> f64| f64s(rows.iter().map(|(l, c)| f(*l, c.2)).collect());
    let mut t = Table::default();
    t.push(
        "level",
        ColumnData::U64(rows.iter().map(|r| r.0 as u64).collect()),
    );
    t.push(
        "dt",
        f64s(
            rows.iter()
                .map(|r| spec.dt0 / 2f64.powi(r.0 as i32))
                .collect(),
        ),
    );
    t.push(
        "n",
        ColumnData::U64(rows.iter().map(|r| lv.sums[r.0].n).collect()),
    );
    t.push("cost", f64s(rows.iter().map(|r| lv.cost[r.0]).collect()));
    t.push("t", f64s(rows.iter().map(|r| r.1.0).collect()));
    t.push(
        "variable",
        strs(rows.iter().map(|r| r.1.1.clone()).collect()),
    );
    t.push("mean_p", col(&|l, c| lv.shift[c] + lv.sums[l].p(c).0));
    t.push("var_p", col(&|l, c| lv.sums[l].p(c).1));
    t.push(
        "mean_y",
        col(&|l, c| lv.sums[l].y(c).0 + if l == 0 { lv.shift[c] } else { 0.0 }),
    );
    t.push("var_y", col(&|l, c| lv.sums[l].y(c).1));
    t.push("kurt_y", col(&|l, c| kurtosis_at(lv, l, c)));
    t.push("consistency", col(&|l, c| consistency_at(lv, l, c)));
    t
}

/// A diagnostics row.
struct Row {
    quantity: String,
    moment: &'static str,
    estimate: f64,
    se: f64,
    bias: f64,
    eps: f64,
    alpha: f64,
    beta: f64,
    alpha_bias: f64,
    cell: usize,
    met: u64,
    notes: String,
}

/// One row per target quantity, then per event its fraction at the last
/// output: estimate, se, bias, eps, rmse, the fitted rates, the alpha the
/// bias used, the worst consistency check and kurtosis over the levels,
/// whether met, and notes.
fn diagnostics(layout: &Layout, spec: &Spec, lv: &Levels, status: &[Status]) -> Table {
    let gamma = decay(&lv.cost).map_or(f64::NAN, |g| -g);
    let nan = f64::NAN;
    let order = spec.weak_order;
    let mut rows: Vec<Row> = status
        .iter()
        .map(|s| {
            let c = s.q.cell();
            Row {
                quantity: cell_name(layout, c),
                moment: s.q.name(),
                estimate: s.estimate,
                se: s.se,
                bias: s.bias,
                eps: s.eps,
                alpha: s.alpha.unwrap_or(nan),
                beta: s.beta.unwrap_or(nan),
                alpha_bias: s.alpha_bias,
                cell: c,
                met: u64::from((s.se * s.se + s.bias * s.bias).sqrt() <= s.eps),
                notes: notes(lv, c, s.alpha, order, true),
            }
        })
        .collect();
    let nt = layout.times.len();
    for (e, name) in layout.events.iter().enumerate() {
        let c = layout.value_cells() + e * nt + nt - 1;
        let corr = lv.corrections(Quantity::Mean(c));
        let a = decay(&corr.iter().map(|x| x.0.abs()).collect::<Vec<_>>());
        let b = decay(&corr.iter().map(|x| x.1).collect::<Vec<_>>());
        rows.push(Row {
            quantity: format!("{name} at t = {:e} s", layout.times[nt - 1]),
            moment: "fraction",
            estimate: lv.mean(c),
            se: lv.sem(c),
            bias: nan,
            eps: nan,
            alpha: a.unwrap_or(nan),
            beta: b.unwrap_or(nan),
            alpha_bias: nan,
            cell: c,
            met: 0,
            notes: notes(lv, c, None, order, false),
        });
    }
    let f = |g: &dyn Fn(&Row) -> f64| f64s(rows.iter().map(g).collect());
    let worst_of = |v: Vec<f64>| worst(&v).map_or(nan, |w| w.1);
    let mut t = Table::default();
    t.push(
        "quantity",
        strs(rows.iter().map(|r| r.quantity.clone()).collect()),
    );
    t.push(
        "moment",
        strs(rows.iter().map(|r| r.moment.to_string()).collect()),
    );
    t.push("estimate", f(&|r| r.estimate));
    t.push("se", f(&|r| r.se));
    t.push("bias", f(&|r| r.bias));
    t.push("eps", f(&|r| r.eps));
    t.push("rmse", f(&|r| (r.se * r.se + r.bias * r.bias).sqrt()));
    t.push("alpha", f(&|r| r.alpha));
    t.push("beta", f(&|r| r.beta));
    t.push("gamma", f64s(vec![gamma; rows.len()]));
    t.push("alpha_bias", f(&|r| r.alpha_bias));
    t.push("weak_order", f64s(vec![order; rows.len()]));
    t.push("consistency", f(&|r| worst_of(consistency(lv, r.cell))));
    t.push("kurtosis", f(&|r| worst_of(kurtosis(lv, r.cell))));
    t.push(
        "levels",
        ColumnData::U64(vec![lv.sums.len() as u64; rows.len()]),
    );
    t.push("met", ColumnData::U64(rows.iter().map(|r| r.met).collect()));
    t.push(
        "notes",
        strs(rows.iter().map(|r| r.notes.clone()).collect()),
    );
    t
}

/// The run's tables, with the model's own rearrangements: a thermal scene's
/// shell rows become its profiles table (per time and shell, MLMC means like
/// any cell: the shells are the same at every level). A flow scene's work
/// table is left out: its fluctuation-theorem slope needs the work
/// histograms and its standard errors are one level's binomial ones; the
/// work moments and the P(dW_p < 0) indicators (`neg_W_p[w]`) are in the
/// moments with their MLMC sem.
pub(super) fn outcome<J: Job>(
    job: &J,
    layout: &Layout,
    spec: &Spec,
    lv: &Levels,
    status: Vec<Status>,
) -> Outcome {
    let tables = Tables {
        moments: moments(layout, lv),
        events: events(layout, lv),
        levels: level_table(layout, spec, lv),
        mlmc: diagnostics(layout, spec, lv, &status),
        ..Tables::default()
    };
    let tables = Tables {
        work: Table::default(),
        ..job.finish_tables(tables)
    };
    let setup = CellSetup {
        specs: Vec::new(),
        ranges: Vec::new(),
        pilot: 0,
    };
    Outcome {
        tables,
        stop: Stop {
            paths: lv.counts().iter().sum(),
            // No standard-error target: the mlmc table says whether the RMSE
            // target was met (a run that misses it ends in an error).
            target_met: None,
            target: Table::default(),
        },
        acc: RunAcc::new(layout, setup),
    }
}

/// The digest `run` prints of an MLMC run's tables (empty for plain MC):
/// samples and cost per level, then per target quantity its estimate,
/// standard error, bias estimate, eps and the fitted rates.
pub fn summary(t: &Tables) -> String {
    let d = &t.mlmc;
    if d.rows() == 0 {
        return String::new();
    }
    let f = |tb: &Table, n: &str| match tb.column(n) {
        Some(ColumnData::F64(v)) => v.clone(),
        _ => Vec::new(),
    };
    let u = |tb: &Table, n: &str| match tb.column(n) {
        Some(ColumnData::U64(v)) => v.clone(),
        _ => Vec::new(),
    };
    let s_ = |tb: &Table, n: &str| match tb.column(n) {
        Some(ColumnData::Str(v)) => v.clone(),
        _ => Vec::new(),
    };
    let mut s = String::from("\nMLMC levels\n");
    let (level, dt, n, cost) = (
        u(&t.levels, "level"),
        f(&t.levels, "dt"),
        u(&t.levels, "n"),
        f(&t.levels, "cost"),
    );
    s.push_str(&format!(
        "{:>5} {:>12} {:>12} {:>14}\n",
        "level", "dt (s)", "samples", "steps/sample"
    ));
    let mut total = 0.0;
    for i in 0..level.len() {
        if i == 0 || level[i] != level[i - 1] {
            total += n[i] as f64 * cost[i];
            s.push_str(&format!(
                "{:>5} {:>12.4e} {:>12} {:>14}\n",
                level[i], dt[i], n[i], cost[i]
            ));
        }
    }
    s.push_str(&format!("total {total:.4e} path-steps\n"));
    let (q, m, est, se, bias, eps) = (
        s_(d, "quantity"),
        s_(d, "moment"),
        f(d, "estimate"),
        f(d, "se"),
        f(d, "bias"),
        f(d, "eps"),
    );
    let (alpha, beta, gamma, met) = (f(d, "alpha"), f(d, "beta"), f(d, "gamma"), u(d, "met"));
    let (used, notes) = (f(d, "alpha_bias"), s_(d, "notes"));
    for i in 0..q.len() {
        s.push_str(&format!(
            "{} of {}: {:.6e} (se {:.2e}, bias {:.2e}, eps {:.2e}{}); alpha {:.2}, beta {:.2}, \
             gamma {:.2}{}\n",
            m[i],
            q[i],
            est[i],
            se[i],
            bias[i],
            eps[i],
            if m[i] == "fraction" {
                ""
            } else if met[i] == 1 {
                ", met"
            } else {
                ", rmse above eps"
            },
            alpha[i],
            beta[i],
            gamma[i],
            match used.get(i) {
                Some(a) if a.is_finite() && Some(a) != alpha.get(i) => {
                    format!(" (bias with alpha {a:.2})")
                }
                _ => String::new(),
            }
        ));
        if let Some(n) = notes.get(i).filter(|n| !n.is_empty()) {
            s.push_str(&format!("  note: {n}\n"));
        }
    }
    s
}
