//! The thermal variants against their oracles: convergence in the number of
//! shells, the energy balance, the eta = 0 closed-form temperature, and a
//! pore below the yield threshold that never moves.

use crate::common;

use common::*;
use stochpore_core::scene::plan::Variant;
use stochpore_core::scene::{Discretization, Inertia, LoadingKind, NoiseKind, Times, Var};
use stochpore_core::{Plan, Scene};

/// hmx-hotspot without noise, shortened: HMX-draft, 10 um, 1 GPa step.
fn hot(shells: u32, dt: f64, t_end: f64) -> Scene {
    let mut s = builtin("hmx-hotspot");
    s.noise.kind = NoiseKind::None;
    s.noise.sigma0 = None;
    s.noise.spatial = None;
    s.physics.shells = shells.into();
    s.physics.discretization = Discretization::Cells;
    s.solver.adaptive = false;
    s.solver.dt = dt;
    s.output.t_end = t_end;
    s.output.times = Times::Count(5);
    s.output.profiles = false;
    s.output.sample_paths = 0;
    s.output.variables = vec![Var::A, Var::TSurface, Var::Heat, Var::Kinetic, Var::Work];
    s
}

fn last(t: &stochpore_core::ensemble::Tables, var: &str) -> f64 {
    *series(&t.moments, "mean", var).last().unwrap()
}

#[test]
fn a_and_surface_temperature_converge_in_the_shell_count() {
    // Before collapse (t = 8 ns, a ~ 0.8 a0), at a dt whose time error is far
    // below the spatial one. Differences of successive doublings shrink
    // at the quadrature's order.
    let ns = [12u32, 24, 48, 96];
    let (mut a, mut ts) = (Vec::new(), Vec::new());
    for &n in &ns {
        let t = run(&plan(&hot(n, 4e-12, 8e-9), None, None, None), 1);
        a.push(last(&t, "a"));
        ts.push(last(&t, "T_surface"));
    }
    let order = |x: &[f64]| {
        let d: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        (d[d.len() - 2] / d[d.len() - 1]).log2()
    };
    let (pa, pt) = (order(&a), order(&ts));
    eprintln!("a: {a:?} order {pa:.3}; T_surface: {ts:?} order {pt:.3}");
    assert!((1.6..=2.6).contains(&pa), "order in a: {pa}");
    assert!((1.6..=2.6).contains(&pt), "order in T_surface: {pt}");
    // and the finest pair agrees closely
    assert!((a[3] - a[2]).abs() < 5e-4 * a[3]);
    assert!((ts[3] - ts[2]).abs() < 2e-3 * (ts[3] - 300.0));
}

#[test]
fn energy_balance_holds_to_1e_6_at_fine_dt() {
    // A pore that collapses part way and arrests (P just above the static
    // threshold of the heated shell): work by P = kinetic + heat throughout.
    let mut s = hot(24, 4e-12, 2e-8);
    s.loading.p = Some(3.0e8);
    s.output.variables.push(Var::Balance);
    let t = run(&plan(&s, None, None, None), 1);
    let (work, bal) = (
        series(&t.moments, "mean", "work"),
        series(&t.moments, "mean", "balance"),
    );
    let w = work.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    assert!(w > 0.0);
    let worst = bal.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    assert!(
        worst <= 1e-6 * w,
        "balance residual {worst:e} J of work {w:e} J"
    );
    // the heat is most of it: the motion stops (arrest), kinetic -> 0
    let heat = last(&t, "heat");
    assert!(heat > 0.5 * w, "heat {heat:e} vs work {w:e}");
    // the events table: no collapse
    assert_events_finite(&t, "arresting pore");
}

/// Largest |T_shells - T_closed| / (T_closed - T0) over heated profile rows,
/// and a's relative difference, at `shells` shells.
fn closed_form_gap(shells: u32) -> (f64, f64, usize) {
    let mut s = hot(shells, 1e-12, 6e-9);
    s.material = stochpore_core::scene::Material {
        name: Some("Al-6061".into()),
        ..Default::default()
    };
    s.loading.p = Some(2.0e9);
    s.output.profiles = true;
    s.output.times = Times::Count(4);
    common::closed_form_gap(&s)
}

#[test]
fn rate_independent_shells_follow_the_closed_form() {
    // eta = 0 (Al-6061 has no viscosity data): a shell obeys
    // T = Tm - (Tm - T0) (r/R)^k, k = 2 Y1 / (rho Cv Tm). The scene's plan is
    // the closed form; the same physics through the shell ODEs reproduces it
    // up to the cell average (the ODE heats a cell by its mean rate, the
    // closed form is at the centre): second order in the shell width.
    let (e32, da32, n32) = closed_form_gap(32);
    let (e64, da64, _) = closed_form_gap(64);
    eprintln!(
        "closed-form gap: 32 shells {e32:.3e} (a {da32:.2e}), 64 shells {e64:.3e} (a {da64:.2e})"
    );
    assert!(n32 > 20, "the test must see heated shells ({n32})");
    assert!(e32 < 2e-2 && e64 < 5e-3, "{e32:e} {e64:e}");
    assert!(e32 / e64 > 3.0, "not second order: {e32:e} -> {e64:e}");
    assert!(da32 < 1e-4 && da64 < da32, "{da32:e} {da64:e}");
}

