//! Multilevel Monte Carlo on the pore and flow models: agreement with a
//! single-level run at the finest step (within 4 combined standard errors),
//! the coupling (the variance of the corrections decays at the strong rate),
//! level 0 is the plain run at dt_0, bitwise tables across threads and
//! chunks, and key-named refusals; rounds farmed out as batches, or
//! stopped after k rounds and resumed from a checkpoint, equal one run bit
//! for bit, and progress counts every path-step.

use crate::common;

use common::{assert_tables_bitwise, f64s, strs, u64s};
use std::sync::atomic::Ordering;
use std::time::Duration;
use stochpore_core::ensemble::mlmc::{self, State};
use stochpore_core::ensemble::{self, Control, Job, Tables, checkpoint};
use stochpore_core::error::Error;
use stochpore_core::scene::AnyScene;
use stochpore_core::scene::any_plan::AnyPlan;
use stochpore_core::{Overrides, Plan, Scene};

/// iso-bench to 1 ns in 5 outputs (0.2 ns apart), level 0 at 25 ps.
fn iso(extra: &str) -> String {
    include_str!("../scenes/iso-bench.toml")
        .replace("paths = 10000\n", "")
        .replace("t_end = 1.5e-9", "t_end = 1.0e-9")
        .replace("times = 51", "times = 6")
        .replace("[ensemble]\n", &format!("[ensemble]\n{extra}\n"))
}

const MLMC: &str = "estimator = \"mlmc\"\nrmse = 2e-2\nmlmc_target = [\"a\"]\n\
                    mlmc_times = [0.6e-9, 1.0e-9]\nlevel0_dt = 2.5e-11\nlevels_max = 8";

fn plan_of(text: &str) -> AnyPlan {
    AnyScene::from_toml_planned(text, "test")
        .unwrap_or_else(|e| panic!("plan: {e}"))
        .1
}

fn run_any(p: &AnyPlan, threads: usize) -> Tables {
    ensemble::run(p, threads, &Control::default()).unwrap_or_else(|e| panic!("run: {e}"))
}

fn cell(t: &Tables, var: &str, time: f64, col: &str) -> f64 {
    let (ts, vs) = (f64s(&t.moments, "t"), strs(&t.moments, "variable"));
    let i = (0..ts.len())
        .find(|&i| vs[i] == var && (ts[i] - time).abs() < 1e-15)
        .unwrap_or_else(|| panic!("no {var} at {time}"));
    f64s(&t.moments, col)[i]
}

fn finest(t: &Tables) -> u32 {
    u64s(&t.mlmc, "levels")[0] as u32 - 1
}

#[test]
fn mean_matches_single_level_at_the_finest_step() {
    let text = iso(MLMC);
    let ml = run_any(&plan_of(&text), 2);
    let l = finest(&ml);
    assert!(l >= 2, "levels {l}");
    // The single-level reference at dt_0 / 2^L on other paths.
    let dt = 2.5e-11 / 2f64.powi(l as i32);
    let sl_text = iso("paths = 20000")
        .replace("seed = 1\n", "seed = 7\n")
        .replace("dt = 1.0e-12", &format!("dt = {dt:e}"));
    let sl = run_any(&plan_of(&sl_text), 2);
    for time in [0.6e-9, 1.0e-9] {
        let (m1, s1) = (cell(&ml, "a", time, "mean"), cell(&ml, "a", time, "sem"));
        let (m2, s2) = (cell(&sl, "a", time, "mean"), cell(&sl, "a", time, "sem"));
        let tol = 4.0 * (s1 * s1 + s2 * s2).sqrt();
        assert!(
            (m1 - m2).abs() <= tol,
            "a at {time}: mlmc {m1:e} +- {s1:e}, single level {m2:e} +- {s2:e}"
        );
        // The target: the MLMC standard error is within eps / sqrt 2.
        assert!(s1 <= 2e-2 * m1.abs() / 2f64.sqrt() * 1.01, "sem {s1:e}");
    }
}

