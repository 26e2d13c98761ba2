//! Flow paths in SIMD lanes (`flow::lanes`) against the scalar step: every
//! path of a lane run, each kept whole in the paths table, equals the same
//! path simulated alone (`simulate_path`), bitwise, and the moments, events
//! and work tables of the two runs are bitwise equal. The cases cover every
//! branch the lane step has: the three controls, both yield surfaces and
//! potentials, the three noise structures and gates, both strengths,
//! Perzyna m = 1 and m != 1, hardening, no noise, the stream and the tree,
//! Richardson halves, and a group cut short (paths not a multiple of the
//! lane width).

use crate::common;
use crate::flow_util;
use common::assert_tables_bitwise;
use stochpore_core::brownian::BrownianKind;
use stochpore_core::ensemble::{ColumnData, Control, Tables};
use stochpore_core::flow::lanes::eligible;
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::flow::sampler::{finish, run};

/// 13 paths: a group cut short at either lane width (8 + 5 on AVX2, 4 + 4 +
/// 4 + 1 in the baseline copy).
const PATHS: u64 = 13;

fn case(body: &str) -> FlowPlan {
    let mut p = flow_util::plan(&format!("{body}\n[ensemble]\npaths = {PATHS}\nseed = 11\n"));
    p.scene.output.sample_paths = PATHS;
    p
}

fn output(vars: &str, windows: &str) -> String {
    format!("[output]\nt_end = 2.0\ntimes = 5\nvariables = [{vars}]\nwork_windows = [{windows}]\n")
}

const STRESS_VARS: &str = r#""eps_p_xy", "eps_p_xx", "eps_p_zz", "eps_p_v", "eps_p_eq", "kappa", "q", "p", "f", "lambda", "W_p", "angle", "steps""#;
const STRAIN_VARS: &str = r#""eps_p_xy", "eps_p_zz", "eps_xy", "sigma_xy", "sigma_xx", "eps_v", "eps_p_v", "kappa", "q", "f", "W_p", "angle""#;

fn cases() -> Vec<(&'static str, FlowPlan)> {
    let j2_creep = format!(
        "{}{}{}",
        flow_util::von_mises_perzyna(0.0),
        flow_util::SHEAR_CREEP,
        output(STRESS_VARS, "0.5, 1.0")
    );
    // A stress ramp from below yield (the yield event mid-run), hardening,
    // Perzyna m = 2 and the normal-plane structure gated by yielding.
    let ramp = format!(
        r#"
[yield]
kind = "von_mises"
sigma_y = 1.0e8
H = 2.0e9
[viscosity]
law = "perzyna"
eta_v = 10.0
m = 2.0
f_ref = 1.0e8
[loading]
control = "stress"
kind = "ramp"
from = [1.0e7, 0.0, -2.0e7, 0.0, 3.0e6, 2.0e7]
to = [2.0e7, 0.0, -4.0e7, 0.0, 6.0e6, 8.0e7]
rise = 1.5
[noise]
structure = "normal_plane"
gating = "yielding"
sigma = 0.05
[solver]
method = "euler"
dt = 0.0078125
brownian = "tree"
{}"#,
        output(STRESS_VARS, "0.5")
    );
    // Strain control on Drucker-Prager, non-associated, isotropic noise whose
    // strength follows the loading rate, gated by the plastic rate.
    let strain = format!(
        r#"
[elasticity]
E = 5.0e7
nu = 0.25
[yield]
kind = "drucker_prager"
friction_angle = 30.0
cohesion = 2.0e4
cone = "outer"
[flow]
potential = "drucker_prager"
dilatancy_angle = 10.0
[viscosity]
law = "perzyna"
eta_v = 5.0
m = 1.0
f_ref = 1.0e4
[loading]
control = "strain"
kind = "cyclic"
from = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
to = [-1.0e-3, 2.0e-4, 3.0e-4, 1.0e-4, 0.0, 2.0e-3]
period = 1.0
[noise]
structure = "isotropic"
gating = "rate"
strength = "stress_rate"
sigma = 1.0e-3
rate_ref = 1.0e5
m = 0.5
lambda_ref = 1.0e-2
[solver]
method = "euler"
dt = 0.002
{}"#,
        output(STRAIN_VARS, "")
    );
    // dp-triaxial's material and control on explicit steps.
    let triaxial = format!(
        r#"
[elasticity]
E = 5.0e7
nu = 0.25
[yield]
kind = "drucker_prager"
friction_angle = 35.0
cohesion = 0.0
cone = "outer"
[flow]
potential = "drucker_prager"
dilatancy_angle = 10.0
[viscosity]
law = "perzyna"
eta_v = 640.0
m = 1.0
f_ref = 1.0e4
[loading]
control = "triaxial"
confining = 1.0e5
axial_rate = 1.0e-2
[noise]
structure = "deviatoric"
gating = "rate"
lambda_ref = 1.0e-4
sigma = 2.0e-3
[solver]
method = "euler"
dt = 0.01
{}"#,
        output(
            r#""eps_zz", "eps_v", "eps_p_v", "q", "p", "sigma_zz", "sigma_xx", "f""#,
            ""
        )
    );
    // Associated Drucker-Prager without noise: one deterministic path.
    let quiet = strain.replace(
        "potential = \"drucker_prager\"\ndilatancy_angle = 10.0",
        "potential = \"associated\"",
    );
    let quiet = quiet[..quiet.find("[noise]").expect("noise")].to_string()
        + &quiet[quiet.find("[solver]").expect("solver")..];
    let mut richardson = case(&ramp);
    richardson.substeps = 2;
    let mut stream_ramp = case(&ramp);
    stream_ramp.brownian = BrownianKind::Stream;
    vec![
        ("j2-creep", case(&j2_creep)),
        ("ramp on the tree", case(&ramp)),
        ("ramp on the stream", stream_ramp),
        ("ramp, Richardson halves", richardson),
        ("strain control", case(&strain)),
        ("triaxial", case(&triaxial)),
        ("associated, no noise", case(&quiet)),
    ]
}

