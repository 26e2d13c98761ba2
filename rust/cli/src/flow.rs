//! `run` and `check` of `model = "flow"` scenes: the same options, exit
//! codes and files as the pore model, plus the work table
//! (FILE_STEM.work.EXT, or "work" in a JSON file) when the scene has work
//! windows.

use crate::write;
use std::path::PathBuf;
use std::time::Duration;
use stochpore_core::Overrides;
use stochpore_core::ensemble::monitor::run_job_polled;
use stochpore_core::ensemble::{ColumnData, Table, Tables};
use stochpore_core::error::{Error, Result};
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::flow::sampler::{finish, run as run_flow};
use stochpore_core::flow::scene::FlowScene;

pub struct RunArgs {
    pub overrides: Overrides,
    pub threads: usize,
    pub out: Option<PathBuf>,
    pub quiet: bool,
}

pub fn run(scene: FlowScene, a: RunArgs, interrupted: &mut dyn FnMut() -> bool) -> Result<()> {
    let plan = FlowPlan::new(&scene, &a.overrides)?;
    plan.check_runnable()?;
    let info = serde_json::to_value(plan.info(a.threads)).unwrap_or_default();
    if !a.quiet {
        for w in &plan.warnings {
            eprintln!("stochpore: warning: {w}");
        }
    }
    let started = std::time::Instant::now();
    let job = plan.clone();
    let threads = a.threads;
    let tables = run_job_polled(
        plan.paths,
        move |c| run_flow(&job, threads, c),
        !a.quiet,
        |h| {
            let r = h.wait(Duration::from_millis(100));
            if r.is_none() && interrupted() {
                return Err(Error::Cancelled);
            }
            Ok(r)
        },
    )?;
    let secs = started.elapsed().as_secs_f64();
    let (tables, work) = finish(&plan, tables);
    match a.out {
        Some(p) => {
            let mut files = write::write_tables(&tables, &info, &p)?;
            if work.rows() > 0 {
                match write::format_of(&p)? {
                    write::Format::Json => add_json_work(&p, &work)?,
                    write::Format::Csv => {
                        let w = write::sibling(&p, "work");
                        write::write_csv(&work, &w)?;
                        files.push(w);
                    }
                    write::Format::Parquet => {
                        let w = write::sibling(&p, "work");
                        write::write_parquet(&work, &w)?;
                        files.push(w);
                    }
                }
            }
            if !a.quiet {
                for f in files {
                    eprintln!("wrote {}", f.display());
                }
            }
        }
        None if !a.quiet => print!("{}", summary(&plan, &tables, &work, a.threads, secs)),
        None => {}
    }
    Ok(())
}

fn add_json_work(path: &std::path::Path, work: &Table) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| Error::Output {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(&e))?;
    let mut doc: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(&e))?;
    let mut m = serde_json::Map::new();
    for c in &work.columns {
        let v = match &c.data {
            ColumnData::F64(v) => serde_json::json!(v),
            ColumnData::U64(v) => serde_json::json!(v),
            ColumnData::Str(v) => serde_json::json!(v),
        };
        m.insert(c.name.clone(), v);
    }
    doc["work"] = serde_json::Value::Object(m);
    let text = serde_json::to_string_pretty(&doc).map_err(|e| err(&e))?;
    std::fs::write(path, text).map_err(|e| err(&e))
}

pub fn check(scene: FlowScene, paths: Option<u64>, threads: usize, json: bool) -> Result<()> {
    let plan = FlowPlan::new(
        &scene,
        &Overrides {
            paths,
            ..Default::default()
        },
    )?;
    let info = plan.info(threads);
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&info).unwrap_or_default()
        );
        return Ok(());
    }
    let mut s = String::new();
    let mut line = |k: &str, v: String| s.push_str(&format!("{k:<22} {v}\n"));
    line("model", format!("flow ({})", info.variant));
    line("control", info.control.to_string());
    line(
        "yield",
        serde_json::to_string(&info.yield_surface).unwrap_or_default(),
    );
    line(
        "potential",
        serde_json::to_string(&info.potential).unwrap_or_default(),
    );
    line(
        "perzyna",
        format!(
            "eta_v = {:e} s, m = {}, f_ref = {:e} Pa",
            info.perzyna.eta_v, info.perzyna.m, info.perzyna.f_ref
        ),
    );
    line(
        "noise",
        match &info.noise {
            None => "none (one deterministic path)".to_string(),
            Some(n) => serde_json::to_string(n).unwrap_or_default(),
        },
    );
    line(
        "solver",
        format!("{:?} (strong order {})", info.solver, info.strong_order).to_lowercase(),
    );
    line("dt", format!("{:e} s (largest step)", info.dt_max));
    line(
        "steps",
        format!(
            "{} per path over {} output times",
            info.steps, info.output_times
        ),
    );
    line(
        "paths",
        format!(
            "{} simulated ({} requested), seed {}, chunk {}",
            info.paths, info.paths_requested, info.seed, info.chunk
        ),
    );
    line(
        "explicit dt limit",
        format!(
            "{:.3e} s (stiffness rate {:.3e} 1/s)",
            info.stability.dt_limit, info.stability.stiffness_rate
        ),
    );
    line("variables", info.variables.join(", "));
    for w in &info.warnings {
        s.push_str(&format!("warning: {w}\n"));
    }
    print!("{s}");
    Ok(())
}

fn f64s<'a>(t: &'a Table, name: &str) -> &'a [f64] {
    match t.column(name) {
        Some(ColumnData::F64(v)) => v,
        _ => &[],
    }
}

/// Each variable at up to six output times, then the work table.
fn summary(plan: &FlowPlan, t: &Tables, work: &Table, threads: usize, secs: f64) -> String {
    let mut s = format!(
        "{} paths x {} steps on {} threads in {:.2} s ({:.1} ns per path-step)\n",
        plan.paths,
        plan.total_steps,
        threads,
        secs,
        secs * 1e9 / (plan.paths as f64 * plan.total_steps as f64).max(1.0)
    );
    let nt = plan.times.len();
    let nv = plan.var_names.len();
    let picks: Vec<usize> = if nt <= 6 {
        (0..nt).collect()
    } else {
        (0..6).map(|i| i * (nt - 1) / 5).collect()
    };
    let (mean, std) = (f64s(&t.moments, "mean"), f64s(&t.moments, "std"));
    for (vi, name) in plan.var_names.iter().enumerate() {
        s.push_str(&format!("\n{name:<14} {:>13} {:>13}\n", "mean", "std"));
        for &k in &picks {
            let r = k * nv + vi;
            s.push_str(&format!(
                "t={:<12.4e} {:>13.5e} {:>13.5e}\n",
                plan.times[k], mean[r], std[r]
            ));
        }
    }
    if work.rows() > 0 {
        s.push_str(&format!(
            "\n{:>10} {:>10} {:>9} {:>9} {:>12} {:>11}\n",
            "t", "window", "p_neg", "sem", "ft_slope", "sem"
        ));
        let cols = [
            "t",
            "window",
            "p_neg",
            "p_neg_sem",
            "ft_slope",
            "ft_slope_sem",
        ];
        let c: Vec<&[f64]> = cols.iter().map(|n| f64s(work, n)).collect();
        for (i, t) in c[0].iter().enumerate() {
            s.push_str(&format!(
                "{:>10.4e} {:>10.4e} {:>9.4} {:>9.2e} {:>12.4e} {:>11.2e}\n",
                t, c[1][i], c[2][i], c[3][i], c[4][i], c[5][i]
            ));
        }
    }
    s
}
