//! Golden tables: the five built-in scenes at fixed paths and seed, held
//! bitwise to the tables in `tests/golden/`, which were written by the engine
//! before the one-model-interface redesign (commit 8b4751c). A refactor must
//! leave every bit of moments, events, work and profiles where it was; a
//! documented bug fix that changes bits rewrites the files in the same commit
//! (`STOCHPORE_WRITE_GOLDEN=1 cargo test -p stochpore-core --test integration golden::`).
//!
//! Rewritten since: j2-creep and dp-triaxial, when the flow rule moved onto
//! the engine's one Brownian source (its six Wiener components from
//! `PathBrownian`, component c keyed by `component_seed(seed, c)`, instead of
//! six normals per step from one stream): the same law, other draws. Then
//! all five, when the sequential stream's words moved from ChaCha8 to
//! PCG64-DXSM keyed by ChaCha8 (`brownian::PathNoise`, issue 14's generator
//! cost): the same law, other draws; no model or solver code changed. Then
//! all five again, when the words moved from PCG64-DXSM to xoshiro256++
//! keyed by ChaCha8, so that a lane group steps its paths' streams in SIMD
//! (`brownian::StreamLanes`): the same law, other draws. Then iso-bench and
//! hmx-step (the isothermal lanes), when the pore's a/b came from a Newton
//! refinement of a / b_prev instead of a cube root from scratch (issue 14's
//! item 2; `lanes::Real::inv_cbrt_near`, within 3 ulps of libm as before):
//! the same values to rounding, other last bits.

use std::fmt::Write as _;
use std::path::PathBuf;
use stochpore_core::Overrides;
use stochpore_core::ensemble::{self, ColumnData, Control, Table};
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::flow::sampler;
use stochpore_core::scene::AnyScene;

const SEED: u64 = 5;

/// The scene, its paths: enough for every statistic to be exercised, few
/// enough for a debug build.
const SCENES: &[(&str, u64)] = &[
    ("iso-bench", 256),
    ("hmx-step", 128),
    ("hmx-hotspot", 16),
    ("j2-creep", 256),
    ("dp-triaxial", 128),
];

/// One line per column: table, name, then the values (f64 as IEEE bits in
/// hex, so NaN payloads and signed zeros count).
fn dump(out: &mut String, table: &str, t: &Table) {
    for c in &t.columns {
        let _ = write!(out, "{table}\t{}", c.name);
        match &c.data {
            ColumnData::F64(v) => v.iter().for_each(|x| {
                let _ = write!(out, "\t{:016x}", x.to_bits());
            }),
            ColumnData::U64(v) => v.iter().for_each(|x| {
                let _ = write!(out, "\t{x}");
            }),
            ColumnData::Str(v) => v.iter().for_each(|x| {
                let _ = write!(out, "\t{x}");
            }),
        }
        out.push('\n');
    }
}

fn tables_of(name: &str, paths: u64) -> String {
    let ov = Overrides {
        paths: Some(paths),
        seed: Some(SEED),
        chunk: None,
    };
    let control = Control::default();
    let mut out = String::new();
    match AnyScene::load(name).expect("built-in scene") {
        AnyScene::Pore(scene) => {
            let plan = stochpore_core::Plan::new(&scene, &ov).expect("plan");
            let t = ensemble::run(&plan, 2, &control).expect("run");
            dump(&mut out, "moments", &t.moments);
            dump(&mut out, "events", &t.events);
            dump(&mut out, "profiles", &t.profiles);
        }
        AnyScene::Flow(scene) => {
            let plan = FlowPlan::new(&scene, &ov).expect("plan");
            let t = sampler::run(&plan, 2, &control).expect("run");
            let (t, work) = sampler::finish(&plan, t);
            dump(&mut out, "moments", &t.moments);
            dump(&mut out, "events", &t.events);
            dump(&mut out, "work", &work);
        }
    }
    out
}

fn golden_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.tsv"))
}

#[test]
fn builtin_scenes_match_their_golden_tables() {
    let write = std::env::var_os("STOCHPORE_WRITE_GOLDEN").is_some();
    let mut failures = Vec::new();
    for &(name, paths) in SCENES {
        let got = tables_of(name, paths);
        let path = golden_path(name);
        if write {
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, &got).unwrap();
            continue;
        }
        let want =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        if got != want {
            let line = got
                .lines()
                .zip(want.lines())
                .find(|(g, w)| g != w)
                .map(|(g, _)| g.split('\t').take(2).collect::<Vec<_>>().join("."))
                .unwrap_or_else(|| "line count".into());
            failures.push(format!("{name}: first difference in {line}"));
        }
    }
    assert!(failures.is_empty(), "golden tables differ: {failures:?}");
}
