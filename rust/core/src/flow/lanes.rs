//! The flow rule's hot loop in SIMD lanes: W consecutive paths of a leaf
//! stepped in lock step by Euler-Maruyama on fixed steps, one path per lane,
//! the symmetric tensors as their six Voigt components. A leaf is one
//! `simd::dispatch` kernel, so the lanes are `Pack<W>` compiled for the
//! CPU's instruction set (W = 8 on AVX2): measured about 16 %
//! less time per path-step on j2-creep than `wide`'s f64x4 in the baseline
//! build. Loops over the six components, not `array::map` or `from_fn`,
//! which were left out of line and so ran the baseline code.
//!
//! Every formula repeats the scalar code's operations in its order (nalgebra
//! sums a 3x3 dot product over the nine entries column by column, a squared
//! norm column by column; a scalar times the identity adds a signed zero off
//! the diagonal), with no FMA, so a path's bits are those of the scalar step
//! (`models::flow`) whatever lane it sits in. Values are recorded per output
//! in path order and the yield events after the group, in path order, as the
//! scalar sampler does. Implicit and adaptive steps keep the scalar path.

use super::plan::FlowPlan;
use super::sampler::{EVENT_YIELD, Track, finite_state, value};
use super::solver::{FlowMethod, FlowModel, State};
use super::tensor::{Sym, from_voigt};
use crate::brownian::{BrownianKind, PathBrownian, PathNoise, StreamLanes, component_seed};
use crate::ensemble::Recorder;
use crate::error::{Error, Result};
use crate::lanes::{Pack, groups};
use crate::models::flow::loading::{Control, Elastic};
use crate::models::flow::noise::{FlowNoise, Gating, Strength, Structure};
use crate::models::flow::potential::Potential;
use crate::models::flow::yield_surface::{APEX_TOL, YieldSurface};
use crate::simd;

// This module's kernel copies, in its own codegen unit (`simd::copies`).
crate::simd::copies!(fn dispatch);

/// A symmetric tensor of a lane group in Voigt order [xx, yy, zz, yz, xz, xy].
type T6<const W: usize> = [Pack<W>; 6];

const SQRT_2_3: f64 = 0.816_496_580_927_726;
const HALF_SQRT: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Whether a plan's paths run in lanes: Euler on fixed steps (stream or
/// tree increments, plain or as Richardson halves).
pub fn eligible(plan: &FlowPlan) -> bool {
    plan.lanes && plan.method == FlowMethod::Euler && plan.adaptive.is_none()
}

#[inline(always)]
fn splat<const W: usize>(x: f64) -> Pack<W> {
    Pack::splat(x)
}

#[inline(always)]
fn zero6<const W: usize>() -> T6<W> {
    [splat(0.0); 6]
}

/// f of each component. An explicit loop: `array::map` and `from_fn` of a
/// `[Pack<8>; 6]` were left out of line, so they ran the baseline code.
#[inline(always)]
fn map6<const W: usize>(a: &T6<W>, f: impl Fn(Pack<W>) -> Pack<W>) -> T6<W> {
    let mut o = *a;
    for x in &mut o {
        *x = f(*x);
    }
    o
}

/// f of each pair of components (an explicit loop, as `map6`).
#[inline(always)]
fn zip6<const W: usize>(a: &T6<W>, b: &T6<W>, f: impl Fn(Pack<W>, Pack<W>) -> Pack<W>) -> T6<W> {
    let mut o = *a;
    for (x, y) in o.iter_mut().zip(b) {
        *x = f(*x, *y);
    }
    o
}

#[inline(always)]
fn add<const W: usize>(a: &T6<W>, b: &T6<W>) -> T6<W> {
    zip6(a, b, |x, y| x + y)
}

#[inline(always)]
fn sub<const W: usize>(a: &T6<W>, b: &T6<W>) -> T6<W> {
    zip6(a, b, |x, y| x - y)
}

#[inline(always)]
fn scale<const W: usize>(c: Pack<W>, a: &T6<W>) -> T6<W> {
    map6(a, |x| c * x)
}

#[inline(always)]
fn select<const W: usize>(mask: Pack<W>, a: &T6<W>, b: &T6<W>) -> T6<W> {
    zip6(a, b, |x, y| mask.select(x, y))
}

/// tr(a), as `tensor::trace`.
#[inline(always)]
fn trace<const W: usize>(a: &T6<W>) -> Pack<W> {
    a[0] + a[1] + a[2]
}

