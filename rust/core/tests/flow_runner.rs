//! The flow model on the generic ensemble runner: bitwise reproducibility
//! across threads and chunks, and the work table against its oracles.

use crate::flow_util;

use flow_util::phi;
use stochpore_core::Overrides;
use stochpore_core::ensemble::{ColumnData, Control, Table};
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::flow::sampler::{finish, run};
use stochpore_core::scene::AnyScene;

fn j2_creep(paths: u64, chunk: u64) -> FlowPlan {
    let AnyScene::Flow(scene) = AnyScene::load("j2-creep").expect("built-in") else {
        panic!("j2-creep is a flow scene")
    };
    FlowPlan::new(
        &scene,
        &Overrides {
            paths: Some(paths),
            seed: None,
            chunk: Some(chunk),
        },
    )
    .expect("plan")
}

fn f64s<'a>(t: &'a Table, name: &str) -> &'a [f64] {
    match t.column(name) {
        Some(ColumnData::F64(v)) => v,
        _ => panic!("no f64 column {name}"),
    }
}

/// Bitwise equality of two tables (NaN == NaN of the same bits).
fn same(a: &Table, b: &Table) -> bool {
    a.columns.len() == b.columns.len()
        && a.columns.iter().zip(&b.columns).all(|(x, y)| {
            x.name == y.name
                && match (&x.data, &y.data) {
                    (ColumnData::F64(u), ColumnData::F64(v)) => {
                        u.len() == v.len()
                            && u.iter().zip(v).all(|(p, q)| p.to_bits() == q.to_bits())
                    }
                    (u, v) => u == v,
                }
        })
}

#[test]
fn tables_are_identical_for_any_threads_and_chunk() {
    let a = run(&j2_creep(320, 64), 1, &Control::default()).expect("run");
    let b = run(&j2_creep(320, 256), 2, &Control::default()).expect("run");
    let (ta, wa) = finish(&j2_creep(320, 64), a);
    let (tb, wb) = finish(&j2_creep(320, 256), b);
    for (x, y) in [
        (&ta.moments, &tb.moments),
        (&ta.events, &tb.events),
        (&ta.histograms, &tb.histograms),
        (&wa, &wb),
    ] {
        assert!(same(x, y), "tables differ");
        assert!(x.rows() > 0);
    }
    assert!(wa.rows() > 0);
    // The yield event: every path starts above yield (t = 0).
    assert!(ta.events.rows() > 0);
}

/// j2-creep: lambda = 0.02 1/s, sigma = 0.02 s^-1/2, q = 1.2e8 Pa.
#[test]
fn work_table_matches_the_oracles() {
    let plan = j2_creep(6000, 256);
    let (_, work) = finish(&plan, run(&plan, 2, &Control::default()).expect("run"));
    let (lam, sigma, q) = (0.02, 0.02, 1.2e8);
    let slope = 3.0 * lam / (sigma * sigma * q);
    let (w, t) = (f64s(&work, "window"), f64s(&work, "t"));
    let (p, psem) = (f64s(&work, "p_neg"), f64s(&work, "p_neg_sem"));
    let (s, ssem) = (f64s(&work, "ft_slope"), f64s(&work, "ft_slope_sem"));
    let (g, gsem) = (
        f64s(&work, "ft_slope_gauss"),
        f64s(&work, "ft_slope_gauss_sem"),
    );
    assert!(work.rows() >= 30);
    for i in 0..work.rows() {
        assert!(t[i] >= w[i]);
        let want = phi(-(lam / sigma) * (1.5 * w[i]).sqrt());
        assert!(
            (p[i] - want).abs() < 5.0 * psem[i],
            "row {i}: {} vs {want}",
            p[i]
        );
        assert!(
            (s[i] - slope).abs() < 5.0 * ssem[i],
            "row {i}: slope {} vs {slope} ({})",
            s[i],
            ssem[i]
        );
        assert!(
            (g[i] - slope).abs() < 5.0 * gsem[i],
            "row {i}: gauss {} vs {slope}",
            g[i]
        );
        // The histogram fit is a real estimate: its SE is a fraction of the slope.
        assert!(ssem[i] < 0.3 * slope);
    }
}
