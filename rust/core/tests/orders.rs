//! Measured convergence orders of every pore solver against the order its plan
//! declares (`Plan::orders`), one test per (model, solver, strong | weak):
//! |measured - declared| <= 0.15, with the fit's standard error <= 0.1 so
//! that the comparison means something.
//!
//! All runs use `brownian = "tree"`: level j (dt = t_end / 2^j) refines the
//! same Brownian path (increments and space-time areas) as level j - 1, so
//! differences between successive levels are paired per path:
//!
//! - strong: e_j = E|x_j - x_(j+1)| at t_end (successive refinements of one
//!   path shrink at the strong order with no reference bias);
//! - weak: e_j = E[x_j] - E[x_(j+1)] and sd(x_j) - sd(x_(j+1)) (Richardson:
//!   if E[x_j] = E[x] + C h_j^p + ..., then e_j = C (1 - 2^-p) h_j^p), whose
//!   Monte Carlo error is that of the paired difference, of strong-error size,
//!   far below the sample's own spread.
//!
//! Orders come from a weighted least-squares fit of ln|e_j| on ln h_j with
//! weights (|e_j| / se_j)^2 (delta method: ln|e| has sd se / |e|); the slope's
//! standard error is scaled by the Birge ratio sqrt(chi^2 / (n - 2)) when the
//! points scatter beyond their Monte Carlo errors (curvature in log-log, i.e.
//! a pre-asymptotic level, then counts against the fit).
//!
//! The scenes avoid what is not smooth: no dry friction (Y = 0: the friction
//! is set-valued at v = 0, and Moreau steps converge at lower order where
//! paths stick or reverse) and no collapse before t_end (a path absorbed at a
//! step end carries an O(dt) error in its hitting time into every moment).
//! Each test asserts that no path collapsed.
//!
//! Exceptions to "against the declared order":
//! - heun, weak: 2 (the stochastic trapezoidal rule with noise in v only).
//! - thermal heun, weak: no test. Its weak errors (order 2 expected, as for
//!   the isothermal pore) stay below their paired Monte Carlo errors at the
//!   levels where the fit is asymptotic (4096 paths, dt = 6 ns / 2^6..2^9),
//!   and at coarser levels (dt = 6 ns / 2^3..2^7) they fall faster than h^2
//!   (pre-asymptotic, 2.4-2.7): no fit with SE <= 0.1 within ~10 s.
//!
//! Print the table: `cargo test -p stochpore-core --test integration orders:: -- --nocapture --test-threads 1`.

use crate::common;

use common::*;
use stochpore_core::Scene;
use stochpore_core::scene::{BrownianKind, Method, Times, Var};

const SEED: u64 = 3;

/// Per-path values at t_end with dt = t_end / 2^level, per name in `vars`.
fn finals(scene: &Scene, level: u32, vars: &[&str], paths: u64) -> Vec<Vec<f64>> {
    let mut s = scene.clone();
    s.solver.dt = s.output.t_end / f64::from(1u32 << level);
    s.output.sample_paths = paths;
    let t = run(&plan(&s, Some(paths), Some(SEED), None), 1);
    let (ids, ts, names, vals) = (
        u64s(&t.paths, "path"),
        f64s(&t.paths, "t"),
        strs(&t.paths, "variable"),
        f64s(&t.paths, "value"),
    );
    let t_end = s.output.t_end;
    let mut out = vec![vec![f64::NAN; paths as usize]; vars.len()];
    for i in 0..ids.len() {
        if ts[i] == t_end {
            if let Some(k) = vars.iter().position(|v| *v == names[i]) {
                out[k][ids[i] as usize] = vals[i];
            }
        }
    }
    for (v, x) in vars.iter().zip(&out) {
        assert!(x.iter().all(|x| x.is_finite()), "{v}: missing values");
    }
    out
}

/// Mean and standard error of a sample.
fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|y| (y - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (v / n).sqrt())
}

/// E|x - y| over paired samples, with its standard error.
fn strong_error(x: &[f64], y: &[f64]) -> (f64, f64) {
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| (a - b).abs()).collect();
    mean_se(&d)
}

