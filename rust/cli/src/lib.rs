//! The `stochpore` command line, as a library so that the Python wheel can
//! ship the same CLI as a console script. Exit codes: 0 ok, 2 bad input,
//! 1 other failure, 130 interrupted.

pub mod flow;
pub mod sweep;
pub mod write;

use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::path::PathBuf;
use std::time::Duration;
use stochpore_core::ensemble::checkpoint;
use stochpore_core::ensemble::monitor::{run_job_polled, run_polled};
use stochpore_core::ensemble::{ColumnData, Stop, Table, Tables};
use stochpore_core::error::Error;
use stochpore_core::scene::builtin::{BUILTIN_SCENES, builtin_toml};
use stochpore_core::scene::material::builtin_materials;
use stochpore_core::scene::{AnyScene, Var};
use stochpore_core::{Overrides, Plan};

#[derive(Parser, Debug)]
#[command(
    name = "stochpore",
    version,
    about = "Stochastic pore-collapse ensembles (SI units)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scene (a TOML file or a built-in name) and print or write its tables.
    Run {
        /// The scene: a TOML file, or a built-in name (`stochpore scenes` lists them).
        #[arg(value_name = "SCENE")]
        scene: String,
        /// Paths to simulate (a whole number >= 1; 1e5 is accepted) [default: the
        /// scene's ensemble.paths, 1000 if it gives none].
        #[arg(long, value_name = "N", value_parser = paths_arg, allow_hyphen_values = true)]
        paths: Option<u64>,
        /// Seed of the noise (a whole number >= 0): the same seed gives the same
        /// tables [default: the scene's ensemble.seed, 1 if it gives none].
        #[arg(long, value_name = "N", value_parser = seed_arg, allow_hyphen_values = true)]
        seed: Option<u64>,
        /// Worker threads (a whole number >= 1) [default: all cores].
        #[arg(long, value_name = "N", value_parser = threads_arg, allow_hyphen_values = true)]
        threads: Option<u64>,
        /// Paths per parallel work item (>= 1) [default: the scene's ensemble.chunk, 256].
        #[arg(long, value_name = "N", value_parser = chunk_arg, allow_hyphen_values = true)]
        chunk: Option<u64>,
        /// Output file: .csv, .parquet or .json [default: print a summary].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
        /// Save the run's accumulators to FILE now and then (atomically) and
        /// when it ends.
        #[arg(long, value_name = "FILE")]
        checkpoint: Option<PathBuf>,
        /// Least seconds between two checkpoint saves (a number >= 0).
        #[arg(
            long,
            value_name = "SECS",
            default_value_t = 60.0,
            requires = "checkpoint",
            value_parser = seconds_arg,
            allow_hyphen_values = true
        )]
        checkpoint_every: f64,
        /// Continue from the checkpoint FILE (to --paths, which may exceed its paths).
        #[arg(long, requires = "checkpoint")]
        resume: bool,
    },
    /// Run a scene over every combination of --set values; one tidy table
    /// (moments by default) with the parameters as its first columns.
    Sweep {
        /// The scene: a TOML file, or a built-in name (`stochpore scenes` lists them).
        #[arg(value_name = "SCENE")]
        scene: String,
        /// A dotted scene key and its values: --set loading.P=1e9,2e9 (repeatable).
        #[arg(long = "set", value_name = "KEY=V1,V2", required = true)]
        set: Vec<String>,
        /// Paths per point (a whole number >= 1) [default: the scene's ensemble.paths].
        #[arg(long, value_name = "N", value_parser = paths_arg, allow_hyphen_values = true)]
        paths: Option<u64>,
        /// Seed of the noise, the same for every point [default: the scene's ensemble.seed].
        #[arg(long, value_name = "N", value_parser = seed_arg, allow_hyphen_values = true)]
        seed: Option<u64>,
        /// Worker threads (>= 1) [default: all cores].
        #[arg(long, value_name = "N", value_parser = threads_arg, allow_hyphen_values = true)]
        threads: Option<u64>,
        /// Paths per parallel work item (>= 1) [default: the scene's ensemble.chunk].
        #[arg(long, value_name = "N", value_parser = chunk_arg, allow_hyphen_values = true)]
        chunk: Option<u64>,
        /// Output file: .csv, .parquet or .json.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Which table of each run: moments, events or histograms.
        #[arg(long, default_value = "moments", value_parser = ["moments", "events", "histograms"])]
        table: String,
        #[arg(long, short)]
        quiet: bool,
    },
    /// Validate a scene and print its plan.
    Check {
        /// The scene: a TOML file, or a built-in name (`stochpore scenes` lists them).
        #[arg(value_name = "SCENE")]
        scene: String,
        /// Paths to plan for (a whole number >= 1) [default: the scene's ensemble.paths].
        #[arg(long, value_name = "N", value_parser = paths_arg, allow_hyphen_values = true)]
        paths: Option<u64>,
        /// Threads of the memory estimate (>= 1) [default: all cores].
        #[arg(long, value_name = "N", value_parser = threads_arg, allow_hyphen_values = true)]
        threads: Option<u64>,
        /// Print the plan as JSON.
        #[arg(long)]
        json: bool,
    },
    /// List the built-in scenes, or `scenes show NAME` to print one.
    Scenes {
        #[command(subcommand)]
        action: Option<ScenesAction>,
    },
    /// List the built-in materials and their sources.
    Materials,
    /// Benchmarks: `bench work-precision SCENE [--solvers ...]` (error against
    /// wall time per solver, with the numpy Euler-Maruyama baseline, a table
    /// and a PNG) or `bench throughput` (path-steps per second against numpy).
    /// Both run the Python package's report (it needs numpy and matplotlib):
    /// `--help` after the kind lists its options.
    #[command(disable_help_flag = true)]
    Bench {
        #[arg(value_parser = ["work-precision", "throughput"])]
        kind: String,
        /// Arguments of the report.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<OsString>,
    },
}

