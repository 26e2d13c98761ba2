//! The grid of the thermal shell: cells or Gauss-Legendre nodes on panels
//! uniform in xi = ln(m + m_s), the solid-volume coordinate m = r^3 - a^3
//! (m^3, per 4 pi / 3) offset by m_s = a_min^3, and the panel cubic the
//! nodes define (used to split a panel at the melt front).

use super::pore_thermal::cbrt;
use crate::lanes::Real;

/// How the temperature field across the shell is discretised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Discretization {
    /// Temperatures at Gauss-Legendre nodes (4 per panel) plus the surface:
    /// high order in the number of points.
    #[default]
    Nodes,
    /// Piecewise-constant temperature per Lagrangian cell: second order.
    Cells,
}

/// Gauss-Legendre abscissae and weights of 4 points on [-1, 1].
pub(crate) const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// Points per Gauss-Legendre panel.
pub const PANEL: usize = 4;

/// The shell discretisation between m = 0 and m = V: N cells, or the nodes
/// of N / 4 panels and the surface.
#[derive(Debug, Clone, PartialEq)]
pub struct Cells {
    pub kind: Discretization,
    /// Cell (or panel) edges m_0 = 0 < ... < m_N = V (m^3).
    pub edges: Vec<f64>,
    /// Cell volumes dm_i, or node weights omega_j (m^3, per 4 pi / 3); the
    /// surface node weighs 0.
    pub dm: Vec<f64>,
    /// Points in m (m^3): cell midpoints in xi, or the nodes (m = 0 first).
    pub centres: Vec<f64>,
    /// Initial radius of each cell centre, (a0^3 + m)^(1/3) (m).
    pub r0: Vec<f64>,
    /// m_s (m^3): the offset of the grid coordinate xi = ln(m + m_s).
    pub m_s: f64,
    /// Width of a panel in xi (nodes only).
    pub dxi: f64,
}

impl Cells {
    /// `n` cells, or (nodes) n rounded up to whole panels, plus the surface.
    pub fn with(kind: Discretization, n: usize, vol: f64, a0: f64, a_min: f64) -> Self {
        match kind {
            Discretization::Cells => Self::new(n, vol, a0, a_min),
            Discretization::Nodes => Self::nodes(n.div_ceil(PANEL), vol, a0, a_min),
        }
    }

    /// The surface and 4 Gauss-Legendre nodes in each of `panels` panels
    /// uniform in xi = ln(m + m_s); dm/dxi = m + m_s.
    pub fn nodes(panels: usize, vol: f64, a0: f64, a_min: f64) -> Self {
        let m_s = a_min * a_min * a_min;
        let span = Real::ln_1p(vol / m_s);
        let dxi = span / panels as f64;
        let edges: Vec<f64> = (0..=panels)
            .map(|j| {
                if j == panels {
                    vol
                } else {
                    m_s * Real::exp_m1(dxi * j as f64)
                }
            })
            .collect();
        let (mut centres, mut dm) = (vec![0.0], vec![0.0]);
        for p in 0..panels {
            for (x, w) in GL4 {
                let xi = dxi * (p as f64 + 0.5 * (1.0 + x));
                let m = m_s * Real::exp_m1(xi);
                centres.push(m);
                dm.push(0.5 * dxi * w * (m + m_s));
            }
        }
        let r0 = centres.iter().map(|m| cbrt(a0 * a0 * a0 + m)).collect();
        Cells {
            kind: Discretization::Nodes,
            edges,
            dm,
            centres,
            r0,
            m_s,
            dxi,
        }
    }

    pub fn new(n: usize, vol: f64, a0: f64, a_min: f64) -> Self {
        let m_s = a_min * a_min * a_min;
        let span = Real::ln_1p(vol / m_s);
        let at = |j: usize| {
            if j == n {
                vol
            } else {
                m_s * Real::exp_m1(span * j as f64 / n as f64)
            }
        };
        let edges: Vec<f64> = (0..=n).map(at).collect();
        let dm = edges.windows(2).map(|e| e[1] - e[0]).collect();
        let centres: Vec<f64> = (0..n)
            .map(|i| m_s * Real::exp_m1(span * (i as f64 + 0.5) / n as f64))
            .collect();
        let r0 = centres.iter().map(|m| cbrt(a0 * a0 * a0 + m)).collect();
        Cells {
            kind: Discretization::Cells,
            edges,
            dm,
            centres,
            r0,
            m_s,
            dxi: span / n as f64,
        }
    }

    pub fn len(&self) -> usize {
        self.dm.len()
    }

    pub fn is_empty(&self) -> bool {
        self.dm.is_empty()
    }
}

/// The Lagrange basis of the 4 nodes at abscissa x in [-1, 1].
const fn basis(x: f64) -> [f64; PANEL] {
    let mut l = [1.0; PANEL];
    let mut k = 0;
    while k < PANEL {
        let mut j = 0;
        while j < PANEL {
            if j != k {
                l[k] *= (x - GL4[j].0) / (GL4[k].0 - GL4[j].0);
            }
            j += 1;
        }
        k += 1;
    }
    l
}

/// The basis at the panel ends, where every stage checks for the melt front.
pub(crate) const ENDS: [[f64; PANEL]; 2] = [basis(-1.0), basis(1.0)];

/// The cubic through a panel's 4 nodal values `tp` at GL abscissa x in [-1, 1].
pub(crate) fn cubic(tp: &[f64], x: f64) -> f64 {
    let l = if x == -1.0 {
        ENDS[0]
    } else if x == 1.0 {
        ENDS[1]
    } else {
        basis(x)
    };
    let mut t = 0.0;
    for k in 0..PANEL {
        t += l[k] * tp[k];
    }
    t
}
