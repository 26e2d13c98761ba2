//! Analytic oracles of the flow model (MODEL.md section 2), each on paths
//! simulated by the engine's own path function with fixed seeds; statistical
//! tolerances are 5 Monte Carlo standard errors derived here.

use crate::flow_util;

use flow_util::{cov, mean_var, phi, plan, samples, var};
use stochpore_core::flow::noise::FlowNoise;
use stochpore_core::flow::tensor::{COMPONENTS, Sym, VOIGT, ddot, deviator, from_voigt, von_mises};
use stochpore_core::flow::work::{ft_slope_gaussian, ft_slope_histogram};

const SIGMA_Y: f64 = 1.0e8; // Pa
const ETA_V: f64 = 10.0; // s
const SHEAR: f64 = 6.928203230275509e7; // Pa: q = 1.2e8 Pa
const MEAN_STRESS: f64 = -5.0e7; // Pa

fn stress() -> Sym {
    from_voigt([MEAN_STRESS, MEAN_STRESS, MEAN_STRESS, 0.0, 0.0, SHEAR])
}

fn constant_stress_scene(structure: &str, potential: &str, dt: f64, sigma: f64) -> String {
    format!(
        r#"
[yield]
kind = "von_mises"
sigma_y = {SIGMA_Y:e}
[flow]
{potential}
[viscosity]
law = "perzyna"
eta_v = {ETA_V}
f_ref = {SIGMA_Y:e}
[loading]
control = "stress"
kind = "constant"
value = [{MEAN_STRESS:e}, {MEAN_STRESS:e}, {MEAN_STRESS:e}, 0.0, 0.0, {SHEAR:e}]
[noise]
structure = "{structure}"
sigma = {sigma}
[solver]
method = "euler"
dt = {dt}
[ensemble]
paths = 4000
seed = 11
[output]
t_end = 2.0
times = 3
variables = ["eps_p_xx", "eps_p_yy", "eps_p_zz", "eps_p_yz", "eps_p_xz", "eps_p_xy"]
"#
    )
}

/// Under constant stress above yield without hardening eps_p is Gaussian
/// with mean lambda n t and covariance sigma^2 C t, C the structure's
/// covariance; Euler-Maruyama is exact in distribution for any dt.
#[test]
fn constant_stress_gaussian_for_each_structure_and_dt() {
    let cases = [
        ("isotropic", "potential = \"associated\""),
        ("deviatoric", "potential = \"associated\""),
        ("normal_plane", "potential = \"associated\""),
        // A flow direction with a volumetric part: normal_plane then has a
        // different covariance from the deviatoric one.
        ("normal_plane", "potential = \"drucker_prager\"\nbeta = 0.3"),
    ];
    let sigma = 0.02;
    for (structure, pot) in cases {
        for dt in [1.0, 0.05] {
            let p = plan(&constant_stress_scene(structure, pot, dt, sigma));
            let m = &p.model;
            let tau = stress();
            let lam = m.lambda(&tau, 0.0);
            assert!((lam - 0.02).abs() < 1e-15, "lambda {lam}");
            let normal = m.normal(&tau);
            let noise: FlowNoise = m.noise.expect("noise");
            let c = noise.covariance(&normal);
            let xs = samples(&p);
            let n = xs.len() as f64;
            for k in 1..p.times.len() {
                let t = p.times[k];
                let col = |a: usize| -> Vec<f64> { xs.iter().map(|v| v[k][a]).collect() };
                for a in 0..6 {
                    let (ma, va) = mean_var(&col(a));
                    let want = lam * normal[VOIGT[a]] * t;
                    let se = (sigma * sigma * c[a][a] * t / n).sqrt();
                    assert!(
                        (ma - want).abs() <= 5.0 * se + 1e-12 * want.abs(),
                        "{structure} {pot} dt={dt} t={t} mean eps_p_{}: {ma} vs {want} (se {se})",
                        COMPONENTS[a]
                    );
                    for b in a..6 {
                        let got = if a == b { va } else { cov(&col(a), &col(b)) };
                        let want = sigma * sigma * c[a][b] * t;
                        let s2 = sigma * sigma * t;
                        let se = s2 * ((c[a][a] * c[b][b] + c[a][b] * c[a][b]) / (n - 1.0)).sqrt();
                        assert!(
                            (got - want).abs() <= 5.0 * se + 1e-12 * s2,
                            "{structure} {pot} dt={dt} t={t} cov({}, {}): {got} vs {want} (se {se})",
                            COMPONENTS[a],
                            COMPONENTS[b]
                        );
                    }
                }
            }
        }
    }
}