/// The differences of mean and of standard deviation between paired samples,
/// each with its standard error (the std's by the delta method:
/// sd_x - sd_y = (var_x - var_y) / (sd_x + sd_y), var_x - var_y the mean of
/// the paired squared deviations).
fn weak_error(x: &[f64], y: &[f64]) -> [(f64, f64); 2] {
    let n = x.len() as f64;
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    let mean = mean_se(&d);
    let (mx, my) = (mean_se(x).0, mean_se(y).0);
    let du: Vec<f64> = x
        .iter()
        .zip(y)
        .map(|(a, b)| ((a - mx).powi(2) - (b - my).powi(2)) * n / (n - 1.0))
        .collect();
    let (dv, dv_se) = mean_se(&du);
    let vy = y.iter().map(|b| (b - my).powi(2)).sum::<f64>() / (n - 1.0);
    let (sx, sy) = ((vy + dv).sqrt(), vy.sqrt());
    [mean, (sx - sy, dv_se / (sx + sy))]
}

/// A fitted order with its standard error.
#[derive(Debug, Clone, Copy)]
struct Fit {
    order: f64,
    se: f64,
}

/// Weighted least squares of ln|e| on ln h (see the module doc).
fn fit(h: &[f64], e: &[(f64, f64)]) -> Fit {
    let pts: Vec<(f64, f64, f64)> = h
        .iter()
        .zip(e)
        .map(|(h, (x, se))| (h.ln(), x.abs().ln(), (x.abs() / se).powi(2)))
        .collect();
    let sw: f64 = pts.iter().map(|p| p.2).sum();
    let mx = pts.iter().map(|p| p.2 * p.0).sum::<f64>() / sw;
    let my = pts.iter().map(|p| p.2 * p.1).sum::<f64>() / sw;
    let sxx: f64 = pts.iter().map(|p| p.2 * (p.0 - mx).powi(2)).sum();
    let order = pts
        .iter()
        .map(|q| q.2 * (q.0 - mx) * (q.1 - my))
        .sum::<f64>()
        / sxx;
    let chi2: f64 = pts
        .iter()
        .map(|q| q.2 * (q.1 - my - order * (q.0 - mx)).powi(2))
        .sum();
    let birge = if pts.len() > 2 {
        (chi2 / (pts.len() - 2) as f64).sqrt().max(1.0)
    } else {
        1.0
    };
    Fit {
        order,
        se: birge / sxx.sqrt(),
    }
}

/// Asserts a fit against the expected order (the declared one unless said
/// otherwise), and that each level's error is resolved (> 3 se) with one
/// sign, so that its logarithm is meaningful.
fn check(what: &str, f: Fit, expected: f64, declared: f64, h: &[f64], e: &[(f64, f64)]) {
    let claim = if expected == declared {
        format!("declared {declared}")
    } else {
        format!("declared {declared}, expected {expected}")
    };
    eprintln!(
        "ORDER {what}: {:.3} +- {:.3} ({claim}); h {:.3e}..{:.3e}, errors {:?}",
        f.order,
        f.se,
        h[0],
        h[h.len() - 1],
        e.iter()
            .map(|(x, s)| format!("{x:.3e}+-{s:.1e}"))
            .collect::<Vec<_>>()
    );
    for (h, (x, se)) in h.iter().zip(e) {
        assert!(x.abs() > 3.0 * se, "{what} at dt {h:e}: {x:e} +- {se:e}");
        assert!(
            x.signum() == e[0].0.signum(),
            "{what}: the error changes sign"
        );
    }
    assert!(
        f.se <= 0.1,
        "{what}: order not resolved ({} +- {})",
        f.order,
        f.se
    );
    assert!(
        (f.order - expected).abs() <= 0.15,
        "{what}: measured {} +- {} vs expected {expected}",
        f.order,
        f.se
    );
}

/// Runs of `scene` at levels lo..=hi: (h of levels lo..hi, runs[level][var][path]).
/// vars[0] must be "a": no path may have collapsed by t_end (a collapsed path
/// sits at collapse * a0, frozen).
fn levels(scene: &Scene, lo: u32, hi: u32, vars: &[&str], paths: u64) -> (Vec<f64>, Runs) {
    assert_eq!(vars[0], "a");
    let h = (lo..hi)
        .map(|j| scene.output.t_end / f64::from(1u32 << j))
        .collect();
    let runs: Runs = (lo..=hi).map(|j| finals(scene, j, vars, paths)).collect();
    let a_min = scene.output.collapse * scene.geometry.a0;
    let lowest = runs
        .iter()
        .flat_map(|r| &r[0])
        .fold(f64::INFINITY, |m, &x| m.min(x));
    assert!(lowest > 2.0 * a_min, "a path collapsed (a = {lowest:e} m)");
    (h, runs)
}

type Runs = Vec<Vec<Vec<f64>>>;

/// (strong, weak) orders the plan declares for the scene's solver.
fn declared(scene: &Scene) -> (f64, f64) {
    let (s, w, _) = plan(scene, Some(64), Some(SEED), None).orders();
    (s, w)
}

