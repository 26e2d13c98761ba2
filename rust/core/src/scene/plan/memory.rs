//! The peak memory estimate of a run (B).

use super::Plan;
use crate::ensemble::LEAF;

/// Typical size of one quantile sketch (B): a few thousand 8-byte buckets.
const SKETCH_BYTES: u64 = 16 * 1024;
const MOMENTS_BYTES: u64 = std::mem::size_of::<crate::stats::Moments>() as u64;

impl Plan {
    /// Peak memory estimate (B) of a run on `threads` threads: the merged
    /// tables, the chunk results in flight, and the sampled paths. It does
    /// not grow with paths x times.
    pub fn memory_bytes(&self, threads: usize) -> u64 {
        let cells = (self.grid.times.len() * self.vars.len()) as u64;
        let per_chunk = cells * (SKETCH_BYTES + MOMENTS_BYTES * (self.chunk / LEAF))
            + 8 * self.grid.times.len() as u64;
        let in_flight = crate::ensemble::wave_chunks(threads) as u64 * per_chunk;
        let samples = self.sample_paths * cells * 40;
        cells * (SKETCH_BYTES + MOMENTS_BYTES) + in_flight + samples
    }
}
