//! The hot loop: one chunk of paths, simulated in groups of `LANES` paths in
//! lock step (independent dependency chains keep the core busy), reduced per
//! leaf in path order.

use super::LEAF;
use super::accum::{ChunkAcc, Sample};
use super::monitor::Control;
use crate::brownian::PathNoise;
use crate::error::{Error, Result};
use crate::models::SecondOrder;
use crate::scene::Collapsed;
use crate::scene::plan::Plan;
use crate::solvers::{Scheme, State};
use crate::stats::{CellSpec, Moments};
use std::sync::atomic::Ordering;

const LANES: usize = 8;

struct Group {
    first: u64,
    lanes: usize,
    state: [State; LANES],
    alive: [bool; LANES],
}

/// Simulate paths [first, first + count) of the plan into a chunk accumulator.
pub fn simulate_chunk<S: Scheme, M: SecondOrder>(
    plan: &Plan,
    model: &M,
    first: u64,
    count: u64,
    control: &Control,
    specs: &[CellSpec],
) -> Result<ChunkAcc> {
    let mut acc = ChunkAcc::new(plan);
    let mut leaf_start = first;
    while leaf_start < first + count {
        if control.cancel.load(Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        let leaf_len = LEAF.min(first + count - leaf_start);
        let mut moments = vec![Moments::default(); acc.sketches.len()];
        let mut p = leaf_start;
        while p < leaf_start + leaf_len {
            let lanes = (LANES as u64).min(leaf_start + leaf_len - p) as usize;
            simulate_group::<S, M>(
                plan,
                model,
                p,
                lanes,
                &mut moments,
                &mut acc,
                control,
                specs,
            )?;
            p += lanes as u64;
        }
        acc.leaves.push(moments);
        control.done.fetch_add(leaf_len, Ordering::Relaxed);
        leaf_start += leaf_len;
    }
    Ok(acc)
}

#[allow(clippy::too_many_arguments)]
fn simulate_group<S: Scheme, M: SecondOrder>(
    plan: &Plan,
    model: &M,
    first: u64,
    lanes: usize,
    moments: &mut [Moments],
    acc: &mut ChunkAcc,
    control: &Control,
    specs: &[CellSpec],
) -> Result<()> {
    let a0 = plan.model.a0;
    let a_min = model.collapse_radius();
    let stochastic = !plan.model.noise.is_none();
    let mut noise: Vec<PathNoise> = (0..lanes)
        .map(|l| PathNoise::new(plan.seed, first + l as u64))
        .collect();
    let mut g = Group {
        first,
        lanes,
        state: [State { a: a0, v: 0.0 }; LANES],
        alive: [true; LANES],
    };
    if plan.grid.record_initial {
        record(plan, model, &g, 0, moments, acc, specs)?;
    }
    for seg in &plan.grid.segments {
        if control.cancel.load(Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        for j in 0..seg.steps {
            let t = seg.t0 + j as f64 * seg.h;
            let paths = g
                .state
                .iter_mut()
                .zip(g.alive.iter_mut())
                .zip(noise.iter_mut());
            for (l, ((state, alive), noise)) in paths.enumerate() {
                if !*alive {
                    continue;
                }
                let dw = if stochastic {
                    noise.increment(seg.sqrt_h)
                } else {
                    0.0
                };
                let new = S::step(model, *state, t, seg.h, dw, seg.load);
                if new.a <= a_min {
                    *alive = false;
                    *state = State { a: a_min, v: 0.0 };
                } else if new.a.is_finite() && new.v.is_finite() {
                    *state = new;
                } else {
                    return Err(Error::NonFinite {
                        path: first + l as u64,
                        t: t + seg.h,
                        what: format!("a = {}, v = {}", new.a, new.v),
                        limit: plan.stability.dt_limit_at_a0,
                    });
                }
            }
        }
        if let Some(k) = seg.record {
            record(plan, model, &g, k, moments, acc, specs)?;
        }
    }
    Ok(())
}

/// Add the group's values at output k. A value that overflowed (a pore under
/// tension expands without bound in finite time) is an error, not a statistic.
fn record<M: SecondOrder>(
    plan: &Plan,
    model: &M,
    g: &Group,
    k: usize,
    moments: &mut [Moments],
    acc: &mut ChunkAcc,
    specs: &[CellSpec],
) -> Result<()> {
    let nv = plan.vars.len();
    let p = plan.grid.pressure[k];
    for l in 0..g.lanes {
        let path = g.first + l as u64;
        if !g.alive[l] {
            acc.collapsed[k] += 1;
            if plan.collapsed == Collapsed::Drop {
                continue;
            }
        }
        let State { a, v } = g.state[l];
        for (vi, &var) in plan.vars.iter().enumerate() {
            let x = model.observe(a, v, p, var);
            if !x.is_finite() {
                return Err(Error::NonFinite {
                    path,
                    t: plan.grid.times[k],
                    what: format!(
                        "{} = {x} at a = {a:e} m, v = {v:e} m/s: the pore grew without bound",
                        var.name()
                    ),
                    limit: plan.stability.dt_limit_at_a0,
                });
            }
            let cell = k * nv + vi;
            moments[cell].push(x);
            acc.sketches[cell].push(x, &specs[cell]);
            if path < plan.sample_paths {
                let s: Sample = (path, k as u32, vi as u16, x);
                acc.samples.push(s);
            }
        }
    }
    Ok(())
}