/// Strong order of each of `vars` against the declared one.
fn strong_test(what: &str, scene: &Scene, vars: &[&str], lo: u32, hi: u32, paths: u64) {
    let (h, runs) = levels(scene, lo, hi, vars, paths);
    for (k, var) in vars.iter().enumerate() {
        let e: Vec<(f64, f64)> = runs
            .windows(2)
            .map(|w| strong_error(&w[0][k], &w[1][k]))
            .collect();
        let d = declared(scene).0;
        check(&format!("{what} strong {var}"), fit(&h, &e), d, d, &h, &e);
    }
}

/// Which moment a weak test measures.
#[derive(Clone, Copy)]
enum Moment {
    Mean,
    Std,
}

/// Weak orders of the given moments (variable index into `vars`, moment)
/// at t_end against `expected`.
#[allow(clippy::too_many_arguments)]
fn weak_test(
    what: &str,
    scene: &Scene,
    vars: &[&str],
    moments: &[(usize, Moment)],
    lo: u32,
    hi: u32,
    paths: u64,
    expected: f64,
) {
    let (h, runs) = levels(scene, lo, hi, vars, paths);
    for &(k, m) in moments {
        let e: Vec<(f64, f64)> = runs
            .windows(2)
            .map(|w| weak_error(&w[0][k], &w[1][k])[m as usize])
            .collect();
        let name = match m {
            Moment::Mean => "mean",
            Moment::Std => "std",
        };
        let d = declared(scene).1;
        let what = format!("{what} weak {name}({})", vars[k]);
        check(&what, fit(&h, &e), expected, d, &h, &e);
    }
}

fn thermal(method: Method, t_end: f64, sigma0: f64) -> Scene {
    let mut s = builtin("hmx-hotspot");
    s.material.y1 = Some(0.0);
    s.noise.sigma0 = Some(sigma0);
    s.solver.method = method;
    s.solver.brownian = BrownianKind::Tree;
    s.solver.adaptive = false;
    s.physics.shells = 12.into();
    s.output.t_end = t_end;
    s.output.times = Times::Count(2);
    s.output.profiles = false;
    s.output.variables = vec![Var::A, Var::TSurface];
    s.output.quantiles = vec![];
    s
}

/// iso-bench without yield stress (Y = 0), with uniform constant noise of
/// sigma0 (Pa s^0.5), to t_end (s). The 1 GPa step collapses the noise-free
/// pore (a0 = 1 um) at about 1.19 ns.
fn iso(method: Method, t_end: f64, sigma0: f64) -> Scene {
    let mut s = builtin("iso-bench");
    s.material.y = Some(0.0);
    s.noise.sigma0 = Some(sigma0);
    s.solver.method = method;
    s.solver.brownian = BrownianKind::Tree;
    s.output.t_end = t_end;
    s.output.times = Times::Count(2);
    s.output.variables = vec![Var::A];
    s.output.quantiles = vec![];
    s
}

/// Strong scene: 0.4 ns with sigma0 = 1e4 Pa s^0.5, a noise impulse
/// sigma0 sqrt(t) = 0.2 Pa s against the load's P t = 0.4 Pa s: the noise terms
/// dominate the strong error (so heun is at 1, not at its deterministic 2,
/// and platen15 at 1.5), and no path collapses by t_end.
fn iso_strong(method: Method) -> Scene {
    iso(method, 4e-10, 1e4)
}

/// Weak scene: 0.6 ns with sigma0 = 3e3 Pa s^0.5 (impulse 0.07 Pa s against
/// 0.6 Pa s): the pore is half-way to collapse, nonlinear, and no path
/// collapses by t_end (at sigma0 = 1e4 some do, and the O(dt) error of the
/// absorption time then shows in the moments: platen15's weak order read
/// 1.78 +- 0.13 there).
fn iso_weak(method: Method) -> Scene {
    iso(method, 6e-10, 3e3)
}

const BOTH: &[(usize, Moment)] = &[(0, Moment::Mean), (0, Moment::Std)];

// Levels: iso strong 8-12 (dt = 0.4 ns / 2^8..2^12 = 1.6..0.1 ps; platen15
// 6-10, whose errors reach rounding sooner); iso weak 6-10 (9.4..0.6 ps;
// platen15 4-8: 37..2.3 ps, its weak errors being O(dt^2)).

#[test]
fn iso_euler_strong() {
    strong_test("iso euler", &iso_strong(Method::Euler), &["a"], 8, 12, 256);
}

