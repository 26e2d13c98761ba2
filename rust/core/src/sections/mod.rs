//! The scene sections both models share, parsed and checked here once:
//! `[ensemble]` (with `target_sem` and the run-time overrides), the output
//! times, and the value checks and limits their messages use.

pub mod check;
pub mod de;
pub mod ensemble;
pub mod mlmc;
pub mod target;
pub mod times;

pub use de::whole;
pub use ensemble::{Ensemble, Estimator, MlmcMoment, Overrides, RunSize, TargetSem};
pub use times::Times;
