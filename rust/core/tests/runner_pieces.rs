//! The runner's pieces on a pore scene: ranges merged in order, resumed and
//! extended checkpointed runs, and a target that stops at the same batch,
//! each bitwise equal to one local run.

use std::time::Duration;
use stochpore_core::ensemble::accum::{ChunkAcc, Kind, decode, encode};
use stochpore_core::ensemble::checkpoint::{self, Options, fingerprint, load, peek};
use stochpore_core::ensemble::{Control, Tables, merge_chunks, pilot_setup, run, run_range};
use stochpore_core::scene::schema::TargetSem;
use stochpore_core::{Overrides, Plan, Scene};

fn plan(paths: u64, chunk: u64, target: Option<TargetSem>) -> Plan {
    let mut s = Scene::load("iso-bench").unwrap();
    s.output.t_end = 3e-10;
    s.output.times = stochpore_core::scene::Times::Count(4);
    s.output.sample_paths = 3;
    s.output.histogram_bins = 8;
    s.ensemble.target_sem = target;
    let o = Overrides {
        paths: Some(paths),
        seed: Some(7),
        chunk: Some(chunk),
    };
    Plan::new(&s, &o).unwrap()
}

fn same(a: &Tables, b: &Tables) {
    // Debug formatting prints every f64 exactly (shortest round trip) and
    // tells NaN apart, so equal strings mean bitwise-equal tables.
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

#[test]
fn ranges_merged_in_order_equal_a_local_run() {
    let p = plan(460, 128, None);
    let c = Control::default();
    let local = run(&p, 2, &c).unwrap();
    let setup = pilot_setup(&p, &c).unwrap();
    let fp = fingerprint(&p);
    let bytes = encode(Kind::Setup, fp, &setup);
    let (fp2, setup): (u64, stochpore_core::ensemble::accum::CellSetup) =
        decode(&bytes, Kind::Setup, "setup").unwrap();
    assert_eq!(fp2, fp);
    // Uneven, leaf-aligned ranges, each through its binary form.
    let mut chunks = Vec::new();
    for (first, count) in [(0, 64), (64, 192), (256, 204)] {
        let acc = run_range(&p, &setup, first, count, 1, &c).unwrap();
        let b = encode(Kind::Chunk, fp, &acc);
        chunks.push(decode::<ChunkAcc>(&b, Kind::Chunk, "chunk").unwrap().1);
    }
    same(
        &merge_chunks(&p, setup.clone(), chunks).unwrap().tables,
        &local,
    );
    // Out of order, misaligned or of the wrong kind: typed errors.
    let a = run_range(&p, &setup, 64, 64, 1, &c).unwrap();
    assert!(merge_chunks(&p, setup.clone(), [a]).is_err());
    assert!(run_range(&p, &setup, 32, 64, 1, &c).is_err());
    assert!(decode::<ChunkAcc>(&bytes, Kind::Chunk, "chunk").is_err());
    assert!(decode::<ChunkAcc>(&bytes[..10], Kind::Setup, "chunk").is_err());
    // Accumulators of another layout (one more histogram bin) do not merge.
    let mut other = plan(460, 128, None);
    other.scene.output.histogram_bins = 9;
    let whole = run_range(&p, &setup, 0, 460, 2, &c).unwrap();
    let e = merge_chunks(&other, setup.clone(), [whole]).err().unwrap();
    assert!(e.to_string().contains("histogram"), "{e}");
}

#[test]
fn resumed_and_extended_runs_equal_one_run() {
    let dir = std::env::temp_dir().join(format!("stochpore-ck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.ck");
    let c = Control::default();
    let opts = |resume| Options {
        path: file.clone(),
        every: Duration::ZERO,
        resume,
    };
    // 300 paths (a partial last leaf), then 700 with another chunk and thread count.
    let first = checkpoint::run(&plan(300, 64, None), 1, &c, Some(&opts(false))).unwrap();
    same(&first.tables, &run(&plan(300, 64, None), 2, &c).unwrap());
    assert_eq!(peek(&file).unwrap().1, 300);
    let more = checkpoint::run(&plan(700, 192, None), 2, &c, Some(&opts(true))).unwrap();
    same(&more.tables, &run(&plan(700, 64, None), 1, &c).unwrap());
    // A checkpoint of another scene, or with more paths than asked, is refused.
    let mut other = plan(700, 64, None);
    other.scene.ensemble.seed = 8;
    assert!(load(&file, &other).is_err());
    assert!(checkpoint::run(&plan(600, 64, None), 1, &c, Some(&opts(true))).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn target_stops_at_the_same_batch_whatever_the_threads() {
    let t = TargetSem {
        relative: Some(2e-3),
        absolute: None,
        variables: vec![stochpore_core::scene::Var::A],
        times: vec![3e-10],
        batch: 128,
    };
    let c = Control::default();
    let go = |chunk, threads| {
        stochpore_core::ensemble::run_plan(
            &plan(5000, chunk, Some(t.clone())),
            threads,
            &c,
            Default::default(),
        )
        .unwrap()
    };
    let a = go(64, 1);
    let b = go(320, 2);
    assert_eq!(a.stop, b.stop);
    same(&a.tables, &b.tables);
    assert_eq!(a.stop.target_met, Some(true));
    assert!(
        a.stop.paths < 5000 && a.stop.paths % 128 == 0,
        "{}",
        a.stop.paths
    );
    // It is the first batch that meets the target: one batch less does not.
    let fewer = run(&plan(a.stop.paths - 128, 64, None), 2, &c).unwrap();
    let sem = match fewer.moments.column("sem") {
        Some(stochpore_core::ensemble::ColumnData::F64(v)) => v[v.len() - 3],
        _ => unreachable!(),
    };
    let mean = match fewer.moments.column("mean") {
        Some(stochpore_core::ensemble::ColumnData::F64(v)) => v[v.len() - 3],
        _ => unreachable!(),
    };
    assert!(sem > 2e-3 * mean.abs(), "{sem} {mean}");
}