/// The deviatoric structure keeps the plastic strain trace free, the
/// normal-plane one has no component along dg/dtau: checked path by path.
#[test]
fn structures_constrain_every_path() {
    let p = plan(&constant_stress_scene(
        "deviatoric",
        "potential = \"associated\"",
        0.5,
        0.05,
    ));
    for v in samples(&p) {
        let tr = v[2][0] + v[2][1] + v[2][2];
        assert!(tr.abs() < 1e-15, "trace {tr}");
    }
    let p = plan(&constant_stress_scene(
        "normal_plane",
        "potential = \"drucker_prager\"\nbeta = 0.3",
        0.5,
        0.05,
    ));
    let n = p.model.normal(&stress());
    let lam = p.model.lambda(&stress(), 0.0);
    for v in samples(&p) {
        let e = from_voigt([v[2][0], v[2][1], v[2][2], v[2][3], v[2][4], v[2][5]]);
        // Along n the increment is the drift alone: lambda |n|^2 t.
        let along = ddot(&e, &n);
        let want = lam * ddot(&n, &n) * 2.0;
        assert!((along - want).abs() < 1e-12 * want, "{along} vs {want}");
    }
}

fn work_scene(paths: u64) -> String {
    format!(
        r#"
[yield]
kind = "von_mises"
sigma_y = {SIGMA_Y:e}
[viscosity]
law = "perzyna"
eta_v = {ETA_V}
[loading]
control = "stress"
kind = "constant"
value = [{MEAN_STRESS:e}, {MEAN_STRESS:e}, {MEAN_STRESS:e}, 0.0, 0.0, {SHEAR:e}]
[noise]
structure = "deviatoric"
sigma = 0.02
[solver]
method = "euler"
dt = 0.1
[ensemble]
paths = {paths}
seed = 5
[output]
t_end = 2.0
times = 5
variables = ["W_p"]
work_windows = [0.5, 1.0]
"#
    )
}

