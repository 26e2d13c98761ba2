//! Flag values shared by the subcommands, checked in the words of scene keys:
//! the flag, the value and what is allowed.

use clap::Args;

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
pub fn paths_arg(s: &str) -> Result<u64, String> {
    parse_count(s, 0, "a number of paths").or_else(|_| parse_count(s, 1, "a number of paths"))
}
pub fn seed_arg(s: &str) -> Result<u64, String> {
    parse_count(s, 0, "a seed")
}
pub fn threads_arg(s: &str) -> Result<u64, String> {
    parse_count(s, 1, "a number of threads")
}
pub fn chunk_arg(s: &str) -> Result<u64, String> {
    let what = "a number of paths per work item";
    parse_count(s, 0, what).or_else(|_| parse_count(s, 1, what))
}
pub fn seconds_arg(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        _ => Err("must be a number of seconds >= 0".into()),
    }
}

/// What every run takes: the scene, the ensemble overrides and the threads.
#[derive(Args, Debug)]
pub struct Ensemble {
    /// The scene: a TOML file, or a built-in name (`stochpore scenes` lists them).
    #[arg(value_name = "SCENE")]
    pub scene: String,
    /// Paths to simulate (a whole number >= 1; 1e5 is accepted) [default: the
    /// scene's ensemble.paths, 1000 if it gives none].
    #[arg(long, value_name = "N", value_parser = paths_arg, allow_hyphen_values = true)]
    pub paths: Option<u64>,
    /// Seed of the noise (a whole number >= 0): the same seed gives the same
    /// tables [default: the scene's ensemble.seed, 1 if it gives none].
    #[arg(long, value_name = "N", value_parser = seed_arg, allow_hyphen_values = true)]
    pub seed: Option<u64>,
    /// Worker threads (a whole number >= 1) [default: all cores].
    #[arg(long, value_name = "N", value_parser = threads_arg, allow_hyphen_values = true)]
    pub threads: Option<u64>,
    /// Most paths per parallel work item (>= 1; smaller runs split finer so every thread has work) [default: the scene's ensemble.chunk, 1024].
    #[arg(long, value_name = "N", value_parser = chunk_arg, allow_hyphen_values = true)]
    pub chunk: Option<u64>,
}

impl Ensemble {
    pub fn overrides(&self) -> stochpore_core::Overrides {
        stochpore_core::Overrides {
            paths: self.paths,
            seed: self.seed,
            chunk: self.chunk,
        }
    }

    pub fn threads(&self) -> usize {
        threads_or_default(self.threads)
    }
}

pub fn threads_or_default(t: Option<u64>) -> usize {
    t.map(|t| t as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// A clap error in the project's words: a bad value names the flag, the
/// value and what is allowed (no clap internals such as `use '-- -5'`).
pub fn usage_error(e: &clap::Error) -> Option<String> {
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