#[derive(Subcommand, Debug)]
enum ScenesAction {
    /// Print a built-in scene's TOML.
    Show { name: String },
}

/// A count given on the command line: a whole number, written as an
/// integer or as an integral float (`1e5`); what is allowed in the message.
pub fn parse_count(text: &str, least: u64, what: &str) -> Result<u64, String> {
    let t = text.trim().replace('_', "");
    let n = match t.parse::<u64>() {
        Ok(n) => Some(n),
        Err(_) => match t.parse::<f64>() {
            Ok(x) if x.is_finite() && x < 0.0 => {
                return Err(format!("must be {what} >= {least}, not negative"));
            }
            Ok(x) if x.is_finite() && x.fract() != 0.0 => {
                return Err(format!("must be {what} (a whole number >= {least})"));
            }
            Ok(x) => stochpore_core::scene::schema::whole(x),
            Err(_) => None,
        },
    };
    match n {
        Some(n) if n >= least => Ok(n),
        Some(_) => Err(format!("must be {what} >= {least}")),
        None => Err(format!(
            "must be {what} (a whole number >= {least}, e.g. 1000 or 1e5)"
        )),
    }
}

// 0 paths or chunk passes to the plan, which names the scene key
// (`ensemble.paths = 0: must be between 1 and ...`).
fn paths_arg(s: &str) -> Result<u64, String> {
    parse_count(s, 0, "a number of paths").or_else(|_| parse_count(s, 1, "a number of paths"))
}
fn seed_arg(s: &str) -> Result<u64, String> {
    parse_count(s, 0, "a seed")
}
fn threads_arg(s: &str) -> Result<u64, String> {
    parse_count(s, 1, "a number of threads")
}
fn chunk_arg(s: &str) -> Result<u64, String> {
    let what = "a number of paths per work item";
    parse_count(s, 0, what).or_else(|_| parse_count(s, 1, what))
}
fn seconds_arg(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        _ => Err("must be a number of seconds >= 0".into()),
    }
}

/// A clap error in the project's words: a bad value names the flag, the
/// value and what is allowed (no clap internals such as `use '-- -5'`).
fn usage_error(e: &clap::Error) -> Option<String> {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    let ctx = |k| match e.get(k) {
        Some(ContextValue::String(s)) => Some(s.clone()),
        Some(ContextValue::Strings(v)) => Some(v.join(", ")),
        _ => None,
    };
    let flag = |a: String| a.split_whitespace().next().unwrap_or("").to_string();
    match e.kind() {
        ErrorKind::ValueValidation | ErrorKind::InvalidValue => {
            let arg = flag(ctx(ContextKind::InvalidArg)?);
            let value = ctx(ContextKind::InvalidValue).unwrap_or_default();
            let reason = match (e.kind(), ctx(ContextKind::ValidValue)) {
                (ErrorKind::InvalidValue, Some(valid)) => format!("must be one of {valid}"),
                (ErrorKind::InvalidValue, None) => "needs a value".into(),
                _ => {
                    use std::error::Error as _;
                    e.source()
                        .map_or("is not allowed".into(), |s| s.to_string())
                }
            };
            Some(if value.is_empty() {
                format!("{arg}: {reason}")
            } else {
                format!("{arg} = '{value}': {reason}")
            })
        }
        _ => None,
    }
}

