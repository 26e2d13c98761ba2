//! `stochpore bench mlmc SCENE`: wall time per target RMSE of the scene's
//! MLMC estimator against single-level runs with the paths the same RMSE
//! needs (N = 2 var / eps^2): the scene's scheme at MLMC's finest step, and
//! on pore scenes plain heun at the step its measured weak bias allows (the
//! Python bench's `single = ("heun",)` candidate, sized the same way),
//! timed side by side in one process; the best of them, and the fitted
//! slope of MLMC's cost against eps. The comparisons with heun + Richardson
//! and with the numpy baseline are the Python package's (`python -m
//! stochpore.mlmc_bench`).

use std::time::Instant;
use stochpore_core::ensemble::{self, Column, ColumnData, Control, Job as _, Tables};
use stochpore_core::error::{Error, Result};
use stochpore_core::scene::AnyScene;
use stochpore_core::scene::any_plan::AnyPlan;
use stochpore_core::scene::schema::{BrownianKind, Method, Times};
use stochpore_core::sections::{Ensemble, Estimator, Overrides};

/// A single-level run longer than this (predicted, s) is timed on fewer
/// paths and scaled linearly in paths.
const BUDGET_S: f64 = 60.0;

/// The Python bench's defaults for a single level's bias model: steps t /
/// 2^k for k = 5, 6, 7, on 2^15 tree paths in 8 seeded batches.
const BIAS_K0: i32 = 5;
const BIAS_PATHS: u64 = 1 << 15;
const BIAS_BATCHES: u64 = 8;

fn set_mlmc<V>(e: &mut Ensemble<V>, eps: f64) {
    e.estimator = Estimator::Mlmc;
    e.rmse = Some(eps);
    e.rmse_abs = None;
}

fn set_mc<V>(e: &mut Ensemble<V>, paths: u64) {
    e.estimator = Estimator::Mc;
    e.rmse = None;
    e.rmse_abs = None;
    e.mlmc_target.clear();
    e.mlmc_moments.clear();
    e.mlmc_times.clear();
    e.levels_max = None;
    e.level0_dt = None;
    e.mlmc_pilot = None;
    e.paths = paths;
}

fn f64_col<'a>(cols: &'a [Column], name: &str) -> &'a [f64] {
    match cols.iter().find(|c| c.name == name).map(|c| &c.data) {
        Some(ColumnData::F64(v)) => v,
        _ => &[],
    }
}

fn u64_col<'a>(cols: &'a [Column], name: &str) -> &'a [u64] {
    match cols.iter().find(|c| c.name == name).map(|c| &c.data) {
        Some(ColumnData::U64(v)) => v,
        _ => &[],
    }
}

fn timed(plan: &AnyPlan, threads: usize) -> Result<(Tables, f64)> {
    let started = Instant::now();
    let t = ensemble::run(plan, threads, &Control::default())?;
    Ok((t, started.elapsed().as_secs_f64()))
}

/// The scene at one step and path count, plain Monte Carlo.
fn single_level(scene: &AnyScene, dt: f64, paths: u64) -> Result<AnyPlan> {
    let mut s = scene.clone();
    match &mut s {
        AnyScene::Pore(p) => {
            set_mc(&mut p.ensemble, paths);
            p.solver.dt = dt;
            p.solver.dt_given = true;
        }
        AnyScene::Flow(f) => {
            set_mc(&mut f.ensemble, paths);
            f.solver.dt = dt;
        }
    }
    AnyPlan::new(&s, &Overrides::default())
}

/// A single level's weak bias of a mean, as `mlmc_bench._bias_model`: at
/// dt_1 it is b_1 (standard error se_1), with order p.
struct BiasModel {
    dt1: f64,
    b1: f64,
    se1: f64,
    p: f64,
}

/// The mean of `var` at time t (s) in a run's moments.
fn cell_mean(t: &Tables, var: &str, time: f64) -> Option<f64> {
    let m = &t.moments.columns;
    let vars = match m.iter().find(|c| c.name == "variable").map(|c| &c.data) {
        Some(ColumnData::Str(v)) => v.clone(),
        _ => Vec::new(),
    };
    let (ts, means) = (f64_col(m, "t"), f64_col(m, "mean"));
    (0..vars.len())
        .find(|&i| vars[i] == var && (ts[i] - time).abs() <= 1e-9 * time.abs())
        .map(|i| means[i])
}

