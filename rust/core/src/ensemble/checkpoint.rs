//! Checkpoints: a run's accumulators on disk, written atomically, so that a
//! long run can be resumed after a crash or Ctrl-C, or extended with more
//! paths later, with tables bitwise identical to one uninterrupted run.
//!
//! A checkpoint holds the run accumulators (which include the pilot setup and
//! the next path) tagged with the scene fingerprint: the scene with its
//! `[ensemble]` paths, chunk and target blanked, since those change neither
//! the paths nor how they merge.

use super::accum::{Kind, RunAcc, decode, encode};
use super::runner::{Drive, WaveHook};
use crate::error::{Error, Result};
use crate::scene::plan::Plan;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// FNV-1a (64 bit) of the scene's TOML without paths, chunk and target: the
/// same for every process and build that reads the same scene.
pub fn fingerprint(plan: &Plan) -> u64 {
    let mut s = plan.scene.clone();
    s.ensemble.paths = 1;
    s.ensemble.chunk = 1;
    s.ensemble.target_sem = None;
    s.to_toml().bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A checkpoint file: `MAGIC`, `FORMAT_VERSION` (u16 LE), the payload's
/// length (u64 LE), the XXH64 (seed 0) of everything after the checksum
/// field (u64 LE), then the payload: the run accumulators in the binary form
/// of `accum::encode`. Resuming verifies the checksum first, so any changed
/// bit past the magic is refused as corrupt.
pub const MAGIC: &[u8; 8] = b"STOCHCKP";
pub const FORMAT_VERSION: u16 = 2;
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
    let bytes = seal(&encode(Kind::Run, fingerprint, acc));
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".tmp{}", std::process::id()));
    let tmp = PathBuf::from(tmp);
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(path, e)
    })
}

