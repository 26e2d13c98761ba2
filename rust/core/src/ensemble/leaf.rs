//! The hot loop: one chunk of paths, simulated in groups of `LANES` paths in
//! lock step, `WIDTH` at a time in SIMD lanes, reduced per leaf in path order.

use super::LEAF;
use super::accum::{CellSetup, ChunkAcc, Sample};
use super::monitor::Control;
use crate::brownian::PathNoise;
use crate::error::{Error, Result};
use crate::lanes::{Lanes, WIDTH};
use crate::models::SecondOrder;
use crate::scene::Collapsed;
use crate::scene::plan::Plan;
use crate::solvers::{Scheme, State};
use crate::stats::{CellSpec, Moments};
use std::sync::atomic::Ordering;

const LANES: usize = 8;

const VECTORS: usize = LANES / WIDTH;

/// Up to `LANES` consecutive paths stepped together, `WIDTH` per SIMD vector.
/// Lanes past `lanes` (a short last group) start closed.
struct Group {
    first: u64,
    lanes: usize,
    a: [Lanes; VECTORS],
    v: [Lanes; VECTORS],
    alive: [bool; LANES],
}

impl Group {
    fn state(&self, l: usize) -> (f64, f64) {
        let (q, i) = (l / WIDTH, l % WIDTH);
        (self.a[q].to_array()[i], self.v[q].to_array()[i])
    }
}

/// All-ones in the lanes of vector q whose path is open, zeros elsewhere.
fn lane_mask(alive: &[bool; LANES], q: usize) -> Lanes {
    let on = f64::from_bits(u64::MAX);
    Lanes::new(std::array::from_fn(|i| {
        if alive[q * WIDTH + i] { on } else { 0.0 }
    }))
}

/// Simulate paths [first, first + count) of the plan into a chunk accumulator.
pub fn simulate_chunk<S: Scheme, M: SecondOrder>(
    plan: &Plan,
    model: &M,
    first: u64,
    count: u64,
    control: &Control,
    setup: &CellSetup,
) -> Result<ChunkAcc> {
    let specs = &setup.specs[..];
    let mut acc = ChunkAcc::new(plan, setup);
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
        a: [Lanes::splat(a0); VECTORS],
        v: [Lanes::splat(0.0); VECTORS],
        alive: std::array::from_fn(|l| l < lanes),
    };
    // All-ones lanes where the path is open, per vector.
    let mut open: [Lanes; VECTORS] = std::array::from_fn(|q| lane_mask(&g.alive, q));
    let amin = Lanes::splat(a_min);
    if plan.grid.record_initial {
        record(plan, model, &g, 0, moments, acc, specs)?;
    }
    for seg in &plan.grid.segments {
        if control.cancel.load(Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        for j in 0..seg.steps {
            let t = seg.t0 + j as f64 * seg.h;
            for (q, open_q) in open.iter_mut().enumerate() {
                if open_q.none() {
                    continue;
                }
                let mut z = [0.0; WIDTH];
                if stochastic {
                    for (i, zi) in z.iter_mut().enumerate() {
                        let l = q * WIDTH + i;
                        if g.alive[l] {
                            *zi = noise[l].increment(seg.sqrt_h);
                        }
                    }
                }
                let state = State {
                    a: g.a[q],
                    v: g.v[q],
                };
                let new = S::step(model, state, t, seg.h, Lanes::new(z), seg.load);
                let exceptional = new.a.simd_le(amin) | !new.a.is_finite() | !new.v.is_finite();
                if (exceptional & *open_q).none() {
                    g.a[q] = open_q.select(new.a, g.a[q]);
                    g.v[q] = open_q.select(new.v, g.v[q]);
                    continue;
                }
                // A collapse or a blow-up in this vector: settle it lane by lane.
                let (na, nv) = (new.a.to_array(), new.v.to_array());
                let (mut a, mut v) = (g.a[q].to_array(), g.v[q].to_array());
                for i in 0..WIDTH {
                    let l = q * WIDTH + i;
                    if !g.alive[l] {
                        continue;
                    }
                    if na[i] <= a_min {
                        g.alive[l] = false;
                        (a[i], v[i]) = (a_min, 0.0);
                    } else if na[i].is_finite() && nv[i].is_finite() {
                        (a[i], v[i]) = (na[i], nv[i]);
                    } else {
                        return Err(Error::NonFinite {
                            path: first + l as u64,
                            t: t + seg.h,
                            what: format!("a = {}, v = {}", na[i], nv[i]),
                            limit: plan.stability.dt_limit_at_a0,
                        });
                    }
                }
                (g.a[q], g.v[q]) = (Lanes::new(a), Lanes::new(v));
                *open_q = lane_mask(&g.alive, q);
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
        let (a, v) = g.state(l);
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
            if let Some(h) = acc.hists.get_mut(cell) {
                h.push(x);
            }
            if path < plan.sample_paths {
                let s: Sample = (path, k as u32, vi as u16, x);
                acc.samples.push(s);
            }
        }
    }
    Ok(())
}
