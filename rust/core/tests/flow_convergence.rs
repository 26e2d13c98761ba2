//! Measured convergence orders of the flow-rule solvers against the orders
//! theory gives them (literal values, each with its reason below):
//! |measured - theory| <= 3 SE + 0.05 with the fit's standard error SE <= 0.1, one test
//! per (solver, strong | weak); and the plan must declare that same value.
//!
//! Theory (Kloeden and Platen, Numerical Solution of SDEs, 1992): Euler-
//! Maruyama is strong order 1 when the noise is additive (the Milstein
//! correction vanishes, 10.3) and 1/2 otherwise (10.2.2); weak order 1 (14.1).
//! The drift-implicit Euler step has the same orders (12.2, 15.4): the
//! implicitness changes stability, not the truncation order.
//!
//! The flow runner draws its normals from the sequential stream, so a new dt
//! is a new Brownian path there. These tests drive the public step functions
//! themselves on one Brownian path per (seed, path) refined: the finest level
//! has 2^FINE steps of 6 standard normals (the sequential stream of
//! `PathNoise::new(SEED, path)`), and a step of level j sums the 2^(FINE - j)
//! finest normals under it, divided by sqrt(2^(FINE - j)), which is the same
//! Wiener increment because the noise structure used here is linear in the
//! normals and independent of the state.
//!
//! Case: J2 (von Mises) with linear hardening, Perzyna with m = 2 (lambda
//! quadratic in the overstress: a nonlinear drift), associated flow, under
//! strain control (a pure shear ramp: the stress follows the plastic strain
//! through the elasticity, so the drift depends on the state through the
//! stress direction, the overstress and kappa). The noise is additive:
//! deviatoric structure, constant strength, gating always, so the increment
//! sigma dW_dev does not depend on the state and both schemes are strong
//! order 1 (with gating "yielding"/"rate", or the normal_plane structure,
//! the increment depends on the state and Euler-Maruyama is strong order 1/2:
//! checked too, for normal_plane).
//! The stress starts above yield (q = 1.5 sigma_y) and the ramp keeps it
//! there (f > 0 on every path, asserted), away from the kink of the Macaulay
//! bracket.
//!
//! Errors are paired per path between successive levels (see tests/orders.rs):
//! strong E|eps_p,j - eps_p,j+1| (Frobenius norm); weak E[x_j] - E[x_j+1] and
//! sd(x_j) - sd(x_j+1) (Richardson differences, slope = order), fitted by
//! weighted least squares of ln|e| on ln h with delta-method standard errors,
//! the slope's SE scaled by the Birge ratio when the points scatter more.
//!
//! Print the table:
//! `cargo test -p stochpore-core --test integration flow_convergence:: -- --nocapture --test-threads 1`.

use crate::flow_util;

use flow_util::{fit, mean_se};
use stochpore_core::brownian::PathNoise;
use stochpore_core::flow::Steps as _;
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::flow::solver::{FlowMethod, State};
use stochpore_core::flow::tensor::von_mises;

const SEED: u64 = 5;
/// Horizon (s).
const T_END: f64 = 1.0;

/// The strain-controlled J2 case (module doc). Units: Pa, s. G = E / 2.6 =
/// 7.7e10 Pa; the initial shear strain 5.6254e-4 gives sigma_xy = 8.66e7 Pa,
/// q = 1.5e8 Pa = 1.5 sigma_y; the ramp adds 2e-3 of shear strain in 1 s,
/// which the plastic rate lambda = (f / f_ref)^2 / eta_v (1/s) catches up
/// with at f ~ 1.5e8 Pa (relaxation rate of the overstress ~ 3 G dlambda/df
/// ~ 2-7 1/s: nonlinear over the horizon, explicit-stable at dt <= 1/8 s).
/// H = 2e10 Pa hardens sigma_y by ~ 4e7 Pa. Noise sigma (s^-1/2): a
/// plastic-strain spread of sigma * 1 s^1/2 against the drift's 2e-3.
fn case(method: &str, sigma: f64) -> FlowPlan {
    case_with(method, sigma, "deviatoric")
}

