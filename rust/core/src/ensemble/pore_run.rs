//! What the pore samplers take from a compiled scene: the model, the grid,
//! the outputs and the noise source, with nothing of the scene itself.

use super::grid::Grid;
use crate::brownian::BrownianKind;
use crate::models::pore_energy::PathModel;
use crate::models::pore_iso::PoreIso;
use crate::models::var::{Collapsed, Var};
use crate::solvers::Method;
use crate::solvers::adaptive::Tolerance;

#[derive(Debug, Clone, Copy)]
pub struct PoreRun<'p> {
    pub model: &'p PoreIso,
    /// The per-path variant, or None for the isothermal pore in lanes.
    pub path_model: Option<&'p PathModel>,
    pub grid: &'p Grid,
    pub vars: &'p [Var],
    pub collapsed: Collapsed,
    pub method: Method,
    pub paths: u64,
    pub seed: u64,
    pub brownian: BrownianKind,
    /// Stream normals per step (2: Richardson's fine run of a pair).
    pub substeps: u32,
    pub adaptive: Option<Tolerance>,
    /// The explicit step limit at a0 (s), for blow-up messages.
    pub dt_limit: f64,
    pub noise_free: bool,
    /// Initial temperature (K) and the ignition threshold (K), if any.
    pub t0: f64,
    pub t_ign: Option<f64>,
    /// Temperature cells recorded per output (0: no profiles).
    pub profile_cells: usize,
    /// The hot-spot radius's temperature (K).
    pub hotspot_t: f64,
}
