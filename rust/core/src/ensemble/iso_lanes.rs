//! The isothermal pore's hot loop: a leaf of paths simulated in groups of
//! `LANES` paths in lock step, `W` at a time in SIMD lanes (a `Pack<W>`;
//! the scheme's `dispatch_wide`, see `crate::simd::copies`, picks the
//! instruction set, AVX-512 included, and W, 4 or 8). Collapsed paths leave
//! the lanes: after a step where one collapses, the open paths
//! are packed into the first slots (in path order), so a vector of closed
//! paths is never stepped. Every lane's arithmetic is its own, so a path's
//! bits do not depend on the slot it sits in, and events and values are
//! recorded in the same order as without packing.

use super::grid::Segment;
use super::pore_run::PoreRun;
use super::sampler::{Layout, Recorder, Sampler};
use crate::brownian::{Drawn, PathBrownian, StreamLanes, stream_step_area};
use crate::error::{Error, Result};
use crate::lanes::{Pack, groups};
use crate::models::SecondOrder;
use crate::models::pore_iso::PoreIso;
use crate::models::var::{Collapsed, Var};
use crate::simd::Kernel;
use crate::solvers::adaptive::{self, Counts, Tolerance};
use crate::solvers::{Euler, Heun, Implicit, Platen15, Scheme, Stages, State, Step};
use std::marker::PhantomData;

const LANES: usize = 16;

/// Up to `LANES` consecutive paths stepped together, `W` per SIMD vector.
/// Per-path arrays are indexed by the path's place in the group; the state
/// by slot: slot s holds path `path[s]` for s < `open`, and slots past
/// `open` hold a copy of an open path's state, masked off.
struct Group {
    first: u64,
    lanes: usize,
    a: [f64; LANES],
    v: [f64; LANES],
    /// `State::hint` by slot.
    hint: [f64; LANES],
    path: [usize; LANES],
    open: usize,
    alive: [bool; LANES],
    /// Adaptive runs: per lane, steps beyond one per base step (refined base
    /// steps take several), rejections and steps forced at dt_min.
    counts: [Counts; LANES],
    /// Base steps taken, and per lane the count at its collapse.
    base_steps: u64,
    stopped_at: [u64; LANES],
    /// The open paths' streams by slot, stepped together (a stream source;
    /// `None` for a segment tree or a noise-free run), and the normals each
    /// step reads from them.
    streams: Option<StreamLanes<LANES>>,
    rows: usize,
}

impl Group {
    /// Steps lane l has taken.
    fn steps(&self, l: usize) -> u64 {
        self.base_steps.min(self.stopped_at[l]) + self.counts[l].accepted
    }

    /// All-ones in the lanes of the vector from slot `first` that hold an
    /// open path.
    #[inline(always)]
    fn mask<const W: usize>(&self, first: usize) -> Pack<W> {
        let on = f64::from_bits(u64::MAX);
        Pack(std::array::from_fn(|i| {
            if first + i < self.open { on } else { 0.0 }
        }))
    }

    /// Pack the open paths into the first slots, keeping their order; the
    /// slots after them copy the first open state (finite, so the masked
    /// lanes cost what a live one does).
    fn compact(&mut self) {
        let (a, v, x) = (self.a, self.v, self.hint);
        let (mut na, mut nv, mut nx) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        let mut n = 0;
        for s in 0..self.open {
            let l = self.path[s];
            if self.alive[l] {
                (na[n], nv[n], nx[n], self.path[n]) = (a[s], v[s], x[s], l);
                if let Some(st) = &mut self.streams {
                    st.move_lane(s, n);
                }
                n += 1;
            }
        }
        for s in n..LANES {
            (na[s], nv[s], nx[s]) = (na[0], nv[0], nx[0]);
        }
        self.open = n;
        (self.a, self.v, self.hint) = (na, nv, nx);
    }
}

/// The SIMD sampler of an isothermal plan with scheme `S`.
pub struct IsoLanes<'p, S> {
    plan: PoreRun<'p>,
    layout: Layout,
    scheme: PhantomData<S>,
}

impl<'p, S: Widths> IsoLanes<'p, S> {
    pub fn new(plan: PoreRun<'p>, layout: Layout) -> Self {
        IsoLanes {
            plan,
            layout,
            scheme: PhantomData,
        }
    }
}

/// Event index of collapse in the layout.
pub const COLLAPSE: usize = 0;

