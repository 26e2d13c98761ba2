//! The dispatched lane kernels give the same tables, bit for bit, whatever
//! instruction set and lane width run them: the best copy this CPU offers
//! (AVX2 or AVX-512 in a portable build), and the baseline copy with 4 and
//! with 8 paths per vector. One test: the setting is process-wide.

mod common;
use common::*;
use stochpore_core::scene::Method;
use stochpore_core::simd;

#[test]
fn every_level_and_width_gives_the_same_tables() {
    for method in [Method::Euler, Method::Platen15] {
        let mut scene = builtin("iso-bench");
        scene.output.sample_paths = 3;
        scene.solver.method = method;
        // 200 paths: lane groups of 16 with a partial last one, collapses
        // that pack open paths, and a partial last vector at width 8.
        let p = plan(&scene, Some(200), None, None);
        simd::force_baseline(None);
        let level = simd::level();
        let best = run(&p, 1);
        assert!(*u64s(&best.events, "count").last().unwrap() > 0);
        for width in [4, 8] {
            simd::force_baseline(Some(width));
            assert_eq!(simd::width(), width);
            let t = run(&p, 1);
            let what = format!("{method:?}: baseline x{width} against {level:?}");
            assert_tables_bitwise(&best.moments, &t.moments, &what);
            assert_tables_bitwise(&best.events, &t.events, &what);
            assert_tables_bitwise(&best.paths, &t.paths, &what);
        }
        simd::force_baseline(None);
    }
}
