//! Running a job on a worker thread, so that the caller can poll for
//! signals (Ctrl-C), draw progress and cancel. Python's signal check works
//! only on the main thread, hence the worker.

use super::job::Job;
use super::table::Tables;
use crate::error::{Error, Result};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

#[derive(Debug, Default)]
pub struct Control {
    pub cancel: AtomicBool,
    /// Paths finished so far (with `total` set: work units).
    pub done: AtomicU64,
    /// Work in all when the job knows it only as it goes (MLMC: model
    /// path-steps of the rounds planned so far, `done` in the same unit);
    /// 0: the handle's total paths.
    pub total: AtomicU64,
}

pub struct RunHandle<T = Tables> {
    control: Arc<Control>,
    rx: mpsc::Receiver<Result<T>>,
    worker: Option<JoinHandle<()>>,
    total: u64,
    started: Instant,
}

impl RunHandle<Tables> {
    pub fn spawn<J: Job + Send + 'static>(job: J, threads: usize) -> RunHandle {
        let total = job.paths();
        Self::spawn_job(total, move |c| super::run(&job, threads, c))
    }
}

impl<T: Send + 'static> RunHandle<T> {
    /// Run `job` on a worker thread; `total` is its size in paths, for progress.
    pub fn spawn_job(
        total: u64,
        job: impl FnOnce(&Control) -> Result<T> + Send + 'static,
    ) -> RunHandle<T> {
        let control = Arc::new(Control::default());
        let (tx, rx) = mpsc::channel();
        let c = Arc::clone(&control);
        let worker = std::thread::spawn(move || {
            let _ = tx.send(job(&c));
        });
        RunHandle {
            control,
            rx,
            worker: Some(worker),
            total,
            started: Instant::now(),
        }
    }

    /// The result if the run ended within `timeout`.
    pub fn wait(&mut self, timeout: Duration) -> Option<Result<T>> {
        match self.rx.recv_timeout(timeout) {
            Ok(r) => {
                self.join();
                Some(r)
            }
            Err(mpsc::RecvTimeoutError::Timeout) => None,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                self.join();
                Some(Err(Error::Output {
                    path: "<run>".into(),
                    reason: "the worker thread stopped without a result".into(),
                }))
            }
        }
    }

    /// Ask the run to stop and wait for it (it checks once per segment and leaf).
    pub fn cancel(&mut self) {
        self.control.cancel.store(true, Ordering::Relaxed);
        self.join();
    }

    fn join(&mut self) {
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }

    /// (done, in all, unit): paths, or a job's own work units.
    pub fn progress(&self) -> (u64, u64, &'static str) {
        let done = self.control.done.load(Ordering::Relaxed);
        match self.control.total.load(Ordering::Relaxed) {
            0 => (done, self.total, "paths"),
            t => (done, t, "path-steps"),
        }
    }

    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }
}

/// A progress bar on stderr that appears only for runs longer than a second.
#[cfg(feature = "progress")]
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    enabled: bool,
}

#[cfg(feature = "progress")]
impl Progress {
    pub fn new(enabled: bool) -> Self {
        Progress { bar: None, enabled }
    }

    pub fn update<T: Send + 'static>(&mut self, h: &RunHandle<T>) {
        if !self.enabled {
            return;
        }
        let (done, total, unit) = h.progress();
        if self.bar.is_none() && h.elapsed() > Duration::from_secs(1) {
            let bar = indicatif::ProgressBar::new(total).with_elapsed(h.elapsed());
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} {bar:40} {human_pos}/{human_len} {msg}  {elapsed} (eta {eta})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_message(unit);
            self.bar = Some(bar);
        }
        if let Some(b) = &self.bar {
            // An MLMC run's total grows as it plans more samples or levels.
            b.set_length(total);
            b.set_position(done);
        }
    }

    pub fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}

/// Run to completion. `poll` is called in a loop with the handle: it waits
/// on it (e.g. `h.wait(100 ms)`), checks for interrupts, and returns the
/// result once there is one. An error from `poll` cancels the run.
pub fn run_polled<J: Job + Send + 'static, E: From<Error>>(
    job: J,
    threads: usize,
    progress: bool,
    poll: impl FnMut(&mut RunHandle) -> std::result::Result<Option<Result<Tables>>, E>,
) -> std::result::Result<Tables, E> {
    let total = job.paths();
    run_job_polled(total, move |c| super::run(&job, threads, c), progress, poll)
}

/// `run_polled` for any job of `total` paths.
pub fn run_job_polled<T: Send + 'static, E: From<Error>>(
    total: u64,
    job: impl FnOnce(&Control) -> Result<T> + Send + 'static,
    progress: bool,
    mut poll: impl FnMut(&mut RunHandle<T>) -> std::result::Result<Option<Result<T>>, E>,
) -> std::result::Result<T, E> {
    let mut h = RunHandle::spawn_job(total, job);
    #[cfg(feature = "progress")]
    let mut bar = Progress::new(progress);
    #[cfg(not(feature = "progress"))]
    let _ = progress;
    loop {
        let step = poll(&mut h);
        #[cfg(feature = "progress")]
        match &step {
            Ok(None) => bar.update(&h),
            _ => bar.finish(),
        }
        match step {
            Ok(Some(r)) => return r.map_err(E::from),
            Ok(None) => {}
            Err(e) => {
                h.cancel();
                return Err(e);
            }
        }
    }
}
