//! Drucker's postulate, and the hard cases of the flow model: the
//! Drucker-Prager apex and zero stress, tiny eta_v, and yield onset under
//! noise with each gating and strength.

use crate::flow_util;

use flow_util::{mean_var, plan, samples, var};
use stochpore_core::Error;
use stochpore_core::flow::Steps as _;
use stochpore_core::flow::sampler::{EVENT_YIELD, simulate_path};
use stochpore_core::flow::tensor::{Sym, ddot, deviator, from_voigt, identity, trace, von_mises};

const K: f64 = 1.0e6; // Pa

fn dp_stress_scene(beta: Option<f64>, path: &str, extra: &str) -> String {
    let flow = match beta {
        None => "potential = \"associated\"".to_string(),
        Some(b) => format!("potential = \"drucker_prager\"\nbeta = {b}"),
    };
    format!(
        r#"
[yield]
kind = "drucker_prager"
alpha = 0.2
k = {K:e}
[flow]
{flow}
[viscosity]
law = "perzyna"
eta_v = 1.0
[loading]
control = "stress"
{path}
[solver]
method = "euler"
dt = 0.001
{extra}
[output]
t_end = 2.0
times = 5
variables = ["eps_p_xx", "eps_p_yy", "eps_p_zz", "eps_p_xy", "eps_p_v", "W_p", "f", "angle"]
"#
    )
}

/// A stress cycle from tau* inside the elastic domain out through yield and
/// back. Associated flow: (tau - tau*) : d eps_p >= 0 at every step (convexity),
/// and tau : d eps_p >= 0. Non-associated (beta = 0 < alpha): this state
/// tau* has a larger deviator than the yielding states, so the Drucker
/// increments are negative: the postulate fails.
#[test]
fn drucker_postulate_holds_for_associated_flow_only() {
    let a = 1.1 * K;
    let star = from_voigt([-2.0 * K, -2.0 * K, -2.0 * K, 0.0, 0.0, 1.5 * a]);
    let out = from_voigt([0.0, 0.0, 0.0, 0.0, 0.0, a]);
    let path = format!(
        "kind = \"path\"\ntimes = [0.0, 1.0, 2.0]\nvalues = [{s:?}, {o:?}, {s:?}]",
        s = stochpore_core::flow::tensor::to_voigt(&star),
        o = stochpore_core::flow::tensor::to_voigt(&out)
    );
    let mut totals = Vec::new();
    for beta in [None, Some(0.0)] {
        let p = plan(&dp_stress_scene(beta, &path, ""));
        let m = &p.model;
        assert!(m.f(&star, 0.0) < 0.0 && m.f(&out, 0.0) > 0.0);
        let mut s = m.initial();
        let (mut total, mut min_inc, mut min_work) = (0.0, f64::INFINITY, f64::INFINITY);
        let h = 0.001;
        for i in 0..2000 {
            let tau = s.tau;
            let info = m.step_euler(&mut s, i as f64 * h, h, h.sqrt(), &[0.0; 6]);
            let inc = ddot(&(tau - star), &info.d_eps_p);
            total += inc;
            min_inc = min_inc.min(inc);
            min_work = min_work.min(ddot(&tau, &info.d_eps_p));
        }
        if beta.is_none() {
            assert!(min_inc >= 0.0, "associated: Drucker increment {min_inc}");
            assert!(
                min_work >= 0.0,
                "associated: plastic work increment {min_work}"
            );
            assert!(total > 0.0);
        } else {
            assert!(
                min_inc < 0.0 && total < 0.0,
                "non-associated: {min_inc}, {total}"
            );
        }
        totals.push(total);
    }
}

/// Non-associated Drucker-Prager under compression: the plastic work rate
/// lambda (sqrt(J2) + beta I1) at yield is negative exactly when
/// beta > alpha + k / |I1|; checked on both sides through W_p.
#[test]
fn non_associated_plastic_work_sign_follows_the_dilatancy_threshold() {
    let pm = 4.0 * K; // compressive mean stress (Pa)
    let i1 = -3.0 * pm;
    let sj2 = 1.2 * (K - 0.2 * i1); // 20 % over the yield shear strength
    let shear = sj2; // pure shear: sqrt(J2) = |tau_xy|
    let path = format!(
        "kind = \"constant\"\nvalue = [{}, {}, {}, 0.0, 0.0, {shear:e}]",
        -pm, -pm, -pm
    );
    let threshold = 0.2 + K / i1.abs();
    // At the yield surface the threshold is beta* = alpha + k/|I1|; here
    // the state is 20 % over it, so the sign changes at sqrt(J2)/|I1|.
    let crossing = sj2 / i1.abs();
    assert!(crossing > threshold);
    for (beta, negative) in [(0.9 * crossing, false), (1.1 * crossing, true)] {
        let p = plan(&dp_stress_scene(Some(beta), &path, ""));
        let xs = samples(&p);
        let iw = var(&p, "W_p");
        let tau = p.model.initial().tau;
        let lam = p.model.lambda(&tau, 0.0);
        let want = lam * (sj2 + beta * i1) * 2.0;
        let got = xs[0][4][iw];
        assert!((got - want).abs() <= 1e-9 * want.abs(), "{got} vs {want}");
        assert_eq!(got < 0.0, negative, "beta = {beta}: W_p = {got}");
    }
}