#[test]
fn below_the_threshold_nothing_moves_or_heats() {
    // The yield threshold of the cold shell is (2/3) Y(T0) ln(alpha0/(alpha0-1))
    // = 1.78e8 Pa for HMX-draft at alpha0 = 1.3.
    let mut s = hot(16, 2e-12, 4e-9);
    s.loading.p = Some(1.7e8);
    s.output.variables = vec![Var::A, Var::V, Var::TSurface, Var::TMax, Var::Heat];
    let t = run(&plan(&s, None, None, None), 1);
    for (var, x) in [
        ("a", 1e-5),
        ("v", 0.0),
        ("T_surface", 300.0),
        ("T_max", 300.0),
        ("heat", 0.0),
    ] {
        for y in series(&t.moments, "mean", var) {
            assert_eq!(y, x, "{var}");
        }
    }
}

#[test]
fn plan_picks_the_cheapest_variant() {
    let iso = builtin("iso-bench");
    let v = |s: &Scene| Plan::new(s, &Default::default()).unwrap().variant;
    assert_eq!(v(&iso), Variant::IsothermalStochastic);
    let mut det = iso.clone();
    det.noise.kind = NoiseKind::None;
    det.noise.sigma0 = None;
    det.noise.spatial = None;
    assert_eq!(v(&det), Variant::IsothermalDeterministic);
    let mut energy = iso.clone();
    energy.output.variables.push(Var::Heat);
    assert_eq!(v(&energy), Variant::IsothermalEnergy);
    assert_eq!(v(&hot(16, 2e-12, 1e-9)), Variant::ThermalShells);
    let mut neg = hot(16, 2e-12, 1e-9);
    neg.material = stochpore_core::scene::Material {
        name: Some("Al-6061".into()),
        ..Default::default()
    };
    assert_eq!(v(&neg), Variant::ThermalClosedForm);
    // a tension phase can reverse the motion: no closed form
    neg.loading.kind = LoadingKind::Table;
    neg.loading.p = None;
    neg.loading.times = Some(vec![0.0, 5e-10, 1e-9]);
    neg.loading.values = Some(vec![2e9, 2e9, -1e8]);
    assert_eq!(v(&neg), Variant::ThermalShells);
    let mut qs = det.clone();
    qs.physics.inertia = Inertia::No;
    assert_eq!(v(&qs), Variant::QuasiStatic);
    // auto: a very viscous small pore is quasi-static, iso-bench is not
    let mut auto = det.clone();
    auto.physics.inertia = Inertia::Auto;
    assert_eq!(v(&auto), Variant::IsothermalDeterministic);
    auto.material.eta = Some(1e4);
    auto.geometry.a0 = 1e-7;
    let p = Plan::new(&auto, &Default::default()).unwrap();
    assert_eq!(p.variant, Variant::QuasiStatic, "{:?}", p.reasons);
    assert!(
        p.reasons[0].contains("inertia is negligible"),
        "{:?}",
        p.reasons
    );
}

#[test]
fn method_auto_picks_by_variant_noise_and_stiffness() {
    use stochpore_core::scene::Method;
    let pick = |s: &Scene| {
        let p = Plan::new(s, &Default::default()).unwrap();
        assert!(
            p.reasons
                .iter()
                .any(|r| r.contains("solver.method = \"auto\"")),
            "{:?}",
            p.reasons
        );
        p.method
    };
    let mut iso = builtin("iso-bench");
    iso.solver.method = Method::Auto;
    assert_eq!(pick(&iso), Method::Platen15);
    let mut det = iso.clone();
    det.noise.kind = NoiseKind::None;
    det.noise.sigma0 = None;
    det.noise.spatial = None;
    assert_eq!(pick(&det), Method::Heun);
    // cold HMX at a dt 10x its explicit limit: stiff
    let mut cold = builtin("hmx-step");
    cold.solver.method = Method::Auto;
    cold.solver.dt = 1e-12;
    assert_eq!(pick(&cold), Method::Implicit);
    let mut th = hot(16, 2e-12, 1e-9);
    th.solver.method = Method::Auto;
    assert_eq!(pick(&th), Method::Heun);
    let mut qs = iso.clone();
    qs.physics.inertia = Inertia::No;
    qs.material.y = Some(0.0);
    assert_eq!(pick(&qs), Method::Euler);
    // and it runs
    let t = run(&plan(&iso, Some(64), None, None), 1);
    assert!(f64s(&t.moments, "mean").iter().all(|x| x.is_finite()));
}
