//! The core's integration tests as one binary: each file below is a module
//! (`cargo test --release -p stochpore-core --test integration golden::`
//! runs one). One binary links the core once instead of once per file, and
//! its tests share the threads of one harness; as separate binaries they took
//! most of the release test build (CI's budget is 25 min). No test here
//! depends on running alone: temporary files are named per file and process,
//! and `simd::force_*` changes only which copy runs, never the bits.

mod common;
mod flow_util;

mod adaptive;
mod checkpoint_integrity;
mod convergence;
mod flow_convergence;
mod flow_features;
mod flow_hard;
mod flow_lanes;
mod flow_oracles;
mod flow_runner;
mod flow_steps;
mod fuzz_scene;
mod golden;
mod hard_cases;
mod hotspot;
mod implicit;
mod mlmc;
mod newcomer;
mod normals;
mod oracles;
mod orders;
mod plan_once;
mod reproducibility;
mod richardson;
mod runner_pieces;
mod simd_dispatch;
mod stats;
mod thermal;
mod thermal_lanes;
