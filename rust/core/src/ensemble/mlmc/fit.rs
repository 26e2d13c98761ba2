//! The rates MLMC reads off its levels: |E Y_l| ~ 2^(-alpha l),
//! Var Y_l ~ 2^(-beta l), cost C_l ~ 2^(gamma l), fitted by least squares on
//! log2 over levels 1..=L (level 0 is no correction).

/// -slope of log2 x_l against l over the levels l >= 1 with x_l > 0; None
/// with fewer than two such levels.
pub fn decay(xs: &[f64]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .enumerate()
        .skip(1)
        .filter(|(_, x)| **x > 0.0 && x.is_finite())
        .map(|(l, x)| (l as f64, x.log2()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    Some(-sxy / sxx)
}

/// The rates the driver plans with: the fit, but never below 1/2 (Giles
/// 2015: a noisy fit must not stall the level search), 1/2 without a fit.
pub fn planning(fit: Option<f64>) -> f64 {
    fit.map_or(0.5, |r| r.max(0.5))
}

/// The weak rate the bias test and the level planning use: the planning
/// rate of the fit, never above the scheme's weak order `order`. Coarse
/// levels before the asymptotic regime can decay much faster than the
/// scheme allows (Euler levels of a thermal pore fitted alpha 3 on three
/// levels, project issue 13); extrapolating the bias with that rate
/// underestimates it several times over.
pub fn weak_rate(fit: Option<f64>, order: f64) -> f64 {
    planning(fit).min(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_geometric_decay() {
        let xs: Vec<f64> = (0..6).map(|l| 3.0 * 2f64.powf(-1.5 * l as f64)).collect();
        assert!((decay(&xs).unwrap() - 1.5).abs() < 1e-12);
        let cost: Vec<f64> = (0..6).map(|l| 2f64.powi(l)).collect();
        assert!((decay(&cost).unwrap() + 1.0).abs() < 1e-12);
    }

    #[test]
    fn too_few_levels() {
        assert_eq!(decay(&[1.0, 0.5]), None);
        assert_eq!(decay(&[1.0, 0.0, 0.0, 0.25]), None);
        assert_eq!(planning(None), 0.5);
        assert_eq!(planning(Some(0.1)), 0.5);
    }

    #[test]
    fn weak_rate_is_capped_at_the_order() {
        assert_eq!(weak_rate(Some(3.04), 1.0), 1.0);
        assert_eq!(weak_rate(Some(0.8), 1.0), 0.8);
        assert_eq!(weak_rate(None, 2.0), 0.5);
    }
}
