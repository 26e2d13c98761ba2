//! Thermal Carroll-Holt hollow sphere (MODEL.md section 1, after Nesterenko):
//! Y(T) and eta(T) vary across the shell, which is cut into N Lagrangian
//! cells in the solid-volume coordinate m = r^3 - a^3 (m^3, per 4 pi / 3).
//!
//! T is constant within a cell, so every integral over a cell is exact:
//!   w_i = int dm / (a^3 + m) = ln((a^3 + m_hi) / (a^3 + m_lo)),
//!   u_i = int dm / (a^3 + m)^2 = 1 / (a^3 + m_lo) - 1 / (a^3 + m_hi),
//! and with r'/r = a^2 a' / (a^3 + m):
//!   2 int s dr/r = (2/3) sum_i [Y_i sgn(-a') w_i - 6 eta_i a^2 a' u_i],
//!   dT_i/dt = [2 Y_i a^2 |a'| w_i + 12 eta_i a^4 a'^2 u_i] / (rho Cv dm_i).
//! The heat the cells gain is then exactly the power the stress integral
//! takes from the motion, so work = kinetic + heat holds to the time
//! discretisation alone.
//!
//! Cells are uniform in xi = ln(m + m_s), m_s = a_min^3: the heating rate
//! falls like (a^3 + m)^-2, so the hot layer at the surface (m ~ a^3) stays
//! resolved down to the collapse radius. This field is second order in N.
//!
//! The default field (`Discretization::Nodes`) is high order instead. With no
//! conduction every material point heats on its own, so the temperatures at
//! the 4-point Gauss-Legendre nodes of panels uniform in xi follow the
//! pointwise ODE exactly, and only the integrals are approximated, by the
//! nodes' quadrature (weights omega_j in m):
//!   w_j = omega_j / (a^3 + m_j),  u_j = omega_j / (a^3 + m_j)^2,
//!   dT_j/dt = [2 Y_j a^2 |a'| / (a^3 + m_j) + 12 eta_j a^4 a'^2 / (a^3 + m_j)^2] / (rho Cv).
//! The same sums give the heat, so the balance still closes exactly in the
//! semi-discrete system. One more node sits on the pore surface (m = 0,
//! weight 0): T_surface is its temperature, not an extrapolation.

use super::Forces;
use super::pore_iso::PoreIso;
pub use super::shell_grid::{Cells, Discretization, PANEL};
use super::shell_grid::{GL4, cubic};
use crate::lanes::{Lanes, Pack, Real, WIDTH};
use crate::noise::Spatial;
use crate::noise::structure;
use crate::simd::Kernel;

// This module's kernel copies, in its own codegen unit (`simd::copies`).
crate::simd::copies!(fn dispatch);

/// Temperature-dependent constants: Y(T) = Y1 (1 - T/Tm) clipped at 0,
/// eta(T) = eta_m exp[B (1/T - 1/Tm)].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ThermalMaterial {
    /// Solid density (kg/m^3).
    pub rho: f64,
    /// Specific heat (J/(kg K)).
    pub cv: f64,
    /// Cold yield stress (Pa).
    #[serde(rename = "Y1")]
    pub y1: f64,
    /// Melting temperature (K).
    #[serde(rename = "Tm")]
    pub tm: f64,
    /// Viscosity at Tm (Pa s); 0: rate-independent.
    pub eta_m: f64,
    /// Arrhenius constant (K).
    #[serde(rename = "B")]
    pub b: f64,
}

impl ThermalMaterial {
    /// Yield stress at T (K) (Pa).
    #[inline]
    pub fn yield_stress(&self, t: f64) -> f64 {
        (self.y1 * (1.0 - t / self.tm)).max(0.0)
    }

    /// Viscosity at T (K) (Pa s). The crate's exp kernel keeps the bits
    /// identical on every machine.
    #[inline]
    pub fn viscosity(&self, t: f64) -> f64 {
        if self.eta_m == 0.0 {
            0.0
        } else {
            self.eta_m * Real::exp(self.b * (1.0 / t - 1.0 / self.tm))
        }
    }

    /// Viscosity at temperatures of any lane type (Pa s), the same bits as
    /// `viscosity` lane by lane; inlined into each dispatched kernel copy.
    #[inline(always)]
    pub fn viscosity_of<R: Real>(&self, t: R) -> R {
        if self.eta_m == 0.0 {
            R::splat(0.0)
        } else {
            R::splat(self.eta_m)
                * Real::exp(R::splat(self.b) * (R::splat(1.0) / t - R::splat(1.0 / self.tm)))
        }
    }