/// a : b as nalgebra's `dot` on the 3x3 matrices: from 0, column-major.
#[inline(always)]
fn ddot<const W: usize>(a: &T6<W>, b: &T6<W>) -> Pack<W> {
    splat(0.0)
        + a[0] * b[0]
        + a[5] * b[5]
        + a[4] * b[4]
        + a[5] * b[5]
        + a[1] * b[1]
        + a[3] * b[3]
        + a[4] * b[4]
        + a[3] * b[3]
        + a[2] * b[2]
}

/// |a|^2 as nalgebra's `norm_squared`: each column's three squares, then
/// the columns.
#[inline(always)]
fn norm_sq<const W: usize>(a: &T6<W>) -> Pack<W> {
    let c0 = a[0] * a[0] + a[5] * a[5] + a[4] * a[4];
    let c1 = a[5] * a[5] + a[1] * a[1] + a[3] * a[3];
    let c2 = a[4] * a[4] + a[3] * a[3] + a[2] * a[2];
    c0 + c1 + c2
}

/// a + c I as nalgebra adds `c * identity()`: c * 0 (a signed zero) off the
/// diagonal.
#[inline(always)]
fn plus_iso<const W: usize>(a: &T6<W>, c: Pack<W>) -> T6<W> {
    let off = c * splat(0.0);
    [
        a[0] + c,
        a[1] + c,
        a[2] + c,
        a[3] + off,
        a[4] + off,
        a[5] + off,
    ]
}

#[inline(always)]
fn minus_iso<const W: usize>(a: &T6<W>, c: Pack<W>) -> T6<W> {
    let off = c * splat(0.0);
    [
        a[0] - c,
        a[1] - c,
        a[2] - c,
        a[3] - off,
        a[4] - off,
        a[5] - off,
    ]
}

/// The deviator, as `tensor::deviator` (the diagonal minus the mean).
#[inline(always)]
fn deviator<const W: usize>(a: &T6<W>) -> T6<W> {
    let m = trace(a) / splat(3.0);
    [a[0] - m, a[1] - m, a[2] - m, a[3], a[4], a[5]]
}

fn voigt(t: &Sym) -> [f64; 6] {
    super::tensor::to_voigt(t)
}

fn splat6<const W: usize>(t: &Sym) -> T6<W> {
    let v = voigt(t);
    let mut o = zero6();
    for (x, y) in o.iter_mut().zip(v) {
        *x = splat(y);
    }
    o
}

/// C : e, as `Elastic::stress`.
#[inline(always)]
fn elastic_stress<const W: usize>(el: &Elastic, e: &T6<W>) -> T6<W> {
    plus_iso(
        &scale(splat(2.0 * el.g), &deviator(e)),
        splat(el.k) * trace(e),
    )
}

/// The drift at one state: f, lambda, dg/dtau and its norm.
#[derive(Clone, Copy)]
struct Drift<const W: usize> {
    f: Pack<W>,
    lam: Pack<W>,
    n: T6<W>,
    n_norm: Pack<W>,
}

/// The state of a lane group (as `models::flow::State`).
#[derive(Clone, Copy)]
struct Paths<const W: usize> {
    eps_p: T6<W>,
    eps: T6<W>,
    tau: T6<W>,
    kappa: Pack<W>,
    w_p: Pack<W>,
}

impl<const W: usize> Paths<W> {
    /// Lane i as the scalar state.
    fn lane(&self, i: usize) -> State {
        let pick = |t: &T6<W>| from_voigt(t.map(|x| x.to_array()[i]));
        State {
            eps_p: pick(&self.eps_p),
            eps: pick(&self.eps),
            tau: pick(&self.tau),
            kappa: self.kappa.to_array()[i],
            w_p: self.w_p.to_array()[i],
        }
    }
}

/// The model's constants for the lane step.
struct Kernel<'a> {
    m: &'a FlowModel,
    noise: Option<FlowNoise>,
}