/// J2 + deviatoric noise: P(W_p over w < 0) = Phi(-(lambda/sigma) sqrt(3 w/2)),
/// mean lambda q w, variance sigma^2 (2/3) q^2 w, and the fluctuation-theorem
/// slope 3 lambda / (sigma^2 q), by both estimators.
#[test]
fn negative_work_probability_and_ft_slope() {
    let p = plan(&work_scene(20_000));
    let (lam, sigma) = (0.02, 0.02);
    let q = von_mises(&stress());
    let slope = 3.0 * lam / (sigma * sigma * q);
    let xs = samples(&p);
    let n = xs.len() as f64;
    for &w in &p.windows {
        let iw = var(&p, &format!("dW_p[{w}]"));
        let ineg = var(&p, &format!("neg_W_p[{w}]"));
        let p_want = phi(-(lam / sigma) * (1.5 * w).sqrt());
        for (k, &t) in p.times.iter().enumerate() {
            if t < w {
                assert!(xs[0][k][iw].is_nan(), "window {w} recorded at t = {t} < w");
                continue;
            }
            let dw: Vec<f64> = xs.iter().map(|v| v[k][iw]).collect();
            let neg = xs.iter().map(|v| v[k][ineg]).sum::<f64>() / n;
            let se = (p_want * (1.0 - p_want) / n).sqrt();
            assert!(
                (neg - p_want).abs() < 5.0 * se,
                "w={w} t={t}: P(W<0) = {neg} vs {p_want} (se {se})"
            );
            let (m, v) = mean_var(&dw);
            let (m_want, v_want) = (lam * q * w, sigma * sigma * 2.0 / 3.0 * q * q * w);
            assert!(
                (m - m_want).abs() < 5.0 * (v_want / n).sqrt(),
                "mean {m} vs {m_want}"
            );
            assert!(
                (v - v_want).abs() < 5.0 * v_want * (2.0 / n).sqrt(),
                "var {v} vs {v_want}"
            );
            let (g, gse) = ft_slope_gaussian(m, v.sqrt(), n as u64);
            assert!(
                (g - slope).abs() < 5.0 * gse,
                "gaussian slope {g} vs {slope} (se {gse})"
            );
            // Histogram estimate on a symmetric range.
            let r = dw.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
            let nb = 40;
            let width = 2.0 * r / nb as f64;
            let lo: Vec<f64> = (0..nb).map(|j| -r + j as f64 * width).collect();
            let hi: Vec<f64> = lo.iter().map(|x| x + width).collect();
            let mut counts = vec![0u64; nb];
            for x in &dw {
                let j = (((x + r) / width) as usize).min(nb - 1);
                counts[j] += 1;
            }
            let ft = ft_slope_histogram(&lo, &hi, &counts);
            assert!(ft.pairs >= 3, "pairs {}", ft.pairs);
            assert!(
                (ft.slope - slope).abs() < 5.0 * ft.sem,
                "w={w} t={t}: histogram slope {} vs {slope} (se {})",
                ft.slope,
                ft.sem
            );
        }
    }
}

fn ou_scene(method: &str) -> String {
    format!(
        r#"
[elasticity]
E = 1.0e8
nu = 0.3
[yield]
kind = "von_mises"
sigma_y = 0.0
[viscosity]
law = "perzyna"
eta_v = 100.0
f_ref = 1.0e6
[loading]
control = "triaxial"
confining = 0.0
axial_rate = 0.01
[noise]
structure = "isotropic"
sigma = 1.0e-5
[solver]
method = "{method}"
dt = 0.01
[ensemble]
paths = 2000
seed = 3
[output]
t_end = 20.0
times = [0.0, 0.5, 1.0, 2.0, 20.0]
variables = ["q", "sigma_xx", "sigma_xy"]
"#
    )
}

