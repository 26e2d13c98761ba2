//! `method = "auto"` and a scene without `dt`: the scheme and step the plan
//! picks from the scene's time scales.

use super::Variant;
use super::grid::grid;
use super::variant::{Choice, choose_variant};
use crate::error::{Error, Result};
use crate::models::loading::PressureHistory;
use crate::models::pore_iso::PoreIso;
use crate::noise::PlanNoise;
use crate::scene::schema::{Method, Scene};

/// `method = "auto"`: stiff scenes (dt beyond the explicit viscous limit at
/// a0) take the drift-implicit step; otherwise the quasi-static SDE takes
/// Euler-Maruyama (Ito) with noise and Heun without, the per-path variants
/// Heun, and the isothermal (a, v) variant platen15 with noise (strong 1.5
/// for this additive noise) and Heun without (the same order, fewer stages).
pub(super) fn auto_method(
    c: &Choice,
    model: &PoreIso,
    dt: f64,
    adaptive: bool,
) -> (Method, String) {
    let limit = 2.0 / model.viscous_rate(model.a0);
    // The variant's noise structure: additive except quasi-static, the
    // second-order form (platen15) only in SIMD lanes.
    let s = super::structure::structure(model, c.path_model.as_ref());
    let (m, why) = if adaptive && s.additive {
        if s.second_order && !c.noise_free {
            (
                Method::Platen15,
                "adaptive steps with additive noise: platen15 with its embedded Euler step"
                    .to_string(),
            )
        } else {
            (
                Method::Heun,
                "adaptive steps: heun with its embedded Euler predictor".to_string(),
            )
        }
    } else if !s.additive {
        if c.noise_free {
            (
                Method::Heun,
                "quasi-static without noise: deterministic order 2".to_string(),
            )
        } else {
            (
                Method::Euler,
                "quasi-static with noise: Euler-Maruyama reads the SDE as Ito".to_string(),
            )
        }
    } else if dt > limit {
        (
            Method::Implicit,
            format!("stiff: dt = {dt:e} s exceeds the explicit viscous limit {limit:.3e} s at a0"),
        )
    } else if !s.second_order {
        (
            Method::Heun,
            "per-path variant within the explicit limit: heun".to_string(),
        )
    } else if c.noise_free {
        (
            Method::Heun,
            "no noise within the explicit limit: heun (order 2)".to_string(),
        )
    } else {
        (
            Method::Platen15,
            "additive noise within the explicit limit: platen15 (strong order 1.5)".to_string(),
        )
    };
    (
        m,
        format!(
            "solver.method = \"auto\" chose {}: {why}",
            format!("{m:?}").to_lowercase()
        ),
    )
}

/// Fractions of the time scales that make the plan's dt (see `auto_dt`).
pub const AUTO_DT_LIMIT_FRACTION: f64 = 0.25;
pub const AUTO_DT_INERTIAL_FIXED: f64 = 1e-3;
pub const AUTO_DT_INERTIAL_ADAPTIVE: f64 = 1e-2;
pub const AUTO_DT_OUTPUT_FRACTION: f64 = 0.1;
pub const AUTO_DT_RELAX_FRACTION: f64 = 1e-3;