impl<S: Widths> Sampler for IsoLanes<'_, S> {
    fn layout(&self) -> &Layout {
        &self.layout
    }

    /// A frozen collapsed pore sits at (a_min, 0) exactly.
    fn atoms(&self, k: usize, var: usize) -> Vec<f64> {
        let m = self.plan.model;
        let counter = matches!(self.plan.vars[var], Var::Steps | Var::Rejected);
        if self.plan.collapsed == Collapsed::Freeze && !counter {
            vec![m.observe(
                m.collapse_radius(),
                0.0,
                self.plan.grid.pressure[k],
                self.plan.vars[var],
            )]
        } else {
            Vec::new()
        }
    }

    fn simulate(&self, first: u64, count: u64, rec: &mut Recorder<'_>) -> Result<()> {
        S::dispatch(Leaf::<S> {
            plan: &self.plan,
            first,
            count,
            rec,
            scheme: PhantomData,
        })
    }
}

/// The paths `first..first + count` of a leaf, as one dispatched kernel.
struct Leaf<'a, 'p, 'r, S> {
    plan: &'a PoreRun<'p>,
    first: u64,
    count: u64,
    rec: &'a mut Recorder<'r>,
    scheme: PhantomData<S>,
}

impl<S: Widths> Kernel for Leaf<'_, '_, '_, S> {
    type Output = Result<()>;

    #[inline(always)]
    fn run<const W: usize>(self) -> Result<()> {
        for (p, lanes) in groups(self.first, self.count, LANES) {
            simulate_group::<S, W>(self.plan, p, lanes, self.rec)?;
        }
        Ok(())
    }
}

/// A scheme stepping `Pack<W>` lanes for every W (each scheme is written
/// over any `Real`; a bound cannot say "for every W", this trait does), and
/// the dispatcher its kernel runs through.
pub trait Widths: Scheme<PoreIso> {
    fn step_lanes<const W: usize>(
        model: &PoreIso,
        s: &State<Pack<W>>,
        ws: &mut Stages<PoreIso, Pack<W>>,
        k: Step<Pack<W>, Pack<W>>,
    );
    fn dispatch<K: Kernel>(k: K) -> K::Output;
}

// Each scheme's copies in a module of its own (`$m`), so that each is
// optimised in a codegen unit of its own (see `simd::copies`): one unit held
// all sixteen and was the release build's critical path.
macro_rules! widths {
    ($($s:ty => $m:ident),*) => {$(
        mod $m {
            crate::simd::copies!(pub(super) fn dispatch_wide);
        }
        impl Widths for $s {
            #[inline(always)]
            fn step_lanes<const W: usize>(
                model: &PoreIso,
                s: &State<Pack<W>>,
                ws: &mut Stages<PoreIso, Pack<W>>,
                k: Step<Pack<W>, Pack<W>>,
            ) {
                <$s as Scheme<PoreIso, Pack<W>>>::step_into(model, s, ws, k)
            }
            #[inline]
            fn dispatch<K: Kernel>(k: K) -> K::Output {
                $m::dispatch_wide(k)
            }
        }
    )*};
}
widths!(Euler => euler, Heun => heun, Implicit => implicit, Platen15 => platen);

