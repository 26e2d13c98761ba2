//! Weak Richardson extrapolation: the coarse run follows the fine run's
//! Brownian paths (stream pairs), and the extrapolated moments are closer to
//! a fine reference than either run.

use crate::common;

use common::*;
use stochpore_core::scene::{BrownianKind, Method, Scene, Times, Var};

fn scene(method: Method, dt: f64) -> Scene {
    let mut s = builtin("iso-bench");
    s.solver.method = method;
    s.solver.dt = dt;
    s.output.t_end = 1e-9;
    s.output.times = Times::Count(2);
    s.output.variables = vec![Var::A];
    s
}

fn finals(s: &Scene, paths: u64, substeps: u32) -> Vec<f64> {
    let mut s = s.clone();
    s.output.sample_paths = paths;
    let mut pl = plan(&s, Some(paths), Some(3), None);
    pl.substeps = substeps;
    let t = run(&pl, 2);
    let (ids, ts, vals) = (
        u64s(&t.paths, "path"),
        f64s(&t.paths, "t"),
        f64s(&t.paths, "value"),
    );
    let mut out = vec![f64::NAN; paths as usize];
    for i in 0..ids.len() {
        if ts[i] == s.output.t_end {
            out[ids[i] as usize] = vals[i];
        }
    }
    out
}

#[test]
fn coarse_steps_follow_the_fine_paths() {
    // With two normals per step, a run at dt is on the same paths as one at
    // dt/2: per path they differ by the O(dt) discretization error only,
    // far below the ensemble spread (~3e-7 m) an unpaired run would leave.
    for method in [Method::Heun, Method::Platen15] {
        let paths = 256;
        let fine = finals(&scene(method, 4e-12), paths, 1);
        let coarse = finals(&scene(method, 8e-12), paths, 2);
        let unpaired = finals(&scene(method, 8e-12), paths, 1);
        let gap =
            |x: &[f64]| fine.iter().zip(x).map(|(a, b)| (a - b).abs()).sum::<f64>() / paths as f64;
        let (paired, other) = (gap(&coarse), gap(&unpaired));
        eprintln!("{method:?}: paired {paired:e} m, unpaired {other:e} m");
        assert!(paired < other / 20.0, "{method:?}: {paired} vs {other}");
    }
}

#[test]
fn extrapolation_beats_both_runs() {
    // iso-bench at 1 ns: the weak error of heun is first order (dry friction
    // under noise), so 2 m(h/2) - m(h) cancels its leading term. Reference:
    // heun at h/64 on the same tree paths, which pair with every level.
    let paths = 4096;
    let moments = |s: &Scene| {
        let t = run(&plan(s, Some(paths), Some(3), None), 2);
        let m = series(&t.moments, "mean", "a");
        let sd = series(&t.moments, "std", "a");
        (m[1], sd[1])
    };
    let tree = |mut s: Scene| {
        s.solver.brownian = BrownianKind::Tree;
        s
    };
    let (m_ref, s_ref) = moments(&tree(scene(Method::Heun, 1.6e-11 / 64.0)));
    let (m_f, s_f) = moments(&tree(scene(Method::Heun, 8e-12)));
    let (m_c, s_c) = moments(&tree(scene(Method::Heun, 1.6e-11)));
    let mut r = tree(scene(Method::Heun, 1.6e-11));
    r.solver.richardson = true;
    let pl = plan(&r, Some(paths), Some(3), None);
    assert_eq!(pl.orders().1, 2.0, "friction: heun weak 1, plus 1");
    let (m_r, s_r) = moments(&r);
    assert_eq!(m_r.to_bits(), (2.0 * m_f - m_c).to_bits());
    assert_eq!(
        s_r.to_bits(),
        (2.0 * s_f * s_f - s_c * s_c).sqrt().to_bits()
    );
    let (e_f, e_r) = ((m_f - m_ref).abs(), (m_r - m_ref).abs());
    eprintln!(
        "mean rel errors: fine {:e}, extrapolated {:e}; std {:e} {:e}",
        e_f / m_ref,
        e_r / m_ref,
        (s_f - s_ref).abs() / s_ref,
        (s_r - s_ref).abs() / s_ref
    );
    assert!(e_r < e_f / 2.0, "{e_r} vs {e_f}");
    assert!((s_r - s_ref).abs() < (s_f - s_ref).abs());
}

#[test]
fn richardson_refuses_what_takes_one_run() {
    let mut s = scene(Method::Heun, 1e-12);
    s.solver.richardson = true;
    s.solver.adaptive = true;
    let e = stochpore_core::Plan::new(&s, &Default::default()).unwrap_err();
    assert!(e.to_string().contains("solver.richardson"), "{e}");
}
