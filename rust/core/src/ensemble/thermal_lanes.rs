//! Thermal pore paths (the nodal field) in SIMD lanes across paths: a group
//! of `LANES` consecutive paths steps in lock step, `W` per vector
//! (`Pack<W>`, the run-time dispatch of `crate::simd`), each point of the
//! field one vector of paths, so the field's sums are plain vector sums and
//! the melt-front test runs on all lanes at once.
//!
//! A base step a lane cannot take as it stands (one that crosses the
//! collapse radius, Tm or T_ign, that the step controller would refine, or
//! that leaves the model) goes to that path's own scalar step
//! (`PorePath::base_step`, the one-path sampler's code) from the lane's
//! state. The lanes do the scalar model's operations in its order (no FMA,
//! the same exp kernel, the sums in point order), so every path takes the
//! steps, locates the events and has the bits it has alone. Collapsed paths
//! leave the lanes; events are held back and recorded in path order.

use super::grid::Segment;
use super::pore_path::{IGNITION, MELTING, PathState, PorePath};
use super::pore_run::PoreRun;
use super::sampler::{Layout, Recorder, Sampler};
use crate::brownian::PathBrownian;
use crate::error::Result;
use crate::lanes::{Pack, Real, groups};
use crate::models::SecondOrder;
use crate::models::pore_energy::{PathModel, PoreState};
use crate::models::pore_thermal::{FieldNoise, PoreThermal, node_terms};
use crate::models::shell_grid::{Discretization, ENDS, PANEL};
use crate::simd::Kernel;
use crate::solvers::adaptive::Tolerance;
use crate::solvers::{Euler, Heun, Method, State};
use std::f64::consts::PI;

// This module's kernel copies, in its own codegen unit (`simd::copies`).
crate::simd::copies!(fn dispatch);

/// Paths per group: two vectors of 8 on AVX2, so that once half of them
/// have collapsed the other vector is no longer stepped.
const LANES: usize = 16;

/// The sampler of a thermal plan with the nodal field, in lanes.
pub struct ThermalLanes<'p> {
    path: PorePath<'p>,
    th: &'p PoreThermal,
    heun: bool,
}

impl<'p> ThermalLanes<'p> {
    /// Whether the lanes cover the plan: the nodal field (cells and the
    /// closed form stay on `PorePath`), a noise strength free of the field
    /// (the draft's sigma(T) is integrated over the points per path), and
    /// Euler or Heun steps, adaptive with Heun.
    pub fn covers(plan: &PoreRun, model: &PathModel) -> bool {
        let PathModel::Shells(th) = model else {
            return false;
        };
        let scheme = match plan.method {
            Method::Heun => true,
            Method::Euler => plan.adaptive.is_none(),
            _ => false,
        };
        scheme
            && th.cells.kind == Discretization::Nodes
            && th.cells.len() > 1
            && !matches!(th.noise, FieldNoise::DraftFd { .. })
    }

    /// The sampler of a plan that `covers` accepts.
    pub fn new(plan: PoreRun<'p>, model: &'p PathModel, layout: Layout) -> Self {
        let PathModel::Shells(th) = model else {
            unreachable!("ThermalLanes::covers accepts the nodal field only")
        };
        ThermalLanes {
            path: PorePath::new(plan, model, layout),
            th,
            heun: plan.method == Method::Heun,
        }
    }
}

impl Sampler for ThermalLanes<'_> {
    fn layout(&self) -> &Layout {
        Sampler::layout(&self.path)
    }

    fn atoms(&self, k: usize, var: usize) -> Vec<f64> {
        self.path.atoms(k, var)
    }

    fn simulate(&self, first: u64, count: u64, rec: &mut Recorder<'_>) -> Result<()> {
        rec.defer_events();
        let out = dispatch(Leaf {
            lanes: self,
            first,
            count,
            rec: &mut *rec,
        });
        rec.flush_events();
        out
    }
}

/// Up to `LANES` consecutive paths. Slot s < `open` holds path `path[s]`
/// (in path order); `st[l]` is path `first + l` as the scalar code keeps
/// it, up to date for a collapsed path and, for an open one, at the
/// slot's last `load`. No heat per slot: with a temperature field the
/// pore books no dissipated heat (`PoreState::heat` stays 0; the field holds it).
struct Group<'p> {
    first: u64,
    lanes: usize,
    path: [usize; LANES],
    open: usize,
    a: [f64; LANES],
    v: [f64; LANES],
    work: [f64; LANES],
    noise_work: [f64; LANES],
    /// Point i of slot s at `i * LANES + s` (K).
    temps: Vec<f64>,
    st: Vec<PathState<'p>>,
    noise: Vec<PathBrownian>,
    /// Scratch for the scalar steps.
    committed: PoreState,
}

