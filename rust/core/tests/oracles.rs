//! Physics and numerics oracles (MODEL.md sections 1, 3 and 4): the static
//! Carroll-Holt threshold, deterministic convergence orders, the eta = 0
//! energy integral, stick-slip without chattering, hard cases that must stay
//! finite, and the stiff cold-HMX case above the explicit stability limit.
//!
//! Reference values are computed here from the formulas, never taken from the
//! engine: b(s) = (s^3 + V)^(1/3), P_c = 2 Y ln(b0/a0), the energy integral
//! by Simpson quadrature in s.

use crate::common;
use common::*;
use stochpore_core::ensemble::{self, ColumnData, Control, Tables};
use stochpore_core::error::Error;
use stochpore_core::scene::{Loading, Method, Noise, Spatial, Times};
use stochpore_core::solvers::{Euler, Heun, Scheme, State};
use stochpore_core::{Overrides, Plan, Scene};

// iso-bench's constants (rust/core/scenes/iso-bench.toml).
const RHO: f64 = 1900.0;
const Y: f64 = 1.0e8;
const A0: f64 = 1.0e-6;
const B0: f64 = 2.0e-6;

fn vol() -> f64 {
    B0.powi(3) - A0.powi(3)
}

fn outer(s: f64) -> f64 {
    (s.powi(3) + vol()).cbrt()
}

/// Static threshold at a0: 2 Y ln(b0/a0) = (2Y/3) ln(alpha0/(alpha0 - 1)).
fn p_c() -> f64 {
    let alpha0 = B0.powi(3) / vol();
    2.0 * Y / 3.0 * (alpha0 / (alpha0 - 1.0)).ln()
}

/// iso-bench without noise, under a step P, with the given solver.
fn deterministic(method: Method, dt: f64, p: f64) -> Scene {
    let mut s = builtin("iso-bench");
    s.noise = Noise::None.into();
    s.loading = Loading::Step { p }.into();
    s.solver.method = method;
    s.solver.dt = dt;
    s
}

/// Work of P minus the yield dissipation from a0 down to a, per 4 pi:
/// int_a^a0 s^2 [P - 2 Y ln(b(s)/s)] ds (Simpson, 4000 intervals).
fn work(p: f64, a: f64) -> f64 {
    simpson(|s| s * s * (p - 2.0 * Y * (outer(s) / s).ln()), a, A0, 4000)
}

/// Kinetic energy per 4 pi: 0.5 rho a^4 v^2 (1/a - 1/b).
fn kinetic(s: State) -> f64 {
    0.5 * RHO * s.a.powi(4) * s.v * s.v * (1.0 / s.a - 1.0 / outer(s.a))
}

fn last(t: &Tables, col: &str, var: &str) -> f64 {
    *series(&t.moments, col, var).last().unwrap()
}

// ---------------------------------------------------------------- (a)

#[test]
fn static_threshold_holds_below_and_yields_above() {
    let pc = p_c();
    assert!((pc - 2.0 * Y * 2f64.ln()).abs() <= 1e-12 * pc);
    for method in [Method::Euler, Method::Heun] {
        let below = plan(&deterministic(method, 1e-12, 0.999 * pc), None, None, None);
        assert!(
            (below.p_threshold - pc).abs() <= 1e-12 * pc,
            "plan threshold {} vs {pc}",
            below.p_threshold
        );
        let t = run(&below, 1);
        assert!(u64s(&t.moments, "n").iter().all(|&n| n == 1));
        for (col, var, expect) in [
            ("mean", "a", A0),
            ("min", "a", A0),
            ("max", "a", A0),
            ("mean", "v", 0.0),
        ] {
            for (k, x) in series(&t.moments, col, var).iter().enumerate() {
                assert_eq!(
                    x.to_bits(),
                    expect.to_bits(),
                    "{method:?} P = 0.999 P_c: {col} {var} at output {k} is {x:e}"
                );
            }
        }

        let above = plan(&deterministic(method, 1e-12, 1.001 * pc), None, None, None);
        let t = run(&above, 1);
        let a = series(&t.moments, "mean", "a");
        let v = series(&t.moments, "mean", "v");
        assert_eq!(a[0], A0);
        for k in 1..a.len() {
            assert!(a[k] < A0, "{method:?} P = 1.001 P_c: a = a0 at output {k}");
            assert!(
                a[k] <= a[k - 1],
                "{method:?}: the pore re-opens at output {k}"
            );
        }
        assert!(v[1] < 0.0, "{method:?}: v = {} at the first output", v[1]);
    }
}

