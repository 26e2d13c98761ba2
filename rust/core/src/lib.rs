//! stochpore-core: stochastic pore-collapse ensembles.
//!
//! Scene (TOML) -> [`scene::plan::Plan`] -> [`ensemble::run`] -> [`ensemble::Tables`].
//! Units are SI throughout: Pa, m, s, K, kg.

pub mod brownian;
pub mod ensemble;
pub mod error;
pub mod flow;
pub mod lanes;
pub mod models;
pub mod noise;
pub mod report;
pub mod scene;
pub mod solvers;
pub mod stats;
pub mod sweep;

pub use error::{Error, Result};
pub use scene::Scene;
pub use scene::plan::{Overrides, Plan};