    /// Viscosity of four cells at once (Pa s), the same bits as `viscosity`.
    #[inline]
    pub fn viscosity_lanes(&self, t: Lanes) -> Lanes {
        if self.eta_m == 0.0 {
            Lanes::splat(0.0)
        } else {
            Lanes::splat(self.eta_m)
                * Real::exp(
                    Lanes::splat(self.b) * (Lanes::splat(1.0) / t - Lanes::splat(1.0 / self.tm)),
                )
        }
    }

    /// Exponent k of the eta = 0 closed form T = Tm - (Tm - T0) (r/R)^k.
    pub fn closed_form_exponent(&self) -> f64 {
        2.0 * self.y1 / (self.rho * self.cv * self.tm)
    }
}

/// The noise strength, evaluated on the shell temperatures.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FieldNoise {
    None,
    Constant {
        sigma: f64,
        white: bool,
    },
    /// sigma^2 = c_fd sum_i 2 T_i eta_i dr_i + sigma_m^2.
    DraftFd {
        c_fd: f64,
        sigma_m: f64,
        white: bool,
    },
    /// gain^2 = 2 theta gamma / (16 pi^2 a^4) = 2 theta sum_i eta_i u_i / pi.
    Fdt {
        theta: f64,
    },
}

impl FieldNoise {
    /// From the plan's resolved noise (zero strengths already folded).
    pub fn new(n: &crate::noise::PlanNoise) -> Self {
        use crate::noise::Noise;
        match n.noise() {
            Noise::None => FieldNoise::None,
            Noise::Constant { sigma0, spatial } => FieldNoise::Constant {
                sigma: sigma0,
                white: spatial == Spatial::White,
            },
            Noise::DraftFd {
                c_fd,
                sigma_m,
                spatial,
            } => FieldNoise::DraftFd {
                c_fd,
                sigma_m,
                white: spatial == Spatial::White,
            },
            Noise::Fdt { theta } => FieldNoise::Fdt { theta },
        }
    }

