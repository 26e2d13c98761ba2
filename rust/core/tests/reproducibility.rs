//! Reproducibility: a run's tables are a function of the plan alone (scene,
//! paths, seed), bitwise, whatever the thread count or chunk size; a path's
//! noise depends only on (seed, path index).

use crate::common;
use common::*;
use stochpore_core::brownian::PathNoise;
use stochpore_core::ensemble::Tables;
use stochpore_core::models::SecondOrder;
use stochpore_core::scene::Method;
use stochpore_core::solvers::{Euler, Scheme, State};

/// 1000 paths: not a multiple of the 64-path leaf nor of the default chunk.
const PATHS: u64 = 1000;

fn bench(sample_paths: u64) -> stochpore_core::Scene {
    let mut s = builtin("iso-bench");
    s.output.sample_paths = sample_paths;
    s
}

fn assert_all_bitwise(a: &Tables, b: &Tables, what: &str) {
    assert_tables_bitwise(&a.moments, &b.moments, &format!("{what} moments"));
    assert_tables_bitwise(&a.events, &b.events, &format!("{what} events"));
    assert_tables_bitwise(&a.paths, &b.paths, &format!("{what} paths"));
}

#[test]
fn tables_are_bitwise_identical_across_threads_and_chunks() {
    let scene = bench(3);
    let base_plan = plan(&scene, Some(PATHS), None, Some(64));
    assert_eq!(base_plan.paths, PATHS);
    let base = run(&base_plan, 1);

    // The comparison must cover non-trivial tables: collapses happen, the
    // three sampled paths are all there, and the spread is non-zero.
    let counts = u64s(&base.events, "count");
    assert!(
        *counts.last().unwrap() > 0,
        "no collapse in iso-bench: {counts:?}"
    );
    let times = base_plan.grid.times.len();
    assert_eq!(base.paths.rows(), 3 * times * base_plan.vars.len());
    assert_eq!(base.moments.rows(), times * base_plan.vars.len());
    assert!(series(&base.moments, "std", "a").last().unwrap() > &0.0);

    for threads in [1, 2] {
        for chunk in [64, 128, 320, 1024] {
            if threads == 1 && chunk == 64 {
                continue;
            }
            let p = plan(&scene, Some(PATHS), None, Some(chunk));
            assert_eq!(p.chunk, chunk, "chunk {chunk} is a multiple of the leaf");
            let t = run(&p, threads);
            assert_all_bitwise(&base, &t, &format!("threads {threads} chunk {chunk}"));
        }
    }
}

/// With many output cells the recorder feeds the quantile sketches in
/// batches of fewer paths than a chunk holds (`ensemble::sampler::Pending`):
/// the tables must not depend on where a batch ends.
#[test]
fn sketch_batches_inside_a_chunk_leave_the_tables_alone() {
    let mut scene = bench(0);
    scene.output.times = stochpore_core::sections::times::Times::Count(400);
    let whole = run(&plan(&scene, Some(PATHS), None, Some(1024)), 1);
    let leaves = run(&plan(&scene, Some(PATHS), None, Some(64)), 2);
    assert!(
        whole
            .moments
            .columns
            .iter()
            .any(|c| c.name.starts_with('q')),
        "no quantile column to compare"
    );
    assert_all_bitwise(&whole, &leaves, "400 outputs, chunk 1024 against 64");
}

#[test]
fn a_different_seed_gives_different_tables() {
    // Eight sampled paths: with three, the open radii left after either
    // seed's collapses depend on which paths collapse early.
    let scene = bench(8);
    let one = run(&plan(&scene, Some(PATHS), Some(1), Some(256)), 2);
    let two = run(&plan(&scene, Some(PATHS), Some(2), Some(256)), 2);
    assert_ne!(one.moments, two.moments);
    assert_ne!(one.paths, two.paths);
    // At t = 0 every path is at a0 under either seed; afterwards every mean
    // and every sampled value of a differs.
    let (m1, m2) = (
        series(&one.moments, "mean", "a"),
        series(&two.moments, "mean", "a"),
    );
    assert_eq!(m1[0].to_bits(), m2[0].to_bits());
    for (k, (x, y)) in m1.iter().zip(&m2).enumerate().skip(1) {
        assert_ne!(
            x.to_bits(),
            y.to_bits(),
            "mean a at output {k} equal across seeds"
        );
    }
    let (v1, v2) = (f64s(&one.paths, "value"), f64s(&two.paths, "value"));
    // Radii of open paths (collapsed ones sit at a_min under either seed).
    let a_min = plan(&scene, Some(PATHS), None, None).model.a_min;
    let vars = strs(&one.paths, "variable");
    let ts = f64s(&one.paths, "t");
    let open: Vec<usize> = (0..v1.len())
        .filter(|&i| vars[i] == "a" && ts[i] > 0.0 && v1[i] != a_min && v2[i] != a_min)
        .collect();
    assert!(
        open.len() >= 100,
        "too few open sampled radii: {}",
        open.len()
    );
    for &i in &open {
        assert_ne!(
            v1[i], v2[i],
            "sampled radius at row {i} shared by seeds 1 and 2"
        );
    }
}

