//! stochpore-core: stochastic pore-collapse ensembles.
//!
//! scene (TOML) -> validate -> plan (an [`ensemble::Job`]) -> (model, scheme,
//! Brownian path) -> runner -> accumulators -> [`ensemble::Tables`].
//! Every model implements [`models::Model`]; every scheme in [`solvers`] is
//! written once against it. A new model goes under `models/` with a sampler
//! in `ensemble/` and its scene front; a new scheme is one file in `solvers/`.
//! Units are SI throughout: Pa, m, s, K, kg.
//!
//! Layers, low to high; a module imports only from layers below it
//! (`.ci/layers.py` checks this and the 700-line file limit in CI):
//! - `error`, `lanes` (SIMD lanes), `simd` (run-time choice of their
//!   instruction set), `stats` (moments, quantile sketches);
//! - `brownian` (Brownian paths), `noise` (the random stress);
//! - `models` (equations of each model), then `solvers` (schemes over them);
//! - `ensemble`: the runner over any [`ensemble::Job`] (checkpoints,
//!   distributed pieces, `target_sem`, tables) and the MLMC estimator
//!   (`ensemble::mlmc`, levels through `Job::level`);
//! - `sections`: the scene sections every model shares (`[ensemble]` with
//!   the MLMC keys, the step-control keys of `[solver]`, output times,
//!   target, value checks);
//! - `flow` (the flow rule's scene, plan and sampler), then `scene` (the pore
//!   scene and plan, and `AnyScene`), which compile scenes into the layers below.

pub mod brownian;
pub mod ensemble;
pub mod error;
pub mod flow;
pub mod lanes;
pub mod models;
pub mod noise;
pub mod report;
pub mod scene;
pub mod sections;
pub mod simd;
pub mod solvers;
pub mod stats;
pub mod sweep;

pub use error::{Error, Result};
pub use scene::Scene;
pub use scene::plan::{Overrides, Plan};