/// Inlined into the dispatched kernel, so compiled for its instruction set.
#[inline(always)]
fn simulate_group<S: Widths, const W: usize>(
    plan: &PoreRun,
    first: u64,
    lanes: usize,
    rec: &mut Recorder<'_>,
) -> Result<()> {
    let model = plan.model;
    let a0 = model.a0;
    let a_min = model.collapse_radius();
    let stochastic = !plan.model.noise.is_none();
    let source = plan.brownian;
    let mut noise: Vec<PathBrownian> = (0..lanes)
        .map(|l| {
            PathBrownian::new(source, plan.seed, first + l as u64).with_substeps(plan.substeps)
        })
        .collect();
    // The step's buffers, reused: every step overwrites what it reads.
    let mut ws = Stages::<PoreIso, Pack<W>>::new(model);
    let rows = if stochastic {
        noise[0].stream_normals(S::NEEDS_AREA)
    } else {
        0
    };
    let mut g = Group {
        first,
        lanes,
        a: [a0; LANES],
        v: [0.0; LANES],
        hint: [f64::NAN; LANES],
        path: std::array::from_fn(|s| s),
        open: lanes,
        alive: std::array::from_fn(|l| l < lanes),
        counts: [Counts::default(); LANES],
        base_steps: 0,
        stopped_at: [u64::MAX; LANES],
        streams: (rows > 0).then(|| StreamLanes::new(noise.iter().map(|n| n.stream()))),
        rows,
    };
    let tol = plan.adaptive.filter(|t| t.max_level > 0);
    // Whether the paths' walks must know their last step (see `draw`).
    let book = tol.is_some() || plan.substeps != 1;
    let amin = Pack::<W>::splat(a_min);
    let thin = Pack::<W>::splat(model.thin_cube());
    if plan.grid.record_initial {
        record(plan, model, &g, 0, rec)?;
    }
    // The step's increments (and areas) by slot; slots past the open ones
    // keep finite values from earlier steps, masked off.
    let (mut z, mut area) = ([0.0; LANES], [0.0; LANES]);
    for (si, seg) in plan.grid.segments.iter().enumerate() {
        rec.check_cancel()?;
        if stochastic {
            for (l, n) in noise.iter_mut().enumerate() {
                if g.alive[l] {
                    n.start_segment(si, seg.h * seg.steps as f64, seg.steps);
                }
            }
        }
        for j in 0..seg.steps {
            if g.open == 0 {
                // Every path closed: the rest of the segment costs nothing.
                g.base_steps += seg.steps - j;
                break;
            }
            let t = seg.t0 + j as f64 * seg.h;
            let mut closed = false;
            // Every open lane's draw before any arithmetic: the branchy scalar
            // generator runs apart from the vector steps, and a vector of
            // increments is loaded long after its lanes were stored (loaded
            // at once, fresh scalar stores stall store forwarding).
            if stochastic {
                draw(
                    &mut g,
                    &mut noise,
                    seg,
                    (S::NEEDS_AREA, book),
                    (&mut z, &mut area),
                );
            }
            for q in 0..g.open.div_ceil(W) {
                let s0 = q * W;
                let open_q = g.mask::<W>(s0);
                let state = State {
                    a: Pack::load(&g.a, s0),
                    v: Pack::load(&g.v, s0),
                    hint: Pack::load(&g.hint, s0),
                };
                // Without the space-time integral (schemes that ignore it),
                // dz at its conditional mean h dw / 2.
                let dw = Pack::load(&z, s0);
                let dz = if S::NEEDS_AREA || tol.is_some() {
                    Pack::load(&area, s0)
                } else {
                    dw * Pack::splat(0.5 * seg.h)
                };
                S::step_lanes(
                    model,
                    &state,
                    &mut ws,
                    Step {
                        t,
                        h: seg.h,
                        dw,
                        dz,
                        load: seg.load,
                    },
                );
                let new = ws.hi;
                let too_coarse = match &tol {
                    Some(tol) => {
                        let lo = if S::EMBEDDED { ws.lo } else { new };
                        tol.weighted(state, new, lo).simd_gt(Pack::splat(1.0))
                    }
                    None => Pack::ZERO,
                };
                let exceptional = new.a.simd_le(amin)
                    | !new.a.is_finite()
                    | !new.v.is_finite()
                    | (new.a * new.a * new.a).simd_ge(thin)
                    | too_coarse;
                if (exceptional & open_q).none() {
                    open_q.select(new.a, state.a).store(&mut g.a, s0);
                    open_q.select(new.v, state.v).store(&mut g.v, s0);
                    open_q.select(new.hint, state.hint).store(&mut g.hint, s0);
                    continue;
                }
                // A collapse, a blow-up or (adaptive) a step too coarse in this
                // vector: settle it lane by lane.
                let mut new = [new.a, new.v, new.hint].map(|x| x.to_array());
                let coarse = too_coarse.to_array();
                let mut old = [state.a, state.v, state.hint].map(|x| x.to_array());
                let lanes = Lanes {
                    s0,
                    new: new.each_mut().map(|x| &mut x[..]),
                    coarse: &coarse,
                    old: old.each_mut().map(|x| &mut x[..]),
                };
                closed |= settle::<S>(plan, tol.as_ref(), &mut g, &mut noise, t, seg, lanes, rec)?;
                let [a, v, x] = old;
                Pack(a).store(&mut g.a, s0);
                Pack(v).store(&mut g.v, s0);
                Pack(x).store(&mut g.hint, s0);
            }
            if closed {
                g.compact();
            }
            g.base_steps += 1;
        }
        if let Some(k) = seg.record {
            record(plan, model, &g, k, rec)?;
        }
    }
    Ok(())
}

