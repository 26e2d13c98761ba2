//! Helpers shared by the integration tests: scene edits, runs, column access
//! and independent integrations through the public `Scheme::step` API.
#![allow(dead_code)]

use stochpore_core::ensemble::{self, ColumnData, Control, Table, Tables};
use stochpore_core::models::loading::Linear;
use stochpore_core::scene::Var;
use stochpore_core::solvers::{Scheme, State};
use stochpore_core::{Overrides, Plan, Scene};

pub fn builtin(name: &str) -> Scene {
    Scene::load(name).unwrap_or_else(|e| panic!("built-in scene {name}: {e}"))
}

pub fn plan(scene: &Scene, paths: Option<u64>, seed: Option<u64>, chunk: Option<u64>) -> Plan {
    Plan::new(scene, &Overrides { paths, seed, chunk }).unwrap_or_else(|e| panic!("plan: {e}"))
}

pub fn run(plan: &Plan, threads: usize) -> Tables {
    ensemble::run(plan, threads, &Control::default()).unwrap_or_else(|e| panic!("run: {e}"))
}

pub fn f64s<'a>(t: &'a Table, name: &str) -> &'a [f64] {
    match t.column(name) {
        Some(ColumnData::F64(v)) => v,
        other => panic!("column {name}: expected f64, got {other:?}"),
    }
}

pub fn u64s<'a>(t: &'a Table, name: &str) -> &'a [u64] {
    match t.column(name) {
        Some(ColumnData::U64(v)) => v,
        other => panic!("column {name}: expected u64, got {other:?}"),
    }
}

pub fn strs<'a>(t: &'a Table, name: &str) -> &'a [String] {
    match t.column(name) {
        Some(ColumnData::Str(v)) => v,
        other => panic!("column {name}: expected str, got {other:?}"),
    }
}

/// Rows of the moments table for one variable: (t, row index), in time order.
pub fn rows_of(t: &Table, var: &str) -> Vec<usize> {
    strs(t, "variable")
        .iter()
        .enumerate()
        .filter(|(_, v)| **v == var)
        .map(|(i, _)| i)
        .collect()
}

/// A column restricted to one variable, in time order.
pub fn series(t: &Table, col: &str, var: &str) -> Vec<f64> {
    let c = f64s(t, col);
    rows_of(t, var).into_iter().map(|i| c[i]).collect()
}

/// Asserts two tables have the same columns with bitwise-identical values.
pub fn assert_tables_bitwise(a: &Table, b: &Table, what: &str) {
    assert_eq!(a.columns.len(), b.columns.len(), "{what}: column count");
    for (ca, cb) in a.columns.iter().zip(&b.columns) {
        assert_eq!(ca.name, cb.name, "{what}: column names");
        match (&ca.data, &cb.data) {
            (ColumnData::F64(x), ColumnData::F64(y)) => {
                assert_eq!(x.len(), y.len(), "{what}.{}: length", ca.name);
                for (i, (p, q)) in x.iter().zip(y).enumerate() {
                    assert_eq!(
                        p.to_bits(),
                        q.to_bits(),
                        "{what}.{} row {i}: {p:e} vs {q:e}",
                        ca.name
                    );
                }
            }
            (ColumnData::U64(x), ColumnData::U64(y)) => {
                assert_eq!(x, y, "{what}.{}", ca.name)
            }
            (ColumnData::Str(x), ColumnData::Str(y)) => {
                assert_eq!(x, y, "{what}.{}", ca.name)
            }
            _ => panic!("{what}.{}: column types differ", ca.name),
        }
    }
}

