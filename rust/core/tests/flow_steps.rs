//! The step-control keys on flow scenes: `brownian = "tree"` (halving dt
//! refines the same Brownian path), adaptive steps and weak Richardson
//! extrapolation, through the runner's own path sampler and `run_plan`.
//!
//! Oracles: pathwise convergence to the same tree path at a fine dt with
//! the strong orders theory gives Euler-Maruyama (Kloeden and Platen 1992,
//! 10.2.2 and 10.3: 1 for additive noise, 1/2 for state-dependent noise),
//! and for the weak orders the closed form of mean W_p under hardening
//! creep (below). Tolerances come from the fits' standard errors and the
//! Monte Carlo standard errors; seeds are fixed.
//!
//! Print the figures: `cargo test -p stochpore-core --test integration flow_steps:: --
//! --nocapture --test-threads 1`.

use crate::flow_util;

use flow_util::{fit, mean_se, samples, var};
use stochpore_core::Overrides;
use stochpore_core::brownian::BrownianKind;
use stochpore_core::ensemble::{ColumnData, Control, Drive, Tables, run_plan};
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::flow::scene::{FlowScene, PathKind, TensorSpec};
use stochpore_core::scene::{AnyScene, Times};

const EPS_P: [&str; 6] = [
    "eps_p_xx", "eps_p_yy", "eps_p_zz", "eps_p_yz", "eps_p_xz", "eps_p_xy",
];

/// |eps_p| (Frobenius) of the Voigt components recorded in EPS_P order.
fn frobenius(v: &[f64]) -> f64 {
    (v[..3].iter().map(|x| x * x).sum::<f64>() + 2.0 * v[3..].iter().map(|x| x * x).sum::<f64>())
        .sqrt()
}

/// The strain-controlled J2 case of tests/flow_convergence.rs (a nonlinear
/// drift through the stress: Perzyna m = 2, hardening, a shear ramp) on the
/// tree, over 1 s, at dt = 2^-level s.
fn strain_case(structure: &str, sigma: f64, level: u32, paths: u64) -> FlowPlan {
    flow_util::plan(&format!(
        r#"
[elasticity]
E = 2.0e11
nu = 0.3
[yield]
kind = "von_mises"
sigma_y = 1.0e8
H = 2.0e10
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
method = "euler"
dt = {dt:e}
brownian = "tree"
[ensemble]
paths = {paths}
seed = 5
[output]
t_end = 1.0
times = 2
variables = {vars:?}
"#,
        dt = 1.0 / f64::from(1u32 << level),
        vars = EPS_P,
    ))
}

/// eps_p at t_end per path, in EPS_P order.
fn final_eps_p(p: &FlowPlan) -> Vec<Vec<f64>> {
    let idx: Vec<usize> = EPS_P.iter().map(|n| var(p, n)).collect();
    let k = p.times.len() - 1;
    samples(p)
        .into_iter()
        .map(|v| idx.iter().map(|&i| v[k][i]).collect())
        .collect()
}

/// Strong errors E|eps_p(dt) - eps_p(dt_fine)| on the tree for dt = 2^-j,
/// j in lo..=hi, against the same paths at 2^-fine; the fitted order.
fn tree_strong(structure: &str, sigma: f64, (lo, hi, fine): (u32, u32, u32)) -> (f64, f64) {
    let paths = 128;
    let reference = final_eps_p(&strain_case(structure, sigma, fine, paths));
    let (mut h, mut e) = (Vec::new(), Vec::new());
    for level in lo..=hi {
        let x = final_eps_p(&strain_case(structure, sigma, level, paths));
        let d: Vec<f64> = x
            .iter()
            .zip(&reference)
            .map(|(a, b)| {
                let diff: Vec<f64> = a.iter().zip(b).map(|(p, q)| p - q).collect();
                frobenius(&diff)
            })
            .collect();
        h.push(1.0 / f64::from(1u32 << level));
        e.push(mean_se(&d));
    }
    let (order, se) = fit(&h, &e);
    eprintln!("TREE {structure}: strong order {order:.3} +- {se:.3}; errors {e:?}");
    for (h, (x, s)) in h.iter().zip(&e) {
        assert!(*x > 3.0 * s, "{structure} at dt {h:e}: {x:e} +- {s:e}");
    }
    assert!(
        se <= 0.1,
        "{structure}: order not resolved ({order} +- {se})"
    );
    (order, se)
}

/// Additive noise (deviatoric, constant, always on): strong order 1.
#[test]
fn tree_paths_converge_pathwise_at_order_1_for_additive_noise() {
    let (order, se) = tree_strong("deviatoric", 1e-4, (4, 8, 12));
    assert!(order >= 0.9, "additive: {order} +- {se}");
    assert!((order - 1.0).abs() <= 3.0 * se + 0.05, "{order} +- {se}");
}