// ---------------------------------------------------------------- (b)

/// (a, v) at t_end = 1 ns (before the ~1.19 ns collapse) of the noise-free
/// iso-bench under `load`, through the ensemble runner (one path).
fn final_state(method: Method, dt: f64, load: &Loading) -> (f64, f64) {
    let mut s = deterministic(method, dt, 0.0);
    s.loading = load.clone().into();
    s.output.t_end = 1.0e-9;
    s.output.times = Times::Count(11);
    let t = run(&plan(&s, None, None, None), 1);
    assert!(last(&t, "mean", "a") > 0.2 * A0, "collapsed before t_end");
    (last(&t, "mean", "a"), last(&t, "mean", "v"))
}

fn observed_orders(method: Method, load: &Loading) -> Vec<(f64, f64)> {
    // Heun at dt = 1e-14: its error (~1e-17 m) is far below the coarsest
    // errors compared here; its own refinement check bounds it.
    let reference = final_state(Method::Heun, 1.0e-14, load);
    let check = final_state(Method::Heun, 2.0e-14, load);
    let dts = [4.0e-12, 2.0e-12, 1.0e-12, 5.0e-13];
    let errs: Vec<(f64, f64)> = dts
        .iter()
        .map(|&dt| {
            let (a, v) = final_state(method, dt, load);
            ((a - reference.0).abs(), (v - reference.1).abs())
        })
        .collect();
    let finest = errs.last().unwrap();
    assert!(
        (check.0 - reference.0).abs() < 1e-2 * finest.0,
        "the reference is not converged enough: {:e} vs {:e}",
        (check.0 - reference.0).abs(),
        finest.0
    );
    eprintln!("{method:?} {load:?}: errors (a, v) {errs:?}");
    errs.windows(2)
        .map(|w| ((w[0].0 / w[1].0).log2(), (w[0].1 / w[1].1).log2()))
        .collect()
}

#[test]
fn deterministic_convergence_orders() {
    // A step, and a linear rise from 0.5 to 1.5 GPa whose corner (0.37 ns) is
    // a grid knot: it exercises P(t) = c0 + c1 t inside the steps. (A ramp from
    // 0 would start the pore from rest at P(t*) = P_c inside a step: that kink
    // keeps the order but makes its observed value erratic at these dt.)
    let loads = [
        Loading::Step { p: 1.0e9 },
        Loading::Table {
            times: vec![0.0, 0.37e-9],
            values: vec![0.5e9, 1.5e9],
        },
    ];
    for load in &loads {
        for (method, lo, hi) in [(Method::Euler, 0.85, 1.2), (Method::Heun, 1.8, 2.3)] {
            let orders = observed_orders(method, load);
            eprintln!("{method:?} {load:?}: observed orders (a, v) {orders:.3?}");
            for (pa, pv) in orders {
                assert!(
                    (lo..=hi).contains(&pa) && (lo..=hi).contains(&pv),
                    "{method:?} under {load:?}: observed orders {pa:.3} (a), {pv:.3} (v) \
                     outside [{lo}, {hi}]"
                );
            }
        }
    }
}

// ---------------------------------------------------------------- (c)

