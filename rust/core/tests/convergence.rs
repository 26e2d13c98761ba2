//! Strong convergence on one shared Brownian sample: with `brownian = "tree"`
//! halving dt refines the same path, so the error of each path against a fine
//! reference on the same path is measurable, and its slope in dt is the
//! strong order. Isothermal (SIMD) and thermal (per-path) pores.

mod common;

use common::*;
use stochpore_core::scene::{BrownianKind, Method, NoiseKind, Scene, Times, Var};

const PATHS: u64 = 128;

/// Per-path values of `var` at t_end, in path order.
fn finals(scene: &Scene, dt: f64, var: &str) -> Vec<f64> {
    let mut s = scene.clone();
    s.solver.dt = dt;
    let pl = plan(&s, Some(PATHS), Some(3), None);
    let t = run(&pl, 2);
    let (ids, ts, vars, vals) = (
        u64s(&t.paths, "path"),
        f64s(&t.paths, "t"),
        strs(&t.paths, "variable"),
        f64s(&t.paths, "value"),
    );
    let t_end = s.output.t_end;
    let mut out = vec![f64::NAN; PATHS as usize];
    for i in 0..ids.len() {
        if ts[i] == t_end && vars[i] == var {
            out[ids[i] as usize] = vals[i];
        }
    }
    assert!(out.iter().all(|x| x.is_finite()));
    out
}

/// Least-squares slope of log(error) against log(dt). The error at dt is the
/// mean over paths of |x_dt - x_(dt/2)| at t_end: successive refinements of
/// the same path, which shrink at the strong order with no reference bias.
fn strong_order(scene: &Scene, dts: &[f64], var: &str) -> (f64, Vec<f64>) {
    let runs: Vec<Vec<f64>> = dts.iter().map(|&dt| finals(scene, dt, var)).collect();
    let errs: Vec<f64> = runs
        .windows(2)
        .map(|w| {
            w[0].iter()
                .zip(&w[1])
                .map(|(a, b)| (a - b).abs())
                .sum::<f64>()
                / PATHS as f64
        })
        .collect();
    let (lx, ly): (Vec<f64>, Vec<f64>) =
        dts.iter().zip(&errs).map(|(d, e)| (d.ln(), e.ln())).unzip();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let slope = lx
        .iter()
        .zip(&ly)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / lx.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    (slope, errs)
}

/// iso-bench without its yield stress: dry friction is set-valued at v = 0,
/// and a path that sticks or reverses under noise there converges at a lower
/// strong order (a property of Moreau-type steps, not of the smooth model).
fn iso() -> Scene {
    let mut s = builtin("iso-bench");
    s.material.y = Some(0.0);
    s.solver.brownian = BrownianKind::Tree;
    // Before most collapses (the absorbing boundary is not smooth in time).
    s.output.t_end = 6e-10;
    s.output.times = Times::Count(2);
    s.output.variables = vec![Var::A, Var::V];
    s.output.sample_paths = PATHS;
    s
}

#[test]
fn tree_paths_refine_in_dt() {
    // The same Brownian path at two resolutions: a fine run's noise summed
    // over pairs of steps is the coarse run's noise, so the coarse and fine
    // solutions differ by the discretisation error only, which shrinks.
    let s = iso();
    let a1 = finals(&s, 6e-10 / 256.0, "a");
    let a2 = finals(&s, 6e-10 / 512.0, "a");
    let a4 = finals(&s, 6e-10 / 1024.0, "a");
    let d12: f64 = a1.iter().zip(&a2).map(|(x, y)| (x - y).abs()).sum();
    let d24: f64 = a2.iter().zip(&a4).map(|(x, y)| (x - y).abs()).sum();
    assert!(d24 < 0.7 * d12, "{d12:e} {d24:e}");
    // while a stream path at a new dt is a different path altogether
    let mut st = iso();
    st.solver.brownian = BrownianKind::Stream;
    let b1 = finals(&st, 6e-10 / 256.0, "a");
    let b2 = finals(&st, 6e-10 / 512.0, "a");
    let e12: f64 = b1.iter().zip(&b2).map(|(x, y)| (x - y).abs()).sum();
    assert!(e12 > 10.0 * d12, "stream {e12:e} vs tree {d12:e}");
}

#[test]
fn isothermal_strong_orders_match_the_declared_ones() {
    let dts: Vec<f64> = (10..=14).map(|j| 6e-10 / f64::from(1 << j)).collect();
    for (method, declared) in [
        (Method::Euler, 1.0),
        (Method::Heun, 1.0),
        (Method::Implicit, 1.0),
    ] {
        let mut s = iso();
        s.solver.method = method;
        let (p, errs) = strong_order(&s, &dts, "a");
        eprintln!("{method:?}: strong order {p:.3}, errors {errs:?}");
        assert!((p - declared).abs() <= 0.15, "{method:?}: {p}");
    }
}

#[test]
fn thermal_strong_orders_match_the_declared_ones() {
    let mut s = builtin("hmx-hotspot");
    // Viscous heating only (no dry friction: see `iso`).
    s.material.y1 = Some(0.0);
    s.solver.brownian = BrownianKind::Tree;
    s.physics.shells = 12;
    s.output.t_end = 6e-9;
    s.output.times = Times::Count(2);
    s.output.profiles = false;
    s.output.variables = vec![Var::A, Var::TSurface];
    s.output.sample_paths = PATHS;
    assert_eq!(s.noise.kind, NoiseKind::Constant);
    let dts: Vec<f64> = (9..=13).map(|j| 6e-9 / f64::from(1 << j)).collect();
    for (method, declared) in [(Method::Euler, 1.0), (Method::Heun, 1.0)] {
        s.solver.method = method;
        for var in ["a", "T_surface"] {
            let (p, errs) = strong_order(&s, &dts, var);
            eprintln!("thermal {method:?} {var}: strong order {p:.3}, errors {errs:?}");
            assert!((p - declared).abs() <= 0.15, "{method:?} {var}: {p}");
        }
    }
}

#[test]
fn tree_paths_are_reproducible_across_threads_and_chunks() {
    let mut s = iso();
    s.solver.dt = 6e-10 / 512.0;
    s.output.times = Times::Count(7);
    let one = run(&plan(&s, Some(300), Some(9), Some(64)), 1);
    let two = run(&plan(&s, Some(300), Some(9), Some(256)), 2);
    assert_tables_bitwise(&one.moments, &two.moments, "tree moments");
    assert_tables_bitwise(&one.paths, &two.paths, "tree paths");
}