impl Group<'_> {
    /// Slot s's state into its path's scalar state.
    fn load(&mut self, s: usize) {
        let st = &mut self.st[self.path[s]];
        (st.s.a, st.s.v, st.s.work) = (self.a[s], self.v[s], self.work[s]);
        st.s.noise_work = self.noise_work[s];
        for (i, t) in st.s.temps.iter_mut().enumerate() {
            *t = self.temps[i * LANES + s];
        }
        // The surface point's temperature at the end of the last step.
        st.t_surface = st.s.temps[0];
    }

    /// Path l's scalar state into slot s.
    fn store(&mut self, s: usize, l: usize) {
        let st = &self.st[l];
        (self.a[s], self.v[s], self.work[s]) = (st.s.a, st.s.v, st.s.work);
        self.noise_work[s] = st.s.noise_work;
        for (i, t) in st.s.temps.iter().enumerate() {
            self.temps[i * LANES + s] = *t;
        }
    }

    /// Move slot `from` to slot `to`.
    fn move_slot(&mut self, from: usize, to: usize) {
        self.path[to] = self.path[from];
        self.a[to] = self.a[from];
        self.v[to] = self.v[from];
        self.work[to] = self.work[from];
        self.noise_work[to] = self.noise_work[from];
        for i in 0..self.temps.len() / LANES {
            self.temps[i * LANES + to] = self.temps[i * LANES + from];
        }
    }

    /// Pack the open paths into the first slots, in path order; the freed
    /// slots copy the first open one (finite, so masked lanes cost what
    /// a live one does).
    fn compact(&mut self) {
        let mut n = 0;
        for s in 0..self.open {
            if self.st[self.path[s]].alive {
                if n != s {
                    self.move_slot(s, n);
                }
                n += 1;
            }
        }
        if n > 0 {
            for s in n..self.open {
                self.move_slot(0, s);
            }
        }
        self.open = n;
    }
}

/// One stage's rates of a vector of paths (`PoreEnergy::rates` of the
/// nodal field, lane by lane).
#[derive(Clone, Copy)]
struct Rates<const W: usize> {
    /// Drift of v (m/s^2), its noise gain (m s^-1.5), the friction
    /// capacity (m/s^2) and the stage's velocity (m/s).
    drift: Pack<W>,
    noise: Pack<W>,
    friction: Pack<W>,
    v: Pack<W>,
    /// a^2 v p (m^3 Pa/s), the power of P (W), M g (kg m s^-1.5).
    a2vp: Pack<W>,
    power: Pack<W>,
    gain: Pack<W>,
}

/// A vector's field at the step's start, predictor and corrector, and the
/// heating rates of the two stages (K, K/s), one `Pack` per point.
struct Buffers<const W: usize> {
    t0: Vec<Pack<W>>,
    lo: Vec<Pack<W>>,
    hi: Vec<Pack<W>>,
    q0: Vec<Pack<W>>,
    q1: Vec<Pack<W>>,
}

/// A vector's state (a, v, work, noise work) after a combination.
#[derive(Clone, Copy)]
struct Motion<const W: usize> {
    a: Pack<W>,
    v: Pack<W>,
    work: Pack<W>,
    noise_work: Pack<W>,
}

/// The paths `first..first + count` of a leaf, as one dispatched kernel.
struct Leaf<'a, 'p, 'r> {
    lanes: &'a ThermalLanes<'p>,
    first: u64,
    count: u64,
    rec: &'a mut Recorder<'r>,
}

impl Kernel for Leaf<'_, '_, '_> {
    type Output = Result<()>;

    #[inline(always)]
    fn run<const W: usize>(self) -> Result<()> {
        let n = self.lanes.th.cells.len();
        let blank = || vec![Pack::<W>::ZERO; n];
        let mut buf = Buffers {
            t0: blank(),
            lo: blank(),
            hi: blank(),
            q0: blank(),
            q1: blank(),
        };
        for (p, lanes) in groups(self.first, self.count, LANES) {
            let mut g = self.lanes.group(p, lanes);
            self.lanes.simulate_group::<W>(&mut g, &mut buf, self.rec)?;
        }
        Ok(())
    }
}