/// Triaxial (1D-like) loading with linear Perzyna and q above yield: the
/// deviator u = q obeys du = E (rate - (u - sigma_y)/(f_ref eta_v)) dt + E sigma dW_zz,
/// an Ornstein-Uhlenbeck process with theta = E/(f_ref eta_v): mean
/// u_inf (1 - e^-theta t), variance (E sigma)^2 (1 - e^-2 theta t)/(2 theta).
#[test]
fn strain_controlled_ornstein_uhlenbeck() {
    let (e, sigma, theta, u_inf): (f64, f64, f64, f64) = (1.0e8, 1.0e-5, 1.0, 1.0e6);
    let mut means = Vec::new();
    for method in ["euler", "implicit"] {
        let p = plan(&ou_scene(method));
        let iq = var(&p, "q");
        let xs = samples(&p);
        let n = xs.len() as f64;
        let mut mk = Vec::new();
        for (k, &t) in p.times.iter().enumerate().skip(1) {
            let u: Vec<f64> = xs.iter().map(|v| v[k][iq]).collect();
            let (m, v) = mean_var(&u);
            let v_want = (e * sigma).powi(2) * (1.0 - (-2.0 * theta * t).exp()) / (2.0 * theta);
            // 5 SE plus the scheme's O(theta h / 2) = 0.5 % variance bias.
            let tol = 5.0 * v_want * (2.0 / n).sqrt() + 0.006 * v_want;
            assert!(
                (v - v_want).abs() < tol,
                "{method} t={t}: var {v} vs {v_want}"
            );
            // The mixed control holds exactly: lateral and shear stresses stay 0.
            for x in xs.iter() {
                assert_eq!(x[k][var(&p, "sigma_xx")], 0.0);
                assert_eq!(x[k][var(&p, "sigma_xy")], 0.0);
            }
            mk.push((t, m, (v / n).sqrt()));
        }
        means.push(mk);
    }
    for ((t, me, se_e), (_, mi, se_i)) in means[0].iter().zip(&means[1]) {
        let want = u_inf * (1.0 - (-theta * t).exp());
        if *t >= 20.0 {
            // Stationary: both schemes have the exact fixed point.
            assert!((me - want).abs() < 5.0 * se_e, "euler mean {me} vs {want}");
            assert!(
                (mi - want).abs() < 5.0 * se_i,
                "implicit mean {mi} vs {want}"
            );
        } else {
            // (1 - theta h)^n < e^(-theta t) < (1 + theta h)^-n: the exact mean
            // lies between the implicit and the explicit one.
            assert!(
                mi - 5.0 * se_i < want && want < me + 5.0 * se_e,
                "t={t}: implicit {mi} <= exact {want} <= euler {me}"
            );
            assert!(
                (me - want).abs() < 0.01 * want,
                "t={t}: euler {me} vs {want}"
            );
        }
    }
}

/// The draft's J2 law eps_p' = (1/(2 eta)) <1 - k/sqrt(J2)> s, k = sigma_y/sqrt(3),
/// is Perzyna with m = 1 and f_ref eta_v = 3 eta.
#[test]
fn draft_j2_law_is_perzyna_with_m_one() {
    let eta = 5.0e8; // Pa s
    let body = |visc: &str| {
        format!(
            r#"
[yield]
kind = "von_mises"
sigma_y = {SIGMA_Y:e}
[viscosity]
{visc}
[loading]
control = "stress"
kind = "constant"
value = [0.0, 0.0, 0.0, 0.0, 0.0, {SHEAR:e}]
[solver]
method = "euler"
dt = 0.1
[output]
t_end = 1.0
"#
        )
    };
    let draft = plan(&body(&format!("law = \"j2_draft\"\neta = {eta:e}")));
    let f_ref = 2.0e7;
    let perz = plan(&body(&format!(
        "law = \"perzyna\"\nm = 1.0\nf_ref = {f_ref:e}\neta_v = {}",
        3.0 * eta / f_ref
    )));
    let k = SIGMA_Y / 3f64.sqrt();
    let mut state = 12345u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 3.0e8
    };
    for _ in 0..200 {
        let tau = from_voigt([rnd(), rnd(), rnd(), rnd(), rnd(), rnd()]);
        let s = deviator(&tau);
        let sj2 = (0.5 * ddot(&s, &s)).sqrt();
        let want = (1.0 / (2.0 * eta)) * (1.0 - k / sj2).max(0.0) * s;
        for p in [&draft, &perz] {
            let got = p.model.lambda(&tau, 0.0) * p.model.normal(&tau);
            assert!(
                (got - want).norm() <= 1e-12 * want.norm().max(1e-30),
                "{got} vs {want}"
            );
        }
    }
}

