//! The model variant a scene needs (the cheapest its physics allows), and
//! why.

use super::Grid;
use crate::ensemble::pore_path::PathModel;
use crate::error::{Error, Result};
use crate::models::pore_iso::PoreIso;
use crate::models::pore_quasi::PoreQuasi;
use crate::models::pore_thermal::{FieldNoise, PoreThermal, ThermalMaterial};
use crate::noise::PlanNoise;
use crate::scene::schema::{Discretization, Inertia, Method, Scene, Shells};
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// Isothermal, inertial, no noise: one path stands for the ensemble.
    IsothermalDeterministic,
    /// Isothermal, inertial, with noise: state (a, v), one Wiener process.
    IsothermalStochastic,
    /// Isothermal, inertial, with work and heat integrated per path.
    IsothermalEnergy,
    /// Temperature shells with their heating ODEs.
    ThermalShells,
    /// eta = 0, monotone collapse: closed-form shell temperatures, state (a, v).
    ThermalClosedForm,
    /// Inertia-free: a first-order SDE in a.
    QuasiStatic,
}

/// What `choose_variant` decided, and why.
pub(super) struct Choice {
    pub(super) variant: Variant,
    pub(super) path_model: Option<PathModel>,
    pub(super) reasons: Vec<String>,
    pub(super) warnings: Vec<String>,
    pub(super) noise_free: bool,
    pub(super) thermal: Option<ThermalMaterial>,
}

/// Quasi-static under `inertia = "auto"` when the velocity relaxes this much
/// faster than the quasi-static motion evolves.
pub const AUTO_INERTIA_RATIO: f64 = 1e-3;