/// Largest relative energy error |K - W| / W at t = 0.2, 0.4, 0.6, 0.8 ns of
/// a noise-free, inviscid path with step h (dividing 0.2 ns) under P = 1 GPa.
/// (The pore collapses at ~1.1 ns; a falls to ~0.6 a0 by 0.8 ns.)
fn energy_error<S: Scheme<stochpore_core::models::pore_iso::PoreIso>>(h: f64) -> f64 {
    let p = 1.0e9;
    let mut scene = deterministic(Method::Heun, h, p);
    scene.material.eta = Some(0.0);
    let pl = plan(&scene, None, None, None);
    assert_eq!(pl.model.eta, 0.0);
    let per_output = (0.2e-9 / h).round() as u64;
    assert!((per_output as f64 * h - 0.2e-9).abs() < 1e-6 * h);
    let mut worst: f64 = 0.0;
    let mut seen = 0;
    integrate::<S, _>(
        &pl.model,
        State::at(A0, 0.0),
        h,
        4 * per_output,
        constant_load(p),
        |_| 0.0,
        |j, _, s| {
            if j > 0 && j % per_output == 0 {
                assert!(s.a > 0.5 * A0, "collapsed too early: a = {:e}", s.a);
                let w = work(p, s.a);
                worst = worst.max((kinetic(s) - w).abs() / w);
                seen += 1;
            }
        },
    );
    assert_eq!(seen, 4);
    worst
}

#[test]
fn inviscid_energy_integral_along_a_path() {
    // Heun (deterministic order 2): the energy error falls ~4x per halving;
    // Euler (order 1): ~2x.
    for (name, errs, lo, hi, finest) in [
        (
            "heun",
            [4e-12, 2e-12, 1e-12, 5e-13].map(energy_error::<Heun>),
            3.2,
            5.0,
            1e-4,
        ),
        (
            "euler",
            [4e-12, 2e-12, 1e-12, 5e-13].map(energy_error::<Euler>),
            1.6,
            2.5,
            1e-2,
        ),
    ] {
        eprintln!("{name}: relative energy errors {errs:?}");
        for w in errs.windows(2) {
            let ratio = w[0] / w[1];
            assert!(
                (lo..=hi).contains(&ratio),
                "{name}: energy error ratio {ratio:.3} per halving of dt, outside [{lo}, {hi}] \
                 ({errs:?})"
            );
        }
        assert!(
            errs[3] < finest,
            "{name}: energy error {:e} at dt = 0.5 ps",
            errs[3]
        );
    }
}

// ---------------------------------------------------------------- (d)

/// The arrest radius of a pore loaded from rest by a step P > P_c with
/// eta = 0: the root a* < a0 of the energy integral W(a*) = 0.
fn arrest_radius(p: f64) -> f64 {
    let threshold = |a: f64| 2.0 * Y * (outer(a) / a).ln();
    // Equilibrium radius: threshold(a_eq) = P (the threshold grows as a falls).
    let (mut lo, mut hi) = (0.5 * A0, A0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if threshold(mid) > p {
            lo = mid
        } else {
            hi = mid
        }
    }
    let a_eq = 0.5 * (lo + hi);
    // W > 0 between a* and a0 and < 0 below a*; a* lies below a_eq.
    let (mut lo, mut hi) = (A0 - 4.0 * (A0 - a_eq), a_eq);
    assert!(work(p, lo) < 0.0 && work(p, hi) > 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if work(p, mid) > 0.0 {
            hi = mid
        } else {
            lo = mid
        }
    }
    0.5 * (lo + hi)
}

/// Step until the first arrest, then `hold` more steps; returns the arrest
/// radius. Asserts no overshoot through v = 0 and no motion after arrest.
fn arrest_and_hold<S: Scheme<stochpore_core::models::pore_iso::PoreIso>>(
    model: &stochpore_core::models::pore_iso::PoreIso,
    p: f64,
) -> f64 {
    let h = 1.0e-12;
    let hold = 20_000;
    let load = constant_load(p);
    let mut s = State::at(A0, 0.0);
    let mut steps = 0;
    loop {
        s = S::step(model, s, steps as f64 * h, h, 0.0, load);
        steps += 1;
        assert!(
            s.v <= 0.0,
            "{}: v = {:e} > 0 at step {steps} (overshoot)",
            S::NAME,
            s.v
        );
        if s.v == 0.0 && steps > 1 {
            break;
        }
        assert!(
            steps < 100_000,
            "{}: no arrest within {steps} steps",
            S::NAME
        );
    }
    assert!(s.a < A0, "{}: never moved", S::NAME);
    let arrested = s;
    for j in 0..hold {
        s = S::step(model, s, (steps + j) as f64 * h, h, 0.0, load);
        assert!(
            s.v == 0.0 && s.a.to_bits() == arrested.a.to_bits(),
            "{}: moved {j} steps after arrest: a = {:e}, v = {:e}",
            S::NAME,
            s.a,
            s.v
        );
    }
    eprintln!(
        "{}: arrest after {steps} steps at a = {:e}",
        S::NAME,
        arrested.a
    );
    arrested.a
}