/// s = 0: von Mises at zero stress and the Drucker-Prager apex in
/// hydrostatic tension give finite, defined flow (volumetric only at the
/// apex), with noise in the normal-plane structure too.
#[test]
fn apex_and_zero_stress_are_defined() {
    // Hydrostatic tension beyond the apex: f = 3 alpha p - k > 0.
    let pa = 3.0 * K;
    let path = format!("kind = \"constant\"\nvalue = [{pa:e}, {pa:e}, {pa:e}, 0.0, 0.0, 0.0]");
    let noise = "[noise]\nstructure = \"normal_plane\"\nsigma = 0.01\n[ensemble]\npaths = 64";
    let p = plan(&dp_stress_scene(Some(0.1), &path, noise));
    let tau = p.model.initial().tau;
    let lam = p.model.lambda(&tau, 0.0);
    assert!(lam > 0.0);
    assert_eq!(p.model.normal(&tau), 0.1 * identity());
    for v in samples(&p) {
        for row in &v {
            assert!(row.iter().all(|x| x.is_finite()), "{row:?}");
        }
        // The noise is orthogonal to n = beta I: eps_p_v is the drift alone.
        let ev = v[4][var(&p, "eps_p_v")];
        let want = 3.0 * 0.1 * lam * 2.0;
        assert!((ev - want).abs() < 1e-12 * want, "{ev} vs {want}");
    }
    // Zero stress under von Mises: f = -sigma_y, no flow, finite normal.
    let body = r#"
[yield]
kind = "von_mises"
sigma_y = 1.0e6
[viscosity]
law = "perzyna"
eta_v = 1.0
[loading]
control = "stress"
kind = "constant"
value = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[noise]
structure = "normal_plane"
sigma = 0.01
[ensemble]
paths = 64
[solver]
method = "implicit"
dt = 0.1
[output]
t_end = 1.0
times = 3
variables = ["eps_p_xy", "f", "angle", "q", "kappa"]
"#;
    let p = plan(body);
    for v in samples(&p) {
        assert!(v.iter().flatten().all(|x| x.is_finite()));
        assert_eq!(v[2][var(&p, "kappa")], 0.0);
    }
}

fn strain_scene(method: &str, eta_v: f64, strain: &str) -> String {
    format!(
        r#"
[elasticity]
E = 2.0e11
nu = 0.3
[yield]
kind = "drucker_prager"
alpha = 0.2
k = {K:e}
[viscosity]
law = "perzyna"
eta_v = {eta_v:e}
[loading]
control = "strain"
kind = "ramp"
from = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
to = {strain}
rise = 1.0
[solver]
method = "{method}"
dt = 0.01
[output]
t_end = 1.0
times = 5
variables = ["sigma_xx", "sigma_xy", "p", "q", "f", "eps_p_v", "eps_p_xy"]
"#
    )
}

/// The drift-implicit return at the apex: a volumetric expansion (with a
/// little shear, so the return would reverse the deviator) ends at s = 0 on
/// the apex f ~ 0, finite, with tiny eta_v.
#[test]
fn implicit_return_to_the_apex() {
    for strain in [
        "[1e-3, 1e-3, 1e-3, 0.0, 0.0, 0.0]",
        "[1e-3, 1e-3, 1e-3, 0.0, 0.0, 1e-7]",
    ] {
        let p = plan(&strain_scene("implicit", 1e-9, strain));
        let v = &samples(&p)[0];
        assert!(v.iter().flatten().all(|x| x.is_finite()), "{v:?}");
        let last = &v[4];
        let q = last[var(&p, "q")];
        let f = last[var(&p, "f")];
        assert!(q < 1e-9 * K, "q = {q}");
        assert!(f.abs() < 1e-3 * K && f > -1e-9 * K, "f = {f}");
        // On the apex: 3 alpha p = k.
        let pm = last[var(&p, "p")];
        assert!((3.0 * 0.2 * pm - K).abs() < 1e-3 * K, "p = {pm}");
    }
}