/// Strain control in pure shear with linear Perzyna on a von Mises surface of
/// zero initial strength (f = q >= 0 keeps the stress "above yield" exactly):
/// lambda dq/dtau = 3 s / (2 f_ref eta_v) is linear, so the shear stress is an
/// Ornstein-Uhlenbeck process, d s_xy = 2 G (gamma' - theta s_xy / (2 G)) dt minus
/// 2 G sigma dW_xy, theta = 3 G / (f_ref eta_v): mean 2 G gamma' (1 - e^-theta t) over
/// theta, variance (2 G sigma)^2 (1/2) (1 - e^-2 theta t) / (2 theta), the 1/2 being
/// the deviatoric noise's <dW_xy dW_xy> / dt.
#[test]
fn strain_controlled_ou_in_pure_shear() {
    let (g, sigma, rate): (f64, f64, f64) = (1.0e8 / 2.6, 1.0e-5, 0.01);
    let (f_ref, eta_v): (f64, f64) = (1.0e6, 3.0 * g / 1.0e6);
    let theta = 3.0 * g / (f_ref * eta_v);
    assert!((theta - 1.0).abs() < 1e-12);
    for method in ["euler", "implicit"] {
        let body = format!(
            r#"
[elasticity]
E = 1.0e8
nu = 0.3
[yield]
kind = "von_mises"
sigma_y = 0.0
[viscosity]
law = "perzyna"
eta_v = {eta_v:e}
f_ref = {f_ref:e}
[loading]
control = "strain"
kind = "ramp"
from = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
to = [0.0, 0.0, 0.0, 0.0, 0.0, {}]
rise = 20.0
[noise]
structure = "deviatoric"
sigma = {sigma:e}
[solver]
method = "{method}"
dt = 0.01
[ensemble]
paths = 1000
seed = 4
[output]
t_end = 20.0
times = [0.0, 1.0, 20.0]
variables = ["sigma_xy", "sigma_xx"]
"#,
            rate * 20.0
        );
        let p = plan(&body);
        let xs = samples(&p);
        let n = xs.len() as f64;
        let ixy = var(&p, "sigma_xy");
        for (k, &t) in p.times.iter().enumerate().skip(1) {
            let s: Vec<f64> = xs.iter().map(|v| v[k][ixy]).collect();
            let (m, v) = mean_var(&s);
            let v_want =
                (2.0 * g * sigma).powi(2) * 0.5 * (1.0 - (-2.0 * theta * t).exp()) / (2.0 * theta);
            let tol = 5.0 * v_want * (2.0 / n).sqrt() + 0.006 * v_want;
            assert!(
                (v - v_want).abs() < tol,
                "{method} t={t}: var {v} vs {v_want}"
            );
            let m_want = 2.0 * g * rate * (1.0 - (-theta * t).exp()) / theta;
            // Stationary mean: the schemes' fixed point is exact; at t = 1 the
            // transient differs by O(theta h) = 1 %.
            let tol = if t >= 20.0 {
                5.0 * (v / n).sqrt()
            } else {
                0.01 * m_want
            };
            assert!(
                (m - m_want).abs() < tol,
                "{method} t={t}: mean {m} vs {m_want}"
            );
        }
    }
}

/// A work window that is not a multiple of the output spacing adds its own
/// step knots: noise-free, the work over w = 0.3 s is lambda q w exactly.
#[test]
fn unaligned_work_window_is_exact_without_noise() {
    let body = format!(
        r#"
[yield]
kind = "von_mises"
sigma_y = {SIGMA_Y:e}
[viscosity]
law = "perzyna"
eta_v = {ETA_V}
[loading]
control = "stress"
kind = "constant"
value = [0.0, 0.0, 0.0, 0.0, 0.0, {SHEAR:e}]
[solver]
method = "euler"
dt = 0.07
[output]
t_end = 2.0
times = 5
variables = ["W_p"]
work_windows = [0.3]
"#
    );
    let p = plan(&body);
    assert!(p.knots.iter().any(|&k| (k - 0.2).abs() < 1e-12));
    let xs = samples(&p);
    let iw = var(&p, "dW_p[0.3]");
    let want = 0.02 * 1.2e8 * 0.3;
    for (k, &t) in p.times.iter().enumerate().skip(1) {
        let got = xs[0][k][iw];
        assert!((got - want).abs() < 1e-9 * want, "t={t}: {got} vs {want}");
    }
}