#[test]
fn stick_slip_arrests_at_the_energy_root_without_chattering() {
    let p = 1.01 * p_c();
    let mut scene = deterministic(Method::Euler, 1e-12, p);
    scene.material.eta = Some(0.0);
    let model = plan(&scene, None, None, None).model;
    let a_star = arrest_radius(p);
    for (name, a_arr, tol) in [
        // h = 1 ps: Euler is O(h) (3e-4 seen), Heun far better (1e-8 seen).
        ("euler", arrest_and_hold::<Euler>(&model, p), 2e-3),
        ("heun", arrest_and_hold::<Heun>(&model, p), 1e-6),
    ] {
        let rel = (a_arr - a_star).abs() / (A0 - a_star);
        eprintln!("{name}: arrest radius {a_arr:e}, energy root {a_star:e}, rel. error {rel:e}");
        assert!(
            rel < tol,
            "{name}: arrests at {a_arr:e}, the energy integral says {a_star:e} ({rel:e} of the \
             travel)"
        );
    }
}

#[test]
fn below_threshold_without_noise_nothing_moves() {
    // Step API: a noisy model given dw = 0, compression and tension below P_c.
    let mut scene = builtin("iso-bench");
    scene.noise = Noise::Constant {
        sigma0: 1.0e4,
        spatial: Spatial::Uniform,
    }
    .into();
    let model = plan(&scene, Some(64), None, None).model;
    let start = State::at(A0, 0.0);
    for p in [0.99 * p_c(), -0.99 * p_c(), 0.0] {
        for (name, end) in [
            (
                "euler",
                noise_free_end::<Euler, _>(&model, start, 1e-12, 20_000, p),
            ),
            (
                "heun",
                noise_free_end::<Heun, _>(&model, start, 1e-12, 20_000, p),
            ),
        ] {
            assert_eq!(
                (end.a.to_bits(), end.v.to_bits()),
                (start.a.to_bits(), start.v.to_bits()),
                "{name} at P = {p:e}: state changed to {end:?}"
            );
        }
    }
    // Ensemble: sigma0 = 0 is the noise-free variant; one path, never moving.
    for method in [Method::Euler, Method::Heun] {
        let mut s = deterministic(method, 1e-12, 0.99 * p_c());
        s.noise = Noise::Constant {
            sigma0: 0.0,
            spatial: Spatial::Uniform,
        }
        .into();
        let pl = plan(&s, Some(500), None, None);
        assert_eq!(pl.paths, 1);
        let t = run(&pl, 1);
        assert!(series(&t.moments, "mean", "a").iter().all(|&a| a == A0));
        assert!(series(&t.moments, "mean", "v").iter().all(|&v| v == 0.0));
    }
}

// ---------------------------------------------------------------- (e)

/// Every f64 of the moments and events tables is finite, except skew and
/// kurt where std == 0 (undefined: NaN); quantiles lie within [min, max].
fn assert_finite_tables(t: &Tables, what: &str) {
    let std = f64s(&t.moments, "std");
    for c in &t.moments.columns {
        let ColumnData::F64(xs) = &c.data else {
            continue;
        };
        for (i, x) in xs.iter().enumerate() {
            let undefined = (c.name == "skew" || c.name == "kurt") && std[i] == 0.0;
            assert!(
                x.is_finite() || (undefined && x.is_nan()),
                "{what}: moments.{} row {i} = {x} (std {:e})",
                c.name,
                std[i]
            );
        }
    }
    let (lo, hi) = (f64s(&t.moments, "min"), f64s(&t.moments, "max"));
    for c in t.moments.columns.iter().filter(|c| c.name.starts_with('q')) {
        let ColumnData::F64(xs) = &c.data else {
            panic!("{what}: quantile column {} is not f64", c.name)
        };
        for (i, x) in xs.iter().enumerate() {
            assert!(
                lo[i] <= *x && *x <= hi[i],
                "{what}: {} row {i} outside [min, max]",
                c.name
            );
        }
    }
    assert_events_finite(t, what);
}