    pub fn is_none(&self) -> bool {
        matches!(self, FieldNoise::None)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct PoreThermal {
    pub mat: ThermalMaterial,
    /// Initial temperature (K).
    pub t0: f64,
    /// Solid volume per 4 pi / 3 (m^3).
    pub vol: f64,
    pub a0: f64,
    pub a_min: f64,
    pub cells: Cells,
    pub noise: FieldNoise,
    /// The inertial and geometric part, with Y = eta = 0 and no noise.
    pub bare: PoreIso,
}

impl PoreThermal {
    pub fn new(
        mat: ThermalMaterial,
        t0: f64,
        vol: f64,
        a0: f64,
        a_min: f64,
        field: (Discretization, usize),
        noise: FieldNoise,
    ) -> Self {
        PoreThermal {
            mat,
            t0,
            vol,
            a0,
            a_min,
            cells: Cells::with(field.0, field.1, vol, a0, a_min),
            noise,
            bare: PoreIso::new(
                mat.rho,
                0.0,
                0.0,
                vol,
                a0,
                a_min,
                crate::noise::NoiseGain::None,
            ),
        }
    }

    /// Forces on (a, v) at temperatures `temps` (K) under pressure p (Pa);
    /// the cells' heating rates (K/s) go to `heating` (its old contents are
    /// dropped, its allocation kept: this runs every stage of every step).
    pub fn rates(
        &self,
        a: f64,
        v: f64,
        p: f64,
        temps: &[f64],
        heating: &mut Vec<f64>,
    ) -> Forces<f64> {
        self.rates_and_mass(a, v, p, temps, heating).0
    }

    /// `rates`, and the wall mass 4 pi a^2 / inv_m (kg) its geometry gives.
    pub fn rates_and_mass(
        &self,
        a: f64,
        v: f64,
        p: f64,
        temps: &[f64],
        heating: &mut Vec<f64>,
    ) -> (Forces<f64>, f64) {
        let sums = match self.cells.kind {
            Discretization::Cells => self.cell_sums(a, v, temps, heating),
            Discretization::Nodes => self.node_sums(a, v, temps, heating),
        };
        self.field_forces(a, v, p, sums)
    }

    /// The forces on (a, v) under p (Pa) from the field's sums (sum Y_j w_j,
    /// sum eta_j u_j, the draft's int 2 T eta dr), and the wall mass
    /// 4 pi a^2 / inv_m (kg): for one path, or lane by lane for paths in
    /// SIMD lanes (`ensemble::thermal_lanes`).
    #[inline(always)]
    pub fn field_forces<R: Real>(&self, a: R, v: R, p: R, sums: (R, R, R)) -> (Forces<R>, R) {
        let (fric, visc, fd) = sums;
        let c = R::splat;
        let shell = self.bare.shell(a);
        let base = self.bare.forces_at(&shell, a, v, p);
        let gain = match self.noise {
            FieldNoise::None => c(0.0),
            FieldNoise::Constant { sigma, white } => structure(white, c(sigma), a, shell.ln_ba),
            FieldNoise::DraftFd {
                c_fd,
                sigma_m,
                white,
            } => structure(
                white,
                Real::sqrt(c(c_fd) * fd + c(sigma_m * sigma_m)),
                a,
                shell.ln_ba,
            ),
            // gamma / (16 pi a^4) = sum eta_i u_i
            FieldNoise::Fdt { theta } => {
                Real::sqrt(c(2.0 * theta) * visc / c(std::f64::consts::PI))
            }
        };
        let forces = Forces {
            accel: base.accel,
            // 4 a^2 v sum eta_i u_i over rho a (1 - a/b)
            damping: c(4.0) * a * a * visc * shell.inv_m,
            friction: c(2.0 / 3.0) * fric * shell.inv_m,
            noise: -gain * shell.inv_m,
        };
        (forces, c(4.0 * std::f64::consts::PI) * a * a / shell.inv_m)
    }

    /// What both fields' sums need at (a, v).
    fn stage(&self, a: f64, v: f64) -> Stage {
        Stage {
            a3: a * a * a,
            rc: 1.0 / (self.mat.rho * self.mat.cv),
            a2v: a * a * v.abs(),
            draft: matches!(self.noise, FieldNoise::DraftFd { .. }),
        }
    }

    /// The field's sums at a nodal field: (sum Y_j w_j, sum eta_j u_j,
    /// int 2 T eta dr (K Pa s m)), heating rates into `heating`.
    fn node_sums(&self, a: f64, v: f64, temps: &[f64], heating: &mut Vec<f64>) -> (f64, f64, f64) {
        let Stage { a3, rc, a2v, draft } = self.stage(a, v);
        let (mut fric, visc, fd) = dispatch(NodeTerms {
            th: self,
            stage: Stage { a3, rc, a2v, draft },
            temps,
            heating,
        });
        // Y(T) has a kink at Tm: a panel across the melt front is split there
        // (on the panel's cubic T) so the quadrature keeps its order.
        for (p, tp) in temps[1..].chunks_exact(PANEL).enumerate() {
            let hot = tp.iter().filter(|&&t| t >= self.mat.tm).count();
            let (lo, hi) = (cubic(tp, -1.0), cubic(tp, 1.0));
            let ends = usize::from(lo >= self.mat.tm) + usize::from(hi >= self.mat.tm);
            if hot + ends == 0 || hot + ends == PANEL + 2 {
                continue;
            }
            fric += self.melt_front_correction(p, tp, a3);
        }
        (fric, visc, fd)
    }

    /// What splitting panel `p` (nodal temperatures `tp`, K) at the melt
    /// front changes in sum Y_j w_j at a^3 = `a3` (m^3): the split integral
    /// minus the nodes' quadrature. Cold and scalar (a panel holds the front
    /// for a few steps of a path), so out of line: not compiled into each
    /// SIMD copy of the lane kernels.
    #[inline(never)]
    pub fn melt_front_correction(&self, p: usize, tp: &[f64], a3: f64) -> f64 {
        let first = 1 + p * PANEL;
        let nodal: f64 = (0..PANEL)
            .map(|k| {
                let (m, w) = (self.cells.centres[first + k], self.cells.dm[first + k]);
                self.mat.yield_stress(tp[k]) * w / (a3 + m)
            })
            .sum();
        self.split_panel(p, tp, a3) - nodal
    }

    /// int Y(T) dm / (a^3 + m) over panel `p` with the nodes' temperatures
    /// `tp` (K), T the cubic through them, cut at every crossing of Tm.
    fn split_panel(&self, p: usize, tp: &[f64], a3: f64) -> f64 {
        let lagrange = |x: f64| cubic(tp, x);
        let tm = self.mat.tm;
        let f = |x: f64| lagrange(x) - tm;
        // Crossings between the panel ends and the nodes, by bisection.
        let mut cuts = vec![-1.0];
        let samples = [-1.0, GL4[0].0, GL4[1].0, GL4[2].0, GL4[3].0, 1.0];
        for w in samples.windows(2) {
            let (mut lo, mut hi) = (w[0], w[1]);
            let flo = f(lo);
            if (flo < 0.0) == (f(hi) < 0.0) {
                continue;
            }
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if (f(mid) < 0.0) == (flo < 0.0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            cuts.push(0.5 * (lo + hi));
        }
        cuts.push(1.0);
        let dxi = self.cells.dxi;
        let mut sum = 0.0;
        for c in cuts.windows(2) {
            let (u, w) = (c[0], c[1]);
            if w <= u || f(0.5 * (u + w)) >= 0.0 {
                continue; // melted: Y = 0
            }
            for (x, wt) in GL4 {
                let xx = 0.5 * (u + w) + 0.5 * (w - u) * x;
                let xi = dxi * (p as f64 + 0.5 * (1.0 + xx));
                let m = self.cells.m_s * Real::exp_m1(xi);
                let dm = 0.25 * (w - u) * dxi * wt * (m + self.cells.m_s);
                sum += self.mat.yield_stress(lagrange(xx)) * dm / (a3 + m);
            }
        }
        sum
    }

    /// The same sums at piecewise-constant cells (exact cell integrals).
    fn cell_sums(&self, a: f64, v: f64, temps: &[f64], heating: &mut Vec<f64>) -> (f64, f64, f64) {
        let Stage { a3, rc, a2v, draft } = self.stage(a, v);
        let (mut fric, mut visc, mut fd) = (0.0, 0.0, 0.0);
        // Edge radii only for the draft's strength, which integrates over r.
        let mut r_lo = if draft { cbrt(a3) } else { 0.0 };
        heating.clear();
        // The log and exp kernels cost the same for four lanes as for one:
        // cells go through them four at a time.
        let n = temps.len();
        for c in (0..n).step_by(WIDTH) {
            let k = WIDTH.min(n - c);
            let (mut dm, mut lo, mut tt) = ([0.0; WIDTH], [1.0; WIDTH], [self.mat.tm; WIDTH]);
            for j in 0..k {
                dm[j] = self.cells.dm[c + j];
                lo[j] = a3 + self.cells.edges[c + j];
                tt[j] = temps[c + j];
            }
            // ln(hi/lo) = ln(1 + dm/lo): exact for thin cells too.
            let w = Real::ln_1p(Lanes::new(dm) / Lanes::new(lo)).to_array();
            let eta = self.mat.viscosity_lanes(Lanes::new(tt)).to_array();
            for j in 0..k {
                let hi = lo[j] + dm[j];
                let u = dm[j] / (lo[j] * hi);
                let y = self.mat.yield_stress(tt[j]);
                fric += y * w[j];
                visc += eta[j] * u;
                heating.push((2.0 * y * a2v * w[j] + 12.0 * eta[j] * a2v * a2v * u) * rc / dm[j]);
                if draft {
                    let r_hi = cbrt(hi);
                    fd += 2.0 * tt[j] * eta[j] * (r_hi - r_lo);
                    r_lo = r_hi;
                }
            }
        }
        (fric, visc, fd)
    }

    /// Heat stored in the cells (J per pore): 4 pi / 3 sum rho Cv (T_i - T0) dm_i.
    pub fn heat(&self, temps: &[f64]) -> f64 {
        let s: f64 = temps
            .iter()
            .zip(&self.cells.dm)
            .map(|(t, dm)| (t - self.t0) * dm)
            .sum();
        4.0 * std::f64::consts::PI / 3.0 * self.mat.rho * self.mat.cv * s
    }

    /// Kinetic energy (J per pore): 2 pi rho a^3 (1 - a/b) v^2.
    pub fn kinetic(&self, a: f64, v: f64) -> f64 {
        kinetic_energy(&self.bare, a, v)
    }

    /// Pore-surface temperature (K): the two innermost cells extrapolated
    /// linearly in xi to the surface, half a cell inside the first centre.
    /// At nodes, the surface node's own temperature.
    pub fn surface_temperature(&self, temps: &[f64]) -> f64 {
        if self.cells.kind == Discretization::Nodes {
            return temps.first().copied().unwrap_or(self.t0);
        }
        match temps {
            [] => self.t0,
            [t] => *t,
            [t1, t2, ..] => t1 + 0.5 * (t1 - t2),
        }
    }

    /// Outer radius (m) of the material hotter than `hot` (K): the outermost
    /// cell centre above it, interpolated linearly in r to the next centre;
    /// `a` itself when no material is that hot.
    pub fn hotspot_radius(&self, a: f64, temps: &[f64], hot: f64) -> f64 {
        let a3 = a * a * a;
        let r = |i: usize| cbrt(a3 + self.cells.centres[i]);
        let Some(i) = temps.iter().rposition(|&t| t >= hot) else {
            return a;
        };
        if i + 1 == temps.len() {
            return cbrt(a3 + self.vol);
        }
        let f = (temps[i] - hot) / (temps[i] - temps[i + 1]);
        r(i) + f * (r(i + 1) - r(i))
    }
}

/// Per-stage constants of the field sums: a^3 (m^3), 1/(rho Cv) (K m^3/J),
/// a^2 |a'| (m^3/s), and whether the draft's noise strength is integrated.
struct Stage {
    a3: f64,
    rc: f64,
    a2v: f64,
    draft: bool,
}

/// The nodal field's per-node terms and their sums (sum Y_j w_j, sum eta_j
/// u_j, the draft's int 2 T eta dr), the heating rates into `heating`: W
/// nodes per vector in the widest instruction set the CPU has
/// (`simd::dispatch`). Each product keeps the scalar code's operation order
/// (no FMA), so each term has the same bits at every width and level, and
/// the sums add the terms one by one in node order.
struct NodeTerms<'a> {
    th: &'a PoreThermal,
    stage: Stage,
    temps: &'a [f64],
    heating: &'a mut Vec<f64>,
}

impl Kernel for NodeTerms<'_> {
    type Output = (f64, f64, f64);

    #[inline(always)]
    fn run<const W: usize>(self) -> (f64, f64, f64) {
        let NodeTerms {
            th,
            stage,
            temps,
            heating,
        } = self;
        let Stage { a3, rc, a2v, draft } = stage;
        let (mat, cs, ws) = (&th.mat, &th.cells.centres, &th.cells.dm);
        let (mut fric, mut visc, mut fd) = (0.0, 0.0, 0.0);
        heating.clear();
        heating.reserve(temps.len());
        let n = temps.len();
        let c = Pack::<W>::splat;
        let (a3l, a2vl, rcl) = (c(a3), c(a2v), c(rc));
        for first in (0..n).step_by(W) {
            let k = W.min(n - first);
            let (mut tt, mut mm, mut ww) = ([mat.tm; W], [0.0; W], [0.0; W]);
            tt[..k].copy_from_slice(&temps[first..first + k]);
            mm[..k].copy_from_slice(&cs[first..first + k]);
            ww[..k].copy_from_slice(&ws[first..first + k]);
            let (t, w) = (Pack(tt), Pack(ww));
            let eta = mat.viscosity_of(t);
            let (f, u, h) = node_terms(mat, t, eta, Pack(mm), w, a3l, a2vl, rcl);
            let (f, u, h) = (f.to_array(), u.to_array(), h.to_array());
            for j in 0..k {
                fric += f[j];
                visc += u[j];
            }
            if k == W {
                // A whole vector: fixed-size stores, not a memcpy call.
                heating.extend_from_slice(&h);
            } else {
                heating.extend_from_slice(&h[..k]);
            }
            if draft {
                let eta = eta.to_array();
                for j in 0..k {
                    // dr = dm / (3 r^2)
                    let r = cbrt(a3 + mm[j]);
                    fd += 2.0 * tt[j] * eta[j] * ww[j] / (3.0 * r * r);
                }
            }
        }
        (fric, visc, fd)
    }
}

/// One point's terms at temperature t (K), viscosity `eta` = eta(t) (Pa s),
/// mass coordinate m (m^3) and weight w (m^3), a^3 = `a3` (m^3), a^2 |a'| =
/// `a2v` (m^3/s), 1/(rho Cv) = `rc`: (Y w / (a^3 + m), eta w / (a^3 + m)^2,
/// the heating rate (K/s)), lane by lane. The one formula of the nodal field:
/// the points of one path in lanes, or one point of many paths.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn node_terms<const W: usize>(
    mat: &ThermalMaterial,
    t: Pack<W>,
    eta: Pack<W>,
    m: Pack<W>,
    w: Pack<W>,
    a3: Pack<W>,
    a2v: Pack<W>,
    rc: Pack<W>,
) -> (Pack<W>, Pack<W>, Pack<W>) {
    let c = Pack::<W>::splat;
    let (one, two, twelve) = (c(1.0), c(2.0), c(12.0));
    let q = one / (a3 + m);
    let y = (c(mat.y1) * (one - t / c(mat.tm))).max(c(0.0));
    let f = y * w * q;
    let u = eta * w * q * q;
    let h = (two * y * a2v * q + twelve * eta * a2v * a2v * q * q) * rc;
    (f, u, h)
}