pub const EXIT_OK: i32 = 0;
pub const EXIT_FAILURE: i32 = 1;
pub const EXIT_BAD_INPUT: i32 = 2;
pub const EXIT_INTERRUPTED: i32 = 130;

fn threads_or_default(t: Option<u64>) -> usize {
    t.map(|t| t as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Run the CLI on `args` (including the program name). `interrupted` is
/// polled about every 100 ms during a run; when it says true, the run stops.
pub fn main_with(args: Vec<OsString>, interrupted: &mut dyn FnMut() -> bool) -> i32 {
    let sub = args
        .get(1)
        .map(|a| a.to_string_lossy().into_owned())
        .filter(|a| !a.starts_with('-'));
    let help = match &sub {
        Some(c) => format!("stochpore {c} --help"),
        None => "stochpore --help".into(),
    };
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            if !e.use_stderr() {
                let _ = e.print();
                return EXIT_OK;
            }
            match usage_error(&e) {
                Some(m) => eprintln!("stochpore: error: {m} (see `{help}`)"),
                None => {
                    let _ = e.print();
                }
            }
            return EXIT_BAD_INPUT;
        }
    };
    // The report's own exit code (0, 2 for bad input, 1 otherwise).
    if let Command::Bench { kind, args } = &cli.command {
        return bench(kind, args);
    }
    match dispatch(cli, interrupted) {
        Ok(()) => EXIT_OK,
        Err(Error::Cancelled) => {
            eprintln!("stochpore: interrupted");
            EXIT_INTERRUPTED
        }
        Err(e) => {
            eprintln!("stochpore: error: {e}");
            if e.is_bad_input() {
                EXIT_BAD_INPUT
            } else {
                EXIT_FAILURE
            }
        }
    }
}