fn hard_run(scene: &Scene, paths: u64, what: &str) -> Tables {
    let pl = plan(scene, Some(paths), Some(3), None);
    match ensemble::run(&pl, 1, &Control::default()) {
        Ok(t) => {
            assert_finite_tables(&t, what);
            t
        }
        Err(e) => panic!("{what}: {e}"),
    }
}

#[test]
fn strong_noise_stays_finite() {
    for method in [Method::Euler, Method::Heun] {
        for spatial in [Spatial::Uniform, Spatial::White] {
            let mut s = builtin("iso-bench");
            s.solver.method = method;
            s.noise = Noise::Constant {
                sigma0: 1.0e6,
                spatial,
            }
            .into();
            s.output.collapse = 1.0e-3;
            s.output.variables = ALL_VARS.to_vec();
            let what = format!("sigma0 = 1e6 {method:?} {spatial:?}");
            let t = hard_run(&s, 200, &what);
            // The noise is strong enough to collapse paths; collapsed paths
            // sit exactly at the absorbing radius.
            let frac = f64s(&t.events, "fraction");
            assert!(
                *frac.last().unwrap() > 0.1,
                "{what}: collapse fractions {frac:?}"
            );
            assert_eq!(last(&t, "min", "a"), 1.0e-3 * A0, "{what}");
        }
    }
}

#[test]
fn near_total_collapse_stays_finite() {
    for method in [Method::Euler, Method::Heun] {
        let mut s = builtin("iso-bench");
        s.solver.method = method;
        s.loading = Loading::Step { p: 3.0e9 }.into();
        s.output.collapse = 1.0e-4;
        s.output.variables = ALL_VARS.to_vec();
        let what = format!("P = 3 GPa, collapse 1e-4, {method:?}");
        let t = hard_run(&s, 128, &what);
        let frac = f64s(&t.events, "fraction");
        assert_eq!(
            *frac.last().unwrap(),
            1.0,
            "{what}: not all collapsed: {frac:?}"
        );
        assert_eq!(last(&t, "max", "a"), 1.0e-4 * A0, "{what}");
        assert_eq!(last(&t, "max", "v"), 0.0, "{what}");
    }
}

#[test]
fn tension_expands_pores_finitely() {
    for method in [Method::Euler, Method::Heun] {
        for p in [-3.0e8, -1.0e9] {
            let mut s = builtin("iso-bench");
            s.solver.method = method;
            s.loading = Loading::Step { p }.into();
            s.noise = Noise::Constant {
                sigma0: 1.0e6,
                spatial: Spatial::Uniform,
            }
            .into();
            s.output.variables = ALL_VARS.to_vec();
            let what = format!("P = {p:e}, sigma0 = 1e6, {method:?}");
            let t = hard_run(&s, 200, &what);
            assert!(last(&t, "max", "a") > 5.0 * A0, "{what}: no pore expanded");
            assert!(
                last(&t, "mean", "v") > 0.0,
                "{what}: mean v {}",
                last(&t, "mean", "v")
            );
        }
    }
}

/// Stronger tension: some paths run away (a thin shell under constant
/// tension expands without bound in finite time: a'' ~ 3 a^2 |P| / (rho V)).
/// The engine must report it (Err) or keep its tables finite, not panic or
/// return inf/NaN.
#[test]
fn runaway_tension_is_an_error_or_finite() {
    for method in [Method::Euler, Method::Heun] {
        let mut s = builtin("iso-bench");
        s.solver.method = method;
        s.loading = Loading::Step { p: -3.0e9 }.into();
        s.noise = Noise::Constant {
            sigma0: 1.0e6,
            spatial: Spatial::Uniform,
        }
        .into();
        let what = format!("P = -3 GPa, sigma0 = 1e6, {method:?}");
        let pl = plan(&s, Some(200), None, None);
        let out = std::panic::catch_unwind(|| ensemble::run(&pl, 1, &Control::default()));
        match out {
            Err(_) => panic!("{what}: the run panicked"),
            Ok(Err(Error::NonFinite { .. })) => {}
            Ok(Err(e)) => panic!("{what}: unexpected error {e}"),
            Ok(Ok(t)) => assert_finite_tables(&t, &what),
        }
    }
}