/// Read a checkpoint for `plan`: an error if it is not one, or is of
/// another scene.
pub fn load(path: &Path, plan: &Plan) -> Result<RunAcc> {
    let bytes = std::fs::read(path).map_err(|e| io(path, e))?;
    let what = format!("checkpoint {}", path.display());
    let (fp, acc): (u64, RunAcc) = decode(unseal(&bytes, &what)?, Kind::Run, &what)?;
    let want = fingerprint(plan);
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

/// Paths held by a checkpoint file, and its fingerprint, without a plan.
pub fn peek(path: &Path) -> Result<(u64, u64)> {
    let bytes = std::fs::read(path).map_err(|e| io(path, e))?;
    let what = format!("checkpoint {}", path.display());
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
    pub fn new(path: PathBuf, plan: &Plan, every: Duration) -> Self {
        Saver {
            path,
            fingerprint: fingerprint(plan),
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

/// Run `plan`, checkpointing to (and with `resume`, continuing from)
/// `opts.path`; without options a plain run. The finished run is saved too,
/// so that it can be extended with more paths later.
pub fn run(
    plan: &Plan,
    threads: usize,
    control: &super::Control,
    opts: Option<&Options>,
) -> Result<super::runner::Outcome> {
    let Some(o) = opts else {
        return super::runner::run_plan(plan, threads, control, Drive::default());
    };
    let resume = if o.resume {
        Some(load(&o.path, plan)?)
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
    let mut saver = Saver::new(o.path.clone(), plan, o.every);
    let out = {
        let mut hook = saver.hook();
        let on_wave: WaveHook<'_> = &mut hook;
        super::runner::run_plan(
            plan,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ensemble::accum::{ChunkAcc, Kind, decode, encode};
    use crate::ensemble::{Control, Tables, merge_chunks, pilot_setup, run, run_range};
    use crate::scene::schema::TargetSem;
    use crate::{Overrides, Scene};

    fn plan(paths: u64, chunk: u64, target: Option<TargetSem>) -> Plan {
        let mut s = Scene::load("iso-bench").unwrap();
        s.output.t_end = 3e-10;
        s.output.times = crate::scene::Times::Count(4);
        s.output.sample_paths = 3;
        s.output.histogram_bins = 8;
        s.ensemble.target_sem = target;
        let o = Overrides {
            paths: Some(paths),
            seed: Some(7),
            chunk: Some(chunk),
        };
        Plan::new(&s, &o).unwrap()
    }

    fn same(a: &Tables, b: &Tables) {
        // Debug formatting prints every f64 exactly (shortest round trip) and
        // tells NaN apart, so equal strings mean bitwise-equal tables.
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }

    #[test]
    fn ranges_merged_in_order_equal_a_local_run() {
        let p = plan(460, 128, None);
        let c = Control::default();
        let local = run(&p, 2, &c).unwrap();
        let setup = pilot_setup(&p, &c).unwrap();
        let fp = fingerprint(&p);
        let bytes = encode(Kind::Setup, fp, &setup);
        let (fp2, setup): (u64, crate::ensemble::accum::CellSetup) =
            decode(&bytes, Kind::Setup, "setup").unwrap();
        assert_eq!(fp2, fp);
        // Uneven, leaf-aligned ranges, each through its binary form.
        let mut chunks = Vec::new();
        for (first, count) in [(0, 64), (64, 192), (256, 204)] {
            let acc = run_range(&p, &setup, first, count, 1, &c).unwrap();
            let b = encode(Kind::Chunk, fp, &acc);
            chunks.push(decode::<ChunkAcc>(&b, Kind::Chunk, "chunk").unwrap().1);
        }
        same(
            &merge_chunks(&p, setup.clone(), chunks).unwrap().tables,
            &local,
        );
        // Out of order, misaligned or of the wrong kind: typed errors.
        let a = run_range(&p, &setup, 64, 64, 1, &c).unwrap();
        assert!(merge_chunks(&p, setup.clone(), [a]).is_err());
        assert!(run_range(&p, &setup, 32, 64, 1, &c).is_err());
        assert!(decode::<ChunkAcc>(&bytes, Kind::Chunk, "chunk").is_err());
        assert!(decode::<ChunkAcc>(&bytes[..10], Kind::Setup, "chunk").is_err());
        // Accumulators of another layout (one more histogram bin) do not merge.
        let mut other = plan(460, 128, None);
        other.scene.output.histogram_bins = 9;
        let whole = run_range(&p, &setup, 0, 460, 2, &c).unwrap();
        let e = merge_chunks(&other, setup.clone(), [whole]).err().unwrap();
        assert!(e.to_string().contains("histogram"), "{e}");
    }

    #[test]
    fn resumed_and_extended_runs_equal_one_run() {
        let dir = std::env::temp_dir().join(format!("stochpore-ck-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("run.ck");
        let c = Control::default();
        let opts = |resume| Options {
            path: file.clone(),
            every: Duration::ZERO,
            resume,
        };
        // 300 paths (a partial last leaf), then 700 with another chunk and thread count.
        let first = super::run(&plan(300, 64, None), 1, &c, Some(&opts(false))).unwrap();
        same(&first.tables, &run(&plan(300, 64, None), 2, &c).unwrap());
        assert_eq!(peek(&file).unwrap().1, 300);
        let more = super::run(&plan(700, 192, None), 2, &c, Some(&opts(true))).unwrap();
        same(&more.tables, &run(&plan(700, 64, None), 1, &c).unwrap());
        // A checkpoint of another scene, or with more paths than asked, is refused.
        let mut other = plan(700, 64, None);
        other.scene.ensemble.seed = 8;
        assert!(load(&file, &other).is_err());
        assert!(super::run(&plan(600, 64, None), 1, &c, Some(&opts(true))).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn target_stops_at_the_same_batch_whatever_the_threads() {
        let t = TargetSem {
            relative: Some(2e-3),
            absolute: None,
            variables: vec![crate::scene::Var::A],
            times: vec![3e-10],
            batch: 128,
        };
        let c = Control::default();
        let go = |chunk, threads| {
            crate::ensemble::run_plan(
                &plan(5000, chunk, Some(t.clone())),
                threads,
                &c,
                Default::default(),
            )
            .unwrap()
        };
        let a = go(64, 1);
        let b = go(320, 2);
        assert_eq!(a.stop, b.stop);
        same(&a.tables, &b.tables);
        assert_eq!(a.stop.target_met, Some(true));
        assert!(
            a.stop.paths < 5000 && a.stop.paths % 128 == 0,
            "{}",
            a.stop.paths
        );
        // It is the first batch that meets the target: one batch less does not.
        let fewer = run(&plan(a.stop.paths - 128, 64, None), 2, &c).unwrap();
        let sem = match fewer.moments.column("sem") {
            Some(crate::ensemble::ColumnData::F64(v)) => v[v.len() - 3],
            _ => unreachable!(),
        };
        let mean = match fewer.moments.column("mean") {
            Some(crate::ensemble::ColumnData::F64(v)) => v[v.len() - 3],
            _ => unreachable!(),
        };
        assert!(sem > 2e-3 * mean.abs(), "{sem} {mean}");
    }
}