impl<'p> ThermalLanes<'p> {
    /// Paths [first, first + lanes) at rest, each with its own noise.
    #[inline(never)]
    fn group(&self, first: u64, lanes: usize) -> Group<'p> {
        let plan = &self.path.plan;
        let st: Vec<PathState<'p>> = (0..lanes).map(|_| self.path.start()).collect();
        let noise = (0..lanes)
            .map(|l| {
                PathBrownian::new(plan.brownian, plan.seed, first + l as u64)
                    .with_substeps(plan.substeps)
            })
            .collect();
        let n = self.th.cells.len();
        let committed = st[0].s.clone();
        let mut g = Group {
            first,
            lanes,
            path: std::array::from_fn(|s| s.min(lanes - 1)),
            open: lanes,
            a: [0.0; LANES],
            v: [0.0; LANES],
            work: [0.0; LANES],
            noise_work: [0.0; LANES],
            temps: vec![0.0; n * LANES],
            st,
            noise,
            committed,
        };
        for s in 0..LANES {
            g.store(s, s.min(lanes - 1));
        }
        g
    }

    /// Every path of the group at output k, in path order.
    #[inline(never)]
    fn record(&self, g: &mut Group<'p>, k: usize, rec: &mut Recorder<'_>) -> Result<()> {
        for s in 0..g.open {
            g.load(s);
        }
        for l in 0..g.lanes {
            self.path.record(g.first + l as u64, &g.st[l], k, rec)?;
        }
        Ok(())
    }

    /// Slot s's base step as its path takes it alone, from the slot's state
    /// (the lanes left it there). True if the path closed.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn redo(
        &self,
        g: &mut Group<'p>,
        s: usize,
        step: (f64, f64),
        seg: &Segment,
        tol: Option<Tolerance>,
        rec: &mut Recorder<'_>,
    ) -> Result<bool> {
        g.load(s);
        let l = g.path[s];
        let path = g.first + l as u64;
        let (st, noise, committed) = (&mut g.st[l], &g.noise[l], &mut g.committed);
        if self.heun {
            self.path
                .base_step::<Heun>(path, st, committed, seg, noise, step, tol, rec)?;
        } else {
            self.path
                .base_step::<Euler>(path, st, committed, seg, noise, step, tol, rec)?;
        }
        if !g.st[l].alive {
            return Ok(true);
        }
        g.store(s, l);
        Ok(false)
    }

    /// The panels of `tp` (one `Pack` per node) that hold the melt front in
    /// the lanes `split`: their split integrals, lane by lane, into `fric`.
    #[inline(never)]
    fn melt_front<const W: usize>(
        &self,
        p: usize,
        tp: &[Pack<W>],
        a3: Pack<W>,
        split: Pack<W>,
        fric: Pack<W>,
    ) -> Pack<W> {
        let (mut f, split, a3) = (fric.to_array(), split.to_array(), a3.to_array());
        for l in 0..W {
            if split[l].to_bits() != 0 {
                let t: [f64; PANEL] = std::array::from_fn(|k| tp[k].0[l]);
                f[l] += self.th.melt_front_correction(p, &t, a3[l]);
            }
        }
        Pack(f)
    }

    /// `PoreEnergy::rates` of the nodal field at (a, v) and the points'
    /// temperatures `temps` (K) under p (Pa), the heating rates into
    /// `heating` (K/s): `PoreThermal::rates_and_mass` lane by lane.
    #[inline(always)]
    fn rates<const W: usize>(
        &self,
        (a, v, p): (Pack<W>, Pack<W>, f64),
        temps: &[Pack<W>],
        heating: &mut [Pack<W>],
    ) -> Rates<W> {
        let th = self.th;
        let (mat, cs, ws) = (&th.mat, &th.cells.centres, &th.cells.dm);
        let c = Pack::<W>::splat;
        let a3 = a * a * a;
        let rc = c(1.0 / (mat.rho * mat.cv));
        let a2v = a * a * v.abs();
        let (mut fric, mut visc) = (Pack::ZERO, Pack::ZERO);
        for i in 0..temps.len() {
            let t = temps[i];
            let eta = mat.viscosity_of(t);
            let (f, u, q) = node_terms(mat, t, eta, c(cs[i]), c(ws[i]), a3, a2v, rc);
            fric += f;
            visc += u;
            heating[i] = q;
        }
        // Y(T)'s kink at Tm: a panel across it is split there (scalar).
        let tm = c(mat.tm);
        for (p, tp) in temps[1..].chunks_exact(PANEL).enumerate() {
            let (mut lo, mut hi) = (Pack::ZERO, Pack::ZERO);
            for k in 0..PANEL {
                lo += c(ENDS[0][k]) * tp[k];
                hi += c(ENDS[1][k]) * tp[k];
            }
            let (mut any, mut all) = (
                lo.simd_ge(tm) | hi.simd_ge(tm),
                lo.simd_ge(tm) & hi.simd_ge(tm),
            );
            for t in tp {
                any = any | t.simd_ge(tm);
                all = all & t.simd_ge(tm);
            }
            let split = any & !all;
            if split.any() {
                fric = self.melt_front(p, tp, a3, split, fric);
            }
        }
        let pv = c(p);
        // The draft's int 2 T eta dr is not summed: `covers` leaves its noise to PorePath.
        let (f, mass) = th.field_forces(a, v, pv, (fric, visc, Pack::ZERO));
        Rates {
            drift: f.drift(v),
            noise: f.noise,
            friction: f.friction,
            v,
            a2vp: a * a * v * pv,
            power: c(-4.0 * PI) * a * a * v * pv,
            gain: mass * f.noise,
        }
    }

    /// One vector's base step (slots s0..s0 + W) by the lanes; the slots
    /// that need their path's own step are marked in `redo` and keep their
    /// state.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn step_vector<const W: usize>(
        &self,
        g: &mut Group<'p>,
        buf: &mut Buffers<W>,
        s0: usize,
        (t, seg): (f64, &Segment),
        dw: &[f64; LANES],
        tol: Option<&Tolerance>,
        redo: &mut [bool; LANES],
    ) {
        let n = buf.t0.len();
        let c = Pack::<W>::splat;
        let (h, half) = (c(seg.h), c(0.5));
        let x = Motion {
            a: Pack::load(&g.a, s0),
            v: Pack::load(&g.v, s0),
            work: Pack::load(&g.work, s0),
            noise_work: Pack::load(&g.noise_work, s0),
        };
        for i in 0..n {
            buf.t0[i] = Pack::load(&g.temps, i * LANES + s0);
        }
        let dw = Pack::load(dw, s0);
        let (p0, p1) = (seg.load.at(t), seg.load.at(t + seg.h));
        let r0 = self.rates((x.a, x.v, p0), &buf.t0, &mut buf.q0);
        // The Euler predictor (PoreEnergy::combine with one stage).
        let v = (x.v + r0.drift * h + r0.noise * dw).coulomb(r0.friction * h);
        let lo = Motion {
            a: x.a + r0.v * h,
            v,
            work: x.work + r0.power * h,
            noise_work: x.noise_work + r0.gain * half * (x.v + v) * dw,
        };
        for i in 0..n {
            buf.lo[i] = buf.t0[i] + buf.q0[i] * h;
        }
        let amin = c(self.path.plan.model.a_min);
        let mut bad = !lo.a.simd_gt(amin);
        let hi = if self.heun {
            let r1 = self.rates((lo.a, lo.v, p1), &buf.lo, &mut buf.q1);
            let sum = |f: fn(&Rates<W>) -> Pack<W>| half * (f(&r0) + f(&r1));
            let v = (x.v + sum(|r| r.drift) * h + sum(|r| r.noise) * dw)
                .coulomb(sum(|r| r.friction) * h);
            for i in 0..n {
                buf.hi[i] = buf.t0[i] + half * (buf.q0[i] + buf.q1[i]) * h;
            }
            Motion {
                a: x.a + sum(|r| r.v) * h,
                v,
                work: x.work + c(-4.0 * PI) * sum(|r| r.a2vp) * h,
                noise_work: x.noise_work + sum(|r| r.gain) * half * (x.v + v) * dw,
            }
        } else {
            buf.hi.copy_from_slice(&buf.lo);
            lo
        };
        // What the scalar path would not take as one plain step: the
        // collapse radius, a state the model cannot hold, Tm or T_ign.
        let thin = c(self.path.plan.model.thin_cube());
        bad = bad
            | !hi.a.simd_gt(amin)
            | !hi.a.is_finite()
            | !hi.v.is_finite()
            | !(hi.a * hi.a * hi.a).simd_lt(thin);
        let (melt, ign) = self.thresholds::<W>(g, s0);
        bad = bad | buf.hi[0].simd_ge(melt) | buf.hi[0].simd_ge(ign);
        let mut at_min = [false; W];
        if let Some(tol) = tol {
            let e = tol
                .weighted(
                    State::at(x.a, x.v),
                    State::at(hi.a, hi.v),
                    State::at(lo.a, lo.v),
                )
                .to_array();
            // The field's embedded error, folded as f64::max does.
            let mut gap = Pack::ZERO;
            for i in 0..n {
                let d = (buf.hi[i] - buf.lo[i]).abs() / buf.hi[i].abs();
                gap = d.simd_gt(gap).select(d, gap);
            }
            let gap = (gap / c(tol.rtol)).to_array();
            let mut refine = [0.0; W];
            for l in 0..W.min(g.open.saturating_sub(s0)) {
                let e = f64::max(e[l], gap[l]);
                let deepest = if e.is_infinite() {
                    let levels = g.noise[g.path[s0 + l]].refine_levels();
                    levels.max(tol.max_level)
                } else {
                    tol.max_level
                };
                if e.is_nan() || (e > 1.0 && deepest > 0) {
                    refine[l] = f64::from_bits(u64::MAX);
                }
                at_min[l] = e > 1.0;
            }
            bad = bad | Pack(refine);
        }
        let bad = bad.to_array();
        let mut keep = [0.0; W];
        for l in 0..W.min(g.open.saturating_sub(s0)) {
            let s = s0 + l;
            if bad[l].to_bits() != 0 {
                redo[s] = true;
                continue;
            }
            keep[l] = f64::from_bits(u64::MAX);
            let counts = &mut g.st[g.path[s]].counts;
            counts.accepted += 1;
            counts.at_min += u64::from(at_min[l]);
        }
        let keep = Pack(keep);
        keep.select(hi.a, x.a).store(&mut g.a, s0);
        keep.select(hi.v, x.v).store(&mut g.v, s0);
        keep.select(hi.work, x.work).store(&mut g.work, s0);
        keep.select(hi.noise_work, x.noise_work)
            .store(&mut g.noise_work, s0);
        for i in 0..n {
            keep.select(buf.hi[i], buf.t0[i])
                .store(&mut g.temps, i * LANES + s0);
        }
    }

    /// Per lane of the vector at s0, the surface temperatures (K) that
    /// would be a first crossing of Tm and of T_ign (NaN: none left).
    #[inline(always)]
    fn thresholds<const W: usize>(&self, g: &Group, s0: usize) -> (Pack<W>, Pack<W>) {
        let (mut melt, mut ign) = ([f64::NAN; W], [f64::NAN; W]);
        for l in 0..W.min(g.open.saturating_sub(s0)) {
            let reached = g.st[g.path[s0 + l]].reached;
            if !reached[MELTING] {
                melt[l] = self.th.mat.tm;
            }
            if let (false, Some(thr)) = (reached[IGNITION], self.path.plan.t_ign) {
                ign[l] = thr;
            }
        }
        (Pack(melt), Pack(ign))
    }

    /// A group from rest to the last output, the scalar steps where lanes
    /// cannot take them.
    #[inline(always)]
    fn simulate_group<const W: usize>(
        &self,
        g: &mut Group<'p>,
        buf: &mut Buffers<W>,
        rec: &mut Recorder<'_>,
    ) -> Result<()> {
        let plan = &self.path.plan;
        let stochastic = plan.paths > 1 || !plan.noise_free;
        let tol = self.path.tolerance();
        if plan.grid.record_initial {
            self.record(g, 0, rec)?;
        }
        for (si, seg) in plan.grid.segments.iter().enumerate() {
            rec.check_cancel()?;
            if stochastic {
                for (n, st) in g.noise.iter_mut().zip(&g.st) {
                    if st.alive {
                        n.start_segment(si, seg.h * seg.steps as f64, seg.steps);
                    }
                }
            }
            for j in 0..seg.steps {
                if g.open == 0 {
                    break;
                }
                let t = seg.t0 + j as f64 * seg.h;
                let mut dw = [0.0; LANES];
                if stochastic {
                    for (s, dw) in dw.iter_mut().enumerate().take(g.open) {
                        *dw = g.noise[g.path[s]].increment(seg.h, seg.sqrt_h);
                    }
                }
                let mut redo = [false; LANES];
                for q in 0..g.open.div_ceil(W) {
                    self.step_vector::<W>(g, buf, q * W, (t, seg), &dw, tol.as_ref(), &mut redo);
                }
                let mut closed = false;
                for s in 0..g.open {
                    if redo[s] {
                        closed |= self.redo(g, s, (t, dw[s]), seg, tol, rec)?;
                    }
                }
                if closed {
                    g.compact();
                }
            }
            if let Some(k) = seg.record {
                self.record(g, k, rec)?;
            }
        }
        Ok(())
    }
}