/// Normal-plane noise (the projection off n(tau) depends on the state):
/// strong order 1/2.
#[test]
fn tree_paths_converge_pathwise_at_order_half_for_normal_plane_noise() {
    let (order, se) = tree_strong("normal_plane", 1e-3, (4, 8, 12));
    assert!(order >= 0.4, "normal plane: {order} +- {se}");
    assert!((order - 0.5).abs() <= 3.0 * se + 0.05, "{order} +- {se}");
}

/// j2-creep (constant pure shear q = 1.2e8 Pa over sigma_y = 1e8 Pa,
/// eta_v = 10 s, f_ref = 1e8 Pa, deviatoric noise) with linear hardening
/// H = 1e9 Pa. For J2 associated flow sqrt(2/3) |n| = 1, so
/// kappa' = lambda = (q - sigma_y - H kappa) / (f_ref eta_v): kappa(t) =
/// kappa_inf (1 - exp(-b t)) with b = H / (f_ref eta_v) = 1 1/s and
/// kappa_inf = (q - sigma_y) / H = 0.02; the noise does not enter kappa.
/// W_p = tau : eps_p with tau : n = q and a noise of mean 0, so
/// E W_p(t) = q kappa(t). Euler's kappa_n = kappa_inf (1 - (1 - b h)^n) is
/// first order in h; the decaying rate makes early steps the costly ones.
fn creep(sigma: f64, t_end: f64, dt: f64, paths: u64) -> FlowScene {
    let AnyScene::Flow(mut s) = AnyScene::load("j2-creep").expect("built-in") else {
        panic!("j2-creep is a flow scene")
    };
    s.yield_.h = Some(H);
    s.noise.sigma = Some(sigma);
    s.solver.dt = dt;
    s.output.t_end = t_end;
    s.output.times = Times::Count(2);
    s.output.work_windows.clear();
    s.output.variables = EPS_P
        .iter()
        .chain(&["W_p", "kappa", "steps", "rejected"])
        .map(|v| v.to_string())
        .collect();
    s.ensemble.paths = paths;
    s
}

const H: f64 = 1e9;
const Q: f64 = 1.2e8;
const KAPPA_INF: f64 = (Q - 1e8) / H;
const B: f64 = H / (1e8 * 10.0);

