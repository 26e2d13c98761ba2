//! `stochpore bench mlmc SCENE`: wall time per target RMSE of the scene's
//! MLMC estimator against a single-level run of the same scheme at MLMC's
//! finest step with the paths the same RMSE needs (N = 2 var / eps^2),
//! timed side by side in one process; and the fitted slope of MLMC's cost
//! against eps. The comparisons with heun + Richardson and with the numpy
//! baseline are the Python package's (`python -m stochpore.mlmc_bench`).

use std::time::Instant;
use stochpore_core::ensemble::{self, Column, ColumnData, Control, Job as _, Tables};
use stochpore_core::error::{Error, Result};
use stochpore_core::scene::AnyScene;
use stochpore_core::scene::any_plan::AnyPlan;
use stochpore_core::sections::{Ensemble, Estimator, Overrides};

/// A single-level run longer than this (predicted, s) is timed on fewer
/// paths and scaled linearly in paths.
const BUDGET_S: f64 = 60.0;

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

pub fn bench(scene_name: &str, eps: &[f64], threads: usize) -> Result<()> {
    let scene = AnyScene::load(scene_name)?;
    outln!(
        "{scene_name}: MLMC against one level at its finest step (the scene's scheme); \
         `python -m stochpore.mlmc_bench` adds heun + Richardson and numpy"
    );
    outln!(
        "{:>9} {:>7} {:>12} {:>12} {:>11} {:>12} {:>12} {:>9}",
        "eps",
        "levels",
        "mlmc (s)",
        "dt_L (s)",
        "SL paths",
        "SL (s)",
        "path-steps",
        "speed-up"
    );
    let mut pts = Vec::new();
    for &e in eps {
        if !(e.is_finite() && e > 0.0 && e < 1.0) {
            return Err(Error::invalid("--eps", e, "each target must lie in (0, 1)"));
        }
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
        let probe = single_level(&s, dt_l, paths.min(4096))?;
        let (_, probe_wall) = timed(&probe, threads)?;
        let predicted = probe_wall * paths as f64 / paths.min(4096) as f64;
        let (sl_wall, mark) = if predicted <= BUDGET_S {
            (timed(&single_level(&s, dt_l, paths)?, threads)?.1, "")
        } else {
            (predicted, " (extrapolated)")
        };
        outln!(
            "{e:>9.2e} {levels:>7} {wall:>12.4} {dt_l:>12.4e} {paths:>11} {sl_wall:>12.4}{mark} \
             {work:>12.4e} {:>8.1}x",
            sl_wall / wall
        );
        pts.push((e.ln(), wall.ln()));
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
