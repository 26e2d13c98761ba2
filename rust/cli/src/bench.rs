//! `stochpore bench`: the engine's own speed, timed in Rust (no Python
//! needed). The comparisons against numpy and the work-precision report are
//! the Python package's (`python -m stochpore.bench`, `stochpore bench` of the
//! wheel's console script).

use crate::args::{Ensemble, parse_count};
use clap::Args;
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Instant;
use stochpore_core::brownian::{PathNoise, StreamLanes};
use stochpore_core::ensemble::Control;
use stochpore_core::ensemble::Job as _;
use stochpore_core::error::{Error, Result};
use stochpore_core::scene::AnyScene;
use stochpore_core::simd::{self, Kernel};

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// throughput (path-steps per second of the engine), work-precision
    /// and thermal (the Python package's reports: they need numpy) or mlmc
    /// (MLMC against a single level per target RMSE, `bench_mlmc`).
    #[arg(value_parser = ["throughput", "work-precision", "thermal", "mlmc"])]
    pub kind: String,
    #[command(flatten)]
    pub ens: Ensemble,
    /// Timed runs per thread count; the best is shown.
    #[arg(long, value_name = "N", default_value_t = 3, value_parser = repeat_arg)]
    pub repeat: u64,
    /// mlmc: the target relative RMSEs, comma-separated.
    #[arg(
        long,
        value_name = "LIST",
        value_delimiter = ',',
        default_value = "1e-2,3e-3,1e-3"
    )]
    pub eps: Vec<f64>,
}

fn repeat_arg(s: &str) -> std::result::Result<u64, String> {
    parse_count(s, 1, "a number of runs")
}

pub fn bench(a: BenchArgs) -> Result<()> {
    if let Some(module) = match a.kind.as_str() {
        "work-precision" => Some("work_precision"),
        "thermal" => Some("thermal_bench"),
        _ => None,
    } {
        return Err(Error::invalid(
            "bench",
            &a.kind,
            format!(
                "is the Python package's report (it needs numpy): run `python -m \
                 stochpore.{module}`, or `stochpore bench {}` of the wheel",
                a.kind
            ),
        ));
    }
    if a.kind == "mlmc" {
        return crate::bench_mlmc::bench(&a.ens.scene, &a.eps, a.ens.threads());
    }
    let job = AnyScene::load_planned(&a.ens.scene)?
        .1
        .overridden(&a.ens.overrides())?;
    job.check_runnable()?;
    // --threads times that count alone; else one thread and all cores.
    let all = a.ens.threads();
    let counts = match a.ens.threads {
        Some(_) => vec![all],
        None if all > 1 => vec![1, all],
        None => vec![1],
    };
    let path_steps = job.paths() as f64 * job.steps();
    // The isothermal kernel's copy (`simd::dispatch_wide`; STOCHPORE_SIMD
    // changes it), so that a figure says what ran.
    outln!(
        "{}: {} paths x {} steps, best of {}, SIMD {} ({} paths per vector)",
        a.ens.scene,
        job.paths(),
        job.steps(),
        a.repeat,
        simd::level().name(),
        simd::width()
    );
    outln!(
        "{:>8} {:>12} {:>18} {:>16}",
        "threads",
        "wall (s)",
        "ns per path-step",
        "path-steps/s"
    );
    for &threads in &counts {
        let mut best = f64::INFINITY;
        for _ in 0..a.repeat {
            let started = Instant::now();
            let control = Control::default();
            stochpore_core::ensemble::run(&job, threads, &control).map(drop)?;
            best = best.min(started.elapsed().as_secs_f64());
        }
        outln!(
            "{threads:>8} {best:>12.4} {:>18.2} {:>16.4e}",
            best * 1e9 / path_steps.max(1.0),
            path_steps / best
        );
    }
    // One normal per path-step, as an Euler run draws them, and nothing else.
    let (paths, steps, seed) = (job.paths(), job.steps() as u64, job.layout()?.seed);
    outln!("generator only (the stream's normals, one per path-step, drawn by lane groups of 16)");
    outln!(
        "{:>8} {:>12} {:>18}",
        "threads",
        "wall (s)",
        "ns per normal"
    );
    for &threads in &counts {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::invalid("threads", threads, e.to_string()))?;
        let mut best = f64::INFINITY;
        for _ in 0..a.repeat {
            let started = Instant::now();
            black_box(pool.install(|| draw(seed, paths, steps)));
            best = best.min(started.elapsed().as_secs_f64());
        }
        outln!(
            "{threads:>8} {best:>12.4} {:>18.2}",
            best * 1e9 / path_steps.max(1.0)
        );
    }
    Ok(())
}

/// The sum of `steps` normals of each of `paths` streams, in parallel, drawn
/// as the kernels draw them: 16 paths' streams stepped together.
fn draw(seed: u64, paths: u64, steps: u64) -> f64 {
    (0..paths.div_ceil(GROUP as u64))
        .into_par_iter()
        .map(|g| {
            let first = g * GROUP as u64;
            simd::dispatch_wide(Draw {
                seed,
                first,
                n: (paths - first).min(GROUP as u64) as usize,
                steps,
            })
        })
        .sum()
}

const GROUP: usize = 16;

/// One lane group's draws, compiled for the CPU's instruction set.
struct Draw {
    seed: u64,
    first: u64,
    n: usize,
    steps: u64,
}

impl Kernel for Draw {
    type Output = f64;

    #[inline(always)]
    fn run<const W: usize>(self) -> f64 {
        let streams: Vec<PathNoise> = (0..self.n as u64)
            .map(|l| PathNoise::new(self.seed, self.first + l))
            .collect();
        let mut lanes = StreamLanes::<GROUP>::new(streams.iter());
        let mut sum = [0.0; GROUP];
        for _ in 0..self.steps {
            for (s, z) in sum.iter_mut().zip(lanes.normals(self.n)) {
                *s += z;
            }
        }
        sum[..self.n].iter().sum()
    }
}
