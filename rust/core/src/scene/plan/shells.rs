//! `physics.shells = "auto"`: the fewest shells whose spatial error in a and
//! T_surface stays below `physics.spatial_rtol`.
//!
//! An a-priori rule calibrated by pilots: the scene without noise, one path,
//! at N and 2N points on tightly controlled adaptive steps (so the time
//! error is far below the spatial one and nearly the same in both runs).
//! Their difference, scaled by the field's order p (Richardson),
//! estimates the error at N; the error then falls as N^-p. The comparison
//! stops where the pore reaches 0.05 a0 (the pilots keep the scene's
//! collapse radius: it grades the mass coordinate).

use super::Plan;
use super::quiet::{means, quiet};
use crate::ensemble::monitor::Control;
use crate::error::{Error, Result};
use crate::models::pore_thermal::{Discretization, PANEL};
use crate::scene::schema::{Method, Scene, Shells, Times, Var};
use crate::scene::validate::MAX_SHELLS;
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

/// Output times of a pilot over [0, t_end].
const PILOT_TIMES: u64 = 401;
/// First pilot count: 4 Gauss-Legendre panels (or 16 cells).
const FIRST: u32 = 16;
/// Fewest points chosen.
const FEWEST: u32 = 8;
/// Radius (fraction of a0) where the comparison ends.
const END_RADIUS: f64 = 0.05;

/// What the rule chose, for `check` and the plan's info.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ShellChoice {
    pub shells: u32,
    /// Estimated max relative spatial error in a and T_surface at `shells`.
    pub error: f64,
    pub rule: String,
}

/// Measured order of the field in the point count: Gauss-Legendre panels
/// converge at 4 or better, piecewise-constant cells at 2.
fn order(d: Discretization) -> f64 {
    match d {
        Discretization::Nodes => 4.0,
        Discretization::Cells => 2.0,
    }
}

/// Pick the shell count of a thermal scene under `shells = "auto"`.
pub fn choose(scene: &Scene) -> Result<ShellChoice> {
    let rtol = scene.physics.spatial_rtol;
    let disc = scene.physics.discretization;
    let p = order(disc);
    let unit = match disc {
        Discretization::Nodes => "nodes",
        Discretization::Cells => "cells",
    };
    let mut n = FIRST;
    let mut coarse = pilot(scene, n)?;
    loop {
        let fine = pilot(scene, 2 * n)?;
        let gap = distance(&coarse, &fine, END_RADIUS * scene.geometry.a0);
        // Richardson: e(N) = |P_N - P_2N| / (1 - 2^-p).
        let e_n = gap / (1.0 - 2f64.powf(-p));
        let want = f64::from(n) * (e_n / rtol).powf(1.0 / p);
        // Trust the power law up to 2x beyond the finest pilot.
        if want <= f64::from(4 * n) {
            let step = if disc == Discretization::Nodes {
                PANEL as u32
            } else {
                1
            };
            let shells = ((want.ceil() as u32).max(FEWEST)).div_ceil(step) * step;
            let error = e_n * (f64::from(n) / f64::from(shells)).powf(p);
            let rule = format!(
                "{shells} {unit}, estimated spatial error {error:.1e} in a and T_surface up to \
                 a = {END_RADIUS} a0 (spatial_rtol {rtol:e}; noise-free pilots at {n} and {} \
                 {unit} differ by {gap:.1e}, order {p} assumed)",
                2 * n
            );
            return Ok(ShellChoice {
                shells,
                error,
                rule,
            });
        }
        if 4 * n > MAX_SHELLS {
            return Err(Error::invalid(
                "physics.spatial_rtol",
                crate::sections::check::num(rtol),
                format!(
                    "needs about {want:.0} {unit} (noise-free pilots at {n} and {} differ by \
                     {gap:.1e}), beyond the {MAX_SHELLS} allowed: raise spatial_rtol or give \
                     physics.shells",
                    2 * n
                ),
            ));
        }
        n *= 2;
        coarse = fine;
    }
}

/// a (m) and T_surface (K) of the noise-free pilot at `n` points, at the
/// pilot's output times.
pub fn pilot(scene: &Scene, n: u32) -> Result<Series> {
    let mut s = quiet(scene, vec![Var::A, Var::TSurface]);
    s.physics.shells = Shells::Count(n);
    let t_end = s.output.t_end;
    s.output.times = Times::Count(PILOT_TIMES);
    let sv = &mut s.solver;
    sv.method = Method::Heun;
    sv.adaptive = true;
    sv.adaptive_given = true;
    sv.richardson = false;
    sv.brownian = Default::default();
    sv.rtol = Some(scene.physics.spatial_rtol * 1e-2);
    sv.atol = None;
    sv.dt_min = None;
    sv.dt_max = None;
    // The scene's own dt does not bound the pilot's cost: a base step of
    // t_end / 400, refined where needed, within the explicit limit at a0.
    sv.dt = t_end / (PILOT_TIMES - 1) as f64;
    sv.dt_given = true;
    let mut plan = Plan::compile(s.clone()).map_err(|e| pilot_failed(n, &e.to_string()))?;
    if plan.refusal.is_some() {
        s.solver.dt = 0.5 * plan.stability.dt_limit_at_a0;
        plan = Plan::compile(s).map_err(|e| pilot_failed(n, &e.to_string()))?;
    }
    if let Some(r) = &plan.refusal {
        return Err(pilot_failed(n, r));
    }
    // `check` and `run` of one scene, and scenes that differ only in their
    // noise, ensemble or outputs, share their pilots.
    let key = format!("{n}\n{}", toml::to_string(&plan.scene).unwrap_or_default());
    static PILOTS: OnceLock<Mutex<HashMap<String, Series>>> = OnceLock::new();
    let memo = PILOTS.get_or_init(Default::default);
    if let Some(hit) = memo.lock().ok().and_then(|m| m.get(&key).cloned()) {
        return Ok(hit);
    }
    let tables = crate::ensemble::run(&plan, 1, &Control::default())?;
    let out = (
        means(&tables.moments, "a"),
        means(&tables.moments, "T_surface"),
    );
    if let Ok(mut m) = memo.lock() {
        if m.len() >= 256 {
            m.clear();
        }
        m.insert(key, out.clone());
    }
    Ok(out)
}

type Series = (Vec<f64>, Vec<f64>);

fn pilot_failed(n: u32, why: &str) -> Error {
    Error::invalid(
        "physics.shells",
        "\"auto\"",
        format!(
            "the pilot run at {n} points that picks the count cannot run ({why}); give a count"
        ),
    )
}

/// Max relative difference of a and T_surface between two pilots, over
/// the times where the finer one's radius is at least `a_end` (m).
pub fn distance(c: &Series, f: &Series, a_end: f64) -> f64 {
    let upto = f.0.iter().take_while(|&&a| a >= a_end).count();
    let rel = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .take(upto)
            .map(|(p, q)| ((p - q) / q).abs())
            .fold(0.0, f64::max)
    };
    rel(&c.0, &f.0).max(rel(&c.1, &f.1))
}
