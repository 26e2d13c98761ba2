//! Ensembles: paths in fixed leaves, leaves in chunks on rayon, mergeable
//! accumulators, and the final tables.
//!
//! Reproducibility: a path's noise is a function of (seed, path index); a leaf
//! of `LEAF` consecutive paths is always reduced in path order; leaves are
//! merged in leaf order. Chunk size, wave size and thread count only change
//! who computes a leaf, so tables are bitwise identical across them.

pub mod accum;
pub mod checkpoint;
pub mod grid;
pub mod iso_lanes;
pub mod job;
pub mod mlmc;
pub mod monitor;
mod pieces;
pub mod pore_path;
pub mod pore_run;
mod richardson;
mod runner;
pub mod sampler;
mod summary;
pub mod table;
pub mod target;
pub mod thermal_lanes;

pub use job::Job;
pub use monitor::{Control, RunHandle};
pub use pieces::{merge_chunks, pilot_setup, run_range};
pub use runner::{Drive, Outcome, run, run_plan, run_sampler, simulate_chunk, with_sampler};
pub use sampler::{Layout, Recorder, Sampler};
pub use table::{Column, ColumnData, Table, Tables};
pub use target::{SemBound, Stop, Target};

/// Paths per leaf of the reduction tree.
pub const LEAF: u64 = 64;

/// Chunks computed between two merges: bounds the memory in flight.
pub fn wave_chunks(threads: usize) -> usize {
    4 * threads.max(1)
}

/// Column name of a quantile: `q` + percent, two integer digits, decimals
/// only when needed: 0.05 -> q05, 0.5 -> q50, 0.025 -> q02.5, 0.999 -> q99.9.
pub fn quantile_column(q: f64) -> String {
    let pct = format!("{:.6}", q * 100.0);
    let pct = pct.trim_end_matches('0').trim_end_matches('.');
    let (int, frac) = pct.split_once('.').unwrap_or((pct, ""));
    let int = format!("{int:0>2}");
    if frac.is_empty() {
        format!("q{int}")
    } else {
        format!("q{int}.{frac}")
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn quantile_names() {
        let n = super::quantile_column;
        assert_eq!(n(0.05), "q05");
        assert_eq!(n(0.5), "q50");
        assert_eq!(n(0.95), "q95");
        assert_eq!(n(0.025), "q02.5");
        assert_eq!(n(0.999), "q99.9");
        assert_eq!(n(0.001), "q00.1");
    }
}
