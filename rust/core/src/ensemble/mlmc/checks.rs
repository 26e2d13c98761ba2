//! The estimator's self-checks (Giles, Acta Numer. 24, 2015, sec. 3.3, and
//! his `mlmc_test`): per level, the consistency of E P_l - E P_(l-1) with
//! E Y_l and the kurtosis of Y_l; per quantity, the notes a run's user must
//! read: a fitted weak rate above the scheme's order (the bias test used the
//! order), a failed consistency check, a kurtosis that makes V_l unreliable.

use super::estimate::Levels;

/// Giles's `mlmc_test` warns above this kurtosis of Y_l: a few rare paths
/// carry Var Y_l, so its estimate from N_l samples (and N_l itself) is poor.
pub const KURTOSIS_LIMIT: f64 = 100.0;

/// Level l of cell c: the gap |E P_l - E P_(l-1) - E Y_l| of the sample
/// means over 3 sqrt(V^P_l / N_l + V^P_(l-1) / N_(l-1) + V^Y_l / N_l). The
/// identity holds for a coupling whose coarse side has the law of level
/// l-1's fine side, so above 1 the levels disagree (NaN at level 0 and
/// where a level has no samples).
pub fn consistency_at(lv: &Levels, l: usize, c: usize) -> f64 {
    let s = &lv.sums;
    if l == 0 || s[l].n == 0 || s[l - 1].n == 0 {
        return f64::NAN;
    }
    let ((mp, vp), (mq, vq), (my, vy)) = (s[l].p(c), s[l - 1].p(c), s[l].y(c));
    let (n, m) = (s[l].n as f64, s[l - 1].n as f64);
    let scale = 3.0 * (vp / n + vq / m + vy / n).sqrt();
    let gap = (mp - mq - my).abs();
    if gap == 0.0 { 0.0 } else { gap / scale }
}

/// Level l of cell c: the kurtosis of Y_l (NaN at level 0, where Y_0 = P_0
/// is no correction).
pub fn kurtosis_at(lv: &Levels, l: usize, c: usize) -> f64 {
    if l == 0 {
        f64::NAN
    } else {
        lv.sums[l].kurt_y(c)
    }
}

/// `consistency_at` for every level of cell c.
pub fn consistency(lv: &Levels, c: usize) -> Vec<f64> {
    (0..lv.sums.len())
        .map(|l| consistency_at(lv, l, c))
        .collect()
}

/// `kurtosis_at` for every level of cell c.
pub fn kurtosis(lv: &Levels, c: usize) -> Vec<f64> {
    (0..lv.sums.len()).map(|l| kurtosis_at(lv, l, c)).collect()
}

/// The largest finite entry and its level.
pub fn worst(xs: &[f64]) -> Option<(usize, f64)> {
    xs.iter()
        .copied()
        .enumerate()
        .filter(|x| x.1.is_finite())
        .fold(None, |best, x| match best {
            Some(b) if b.1 >= x.1 => Some(b),
            _ => Some(x),
        })
}

/// What a user must know about cell c's estimate: `fit` the fitted weak
/// rate, `order` the scheme's weak order; with `kurt`, also a heavy-tailed
/// correction (indicators of rare events have one by nature: off for them).
pub fn notes(lv: &Levels, c: usize, fit: Option<f64>, order: f64, kurt: bool) -> String {
    let mut out = Vec::new();
    if let Some(a) = fit.filter(|&a| a > order) {
        out.push(format!(
            "fitted alpha {a:.2} exceeds the scheme's weak order {order}: the bias test used \
             alpha = {order} (coarse levels before the asymptotic regime)"
        ));
    }
    if let Some((l, x)) = worst(&consistency(lv, c)).filter(|w| w.1 > 1.0) {
        out.push(format!(
            "consistency check fails at level {l} ({x:.2} > 1): E P_l - E P_(l-1) and E Y_l \
             differ by more than 3 standard errors"
        ));
    }
    if let Some((l, k)) = worst(&kurtosis(lv, c)).filter(|w| kurt && w.1 > KURTOSIS_LIMIT) {
        out.push(format!(
            "kurtosis of Y_{l} is {k:.0} (> {KURTOSIS_LIMIT}): a few rare paths carry its \
             variance, so V_l and N_l are uncertain"
        ));
    }
    out.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worst_skips_nan() {
        assert_eq!(worst(&[f64::NAN, 0.5, 2.0, 1.0]), Some((2, 2.0)));
        assert_eq!(worst(&[f64::NAN]), None);
    }
}
