//! Mergeable one-pass statistics.

pub mod moments;
pub mod quantiles;

pub use moments::Moments;
pub use quantiles::{CellQuantiles, CellSpec, QuantileSketch};
