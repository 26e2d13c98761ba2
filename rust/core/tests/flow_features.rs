//! Runner features on flow scenes, through the same `Job` interface as pore
//! scenes: checkpoint + resume, ranges merged in order (what Dask runs),
//! `target_sem`, and the step modes (tree paths, adaptive steps, Richardson
//! pairs). Each equals one uninterrupted run bitwise.

use std::time::Duration;
use stochpore_core::Overrides;
use stochpore_core::brownian::BrownianKind;
use stochpore_core::ensemble::accum::{ChunkAcc, Kind, decode, encode};
use stochpore_core::ensemble::checkpoint::{self, Options};
use stochpore_core::ensemble::{
    Control, Drive, Tables, merge_chunks, pilot_setup, run_plan, run_range,
};
use stochpore_core::flow::plan::FlowPlan;
use stochpore_core::flow::sampler;
use stochpore_core::flow::scene::FlowScene;
use stochpore_core::scene::{AnyScene, TargetSem, Times};

/// j2-creep over 2 s (5 outputs, 200 steps a path), with its work windows.
fn scene() -> FlowScene {
    let AnyScene::Flow(mut s) = AnyScene::load("j2-creep").expect("built-in") else {
        panic!("j2-creep is a flow scene")
    };
    s.output.t_end = 2.0;
    s.output.times = Times::Count(5);
    s.output.sample_paths = 2;
    s.output.histogram_bins = 6;
    s
}

fn plan_of(s: &FlowScene, paths: u64, chunk: u64) -> FlowPlan {
    let o = Overrides {
        paths: Some(paths),
        seed: Some(11),
        chunk: Some(chunk),
    };
    FlowPlan::new(s, &o).expect("plan")
}

fn plan(paths: u64, chunk: u64) -> FlowPlan {
    plan_of(&scene(), paths, chunk)
}

