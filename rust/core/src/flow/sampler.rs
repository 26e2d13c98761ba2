//! One path of the flow model on the plan's grid, and the ensemble sampler.
//!
//! A path's six Wiener components come from the engine's one Brownian
//! source, `PathBrownian`, component c keyed by (`component_seed(seed, c)`,
//! path), whenever the scene has noise (gated or not): its Brownian path
//! depends on (seed, path, grid) only. The step is the plan's scheme,
//! written once against `Model`.

use super::adaptive;
use super::plan::{FlowPlan, FlowVar, START};
use super::solver::{FlowMethod, FlowModel, NO_LOAD, State};
use super::tensor::{Sym, VOIGT, angle, equivalent_strain, mean, trace, von_mises};
use crate::brownian::{PathBrownian, PathNoise, component_seed};
use crate::ensemble::{
    ColumnData, Control, LEAF, Layout, Recorder, Sampler, Table, Tables, run_sampler,
};
use crate::error::{Error, Result};
use crate::solvers::adaptive::Counts;
use crate::solvers::{Euler, Implicit, Scheme, Stages, Step};

/// Event index of the first yield (f >= 0).
pub const EVENT_YIELD: usize = 0;

/// What a path records besides its state: the plastic strain at the last
/// output, W_p at the knots (for the work windows) and its step counts.
pub(super) struct Track {
    pub(super) prev: Sym,
    pub(super) wk: Vec<f64>,
    pub(super) counts: Counts,
}

pub(super) fn value(plan: &FlowPlan, var: FlowVar, s: &State, k: usize, tr: &Track) -> Option<f64> {
    let (prev, wk) = (&tr.prev, &tr.wk);
    let m = &plan.model;
    Some(match var {
        FlowVar::EpsP(c) => s.eps_p[VOIGT[c]],
        FlowVar::Eps(c) => s.eps[VOIGT[c]],
        FlowVar::Sigma(c) => s.tau[VOIGT[c]],
        FlowVar::EpsPV => trace(&s.eps_p),
        FlowVar::EpsPEq => equivalent_strain(&s.eps_p),
        FlowVar::EpsV => trace(&s.eps),
        FlowVar::Kappa => s.kappa,
        FlowVar::P => mean(&s.tau),
        FlowVar::Q => von_mises(&s.tau),
        FlowVar::F => m.f(&s.tau, s.kappa),
        FlowVar::Lambda => m.lambda(&s.tau, s.kappa),
        FlowVar::Wp => s.w_p,
        FlowVar::Angle => angle(&(s.eps_p - prev), &m.normal(&s.tau)),
        FlowVar::Steps => tr.counts.accepted as f64,
        FlowVar::Rejected => tr.counts.rejected as f64,
        FlowVar::WorkOver(i) | FlowVar::NegWork(i) => {
            let w0 = match plan.window_start[i][k]? {
                START => 0.0,
                j => wk[j],
            };
            let d = s.w_p - w0;
            if matches!(var, FlowVar::WorkOver(_)) {
                d
            } else if d < 0.0 {
                1.0
            } else {
                0.0
            }
        }
    })
}

pub(super) fn finite_state(s: &State) -> bool {
    s.eps_p.iter().chain(s.tau.iter()).all(|x| x.is_finite()) && s.w_p.is_finite()
}

/// Simulate one path; `rec(k, var, x)` per recorded cell in (k, var) order,
/// `event(e, t)` once per event reached.
pub fn simulate_path(
    plan: &FlowPlan,
    path: u64,
    rec: &mut dyn FnMut(usize, usize, f64),
    event: &mut dyn FnMut(usize, f64),
) -> Result<()> {
    match plan.method {
        FlowMethod::Euler => simulate::<Euler>(plan, path, rec, event),
        FlowMethod::Implicit => simulate::<Implicit>(plan, path, rec, event),
    }
}