/// The cheapest model variant the scene's physics allows.
pub(super) fn choose_variant(
    scene: &Scene,
    model: &PoreIso,
    noise: &PlanNoise,
    grid: &Grid,
) -> Result<Choice> {
    let o = &scene.output;
    let vars = &o.variables;
    let energy = vars.iter().any(|v| v.is_energy());
    let noise_free = noise.is_none();
    let (p_min, p_max) = grid.load_range();
    let mut reasons = Vec::new();
    let mut warnings = Vec::new();
    let quasi = match scene.physics.inertia {
        Inertia::Yes => false,
        Inertia::No => {
            reasons.push("physics.inertia = false: the quasi-static SDE in a".into());
            true
        }
        Inertia::Auto => {
            let tau_v = 1.0 / model.viscous_rate(model.a0);
            let t_qs = if p_max > 0.0 && model.eta > 0.0 {
                4.0 * model.eta / (3.0 * p_max)
            } else {
                f64::INFINITY
            };
            let negligible = tau_v <= AUTO_INERTIA_RATIO * t_qs;
            let eligible = !scene.physics.thermal && !energy && (noise_free || model.y == 0.0);
            let verdict = if negligible && eligible {
                "inertia is negligible: quasi-static"
            } else if negligible {
                "inertia is negligible, but the scene is thermal, asks for energies, or has noise with Y > 0, which the quasi-static variant does not model: inertial"
            } else {
                "inertia matters: inertial"
            };
            reasons.push(format!(
                "physics.inertia = \"auto\": velocity relaxation time 1/lambda(a0) = {tau_v:.3e} s \
                 vs {AUTO_INERTIA_RATIO:e} x the quasi-static time 4 eta / (3 |P|max) = {t_qs:.3e} s; \
                 {verdict}"
            ));
            negligible && eligible
        }
    };
    if quasi {
        let refuse =
            |key: &str, value: String, why: &str| Err(Error::invalid(key, value, why.to_string()));
        if scene.physics.thermal {
            return refuse(
                "physics.inertia",
                "false".into(),
                "the quasi-static variant is isothermal; a thermal scene needs inertia = true",
            );
        }
        if model.eta <= 0.0 {
            return refuse(
                "physics.inertia",
                "false".into(),
                "the quasi-static variant needs a viscosity eta > 0 (it sets the rate of collapse)",
            );
        }
        if !noise_free && model.y > 0.0 {
            return refuse(
                "physics.inertia",
                "false".into(),
                "with noise the small-inertia limit erases the yield stress (the fast velocity's \
                 spread grows without bound, so <sgn a'> -> 0): a stochastic quasi-static scene \
                 needs Y = 0, or inertia = true",
            );
        }
        if let Some(v) = vars.iter().find(|v| v.is_energy()) {
            return refuse(
                "output.variables",
                v.name().into(),
                "energies need the inertial model (inertia = true)",
            );
        }
        match scene.solver.method {
            Method::Implicit => {
                return refuse(
                    "solver.method",
                    "implicit".into(),
                    "the quasi-static SDE takes euler (Euler-Maruyama, Ito) or heun (deterministic only)",
                );
            }
            Method::Heun if !noise_free => {
                return refuse(
                    "solver.method",
                    "heun".into(),
                    "stochastic Heun converges to the Stratonovich reading; the quasi-static SDE is Ito: \
                     use euler",
                );
            }
            _ => {}
        }
        if !noise_free {
            reasons.push(
                "Ito drift with the noise-induced term of the small-mass limit (state-dependent mass \
                 and friction); Y = 0"
                    .into(),
            );
        }
        return Ok(Choice {
            variant: Variant::QuasiStatic,
            path_model: Some(PathModel::Quasi(PoreQuasi::new(*model))),
            reasons,
            warnings,
            noise_free,
            thermal: None,
        });
    }
    if scene.physics.thermal {
        let mat = crate::scene::material::thermal(&scene.material)?;
        // Plan::compile resolves "auto" before the variant is chosen.
        let Shells::Count(shells) = scene.physics.shells else {
            return Err(crate::error::Error::invalid(
                "physics.shells",
                "\"auto\"",
                "unresolved at the variant choice",
            ));
        };
        let shells = shells as usize;
        let field = FieldNoise::new(noise);
        let th = PoreThermal::new(
            mat,
            scene.physics.t0,
            model.vol,
            model.a0,
            model.a_min,
            (scene.physics.discretization, shells),
            field,
        );
        let closed = mat.eta_m == 0.0 && noise_free && p_min >= 0.0;
        let (variant, pm) = if closed {
            reasons.push(format!(
                "thermal, eta = 0, no noise and P(t) >= 0: the pore only shrinks, so each shell \
                 follows T = Tm - (Tm - T0) (r/R)^k with k = {:.4}: no temperature ODEs",
                mat.closed_form_exponent()
            ));
            (Variant::ThermalClosedForm, PathModel::ClosedForm(th))
        } else {
            let why = if mat.eta_m > 0.0 {
                "eta > 0"
            } else if !noise_free {
                "noise can reverse the motion"
            } else {
                "P(t) < 0 somewhere"
            };
            let field = match scene.physics.discretization {
                Discretization::Nodes => format!(
                    "{} Gauss-Legendre nodes ({} panels uniform in ln(m + a_min^3)) and the \
                     surface point",
                    th.cells.len() - 1,
                    (th.cells.len() - 1) / crate::models::pore_thermal::PANEL
                ),
                Discretization::Cells => {
                    format!("{shells} Lagrangian cells uniform in ln(m + a_min^3)")
                }
            };
            reasons.push(format!(
                "thermal: {field}, each point with its heating ODE ({why}, so no closed form)"
            ));
            (Variant::ThermalShells, PathModel::Shells(th))
        };
        if scene.output.t_ign.is_some_and(|t| t >= mat.tm) {
            warnings.push(format!(
                "output.T_ign = {} K is at or above Tm = {} K: the ignition event follows melting",
                scene.output.t_ign.unwrap_or_default(),
                mat.tm
            ));
        }
        return Ok(Choice {
            variant,
            path_model: Some(pm),
            reasons,
            warnings,
            noise_free,
            thermal: Some(mat),
        });
    }
    let variant = if energy {
        reasons.push(
            "isothermal with work and heat integrated per path (energy variables asked)".into(),
        );
        Variant::IsothermalEnergy
    } else if noise_free {
        reasons.push("isothermal, no noise: one deterministic path, closed-form integrals".into());
        Variant::IsothermalDeterministic
    } else {
        reasons.push("isothermal: closed-form integrals, state (a, v) in SIMD lanes".into());
        Variant::IsothermalStochastic
    };
    Ok(Choice {
        variant,
        path_model: energy.then_some(PathModel::Isothermal),
        reasons,
        warnings,
        noise_free,
        thermal: None,
    })
}