#[test]
fn corrections_decay_at_the_strong_rate() {
    let text = iso(&MLMC.replace("levels_max = 8", "levels_max = 8\nmlmc_pilot = 4096"));
    let ml = run_any(&plan_of(&text), 2);
    // Euler on additive noise is of strong order 1: Var Y_l ~ 2^(-2 l)
    // asymptotically (collapses near 1 ns slow it); an uncoupled pair would
    // not decay at all (beta = 0). beta > gamma = 1 is what makes the cost
    // O(eps^-2).
    let (q, moments) = (strs(&ml.mlmc, "quantity"), strs(&ml.mlmc, "moment"));
    let (beta, gamma) = (f64s(&ml.mlmc, "beta"), f64s(&ml.mlmc, "gamma"));
    for i in 0..q.len() {
        if moments[i] == "mean" && q[i].starts_with("a at t = 6") {
            assert!(beta[i] > 1.2, "{}: beta {}", q[i], beta[i]);
        }
        assert!((gamma[i] - 1.0).abs() < 1e-9, "gamma {}", gamma[i]);
    }
    // Var P_l stays the paths' own variance at every level, while Var Y_l
    // is far below it (2 Var P for independent pairs) and decreasing.
    let lv = &ml.levels;
    let (level, var) = (u64s(lv, "level"), strs(lv, "variable"));
    let (vp, vy) = (f64s(lv, "var_p"), f64s(lv, "var_y"));
    let ts = f64s(lv, "t");
    for time in [0.6e-9, 1e-9] {
        let rows: Vec<usize> = (0..level.len())
            .filter(|&i| var[i] == "a" && (ts[i] - time).abs() < 1e-15)
            .collect();
        let v0 = vp[rows[0]];
        for &i in &rows[1..] {
            let l = level[i];
            assert!(
                (vp[i] / v0 - 1.0).abs() < 0.3,
                "Var P_{l} {:e} vs {v0:e}",
                vp[i]
            );
            assert!(vy[i] < 0.01 * v0, "Var Y_{l} = {:e} vs Var P {v0:e}", vy[i]);
        }
        let last = rows[rows.len() - 1];
        assert!(vy[last] < 0.5 * vy[rows[1]], "no decay at {time}");
    }
}

#[test]
fn level_zero_is_the_plain_run_at_dt0() {
    let ml = run_any(&plan_of(&iso(MLMC)), 2);
    let lv = &ml.levels;
    let i = (0..lv.rows())
        .find(|&i| {
            u64s(lv, "level")[i] == 0
                && strs(lv, "variable")[i] == "a"
                && (f64s(lv, "t")[i] - 1e-9).abs() < 1e-15
        })
        .expect("level 0 row");
    let n0 = u64s(lv, "n")[i];
    let plain = iso(&format!("paths = {n0}")).replace("dt = 1.0e-12", "dt = 2.5e-11");
    let plain = run_any(&plan_of(&plain), 2);
    let (m, m_ref) = (f64s(lv, "mean_p")[i], cell(&plain, "a", 1e-9, "mean"));
    assert!(
        (m - m_ref).abs() <= 1e-12 * m_ref.abs(),
        "{m:e} vs {m_ref:e}"
    );
    let (v, s_ref) = (f64s(lv, "var_p")[i], cell(&plain, "a", 1e-9, "std"));
    assert!((v.sqrt() / s_ref - 1.0).abs() < 1e-9, "{v:e} vs {s_ref:e}");
}

#[test]
fn tables_bitwise_across_threads_and_chunks() {
    let text = iso(&format!("{MLMC}\nchunk = 64"));
    let a = run_any(&plan_of(&text), 1);
    let b = run_any(&plan_of(&text.replace("chunk = 64", "chunk = 2048")), 2);
    for (x, y, what) in [
        (&a.moments, &b.moments, "moments"),
        (&a.events, &b.events, "events"),
        (&a.levels, &b.levels, "levels"),
        (&a.mlmc, &b.mlmc, "mlmc"),
    ] {
        assert_tables_bitwise(x, y, what);
    }
}

