//! Symmetric 3x3 tensors (stress in Pa, strain dimensionless) on nalgebra's
//! `Matrix3`, their invariants, and the component naming of the tables.
//!
//! Sign convention: tension positive (so a confining pressure p_c is the
//! stress -p_c I, and dilation is a positive volumetric strain).

use nalgebra::Matrix3;

pub type Sym = Matrix3<f64>;

/// Table names of the six independent components, in Voigt order
/// (tensor components, not engineering shear strains: `xy` is eps_xy).
pub const COMPONENTS: [&str; 6] = ["xx", "yy", "zz", "yz", "xz", "xy"];

/// Index pairs of the Voigt order above.
pub const VOIGT: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];

pub fn identity() -> Sym {
    Sym::identity()
}

/// From the six components in Voigt order [xx, yy, zz, yz, xz, xy].
pub fn from_voigt(v: [f64; 6]) -> Sym {
    Sym::new(v[0], v[5], v[4], v[5], v[1], v[3], v[4], v[3], v[2])
}

pub fn to_voigt(t: &Sym) -> [f64; 6] {
    VOIGT.map(|(i, j)| t[(i, j)])
}

/// I1 = tr(tau).
#[inline]
pub fn trace(t: &Sym) -> f64 {
    t[(0, 0)] + t[(1, 1)] + t[(2, 2)]
}

/// Mean stress p = I1 / 3 (Pa; negative in compression).
#[inline]
pub fn mean(t: &Sym) -> f64 {
    trace(t) / 3.0
}

/// Deviator s = tau - (I1/3) I.
#[inline]
pub fn deviator(t: &Sym) -> Sym {
    let m = mean(t);
    let mut s = *t;
    for i in 0..3 {
        s[(i, i)] -= m;
    }
    s
}

/// a : b = a_ij b_ij.
#[inline]
pub fn ddot(a: &Sym, b: &Sym) -> f64 {
    a.dot(b)
}

/// J2 = s:s / 2.
#[inline]
pub fn j2(t: &Sym) -> f64 {
    let s = deviator(t);
    0.5 * ddot(&s, &s)
}

/// Von Mises equivalent stress q = sqrt(3 J2) (Pa).
#[inline]
pub fn von_mises(t: &Sym) -> f64 {
    (3.0 * j2(t)).sqrt()
}

/// Equivalent strain sqrt(2/3 e:e) of the deviator e of a strain tensor: the
/// work conjugate of q, equal to |eps_zz| for isochoric uniaxial flow.
#[inline]
pub fn equivalent_strain(e: &Sym) -> f64 {
    let d = deviator(e);
    (2.0 / 3.0 * ddot(&d, &d)).sqrt()
}

/// Largest |a_ij - a_ji| relative to the largest |a_ij| (0 for a zero tensor).
pub fn asymmetry(m: &[[f64; 3]; 3]) -> f64 {
    let scale = m.iter().flatten().fold(0.0_f64, |a, x| a.max(x.abs()));
    if scale == 0.0 {
        return 0.0;
    }
    let mut d = 0.0_f64;
    for (i, row) in m.iter().enumerate() {
        for (j, &x) in row.iter().enumerate() {
            d = d.max((x - m[j][i]).abs());
        }
    }
    d / scale
}

/// A symmetric tensor from a symmetric 3x3 array (callers check symmetry).
pub fn from_rows(m: &[[f64; 3]; 3]) -> Sym {
    Sym::from_fn(|i, j| 0.5 * (m[i][j] + m[j][i]))
}

/// The angle in [0, pi] between two tensors (rad); 0 if either is zero.
pub fn angle(a: &Sym, b: &Sym) -> f64 {
    let (na, nb) = (a.norm(), b.norm());
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    (ddot(a, b) / (na * nb)).clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invariants_of_uniaxial_stress() {
        // Uniaxial tension sigma: p = sigma/3, q = sigma, J2 = sigma^2/3.
        let t = from_voigt([0.0, 0.0, 3.0, 0.0, 0.0, 0.0]);
        assert!((mean(&t) - 1.0).abs() < 1e-15);
        assert!((von_mises(&t) - 3.0).abs() < 1e-14);
        assert!((j2(&t) - 3.0).abs() < 1e-14);
        assert!(trace(&deviator(&t)).abs() < 1e-15);
    }

    #[test]
    fn voigt_round_trip_and_pure_shear() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let t = from_voigt(v);
        assert_eq!(to_voigt(&t), v);
        assert_eq!(t, t.transpose());
        // Pure shear tau_xy = s: J2 = s^2, q = sqrt(3) s.
        let s = from_voigt([0.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
        assert!((j2(&s) - 4.0).abs() < 1e-14);
    }

    #[test]
    fn asymmetry_is_relative() {
        let m = [[1.0, 2.0, 0.0], [2.5, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!((asymmetry(&m) - 0.2).abs() < 1e-15);
        assert_eq!(asymmetry(&[[0.0; 3]; 3]), 0.0);
    }
}