fn dispatch(cli: Cli, interrupted: &mut dyn FnMut() -> bool) -> stochpore_core::Result<()> {
    match cli.command {
        Command::Run {
            scene,
            paths,
            seed,
            threads,
            chunk,
            out,
            quiet,
            checkpoint,
            checkpoint_every,
            resume,
        } => {
            if let Some(p) = &out {
                write::format_of(p)?;
            }
            if !(checkpoint_every.is_finite() && checkpoint_every >= 0.0) {
                return Err(Error::invalid(
                    "--checkpoint-every",
                    checkpoint_every,
                    "must be a number of seconds >= 0",
                ));
            }
            let name = scene.clone();
            let scene = match AnyScene::load(&scene)? {
                AnyScene::Pore(s) => s,
                AnyScene::Flow(f) => {
                    if let Some(c) = &checkpoint {
                        return Err(Error::invalid(
                            "--checkpoint",
                            c.display(),
                            "model = \"flow\" scenes do not checkpoint yet",
                        ));
                    }
                    let args = flow::RunArgs {
                        overrides: Overrides { paths, seed, chunk },
                        threads: threads_or_default(threads),
                        out,
                        quiet,
                    };
                    return flow::run(f, args, interrupted);
                }
            };
            let plan = Plan::new(&scene, &Overrides { paths, seed, chunk })?;
            plan.check_runnable()?;
            let threads = threads_or_default(threads);
            let info = serde_json::to_value(plan.info(threads)).unwrap_or_default();
            if !quiet {
                for w in &plan.warnings {
                    eprintln!("stochpore: warning: {w}");
                }
            }
            let opts = checkpoint.map(|path| checkpoint::Options {
                path,
                every: Duration::from_secs_f64(checkpoint_every),
                resume,
            });
            let started = std::time::Instant::now();
            let job_plan = plan.clone();
            let outcome = run_job_polled(
                plan.paths,
                move |c| checkpoint::run(&job_plan, threads, c, opts.as_ref()),
                !quiet,
                |h| {
                    let r = h.wait(Duration::from_millis(100));
                    if r.is_none() && interrupted() {
                        return Err(Error::Cancelled);
                    }
                    Ok(r)
                },
            )?;
            let secs = started.elapsed().as_secs_f64();
            let tables = &outcome.tables;
            match out {
                Some(p) => {
                    let mut files = write::write_tables(tables, &info, &p)?;
                    if outcome.stop.target.rows() > 0 {
                        let t = write::sibling(&p, "target");
                        write_table(&outcome.stop.target, &t)?;
                        files.push(t);
                    }
                    if !quiet {
                        for f in files {
                            eprintln!("wrote {}", f.display());
                        }
                    }
                }
                None if !quiet => {
                    print!("{}", summary_of(&name, &plan, tables, threads, secs));
                    print!("{}", stop_line(&outcome.stop));
                }
                None => {}
            }
            Ok(())
        }
        Command::Sweep {
            scene,
            set,
            paths,
            seed,
            threads,
            chunk,
            out,
            table,
            quiet,
        } => {
            if let Some(p) = &out {
                write::format_of(p)?;
            }
            let base = match AnyScene::load(&scene)? {
                AnyScene::Pore(s) => s,
                AnyScene::Flow(_) => {
                    return Err(Error::invalid(
                        "sweep",
                        &scene,
                        "model = \"flow\" scenes cannot be swept yet (pore scenes only)",
                    ));
                }
            };
            let axes = set
                .iter()
                .map(|s| sweep::parse_axis(s))
                .collect::<stochpore_core::Result<Vec<_>>>()?;
            for (i, a) in axes.iter().enumerate() {
                if axes[..i].iter().any(|b| b.key == a.key) {
                    return Err(Error::invalid(
                        format!("--set {}", a.key),
                        &set[i],
                        "is given twice; list all its values in one --set",
                    ));
                }
            }
            let threads = threads_or_default(threads);
            let points = sweep::points(&axes);
            // Every point is checked before any runs: a bad value fails fast.
            let mut plans = Vec::new();
            for p in &points {
                let sets: Vec<(&str, &serde_json::Value)> = axes
                    .iter()
                    .zip(p)
                    .map(|(a, &i)| (a.key.as_str(), &a.values[i]))
                    .collect();
                let sc = sweep::with_value(&base, &sets)?;
                let plan = Plan::new(&sc, &Overrides { paths, seed, chunk })?;
                plan.check_runnable()?;
                plans.push(plan);
            }
            let mut all = Table::default();
            for (i, plan) in plans.into_iter().enumerate() {
                let tables = run_polled(plan, threads, !quiet, |h| {
                    let r = h.wait(Duration::from_millis(100));
                    if r.is_none() && interrupted() {
                        return Err(Error::Cancelled);
                    }
                    Ok(r)
                })?;
                let part = match table.as_str() {
                    "events" => tables.events,
                    "histograms" => tables.histograms,
                    _ => tables.moments,
                };
                let rows = part.rows();
                let mut t = Table::default();
                for ax in axes.iter().enumerate() {
                    t.push(
                        ax.1.key.clone(),
                        sweep::axis_column(ax.1, &vec![points[i][ax.0]; rows]),
                    );
                }
                t.columns.extend(part.columns);
                sweep::append(&mut all, t)?;
                if !quiet {
                    let desc: Vec<String> = axes
                        .iter()
                        .zip(&points[i])
                        .map(|(a, &j)| format!("{}={}", a.key, a.raw[j]))
                        .collect();
                    eprintln!("point {}/{}: {}", i + 1, points.len(), desc.join(" "));
                }
            }
            match out {
                Some(p) => {
                    write_table(&all, &p)?;
                    if !quiet {
                        eprintln!("wrote {} ({} rows)", p.display(), all.rows());
                    }
                }
                None => print!("{}", csv_text(&all)),
            }
            Ok(())
        }
        Command::Check {
            scene,
            paths,
            threads,
            json,
        } => {
            let scene = match AnyScene::load(&scene)? {
                AnyScene::Pore(s) => s,
                AnyScene::Flow(f) => {
                    return flow::check(f, paths, threads_or_default(threads), json);
                }
            };
            let plan = Plan::new(
                &scene,
                &Overrides {
                    paths,
                    ..Default::default()
                },
            )?;
            let info = plan.info(threads_or_default(threads));
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&info).unwrap_or_default()
                );
            } else {
                print!("{}", describe(&plan, &info));
            }
            Ok(())
        }
        Command::Scenes { action: None } => {
            for s in BUILTIN_SCENES {
                println!("{:<12} {}", s.name, s.summary);
            }
            Ok(())
        }
        Command::Scenes {
            action: Some(ScenesAction::Show { name }),
        } => {
            print!("{}", builtin_toml(&name)?);
            Ok(())
        }
        Command::Bench { .. } => unreachable!("main_with runs bench"),
        Command::Materials => {
            print!("{}", materials_table());
            Ok(())
        }
    }
}

