//! Checkpoints: a run's accumulators on disk, written atomically, so that a
//! long run can be resumed after a crash or Ctrl-C, or extended with more
//! paths later, with tables bitwise identical to one uninterrupted run.
//!
//! A checkpoint holds the run accumulators (which include the pilot setup and
//! the next path) tagged with the scene fingerprint: the scene with its
//! `[ensemble]` paths, chunk and target blanked, since those change neither
//! the paths nor how they merge.

use super::accum::{Kind, RunAcc, decode, encode};
use super::job::Job;
use super::runner::{Drive, WaveHook};
use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The job's fingerprint (`Job::fingerprint`): for a scene, FNV-1a of its
/// TOML without paths, chunk and target, the same for every process and
/// build that reads the same scene.
pub fn fingerprint<J: Job>(job: &J) -> u64 {
    job.fingerprint()
}

/// A checkpoint file: `MAGIC`, `FORMAT_VERSION` (u16 LE), the payload's
/// length (u64 LE), the XXH64 (seed 0) of everything after the checksum
/// field (u64 LE), then the payload: the run accumulators in the binary form
/// of `accum::encode`. Resuming verifies the checksum first, so any changed
/// bit past the magic is refused as corrupt. Version 3: an MLMC state's
/// level sums hold the third and fourth powers of Y_l too (its kurtosis), so
/// a version-2 file is refused by version, not misread.
pub const MAGIC: &[u8; 8] = b"STOCHCKP";
pub const FORMAT_VERSION: u16 = 3;
const HEADER: usize = 8 + 2 + 8 + 8;

fn checksum(version: u16, payload: &[u8]) -> u64 {
    let mut h = twox_hash::XxHash64::with_seed(0);
    std::hash::Hasher::write(&mut h, &version.to_le_bytes());
    std::hash::Hasher::write(&mut h, &(payload.len() as u64).to_le_bytes());
    std::hash::Hasher::write(&mut h, payload);
    std::hash::Hasher::finish(&h)
}

/// The file bytes of a checkpoint with `payload`.
pub fn seal(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&checksum(FORMAT_VERSION, payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// The payload of checkpoint file bytes, verified; `what` names the file.
pub fn unseal<'a>(bytes: &'a [u8], what: &str) -> Result<&'a [u8]> {
    let bad = |reason: String| Error::invalid(what, format!("<{} bytes>", bytes.len()), reason);
    if bytes.starts_with(super::accum::MAGIC) {
        return Err(bad(
            "is a checkpoint of an older stochpore (format 1, without a checksum), which this \
             build does not resume: it cannot tell a damaged file from a good one. Start the \
             run again without --resume (resume=False)"
                .into(),
        ));
    }
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(bad(format!(
            "is not a stochpore checkpoint (it does not start with {})",
            String::from_utf8_lossy(MAGIC)
        )));
    }
    let version = u16::from_le_bytes([bytes[8], bytes[9]]);
    let mut n = [0u8; 8];
    n.copy_from_slice(&bytes[10..18]);
    let len = u64::from_le_bytes(n);
    let payload = &bytes[HEADER..];
    if len != payload.len() as u64 {
        return Err(bad(format!(
            "corrupt (truncated or extended: the header gives {len} payload bytes, the file \
             holds {})",
            payload.len()
        )));
    }
    let mut c = [0u8; 8];
    c.copy_from_slice(&bytes[18..26]);
    if u64::from_le_bytes(c) != checksum(version, payload) {
        return Err(bad("corrupt (checksum mismatch)".into()));
    }
    if version != FORMAT_VERSION {
        return Err(bad(format!(
            "has checkpoint format version {version}; this build reads version {FORMAT_VERSION}"
        )));
    }
    Ok(payload)
}

fn io(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Write `acc` to `path` atomically: into a temporary file beside it, synced,
/// then renamed over `path`. An interrupted write leaves the old file whole.
pub fn save(path: &Path, fingerprint: u64, acc: &RunAcc) -> Result<()> {
    write_atomic(path, &seal(&encode(Kind::Run, fingerprint, acc)))
}

/// Write `bytes` to `path` atomically (temporary file beside it, synced,
/// renamed), so that an interrupted write leaves the old file whole.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".tmp{}", std::process::id()));
    let tmp = PathBuf::from(tmp);
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(path, e)
    })
}

