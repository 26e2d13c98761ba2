//! Hot-spot numerics: the high-order nodal temperature field, the collapse
//! state located at a = a_min on the same Brownian path, the noise's work in
//! the energy balance, and the rate-independent (eta_m = 0) thermal model.

use crate::common;

use common::*;
use stochpore_core::Scene;
use stochpore_core::scene::plan::Variant;
use stochpore_core::scene::{Discretization, Method, NoiseKind, Times, Var};

/// hmx-hotspot without noise, to t_end = 20 ns (collapse at ~12.9 ns).
fn quiet(method: Method, dt: f64, adaptive: Option<f64>) -> Scene {
    let mut s = builtin("hmx-hotspot");
    s.noise.kind = NoiseKind::None;
    s.noise.sigma0 = None;
    s.noise.spatial = None;
    s.solver.method = method;
    s.solver.dt = dt;
    s.solver.adaptive = adaptive.is_some();
    s.solver.rtol = adaptive;
    s.output.times = Times::Count(3);
    s.output.profiles = false;
    s.output.sample_paths = 0;
    s.output.variables = vec![Var::A, Var::TSurface, Var::Work, Var::Kinetic, Var::Heat];
    s
}

fn last(t: &stochpore_core::ensemble::Tables, var: &str) -> f64 {
    *series(&t.moments, "mean", var).last().unwrap()
}

fn collapse_t_surface(s: &Scene) -> f64 {
    let t = run(&plan(s, None, None, None), 1);
    let ev = &t.events;
    let frac = f64s(ev, "fraction");
    let names = strs(ev, "event");
    let done = names
        .iter()
        .zip(frac)
        .any(|(n, f)| n == "collapse" && *f == 1.0);
    assert!(done, "the pore must collapse by t_end");
    last(&t, "T_surface")
}

#[test]
fn collapse_temperature_is_the_state_at_a_min() {
    // The fixed-step path used to keep the state of its last step inside the
    // domain: at 2 ps one step spans several collapse radii near a_min, and
    // T_surface came out ~270 K low (724 K against ~994 K). Located on the
    // same path, the fixed steps converge to the adaptive reference, and the
    // default adaptive tolerance is within 1e-4 of it.
    let reference = collapse_t_surface(&quiet(Method::Heun, 2e-12, Some(1e-7)));
    let default = collapse_t_surface(&quiet(Method::Heun, 2e-12, Some(1e-3)));
    eprintln!("T_surface at collapse: reference {reference} K, rtol 1e-3 {default} K");
    assert!((default - reference).abs() < 1e-4 * reference);
    let dts = [1e-12, 5e-13, 2.5e-13, 1.25e-13];
    let errs = |method: Method| -> Vec<f64> {
        let e: Vec<f64> = dts
            .iter()
            .map(|&dt| (collapse_t_surface(&quiet(method, dt, None)) - reference).abs())
            .collect();
        let orders: Vec<f64> = e.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        eprintln!("{method:?}: errors {e:?} K, orders {orders:?}");
        e
    };
    // Heun: within 1% already at 1 ps, and falling at order > 1 (measured
    // 1.1, 1.8, 1.6). The final approach (wall speed ~ a^-3/2, a_min / |v|
    // ~ 0.25 ps) keeps fixed steps short of order 2 here: why the scene is
    // adaptive.
    let heun = errs(Method::Heun);
    assert!(heun[0] < 1e-2 * reference, "{heun:?}");
    let p = (heun[0] / heun[3]).log2() / 3.0;
    assert!(p > 1.0, "heun: mean order {p} ({heun:?})");
    // Euler: first order with a large constant there; it must still fall.
    let euler = errs(Method::Euler);
    assert!(euler.windows(2).all(|w| w[1] < w[0]), "{euler:?}");
    assert!(
        euler[3] < 0.5 * euler[0] && euler[3] < 3e-2 * reference,
        "{euler:?}"
    );
}

#[test]
fn collapse_time_and_state_refine_with_the_tolerance() {
    // Adaptive steps locate the crossing below dt_min: the collapse time and
    // T_surface there converge as rtol falls.
    let t_c = |rtol: f64| {
        let s = quiet(Method::Heun, 2e-12, Some(rtol));
        let t = run(&plan(&s, None, None, None), 1);
        let ev = &t.events;
        let i = strs(ev, "event")
            .iter()
            .rposition(|n| n == "collapse")
            .unwrap();
        (f64s(ev, "t_hit_mean")[i], last(&t, "T_surface"))
    };
    let (tr, xr) = t_c(1e-8);
    let (mut dt_prev, mut dx_prev) = (f64::INFINITY, f64::INFINITY);
    for rtol in [1e-3, 1e-4, 1e-5] {
        let (tc, xc) = t_c(rtol);
        let (dt, dx) = ((tc - tr).abs(), (xc - xr).abs());
        eprintln!("rtol {rtol:e}: |t_c - ref| {dt:e} s, |T_s - ref| {dx:e} K");
        assert!(dt < 1e-3 * tr * rtol.sqrt() && dx < 1e-2 * xr * rtol.sqrt());
        assert!(dt <= dt_prev && dx <= dx_prev);
        (dt_prev, dx_prev) = (dt, dx);
    }
}