fn refusal(text: &str) -> (String, String) {
    match AnyScene::from_toml_planned(text, "test") {
        Err(Error::Invalid { key, reason, .. }) => (key, reason),
        Err(e) => panic!("expected Invalid, got {e}"),
        Ok(_) => panic!("expected a refusal of\n{text}"),
    }
}

#[test]
fn bad_keys_are_refused_by_name() {
    let m = "estimator = \"mlmc\"";
    for (extra, key) in [
        ("rmse = 1e-2", "ensemble.rmse"),
        ("levels_max = 4", "ensemble.levels_max"),
        (m, "ensemble.estimator"),
        (&format!("{m}\nrmse = 1.5") as &str, "ensemble.rmse"),
        (
            &format!("{m}\nrmse = 0.01\nrmse_abs = 1e-8"),
            "ensemble.rmse",
        ),
        (&format!("{m}\nrmse_abs = -1.0"), "ensemble.rmse_abs"),
        (
            &format!("{m}\nrmse = 0.01\nlevels_max = 1"),
            "ensemble.levels_max",
        ),
        (
            &format!("{m}\nrmse = 0.01\nlevel0_dt = 0.0"),
            "ensemble.level0_dt",
        ),
        (
            &format!("{m}\nrmse = 0.01\nmlmc_pilot = 100"),
            "ensemble.mlmc_pilot",
        ),
        (
            &format!("{m}\nrmse = 0.01\nmlmc_target = [\"T_surface\"]"),
            "ensemble.mlmc_target",
        ),
        (
            &format!("{m}\nrmse = 0.01\nmlmc_times = [0.33e-9]"),
            "ensemble.mlmc_times",
        ),
    ] {
        let text = iso(extra);
        let (k, why) = match AnyScene::from_toml_planned(&text, "test")
            .and_then(|(_, p)| ensemble::Job::mlmc(&p).map(|_| p))
        {
            Err(Error::Invalid { key, reason, .. }) => (key, reason),
            Err(e) => panic!("{extra}: expected Invalid, got {e}"),
            Ok(_) => panic!("{extra}: accepted"),
        };
        assert_eq!(k, key, "{extra}: {why}");
    }
    let ok = format!("{m}\nrmse = 0.01");
    let heun = iso(&ok).replace("method = \"euler\"", "method = \"heun\"");
    let (k, _) = refusal(&heun.replace("dt = 1.0e-12", "dt = 1.0e-12\nadaptive = true"));
    assert_eq!(k, "solver.adaptive");
    let (k, _) = refusal(&iso(&ok).replace("dt = 1.0e-12", "dt = 1.0e-12\nrichardson = true"));
    assert_eq!(k, "solver.richardson");
    let (k, _) =
        refusal(&iso(&ok).replace("collapse = 0.01", "collapse = 0.01\ncollapsed = \"drop\""));
    assert_eq!(k, "output.collapsed");
    let (k, _) = refusal(&iso(&format!("{ok}\ntarget_sem = {{ relative = 0.01 }}")));
    assert_eq!(k, "ensemble.target_sem");
}

#[test]
fn unmet_target_names_levels_max() {
    let text = iso(
        "estimator = \"mlmc\"\nrmse = 1e-3\nmlmc_times = [1.0e-9]\nlevel0_dt = 2.5e-11\n\
         levels_max = 2\nmlmc_pilot = 256",
    );
    match ensemble::run(&plan_of(&text), 2, &Control::default()) {
        Err(Error::Invalid { key, reason, .. }) => {
            assert_eq!(key, "ensemble.levels_max", "{reason}");
            assert!(reason.contains("bias"), "{reason}");
        }
        Err(e) => panic!("expected Invalid, got {e}"),
        Ok(_) => panic!("a 1e-3 bias cannot be met with 3 levels from 25 ps"),
    }
}