// ---------------------------------------------------------------- (f)

// hmx-step's resolved constants, from MODEL.md's HMX row at T0 = 300 K.
const HMX_RHO: f64 = 1903.0;
const HMX_A0: f64 = 5.0e-6;
const HMX_ALPHA0: f64 = 1.3;

fn hmx_eta() -> f64 {
    0.45 * (7750.0_f64 * (1.0 / 300.0 - 1.0 / 550.0)).exp()
}

/// Viscous damping rate of v at radius a: 4 eta (1 - a^3/b^3) / (rho a^2 (1 - a/b)).
fn hmx_rate(a: f64) -> f64 {
    let vol = HMX_A0.powi(3) / (HMX_ALPHA0 - 1.0);
    let x = a / (a.powi(3) + vol).cbrt();
    4.0 * hmx_eta() * (1.0 - x.powi(3)) / (HMX_RHO * a * a * (1.0 - x))
}

#[test]
fn hmx_step_plan_reports_its_stability_limits() {
    let scene = builtin("hmx-step");
    let pl = plan(&scene, Some(64), None, None);
    let y = 5.72e8 * (1.0 - 300.0 / 550.0);
    let pc = 2.0 * y / 3.0 * (HMX_ALPHA0 / (HMX_ALPHA0 - 1.0)).ln();
    assert!(
        (pl.p_threshold - pc).abs() <= 1e-9 * pc,
        "{} vs {pc}",
        pl.p_threshold
    );
    assert!((pl.material.eta - hmx_eta()).abs() <= 1e-9 * hmx_eta());
    let limit = 2.0 / hmx_rate(HMX_A0);
    let st = pl.stability;
    assert!(
        (st.dt_limit_at_a0 - limit).abs() <= 1e-9 * limit,
        "{st:?} vs {limit:e}"
    );
    let at_collapse = 2.0 / hmx_rate(pl.model.a_min);
    assert!((st.dt_limit_at_collapse - at_collapse).abs() <= 1e-9 * at_collapse);
    // dt = 1e-13 is stable at a0 but not below `unstable_below`, where
    // dt * rate = 2: the plan warns about that radius.
    let dt = scene.solver.dt;
    assert!(dt < limit);
    assert!(st.unstable_below > pl.model.a_min && st.unstable_below < HMX_A0);
    assert!((dt * hmx_rate(st.unstable_below) - 2.0).abs() < 1e-9);
    assert!(
        pl.warnings.iter().any(|w| w.contains("radii below")),
        "no warning about the unstable radii: {:?}",
        pl.warnings
    );
}

/// Above the explicit limit at a0 every step amplifies v, so a run would
/// return noise or spurious collapses: the plan must refuse such a dt, naming
/// the key, while a dt just under the limit is accepted.
#[test]
fn hmx_step_above_the_stability_limit_is_refused() {
    let scene = builtin("hmx-step");
    let limit = 2.0 / hmx_rate(HMX_A0);
    for dt in [1.0e-11, 3.0e-13, 1.01 * limit] {
        let mut s = scene.clone();
        s.solver.dt = dt;
        // The plan is made (so `check` can show it, with a warning) but a run
        // is refused before any step is taken.
        let pl = Plan::new(&s, &Overrides::default()).unwrap_or_else(|e| panic!("plan: {e}"));
        assert!(pl.warnings.iter().any(|w| w.contains("stability limit")));
        match ensemble::run(&pl, 1, &Control::default()) {
            Err(Error::Invalid { key, reason, .. }) => {
                assert_eq!(key, "solver.dt");
                assert!(reason.contains("stability limit"), "{reason}");
            }
            Err(e) => panic!("dt = {dt:e}: unexpected error {e}"),
            Ok(_) => panic!("dt = {dt:e} above the limit {limit:e} was run"),
        }
    }
    let mut s = scene.clone();
    s.solver.dt = 0.99 * limit;
    let pl = Plan::new(&s, &Overrides::default()).unwrap_or_else(|e| panic!("plan: {e}"));
    assert!(pl.check_runnable().is_ok());
}