fn simulate<S: Scheme<FlowModel>>(
    plan: &FlowPlan,
    path: u64,
    rec: &mut dyn FnMut(usize, usize, f64),
    event: &mut dyn FnMut(usize, f64),
) -> Result<()> {
    let m = &plan.model;
    let s = m.initial();
    // Fixed steps on the stream without substeps read the stream's normals
    // directly (the draws `PathBrownian` makes there); the tree, the
    // substeps and the adaptive refiners need `PathBrownian`.
    let direct = plan.adaptive.is_none() && plan.brownian.is_stream() && plan.substeps == 1;
    let mut stream: Option<[PathNoise; 6]> = m
        .noise
        .filter(|_| direct)
        .map(|_| std::array::from_fn(|c| PathNoise::new(component_seed(plan.seed, c), path)));
    let mut noise: Option<[PathBrownian; 6]> = m.noise.filter(|_| !direct).map(|_| {
        std::array::from_fn(|c| {
            PathBrownian::new(plan.brownian, component_seed(plan.seed, c), path)
                .with_substeps(plan.substeps)
        })
    });
    let mut tr = Track {
        prev: Sym::zeros(),
        wk: vec![
            0.0;
            if plan.windows.is_empty() {
                0
            } else {
                plan.knots.len()
            }
        ],
        counts: Counts::default(),
    };
    let mut yielded = m.f(&s.tau, s.kappa) >= 0.0;
    if yielded {
        event(EVENT_YIELD, 0.0);
    }
    let mut emit = |k: usize, s: &State, tr: &mut Track| {
        for (vi, &var) in plan.vars.iter().enumerate() {
            if let Some(x) = value(plan, var, s, k, tr) {
                rec(k, vi, x);
            }
        }
        tr.prev = s.eps_p;
    };
    if plan.record_initial {
        emit(0, &s, &mut tr);
    }
    // Two step buffers, in turn: a step goes from one's result into the
    // other, so the state is never copied back. Each keeps its drift cache,
    // which skips the invariants while the stress stands still.
    let mut bufs = [Stages::new(m), Stages::new(m)];
    bufs[0].hi = s;
    let mut cur = 0;
    let mut dw = [0.0; 6];
    for (si, seg) in plan.segments.iter().enumerate() {
        if let Some(n) = noise.as_mut() {
            for c in n.iter_mut() {
                c.start_segment(si, seg.h * seg.steps as f64, seg.steps);
            }
        }
        for i in 0..seg.steps {
            let t = seg.t0 + i as f64 * seg.h;
            if let Some(n) = stream.as_mut() {
                for (x, c) in dw.iter_mut().zip(n.iter_mut()) {
                    *x = c.increment(seg.sqrt_h);
                }
            } else if let Some(n) = noise.as_mut() {
                for (x, c) in dw.iter_mut().zip(n.iter_mut()) {
                    *x = c.increment(seg.h, seg.sqrt_h);
                }
            }
            if let Some(tol) = &plan.adaptive {
                let mut on_accept = |t1: f64, s: &State| {
                    if !yielded && m.f(&s.tau, s.kappa) >= 0.0 {
                        yielded = true;
                        event(EVENT_YIELD, t1);
                    }
                };
                let ws = &mut bufs[cur];
                let step = adaptive::BaseStep {
                    t,
                    base: seg.h,
                    tol,
                };
                ws.hi = adaptive::advance::<S>(
                    m,
                    ws,
                    noise.as_ref(),
                    step,
                    &mut tr.counts,
                    &mut on_accept,
                );
                continue;
            }
            tr.counts.accepted += 1;
            let [a, b] = &mut bufs;
            let (from, to) = if cur == 0 { (a, b) } else { (b, a) };
            S::step_into(
                m,
                &from.hi,
                to,
                Step {
                    t,
                    h: seg.h,
                    dw,
                    dz: 0.0,
                    load: NO_LOAD,
                },
            );
            cur = 1 - cur;
            let s = &bufs[cur].hi;
            if !yielded && m.f(&s.tau, s.kappa) >= 0.0 {
                yielded = true;
                event(EVENT_YIELD, t + seg.h);
            }
        }
        let s = &bufs[cur].hi;
        if !tr.wk.is_empty() {
            tr.wk[si] = s.w_p;
        }
        if let Some(k) = seg.record {
            if !finite_state(s) {
                return Err(Error::NonFinite {
                    path,
                    t: plan.times[k],
                    what: "plastic strain or stress".to_string(),
                    limit: plan.stability.dt_limit,
                });
            }
            emit(k, s, &mut tr);
        }
    }
    Ok(())
}

/// Bins of the work-window histograms when the scene asks for none.
pub const WORK_BINS: u32 = 40;

/// The flow model as an ensemble `Sampler`.
pub struct FlowSampler<'a> {
    pub plan: &'a FlowPlan,
    layout: Layout,
}

