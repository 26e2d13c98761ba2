//! Adaptive steps: they refine the same Brownian path (rejection keeps it),
//! converge as the tolerance tightens, land on output times, count their
//! steps, and give tables independent of threads and chunks.

use crate::common;

use common::*;
use stochpore_core::scene::{BrownianKind, Method, Scene, Times, Var};

fn adaptive(mut s: Scene, method: Method, dt_max: f64, rtol: f64) -> Scene {
    s.solver.method = method;
    s.solver.dt = dt_max;
    s.solver.adaptive = true;
    s.solver.rtol = Some(rtol);
    s
}

/// Per-path values of `var` at t_end, in path order.
fn finals(s: &Scene, var: &str, paths: u64) -> Vec<f64> {
    let mut s = s.clone();
    s.output.sample_paths = paths;
    let t = run(&plan(&s, Some(paths), Some(5), None), 2);
    let (ids, ts, vars, vals) = (
        u64s(&t.paths, "path"),
        f64s(&t.paths, "t"),
        strs(&t.paths, "variable"),
        f64s(&t.paths, "value"),
    );
    let mut out = vec![f64::NAN; paths as usize];
    for i in 0..ids.len() {
        if ts[i] == s.output.t_end && vars[i] == var {
            out[ids[i] as usize] = vals[i];
        }
    }
    out
}

fn mean_abs_diff(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| (a - b).abs()).sum::<f64>() / x.len() as f64
}

fn noise_free() -> Scene {
    let mut s = builtin("iso-bench");
    s.noise = Default::default();
    s.output.t_end = 1.1e-9;
    s.output.times = Times::Count(3);
    s.output.variables = vec![Var::A, Var::V];
    s
}

#[test]
fn deterministic_error_falls_with_the_tolerance() {
    // The noise-free pore deep into its collapse (a = 0.36 a0, v = -1.9 km/s
    // at 1.1 ns). Reference: Heun at 1 fs (error ~ 1e-16 m).
    let mut r = noise_free();
    r.solver.method = Method::Heun;
    r.solver.dt = 1e-15;
    let reference = finals(&r, "a", 1)[0];
    let mut errs = Vec::new();
    let mut steps = Vec::new();
    for rtol in [1e-2, 1e-3, 1e-4] {
        let s = adaptive(noise_free(), Method::Heun, 2e-11, rtol);
        errs.push((finals(&s, "a", 1)[0] - reference).abs());
        steps.push(finals(&s, "steps", 1)[0]);
    }
    eprintln!("errors {errs:?} steps {steps:?}");
    // Each tenfold tightening cuts the error at least threefold and costs
    // more steps; at rtol = 1e-4 adaptive Heun beats fixed Heun with as many
    // steps tenfold (they go to the fast final approach).
    assert!(errs[1] < errs[0] / 3.0 && errs[2] < errs[1] / 3.0);
    assert!(steps[0] < steps[1] && steps[1] < steps[2]);
    let mut fixed = noise_free();
    fixed.solver.method = Method::Heun;
    fixed.solver.dt = fixed.output.t_end / steps[2];
    let e_fixed = (finals(&fixed, "a", 1)[0] - reference).abs();
    assert!(errs[2] < e_fixed / 10.0, "{} vs fixed {e_fixed}", errs[2]);
}

#[test]
fn rejection_keeps_the_brownian_path() {
    // On tree paths, adaptive steps refine the tree below the base steps, so
    // as rtol -> 0 each path converges to the fine fixed-step solution on the
    // same path. Before collapses (t = 0.6 ns) and without dry friction.
    let mut base = builtin("iso-bench");
    base.material.y = Some(0.0);
    base.solver.brownian = BrownianKind::Tree;
    base.output.t_end = 6e-10;
    base.output.times = Times::Count(2);
    base.output.variables = vec![Var::A];
    let paths = 64;
    let mut r = base.clone();
    r.solver.method = Method::Platen15;
    r.solver.dt = 6e-10 / 65536.0;
    let reference = finals(&r, "a", paths);
    let errs: Vec<f64> = [1e-3, 1e-5]
        .iter()
        .map(|&rtol| {
            let s = adaptive(base.clone(), Method::Platen15, 2e-11, rtol);
            mean_abs_diff(&finals(&s, "a", paths), &reference)
        })
        .collect();
    eprintln!("strong errors {errs:?}");
    // A different path would leave an O(1) spread (~1e-8 m here).
    assert!(errs[1] < 2e-11 && errs[1] < errs[0] / 10.0, "{errs:?}");
}

#[test]
fn the_stream_source_refines_its_own_steps() {
    // With the stream, the refinement is a bridge below each base step: the
    // mean stays within 5 standard errors of a fine fixed-step run's, which
    // draws other increments.
    let mut base = builtin("iso-bench");
    base.output.t_end = 6e-10;
    base.output.times = Times::Count(2);
    base.output.variables = vec![Var::A];
    let paths = 4096;
    let s = adaptive(base.clone(), Method::Platen15, 2e-11, 1e-3);
    let x = finals(&s, "a", paths);
    let mut f = base.clone();
    f.solver.method = Method::Heun;
    f.solver.dt = 1e-12;
    let y = finals(&f, "a", paths);
    let stats = |v: &[f64]| {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
        (m, (var / n).sqrt())
    };
    let ((mx, sx), (my, sy)) = (stats(&x), stats(&y));
    assert!(
        (mx - my).abs() < 5.0 * sx.hypot(sy),
        "{mx} vs {my} (sem {sx}, {sy})"
    );
}

