//! The tables of a run from its merged accumulators: moments and quantiles
//! per (t, variable), events, sampled paths, histograms.

use super::accum::RunAcc;
use super::quantile_column;
use super::sampler::Layout;
use super::table::{ColumnData, Table, Tables};
use crate::stats::{CellSpec, Moments};

pub(super) fn tables(layout: &Layout, acc: &RunAcc) -> Tables {
    let times = &layout.times;
    let nv = layout.vars.len();
    let mut t = Vec::new();
    let mut variable = Vec::new();
    let mut cols = SummaryColumns::new(layout.quantiles.len());
    for (k, &tk) in times.iter().enumerate() {
        for (vi, var) in layout.vars.iter().enumerate() {
            let cell = k * nv + vi;
            t.push(tk);
            variable.push(var.clone());
            cols.push(&acc.moments[cell], &layout.quantiles, |q| {
                acc.sketches[cell].quantile(q, &acc.setup.specs[cell])
            });
        }
    }
    let mut moments = Table::default();
    moments.push("t", ColumnData::F64(t));
    moments.push("variable", ColumnData::Str(variable));
    cols.write(&mut moments, "", &layout.quantiles, true);

    let events = event_table(layout, acc);
    let histograms = histogram_table(layout, acc);
    let mut samples = acc.samples.clone();
    samples.sort_by_key(|&(p, k, vi, _)| (p, k, vi));
    let mut paths = Table::default();
    paths.push(
        "path",
        ColumnData::U64(samples.iter().map(|s| s.0).collect()),
    );
    paths.push(
        "t",
        ColumnData::F64(samples.iter().map(|s| times[s.1 as usize]).collect()),
    );
    paths.push(
        "variable",
        ColumnData::Str(
            samples
                .iter()
                .map(|s| layout.vars[s.2 as usize].clone())
                .collect(),
        ),
    );
    paths.push(
        "value",
        ColumnData::F64(samples.iter().map(|s| s.3).collect()),
    );
    Tables {
        moments,
        events,
        paths,
        histograms,
        profiles: Table::default(),
        ..Tables::default()
    }
}

/// Summary columns (n, mean, std, sem, skew, kurt, min, max, quantiles) built
/// row by row.
struct SummaryColumns {
    n: Vec<u64>,
    cols: [Vec<f64>; 7],
    qs: Vec<Vec<f64>>,
}

impl SummaryColumns {
    fn new(quantiles: usize) -> Self {
        SummaryColumns {
            n: Vec::new(),
            cols: Default::default(),
            qs: vec![Vec::new(); quantiles],
        }
    }

    fn push(&mut self, m: &Moments, quantiles: &[f64], quantile: impl Fn(f64) -> f64) {
        let s = m.summary();
        self.n.push(s.n);
        for (c, x) in self
            .cols
            .iter_mut()
            .zip([s.mean, s.std, s.sem, s.skew, s.kurt, s.min, s.max])
        {
            c.push(x);
        }
        for (qi, &q) in quantiles.iter().enumerate() {
            // The exact quantile lies in [min, max]: clamping only reduces the error.
            self.qs[qi].push(if s.n == 0 {
                f64::NAN
            } else {
                quantile(q).clamp(s.min, s.max)
            });
        }
    }

    /// Columns named prefix + (n, mean, ...); `all` adds skew, kurt, min, max.
    fn write(self, table: &mut Table, prefix: &str, quantiles: &[f64], all: bool) {
        table.push(format!("{prefix}n"), ColumnData::U64(self.n));
        let names = ["mean", "std", "sem", "skew", "kurt", "min", "max"];
        for (name, c) in names.iter().zip(self.cols) {
            if all || matches!(*name, "mean" | "std" | "sem") {
                table.push(format!("{prefix}{name}"), ColumnData::F64(c));
            }
        }
        for (q, c) in quantiles.iter().zip(self.qs) {
            table.push(
                format!("{prefix}{}", quantile_column(*q)),
                ColumnData::F64(c),
            );
        }
    }
}

/// Rows per (event, t): paths that reached the event by t, of all paths;
/// the fraction and its binomial sem; and the hitting time among those
/// paths: mean, std, sem and quantiles (NaN while no path reached it).
fn event_table(layout: &Layout, acc: &RunAcc) -> Table {
    let times = &layout.times;
    let nk = times.len();
    let total = acc.paths;
    let (mut t, mut event, mut count, mut fraction, mut sem) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut hit = SummaryColumns::new(layout.quantiles.len());
    for (e, name) in layout.events.iter().enumerate() {
        let mut reached = 0u64;
        let mut m = Moments::default();
        let mut sk = crate::stats::CellQuantiles::new(layout.quantile_accuracy);
        for (k, &tk) in times.iter().enumerate() {
            let slot = e * nk + k;
            reached += acc.hits[slot];
            m.merge(&acc.moments[layout.value_cells() + slot]);
            sk.merge(&acc.hit_sketches[slot]);
            let p = reached as f64 / total as f64;
            t.push(tk);
            event.push(name.clone());
            count.push(reached);
            fraction.push(p);
            sem.push((p * (1.0 - p) / total as f64).sqrt());
            hit.push(&m, &layout.quantiles, |q| sk.quantile(q, &CellSpec::ZERO));
        }
    }
    let mut table = Table::default();
    table.push("t", ColumnData::F64(t));
    table.push("event", ColumnData::Str(event));
    table.push("count", ColumnData::U64(count));
    table.push("n", ColumnData::U64(vec![total; layout.events.len() * nk]));
    table.push("fraction", ColumnData::F64(fraction));
    table.push("sem", ColumnData::F64(sem));
    let mut cols = Table::default();
    hit.write(&mut cols, "t_hit_", &layout.quantiles, false);
    // The hit count duplicates `count`.
    table.columns.extend(cols.columns.into_iter().skip(1));
    table
}

/// Rows per (t, variable): the count below the range, each bin, the count
/// above. density = count / (n width) (1/unit), its sem from the binomial
/// sqrt(p (1 - p) / n) / width; NaN outside the range, where width is infinite.
fn histogram_table(layout: &Layout, acc: &RunAcc) -> Table {
    let mut table = Table::default();
    if acc.hists.is_empty() {
        return table;
    }
    let nv = layout.vars.len();
    let (mut t, mut var, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut count, mut density, mut sem) = (Vec::new(), Vec::new(), Vec::new());
    for (cell, h) in acc.hists.iter().enumerate() {
        let n = acc.moments[cell].n as f64;
        let nb = h.bins();
        for slot in 0..nb + 2 {
            let (l, r) = match slot {
                0 => (f64::NEG_INFINITY, h.lo),
                s if s == nb + 1 => (h.hi, f64::INFINITY),
                s => h.edges(s - 1),
            };
            let c = h.counts[slot];
            let p = if n > 0.0 { c as f64 / n } else { f64::NAN };
            let w = r - l;
            t.push(layout.times[cell / nv]);
            var.push(layout.vars[cell % nv].clone());
            lo.push(l);
            hi.push(r);
            count.push(c);
            density.push(if w.is_finite() { p / w } else { f64::NAN });
            sem.push(if w.is_finite() {
                (p * (1.0 - p) / n).sqrt() / w
            } else {
                f64::NAN
            });
        }
    }
    table.push("t", ColumnData::F64(t));
    table.push("variable", ColumnData::Str(var));
    table.push("bin_lo", ColumnData::F64(lo));
    table.push("bin_hi", ColumnData::F64(hi));
    table.push("count", ColumnData::U64(count));
    table.push("density", ColumnData::F64(density));
    table.push("sem", ColumnData::F64(sem));
    table
}
