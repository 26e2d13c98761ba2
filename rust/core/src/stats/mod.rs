//! Mergeable one-pass statistics.

pub mod histogram;
pub mod moments;
pub mod quantiles;
pub mod sketch;

pub use histogram::Histogram;
pub use moments::Moments;
pub use quantiles::{CellQuantiles, CellSpec, QuantileSketch};