#[test]
fn iso_heun_strong() {
    strong_test("iso heun", &iso_strong(Method::Heun), &["a"], 8, 12, 256);
}

#[test]
fn iso_implicit_strong() {
    strong_test(
        "iso implicit",
        &iso_strong(Method::Implicit),
        &["a"],
        8,
        12,
        256,
    );
}

#[test]
fn iso_platen15_strong() {
    strong_test(
        "iso platen15",
        &iso_strong(Method::Platen15),
        &["a"],
        6,
        10,
        256,
    );
}

#[test]
fn iso_euler_weak() {
    let s = iso_weak(Method::Euler);
    weak_test("iso euler", &s, &["a"], BOTH, 6, 10, 4096, declared(&s).1);
}

#[test]
fn iso_implicit_weak() {
    let s = iso_weak(Method::Implicit);
    weak_test(
        "iso implicit",
        &s,
        &["a"],
        BOTH,
        6,
        10,
        4096,
        declared(&s).1,
    );
}

#[test]
fn iso_platen15_weak() {
    let s = iso_weak(Method::Platen15);
    weak_test("iso platen15", &s, &["a"], BOTH, 4, 8, 4096, declared(&s).1);
}

/// Heun's weak order: for this model's noise (entering v only, depending on a only, with a
/// carrying no noise) the trapezoidal step is Kloeden-Platen's explicit
/// order-2 weak scheme for additive noise: its predictor-corrector means
/// reproduce E[dZ dW] = h^2/2 and the L^0 f h^2/2 term: declared and
/// measured 2. Its weak
/// error is small against its strong (order 1) error, hence 32768 paths, a
/// horizon near collapse (0.85 ns, where the 1/a terms make the weak error
/// large) and sigma0 = 1.5e3 Pa s^0.5, small enough that no path collapses.
#[test]
fn iso_heun_weak() {
    let s = iso(Method::Heun, 8.5e-10, 1.5e3);
    assert_eq!(declared(&s).1, 2.0);
    weak_test("iso heun", &s, &["a"], BOTH, 5, 9, 32768, declared(&s).1);
}

/// The thermal pore: hmx-hotspot (HMX-draft, a0 = 10 um, alpha0 = 1.3, 1 GPa
/// step, uniform noise sigma0 = 3e4 Pa s^0.5) without dry friction
/// (Y1 = 0: viscous heating only, see the module doc), 12 Lagrangian shells,
/// to 6 ns (the pore collapses at ~13 ns; no path collapses by 6 ns). The
/// state is (a, v, T_1..T_12); T_surface (K) is the innermost shell's.
fn thermal_scene(method: Method) -> Scene {
    thermal(method, 6e-9, 3e4)
}

const THERMAL_VARS: &[&str] = &["a", "T_surface"];

// Levels: thermal strong 7-11 (dt = 6 ns / 2^7..2^11 = 47..2.9 ps), weak
// 6-10 (94..5.9 ps).

#[test]
fn thermal_euler_strong() {
    strong_test(
        "thermal euler",
        &thermal_scene(Method::Euler),
        THERMAL_VARS,
        7,
        11,
        256,
    );
}

#[test]
fn thermal_heun_strong() {
    strong_test(
        "thermal heun",
        &thermal_scene(Method::Heun),
        THERMAL_VARS,
        7,
        11,
        256,
    );
}

#[test]
fn thermal_implicit_strong() {
    strong_test(
        "thermal implicit",
        &thermal_scene(Method::Implicit),
        THERMAL_VARS,
        7,
        11,
        256,
    );
}

/// mean(a), std(a) and std(T_surface): the mean of T_surface has a weak
/// error below its paired Monte Carlo error at 2048 paths (0.84 +- 0.12).
#[test]
fn thermal_euler_weak() {
    let s = thermal_scene(Method::Euler);
    let moments = [(0, Moment::Mean), (0, Moment::Std), (1, Moment::Std)];
    weak_test(
        "thermal euler",
        &s,
        THERMAL_VARS,
        &moments,
        6,
        10,
        2048,
        declared(&s).1,
    );
}

/// mean(T_surface) only: the drift-implicit step's weak errors in the mean
/// of a are below the paired Monte Carlo error even at 2048 paths, and those
/// of the stds near it (order 0.92 +- 0.15 for std(a) at 2048 paths).
#[test]
fn thermal_implicit_weak() {
    let s = thermal_scene(Method::Implicit);
    let moments = [(1, Moment::Mean)];
    weak_test(
        "thermal implicit",
        &s,
        THERMAL_VARS,
        &moments,
        6,
        10,
        1024,
        declared(&s).1,
    );
}