/// `x` with `digits` significant digits, plain where that reads well
/// (1903, 0.45, 5765.26) and in exponent form otherwise (5.72e8).
fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    let s = format!("{:.*e}", digits.saturating_sub(1), x);
    let r: f64 = s.parse().unwrap_or(x);
    if (-3..6).contains(&e) {
        format!("{r}")
    } else {
        let (m, ex) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        format!("{m}e{ex}")
    }
}

/// The built-in materials as an aligned table, units in the header.
pub fn materials_table() -> String {
    let head = [
        "name",
        "rho (kg/m^3)",
        "cv (J/(kg K))",
        "Y1 (Pa)",
        "Tm (K)",
        "eta_m (Pa s)",
        "B (K)",
        "source",
    ];
    let f = |x: Option<f64>| x.map_or("-".to_string(), |x| sig(x, 6));
    let rows: Vec<[String; 8]> = builtin_materials()
        .iter()
        .map(|m| {
            let v = &m.values;
            [
                m.name.to_string(),
                f(v.rho),
                f(v.cv),
                f(v.y1),
                f(v.tm),
                f(v.eta_m),
                f(v.b),
                m.source.to_string(),
            ]
        })
        .collect();
    let mut w = head.map(str::len);
    for r in &rows {
        for (i, c) in r.iter().enumerate() {
            w[i] = w[i].max(c.chars().count());
        }
    }
    let fmt = |cells: &[String]| -> String {
        let mut line = String::new();
        for (i, c) in cells.iter().enumerate() {
            let pad = w[i].saturating_sub(c.chars().count());
            match i {
                0 => line.push_str(&format!("{c}{}", " ".repeat(pad))),
                7 => line.push_str(&format!("  {c}")),
                _ => line.push_str(&format!("  {}{c}", " ".repeat(pad))),
            }
        }
        line.trim_end().to_string() + "\n"
    };
    let mut out = fmt(&head.map(String::from));
    for r in &rows {
        out.push_str(&fmt(r));
    }
    out.push_str(
        "units: rho kg/m^3, cv J/(kg K), Y1 Pa, Tm K, eta_m Pa s, B K; \
         Y(T) = Y1 (1 - T/Tm), eta(T) = eta_m exp[B (1/T - 1/Tm)]\n",
    );
    out
}

/// `check`'s note for a dt that is explicitly stable except near collapse.
fn collapse_limit_note(plan: &Plan) -> String {
    let st = &plan.stability;
    format!(
        "the explicit dt limit binds only below a = {:.3e} m ({:.3} a0), near the collapse \
         radius {:.3} a0: the viscous rate 4 eta (1 + x + x^2)/(rho a^2) grows as the pore \
         closes, so any fixed explicit step is exceeded just before collapse. That is expected \
         for a collapsing pore (the path is absorbed at the collapse radius) and does not \
         mean the scene is wrong; adaptive = true (steps halve there) or method = \"implicit\" \
         resolves the last approach",
        st.unstable_below,
        st.unstable_below / plan.model.a0,
        plan.model.a_min / plan.model.a0
    )
}

/// Write one table in the format of `path`'s suffix.
fn write_table(t: &Table, path: &std::path::Path) -> stochpore_core::Result<()> {
    match write::format_of(path)? {
        write::Format::Csv => write::write_csv(t, path),
        write::Format::Parquet => write::write_parquet(t, path),
        write::Format::Json => sweep::write_json(t, path),
    }
}

