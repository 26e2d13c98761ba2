//! Helpers of the flow tests: scenes from TOML pieces, per-path samples,
//! means with standard errors, the weighted order fit, and the normal CDF.
#![allow(dead_code)]

use stochpore_core::Overrides;
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::flow::sampler::simulate_path;
use stochpore_core::flow::scene::FlowScene;

/// Von Mises yield at 100 MPa with hardening modulus `h` (Pa) and Perzyna
/// overstress creep (eta_v 10 s, m = 1, f_ref 100 MPa): the sections
/// `[yield]` and `[viscosity]` of the J2 creep tests.
pub fn von_mises_perzyna(h: f64) -> String {
    format!(
        "[yield]\nkind = \"von_mises\"\nsigma_y = 1.0e8\nH = {h:e}\n\
         [viscosity]\nlaw = \"perzyna\"\neta_v = 10.0\nm = 1.0\nf_ref = 1.0e8\n"
    )
}

/// A constant shear stress of q = 120 MPa (sigma_xy = 69.3 MPa) with
/// deviatoric noise of strength 0.02 at all times, Euler at dt 0.01 s: the
/// `[loading]`, `[noise]` and `[solver]` of j2-creep.
pub const SHEAR_CREEP: &str = r#"
[loading]
control = "stress"
kind = "constant"
value = [0.0, 0.0, 0.0, 0.0, 0.0, 6.928203230275509e7]
[noise]
structure = "deviatoric"
gating = "always"
sigma = 0.02
[solver]
method = "euler"
dt = 0.01
"#;

/// A flow scene from its sections (TOML text after `model = "flow"`).
pub fn plan(body: &str) -> FlowPlan {
    let text = format!("model = \"flow\"\n{body}");
    let scene = FlowScene::from_toml(&text, "test").unwrap_or_else(|e| panic!("{e}\n{text}"));
    FlowPlan::new(&scene, &Overrides::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// values[path][k][var] (NaN where a cell is not recorded).
pub fn samples(p: &FlowPlan) -> Vec<Vec<Vec<f64>>> {
    (0..p.paths)
        .map(|path| {
            let mut v = vec![vec![f64::NAN; p.vars.len()]; p.times.len()];
            simulate_path(p, path, &mut |k, vi, x| v[k][vi] = x, &mut |_, _| {})
                .unwrap_or_else(|e| panic!("{e}"));
            v
        })
        .collect()
}

pub fn var(p: &FlowPlan, name: &str) -> usize {
    p.var_names
        .iter()
        .position(|n| n == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
}

/// (mean, sample variance) of a column.
pub fn mean_var(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|y| (y - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, v)
}

/// Sample covariance of two columns.
pub fn cov(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    x.iter()
        .zip(y)
        .map(|(a, b)| (a - mx) * (b - my))
        .sum::<f64>()
        / (n - 1.0)
}

/// (mean, standard error of the mean) of a sample.
pub fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|y| (y - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (v / n).sqrt())
}

/// Weighted least-squares slope of ln|e| on ln h and its standard error.
pub fn fit(h: &[f64], e: &[(f64, f64)]) -> (f64, f64) {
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
    (order, birge / sxx.sqrt())
}

/// The standard normal CDF, through erfc (fractional error < 1.2e-7).
pub fn phi(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

fn erfc(x: f64) -> f64 {
    // Numerical Recipes' Chebyshev fit (fractional error < 1.2e-7):
    // erfc z = t exp(-z^2 + P(t)), t = 1 / (1 + z/2), P's coefficients from
    // the constant up. A flat Horner loop, not the nested expression, which
    // took rustfmt over 10 s.
    const P: [f64; 10] = [
        -1.26551223,
        1.00002368,
        0.37409196,
        0.09678418,
        -0.18628806,
        0.27886807,
        -1.13520398,
        1.48851587,
        -0.82215223,
        0.17087277,
    ];
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let p = P.iter().rev().fold(0.0, |acc, &c| acc * t + c);
    let r = t * (-z * z + p).exp();
    if x >= 0.0 { r } else { 2.0 - r }
}