/// dt for a scene that gives none, from its stability limits and time
/// scales (written into `scene.solver`; the returned text says how):
///
/// - the explicit viscous limit at a0, 2 / lambda(a0), times 1/4;
/// - the inertial time a0 sqrt(rho / |P|max), times 1/1000 for fixed steps
///   (1/100 for the base step of adaptive runs, which refine themselves);
/// - the shortest interval between output times and loading breakpoints,
///   times 1/10 (at least ten steps per interval).
///
/// dt is the smallest of the three. A thermal scene that leaves
/// `adaptive` unset takes adaptive steps (heun, rtol 1e-3). A stiff scene,
/// where a quarter of the explicit limit is below the inertial resolution
/// (cold viscous creep), takes the implicit step instead (with method
/// "auto" or "implicit"), with dt the smallest of 1/1000 of the
/// quasi-static relaxation time 1 / max(Y/(2 eta), 3 |P|max/(4 eta)) and a
/// tenth of the output interval. The quasi-static variant takes 1/100 of
/// that relaxation time (and a tenth of the output interval).
pub(super) fn auto_dt(
    scene: &mut Scene,
    model: &PoreIso,
    noise: &PlanNoise,
    history: &PressureHistory,
) -> Result<String> {
    use crate::scene::validate::num;
    // A probe grid (one step per interval) for the knots, |P|max and the variant.
    let mut probe = scene.clone();
    probe.solver.dt = scene.output.t_end;
    probe.solver.dt_given = true;
    probe.solver.method = Method::Euler;
    probe.solver.adaptive = false;
    let g = grid(&probe, history);
    let interval = g
        .segments
        .iter()
        .map(|s| s.h * s.steps as f64)
        .fold(f64::INFINITY, f64::min);
    let (_, p_max) = g.load_range();
    let variant = choose_variant(&probe, model, noise, &g)?.variant;
    let limit = 2.0 / model.viscous_rate(model.a0);
    let t_in = if p_max > 0.0 {
        model.a0 * (model.rho / p_max).sqrt()
    } else {
        f64::INFINITY
    };
    let relax_rate = if model.eta > 0.0 {
        (model.y / (2.0 * model.eta)).max(3.0 * p_max / (4.0 * model.eta))
    } else {
        0.0
    };
    let t_relax = if relax_rate > 0.0 {
        1.0 / relax_rate
    } else {
        f64::INFINITY
    };
    let sv = &mut scene.solver;
    let out = AUTO_DT_OUTPUT_FRACTION * interval;
    let pick = |cands: &[(f64, String)]| -> (f64, String) {
        let mut best = (f64::INFINITY, String::new());
        for (x, why) in cands {
            if *x < best.0 {
                best = (*x, why.clone());
            }
        }
        best
    };
    let terms = |cands: &[(f64, String)]| -> String {
        cands
            .iter()
            .map(|(x, why)| format!("{why} = {x:.3e} s"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let explicit_ok = !matches!(sv.method, Method::Auto | Method::Implicit);
    let stiff = AUTO_DT_LIMIT_FRACTION * limit < AUTO_DT_INERTIAL_FIXED * t_in
        && !explicit_ok
        && variant != Variant::QuasiStatic;
    let cands: Vec<(f64, String)>;
    let mut how = String::new();
    if variant == Variant::QuasiStatic {
        cands = vec![
            (
                1e-2 * t_relax,
                "the quasi-static relaxation time / 100".to_string(),
            ),
            (out, "the output interval / 10".into()),
        ];
    } else if stiff {
        cands = vec![
            (
                AUTO_DT_RELAX_FRACTION * t_relax,
                "the quasi-static relaxation time / 1000".to_string(),
            ),
            (out, "the output interval / 10".into()),
        ];
        let (dt, _) = pick(&cands);
        if dt > limit && sv.method == Method::Auto {
            sv.method = Method::Implicit;
            how = format!(
                "; stiff (a quarter of the explicit viscous limit, {:.3e} s, is below the inertial resolution {:.3e} s): method implicit, fixed steps",
                AUTO_DT_LIMIT_FRACTION * limit,
                AUTO_DT_INERTIAL_FIXED * t_in
            );
        }
    } else {
        let adaptive = sv.adaptive
            || (scene.physics.thermal
                && !sv.adaptive_given
                && !sv.richardson
                && matches!(sv.method, Method::Auto | Method::Heun));
        if adaptive && !sv.adaptive {
            sv.adaptive = true;
            if sv.method == Method::Auto {
                sv.method = Method::Heun;
            }
            how = format!(
                "; thermal: adaptive steps ({}, rtol {}), base step dt",
                format!("{:?}", sv.method).to_lowercase(),
                num(sv.rtol.unwrap_or(1e-3))
            );
        }
        let (frac, words) = if adaptive {
            (AUTO_DT_INERTIAL_ADAPTIVE, "the inertial time / 100")
        } else {
            (AUTO_DT_INERTIAL_FIXED, "the inertial time / 1000")
        };
        cands = vec![
            (
                AUTO_DT_LIMIT_FRACTION * limit,
                "the explicit viscous limit at a0 / 4".to_string(),
            ),
            (frac * t_in, words.to_string()),
            (out, "the output interval / 10".into()),
        ];
    }
    let (dt, why) = pick(&cands);
    if !(dt.is_finite() && dt > 0.0 && dt >= f64::MIN_POSITIVE) {
        return Err(Error::invalid(
            "solver.dt",
            "not given",
            format!(
                "the plan cannot choose a step for this scene ({}); give solver.dt (s)",
                terms(&cands)
            ),
        ));
    }
    // Two significant digits, rounded down: a step that reads like a scene's.
    let e = dt.log10().floor() as i32;
    let mantissa = (dt / 10f64.powi(e) * 10.0 * (1.0 + 1e-9)).floor() / 10.0;
    let dt = format!("{mantissa:.1}e{e}").parse::<f64>().map_or(dt, |r| {
        if r > 0.0 && r <= dt * (1.0 + 1e-8) {
            r
        } else {
            dt
        }
    });
    sv.dt = dt;
    Ok(format!(
        "solver.dt not given: dt = {} s from {why} (rounded down to two digits), the smallest \
         of {}{how}",
        num(dt),
        terms(&cands)
    ))
}