#[test]
fn plan_shows_the_starting_levels() {
    let p = Plan::new(
        &Scene::from_toml(&iso(MLMC), "t").unwrap(),
        &Overrides::default(),
    )
    .unwrap();
    let info = p.info(1);
    let lp = info.mlmc.expect("level plan");
    assert_eq!(lp.start.len(), 3);
    assert_eq!(lp.start[0].dt, 2.5e-11);
    assert_eq!(lp.start[2].dt, 2.5e-11 / 4.0);
    // 40 steps at level 0; level 2 runs 160 fine and 80 coarse.
    assert_eq!(lp.start[0].steps_per_sample, 40);
    assert_eq!(lp.start[2].steps_per_sample, 240);
    assert!(lp.omitted.contains("quantiles"));
    // Euler under dry friction: weak order 1 caps the bias test's alpha.
    assert_eq!(lp.weak_order, 1.0);
    assert!(lp.describe().contains("weak order 1"), "{}", lp.describe());
}

#[test]
fn diagnostics_cap_alpha_and_check_the_levels() {
    let t = run_any(&plan_of(&iso(MLMC)), 2);
    let d = &t.mlmc;
    let (fit, used, order) = (
        f64s(d, "alpha"),
        f64s(d, "alpha_bias"),
        f64s(d, "weak_order"),
    );
    let notes = strs(d, "notes");
    for i in 0..2 {
        assert_eq!(order[i], 1.0);
        assert!(used[i] <= 1.0 && used[i] >= 0.5, "alpha used {}", used[i]);
        // The fit is reported as fitted, with a note where it was capped.
        if fit[i] > 1.0 {
            assert_eq!(used[i], 1.0);
            assert!(
                notes[i].contains("exceeds the scheme's weak order"),
                "{}",
                notes[i]
            );
        } else {
            assert_eq!(used[i], fit[i].max(0.5));
        }
    }
    // Per level of a: no kurtosis or check at level 0; a kurtosis >= 1; the
    // coupled levels of one model pass Giles's consistency check. (An event
    // whose indicators never disagree has Var Y_l = 0: no kurtosis.)
    let var = strs(&t.levels, "variable");
    let (lv, k, c) = (
        u64s(&t.levels, "level"),
        f64s(&t.levels, "kurt_y"),
        f64s(&t.levels, "consistency"),
    );
    for i in (0..lv.len()).filter(|&i| var[i] == "a") {
        if lv[i] == 0 {
            assert!(k[i].is_nan() && c[i].is_nan());
        } else {
            assert!(
                k[i] >= 1.0 && c[i] <= 1.0,
                "level {}: kurt {} check {}",
                lv[i],
                k[i],
                c[i]
            );
        }
    }
}

fn assert_mlmc_bitwise(a: &Tables, b: &Tables, what: &str) {
    for (x, y, t) in [
        (&a.moments, &b.moments, "moments"),
        (&a.events, &b.events, "events"),
        (&a.levels, &b.levels, "levels"),
        (&a.mlmc, &b.mlmc, "mlmc"),
    ] {
        assert_tables_bitwise(x, y, &format!("{what}: {t}"));
    }
}