/// A pore scene under `method` at step dt (s) to t_end = t (s), tree
/// Brownian paths (halving dt refines the same path), plain Monte Carlo.
fn tree_level(
    scene: &AnyScene,
    method: Method,
    dt: f64,
    t: f64,
    paths: u64,
    seed: u64,
) -> Result<AnyPlan> {
    let mut s = scene.clone();
    if let AnyScene::Pore(p) = &mut s {
        set_mc(&mut p.ensemble, paths);
        p.ensemble.seed = seed;
        p.solver.method = method;
        p.solver.dt = dt;
        p.solver.dt_given = true;
        p.solver.brownian = BrownianKind::Tree;
        p.output.t_end = t;
        p.output.times = Times::Count(2);
    }
    AnyPlan::new(&s, &Overrides::default())
}

/// `mlmc_bench._bias_model`: runs at t / 2^k0, t / 2^(k0+1), t / 2^(k0+2) on
/// the same tree paths give the differences D_1, D_2 per seeded batch; the
/// order p = log2(D_1 / D_2) where D_2 is resolved (else 1), clipped to
/// [0.5, 3], and the bias at dt_1 is D_1 / (1 - 2^-p).
fn bias_model(
    scene: &AnyScene,
    method: Method,
    var: &str,
    t: f64,
    threads: usize,
) -> Result<BiasModel> {
    let dts: Vec<f64> = (0..3).map(|i| t / 2f64.powi(BIAS_K0 + i)).collect();
    let mut d = Vec::new();
    for b in 0..BIAS_BATCHES {
        let mut m = Vec::new();
        for &dt in &dts {
            let plan = tree_level(scene, method, dt, t, BIAS_PATHS / BIAS_BATCHES, 1000 + b)?;
            let tables = ensemble::run(&plan, threads, &Control::default())?;
            m.push(cell_mean(&tables, var, t).ok_or_else(|| {
                Error::invalid("bench mlmc", var, format!("has no mean at t = {t:e} s"))
            })?);
        }
        d.push((m[0] - m[1], m[1] - m[2]));
    }
    let nb = d.len() as f64;
    let mean_sd = |x: Vec<f64>| {
        let m = x.iter().sum::<f64>() / nb;
        let v = x.iter().map(|y| (y - m) * (y - m)).sum::<f64>() / (nb - 1.0);
        (m, v.sqrt() / nb.sqrt())
    };
    let (d1, se1) = mean_sd(d.iter().map(|x| x.0).collect());
    let (d2, se2) = mean_sd(d.iter().map(|x| x.1).collect());
    let p = if d1 * d2 > 0.0 && d2.abs() > 2.0 * se2 {
        (d1 / d2).log2()
    } else {
        1.0
    };
    let p = p.clamp(0.5, 3.0);
    let scale = 1.0 / (1.0 - 2f64.powf(-p));
    Ok(BiasModel {
        dt1: dts[0],
        b1: d1.abs() * scale,
        se1: se1 * scale,
        p,
    })
}

/// `mlmc_bench._step_for`: the largest t / 2^k, no coarser than dt_1 (the
/// power law is not extrapolated to steps that were not measured), whose
/// modelled bias b_1 (dt / dt_1)^p is at most `want`.
fn step_for(m: &BiasModel, want: f64, t: f64) -> f64 {
    let dt = m.dt1 * (want / m.b1.max(1e-300)).powf(1.0 / m.p);
    let k = (t / dt).log2().ceil().max(1.0);
    m.dt1.min(t / 2f64.powf(k))
}

/// Wall time (s) of `plan` run in full, or scaled from a 4096-path probe
/// when that predicts more than the budget; and whether it was scaled.
fn timed_paths(
    make: &dyn Fn(u64) -> Result<AnyPlan>,
    paths: u64,
    threads: usize,
) -> Result<(f64, bool)> {
    let probe_paths = paths.min(4096);
    let (_, probe_wall) = timed(&make(probe_paths)?, threads)?;
    let predicted = probe_wall * paths as f64 / probe_paths as f64;
    if predicted <= BUDGET_S {
        Ok((timed(&make(paths)?, threads)?.1, false))
    } else {
        Ok((predicted, true))
    }
}