/// The Brownian increments (and with `with_area` the areas) of the group's
/// open slots over a step of `seg`, into `out`. A stream's normals are drawn
/// for all open slots at once (`StreamLanes`). With `book`, each path turns
/// its own into its increment on its walk, which an adaptive step's refiner
/// (or a run in halves) reads back; fixed steps read nothing back, so there
/// the rows become increments with no per-path bookkeeping, a vector product
/// (that bookkeeping was a fifth of iso-bench's kernel). Inlined: out of
/// line it cost iso-bench 2-4% per path-step.
#[inline(always)]
fn draw(
    g: &mut Group,
    noise: &mut [PathBrownian],
    seg: &Segment,
    (with_area, book): (bool, bool),
    out: (&mut [f64; LANES], &mut [f64; LANES]),
) {
    let (z, area) = out;
    let (h, sqrt_h) = (seg.h, seg.sqrt_h);
    let mut rows = [[0.0; LANES]; 4];
    if let Some(streams) = &mut g.streams {
        for row in &mut rows[..g.rows] {
            *row = streams.normals(g.open);
        }
        if !book {
            if with_area {
                for slot in 0..g.open {
                    let mut d = Drawn {
                        rows: &rows[..2],
                        lane: slot,
                        next: 0,
                    };
                    (z[slot], area[slot]) = stream_step_area(&mut d, h, sqrt_h);
                }
            } else {
                // `PathNoise::increment` of each slot's normal.
                for (z, x) in z.iter_mut().zip(&rows[0]) {
                    *z = sqrt_h * x;
                }
            }
            return;
        }
    }
    for slot in 0..g.open {
        let n = &mut noise[g.path[slot]];
        let mut d = Drawn {
            rows: &rows[..g.rows],
            lane: slot,
            next: 0,
        };
        // Without streams (a segment tree) there are no rows, and the tree's
        // leaves read none.
        if with_area {
            (z[slot], area[slot]) = n.increment_area_from(&mut d, h, sqrt_h);
        } else {
            z[slot] = n.increment_from(&mut d, h, sqrt_h);
        }
    }
}

/// One vector's lanes after a step: the new state (a, v, hint), which lanes
/// the controller found too coarse (all-ones bits), and the state before it,
/// which `settle` overwrites with each lane's settled state.
struct Lanes<'a> {
    s0: usize,
    new: [&'a mut [f64]; 3],
    coarse: &'a [f64],
    old: [&'a mut [f64]; 3],
}

/// Settle a vector lane by lane: retry the lanes too coarse on the halves of
/// their Brownian step, record collapses, refuse states that left the model.
/// Cold and scalar, so it stays out of line: compiled once per scheme, not
/// once per lane in every SIMD copy of the kernel (which made the release
/// build several times slower). True if a lane closed.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn settle<S: Widths>(
    plan: &PoreRun,
    tol: Option<&Tolerance>,
    g: &mut Group,
    noise: &mut [PathBrownian],
    t: f64,
    seg: &Segment,
    lanes: Lanes<'_>,
    rec: &mut Recorder<'_>,
) -> Result<bool> {
    let model = plan.model;
    let (a_min, first, s0) = (model.collapse_radius(), g.first, lanes.s0);
    let [na, nv, nx] = lanes.new;
    let [a, v, x] = lanes.old;
    let coarse = lanes.coarse;
    let mut closed = false;
    for i in 0..na.len() {
        if s0 + i >= g.open {
            continue;
        }
        let l = g.path[s0 + i];
        if let Some(tol) = tol {
            let outside = !(na[i] > a_min && nv[i].is_finite());
            if outside || coarse[i].to_bits() != 0 {
                // Retry on the halves of the same Brownian step.
                let c = &mut g.counts[l];
                c.rejected += 1;
                let before = c.accepted;
                let out = adaptive::advance::<S, PoreIso>(
                    model,
                    State {
                        a: a[i],
                        v: v[i],
                        hint: x[i],
                    },
                    t,
                    seg.h,
                    seg.load,
                    tol,
                    &mut noise[l].refiner(seg.h),
                    1,
                    c,
                );
                // The base step counts once below.
                c.accepted -= 1;
                debug_assert!(c.accepted >= before);
                if let Some(tc) = out.collapse {
                    closed = true;
                    g.alive[l] = false;
                    g.stopped_at[l] = g.base_steps + 1;
                    rec.event(first + l as u64, COLLAPSE, tc);
                    (a[i], v[i]) = (a_min, 0.0);
                    continue;
                }
                (na[i], nv[i], nx[i]) = (out.state.a, out.state.v, out.state.hint);
            }
        }
        if na[i] <= a_min {
            closed = true;
            g.stopped_at[l] = g.base_steps + 1;
            g.alive[l] = false;
            // The crossing time, linear in a over the step.
            let frac = ((a[i] - a_min) / (a[i] - na[i])).clamp(0.0, 1.0);
            rec.event(first + l as u64, COLLAPSE, t + frac * seg.h);
            (a[i], v[i]) = (a_min, 0.0);
        } else if na[i].is_finite()
            && nv[i].is_finite()
            && na[i] * na[i] * na[i] < model.thin_cube()
        {
            (a[i], v[i], x[i]) = (na[i], nv[i], nx[i]);
        } else {
            return Err(Error::NonFinite {
                path: first + l as u64,
                t: t + seg.h,
                what: unbounded(na[i], nv[i], model.thin_cube()),
                limit: plan.dt_limit,
            });
        }
    }
    Ok(closed)
}

