//! The `stochpore` command line, one module per subcommand. Exit codes: 0 ok,
//! 2 bad input, 1 other failure, 130 interrupted. The text it prints (plans,
//! summaries, the materials table) is the core's `report`, which the Python
//! package's console script prints too.

/// `print!` that stops quietly when stdout is closed (`stochpore sweep ... |
/// head`): a broken pipe is not an error of the run.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

/// `println!` the same way.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

pub mod args;
pub mod bench;
pub mod bench_mlmc;
pub mod check;
pub mod run;
pub mod scenes;
pub mod sweep;
pub mod write;

pub use args::parse_count;
pub use stochpore_core::report::{fmt_time, materials_table, time_unit, unit_of};

use clap::{Parser, Subcommand};
use std::ffi::OsString;
use stochpore_core::error::Error;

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
    Run(run::RunArgs),
    /// Run a scene over every combination of --set values; one tidy table
    /// (moments by default) with the parameters as its first columns.
    Sweep(sweep::SweepArgs),
    /// Validate a scene and print its plan.
    Check(check::CheckArgs),
    /// List the built-in scenes, or `scenes show NAME` to print one.
    Scenes {
        #[command(subcommand)]
        action: Option<scenes::ScenesAction>,
    },
    /// List the built-in materials and their sources.
    Materials,
    /// Time the engine on a scene: `bench throughput SCENE` prints ns per
    /// path-step at one thread and at all cores.
    Bench(bench::BenchArgs),
}

pub const EXIT_OK: i32 = 0;
pub const EXIT_FAILURE: i32 = 1;
pub const EXIT_BAD_INPUT: i32 = 2;
pub const EXIT_INTERRUPTED: i32 = 130;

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
            match args::usage_error(&e) {
                Some(m) => eprintln!("stochpore: error: {m} (see `{help}`)"),
                None => {
                    let _ = e.print();
                }
            }
            return EXIT_BAD_INPUT;
        }
    };
    let done = match cli.command {
        Command::Run(a) => run::run(a, interrupted),
        Command::Sweep(a) => sweep::sweep(a, interrupted),
        Command::Check(a) => check::check(a),
        Command::Scenes { action } => scenes::scenes(action),
        Command::Materials => scenes::materials(),
        Command::Bench(a) => bench::bench(a),
    };
    match done {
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
