//! `stochpore run`: one path for both models. A scene is planned, its
//! warnings shown, run with Ctrl-C polling, and its tables written or
//! summarised; only the planning and the extra table (the pore's target, the
//! flow rule's work windows) depend on the model.

use crate::args::Ensemble;
use crate::write;
use clap::Args;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use stochpore_core::ensemble::monitor::{RunHandle, run_job_polled};
use stochpore_core::ensemble::{Table, Tables, checkpoint};
use stochpore_core::error::{Error, Result};
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::scene::AnyScene;
use stochpore_core::{Overrides, Plan, report};

#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub ens: Ensemble,
    /// Output file: .csv, .parquet or .json [default: print a summary].
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// No progress bar and no summary.
    #[arg(long, short)]
    pub quiet: bool,
    /// Save the run's accumulators to FILE now and then (atomically) and
    /// when it ends.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Least seconds between two checkpoint saves (a number >= 0).
    #[arg(
        long,
        value_name = "SECS",
        default_value_t = 60.0,
        requires = "checkpoint",
        value_parser = crate::args::seconds_arg,
        allow_hyphen_values = true
    )]
    pub checkpoint_every: f64,
    /// Continue from the checkpoint FILE (to --paths, which may exceed its paths).
    #[arg(long, requires = "checkpoint")]
    pub resume: bool,
}

/// A planned run of either model.
// One lives per run: boxing the larger plan would buy nothing.
#[allow(clippy::large_enum_variant)]
pub enum Job {
    Pore(Plan),
    Flow(FlowPlan),
}

impl Job {
    pub fn new(scene: &AnyScene, o: &Overrides) -> Result<Job> {
        Ok(match scene {
            AnyScene::Pore(s) => Job::Pore(Plan::new(s, o)?),
            AnyScene::Flow(f) => Job::Flow(FlowPlan::new(f, o)?),
        })
    }

    pub fn check_runnable(&self) -> Result<()> {
        match self {
            Job::Pore(p) => p.check_runnable(),
            Job::Flow(p) => p.check_runnable(),
        }
    }

    pub fn paths(&self) -> u64 {
        match self {
            Job::Pore(p) => p.paths,
            Job::Flow(p) => p.paths,
        }
    }

    /// Fixed steps per path (adaptive pore runs count theirs in the tables).
    pub fn steps(&self) -> f64 {
        match self {
            Job::Pore(p) => (if p.richardson { 3 } else { 1 } * p.grid.total_steps) as f64,
            Job::Flow(p) => p.total_steps as f64,
        }
    }

    pub fn warnings(&self) -> &[String] {
        match self {
            Job::Pore(p) => &p.warnings,
            Job::Flow(p) => &p.warnings,
        }
    }

    pub fn info(&self, threads: usize) -> serde_json::Value {
        match self {
            Job::Pore(p) => serde_json::to_value(p.info(threads)),
            Job::Flow(p) => serde_json::to_value(p.info(threads)),
        }
        .unwrap_or_default()
    }

    /// The plan as `check` prints it.
    pub fn describe(&self, threads: usize) -> String {
        match self {
            Job::Pore(p) => report::describe(p, &p.info(threads)),
            Job::Flow(p) => report::describe_flow(&p.info(threads)),
        }
    }
}

/// What a finished run leaves: its tables, the model's extra table, and the
/// digest `run` prints without --out.
struct Done {
    tables: Tables,
    extra: (&'static str, Table),
    summary: String,
}

/// The poll of a run in the background: wait up to 100 ms, then ask whether
/// the user interrupted.
pub fn poll<T: Send + 'static>(
    interrupted: &mut dyn FnMut() -> bool,
) -> impl FnMut(&mut RunHandle<T>) -> Result<Option<Result<T>>> + '_ {
    move |h| {
        let r = h.wait(Duration::from_millis(100));
        if r.is_none() && interrupted() {
            return Err(Error::Cancelled);
        }
        Ok(r)
    }
}

pub fn run(a: RunArgs, interrupted: &mut dyn FnMut() -> bool) -> Result<()> {
    if let Some(p) = &a.out {
        write::format_of(p)?;
    }
    let scene = AnyScene::load(&a.ens.scene)?;
    if let (AnyScene::Flow(_), Some(c)) = (&scene, &a.checkpoint) {
        return Err(Error::invalid(
            "--checkpoint",
            c.display(),
            "model = \"flow\" scenes do not checkpoint yet",
        ));
    }
    let job = Job::new(&scene, &a.ens.overrides())?;
    job.check_runnable()?;
    let threads = a.ens.threads();
    let info = job.info(threads);
    if !a.quiet {
        for w in job.warnings() {
            eprintln!("stochpore: warning: {w}");
        }
    }
    let started = Instant::now();
    let progress = !a.quiet;
    let done = match job {
        Job::Pore(plan) => {
            let opts = a.checkpoint.clone().map(|path| checkpoint::Options {
                path,
                every: Duration::from_secs_f64(a.checkpoint_every),
                resume: a.resume,
            });
            let job_plan = plan.clone();
            let o = run_job_polled(
                plan.paths,
                move |c| checkpoint::run(&job_plan, threads, c, opts.as_ref()),
                progress,
                poll(interrupted),
            )?;
            let secs = started.elapsed().as_secs_f64();
            let mut summary = report::summary(&a.ens.scene, &plan, &o.tables, threads, secs);
            summary.push_str(&report::stop_line(&o.stop));
            Done {
                tables: o.tables,
                extra: ("target", o.stop.target),
                summary,
            }
        }
        Job::Flow(plan) => {
            let job_plan = plan.clone();
            let tables = run_job_polled(
                plan.paths,
                move |c| stochpore_core::flow::sampler::run(&job_plan, threads, c),
                progress,
                poll(interrupted),
            )?;
            let secs = started.elapsed().as_secs_f64();
            let (tables, work) = stochpore_core::flow::sampler::finish(&plan, tables);
            let summary = report::flow_summary(&plan, &tables, &work, threads, secs);
            Done {
                tables,
                extra: ("work", work),
                summary,
            }
        }
    };
    match &a.out {
        Some(p) => {
            let t = &done.tables;
            let files = write::write(
                &write::Tables {
                    plan: Some(&info),
                    parts: vec![
                        ("moments", &t.moments),
                        ("events", &t.events),
                        ("paths", &t.paths),
                        ("histograms", &t.histograms),
                        ("profiles", &t.profiles),
                        (done.extra.0, &done.extra.1),
                    ],
                    always: 5,
                },
                p,
            )?;
            if !a.quiet {
                for f in files {
                    eprintln!("wrote {}", f.display());
                }
            }
        }
        None if !a.quiet => print!("{}", done.summary),
        None => {}
    }
    Ok(())
}