/// One path simulated on its own, outside the ensemble, from its own stream.
fn lone_path(p: &stochpore_core::Plan, index: u64) -> Vec<(f64, &'static str, f64)> {
    assert_eq!(p.method, Method::Euler);
    let model = &p.model;
    let mut noise = PathNoise::new(p.seed, index);
    let mut s = State::at(model.a0, 0.0);
    let mut alive = true;
    let mut out = Vec::new();
    let record = |k: usize, s: State, out: &mut Vec<_>| {
        for &var in &p.vars {
            let x = model.observe(s.a, s.v, p.grid.pressure[k], var);
            out.push((p.grid.times[k], var.name(), x));
        }
    };
    assert!(p.grid.record_initial);
    record(0, s, &mut out);
    for seg in &p.grid.segments {
        for j in 0..seg.steps {
            if !alive {
                break;
            }
            let t = seg.t0 + j as f64 * seg.h;
            let dw = noise.increment(seg.sqrt_h);
            let new = Euler::step(model, s, t, seg.h, dw, seg.load);
            if new.a <= model.a_min {
                alive = false;
                s = State::at(model.a_min, 0.0);
            } else {
                s = new;
            }
        }
        if let Some(k) = seg.record {
            record(k, s, &mut out);
        }
    }
    out
}

#[test]
fn a_path_depends_only_on_seed_and_index() {
    // The first 200 paths of a 1000-path run and of a 200-path run coincide,
    // whatever the chunking, and each equals the path simulated alone.
    let scene = bench(200);
    let big_plan = plan(&scene, Some(PATHS), None, Some(320));
    let big = run(&big_plan, 2);
    let small_plan = plan(&scene, Some(200), None, Some(64));
    let small = run(&small_plan, 1);
    assert_eq!(
        big.paths.rows(),
        200 * big_plan.grid.times.len() * big_plan.vars.len()
    );
    assert_tables_bitwise(&big.paths, &small.paths, "sampled paths of 1000 vs 200");

    let ids = u64s(&big.paths, "path");
    let (ts, vars, vals) = (
        f64s(&big.paths, "t"),
        strs(&big.paths, "variable"),
        f64s(&big.paths, "value"),
    );
    // Check paths at leaf edges, plus open and collapsed ones at t_end.
    let t_end = *big_plan.grid.times.last().unwrap();
    let final_a = |index: u64| {
        (0..ids.len())
            .find(|&i| ids[i] == index && ts[i] == t_end && vars[i] == "a")
            .map(|i| vals[i])
            .unwrap()
    };
    let a_min = big_plan.model.a_min;
    let open: Vec<u64> = (0..200).filter(|&i| final_a(i) > a_min).take(3).collect();
    assert!(!open.is_empty(), "no open path among the first 200");
    // Every path of the first leaf: its lane groups pack collapsed paths out
    // of the lanes, moving the open ones to other slots mid-run.
    let mut checked: Vec<u64> = (0..65).chain([137, 199]).collect();
    checked.extend(&open);
    assert!(checked.iter().any(|&i| final_a(i) == a_min));
    for index in checked {
        let lone = lone_path(&big_plan, index);
        let rows: Vec<usize> = (0..ids.len()).filter(|&i| ids[i] == index).collect();
        assert_eq!(rows.len(), lone.len(), "path {index}: row count");
        for (&i, &(t, var, x)) in rows.iter().zip(&lone) {
            assert_eq!(
                (ts[i].to_bits(), vars[i].clone()),
                (t.to_bits(), var.to_string()),
                "path {index}"
            );
            assert_eq!(
                vals[i].to_bits(),
                x.to_bits(),
                "path {index} {var} at t = {t:e}"
            );
        }
    }
}
