//! Strong convergence on one shared Brownian sample: with `brownian = "tree"`
//! halving dt refines the same path, so the error of each path against a fine
//! reference on the same path is measurable, and its slope in dt is the
//! strong order. Isothermal (SIMD) and thermal (per-path) pores.

use crate::common;

use common::*;
use stochpore_core::scene::{BrownianKind, Method, NoiseKind, Scene, Times, Var};

const PATHS: u64 = 128;

/// Per-path values of `var` at t_end, in path order.
fn finals(scene: &Scene, dt: f64, var: &str) -> Vec<f64> {
    finals_n(scene, dt, var, PATHS)
}

fn finals_n(scene: &Scene, dt: f64, var: &str, paths: u64) -> Vec<f64> {
    let mut s = scene.clone();
    s.solver.dt = dt;
    s.output.sample_paths = paths;
    let pl = plan(&s, Some(paths), Some(3), None);
    let t = run(&pl, 2);
    let (ids, ts, vars, vals) = (
        u64s(&t.paths, "path"),
        f64s(&t.paths, "t"),
        strs(&t.paths, "variable"),
        f64s(&t.paths, "value"),
    );
    let t_end = s.output.t_end;
    let mut out = vec![f64::NAN; paths as usize];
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
        (Method::Platen15, 1.5),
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
    s.solver.adaptive = false;
    s.physics.shells = 12.into();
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

/// Mean and std of `x` minus those of `r` (paired samples), with the
/// standard error of each difference (delta method for the std).
fn weak_errors(x: &[f64], r: &[f64]) -> [(f64, f64); 2] {
    let n = x.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
    let (mx, mr) = (mean(x), mean(r));
    let d: Vec<f64> = x.iter().zip(r).map(|(a, b)| a - b).collect();
    let md = mean(&d);
    let sd = (d.iter().map(|v| (v - md).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let (ux, ur): (Vec<f64>, Vec<f64>) = x
        .iter()
        .zip(r)
        .map(|(a, b)| ((a - mx).powi(2), (b - mr).powi(2)))
        .unzip();
    let (vx, vr) = (mean(&ux) * n / (n - 1.0), mean(&ur) * n / (n - 1.0));
    let du: Vec<f64> = ux.iter().zip(&ur).map(|(a, b)| a - b).collect();
    let mdu = mean(&du);
    let sdu = (du.iter().map(|v| (v - mdu).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let (sx, sr) = (vx.sqrt(), vr.sqrt());
    [(md, sd / n.sqrt()), (sx - sr, sdu / n.sqrt() / (sx + sr))]
}

const WEAK_PATHS: u64 = 4096;

#[test]
fn weak_orders_of_mean_and_std_match_the_declared_ones() {
    // Paired against a fine platen15 reference on the same Brownian paths,
    // so each weak error is resolved far beyond its Monte Carlo error.
    let s = iso();
    let fine = {
        let mut r = s.clone();
        r.solver.method = Method::Platen15;
        finals_n(&r, 6e-10 / f64::from(1 << 13), "a", WEAK_PATHS)
    };
    // platen15's weak order is asserted in tests/orders.rs, on a horizon no
    // path collapses by: here 13 of 4096 paths collapse before t_end, and
    // absorption at step ends is O(dt) in the moments (1.78 +- 0.13 read on
    // levels 5-8 of this scene).
    for (method, declared, levels) in [(Method::Euler, 1.0, 9..=12)] {
        let mut m = s.clone();
        m.solver.method = method;
        let dts: Vec<f64> = levels.map(|j| 6e-10 / f64::from(1 << j)).collect();
        let errs: Vec<[(f64, f64); 2]> = dts
            .iter()
            .map(|&dt| weak_errors(&finals_n(&m, dt, "a", WEAK_PATHS), &fine))
            .collect();
        for (which, name) in [(0, "mean"), (1, "std")] {
            let e: Vec<(f64, f64)> = errs.iter().map(|x| x[which]).collect();
            for (dt, (err, se)) in dts.iter().zip(&e) {
                assert!(
                    err.abs() > 3.0 * se,
                    "{method:?} {name} at dt {dt:e}: {err:e} +- {se:e}"
                );
            }
            // Weighted least squares in log-log: log|err| has sd se/|err|.
            let pts: Vec<(f64, f64, f64)> = dts
                .iter()
                .zip(&e)
                .map(|(d, (x, se))| (d.ln(), x.abs().ln(), (x.abs() / se).powi(2)))
                .collect();
            let sw: f64 = pts.iter().map(|p| p.2).sum();
            let mx = pts.iter().map(|p| p.2 * p.0).sum::<f64>() / sw;
            let my = pts.iter().map(|p| p.2 * p.1).sum::<f64>() / sw;
            let sxx: f64 = pts.iter().map(|p| p.2 * (p.0 - mx).powi(2)).sum();
            let p = pts
                .iter()
                .map(|q| q.2 * (q.0 - mx) * (q.1 - my))
                .sum::<f64>()
                / sxx;
            let p_se = (1.0 / sxx).sqrt();
            eprintln!("{method:?} weak order of the {name}: {p:.3} +- {p_se:.3}, errors {e:?}");
            assert!(
                p_se < 0.1,
                "{method:?} {name}: order not resolved (+- {p_se})"
            );
            assert!((p - declared).abs() <= 0.15, "{method:?} {name}: {p}");
        }
    }
}