pub fn bench(scene_name: &str, eps: &[f64], threads: usize) -> Result<()> {
    let scene = AnyScene::load(scene_name)?;
    for &e in eps {
        if !(e.is_finite() && e > 0.0 && e < 1.0) {
            return Err(Error::invalid("--eps", e, "each target must lie in (0, 1)"));
        }
    }
    outln!(
        "{scene_name}: MLMC against one level at its finest step (the scene's scheme) and, on \
         pore scenes, plain heun at its measured-bias step; `python -m stochpore.mlmc_bench` \
         adds euler, heun + Richardson and numpy"
    );
    let mut heun: Option<BiasModel> = None;
    let mut rows = Vec::new();
    let mut pts = Vec::new();
    for &e in eps {
        let mut s = scene.clone();
        match &mut s {
            AnyScene::Pore(p) => set_mlmc(&mut p.ensemble, e),
            AnyScene::Flow(f) => set_mlmc(&mut f.ensemble, e),
        }
        let plan = AnyPlan::new(&s, &Overrides::default())?;
        let spec = plan.mlmc()?.ok_or_else(|| {
            Error::invalid("bench mlmc", scene_name, "the scene has no MLMC estimator")
        })?;
        let (tables, wall) = timed(&plan, threads)?;
        let d = &tables.mlmc.columns;
        let levels = u64_col(d, "levels").first().copied().unwrap_or(1) as u32;
        let dt_l = spec.dt0 / 2f64.powi(levels as i32 - 1);
        let lv = &tables.levels.columns;
        let (n, cost, level) = (u64_col(lv, "n"), f64_col(lv, "cost"), u64_col(lv, "level"));
        let work: f64 = (0..level.len())
            .filter(|&i| i == 0 || level[i] != level[i - 1])
            .map(|i| n[i] as f64 * cost[i])
            .sum();
        // The first target cell: the std its single-level run needs paths for.
        let c = spec.cells[0];
        let (mean, std) = (
            f64_col(&tables.moments.columns, "mean")[c],
            f64_col(&tables.moments.columns, "std")[c],
        );
        let eps_abs = match spec.rmse {
            ensemble::SemBound::Relative(r) => r * mean.abs(),
            ensemble::SemBound::Absolute(a) => a,
        };
        let paths = ((2.0 * std * std / (eps_abs * eps_abs)).ceil() as u64).max(64);
        let sl = timed_paths(&|n| single_level(&s, dt_l, n), paths, threads)?;
        // Plain heun, its bias measured once at the target cell (pore scenes).
        let layout = plan.layout()?;
        let nv = layout.vars.len();
        let (var, t_c) = (layout.vars[c % nv].clone(), layout.times[c / nv]);
        if heun.is_none() && matches!(s, AnyScene::Pore(_)) {
            heun = Some(bias_model(&s, Method::Heun, &var, t_c, threads)?);
        }
        let hn = match &heun {
            Some(m) => {
                let dt = step_for(m, eps_abs / std::f64::consts::SQRT_2, t_c);
                let make = |n: u64| {
                    let mut h = s.clone();
                    if let AnyScene::Pore(p) = &mut h {
                        p.solver.method = Method::Heun;
                    }
                    single_level(&h, dt, n)
                };
                Some((dt, timed_paths(&make, paths, threads)?))
            }
            None => None,
        };
        pts.push((e.ln(), wall.ln()));
        rows.push((e, levels, wall, dt_l, paths, sl, hn, work));
    }
    outln!(
        "{:>9} {:>7} {:>11} {:>11} {:>10} {:>11} {:>11} {:>11} {:>11} {:>9} {:>9}",
        "eps",
        "levels",
        "mlmc (s)",
        "path-steps",
        "SL paths",
        "dt_L (s)",
        "SL (s)",
        "heun dt (s)",
        "heun (s)",
        "best",
        "speed-up"
    );
    let x = |s: &(f64, bool)| format!("{:.4}{}", s.0, if s.1 { "*" } else { "" });
    for (e, levels, wall, dt_l, paths, sl, hn, work) in &rows {
        let (hdt, hs) = hn.as_ref().map_or(("-".to_string(), "-".to_string()), |h| {
            (format!("{:.4e}", h.0), x(&h.1))
        });
        let (best, best_wall) = match hn {
            Some(h) if h.1.0 < sl.0 => ("heun", h.1.0),
            _ => ("scheme", sl.0),
        };
        outln!(
            "{e:>9.2e} {levels:>7} {wall:>11.4} {work:>11.4e} {paths:>10} {dt_l:>11.4e} {:>11} \
             {hdt:>11} {hs:>11} {best:>9} {:>8.1}x",
            x(sl),
            best_wall / wall
        );
    }
    if let Some(m) = &heun {
        outln!(
            "heun bias at dt {:.4e} s: {:.3e} (se {:.1e}), fitted order {:.2}; * scaled from a \
             4096-path probe; speed-up: the best single level's wall time over MLMC's",
            m.dt1,
            m.b1,
            m.se1,
            m.p
        );
    }
    if pts.len() >= 2 {
        let n = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
        outln!(
            "fitted slope of log MLMC wall time against log eps: {:.2}",
            sxy / sxx
        );
    }
    Ok(())
}
