//! The tensor stochastic flow rule (MODEL.md section 2): J2 and
//! Drucker-Prager yield, Perzyna viscoplasticity, associated or
//! non-associated flow, tensor noise, stress / strain / triaxial loading,
//! and plastic-work statistics, on the generic ensemble runner.

pub mod job;
pub mod loading;
pub mod noise;
pub mod perzyna;
pub mod plan;
pub mod potential;
pub mod sampler;
pub mod scene;
pub mod solver;
pub mod tensor;
pub mod validate;
pub mod work;
pub mod yield_surface;