/// x^(1/3) with the crate's kernel (the same bits on every machine).
#[inline]
pub fn cbrt(x: f64) -> f64 {
    let r = Real::inv_cbrt(x);
    x * r * r
}

/// 2 pi rho a^3 (1 - a/b) v^2 (J), from the cancellation-free geometry.
pub fn kinetic_energy(m: &PoreIso, a: f64, v: f64) -> f64 {
    let s = m.shell(a);
    2.0 * std::f64::consts::PI * a * a * v * v / s.inv_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::SecondOrder;

    fn hmx() -> ThermalMaterial {
        ThermalMaterial {
            rho: 1903.0,
            cv: 1444.0,
            y1: 5.72e8,
            tm: 550.0,
            eta_m: 0.45,
            b: 7750.0,
        }
    }

    #[test]
    fn uniform_temperature_gives_the_closed_forms() {
        let (a0, vol) = (1e-6, 1e-18 / 0.3);
        let m = PoreThermal::new(
            hmx(),
            300.0,
            vol,
            a0,
            1e-8,
            (Discretization::Cells, 48),
            FieldNoise::None,
        );
        let iso = PoreIso::new(
            1903.0,
            hmx().yield_stress(300.0),
            hmx().viscosity(300.0),
            vol,
            a0,
            1e-8,
            crate::noise::NoiseGain::None,
        );
        let temps = vec![300.0; 48];
        for (a, v, p) in [(1e-6, -20.0, 1e9), (3e-7, -300.0, 2e9), (2e-8, -1e3, 1e9)] {
            let f = m.rates(a, v, p, &temps, &mut Vec::new());
            let g = iso.forces(a, v, p);
            for (x, y, what) in [
                (f.accel, g.accel, "accel"),
                (f.damping, g.damping, "damping"),
                (f.friction, g.friction, "friction"),
            ] {
                assert!(
                    (x - y).abs() <= 1e-12 * y.abs(),
                    "{what} at a = {a}: {x} vs {y}"
                );
            }
        }
    }

    #[test]
    fn heating_equals_the_power_of_the_stress_integral() {
        // sum_i rho Cv dT_i/dt dm_i / 3 = -a^2 v 2 int s dr/r (per 4 pi), at
        // any temperatures: the discrete energy balance.
        let (a0, vol) = (1e-6, 1e-18 / 0.3);
        let m = PoreThermal::new(
            hmx(),
            300.0,
            vol,
            a0,
            1e-8,
            (Discretization::Cells, 32),
            FieldNoise::None,
        );
        let temps: Vec<f64> = (0..32).map(|i| 300.0 + 400.0 / (1.0 + i as f64)).collect();
        let (a, v) = (4e-7, -150.0);
        let mut heating = Vec::new();
        let forces = m.rates(a, v, 0.0, &temps, &mut heating);
        let heat_rate: f64 = heating
            .iter()
            .zip(&m.cells.dm)
            .map(|(h, dm)| m.mat.rho * m.mat.cv * h * dm / 3.0)
            .sum();
        // the stress integral from the forces: friction and damping times the mass
        let mass = 1.0 / m.bare.shell(a).inv_m;
        let stress = (forces.friction + forces.damping * v.abs()) * mass;
        let power = a * a * v.abs() * stress;
        assert!(
            (heat_rate - power).abs() <= 1e-12 * power,
            "{heat_rate} vs {power}"
        );
    }

    #[test]
    fn cells_tile_the_shell() {
        let c = Cells::new(40, 3e-18, 1e-6, 1e-8);
        assert_eq!(c.edges[0], 0.0);
        assert_eq!(*c.edges.last().unwrap(), 3e-18);
        assert!(c.dm.iter().all(|&d| d > 0.0));
        let total: f64 = c.dm.iter().sum();
        assert!((total - 3e-18).abs() < 1e-12 * 3e-18);
        // the first cell is thin against the collapse radius cubed
        assert!(c.dm[0] < c.m_s);
    }
}
