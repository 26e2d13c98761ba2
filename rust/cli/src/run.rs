//! `stochpore run`: one path for both models. A scene is planned, its
//! warnings shown, run with Ctrl-C polling, and its tables written or
//! summarised; only the planning and the extra table (the pore's target, the
//! flow rule's work windows) depend on the model.

use crate::args::Ensemble;
use crate::write;
use clap::Args;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use stochpore_core::ensemble::Job as _;
use stochpore_core::ensemble::monitor::{RunHandle, run_job_polled};
use stochpore_core::ensemble::{Table, Tables, checkpoint};
use stochpore_core::error::{Error, Result};
use stochpore_core::report;
use stochpore_core::scene::AnyScene;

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

/// A planned run of either model: the core's.
pub use stochpore_core::scene::any_plan::AnyPlan as Job;

/// The plan as `check` prints it.
pub fn describe(job: &Job, threads: usize) -> String {
    match job {
        Job::Pore(p) => report::describe(p, &p.info(threads)),
        Job::Flow(p) => report::describe_flow(&p.info(threads)),
    }
}

/// What a finished run leaves: its tables, the model's extra table, and the
/// digest `run` prints without --out.
struct Done {
    tables: Tables,
    target: Table,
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
    // The check's plan, with the run's overrides: the scene plans once.
    let job = AnyScene::load_planned(&a.ens.scene)?
        .1
        .overridden(&a.ens.overrides())?;
    job.check_runnable()?;
    let threads = a.ens.threads();
    let info = job.info_json(threads);
    if !a.quiet {
        for w in job.warnings() {
            eprintln!("stochpore: warning: {w}");
        }
    }
    let started = Instant::now();
    let opts = a.checkpoint.clone().map(|path| checkpoint::Options {
        path,
        every: Duration::from_secs_f64(a.checkpoint_every),
        resume: a.resume,
    });
    let job_plan = job.clone();
    let o = run_job_polled(
        job.paths(),
        move |c| checkpoint::run(&job_plan, threads, c, opts.as_ref()),
        !a.quiet,
        poll(interrupted),
    )?;
    let secs = started.elapsed().as_secs_f64();
    let mut summary = match &job {
        Job::Pore(plan) => report::summary(&a.ens.scene, plan, &o.tables, threads, secs),
        Job::Flow(plan) => report::flow_summary(plan, &o.tables, &o.tables.work, threads, secs),
    };
    summary.push_str(&report::stop_line(&o.stop));
    let done = Done {
        tables: o.tables,
        target: o.stop.target,
        summary,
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
                        ("work", &t.work),
                        ("target", &done.target),
                        ("levels", &t.levels),
                        ("mlmc", &t.mlmc),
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
        None if !a.quiet => out!("{}", done.summary),
        None => {}
    }
    Ok(())
}