/// A table as CSV text (what `sweep` prints without --out).
fn csv_text(t: &Table) -> String {
    let mut s = t
        .columns
        .iter()
        .map(|c| c.name.as_str())
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    for r in 0..t.rows() {
        let cells: Vec<String> = t
            .columns
            .iter()
            .map(|c| match &c.data {
                ColumnData::F64(v) => format!("{:e}", v[r]),
                ColumnData::U64(v) => v[r].to_string(),
                ColumnData::Str(v) => v[r].clone(),
            })
            .collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// How a run with a target ended (empty without one).
fn stop_line(stop: &Stop) -> String {
    match stop.target_met {
        None => String::new(),
        Some(met) => format!(
            "target_sem {} after {} paths\n",
            if met {
                "met"
            } else {
                "NOT met (path cap reached)"
            },
            stop.paths
        ),
    }
}

/// The noise model in words, from its JSON form in the plan.
fn describe_noise(n: &serde_json::Value) -> String {
    let kind = n.get("kind").and_then(|k| k.as_str()).unwrap_or("none");
    let num = |k: &str| n.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
    let white = n.get("white").and_then(|w| w.as_bool()).unwrap_or(false);
    let structure = if white { "white" } else { "uniform" };
    match kind {
        "none" => "none (one deterministic path)".into(),
        "uniform" => format!("uniform, sigma0 = {:e} Pa s^0.5", num("sigma")),
        "white" => format!("white, sigma0 = {:e} Pa m^0.5 s^0.5", num("sigma")),
        "constant" if white => format!("white, sigma0 = {:e} Pa m^0.5 s^0.5", num("sigma")),
        "constant" => format!("uniform, sigma0 = {:e} Pa s^0.5", num("sigma")),
        "draft_fd" => format!(
            "draft fluctuation-dissipation ({structure}): c_fd = {:e}, sigma_m = {:e} Pa s^0.5",
            num("c_fd"),
            num("sigma_m")
        ),
        "fdt" => format!(
            "consistent fluctuation-dissipation: theta = {:e} J",
            num("theta")
        ),
        other => other.to_string(),
    }
}

/// The plan as `check` prints it.
pub fn describe(plan: &Plan, info: &stochpore_core::scene::plan::PlanInfo) -> String {
    let mut s = String::new();
    let st = &info.stability;
    let m = &info.material;
    let mut line = |k: &str, v: String| s.push_str(&format!("{k:<22} {v}\n"));
    let variant = serde_json::to_value(info.variant).unwrap_or_default();
    line("variant", variant.as_str().unwrap_or("?").to_string());
    line(
        "state",
        format!("{} values: {}", info.state_size, info.state),
    );
    line(
        "material",
        format!(
            "rho = {} kg/m^3, Y = {:.4e} Pa, eta = {:.4e} Pa s",
            m.rho, m.y, m.eta
        ),
    );
    for r in &info.reasons {
        line("why", r.clone());
    }
    if let Some(t) = &info.thermal_material {
        line(
            "thermal material",
            format!(
                "Y1 = {:.4e} Pa, Tm = {} K, eta_m = {:.4e} Pa s, B = {} K, cv = {} J/(kg K)",
                t.y1, t.tm, t.eta_m, t.b, t.cv
            ),
        );
    }
    line("noise", describe_noise(&info.noise));
    line(
        "solver",
        format!(
            "{:?} (strong order {}, weak order {}, {}); brownian {:?}",
            info.solver, info.strong_order, info.weak_order, info.calculus, info.brownian
        )
        .to_lowercase(),
    );
    line("dt", format!("{:e} s (largest step)", info.dt_max));
    if let Some(r) = &info.dt_rule {
        line("dt chosen", r.clone());
    }
    if let Some(a) = &info.adaptive {
        line(
            "adaptive",
            format!(
                "rtol {:e}, atol {:e} m, dt_min {:e} s ({} halvings at most); steps and \
                 rejected are output variables",
                a.rtol, a.atol, a.dt_min, a.max_level
            ),
        );
    }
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
    if let Some(t) = &plan.scene.ensemble.target_sem {
        let bound = match (t.relative, t.absolute) {
            (Some(r), _) => format!("sem <= {r:e} |mean|"),
            (None, Some(a)) => format!("sem <= {a:e}"),
            (None, None) => "?".into(),
        };
        line(
            "target",
            format!(
                "{bound} in {} cells, checked every {} paths; paths above is the cap",
                plan.target().ok().flatten().map_or(0, |t| t.cells.len()),
                t.batch
            ),
        );
    }
    line(
        "path-steps",
        format!("{:.3e}", info.paths as f64 * info.steps as f64),
    );
    line(
        "memory",
        format!(
            "about {:.1} MiB",
            info.memory_bytes as f64 / (1024.0 * 1024.0)
        ),
    );
    line(
        "collapse threshold",
        format!("P_c = {:.4e} Pa (static, at a0)", plan.p_threshold),
    );
    line("inertial time", format!("{:.3e} s", info.t_inertial));
    line(
        "explicit dt limit",
        format!(
            "{:.3e} s at a0, {:.3e} s at the collapse radius",
            st.dt_limit_at_a0, st.dt_limit_at_collapse
        ),
    );
    // The implicit method takes the viscous term at the new velocity, so the
    // limit above is for reference only.
    if plan.method == stochpore_core::scene::Method::Implicit {
        line(
            "note",
            "the viscous term is implicit: the explicit dt limit does not apply".to_string(),
        );
    } else if st.unstable_below > 0.0 && st.unstable_below <= 2.0 * plan.model.a_min {
        line("note", collapse_limit_note(plan));
    }
    for w in &info.warnings {
        s.push_str(&format!("warning: {w}\n"));
    }
    s
}

fn f64s<'a>(t: &'a stochpore_core::ensemble::Table, name: &str) -> &'a [f64] {
    match t.column(name) {
        Some(ColumnData::F64(v)) => v,
        _ => &[],
    }
}