fn j2_strain_scene(method: &str, eta_v: f64) -> String {
    format!(
        r#"
[elasticity]
E = 2.0e11
nu = 0.3
[yield]
kind = "von_mises"
sigma_y = 1.0e8
[viscosity]
law = "perzyna"
eta_v = {eta_v:e}
[loading]
control = "strain"
kind = "ramp"
from = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
to = [0.0, 0.0, 0.0, 0.0, 0.0, 0.01]
rise = 1.0
[solver]
method = "{method}"
dt = 0.001
[output]
t_end = 1.0
times = [0.0, 0.01, 0.5, 1.0]
variables = ["q", "sigma_xy", "eps_p_xy", "f"]
"#
    )
}

/// Tiny eta_v (stiff): explicit Euler refuses with the stability estimate
/// 2 f_ref eta_v / (3 G) in the message; the drift-implicit step runs at the
/// same dt and reaches the rate-independent answer q = sigma_y.
#[test]
fn tiny_eta_v_refused_by_euler_solved_by_implicit() {
    let eta_v = 1e-9;
    let g = 2.0e11 / 2.6;
    let limit = 2.0 * 1e8 * eta_v / (3.0 * g);
    let p = plan(&j2_strain_scene("euler", eta_v));
    assert!((p.stability.dt_limit - limit).abs() < 1e-9 * limit);
    match p.check_runnable() {
        Err(Error::Invalid { key, reason, .. }) => {
            assert_eq!(key, "solver.dt");
            assert!(reason.contains(&format!("{limit:.3e}")), "{reason}");
            assert!(reason.contains("implicit"), "{reason}");
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    let p = plan(&j2_strain_scene("implicit", eta_v));
    p.check_runnable().expect("implicit runs");
    let v = &samples(&p)[0];
    // Elastic at t = 0.01 (strain 1e-4 below the yield strain 3.75e-4).
    assert_eq!(v[1][var(&p, "eps_p_xy")], 0.0);
    for row in &v[2..] {
        let q = row[var(&p, "q")];
        assert!((q - 1e8).abs() < 1e-6 * 1e8, "q = {q}");
        // The plastic strain is the strain minus the elastic part.
        let exy = row[var(&p, "eps_p_xy")];
        let sxy = row[var(&p, "sigma_xy")];
        assert!(exy > 0.0 && sxy > 0.0);
    }
    let last = &v[3];
    let want = 0.01 - last[var(&p, "sigma_xy")] / (2.0 * g);
    assert!((last[var(&p, "eps_p_xy")] - want).abs() < 1e-12, "{last:?}");
}

/// Variance per sigma^2 / 2 at time t (s).
type VarFactor<'a> = Box<dyn Fn(f64) -> f64 + 'a>;

fn onset_scene(noise: &str) -> String {
    // Pure shear ramp to q = 1.6 sigma_y over 1 s, then held: yield at t = 0.625 s.
    let s_end = 1.6e8 / 3f64.sqrt();
    format!(
        r#"
[yield]
kind = "von_mises"
sigma_y = 1.0e8
[viscosity]
law = "perzyna"
eta_v = 2.0
[loading]
control = "stress"
kind = "ramp"
from = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
to = [0.0, 0.0, 0.0, 0.0, 0.0, {s_end:e}]
rise = 1.0
[noise]
structure = "deviatoric"
{noise}
[solver]
method = "euler"
dt = 0.01
[ensemble]
paths = 4000
seed = 21
[output]
t_end = 2.0
times = [0.0, 0.5, 1.0, 2.0]
variables = ["eps_p_xy", "eps_p_xx", "lambda"]
"#
    )
}

/// Yield onset under noise. Under stress control f(t) is the same for all
/// paths, so each gating has an exact Euler-Maruyama variance:
/// always sigma^2 t / 2, yielding sigma^2 h #(t_n >= t_y) / 2, rate
/// sigma^2 h sum lambda(t_n) / lambda_ref / 2, stress_rate
/// sigma^2 (|tau'|/rate_ref)^(2m) rise / 2 (1/2: deviatoric xy variance).
/// With yielding gating nothing moves before t_y and all paths yield at the
/// first step end after t_y = 0.625 s.
#[test]
fn yield_onset_under_noise_for_each_gating() {
    let sigma = 0.02;
    let h = 0.01;
    let lam = |t: f64| ((1.6 * t.min(1.0) - 1.0) * 1e8).max(0.0) / (1e8 * 2.0);
    let left_sum = |f: &dyn Fn(f64) -> f64, t_end: f64| {
        (0..(t_end / h).round() as usize)
            .map(|n| f(n as f64 * h) * h)
            .sum::<f64>()
    };
    let rate_ref = 1.0e8;
    let tau_rate = 1.6e8 / 3f64.sqrt() * 2f64.sqrt(); // |d tau/dt| (Pa/s), Frobenius
    let cases: Vec<(&str, VarFactor<'_>)> = vec![
        ("sigma = 0.02\ngating = \"always\"", Box::new(|t| t)),
        (
            "sigma = 0.02\ngating = \"yielding\"",
            Box::new(move |t| left_sum(&|s| if lam(s) > 0.0 || s >= 0.625 { 1.0 } else { 0.0 }, t)),
        ),
        (
            "sigma = 0.02\ngating = \"rate\"\nlambda_ref = 0.1",
            Box::new(move |t| left_sum(&|s| lam(s) / 0.1, t)),
        ),
        (
            "sigma = 0.02\nstrength = \"stress_rate\"\nrate_ref = 1.0e8\nm = 0.5",
            Box::new(move |t| t.min(1.0) * tau_rate / rate_ref),
        ),
    ];
    for (noise, var_factor) in cases {
        let p = plan(&onset_scene(noise));
        let ixy = var(&p, "eps_p_xy");
        let mut vals = vec![vec![0.0; p.paths as usize]; p.times.len()];
        let mut onsets = Vec::new();
        for path in 0..p.paths {
            let mut first = None;
            simulate_path(
                &p,
                path,
                &mut |k, vi, x| {
                    if vi == ixy {
                        vals[k][path as usize] = x;
                    }
                },
                &mut |e, t| {
                    assert_eq!(e, EVENT_YIELD);
                    first = Some(t);
                },
            )
            .unwrap();
            onsets.push(first.expect("every path yields"));
        }
        for t in &onsets {
            assert!((t - 0.63).abs() < 1e-12, "{noise}: yield at {t}");
        }
        let n = p.paths as f64;
        for (k, &t) in p.times.iter().enumerate().skip(1) {
            let (m, v) = mean_var(&vals[k]);
            let v_want = sigma * sigma * 0.5 * var_factor(t);
            // Drift: lambda N_xy with N_xy = sqrt(3)/2, summed at left points.
            let m_want = left_sum(&lam, t) * 3f64.sqrt() / 2.0;
            let se_m = (v_want / n).sqrt();
            assert!(
                (m - m_want).abs() <= 5.0 * se_m + 1e-12,
                "{noise} t={t}: mean {m} vs {m_want}"
            );
            if v_want == 0.0 {
                assert!(v == 0.0, "{noise} t={t}: var {v}");
                assert!(
                    vals[k].iter().all(|&x| x == 0.0),
                    "{noise}: flow before yield"
                );
            } else {
                let se = v_want * (2.0 / (n - 1.0)).sqrt();
                assert!(
                    (v - v_want).abs() < 5.0 * se,
                    "{noise} t={t}: var {v} vs {v_want}"
                );
            }
        }
    }
}

/// Sanity of the tensor helpers used above on a state with s = 0.
#[test]
fn deviator_of_isotropic_state_is_zero() {
    let t: Sym = 7.0 * identity();
    assert_eq!(deviator(&t), Sym::zeros());
    assert_eq!(von_mises(&t), 0.0);
    assert_eq!(trace(&t), 21.0);
}

/// The drift cache of the Euler step changes nothing: with and without it,
/// states agree bitwise over a hold-ramp-hold path with hardening and noise.
#[test]
fn drift_cache_is_bitwise_neutral() {
    use stochpore_core::flow::solver::DriftCache;
    for hardening in ["0.0", "1.0e7"] {
        let body = format!(
            r#"
[yield]
kind = "von_mises"
sigma_y = 1.0e8
H = {hardening}
[viscosity]
law = "perzyna"
eta_v = 2.0
[loading]
control = "stress"
kind = "path"
times = [0.0, 0.5, 1.0]
values = [[0.0, 0.0, 0.0, 0.0, 0.0, 8.0e7], [0.0, 0.0, 0.0, 0.0, 0.0, 8.0e7], [0.0, 0.0, 0.0, 0.0, 0.0, 9.0e7]]
[noise]
structure = "isotropic"
sigma = 0.01
[solver]
method = "euler"
dt = 0.01
[output]
t_end = 2.0
"#
        );
        let p = plan(&body);
        let m = &p.model;
        let (mut a, mut b) = (m.initial(), m.initial());
        let mut cache = DriftCache::default();
        let mut rng = 1u64;
        for i in 0..200 {
            let mut z = [0.0; 6];
            for x in z.iter_mut() {
                rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1);
                *x = (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            }
            let t = i as f64 * 0.01;
            m.step_euler(&mut a, t, 0.01, 0.1, &z);
            m.step_euler_with(&mut b, t, 0.01, 0.1, &z, &mut cache);
            assert_eq!(a, b, "step {i}");
        }
        assert!(a.kappa > 0.0);
    }
}