/// `case` with another noise structure.
fn case_with(method: &str, sigma: f64, structure: &str) -> FlowPlan {
    flow_util::plan(&format!(
        r#"
[elasticity]
E = 2.0e11
nu = 0.3
[yield]
kind = "von_mises"
sigma_y = 1.0e8
H = 2.0e10
[flow]
potential = "associated"
[viscosity]
law = "perzyna"
eta_v = 1000.0
m = 2.0
f_ref = 1.0e8
[loading]
control = "strain"
kind = "ramp"
from = [0.0, 0.0, 0.0, 0.0, 0.0, 5.6254e-4]
to = [0.0, 0.0, 0.0, 0.0, 0.0, 2.5625e-3]
rise = 1.0
[noise]
structure = "{structure}"
gating = "always"
sigma = {sigma:e}
[solver]
method = "{method}"
dt = 0.01
[ensemble]
paths = 64
seed = {SEED}
[output]
t_end = {T_END:?}
times = 2
variables = ["eps_p_xy", "q"]
"#
    ))
}

/// The finest normals of one path: 2^fine steps of 6.
fn path_normals(path: u64, fine: u32) -> Vec<[f64; 6]> {
    let mut n = PathNoise::new(SEED, path);
    (0..1u64 << fine)
        .map(|_| std::array::from_fn(|_| n.normal()))
        .collect()
}

/// The state at T_END after 2^level steps on the path with finest normals z;
/// asserts f > 0 at every step (the smooth branch of the Macaulay bracket).
fn solve(p: &FlowPlan, z: &[[f64; 6]], level: u32) -> State {
    let m = &p.model;
    let n = 1usize << level;
    let group = z.len() / n;
    let (h, scale) = (T_END / n as f64, 1.0 / (group as f64).sqrt());
    let mut s = m.initial();
    for k in 0..n {
        let mut zk = [0.0; 6];
        for row in &z[k * group..(k + 1) * group] {
            for (a, b) in zk.iter_mut().zip(row) {
                *a += b * scale;
            }
        }
        let t = k as f64 * h;
        match p.method {
            FlowMethod::Euler => m.step_euler(&mut s, t, h, h.sqrt(), &zk),
            FlowMethod::Implicit => m.step_implicit(&mut s, t, h, h.sqrt(), &zk),
        };
        assert!(m.f(&s.tau, s.kappa) > 0.0, "left the yielding branch");
    }
    s
}

/// Final states at levels lo..=hi per path: runs[level][path].
fn runs(p: &FlowPlan, lo: u32, hi: u32, paths: u64) -> Vec<Vec<State>> {
    let mut out = vec![Vec::with_capacity(paths as usize); (hi - lo + 1) as usize];
    for path in 0..paths {
        let z = path_normals(path, hi);
        for (j, level) in (lo..=hi).enumerate() {
            out[j].push(solve(p, &z, level));
        }
    }
    out
}

/// Paired differences of mean and of std, with standard errors (the std's by
/// the delta method, as in tests/orders.rs).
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

/// The measured order against `theory`: within 3 standard errors of the fit
/// plus 0.05 for what is left of the pre-asymptotic range at these steps.
fn check(what: &str, (order, se): (f64, f64), theory: f64, h: &[f64], e: &[(f64, f64)]) {
    eprintln!(
        "ORDER {what}: {order:.3} +- {se:.3} (theory {theory}); h {:.3e}..{:.3e}, errors {:?}",
        h[0],
        h[h.len() - 1],
        e.iter()
            .map(|(x, s)| format!("{x:.3e}+-{s:.1e}"))
            .collect::<Vec<_>>()
    );
    for (h, (x, s)) in h.iter().zip(e) {
        assert!(x.abs() > 3.0 * s, "{what} at dt {h:e}: {x:e} +- {s:e}");
        assert!(
            x.signum() == e[0].0.signum(),
            "{what}: the error changes sign"
        );
    }
    assert!(se <= 0.1, "{what}: order not resolved ({order} +- {se})");
    assert!(
        (order - theory).abs() <= 3.0 * se + 0.05,
        "{what}: measured {order} +- {se} vs theory {theory}"
    );
}

fn steps_h(lo: u32, hi: u32) -> Vec<f64> {
    (lo..hi).map(|j| T_END / f64::from(1u32 << j)).collect()
}

/// Strong order of Euler-Maruyama and drift-implicit Euler with additive
/// noise (Kloeden and Platen 10.3, 12.2).
const STRONG_ADDITIVE: f64 = 1.0;
/// ... and with state-dependent, non-commutative noise (10.2.2).
const STRONG_MULTIPLICATIVE: f64 = 0.5;
/// Weak order of both (14.1, 15.4).
const WEAK: f64 = 1.0;

fn strong_test(method: &str, lo: u32, hi: u32, paths: u64) {
    let p = case(method, SIGMA_STRONG);
    assert!(p.additive_noise());
    strong_fit(&p, method, lo, hi, paths, STRONG_ADDITIVE);
}

