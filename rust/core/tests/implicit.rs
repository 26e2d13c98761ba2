//! The drift-implicit solver (`method = "implicit"`): stable and first order
//! far above the explicit viscous limit of cold HMX, first order on the
//! non-stiff iso-bench, the exact static threshold, and the plan accepting a
//! dt above the explicit limit for it alone.
//!
//! References are independent integrations: the explicit Heun (deterministic
//! order 2) at a step well inside its stability limit, checked by halving.

use crate::common;
use common::*;
use stochpore_core::ensemble::{ColumnData, Tables};
use stochpore_core::error::Error;
use stochpore_core::scene::{Loading, Method, Noise, Spatial, Times};
use stochpore_core::solvers::{Implicit, State};
use stochpore_core::{Overrides, Plan, Scene};

// iso-bench's constants (rust/core/scenes/iso-bench.toml).
const Y: f64 = 1.0e8;
const A0: f64 = 1.0e-6;
const B0: f64 = 2.0e-6;

/// iso-bench's static threshold 2 Y ln(b0/a0) (Pa).
fn p_c() -> f64 {
    2.0 * Y * (B0 / A0).ln()
}

/// hmx-step's explicit limit 2 / lambda(a0) (s), as the plan reports it
/// (oracles.rs checks that number against the formula).
fn hmx_limit() -> f64 {
    plan(&builtin("hmx-step"), Some(64), None, None)
        .stability
        .dt_limit_at_a0
}

fn with_solver(mut s: Scene, method: Method, dt: f64) -> Scene {
    s.solver.method = method;
    s.solver.dt = dt;
    s
}

fn noise_free(name: &str, method: Method, dt: f64) -> Scene {
    let mut s = with_solver(builtin(name), method, dt);
    s.noise = Noise::None.into();
    s
}