impl Kernel<'_> {
    /// f (Pa) and dg/dtau from the invariants of tau, as
    /// `Invariants::of`, `value_of` and `gradient_of`.
    #[inline(always)]
    fn drift<const W: usize>(&self, tau: &T6<W>, kappa: Pack<W>) -> Drift<W> {
        let i1 = trace(tau);
        let m = i1 / splat(3.0);
        let s = [tau[0] - m, tau[1] - m, tau[2] - m, tau[3], tau[4], tau[5]];
        let j2 = splat(0.5) * norm_sq(&s);
        let sqrt_j2 = j2.sqrt();
        let apex =
            j2.simd_le(splat(APEX_TOL * APEX_TOL) * norm_sq(tau)) | sqrt_j2.simd_eq(splat(0.0));
        let two = splat(2.0) * sqrt_j2;
        let d = select(apex, &zero6(), &map6(&s, |x| x / two));
        let sqrt3 = splat(3.0_f64.sqrt());
        let (f, grad) = match self.m.yield_surface {
            YieldSurface::VonMises { sigma_y, h } => (
                sqrt3 * sqrt_j2 - (splat(sigma_y) + splat(h) * kappa),
                scale(sqrt3, &d),
            ),
            YieldSurface::DruckerPrager { alpha, k, h } => (
                sqrt_j2 + splat(alpha) * i1 - (splat(k) + splat(h) * kappa),
                plus_iso(&d, splat(alpha)),
            ),
        };
        let n = match self.m.potential {
            Potential::Associated => grad,
            Potential::DruckerPrager { beta } => plus_iso(&d, splat(beta)),
        };
        Drift {
            f,
            lam: self.rate(f),
            n,
            n_norm: norm_sq(&n).sqrt(),
        }
    }

    /// f alone (the yield check), as `YieldSurface::value`.
    #[inline(always)]
    fn f<const W: usize>(&self, tau: &T6<W>, kappa: Pack<W>) -> Pack<W> {
        self.drift(tau, kappa).f
    }

    /// Mark the lanes of `at` still NaN whose state yields (f >= 0) with
    /// time t (s); how many were marked.
    #[inline(always)]
    fn yields<const W: usize>(&self, s: &Paths<W>, t: f64, at: &mut [f64; W]) -> usize {
        let f = self.f(&s.tau, s.kappa).to_array();
        let mut marked = 0;
        for (y, fi) in at.iter_mut().zip(f) {
            if y.is_nan() && fi >= 0.0 {
                *y = t;
                marked += 1;
            }
        }
        marked
    }

    /// lambda (1/s), as `Perzyna::rate`.
    #[inline(always)]
    fn rate<const W: usize>(&self, f: Pack<W>) -> Pack<W> {
        let p = &self.m.perzyna;
        if p.m == 1.0 {
            f.simd_le(splat(0.0))
                .select(splat(0.0), f / splat(p.f_ref * p.eta_v))
        } else {
            Pack(f.to_array().map(|x| p.rate(x)))
        }
    }

    /// sigma_xi times the gate, as `FlowModel::noise_gain`.
    #[inline(always)]
    fn gain<const W: usize>(&self, nz: &FlowNoise, d: &Drift<W>, t: f64) -> Pack<W> {
        let strength = splat(match nz.strength {
            Strength::Constant { sigma } => sigma,
            Strength::StressRate { .. } => nz.strength(self.m.control.stress_rate(t)),
        });
        let gate = match nz.gating {
            Gating::Always => splat(1.0),
            Gating::Yielding => d.f.simd_ge(splat(0.0)).select(splat(1.0), splat(0.0)),
            Gating::Rate { lambda_ref } => (d.lam / splat(lambda_ref)).sqrt(),
        };
        strength * gate
    }

    /// gain dW, as `FlowModel::noise_increment` and `FlowNoise::increment`.
    #[inline(always)]
    fn noise<const W: usize>(&self, d: &Drift<W>, t: f64, dw: &T6<W>) -> T6<W> {
        let Some(nz) = &self.noise else {
            return zero6();
        };
        let gain = self.gain(nz, d, t);
        let h = splat(HALF_SQRT);
        let w = [dw[0], dw[1], dw[2], h * dw[3], h * dw[4], h * dw[5]];
        let inc = match nz.structure {
            Structure::Isotropic => w,
            Structure::Deviatoric => minus_iso(&w, trace(&w) / splat(3.0)),
            Structure::NormalPlane => {
                let n2 = ddot(&d.n, &d.n);
                let a = ddot(&d.n, &w) / n2;
                select(n2.simd_gt(splat(0.0)), &sub(&w, &scale(a, &d.n)), &w)
            }
        };
        // `gain != 0.0` (true for NaN).
        let on = !gain.simd_eq(splat(0.0));
        select(on, &scale(gain, &inc), &zero6())
    }

    /// One Euler step from s (drift `d` at s) over [t, t + h].
    #[inline(always)]
    fn step<const W: usize>(&self, s: &mut Paths<W>, d: &Drift<W>, t: f64, h: f64, dw: &T6<W>) {
        let mut inc = self.noise(d, t, dw);
        let plastic = d.lam.simd_gt(splat(0.0));
        let lh = d.lam * splat(h);
        inc = select(plastic, &add(&inc, &scale(lh, &d.n)), &inc);
        // The stage weight 1 multiplies the kappa increment exactly.
        let dk = splat(1.0) * (lh * splat(SQRT_2_3) * d.n_norm);
        s.kappa = plastic.select(s.kappa + dk, s.kappa);
        let t1 = t + h;
        s.w_p += ddot(&s.tau, &inc);
        s.eps_p = add(&s.eps_p, &inc);
        match &self.m.control {
            Control::Stress(p) => {
                s.tau = splat6(&p.at(t1));
                s.eps = s.eps_p;
            }
            Control::Strain { path, elastic } => {
                s.eps = splat6(&path.at(t1));
                s.tau = elastic_stress(elastic, &sub(&s.eps, &s.eps_p));
            }
            Control::Triaxial { rate, elastic, .. } => {
                let ez = splat(-rate * t1);
                let de_zz = (ez - s.eps[2]) - inc[2];
                s.tau[2] += splat(elastic.young()) * de_zz;
                let nu = splat(-elastic.poisson()) * de_zz;
                let mut de = inc;
                de[0] += nu;
                de[1] += nu;
                s.eps = add(&s.eps, &de);
                s.eps[2] = ez;
            }
        }
    }
}