#[test]
fn rounds_farmed_out_or_resumed_equal_one_run() {
    // At 1e-2 the run takes several rounds and adds levels past the pilot.
    let text = iso(&MLMC.replace("rmse = 2e-2", "rmse = 1e-2"));
    let p = plan_of(&text);
    let spec = p.mlmc().unwrap().expect("mlmc spec");
    let c = Control::default();
    let (one, end) = mlmc::run_with(&p, &spec, 2, &c, None, None).unwrap();
    assert!(
        end.rounds >= 3 && end.top >= 3,
        "rounds {}, top {}",
        end.rounds,
        end.top
    );
    // Progress: every model path-step simulated is counted, and the total
    // planned is what was done once the run ends.
    let steps = end.work().0;
    let lv = &end.levels;
    let want: f64 = lv
        .sums
        .iter()
        .zip(&lv.cost)
        .map(|(s, c)| s.n as f64 * c)
        .sum();
    assert_eq!(steps, want as u64);
    assert_eq!(c.done.load(Ordering::Relaxed), steps);
    assert_eq!(c.total.load(Ordering::Relaxed), steps);

    // Farmed out: small batches computed last first (as workers might
    // finish them), absorbed in path order.
    let mut st = mlmc::start(&p, &spec, &Control::default()).unwrap();
    let mut out_of_order = 0;
    let farmed = loop {
        let bs = mlmc::batches(&st, 2e4);
        let mut sums: Vec<_> = bs
            .iter()
            .rev()
            .map(|b| mlmc::blocks(&p, b.level, &st.levels.shift, b.first, b.count, &c).unwrap())
            .collect();
        sums.reverse();
        // A level's later batch before its earlier one is refused.
        if let Some(i) = (1..bs.len()).find(|&i| bs[i].level == bs[i - 1].level) {
            let mut s2 = st.clone();
            assert!(mlmc::absorb(&mut s2, &bs[i], &sums[i]).is_err());
            out_of_order += 1;
        }
        for (b, s) in bs.iter().zip(&sums) {
            mlmc::absorb(&mut st, b, s).unwrap();
        }
        if let Some(o) = mlmc::advance(&p, &spec, &mut st).unwrap() {
            break o;
        }
    };
    assert!(out_of_order > 0);
    assert_eq!(st, end);
    assert_mlmc_bitwise(&one.tables, &farmed.tables, "farmed");

    // Stopped after 2 rounds (the hook saves, then fails), then resumed.
    let path = std::env::temp_dir().join(format!("stochpore-mlmc-{}.ck", std::process::id()));
    let fp = p.fingerprint();
    let mut k = 0;
    let mut hook = |s: &State| {
        k += 1;
        if k == 2 {
            mlmc::resume::save(&path, fp, s)?;
            return Err(Error::Cancelled);
        }
        Ok(())
    };
    let stopped = mlmc::run_with(&p, &spec, 2, &Control::default(), None, Some(&mut hook));
    assert!(matches!(stopped, Err(Error::Cancelled)));
    let opts = checkpoint::Options {
        path: path.clone(),
        every: Duration::ZERO,
        resume: true,
    };
    let resumed = checkpoint::run(&p, 1, &Control::default(), Some(&opts)).unwrap();
    assert_mlmc_bitwise(&one.tables, &resumed.tables, "resumed");
    // The finished run's checkpoint gives its tables again.
    let again = checkpoint::run(&p, 2, &Control::default(), Some(&opts)).unwrap();
    assert_mlmc_bitwise(&one.tables, &again.tables, "finished");
    let (pfp, samples) = checkpoint::peek(&path).unwrap();
    assert_eq!((pfp, samples), (fp, end.samples()));

    // Another scene (another target) is refused by name.
    let other = plan_of(&text.replace("rmse = 1e-2", "rmse = 3e-2"));
    match checkpoint::run(&other, 1, &Control::default(), Some(&opts)) {
        Err(Error::Invalid { key, reason, .. }) => {
            assert!(key.starts_with("checkpoint"), "{key}");
            assert!(reason.contains("another scene"), "{reason}");
        }
        Err(e) => panic!("expected Invalid, got {e}"),
        Ok(_) => panic!("a checkpoint of another scene was resumed"),
    }
    // A plain-MC scene does not read an MLMC state as its accumulators.
    let mc = plan_of(&iso("paths = 256"));
    assert!(matches!(
        checkpoint::run(&mc, 1, &Control::default(), Some(&opts)),
        Err(Error::Invalid { .. })
    ));
    let _ = std::fs::remove_file(&path);
}
