//! `stochpore sweep`: a scene run over the cartesian product of parameter
//! values given as `--set section.key=v1,v2,...` (expanded by the core's
//! `sweep`, as `stochpore.sweep` is), gathered into one tidy table whose first
//! columns are the parameters.

use crate::args::Ensemble;
use crate::run::{Job, poll};
use crate::write;
use clap::Args;
use serde_json::Value;
use std::path::PathBuf;
use stochpore_core::ensemble::Job as _;
use stochpore_core::ensemble::monitor::run_polled;
use stochpore_core::ensemble::{Column, ColumnData, Table};
use stochpore_core::error::{Error, Result};
use stochpore_core::scene::AnyScene;
use stochpore_core::sweep::{Axis, expand, parse_axis};

#[derive(Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    pub ens: Ensemble,
    /// A dotted scene key and its values: --set loading.P=1e9,2e9 (repeatable).
    #[arg(long = "set", value_name = "KEY=V1,V2", required = true)]
    pub set: Vec<String>,
    /// Output file: .csv, .parquet or .json [default: CSV on stdout].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Which table of each run: moments, events or histograms.
    #[arg(long, default_value = "moments", value_parser = ["moments", "events", "histograms"])]
    pub table: String,
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn sweep(a: SweepArgs, interrupted: &mut dyn FnMut() -> bool) -> Result<()> {
    if let Some(p) = &a.out {
        write::format_of(p)?;
    }
    let base = AnyScene::load(&a.ens.scene)?;
    let flow = matches!(base, AnyScene::Flow(_));
    let axes = a
        .set
        .iter()
        .map(|s| parse_axis(s))
        .collect::<Result<Vec<_>>>()?;
    let base = serde_json::to_value(&base)
        .map_err(|e| Error::invalid("scene", "<scene>", e.to_string()))?;
    // Every point is checked before any runs: a bad value fails fast.
    let mut plans = Vec::new();
    for (point, doc) in expand(&base, &axes)? {
        let scene = if flow {
            let scene = stochpore_core::flow::scene::FlowScene::from_deserializer(doc)?;
            stochpore_core::flow::validate::resolve(&scene)?;
            AnyScene::Flow(scene)
        } else {
            let scene = stochpore_core::scene::parse::from_deserializer(doc)?;
            stochpore_core::scene::validate::validate(&scene)?;
            AnyScene::Pore(scene)
        };
        let plan = Job::new(&scene, &a.ens.overrides())?;
        plan.check_runnable()?;
        plans.push((point, plan));
    }
    let threads = a.ens.threads();
    let total = plans.len();
    let mut all = Table::default();
    for (i, (point, plan)) in plans.into_iter().enumerate() {
        let tables = run_polled(plan, threads, !a.quiet, poll(&mut *interrupted))?;
        let part = match a.table.as_str() {
            "events" => tables.events,
            "histograms" => tables.histograms,
            _ => tables.moments,
        };
        let rows = part.rows();
        let mut t = Table::default();
        for (ax, &j) in axes.iter().zip(&point) {
            t.push(ax.key.clone(), axis_column(ax, &vec![j; rows]));
        }
        t.columns.extend(part.columns);
        append(&mut all, t)?;
        if !a.quiet {
            let desc: Vec<String> = axes
                .iter()
                .zip(&point)
                .map(|(ax, &j)| format!("{}={}", ax.key, ax.raw[j]))
                .collect();
            eprintln!("point {}/{total}: {}", i + 1, desc.join(" "));
        }
    }
    match &a.out {
        Some(p) => {
            write::write_table(&all, p)?;
            if !a.quiet {
                eprintln!("wrote {} ({} rows)", p.display(), all.rows());
            }
        }
        None => out!("{}", write::csv_text(&all)),
    }
    Ok(())
}

/// The parameter column of one axis: f64 when every value is a number,
/// else the values as written.
fn axis_column(ax: &Axis, picks: &[usize]) -> ColumnData {
    if ax.values.iter().all(Value::is_number) {
        ColumnData::F64(
            picks
                .iter()
                .map(|&i| ax.values[i].as_f64().unwrap_or(f64::NAN))
                .collect(),
        )
    } else {
        ColumnData::Str(picks.iter().map(|&i| ax.raw[i].clone()).collect())
    }
}

/// Append `t`'s rows to `all` (which starts empty); the columns must match.
fn append(all: &mut Table, t: Table) -> Result<()> {
    if all.columns.is_empty() {
        *all = t;
        return Ok(());
    }
    let names = |t: &Table| t.columns.iter().map(|c| c.name.clone()).collect::<Vec<_>>();
    if names(all) != names(&t) {
        return Err(Error::invalid(
            "--set",
            names(&t).join(","),
            format!(
                "the sweep points give different columns ({}); sweep keys that keep the \
                 output layout",
                names(all).join(",")
            ),
        ));
    }
    for (Column { data: a, .. }, Column { data: b, .. }) in all.columns.iter_mut().zip(t.columns) {
        match (a, b) {
            (ColumnData::F64(a), ColumnData::F64(b)) => a.extend(b),
            (ColumnData::U64(a), ColumnData::U64(b)) => a.extend(b),
            (ColumnData::Str(a), ColumnData::Str(b)) => a.extend(b),
            _ => {
                return Err(Error::invalid(
                    "--set",
                    "<columns>",
                    "column types differ between sweep points",
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_values_name_the_key() {
        let base = serde_json::to_value(stochpore_core::Scene::load("iso-bench").unwrap()).unwrap();
        for (spec, key) in [
            ("loading.Px=1e9", "loading.Px"),
            ("geometry.a0=-1", "geometry.a0"),
        ] {
            let axes = [parse_axis(spec).unwrap()];
            let (_, doc) = expand(&base, &axes).unwrap().remove(0);
            let e = stochpore_core::scene::parse::from_deserializer(doc)
                .and_then(|s| stochpore_core::scene::validate::validate(&s))
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "{e}");
        }
    }
}