/// The SI unit and meaning of an output variable, for the summary.
pub fn unit_of(var: &str) -> (&'static str, &'static str) {
    match var {
        "a" => ("m", "pore radius"),
        "v" => ("m/s", "pore wall velocity"),
        "alpha" => ("-", "distension"),
        "b" => ("m", "outer radius"),
        "porosity" => ("-", "porosity a^3/b^3"),
        "P" => ("Pa", "applied pressure"),
        "T_surface" => ("K", "pore-surface temperature"),
        "T_max" => ("K", "hottest shell temperature"),
        "hotspot_radius" => ("m", "outer radius of the hot spot"),
        "heat" => ("J", "heat in the shell, per pore"),
        "kinetic" => ("J", "kinetic energy, per pore"),
        "work" => ("J", "work of the applied pressure, per pore"),
        "balance" => ("J", "work - kinetic - heat, per pore"),
        "noise_work" => ("J", "work of the noise, per pore"),
        "steps" => ("steps", "steps taken per path"),
        "rejected" => ("steps", "rejected adaptive steps per path"),
        _ => ("", ""),
    }
}

/// The time unit that reads best for a window ending at `t_end` (s).
pub fn time_unit(t_end: f64) -> (f64, &'static str) {
    let m = t_end.abs();
    if m < 1e-12 {
        (1e15, "fs")
    } else if m < 1e-9 {
        (1e12, "ps")
    } else if m < 1e-6 {
        (1e9, "ns")
    } else if m < 1e-3 {
        (1e6, "µs")
    } else if m < 1.0 {
        (1e3, "ms")
    } else {
        (1.0, "s")
    }
}