fn strong_fit(p: &FlowPlan, method: &str, lo: u32, hi: u32, paths: u64, theory: f64) {
    let declared = p.info(1).strong_order;
    assert_eq!(
        declared, theory,
        "flow {method}: the plan's declared strong order"
    );
    let r = runs(p, lo, hi, paths);
    let h = steps_h(lo, hi);
    let e: Vec<(f64, f64)> = r
        .windows(2)
        .map(|w| {
            let d: Vec<f64> = w[0]
                .iter()
                .zip(&w[1])
                .map(|(a, b)| (a.eps_p - b.eps_p).norm())
                .collect();
            mean_se(&d)
        })
        .collect();
    let noise = p.model.noise.map(|n| n.structure);
    let what = format!("flow {method} strong eps_p ({noise:?} noise)");
    check(&what, fit(&h, &e), theory, &h, &e);
}

/// A scalar of the final state.
type Observable = fn(&State) -> f64;

fn weak_test(method: &str, lo: u32, hi: u32, paths: u64) {
    let p = case(method, SIGMA_WEAK);
    let declared = p.info(1).weak_order;
    assert_eq!(
        declared, WEAK,
        "flow {method}: the plan's declared weak order"
    );
    let r = runs(&p, lo, hi, paths);
    let h = steps_h(lo, hi);
    let observables: [(&str, Observable); 2] = [
        ("eps_p_xy", |s: &State| s.eps_p[(0, 1)]),
        ("q", |s: &State| von_mises(&s.tau)),
    ];
    for (name, obs) in observables {
        let x: Vec<Vec<f64>> = r.iter().map(|l| l.iter().map(obs).collect()).collect();
        let e: Vec<[(f64, f64); 2]> = x.windows(2).map(|w| weak_error(&w[0], &w[1])).collect();
        for (k, moment) in [(0, "mean"), (1, "std")] {
            let ek: Vec<(f64, f64)> = e.iter().map(|v| v[k]).collect();
            check(
                &format!("flow {method} weak {moment}({name})"),
                fit(&h, &ek),
                WEAK,
                &h,
                &ek,
            );
        }
    }
}

/// Strong: sigma = 1e-4 s^-1/2, so that the noise-driven part of the error
/// (the drift sampled along a rough path) is a large part of it.
const SIGMA_STRONG: f64 = 1e-4;
/// Weak: sigma = 3e-5 s^-1/2. The paired Monte Carlo error of a weak
/// difference scales with the strong error, i.e. with sigma, while the weak
/// error of the mean has a deterministic part; the std's weak error is all
/// noise (and scales with sigma like its Monte Carlo error). At 1e-4 the
/// mean's weak error is not resolved by 2048 paths.
const SIGMA_WEAK: f64 = 3e-5;

#[test]
fn flow_euler_strong() {
    strong_test("euler", 4, 9, 256);
}

#[test]
fn flow_implicit_strong() {
    strong_test("implicit", 4, 9, 256);
}

/// State-dependent noise: the normal_plane structure projects the isotropic
/// increment off the flow direction n(tau), so the noise coefficient depends
/// on the state (through the stress) and does not commute with itself across
/// components: Euler-Maruyama (and the implicit step, whose noise is
/// explicit) drop the Levy-area terms and are strong order 1/2, as the plan
/// declares. sigma = 1e-3 s^-1/2 (a plastic-strain spread of half the drift
/// over 1 s, tilting n by ~ 0.5 rad) makes that term dominate at these
/// steps; at sigma = 1e-4 the order-1 drift error still hides it (0.88).
const SIGMA_STATE: f64 = 1e-3;

#[test]
fn flow_euler_strong_state_dependent_noise() {
    let p = case_with("euler", SIGMA_STATE, "normal_plane");
    assert!(!p.additive_noise());
    strong_fit(&p, "euler", 4, 9, 256, STRONG_MULTIPLICATIVE);
}

#[test]
fn flow_implicit_strong_state_dependent_noise() {
    let p = case_with("implicit", SIGMA_STATE, "normal_plane");
    assert!(!p.additive_noise());
    strong_fit(&p, "implicit", 4, 9, 256, STRONG_MULTIPLICATIVE);
}

/// Levels 6-10 (64 to 1024 steps over 1 s): at 8-32 steps the relaxation
/// (rate up to ~7 1/s) is not yet in the asymptotic range.
#[test]
fn flow_euler_weak() {
    weak_test("euler", 6, 10, 2048);
}

#[test]
fn flow_implicit_weak() {
    weak_test("implicit", 6, 10, 2048);
}
