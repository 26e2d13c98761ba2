//! The dispatched lane kernels (the isothermal pore's, the thermal field's
//! and the flow rule's) give the same tables, bit for bit, whatever
//! instruction set and lane width run them: the best copy this CPU offers
//! (AVX-512 or AVX2 in a portable build, 8 paths per vector), the AVX2 copy
//! on an AVX-512 CPU, and the baseline copy (4 paths per vector). One
//! test: the setting is process-wide.

use crate::common;
use crate::flow_util;
use common::*;
use stochpore_core::ensemble::Control;
use stochpore_core::flow::lanes::eligible;
use stochpore_core::flow::sampler::{finish, run as run_flow};
use stochpore_core::scene::Method;
use stochpore_core::simd;

/// The settings narrower than the best copy: the baseline (4 lanes), and
/// on an AVX-512 CPU the AVX2 copy.
fn narrower() -> Vec<(&'static str, fn())> {
    simd::force_baseline(false);
    let mut out: Vec<(&'static str, fn())> = vec![("baseline x4", || simd::force_baseline(true))];
    if simd::level() == simd::Level::Avx512 {
        out.push(("avx2", simd::force_avx2));
        simd::force_avx2();
        assert_eq!(simd::level(), simd::Level::Avx2);
        simd::force_baseline(false);
    }
    out
}

/// Deviatoric noise on von Mises creep with hardening, 13 paths (a partial
/// lane group at either width), every path kept.
fn flow_scene() -> String {
    format!(
        "{}{}[ensemble]\npaths = 13\nseed = 5\n[output]\nt_end = 2.0\ntimes = 5\n\
         variables = [\"eps_p_xy\", \"eps_p_eq\", \"kappa\", \"q\", \"f\", \"W_p\", \"angle\"]\n\
         sample_paths = 13\n",
        flow_util::von_mises_perzyna(2.0e9),
        flow_util::SHEAR_CREEP
    )
}

#[test]
fn every_level_and_width_gives_the_same_tables() {
    for method in [Method::Euler, Method::Heun, Method::Platen15] {
        let mut scene = builtin("iso-bench");
        scene.output.sample_paths = 3;
        scene.solver.method = method;
        // 200 paths: lane groups of 16 with a partial last one, collapses
        // that pack open paths, and a partial last vector at width 8.
        let p = plan(&scene, Some(200), None, None);
        simd::force_baseline(false);
        let level = simd::level();
        let best = run(&p, 1);
        assert!(*u64s(&best.events, "count").last().unwrap() > 0);
        for (name, force) in narrower() {
            force();
            let t = run(&p, 1);
            let what = format!("{method:?}: {name} against {level:?}");
            assert_tables_bitwise(&best.moments, &t.moments, &what);
            assert_tables_bitwise(&best.events, &t.events, &what);
            assert_tables_bitwise(&best.paths, &t.paths, &what);
        }
        simd::force_baseline(false);
    }
    // The thermal field in lanes: 20 paths (a group of 16 and one of 4)
    // that melt, ignite and collapse, on adaptive steps.
    let mut hot = builtin("hmx-hotspot");
    hot.output.t_end = 1.4e-8;
    hot.output.times = stochpore_core::scene::Times::Count(4);
    let hot = plan(&hot, Some(20), None, None);
    assert!(hot.thermal_lanes());
    simd::force_baseline(false);
    let level = simd::level();
    let best = run(&hot, 1);
    for (name, force) in narrower() {
        force();
        let t = run(&hot, 1);
        let what = format!("hmx-hotspot: {name} against {level:?}");
        assert_tables_bitwise(&best.moments, &t.moments, &what);
        assert_tables_bitwise(&best.events, &t.events, &what);
        assert_tables_bitwise(&best.paths, &t.paths, &what);
        assert_tables_bitwise(&best.profiles, &t.profiles, &what);
    }
    simd::force_baseline(true);
    assert_eq!(simd::width(), 4);
    simd::force_baseline(false);
    let flow = flow_util::plan(&flow_scene());
    assert!(eligible(&flow));
    let tables = || finish(&flow, run_flow(&flow, 1, &Control::default()).expect("run")).0;
    let level = simd::level();
    let best = tables();
    for (name, force) in narrower() {
        force();
        let t = tables();
        let what = format!("flow: {name} against {level:?}");
        assert_tables_bitwise(&best.moments, &t.moments, &what);
        assert_tables_bitwise(&best.events, &t.events, &what);
        assert_tables_bitwise(&best.paths, &t.paths, &what);
        assert!(best.paths.rows() > 0, "{what}: paths kept");
    }
    simd::force_baseline(false);
}