impl<'a> FlowSampler<'a> {
    /// The layout; work windows get histograms on a range symmetric about 0
    /// (for the fluctuation-theorem fit) from a pilot of the first leaf.
    pub fn new(plan: &'a FlowPlan) -> Result<FlowSampler<'a>> {
        let o = &plan.scene.output;
        let nv = plan.vars.len();
        let mut range: Vec<Option<(f64, f64)>> = plan
            .var_names
            .iter()
            .map(|n| o.histogram_range.get(n).map(|r| (r[0], r[1])))
            .collect();
        let mut bins = o.histogram_bins;
        if !plan.windows.is_empty() {
            if bins == 0 {
                bins = WORK_BINS;
            }
            let mut reach = vec![0.0_f64; nv];
            for path in 0..LEAF.min(plan.paths) {
                simulate_path(
                    plan,
                    path,
                    &mut |_, vi, x| reach[vi] = reach[vi].max(x.abs()),
                    &mut |_, _| {},
                )?;
            }
            for (vi, var) in plan.vars.iter().enumerate() {
                match var {
                    FlowVar::WorkOver(_) => {
                        let r = if reach[vi] > 0.0 {
                            1.25 * reach[vi]
                        } else {
                            1.0
                        };
                        range[vi] = Some((-r, r));
                    }
                    FlowVar::NegWork(_) => range[vi] = Some((-0.5, 1.5)),
                    _ => {}
                }
            }
        }
        let layout = Layout {
            times: plan.times.clone(),
            vars: plan.var_names.clone(),
            events: vec!["yield".to_string()],
            quantiles: o.quantiles.clone(),
            quantile_accuracy: o.quantile_accuracy,
            sample_paths: o.sample_paths.min(plan.paths),
            histogram_bins: bins,
            histogram_range: range,
            paths: plan.paths,
            chunk: plan.chunk,
            seed: plan.seed,
        };
        Ok(FlowSampler { plan, layout })
    }
}

impl Sampler for FlowSampler<'_> {
    fn layout(&self) -> &Layout {
        &self.layout
    }

    fn atoms(&self, _k: usize, var: usize) -> Vec<f64> {
        match self.plan.vars[var] {
            FlowVar::NegWork(_) => vec![0.0, 1.0],
            _ => Vec::new(),
        }
    }

    fn simulate(&self, first: u64, count: u64, rec: &mut Recorder<'_>) -> Result<()> {
        if super::lanes::eligible(self.plan) {
            return super::lanes::simulate(self.plan, first, count, rec);
        }
        let mut events: Vec<(usize, f64)> = Vec::new();
        for path in first..first + count {
            rec.check_cancel()?;
            events.clear();
            simulate_path(
                self.plan,
                path,
                &mut |k, vi, x| rec.value(path, k, vi, x),
                &mut |e, t| events.push((e, t)),
            )?;
            for &(e, t) in &events {
                rec.event(path, e, t);
            }
        }
        Ok(())
    }
}

/// Run a flow plan: the runner's tables, unfinished (see `finish`).
pub fn run(plan: &FlowPlan, threads: usize, control: &Control) -> Result<Tables> {
    plan.check_runnable()?;
    let sampler = FlowSampler::new(plan)?;
    run_sampler(&sampler, threads, control)
}

/// The work table from the tables of `run`, and the histograms the scene
/// asked for (the indicator rows, and the variables' rows when
/// `histogram_bins = 0`, go; the work-window histograms stay).
pub fn finish(plan: &FlowPlan, mut tables: Tables) -> (Tables, Table) {
    let work = super::work::work_table(&plan.windows, &tables);
    let keep_user = plan.scene.output.histogram_bins > 0;
    let keep: Vec<bool> = plan
        .vars
        .iter()
        .map(|v| match v {
            FlowVar::WorkOver(_) => true,
            FlowVar::NegWork(_) => false,
            _ => keep_user,
        })
        .collect();
    if let Some(ColumnData::Str(names)) = tables.histograms.column("variable") {
        let rows: Vec<usize> = names
            .iter()
            .enumerate()
            .filter(|(_, n)| {
                plan.var_names
                    .iter()
                    .position(|v| v == *n)
                    .is_some_and(|i| keep[i])
            })
            .map(|(i, _)| i)
            .collect();
        for c in &mut tables.histograms.columns {
            c.data = c.data.take(&rows);
        }
    }
    (tables, work)
}