fn tables(p: &FlowPlan) -> Tables {
    let (mut t, work) = finish(p, run(p, 1, &Control::default()).expect("run"));
    t.work = work;
    t
}

#[test]
fn every_path_in_lanes_equals_the_path_alone() {
    for (name, lanes) in cases() {
        assert!(eligible(&lanes), "{name}: the case runs in lanes");
        let mut scalar = lanes.clone();
        scalar.lanes = false;
        assert!(!eligible(&scalar));
        let (a, b) = (tables(&lanes), tables(&scalar));
        assert_tables_bitwise(&a.moments, &b.moments, &format!("{name} moments"));
        assert_tables_bitwise(&a.events, &b.events, &format!("{name} events"));
        assert_tables_bitwise(&a.work, &b.work, &format!("{name} work"));
        // The paths table holds every path: compare each value with the path
        // simulated alone.
        let alone = flow_util::samples(&lanes);
        let col = |n: &str| a.paths.column(n).cloned();
        let (Some(ColumnData::U64(ids)), Some(ColumnData::F64(ts)), Some(ColumnData::F64(xs))) =
            (col("path"), col("t"), col("value"))
        else {
            panic!("{name}: paths table columns");
        };
        let Some(ColumnData::Str(vars)) = col("variable") else {
            panic!("{name}: variable column");
        };
        assert!(
            !name.contains("no noise") || lanes.paths == 1,
            "{name}: one path"
        );
        let recorded = alone
            .iter()
            .flatten()
            .flatten()
            .filter(|x| !x.is_nan())
            .count();
        assert_eq!(ids.len(), recorded, "{name}: paths rows");
        assert!(recorded > 0, "{name}: values");
        for i in 0..ids.len() {
            let k = lanes.times.iter().position(|&t| t == ts[i]).expect("t");
            let v = flow_util::var(&lanes, &vars[i]);
            let x = alone[ids[i] as usize][k][v];
            assert_eq!(
                xs[i].to_bits(),
                x.to_bits(),
                "{name}: path {} {} at t = {}: {:e} in lanes, {x:e} alone",
                ids[i],
                vars[i],
                ts[i],
                xs[i]
            );
        }
        // The yield event came in every case but the elastic start of the ramp.
        assert!(a.events.rows() > 0, "{name}: events");
    }
}

#[test]
fn implicit_and_adaptive_plans_keep_the_scalar_step() {
    let p = flow_util::plan(&format!(
        "{}[loading]\ncontrol = \"stress\"\nkind = \"constant\"\n\
         value = [0.0, 0.0, 0.0, 0.0, 0.0, 7.0e7]\n[solver]\nmethod = \"implicit\"\n\
         dt = 0.1\n{}",
        flow_util::von_mises_perzyna(0.0),
        output("\"kappa\"", "")
    ));
    assert!(!eligible(&p));
    assert!(p.reasons().iter().any(|r| r.starts_with("lanes: none")));
    let mut q = p.clone();
    q.method = stochpore_core::flow::solver::FlowMethod::Euler;
    assert!(eligible(&q));
    assert!(q.reasons().iter().any(|r| r.starts_with("lanes: 4 paths")));
    q.adaptive = Some(stochpore_core::solvers::adaptive::Tolerance {
        rtol: 1e-3,
        atol: 1e-6,
        tau: 0.1,
        max_level: 8,
        locate_level: 8,
    });
    assert!(!eligible(&q));
}
