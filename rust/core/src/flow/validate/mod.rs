//! Value checks of a flow scene and its resolution into a `FlowModel`. Each
//! failure is `Error::Invalid` naming the key and the value.

mod loading;
mod material;
mod noise;
mod output;

use loading::control;
pub use loading::tensor;
use material::{potential, viscosity, yield_surface};
use noise::noise;
pub use output::known_variables;
use output::output;

use crate::error::{Error, Result};
use crate::flow::scene::*;
use crate::flow::solver::FlowModel;
use crate::sections::check::{num, positive};

/// Largest relative asymmetry |a_ij - a_ji| / max|a| accepted in a tensor.
pub const SYMMETRY_TOL: f64 = 1e-12;
/// Most steps one path may take.
pub const MAX_STEPS_PER_PATH: f64 = 1e9;

fn need(key: &str, x: Option<f64>, why: &str) -> Result<f64> {
    x.ok_or_else(|| Error::invalid(key, "missing", why.to_string()))
}

fn absent<T: std::fmt::Debug>(key: &str, x: &Option<T>, why: &str) -> Result<()> {
    match x {
        None => Ok(()),
        Some(v) => Err(Error::invalid(
            key,
            format!("{v:?}").to_lowercase(),
            why.to_string(),
        )),
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or("(none)".to_string(), num)
}

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| num(*x)).collect();
    format!("[{}]", items.join(", "))
}

/// Check a flow scene and build its model.
pub fn resolve(s: &FlowScene) -> Result<FlowModel> {
    let yield_surface = yield_surface(&s.yield_)?;
    let potential = potential(&s.flow, &s.yield_)?;
    let perzyna = viscosity(&s.viscosity, &yield_surface, &potential)?;
    let control = control(s)?;
    let noise = noise(&s.noise)?;
    positive("solver.dt", s.solver.dt, "s")?;
    let keys = &s.solver;
    keys.check()?;
    keys.check_target(s.ensemble.target_sem.is_some())?;
    crate::sections::check::ensemble(&s.ensemble)?;
    output(s)?;
    crate::sections::mlmc::check(&s.ensemble, &s.output.variables, String::as_str)?;
    crate::sections::mlmc::fixed_steps(&s.ensemble, keys.adaptive, keys.richardson)?;
    if let Some(t) = &s.ensemble.target_sem {
        crate::sections::target::check(t, &s.output.variables, String::as_str)?;
        let times = s.output.times.resolve(s.output.t_end);
        crate::sections::target::resolve(
            t,
            s.output.t_end,
            &times,
            &s.output.variables,
            s.output.variables.len(),
        )?;
    }
    let base = keys.base_dt();
    if s.output.t_end / base > MAX_STEPS_PER_PATH {
        return Err(Error::invalid(
            if s.solver.adaptive && s.solver.dt_max.is_some() {
                "solver.dt_max"
            } else {
                "solver.dt"
            },
            num(base),
            format!(
                "output.t_end / dt = {:.3e} steps per path exceeds {MAX_STEPS_PER_PATH:e}",
                s.output.t_end / base
            ),
        ));
    }
    Ok(FlowModel {
        yield_surface,
        potential,
        perzyna,
        noise,
        control,
    })
}