/// The Wiener increments of a lane group: per lane, six components, each
/// keyed by (`component_seed(seed, c)`, path) as in the scalar sampler.
enum Source<const W: usize> {
    None,
    /// One stream normal per step: each component's streams of the group
    /// stepped together (the draws `PathBrownian` makes on the stream
    /// without substeps), and the group's paths.
    Stream(Box<[StreamLanes<W>; 6]>, usize),
    Brownian(Vec<[PathBrownian; 6]>),
}

impl<const W: usize> Source<W> {
    fn new(plan: &FlowPlan, first: u64, n: usize) -> Self {
        if plan.model.noise.is_none() {
            return Source::None;
        }
        let key = |l: usize, c: usize| (component_seed(plan.seed, c), first + l as u64);
        if plan.brownian == BrownianKind::Stream && plan.substeps == 1 {
            let lanes = std::array::from_fn(|c| {
                let paths: Vec<PathNoise> = (0..n)
                    .map(|l| {
                        let (seed, path) = key(l, c);
                        PathNoise::new(seed, path)
                    })
                    .collect();
                StreamLanes::new(paths.iter())
            });
            Source::Stream(Box::new(lanes), n)
        } else {
            Source::Brownian(
                (0..n)
                    .map(|l| {
                        std::array::from_fn(|c| {
                            let (seed, path) = key(l, c);
                            PathBrownian::new(plan.brownian, seed, path)
                                .with_substeps(plan.substeps)
                        })
                    })
                    .collect(),
            )
        }
    }

    fn start_segment(&mut self, index: usize, length: f64, steps: u64) {
        if let Source::Brownian(b) = self {
            for c in b.iter_mut().flatten() {
                c.start_segment(index, length, steps);
            }
        }
    }

    /// The next step's increments (s^0.5) into dw; lanes without a path
    /// keep 0.
    #[inline(always)]
    fn increments(&mut self, h: f64, sqrt_h: f64, dw: &mut T6<W>) {
        let mut z = [[0.0; W]; 6];
        match self {
            Source::None => return,
            Source::Stream(s, n) => {
                for (zc, c) in z.iter_mut().zip(s.iter_mut()) {
                    let drawn = c.normals(*n);
                    for (z, d) in zc.iter_mut().zip(drawn).take(*n) {
                        *z = sqrt_h * d;
                    }
                }
            }
            Source::Brownian(b) => {
                for (l, lane) in b.iter_mut().enumerate() {
                    for (zc, c) in z.iter_mut().zip(lane.iter_mut()) {
                        zc[l] = c.increment(h, sqrt_h);
                    }
                }
            }
        }
        for (d, z) in dw.iter_mut().zip(z) {
            *d = Pack(z);
        }
    }
}

/// Simulate paths [first, first + count) in groups of W (the SIMD width
/// this module's `dispatch` picks; an AVX-512 copy measured no faster on j2-creep,
/// so the flow rule has none), as one dispatched kernel.
pub fn simulate(plan: &FlowPlan, first: u64, count: u64, rec: &mut Recorder<'_>) -> Result<()> {
    dispatch(Leaf {
        plan,
        first,
        count,
        rec,
    })
}

struct Leaf<'a, 'r> {
    plan: &'a FlowPlan,
    first: u64,
    count: u64,
    rec: &'a mut Recorder<'r>,
}

impl simd::Kernel for Leaf<'_, '_> {
    type Output = Result<()>;

