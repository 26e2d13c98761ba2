//! The scene sections both models share, parsed and checked here once:
//! `[ensemble]` (with `target_sem` and the run-time overrides), the output
//! times, the step-control keys of `[solver]`, and the value checks and limits their messages use.

pub mod check;
pub mod de;
pub mod ensemble;
pub mod mlmc;
pub mod steps;
pub mod target;
pub mod times;

pub use de::whole;
pub use ensemble::{Ensemble, Estimator, MlmcMoment, Overrides, RunSize, TargetSem};
pub use steps::{MethodKey, Solver, SolverSpec};
pub use times::Times;