/// Read a checkpoint for `job`: an error if it is not one, or is of
/// another scene.
pub fn load<J: Job>(path: &Path, job: &J) -> Result<RunAcc> {
    let bytes = std::fs::read(path).map_err(|e| io(path, e))?;
    let what = format!("checkpoint {}", path.display());
    let (fp, acc): (u64, RunAcc) = decode(unseal(&bytes, &what)?, Kind::Run, &what)?;
    let want = job.fingerprint();
    if fp != want {
        return Err(Error::invalid(
            what,
            format!("fingerprint {fp:016x}"),
            format!(
                "was written for another scene (this one is {want:016x}); only [ensemble] \
                 paths, chunk and target_sem may change between a run and its resumption"
            ),
        ));
    }
    Ok(acc)
}

/// Paths held by a checkpoint file (an MLMC run's: samples over all
/// levels), and its fingerprint, without a plan.
pub fn peek(path: &Path) -> Result<(u64, u64)> {
    let bytes = std::fs::read(path).map_err(|e| io(path, e))?;
    let what = format!("checkpoint {}", path.display());
    if let Some(r) = super::mlmc::resume::peek(&bytes, &what) {
        return r;
    }
    let (fp, acc): (u64, RunAcc) = decode(unseal(&bytes, &what)?, Kind::Run, &what)?;
    Ok((fp, acc.paths))
}

/// A wave hook that saves to `path` when `every` has passed since the last
/// save (Duration::ZERO: after every wave).
pub struct Saver {
    path: PathBuf,
    fingerprint: u64,
    every: Duration,
    last: Instant,
    /// Saves so far.
    pub saves: u64,
}

impl Saver {
    pub fn new<J: Job>(path: PathBuf, job: &J, every: Duration) -> Self {
        Saver {
            path,
            fingerprint: job.fingerprint(),
            every,
            last: Instant::now(),
            saves: 0,
        }
    }

    pub fn maybe_save(&mut self, acc: &RunAcc) -> Result<()> {
        if self.last.elapsed() >= self.every {
            self.save(acc)?;
        }
        Ok(())
    }

    pub fn save(&mut self, acc: &RunAcc) -> Result<()> {
        save(&self.path, self.fingerprint, acc)?;
        self.saves += 1;
        self.last = Instant::now();
        Ok(())
    }

    /// The hook form, for `Drive::on_wave`.
    pub fn hook(&mut self) -> impl FnMut(&RunAcc) -> Result<()> + Send + '_ {
        move |acc| self.maybe_save(acc)
    }
}

/// Where and how often a run checkpoints.
#[derive(Debug, Clone)]
pub struct Options {
    pub path: PathBuf,
    /// Least time between two saves (the finished run is always saved).
    pub every: Duration,
    /// Continue from the file (which must exist) instead of path 0.
    pub resume: bool,
}

/// Run `job`, checkpointing to (and with `resume`, continuing from)
/// `opts.path`; without options a plain run. The finished run is saved too,
/// so that it can be extended with more paths later.
pub fn run<J: Job>(
    job: &J,
    threads: usize,
    control: &super::Control,
    opts: Option<&Options>,
) -> Result<super::runner::Outcome> {
    let Some(o) = opts else {
        return super::runner::run_plan(job, threads, control, Drive::default());
    };
    if let Some(spec) = job.mlmc()? {
        // MLMC checkpoints hold its state between rounds, not accumulators.
        job.check_runnable()?;
        return super::mlmc::resume::run(job, &spec, threads, control, o);
    }
    let resume = if o.resume {
        Some(load(&o.path, job)?)
    } else {
        // Fail now, not after the first wave, if the file cannot be written.
        let dir = o.path.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(d) = dir.filter(|d| !d.is_dir()) {
            return Err(io(
                &o.path,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!("no directory {} for the checkpoint", d.display()),
                ),
            ));
        }
        None
    };
    let mut saver = Saver::new(o.path.clone(), job, o.every);
    let out = {
        let mut hook = saver.hook();
        let on_wave: WaveHook<'_> = &mut hook;
        super::runner::run_plan(
            job,
            threads,
            control,
            Drive {
                resume,
                on_wave: Some(on_wave),
            },
        )?
    };
    saver.save(&out.acc)?;
    Ok(out)
}
