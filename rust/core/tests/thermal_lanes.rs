//! Thermal paths in SIMD lanes across paths (`ensemble::thermal_lanes`) are
//! held to the one-path sampler bit for bit: every table (moments,
//! quantiles, events, sampled paths, profiles) of the same plan, over
//! fixed and adaptive steps, Euler and Heun, both Brownian sources, the
//! noise models the lanes cover, and ensembles whose paths melt, ignite
//! and collapse at different steps inside one lane group.

use crate::common;

use common::*;
use stochpore_core::Scene;
use stochpore_core::ensemble::{self, Control, Tables};
use stochpore_core::models::var::Collapsed;
use stochpore_core::scene::{BrownianKind, Discretization, Method, NoiseKind, Spatial, Times};

fn tables_both(scene: &Scene, paths: u64) -> (Tables, Tables) {
    let p = plan(scene, Some(paths), Some(9), None);
    assert!(p.thermal_lanes(), "the plan must run in thermal lanes");
    let control = Control::default();
    let lanes = stochpore_core::ensemble::Job::sampler(&p).unwrap();
    let lanes = ensemble::run_sampler(&*lanes, 2, &control).unwrap();
    let alone = p.path_sampler().expect("a per-path plan");
    let alone = ensemble::run_sampler(&alone, 2, &control).unwrap();
    (lanes, alone)
}

fn assert_same(scene: &Scene, paths: u64, what: &str) -> Tables {
    let (lanes, alone) = tables_both(scene, paths);
    assert_tables_bitwise(&lanes.moments, &alone.moments, &format!("{what} moments"));
    assert_tables_bitwise(&lanes.events, &alone.events, &format!("{what} events"));
    assert_tables_bitwise(&lanes.paths, &alone.paths, &format!("{what} paths"));
    assert_tables_bitwise(
        &lanes.histograms,
        &alone.histograms,
        &format!("{what} hist"),
    );
    lanes
}

/// The number of paths that reached `event` by the last output.
fn reached(t: &Tables, event: &str) -> f64 {
    let names = strs(&t.events, "event");
    let count = f64s(&t.events, "fraction");
    names
        .iter()
        .zip(count)
        .filter(|(n, _)| *n == event)
        .map(|(_, c)| *c)
        .next_back()
        .unwrap_or_else(|| panic!("no {event} rows"))
}

/// hmx-hotspot to `t_end`, with its noise, events, profiles and samples.
fn hotspot(t_end: f64) -> Scene {
    let mut s = builtin("hmx-hotspot");
    s.output.t_end = t_end;
    s.output.times = Times::Count(6);
    s.output.sample_paths = 3;
    s
}

#[test]
fn adaptive_heun_with_every_event_matches_one_path_at_a_time() {
    // 40 paths: groups of 16, 16 and 8; within a group the pores melt,
    // ignite and close at different steps, and the controller refines
    // some lanes' final approach while the others go on in lanes. By 16 ns
    // about three quarters of them have closed (the scene's seed, 11).
    let s = hotspot(1.6e-8);
    let t = assert_same(&s, 40, "adaptive heun");
    let closed = reached(&t, "collapse");
    assert!(
        closed > 0.2 && closed < 1.0,
        "some paths must collapse, not all: {closed}"
    );
    assert!(reached(&t, "melting") >= closed && reached(&t, "ignition") >= closed);
}

#[test]
fn fixed_steps_euler_and_heun_match_one_path_at_a_time() {
    for (method, dt) in [(Method::Heun, 2e-12), (Method::Euler, 1e-12)] {
        let mut s = hotspot(1.4e-8);
        s.solver.method = method;
        s.solver.dt = dt;
        s.solver.adaptive = false;
        s.solver.rtol = None;
        let t = assert_same(&s, 20, &format!("{method:?}"));
        assert!(reached(&t, "collapse") > 0.0, "{method:?}: no collapse");
    }
}

#[test]
fn tree_paths_white_and_fdt_noise_and_dropped_paths_match() {
    let mut tree = hotspot(1.4e-8);
    tree.solver.brownian = BrownianKind::Tree;
    tree.output.collapsed = Collapsed::Drop;
    assert_same(&tree, 18, "tree, drop");

    let mut white = hotspot(1.4e-8);
    white.noise.spatial = Some(Spatial::White);
    white.noise.sigma0 = Some(3e4 * 1e-5_f64.sqrt());
    assert_same(&white, 18, "white");

    let mut fdt = hotspot(1.4e-8);
    fdt.noise.kind = NoiseKind::Fdt;
    fdt.noise.sigma0 = None;
    fdt.noise.spatial = None;
    fdt.noise.theta = Some(1e-7);
    assert_same(&fdt, 18, "fdt");
}

#[test]
fn one_noise_free_path_matches() {
    let mut s = hotspot(2e-8);
    s.noise.kind = NoiseKind::None;
    s.noise.sigma0 = None;
    s.noise.spatial = None;
    s.output.sample_paths = 1;
    assert_same(&s, 1, "noise-free");
}

#[test]
fn the_lanes_cover_the_nodal_field_only() {
    let mut cells = hotspot(2e-9);
    cells.physics.discretization = Discretization::Cells;
    assert!(!plan(&cells, Some(4), None, None).thermal_lanes());
    let mut implicit = hotspot(2e-9);
    implicit.solver.method = Method::Implicit;
    implicit.solver.adaptive = false;
    assert!(!plan(&implicit, Some(4), None, None).thermal_lanes());
    assert!(!plan(&builtin("iso-bench"), Some(4), None, None).thermal_lanes());
}