/// Integrate one path of a (noise-free unless `dw` says otherwise) model with
/// `steps` equal steps h under a constant load, calling `visit(step, t, state)`
/// after every step (and once for the initial state with step = 0). Stops at the
/// collapse radius. Returns the final state.
pub fn integrate<S: Scheme<M>, M: stochpore_core::models::SecondOrder>(
    model: &M,
    start: State,
    h: f64,
    steps: u64,
    load: Linear,
    mut dw: impl FnMut(u64) -> f64,
    mut visit: impl FnMut(u64, f64, State),
) -> State {
    let mut s = start;
    visit(0, 0.0, s);
    for j in 0..steps {
        let t = j as f64 * h;
        s = S::step(model, s, t, h, dw(j), load);
        visit(j + 1, t + h, s);
        if s.a <= model.collapse_radius() {
            break;
        }
    }
    s
}

/// The state after `steps` noise-free steps under constant pressure p (Pa).
pub fn noise_free_end<S: Scheme<M>, M: stochpore_core::models::SecondOrder>(
    model: &M,
    start: State,
    h: f64,
    steps: u64,
    p: f64,
) -> State {
    integrate::<S, M>(
        model,
        start,
        h,
        steps,
        constant_load(p),
        |_| 0.0,
        |_, _, _| {},
    )
}

pub fn constant_load(p: f64) -> Linear {
    Linear { c0: p, c1: 0.0 }
}

/// Composite Simpson rule of f on [lo, hi] with `n` (even) intervals.
pub fn simpson(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
    assert!(n % 2 == 0);
    let h = (hi - lo) / n as f64;
    let mut s = f(lo) + f(hi);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(lo + i as f64 * h);
    }
    s * h / 3.0
}

/// The mechanical variables, which every variant records.
pub const ALL_VARS: [Var; 6] = [Var::A, Var::V, Var::Alpha, Var::B, Var::Porosity, Var::P];

/// Every f64 of the events table is finite, except hitting-time statistics
/// while fewer than two paths have reached the event (undefined: NaN).
pub fn assert_events_finite(t: &Tables, what: &str) {
    let count = u64s(&t.events, "count");
    for c in &t.events.columns {
        if let ColumnData::F64(xs) = &c.data {
            for (i, x) in xs.iter().enumerate() {
                let undefined = c.name.starts_with("t_hit_") && count[i] < 2;
                assert!(
                    x.is_finite() || (undefined && x.is_nan()),
                    "{what}: events.{} row {i} = {x}",
                    c.name
                );
            }
        }
    }
}

/// For a scene whose plan is the eta = 0 closed form: the same plan through
/// the temperature ODEs, against T = Tm - (Tm - T0)(r/R)^k. Returns the
/// largest |T - T_closed| / (T_closed - T0) over heated profile rows, the
/// relative gap in a at t_end, and how many rows were heated.
pub fn closed_form_gap(s: &Scene) -> (f64, f64, usize) {
    use stochpore_core::ensemble::pore_path::PathModel;
    use stochpore_core::scene::plan::Variant;
    let closed = plan(s, None, None, None);
    assert_eq!(closed.variant, Variant::ThermalClosedForm);
    let Some(PathModel::ClosedForm(th)) = closed.path_model.clone() else {
        panic!("closed form plan without its model")
    };
    let mut stepped = closed.clone();
    stepped.path_model = Some(PathModel::Shells(th.clone()));
    stepped.variant = Variant::ThermalShells;
    let (tc, ts) = (run(&closed, 1), run(&stepped, 1));
    let k = th.mat.closed_form_exponent();
    let p = &ts.profiles;
    let (tm, r, r0) = (f64s(p, "T_mean"), f64s(p, "r_mean"), f64s(p, "R0"));
    let (mut worst, mut heated) = (0.0_f64, 0);
    for i in 0..tm.len() {
        let expect = th.mat.tm - (th.mat.tm - th.t0) * (r[i] / r0[i]).powf(k);
        if expect - th.t0 > 1.0 {
            heated += 1;
            worst = worst.max((tm[i] - expect).abs() / (expect - th.t0));
        }
    }
    let last = |t: &Tables| *series(&t.moments, "mean", "a").last().unwrap();
    let (ac, as_) = (last(&tc), last(&ts));
    (worst, (ac - as_).abs() / ac, heated)
}