    #[inline(always)]
    fn run<const W: usize>(self) -> Result<()> {
        for (p, n) in groups(self.first, self.count, W) {
            simulate_group::<W>(self.plan, p, n, self.rec)?;
        }
        Ok(())
    }
}

/// Up to `W` consecutive paths from `first`; lanes past `n` step a copy
/// of the start without noise and record nothing.
#[inline(always)]
fn simulate_group<const W: usize>(
    plan: &FlowPlan,
    first: u64,
    n: usize,
    rec: &mut Recorder<'_>,
) -> Result<()> {
    let m = &plan.model;
    let k = Kernel { m, noise: m.noise };
    let s0 = m.initial();
    let mut s = Paths {
        eps_p: splat6(&s0.eps_p),
        eps: splat6(&s0.eps),
        tau: splat6(&s0.tau),
        kappa: splat(s0.kappa),
        w_p: splat(s0.w_p),
    };
    let mut noise = Source::new(plan, first, n);
    let knots = if plan.windows.is_empty() {
        0
    } else {
        plan.knots.len()
    };
    let mut tracks: Vec<Track> = (0..n)
        .map(|_| Track {
            prev: Sym::zeros(),
            wk: vec![0.0; knots],
            counts: Default::default(),
        })
        .collect();
    // The first yield time of each lane (NaN: not yet; padding lanes never
    // count).
    let mut yield_at = [f64::NAN; W];
    yield_at[n..].fill(f64::NEG_INFINITY);
    let mut unyielded = n - k.yields(&s, 0.0, &mut yield_at);
    let emit =
        |kk: usize, s: &Paths<W>, tracks: &mut [Track], rec: &mut Recorder<'_>| -> Result<()> {
            let states: Vec<State> = (0..tracks.len()).map(|l| s.lane(l)).collect();
            if let Some(l) = states.iter().position(|st| !finite_state(st)) {
                return Err(Error::NonFinite {
                    path: first + l as u64,
                    t: plan.times[kk],
                    what: "plastic strain or stress".to_string(),
                    limit: plan.stability.dt_limit,
                });
            }
            // Variable by variable, the lanes' values of a cell go in at once.
            let mut items = [(0, 0.0); W];
            for (vi, &var) in plan.vars.iter().enumerate() {
                let mut m = 0;
                for (l, (st, tr)) in states.iter().zip(tracks.iter()).enumerate() {
                    if let Some(x) = value(plan, var, st, kk, tr) {
                        items[m] = (first + l as u64, x);
                        m += 1;
                    }
                }
                rec.values(kk, vi, &items[..m]);
            }
            for (tr, st) in tracks.iter_mut().zip(&states) {
                tr.prev = st.eps_p;
            }
            Ok(())
        };
    if plan.record_initial {
        emit(0, &s, &mut tracks, rec)?;
    }
    // The drift of the last state seen: it stands while the stress (and,
    // with hardening, kappa) does, as the scalar step's cache.
    let hardening = m.yield_surface.hardening() != 0.0;
    let mut cached: Option<(T6<W>, Pack<W>, Drift<W>)> = None;
    let mut dw = zero6();
    for (si, seg) in plan.segments.iter().enumerate() {
        rec.check_cancel()?;
        noise.start_segment(si, seg.h * seg.steps as f64, seg.steps);
        for i in 0..seg.steps {
            let t = seg.t0 + i as f64 * seg.h;
            noise.increments(seg.h, seg.sqrt_h, &mut dw);
            let d = match &cached {
                Some((tau, kappa, d))
                    if (0..6).all(|c| tau[c].simd_eq(s.tau[c]).all())
                        && (!hardening || kappa.simd_eq(s.kappa).all()) =>
                {
                    *d
                }
                _ => {
                    let d = k.drift(&s.tau, s.kappa);
                    cached = Some((s.tau, s.kappa, d));
                    d
                }
            };
            k.step(&mut s, &d, t, seg.h, &dw);
            if unyielded > 0 {
                unyielded -= k.yields(&s, t + seg.h, &mut yield_at);
            }
        }
        for tr in tracks.iter_mut() {
            tr.counts.accepted += seg.steps;
        }
        if !tracks[0].wk.is_empty() {
            let w = s.w_p.to_array();
            for (l, tr) in tracks.iter_mut().enumerate() {
                tr.wk[si] = w[l];
            }
        }
        if let Some(kk) = seg.record {
            emit(kk, &s, &mut tracks, rec)?;
        }
    }
    for (l, t) in yield_at.iter().take(n).enumerate() {
        if t.is_finite() {
            rec.event(first + l as u64, EVENT_YIELD, *t);
        }
    }
    Ok(())
}