/// A time (s) in `unit` (from `time_unit`), e.g. `0.3 ns`, `1.25 µs`.
pub fn fmt_time(t: f64, unit: (f64, &str)) -> String {
    let x = t * unit.0;
    let digits = if x == 0.0 { 0 } else { 4 };
    let s = format!("{x:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    format!("{s} {}", unit.1)
}

/// A readable digest: each variable at up to six output times, and collapses.
pub fn summary(plan: &Plan, t: &Tables, threads: usize, secs: f64) -> String {
    let name = plan
        .scene
        .description
        .clone()
        .unwrap_or_else(|| "scene".into());
    summary_of(&name, plan, t, threads, secs)
}

/// The digest of a run of the scene `name` (a file or a built-in name): the
/// scene, variant, solver, seed and paths first, then each variable in its
/// unit at up to six output times, the events and the energy balance.
pub fn summary_of(name: &str, plan: &Plan, t: &Tables, threads: usize, secs: f64) -> String {
    let nt = plan.grid.times.len();
    let nv = plan.vars.len();
    let (mean, std) = (f64s(&t.moments, "mean"), f64s(&t.moments, "std"));
    // Adaptive runs count their own steps: mean per path at t_end.
    let counted = |v: Var| {
        plan.vars
            .iter()
            .position(|&x| x == v)
            .map(|vi| mean[(nt - 1) * nv + vi])
    };
    // Richardson runs dt/2 and dt: three base grids' worth of steps.
    let runs = if plan.richardson { 3.0 } else { 1.0 };
    let steps = counted(Var::Steps).unwrap_or(runs * plan.grid.total_steps as f64);
    let tu = time_unit(plan.grid.times[nt - 1]);
    let dt_unit = time_unit(plan.scene.solver.base_dt());
    let variant = serde_json::to_value(plan.variant)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default();
    let solver = format!(
        "{}{}, dt {}{}{}",
        format!("{:?}", plan.method).to_lowercase(),
        if plan.adaptive.is_some() {
            " (adaptive)"
        } else {
            ""
        },
        fmt_time(plan.scene.solver.base_dt(), dt_unit),
        if plan.dt_rule.is_some() {
            " (chosen by the plan)"
        } else {
            ""
        },
        if plan.richardson { ", Richardson" } else { "" }
    );
    let mut s = format!(
        "scene {name}: {variant}, solver {solver}, seed {}, {} paths{}\n",
        plan.seed,
        plan.paths,
        if plan.paths < plan.scene.ensemble.paths {
            format!(
                " (one path stands for the {} asked: no noise)",
                plan.scene.ensemble.paths
            )
        } else {
            String::new()
        }
    );
    s.push_str(&format!(
        "{} paths x {:.0} steps{} on {} threads in {:.2} s ({:.1} ns per path-step)\n",
        plan.paths,
        steps,
        match counted(Var::Rejected) {
            Some(r) => format!(
                " (mean per path; {r:.1} rejected, {} base steps)",
                plan.grid.total_steps
            ),
            None if plan.richardson => " (Richardson: at dt/2 and at dt)".into(),
            None => String::new(),
        },
        threads,
        secs,
        secs * 1e9 / (plan.paths as f64 * steps).max(1.0)
    ));
    let picks: Vec<usize> = if nt <= 6 {
        (0..nt).collect()
    } else {
        (0..6).map(|i| i * (nt - 1) / 5).collect()
    };
    let qnames: Vec<String> = plan
        .quantiles
        .iter()
        .map(|&q| stochpore_core::ensemble::quantile_column(q))
        .collect();
    for (vi, var) in plan.vars.iter().enumerate() {
        let (unit, meaning) = unit_of(var.name());
        s.push_str(&format!(
            "\n{:<12} {:>12} {:>12}",
            var.name(),
            "mean",
            "std"
        ));
        for q in &qnames {
            s.push_str(&format!(" {q:>12}"));
        }
        match (unit, meaning) {
            ("", _) => {}
            ("-", m) => s.push_str(&format!("   (dimensionless: {m})")),
            (u, m) => s.push_str(&format!("   (in {u}: {m})")),
        }
        s.push('\n');
        for &k in &picks {
            let r = k * nv + vi;
            s.push_str(&format!(
                "t = {:<8} {:>12.5e} {:>12.5e}",
                fmt_time(plan.grid.times[k], tu),
                mean[r],
                std[r]
            ));
            for q in &qnames {
                s.push_str(&format!(" {:>12.5e}", f64s(&t.moments, q)[r]));
            }
            s.push('\n');
        }
    }
    let (frac, sem) = (f64s(&t.events, "fraction"), f64s(&t.events, "sem"));
    let (events, hit) = (strs(&t.events, "event"), f64s(&t.events, "t_hit_mean"));
    s.push('\n');
    // Rows run over the output times per event: the last of each block is t_end.
    for r in (nt - 1..events.len()).step_by(nt) {
        s.push_str(&format!(
            "{} by t_end = {:.4e} s: {:.4} (sem {:.2e}), mean hitting time {:.4e} s\n",
            events[r],
            plan.grid.times[nt - 1],
            frac[r],
            sem[r],
            hit[r]
        ));
    }
    if let (Some(b), Some(w)) = (
        rows_for(t, "balance").last().copied(),
        rows_for(t, "work").last().copied(),
    ) {
        let mean = f64s(&t.moments, "mean");
        let terms = if rows_for(t, "noise_work").is_empty() {
            "work"
        } else {
            "work + noise_work"
        };
        s.push_str(&format!(
            "energy balance at t_end: mean({terms} - kinetic - heat) = {:.4e} J ({:.3e} of the mean work)\n",
            mean[b],
            mean[b] / mean[w]
        ));
    }
    s
}

/// Rows of the moments table of one variable, in time order.
fn rows_for(t: &Tables, var: &str) -> Vec<usize> {
    strs(&t.moments, "variable")
        .iter()
        .enumerate()
        .filter(|(_, v)| *v == var)
        .map(|(i, _)| i)
        .collect()
}

fn strs<'a>(t: &'a stochpore_core::ensemble::Table, name: &str) -> &'a [String] {
    match t.column(name) {
        Some(ColumnData::Str(v)) => v,
        _ => &[],
    }
}

/// Run a benchmark report of the Python package in the interpreter named by
/// STOCHPORE_PYTHON (the console script sets it to itself), else python3.
fn bench(kind: &str, args: &[OsString]) -> i32 {
    let python = std::env::var_os("STOCHPORE_PYTHON").unwrap_or_else(|| "python3".into());
    let module = match kind {
        "work-precision" => "stochpore.work_precision",
        _ => "stochpore.bench",
    };
    // `-c`, not `-m`: the package imports the module, which `-m` would run twice.
    let code = format!("import sys; from {module} import main; sys.exit(main())");
    match std::process::Command::new(&python)
        .arg("-c")
        .arg(&code)
        .args(args)
        .status()
    {
        Ok(status) => status.code().unwrap_or(EXIT_FAILURE),
        Err(e) => {
            eprintln!(
                "stochpore: bench {kind} runs {module} in `{}` (the Python package, with numpy \
                 and matplotlib): {e}. Install it with `pip install .` or set STOCHPORE_PYTHON",
                python.to_string_lossy()
            );
            EXIT_FAILURE
        }
    }
}