fn planned(s: &FlowScene) -> FlowPlan {
    FlowPlan::new(s, &Overrides::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// Per path at t_end: (eps_p in EPS_P order, steps, rejected).
fn finals(p: &FlowPlan) -> Vec<(Vec<f64>, f64, f64)> {
    let idx: Vec<usize> = EPS_P.iter().map(|n| var(p, n)).collect();
    let (is, ir) = (var(p, "steps"), var(p, "rejected"));
    let k = p.times.len() - 1;
    samples(p)
        .into_iter()
        .map(|v| (idx.iter().map(|&i| v[k][i]).collect(), v[k][is], v[k][ir]))
        .collect()
}

/// Mean strong error against the reference paths, and mean steps.
fn strong_vs(x: &[(Vec<f64>, f64, f64)], reference: &[(Vec<f64>, f64, f64)]) -> ((f64, f64), f64) {
    let d: Vec<f64> = x
        .iter()
        .zip(reference)
        .map(|(a, b)| {
            let diff: Vec<f64> = a.0.iter().zip(&b.0).map(|(p, q)| p - q).collect();
            frobenius(&diff)
        })
        .collect();
    let steps = x.iter().map(|a| a.1).sum::<f64>() / x.len() as f64;
    (mean_se(&d), steps)
}

/// j2-creep's material (no hardening) under a pure shear ramp from
/// q = sigma_y = 1e8 Pa to 1.5e8 Pa over 0.5 s, then held to 4 s: lambda
/// rises linearly to 0.05 1/s and stays. Euler's error is the left-point
/// rule's, h/2 times the rise of lambda n, all made during the ramp, so
/// fixed steps spend seven eighths of their work where they err by nothing.
fn ramp(sigma: f64, dt: f64, paths: u64) -> FlowScene {
    let mut s = creep(sigma, 4.0, dt, paths);
    s.yield_.h = Some(0.0);
    s.loading.kind = Some(PathKind::Ramp);
    s.loading.value = None;
    let xy = |q: f64| TensorSpec::Voigt(vec![0.0, 0.0, 0.0, 0.0, 0.0, q / 3f64.sqrt()]);
    s.loading.from = Some(xy(1e8));
    s.loading.to = Some(xy(1.5e8));
    s.loading.rise = Some(0.5);
    s.solver.brownian = BrownianKind::Tree;
    s
}

/// Adaptive steps (tree, base step 0.5 s) against the same paths at
/// 2^14 fixed steps: with the relative criterion governing (atol 1e-9),
/// the error of eps_p(4 s) stays below rtol |eps_p(4 s)| (the stated
/// tolerance), falls with rtol, and a fixed-step run needs more than 4
/// times the adaptive steps to be as accurate (measured: 6-7 times).
#[test]
fn adaptive_steps_on_j2_creep_reach_the_accuracy_of_fixed_steps_with_fewer() {
    let (t_end, paths) = (4.0, 64);
    let s = ramp(2e-3, 0.5, paths);
    let reference = finals(&planned(&{
        let mut r = s.clone();
        r.solver.dt = t_end / 16384.0;
        r
    }));
    let size = reference.iter().map(|r| frobenius(&r.0)).sum::<f64>() / paths as f64;
    let fixed: Vec<((f64, f64), f64)> = (3..=11)
        .map(|level| {
            let mut f = s.clone();
            f.solver.dt = t_end / f64::from(1u32 << level);
            strong_vs(&finals(&planned(&f)), &reference)
        })
        .collect();
    let mut last = f64::INFINITY;
    for rtol in [1e-2, 1e-3] {
        let mut a = s.clone();
        a.solver.adaptive = true;
        a.solver.rtol = Some(rtol);
        a.solver.atol = Some(1e-9);
        let run = finals(&planned(&a));
        let ((e, se), n) = strong_vs(&run, &reference);
        let rejected = run.iter().map(|r| r.2).sum::<f64>() / paths as f64;
        // The fewest fixed steps at least as accurate.
        let need = fixed
            .iter()
            .find(|((ef, _), _)| *ef <= e)
            .map(|(_, nf)| *nf)
            .expect("the finest fixed run is more accurate");
        eprintln!(
            "ADAPTIVE rtol {rtol:e}: error {e:.3e} +- {se:.1e} (tolerance {:.3e}), {n:.1} steps \
             ({rejected:.1} rejected); fixed steps for that error: {need}",
            rtol * size
        );
        assert!(e + 4.0 * se <= rtol * size, "rtol {rtol}: {e:e} +- {se:e}");
        assert!(e < last, "the error falls with rtol");
        assert!(
            need > 4.0 * n,
            "rtol {rtol}: {n} adaptive vs {need} fixed steps"
        );
        assert!(rejected > 0.0, "the ramp's steps are refined");
        last = e;
    }
}

/// E W_p(1 s) of Euler on the hardening creep, exactly: q kappa_n with
/// kappa_n = kappa_inf (1 - (1 - b h)^n) (the noise has mean 0).
fn euler_mean_w_p(h: f64, t_end: f64) -> f64 {
    let n = (t_end / h).round() as i32;
    Q * KAPPA_INF * (1.0 - (1.0 - B * h).powi(n))
}

/// Plain Euler and its Richardson pair on the hardening creep (stream
/// paths, the coarse run drawing each step as the fine run's two halves):
/// each mean W_p equals Euler's exact discrete mean (plain: D(h); extrapolated:
/// 2 D(h/2) - D(h)) within 5 Monte Carlo SE; against the exact
/// q kappa(1 s) the plain error falls at order 1 and the extrapolated one at
/// order 2 (within 3 SE of the fit, plus 0.15 for the h^3 term left at
/// these steps: the exact discrete errors give local orders 2.15, 2.07,
/// 2.03, and 1.08, 1.04, 1.02 for plain Euler, whose allowance is 0.05).
/// sigma = 1e-5 s^-1/2 keeps the Monte Carlo SE of the mean (15 Pa) below
/// a fifth of the smallest extrapolated error.
#[test]
fn richardson_on_j2_creep_raises_the_weak_order_of_mean_w_p() {
    let (t_end, paths) = (1.0, 4096);
    let exact = Q * KAPPA_INF * (1.0 - (-B * t_end).exp());
    let (mut h, mut plain, mut rich) = (Vec::new(), Vec::new(), Vec::new());
    for level in 2..=5 {
        let dt = 1.0 / f64::from(1u32 << level);
        for extrapolate in [false, true] {
            let mut s = creep(1e-5, t_end, dt, paths);
            s.solver.richardson = extrapolate;
            let p = planned(&s);
            assert_eq!(p.info(1).weak_order, if extrapolate { 2.0 } else { 1.0 });
            let t = run_plan(&p, 2, &Control::default(), Drive::default())
                .unwrap()
                .tables;
            let (m, se) = cell(&t, "W_p");
            let want = if extrapolate {
                2.0 * euler_mean_w_p(0.5 * dt, t_end) - euler_mean_w_p(dt, t_end)
            } else {
                euler_mean_w_p(dt, t_end)
            };
            eprintln!(
                "RICHARDSON {extrapolate} dt {dt}: error {:.3e} +- {se:.1e} (discrete {:.3e})",
                m - exact,
                want - exact
            );
            assert!((m - want).abs() <= 5.0 * se, "{m} vs {want} +- {se}");
            if extrapolate {
                rich.push((m - exact, se));
            } else {
                plain.push((m - exact, se));
            }
        }
        h.push(dt);
    }
    let (p1, se1) = fit(&h, &plain);
    let (p2, se2) = fit(&h, &rich);
    eprintln!("RICHARDSON orders: plain {p1:.3} +- {se1:.3}, extrapolated {p2:.3} +- {se2:.3}");
    for ((r, sr), (p, _)) in rich.iter().zip(&plain) {
        assert!(r.abs() > 3.0 * sr, "resolved: {r} +- {sr}");
        assert!(r.abs() < 0.1 * p.abs(), "extrapolated {r} vs plain {p}");
    }
    assert!((p1 - 1.0).abs() <= 3.0 * se1 + 0.05, "plain {p1} +- {se1}");
    assert!(
        (p2 - 2.0).abs() <= 3.0 * se2 + 0.15,
        "extrapolated {p2} +- {se2}"
    );
}

/// (mean, sem) of `name` at the last output time.
fn cell(t: &Tables, name: &str) -> (f64, f64) {
    let vars = match t.moments.column("variable") {
        Some(ColumnData::Str(v)) => v.clone(),
        _ => panic!("no variable column"),
    };
    let row = vars.iter().rposition(|v| v == name).expect("variable");
    let col = |c: &str| match t.moments.column(c) {
        Some(ColumnData::F64(v)) => v[row],
        _ => panic!("no column {c}"),
    };
    (col("mean"), col("sem"))
}

/// j2-creep's TOML with `extra` lines in [solver] (and `tail` appended).
fn with_solver(extra: &str, tail: &str) -> String {
    let text = AnyScene::load("j2-creep").expect("built-in").to_toml();
    format!(
        "{}{tail}\n",
        text.replace("[solver]\n", &format!("[solver]\n{extra}\n"))
    )
}

fn error_of(text: &str) -> String {
    match AnyScene::from_toml(text, "s.toml") {
        Err(e) => e.to_string(),
        Ok(AnyScene::Flow(f)) => match f.check_plan() {
            Err(e) => e.to_string(),
            Ok(_) => panic!("accepted:\n{text}"),
        },
        Ok(AnyScene::Pore(_)) => panic!("a flow scene"),
    }
}

#[test]
fn bad_step_control_values_name_the_key_and_the_value() {
    let target = "[ensemble.target_sem]\nrelative = 0.01\nvariables = [\"q\"]";
    let cases: [(&str, &str, &str); 10] = [
        ("brownian = \"forest\"", "", "solver.brownian"),
        ("adaptive = \"yes\"", "", "solver.adaptive"),
        (
            "adaptive = true\nrtol = 2.0",
            "",
            "solver.rtol = 2: must be < 1",
        ),
        (
            "rtol = 1e-3",
            "",
            "solver.rtol = 0.001: applies to adaptive steps only",
        ),
        (
            "adaptive = true\natol = -1.0",
            "",
            "solver.atol = -1: must be > 0 (1, a plastic strain)",
        ),
        (
            "adaptive = true\ndt_max = 0.0",
            "",
            "solver.dt_max = 0: must be > 0",
        ),
        (
            "adaptive = true\ndt_min = 1.0",
            "",
            "solver.dt_min = 1: exceeds the largest step",
        ),
        (
            "adaptive = true\ndt_min = 1e-30",
            "",
            "solver.dt_min = 1e-30: is dt_max / 2^",
        ),
        (
            "adaptive = true\nrichardson = true",
            "",
            "solver.richardson = true: extrapolates",
        ),
        (
            "richardson = true",
            target,
            "solver.richardson = true: makes two runs",
        ),
    ];
    for (extra, tail, want) in cases {
        let e = error_of(&with_solver(extra, tail));
        eprintln!("{extra}: {e}");
        assert!(e.contains(want), "{extra}: {e}");
    }
    // Good values pass, and a plan says what it does.
    let ok = AnyScene::from_toml(
        &with_solver("brownian = \"tree\"\nadaptive = true\nrtol = 1e-4", ""),
        "s.toml",
    );
    let Ok(AnyScene::Flow(f)) = ok else {
        panic!("{:?}", ok.err())
    };
    let p = f.check_plan().unwrap();
    let info = p.info(1);
    assert!(info.adaptive && info.brownian == BrownianKind::Tree);
    assert!(info.reasons.iter().any(|r| r.starts_with("adaptive:")));
    // Tree segments hold a power of 2 steps (1 s at dt = 0.01 s: 128).
    assert!(p.segments.iter().all(|g| g.steps.is_power_of_two()));
}
