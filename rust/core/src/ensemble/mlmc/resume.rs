//! Checkpoints of an MLMC run: its state after each round, sealed like a
//! plain run's checkpoint (`checkpoint::seal`: magic, version, checksum)
//! with its own kind and the scene fingerprint. Resuming continues the
//! rounds where the file left them, so the tables are bitwise those of one
//! uninterrupted run; a finished run's file gives its tables again.

use super::super::Outcome;
use super::super::accum::{Kind, decode, encode};
use super::super::checkpoint::{Options, seal, unseal};
use super::super::job::Job;
use super::super::monitor::Control;
use super::Spec;
use super::driver::{State, run_with};
use crate::error::{Error, Result};
use std::path::Path;
use std::time::Instant;

fn io(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The state as file bytes, for a scene of `fingerprint`.
pub fn to_bytes(fingerprint: u64, st: &State) -> Vec<u8> {
    seal(&encode(Kind::MlmcState, fingerprint, st))
}

/// The state in file bytes made for `job`'s scene; `what` names the file.
pub fn from_bytes<J: Job>(bytes: &[u8], job: &J, what: &str) -> Result<State> {
    let (fp, st): (u64, State) = decode(unseal(bytes, what)?, Kind::MlmcState, what)?;
    let want = job.fingerprint();
    if fp != want {
        return Err(Error::invalid(
            what,
            format!("fingerprint {fp:016x}"),
            format!(
                "was written for another scene (this one is {want:016x}); an MLMC run resumes \
                 only with the scene, seed and target it was started with"
            ),
        ));
    }
    Ok(st)
}

/// Write the state atomically (temporary file beside it, synced, renamed).
pub fn save(path: &Path, fingerprint: u64, st: &State) -> Result<()> {
    crate::ensemble::checkpoint::write_atomic(path, &to_bytes(fingerprint, st))
}

/// The state saved at `path` for `job`.
pub fn load<J: Job>(path: &Path, job: &J) -> Result<State> {
    let bytes = std::fs::read(path).map_err(|e| io(path, e))?;
    from_bytes(&bytes, job, &format!("checkpoint {}", path.display()))
}

/// Samples held by an MLMC checkpoint's bytes and its fingerprint, if it
/// is one (None: another kind of file).
pub fn peek(bytes: &[u8], what: &str) -> Option<Result<(u64, u64)>> {
    let payload = unseal(bytes, what).ok()?;
    // The kind byte follows the accumulator magic and version.
    if payload.get(10) != Some(&(Kind::MlmcState as u8)) {
        return None;
    }
    Some(decode(payload, Kind::MlmcState, what).map(|(fp, st): (u64, State)| (fp, st.samples())))
}

/// Run `job` by MLMC, saving its state to `opts.path` after rounds at
/// least `opts.every` apart and at the end; with `opts.resume`, from the
/// state there.
pub fn run<J: Job>(
    job: &J,
    spec: &Spec,
    threads: usize,
    control: &Control,
    opts: &Options,
) -> Result<Outcome> {
    let resume = if opts.resume {
        Some(load(&opts.path, job)?)
    } else {
        let dir = opts.path.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(d) = dir.filter(|d| !d.is_dir()) {
            return Err(io(
                &opts.path,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!("no directory {} for the checkpoint", d.display()),
                ),
            ));
        }
        None
    };
    let fp = job.fingerprint();
    let mut last = Instant::now();
    let mut hook = |st: &State| {
        if last.elapsed() >= opts.every {
            save(&opts.path, fp, st)?;
            last = Instant::now();
        }
        Ok(())
    };
    let (out, st) = run_with(job, spec, threads, control, resume, Some(&mut hook))?;
    save(&opts.path, fp, &st)?;
    Ok(out)
}
