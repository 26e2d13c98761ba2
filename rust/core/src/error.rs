//! The one error type of the core. Every failure a user can cause names the
//! scene key and the offending value; the bindings map each variant to its own
//! exception class, the CLI maps them to exit codes.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value that parses but is not physically or numerically admissible.
    #[error("{key} = {value}: {reason}")]
    Invalid {
        key: String,
        value: String,
        reason: String,
    },
    /// A scene text that is not valid TOML, or does not match the schema
    /// (unknown key, wrong type, missing key).
    #[error("{0}")]
    Parse(String),
    /// A built-in scene or material that does not exist.
    #[error("unknown built-in {kind} '{name}'; available: {available}")]
    UnknownBuiltin {
        kind: &'static str,
        name: String,
        available: String,
    },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The integration left the domain of the model (non-finite state): the
    /// step is too large for the problem's stiffness.
    #[error(
        "path {path} became non-finite at t = {t:e} s ({what}); reduce solver.dt (the explicit viscous stability limit is {limit:e} s)"
    )]
    NonFinite {
        path: u64,
        t: f64,
        what: String,
        limit: f64,
    },
    /// The run was stopped from outside (Ctrl-C).
    #[error("run cancelled")]
    Cancelled,
    /// Failure writing an output table.
    #[error("output {}: {reason}", path.display())]
    Output { path: PathBuf, reason: String },
}

impl Error {
    pub fn invalid(
        key: impl Into<String>,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        Error::Invalid {
            key: key.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// Whether the error is the user's input (exit code 2 in the CLI).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            Error::Invalid { .. }
                | Error::Parse(_)
                | Error::UnknownBuiltin { .. }
                | Error::Io { .. }
        )
    }
}

pub type Result<T> = std::result::Result<T, Error>;