/// Add the group's values at output k. A value that overflowed (a pore under
/// tension expands without bound in finite time) is an error, not a statistic.
/// Variable by variable, each formula in a loop of its own over the lanes
/// (inside one loop the compiler evaluated every formula for every value and
/// selected one, or switched on the variable per value); each cell still
/// gets its values in path order.
fn record(
    plan: &PoreRun,
    model: &PoreIso,
    g: &Group,
    k: usize,
    rec: &mut Recorder<'_>,
) -> Result<()> {
    let p = plan.grid.pressure[k];
    let n = g.lanes;
    // A collapsed pore is frozen at (a_min, 0).
    let (mut a, mut v) = ([model.collapse_radius(); LANES], [0.0; LANES]);
    for s in 0..g.open {
        (a[g.path[s]], v[g.path[s]]) = (g.a[s], g.v[s]);
    }
    let drop = plan.collapsed == Collapsed::Drop;
    for (vi, &var) in plan.vars.iter().enumerate() {
        let mut x = [0.0; LANES];
        fn each(x: &mut [f64; LANES], n: usize, f: impl Fn(usize) -> f64) {
            for (l, x) in x.iter_mut().enumerate().take(n) {
                *x = f(l);
            }
        }
        match var {
            Var::Steps => each(&mut x, n, |l| g.steps(l) as f64),
            Var::Rejected => each(&mut x, n, |l| g.counts[l].rejected as f64),
            Var::A => x = a,
            Var::V => x = v,
            Var::Alpha => each(&mut x, n, |l| model.distension(a[l])),
            _ => each(&mut x, n, |l| model.observe(a[l], v[l], p, var)),
        }
        let kept = |l: usize| !drop || g.alive[l];
        // All finite, the common case, in one pass without branches.
        let finite = x[..n].iter().fold(true, |ok, x| ok & x.is_finite());
        let bad = if finite {
            None
        } else {
            (0..n).find(|&l| kept(l) && !x[l].is_finite())
        };
        if let Some(l) = bad {
            return Err(Error::NonFinite {
                path: g.first + l as u64,
                t: plan.grid.times[k],
                what: format!(
                    "{} = {} at a = {:e} m, v = {:e} m/s: the pore grew without bound",
                    var.name(),
                    x[l],
                    a[l],
                    v[l]
                ),
                limit: plan.dt_limit,
            });
        }
        if !drop {
            rec.values_from(k, vi, g.first, &x[..n]);
            continue;
        }
        let mut items = [(0, 0.0); LANES];
        let mut m = 0;
        for l in (0..n).filter(|&l| kept(l)) {
            items[m] = (g.first + l as u64, x[l]);
            m += 1;
        }
        rec.values(k, vi, &items[..m]);
    }
    Ok(())
}

/// What a state that left the model is: not finite, or a shell thinner than
/// double precision resolves after unbounded growth under tension.
pub(crate) fn unbounded(a: f64, v: f64, thin_cube: f64) -> String {
    if a.is_finite() && v.is_finite() && a * a * a >= thin_cube {
        format!(
            "a = {a:e} m, v = {v:e} m/s: the shell is thinner than 2^-40 a, the pore grew \
             without bound under tension"
        )
    } else {
        format!("a = {a}, v = {v}")
    }
}
