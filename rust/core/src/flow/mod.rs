//! The tensor stochastic flow rule (MODEL.md section 2): J2 and
//! Drucker-Prager yield, Perzyna viscoplasticity, associated or
//! non-associated flow, tensor noise, stress / strain / triaxial loading,
//! and plastic-work statistics, on the generic ensemble runner.

pub mod adaptive;
pub mod job;
pub mod lanes;
pub mod plan;
pub mod sampler;
pub mod scene;
pub mod steps;
pub mod validate;
pub mod work;

// The model's equations live in `models::flow`; the old paths stay.
pub use crate::models::flow as solver;
pub use crate::models::flow::{loading, noise, perzyna, potential, tensor, yield_surface};
pub use steps::Steps;