#[test]
fn adaptive_tables_are_independent_of_threads_and_chunks() {
    for brownian in [BrownianKind::Stream, BrownianKind::Tree] {
        let mut s = adaptive(builtin("iso-bench"), Method::Platen15, 4e-11, 1e-3);
        s.solver.brownian = brownian;
        s.output.t_end = 1.2e-9;
        s.output.times = Times::Count(4);
        let one = run(&plan(&s, Some(300), Some(2), Some(64)), 1);
        let two = run(&plan(&s, Some(300), Some(2), Some(192)), 2);
        assert_tables_bitwise(&one.moments, &two.moments, "moments");
        assert_tables_bitwise(&one.events, &two.events, "events");
    }
}

#[test]
fn steps_are_counted_and_land_on_output_times() {
    // The base grid has 5 segments; every path reports its steps and
    // rejections, at least one accepted step per base step.
    let mut s = adaptive(builtin("iso-bench"), Method::Platen15, 1e-10, 1e-3);
    s.output.t_end = 1.0e-9;
    s.output.times = Times::List(vec![0.0, 2e-10, 4.5e-10, 7e-10, 1e-9]);
    let pl = plan(&s, Some(128), Some(1), None);
    assert!(pl.vars.contains(&Var::Steps) && pl.vars.contains(&Var::Rejected));
    let t = run(&pl, 2);
    assert_eq!(
        f64s(&t.moments, "t")[..],
        {
            let mut v = Vec::new();
            for &x in &[0.0, 2e-10, 4.5e-10, 7e-10, 1e-9] {
                v.extend(std::iter::repeat_n(x, pl.vars.len()));
            }
            v
        }[..]
    );
    let steps = series(&t.moments, "min", "steps");
    let base: Vec<f64> = vec![0.0, 2.0, 5.0, 8.0, 11.0];
    for (k, (&s, &b)) in steps.iter().zip(&base).enumerate() {
        // A collapsed path stops counting; before 0.6 ns none has collapsed.
        if k < 3 {
            assert!(s >= b, "output {k}: {s} steps < {b} base steps");
        }
    }
    let rejected = series(&t.moments, "mean", "rejected");
    assert!(rejected[4] > 0.0, "collapse needs rejections: {rejected:?}");
}

#[test]
fn thermal_shells_take_adaptive_heun_steps() {
    // The per-path thermal variant: adaptive heun converges to the fixed fine
    // step on T_surface and a (deterministic, before collapse).
    let mut s = builtin("hmx-hotspot");
    s.noise = Default::default();
    s.output.t_end = 8e-9;
    s.output.times = Times::Count(2);
    s.output.variables = vec![Var::A, Var::TSurface];
    let mut f = s.clone();
    f.solver.method = Method::Heun;
    f.solver.adaptive = false;
    f.solver.dt = 2e-13;
    let (ra, rt) = (finals(&f, "a", 1)[0], finals(&f, "T_surface", 1)[0]);
    let a = adaptive(s, Method::Heun, 1e-10, 1e-6);
    let (xa, xt) = (finals(&a, "a", 1)[0], finals(&a, "T_surface", 1)[0]);
    let steps = finals(&a, "steps", 1)[0];
    eprintln!("a {xa} vs {ra}, T {xt} vs {rt}, {steps} steps");
    assert!((xa - ra).abs() < 1e-6 * ra, "a {xa} vs {ra}");
    assert!((xt - rt).abs() < 1e-4 * rt, "T {xt} vs {rt}");
    assert!(steps < 8e-9 / 2e-13 / 4.0, "{steps} steps");
}

#[test]
fn adaptive_steps_close_the_energy_of_a_near_total_collapse() {
    // Rayleigh-like collapse (Y = eta = 0) to 1e-3 a0: the wall speed grows
    // like a^(-3/2), so fixed steps under-resolve the last approach and the
    // kinetic energy at collapse falls short of the work of P (all of it goes
    // to kinetic energy here). Adaptive steps refine there.
    let mut s = noise_free();
    s.material.y = Some(0.0);
    s.material.eta = Some(0.0);
    s.output.t_end = 1.4e-9;
    s.output.times = Times::Count(2);
    s.output.collapse = 1e-3;
    s.output.variables = vec![Var::A, Var::Kinetic, Var::Work, Var::Balance];
    let residual = |s: &Scene| {
        let (bal, work) = (finals(s, "balance", 1)[0], finals(s, "work", 1)[0]);
        (bal / work).abs()
    };
    let mut fixed = s.clone();
    fixed.solver.method = Method::Heun;
    fixed.solver.dt = 1e-14;
    // The path stops at the crossing a = a_min, where the wall moves its own
    // radius in a_min / |v| ~ 5e-17 s: dt_min must lie well below that.
    let mut a = adaptive(s, Method::Heun, 2e-12, 1e-6);
    a.solver.dt_min = Some(2e-12 / (1u64 << 21) as f64);
    let (r_fixed, r_adaptive) = (residual(&fixed), residual(&a));
    let steps = finals(&a, "steps", 1)[0];
    eprintln!(
        "relative residual: fixed {r_fixed:e} (140000 steps), adaptive {r_adaptive:e} ({steps} steps)"
    );
    assert!(r_fixed > 0.05, "{r_fixed}");
    assert!(r_adaptive < 0.01, "{r_adaptive}");
    assert!(steps < 140_000.0 / 5.0, "{steps}");
}