fn max_abs_diff(x: &[f64], y: &[f64]) -> f64 {
    assert_eq!(x.len(), y.len());
    x.iter()
        .zip(y)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// Observed order between two (step, error) pairs.
fn order((h1, e1): (f64, f64), (h2, e2): (f64, f64)) -> f64 {
    (e1 / e2).ln() / (h1 / h2).ln()
}

/// Every f64 of the moments and events tables is finite, except skew and
/// kurt where std == 0 (undefined: NaN).
fn assert_finite(t: &Tables, what: &str) {
    let std = f64s(&t.moments, "std");
    for c in &t.moments.columns {
        let ColumnData::F64(xs) = &c.data else {
            continue;
        };
        for (i, x) in xs.iter().enumerate() {
            let undefined = (c.name == "skew" || c.name == "kurt") && std[i] == 0.0;
            assert!(
                x.is_finite() || (undefined && x.is_nan()),
                "{what}: moments.{} row {i} = {x}",
                c.name
            );
        }
    }
    assert_events_finite(t, what);
}

// ---------------------------------------------------------------- (a)

#[test]
fn hmx_step_runs_stably_at_100_times_the_explicit_limit() {
    let dt = 100.0 * hmx_limit();
    let pl = plan(
        &with_solver(builtin("hmx-step"), Method::Implicit, dt),
        None,
        None,
        None,
    );
    assert_eq!(pl.paths, 2000);
    let t = run(&pl, 2);
    assert_finite(&t, "hmx-step, implicit at 100x the limit");
    assert!(
        u64s(&t.events, "count").iter().all(|&c| c == 0),
        "paths collapsed: {:?}",
        u64s(&t.events, "count")
    );
    assert!(u64s(&t.moments, "n").iter().all(|&n| n == 2000));
    // An unstable step would throw a far from a0 within a few steps; the
    // creep moves it by ~1e-10 m in 2 ns, the noise spreads it by as much.
    let (lo, hi) = (
        series(&t.moments, "min", "a"),
        series(&t.moments, "max", "a"),
    );
    for (k, (l, h)) in lo.iter().zip(&hi).enumerate() {
        assert!(
            (l - 5.0e-6).abs() < 1e-3 * 5.0e-6 && (h - 5.0e-6).abs() < 1e-3 * 5.0e-6,
            "output {k}: a in [{l:e}, {h:e}]"
        );
    }
}

/// a(t) and v(t) of the noise-free hmx-step, and the step used.
fn hmx_path(method: Method, dt: f64) -> (Vec<f64>, Vec<f64>, f64) {
    let pl = plan(&noise_free("hmx-step", method, dt), None, None, None);
    let h = pl.grid.segments[0].h;
    // Output times are multiples of 0.1 ns in floating point: equal steps up
    // to rounding.
    assert!(pl.grid.segments.iter().all(|s| (s.h - h).abs() < 1e-9 * h));
    let t = run(&pl, 1);
    (
        series(&t.moments, "mean", "a"),
        series(&t.moments, "mean", "v"),
        h,
    )
}

#[test]
fn hmx_step_creep_converges_at_first_order_above_the_explicit_limit() {
    // The pore creeps at the slaved rate v ~ -(P - P_c)/(lambda rho a (1 - x))
    // ~ -0.05 m/s, i.e. ~1e-10 m in 2 ns: the transient of 1/lambda ~ 0.1 ps is
    // resolved by no implicit step here. The error is far above rounding
    // (~1e-21 m in a), so the order is observable: 1.9e-17 m at 100x, 9.7e-18 m
    // at 50x were seen, 2e-7 of the displacement.
    let limit = hmx_limit();
    let (ra, rv, _) = hmx_path(Method::Heun, 0.25 * limit);
    let (ca, cv, _) = hmx_path(Method::Heun, 0.125 * limit);
    let disp = ra[0] - ra[ra.len() - 1];
    assert!(disp > 5e-11, "the reference barely moves: {disp:e} m");
    let errs: Vec<(f64, f64, f64)> = [100.0, 50.0]
        .iter()
        .map(|f| {
            let (a, v, h) = hmx_path(Method::Implicit, f * limit);
            assert!(h > 45.0 * limit, "step {h:e} vs limit {limit:e}");
            (h, max_abs_diff(&a, &ra), max_abs_diff(&v, &rv))
        })
        .collect();
    eprintln!(
        "implicit on hmx-step: (h, max |a err| m, max |v err| m/s) {errs:?}; displacement {disp:e} m"
    );
    // The Heun reference (order 2) must be far more accurate than the errors
    // measured: its own halving bounds its error.
    let (ref_a, ref_v) = (max_abs_diff(&ra, &ca), max_abs_diff(&rv, &cv));
    assert!(
        ref_a < 1e-2 * errs[1].1 && ref_v < 1e-2 * errs[1].2,
        "reference not converged: {ref_a:e} m, {ref_v:e} m/s"
    );
    let (pa, pv) = (
        order((errs[0].0, errs[0].1), (errs[1].0, errs[1].1)),
        order((errs[0].0, errs[0].2), (errs[1].0, errs[1].2)),
    );
    eprintln!("observed orders: a {pa:.3}, v {pv:.3}");
    for (what, p) in [("a", pa), ("v", pv)] {
        assert!(
            (0.8..=1.2).contains(&p),
            "observed order {p:.3} in {what}, outside [0.8, 1.2]"
        );
    }
    // The measured error constant: |a err| <= C h with C = 1e-6 m/s covers
    // 100x and 50x (the Python comparison at dt = 1e-11 s relies on it).
    for &(h, ea, _) in &errs {
        assert!(ea < 1.0e-6 * h, "a error {ea:e} m at h = {h:e} s");
    }
}

// ---------------------------------------------------------------- (b)

/// (a, v) at 1 ns (before the ~1.19 ns collapse) of the noise-free iso-bench.
fn iso_final(method: Method, dt: f64) -> (f64, f64) {
    let mut s = noise_free("iso-bench", method, dt);
    s.output.t_end = 1.0e-9;
    s.output.times = Times::Count(11);
    let t = run(&plan(&s, None, None, None), 1);
    let (a, v) = (
        series(&t.moments, "mean", "a"),
        series(&t.moments, "mean", "v"),
    );
    assert!(a[a.len() - 1] > 0.2 * A0, "collapsed before t_end");
    (a[a.len() - 1], v[v.len() - 1])
}

#[test]
fn iso_bench_converges_at_first_order() {
    let reference = iso_final(Method::Heun, 1.0e-14);
    let check = iso_final(Method::Heun, 2.0e-14);
    let dts = [4.0e-12, 2.0e-12, 1.0e-12, 5.0e-13];
    let errs: Vec<(f64, f64)> = dts
        .iter()
        .map(|&dt| {
            let (a, v) = iso_final(Method::Implicit, dt);
            ((a - reference.0).abs(), (v - reference.1).abs())
        })
        .collect();
    eprintln!("implicit on iso-bench: errors (a m, v m/s) at {dts:?}: {errs:?}");
    assert!(
        (check.0 - reference.0).abs() < 1e-2 * errs[3].0,
        "the reference is not converged enough"
    );
    for (k, w) in errs.windows(2).enumerate() {
        let (pa, pv) = ((w[0].0 / w[1].0).log2(), (w[0].1 / w[1].1).log2());
        eprintln!(
            "  order {:e} -> {:e}: a {pa:.3}, v {pv:.3}",
            dts[k],
            dts[k + 1]
        );
        assert!(
            (0.8..=1.2).contains(&pa) && (0.8..=1.2).contains(&pv),
            "observed orders {pa:.3} (a), {pv:.3} (v) outside [0.8, 1.2]"
        );
    }
}

// ---------------------------------------------------------------- (c)

#[test]
fn static_threshold_holds_exactly() {
    let pc = p_c();
    // Ensemble, one deterministic path: bitwise at rest below P_c, moving
    // (monotonically inward) above it.
    let mut below = noise_free("iso-bench", Method::Implicit, 1e-12);
    below.loading = Loading::Step { p: 0.999 * pc }.into();
    let t = run(&plan(&below, None, None, None), 1);
    for (col, var, expect) in [("min", "a", A0), ("max", "a", A0), ("mean", "v", 0.0)] {
        for (k, x) in series(&t.moments, col, var).iter().enumerate() {
            assert_eq!(
                x.to_bits(),
                expect.to_bits(),
                "{col} {var} at output {k}: {x:e}"
            );
        }
    }
    let mut above = below.clone();
    above.loading = Loading::Step { p: 1.001 * pc }.into();
    let a = series(
        &run(&plan(&above, None, None, None), 1).moments,
        "mean",
        "a",
    );
    for k in 1..a.len() {
        assert!(a[k] < A0 && a[k] <= a[k - 1], "output {k}: a = {:e}", a[k]);
    }

    // Step API on a noisy model given dw = 0: compression, tension and no load.
    let mut noisy = builtin("iso-bench");
    noisy.noise = Noise::Constant {
        sigma0: 1.0e4,
        spatial: Spatial::Uniform,
    }
    .into();
    let model = plan(&noisy, Some(64), None, None).model;
    let start = State::at(A0, 0.0);
    for p in [0.99 * pc, -0.99 * pc, 0.0] {
        let end = noise_free_end::<Implicit, _>(&model, start, 1e-12, 20_000, p);
        assert_eq!(
            (end.a.to_bits(), end.v.to_bits()),
            (start.a.to_bits(), start.v.to_bits()),
            "P = {p:e}: state changed to {end:?}"
        );
    }

    // The stiff case far above the explicit limit: hmx-step just below its
    // own threshold does not move either.
    let mut hmx = noise_free("hmx-step", Method::Implicit, 100.0 * hmx_limit());
    let hmx_pc = plan(&hmx, None, None, None).p_threshold;
    hmx.loading = Loading::Step { p: 0.999 * hmx_pc }.into();
    let t = run(&plan(&hmx, None, None, None), 1);
    let a0 = series(&t.moments, "mean", "a")[0];
    assert!(series(&t.moments, "max", "a").iter().all(|&a| a == a0));
    assert!(series(&t.moments, "min", "a").iter().all(|&a| a == a0));
    assert!(series(&t.moments, "mean", "v").iter().all(|&v| v == 0.0));
}

// ---------------------------------------------------------------- (d)

#[test]
fn plan_accepts_implicit_above_the_explicit_limit_only() {
    let limit = hmx_limit();
    let reference = plan(&builtin("hmx-step"), Some(64), None, None).stability;
    for dt in [1.01 * limit, 1.0e-11, 100.0 * limit] {
        let s = with_solver(builtin("hmx-step"), Method::Implicit, dt);
        let pl = Plan::new(&s, &Overrides::default())
            .unwrap_or_else(|e| panic!("implicit at dt = {dt:e} refused: {e}"));
        // The stability numbers stay in the plan (for reference).
        assert_eq!(pl.stability.dt_limit_at_a0, reference.dt_limit_at_a0);
        assert_eq!(pl.stability.rate_at_a0, reference.rate_at_a0);
        assert_eq!(
            pl.stability.dt_limit_at_collapse,
            reference.dt_limit_at_collapse
        );
        assert_eq!(
            pl.stability.unstable_below, 5.0e-6,
            "dt unstable at a0 itself"
        );
        assert!(
            !pl.warnings.iter().any(|w| w.contains("stability")),
            "an explicit-stability warning for the implicit method: {:?}",
            pl.warnings
        );
        let info = pl.info(1);
        assert_eq!(info.solver, Method::Implicit);
        // hmx-step has dry friction (Y > 0) under noise: v crosses 0 again and
        // again, and each crossing is a Moreau step of a set-valued (maximal
        // monotone) term, whose time-stepping error is O(h^1/2) pathwise and
        // O(h) in law (in general: Bastien and Schatzman, ESAIM: M2AN 36
        // (2002), implicit Euler for inclusions with uniqueness; measured on a noisy pulse in tests/test_hard_cases.py). So the plan
        // must declare the literal orders 1/2 (strong) and 1 (weak), whatever
        // the scheme's own order on smooth problems.
        assert_eq!(
            (info.strong_order, info.weak_order),
            (0.5, 1.0),
            "declared orders of implicit with dry friction under noise"
        );
        assert_eq!(
            serde_json::to_value(info.solver).unwrap(),
            serde_json::json!("implicit")
        );
        for method in [Method::Euler, Method::Heun] {
            let explicit = Plan::new(
                &with_solver(builtin("hmx-step"), method, dt),
                &Overrides::default(),
            )
            .unwrap_or_else(|e| panic!("{method:?} at dt = {dt:e}: the plan itself failed: {e}"));
            assert!(
                explicit
                    .warnings
                    .iter()
                    .any(|w| w.contains("stability limit"))
            );
            match explicit.check_runnable() {
                Err(Error::Invalid { key, reason, .. }) => {
                    assert_eq!(key, "solver.dt");
                    assert!(reason.contains("stability limit"), "{reason}");
                    assert!(
                        reason.contains("implicit"),
                        "no hint at the remedy: {reason}"
                    );
                }
                Err(e) => panic!("{method:?} at dt = {dt:e}: unexpected error {e}"),
                Ok(_) => panic!("{method:?} at dt = {dt:e} above the limit was accepted"),
            }
        }
    }
    // The TOML spelling.
    let text = builtin("hmx-step")
        .to_toml()
        .replace("method = \"heun\"", "method = \"implicit\"");
    assert!(text.contains("\"implicit\""));
    assert_eq!(
        Scene::from_toml(&text, "test").unwrap().solver.method,
        Method::Implicit
    );
}