/// Debug prints every f64 as its shortest round trip and tells NaN apart:
/// equal strings are bitwise-equal tables.
fn same(a: &Tables, b: &Tables) {
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

fn one_run(p: &FlowPlan, threads: usize) -> Tables {
    run_plan(p, threads, &Control::default(), Drive::default())
        .expect("run")
        .tables
}

#[test]
fn the_job_runner_gives_the_flow_runner_s_tables() {
    // The generic runner adds only the finish step the flow path did by hand.
    let p = plan(192, 64);
    let t = sampler::run(&p, 2, &Control::default()).expect("run");
    let (mut want, work) = sampler::finish(&p, t);
    assert!(work.rows() > 0, "j2-creep has work windows");
    want.work = work;
    same(&one_run(&p, 1), &want);
}

#[test]
fn checkpoint_after_n_paths_resumed_to_2n_equals_one_2n_run() {
    let dir = std::env::temp_dir().join(format!("stochpore-flow-ck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("flow.ck");
    let opts = |resume| Options {
        path: file.clone(),
        every: Duration::ZERO,
        resume,
    };
    let c = Control::default();
    let first = checkpoint::run(&plan(192, 64), 1, &c, Some(&opts(false))).unwrap();
    assert_eq!(first.stop.paths, 192);
    assert_eq!(checkpoint::peek(&file).unwrap().1, 192);
    // Resumed with another chunk and thread count.
    let more = checkpoint::run(&plan(384, 128), 2, &c, Some(&opts(true))).unwrap();
    assert_eq!(more.stop.paths, 384);
    same(&more.tables, &one_run(&plan(384, 64), 1));
    // The 192-path tables are not the 384-path ones (the resume added paths).
    assert_ne!(format!("{:?}", first.tables), format!("{:?}", more.tables));
    // Another scene (seed), or fewer paths than the checkpoint holds: refused.
    let mut other = scene();
    other.yield_.sigma_y = Some(1.01e8);
    let e = checkpoint::load(&file, &plan_of(&other, 384, 64))
        .err()
        .expect("another scene is refused");
    assert!(e.to_string().contains("another scene"), "{e}");
    assert!(checkpoint::run(&plan(320, 64), 1, &c, Some(&opts(true))).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn two_ranges_merged_in_order_equal_one_run() {
    let p = plan(256, 64);
    let c = Control::default();
    let setup = pilot_setup(&p, &c).unwrap();
    let fp = checkpoint::fingerprint(&p);
    // Each half through its binary form, as a Dask worker sends it.
    let halves: Vec<ChunkAcc> = [(0, 128), (128, 128)]
        .into_iter()
        .map(|(first, count)| {
            let acc = run_range(&p, &setup, first, count, 1, &c).unwrap();
            let bytes = encode(Kind::Chunk, fp, &acc);
            let (fp2, acc) = decode::<ChunkAcc>(&bytes, Kind::Chunk, "chunk").unwrap();
            assert_eq!(fp2, fp);
            acc
        })
        .collect();
    let merged = merge_chunks(&p, setup.clone(), halves).unwrap();
    same(&merged.tables, &one_run(&p, 2));
    // Out of order: refused.
    let second = run_range(&p, &setup, 128, 128, 1, &c).unwrap();
    assert!(merge_chunks(&p, setup, [second]).is_err());
}

fn with_target(relative: f64, batch: u64) -> FlowScene {
    let mut s = scene();
    s.ensemble.target_sem = Some(TargetSem {
        relative: Some(relative),
        absolute: None,
        variables: vec!["eps_p_xy".to_string()],
        times: vec![2.0],
        batch,
    });
    s
}

#[test]
fn target_sem_stops_a_flow_run_at_the_first_batch_that_meets_it() {
    let cap = 4096;
    let s = with_target(0.02, 128);
    let go = |chunk, threads| {
        run_plan(
            &plan_of(&s, cap, chunk),
            threads,
            &Control::default(),
            Drive::default(),
        )
        .unwrap()
    };
    let a = go(64, 1);
    let b = go(320, 2);
    assert_eq!(a.stop, b.stop);
    same(&a.tables, &b.tables);
    assert_eq!(a.stop.target_met, Some(true));
    let n = a.stop.paths;
    assert!(n > 128 && n < cap && n % 128 == 0, "{n}");
    // The report names the checked cell, and its sem is within the limit.
    assert_eq!(a.stop.target.rows(), 1);
    let col = |name: &str| match a.stop.target.column(name) {
        Some(stochpore_core::ensemble::ColumnData::F64(v)) => v[0],
        _ => panic!("no column {name}"),
    };
    assert!(
        col("sem") <= col("limit"),
        "{} {}",
        col("sem"),
        col("limit")
    );
    // One batch fewer does not meet it.
    let fewer = one_run(&plan(n - 128, 64), 2);
    let cell = |t: &Tables, name: &str| {
        let vars = match t.moments.column("variable") {
            Some(stochpore_core::ensemble::ColumnData::Str(v)) => v.clone(),
            _ => panic!("no variable column"),
        };
        let row = vars.iter().rposition(|v| v == "eps_p_xy").unwrap();
        match t.moments.column(name) {
            Some(stochpore_core::ensemble::ColumnData::F64(v)) => v[row],
            _ => panic!("no column {name}"),
        }
    };
    let (sem, mean) = (cell(&fewer, "sem"), cell(&fewer, "mean"));
    assert!(sem > 0.02 * mean.abs(), "{sem} {mean}");
}

#[test]
fn a_flow_target_is_checked_like_a_pore_one() {
    let text = |extra: &str| {
        format!(
            "{}\n[ensemble.target_sem]\n{extra}\n",
            AnyScene::load("j2-creep").unwrap().to_toml()
        )
    };
    let err = |extra: &str| {
        AnyScene::from_toml(&text(extra), "s.toml")
            .and_then(|s| match s {
                AnyScene::Flow(f) => FlowPlan::new(&f, &Overrides::default()).map(|_| ()),
                AnyScene::Pore(_) => panic!("a flow scene"),
            })
            .unwrap_err()
            .to_string()
    };
    let ok = AnyScene::from_toml(&text("relative = 0.01\nvariables = [\"q\"]"), "s.toml");
    assert!(ok.is_ok(), "{:?}", ok.err());
    assert!(
        err("relative = 0.01\nvariables = [\"a\"]").contains("is not an output variable"),
        "{}",
        err("relative = 0.01\nvariables = [\"a\"]")
    );
    assert!(err("relative = 0.01\nbatch = 100").contains("multiple of 64"));
    assert!(err("relative = 0.01\ntimes = [0.3]").contains("is not an output time"));
    assert!(err("").contains("needs relative"));
}

/// j2-creep with the step-control keys of `mode`: tree paths, adaptive
/// steps (on the stream's bridges or the tree), Richardson pairs. Hardening
/// makes the drift change, so the adaptive runs refine steps.
fn stepped(mode: &str) -> FlowScene {
    let mut s = scene();
    s.yield_.h = Some(1e9);
    let v = &mut s.solver;
    match mode {
        "tree" => v.brownian = BrownianKind::Tree,
        "adaptive" => {
            v.adaptive = true;
            v.dt_max = Some(0.1);
        }
        "adaptive-tree" => {
            v.adaptive = true;
            v.brownian = BrownianKind::Tree;
            v.rtol = Some(1e-4);
        }
        "richardson" => v.richardson = true,
        "richardson-tree" => {
            v.richardson = true;
            v.brownian = BrownianKind::Tree;
        }
        _ => panic!("mode {mode}"),
    }
    s.output.variables.push("steps".to_string());
    s
}

#[test]
fn the_step_modes_are_bitwise_reproducible_across_threads_and_chunks() {
    for mode in [
        "tree",
        "adaptive",
        "adaptive-tree",
        "richardson",
        "richardson-tree",
    ] {
        let s = stepped(mode);
        let a = one_run(&plan_of(&s, 256, 64), 1);
        let b = one_run(&plan_of(&s, 256, 192), 2);
        same(&a, &b);
        // Each mode is its own run: not the plain stream's tables.
        assert_ne!(
            format!("{:?}", a.moments),
            format!("{:?}", one_run(&plan(256, 64), 1).moments),
            "{mode}"
        );
    }
}

#[test]
fn adaptive_ranges_and_resumes_equal_one_run_and_richardson_refuses_checkpoints() {
    let p = plan_of(&stepped("adaptive"), 256, 64);
    let c = Control::default();
    let setup = pilot_setup(&p, &c).unwrap();
    let halves: Vec<ChunkAcc> = [(0, 128), (128, 128)]
        .into_iter()
        .map(|(first, count)| run_range(&p, &setup, first, count, 1, &c).unwrap())
        .collect();
    let merged = merge_chunks(&p, setup, halves).unwrap();
    same(&merged.tables, &one_run(&p, 2));
    // The adaptive counts are recorded: more steps than the 20 base steps.
    let m = &merged.tables.moments;
    let row = match m.column("variable") {
        Some(stochpore_core::ensemble::ColumnData::Str(v)) => {
            v.iter().rposition(|n| n == "steps").expect("steps")
        }
        _ => panic!("no variable column"),
    };
    let steps = match m.column("mean") {
        Some(stochpore_core::ensemble::ColumnData::F64(v)) => v[row],
        _ => panic!("no mean column"),
    };
    assert!(steps > 20.0, "{steps}");
    let dir = std::env::temp_dir().join(format!("stochpore-flow-rich-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Checkpoint at 128 paths, resume to 256 on two threads.
    let ck = |resume| Options {
        path: dir.join("a.ck"),
        every: Duration::ZERO,
        resume,
    };
    let s = stepped("adaptive");
    checkpoint::run(&plan_of(&s, 128, 64), 1, &c, Some(&ck(false))).unwrap();
    let more = checkpoint::run(&plan_of(&s, 256, 128), 2, &c, Some(&ck(true))).unwrap();
    same(&more.tables, &one_run(&p, 1));
    // A Richardson plan makes two runs: no checkpoint, with the key named.
    let r = plan_of(&stepped("richardson"), 128, 64);
    let opts = Options {
        path: dir.join("r.ck"),
        every: Duration::ZERO,
        resume: false,
    };
    let e = checkpoint::run(&r, 1, &c, Some(&opts))
        .err()
        .expect("refused")
        .to_string();
    assert!(e.starts_with("solver.richardson = true"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