#[test]
fn noise_work_closes_the_energy_balance() {
    // The random stress works on the wall (a Stratonovich integral): with
    // it booked, work + noise_work = kinetic + heat on every path, to the
    // time step's order. Before collapse, on one tree path per dt.
    let mut s = builtin("hmx-hotspot");
    s.solver.adaptive = false;
    s.solver.brownian = stochpore_core::scene::BrownianKind::Tree;
    s.physics.shells = 16.into();
    // Before any path collapses (the mean collapse is at ~12.9 ns).
    s.output.t_end = 5e-9;
    s.output.times = Times::Count(2);
    s.output.profiles = false;
    s.output.sample_paths = 8;
    s.output.variables = vec![Var::A, Var::Work, Var::NoiseWork, Var::Balance];
    let worst = |dt: f64| {
        let mut s = s.clone();
        s.solver.dt = dt;
        let t = run(&plan(&s, Some(8), Some(3), None), 1);
        let p = &t.paths;
        let (vars, vals) = (strs(p, "variable"), f64s(p, "value"));
        let pick = |name: &str| -> Vec<f64> {
            vars.iter()
                .zip(vals)
                .filter(|(v, _)| *v == name)
                .map(|(_, x)| *x)
                .collect()
        };
        let (bal, work, nw) = (pick("balance"), pick("work"), pick("noise_work"));
        let w = work.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let n = nw.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        // The noise's share is no rounding error: without it the balance fails.
        assert!(n > 1e-2 * w, "noise work {n:e} of work {w:e}");
        bal.iter().fold(0.0_f64, |m, x| m.max(x.abs())) / w
    };
    let errs: Vec<f64> = [4e-12, 2e-12, 1e-12].iter().map(|&dt| worst(dt)).collect();
    let p = (errs[0] / errs[2]).log2() / 2.0;
    eprintln!("max |balance| / work per path: {errs:?}, order {p:.2}");
    assert!(errs[2] < 1e-4, "{errs:?}");
    assert!(p > 0.9, "balance order {p} ({errs:?})");
}

#[test]
fn noisy_hotspot_balance_at_the_default_tolerance() {
    // The shipped scene (adaptive, through collapse): the mean balance is
    // below 1e-3 of the mean work once the noise's work is in it.
    let s = builtin("hmx-hotspot");
    let t = run(&plan(&s, Some(64), Some(7), None), 2);
    let (bal, work, nw) = (
        last(&t, "balance"),
        last(&t, "work"),
        last(&t, "noise_work"),
    );
    eprintln!("mean balance {bal:e} J, work {work:e} J, noise_work {nw:e} J");
    assert!(bal.abs() < 1e-3 * work, "{bal:e} of {work:e}");
    assert!(nw > 1e-2 * work, "noise work {nw:e}");
}

/// Largest |T - T_closed| / (T_closed - T0) over heated points, and the
/// relative gap in a, for the eta = 0 thermal model through the nodal ODEs.
fn nodal_closed_form_gap(shells: u32) -> (f64, f64, usize) {
    let mut s = quiet(Method::Heun, 2.5e-13, None);
    s.material = stochpore_core::scene::Material {
        name: Some("HMX-draft".into()),
        eta_m: Some(0.0),
        b: None,
        ..Default::default()
    };
    s.physics.shells = shells.into();
    s.physics.discretization = Discretization::Nodes;
    s.output.t_end = 6e-9;
    s.output.times = Times::Count(4);
    s.output.profiles = true;
    closed_form_gap(&s)
}

#[test]
fn eta_m_zero_follows_the_closed_form_at_the_nodes() {
    // eta_m = 0 (rate-independent) is a valid thermal material; each point
    // then obeys T = Tm - (Tm - T0)(r/R)^k exactly, and the nodes carry the
    // pointwise ODE, so only the time step and the stress quadrature part
    // them from the closed form.
    let (e, da, n) = nodal_closed_form_gap(64);
    eprintln!("nodal closed-form gap at 64 points: T {e:e}, a {da:e}, {n} heated");
    assert!(n > 40, "the test must see heated points ({n})");
    assert!(e < 1e-6, "T gap {e:e}");
    assert!(da < 1e-6, "a gap {da:e}");
}

#[test]
fn eta_m_zero_is_accepted_with_noise() {
    let mut s = builtin("hmx-hotspot");
    s.material.eta_m = Some(0.0);
    s.output.profiles = false;
    s.output.t_end = 4e-9;
    let p = plan(&s, Some(8), None, None);
    assert_eq!(p.variant, Variant::ThermalShells);
    let t = run(&p, 1);
    assert!(f64s(&t.moments, "mean").iter().all(|x| x.is_finite()));
}
