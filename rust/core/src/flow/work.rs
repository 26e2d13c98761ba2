//! Statistics of the plastic work over windows (the draft's probabilistic
//! Drucker postulate): P(Delta W_p < 0) and the fluctuation-theorem slope
//! ln[p(W) / p(-W)] / W, with standard errors.
//!
//! The slope is estimated two ways:
//! - from a histogram on a range symmetric about 0: each pair of mirror bins
//!   (+x, -x) with at least `MIN_PAIR_COUNT` paths in both gives
//!   y = ln(n+ / n-) with variance 1/n+ + 1/n- (Poisson); the slope is the
//!   weighted least-squares fit y = a x through the origin, SE 1/sqrt(sum x^2/var);
//! - from the moments, assuming a Gaussian W: a = 2 mean / var, SE by the
//!   delta method, sqrt(4/(v n) + 8 mean^2/(v^2 n)).

use crate::ensemble::{ColumnData, Table, Tables};
use std::collections::HashMap;

/// Fewest paths per mirror bin for it to enter the fit (keeps the bias of
/// ln(count) well under its standard error).
pub const MIN_PAIR_COUNT: u64 = 10;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FtSlope {
    /// 1/Pa.
    pub slope: f64,
    pub sem: f64,
    /// Mirror-bin pairs used.
    pub pairs: usize,
}

/// The histogram estimate from bin edges `lo` < `hi` (per bin) symmetric
/// about 0 and their counts; NaN slope without a usable pair.
pub fn ft_slope_histogram(lo: &[f64], hi: &[f64], counts: &[u64]) -> FtSlope {
    let nb = counts.len();
    let (mut sxy, mut sxx, mut pairs) = (0.0, 0.0, 0);
    for j in 0..nb / 2 {
        let m = nb - 1 - j;
        let x = 0.5 * (lo[m] + hi[m]);
        // The mirror of bin m must be bin j (a symmetric range).
        let xm = 0.5 * (lo[j] + hi[j]);
        if x <= 0.0 || (x + xm).abs() > 1e-9 * x.abs() {
            continue;
        }
        let (np, nn) = (counts[m], counts[j]);
        if np < MIN_PAIR_COUNT || nn < MIN_PAIR_COUNT {
            continue;
        }
        let y = (np as f64 / nn as f64).ln();
        let var = 1.0 / np as f64 + 1.0 / nn as f64;
        sxy += x * y / var;
        sxx += x * x / var;
        pairs += 1;
    }
    if pairs == 0 {
        return FtSlope {
            slope: f64::NAN,
            sem: f64::NAN,
            pairs: 0,
        };
    }
    FtSlope {
        slope: sxy / sxx,
        sem: 1.0 / sxx.sqrt(),
        pairs,
    }
}

/// The Gaussian estimate 2 mean / var from n samples' mean and std.
pub fn ft_slope_gaussian(mean: f64, std: f64, n: u64) -> (f64, f64) {
    let v = std * std;
    let nf = n as f64;
    if v.is_nan() || v <= 0.0 || n < 2 {
        return (f64::NAN, f64::NAN);
    }
    (
        2.0 * mean / v,
        (4.0 / (v * nf) + 8.0 * mean * mean / (v * v * nf)).sqrt(),
    )
}

fn f64s<'a>(t: &'a Table, name: &str) -> &'a [f64] {
    match t.column(name) {
        Some(ColumnData::F64(v)) => v,
        _ => &[],
    }
}

fn u64s<'a>(t: &'a Table, name: &str) -> &'a [u64] {
    match t.column(name) {
        Some(ColumnData::U64(v)) => v,
        _ => &[],
    }
}

fn strs(t: &Table, name: &str) -> Vec<String> {
    match t.column(name) {
        Some(ColumnData::Str(v)) => v.iter().map(|s| s.to_string()).collect(),
        _ => Vec::new(),
    }
}

/// The work table: per window w and output time t >= w: t, window (s), n,
/// p_neg, p_neg_sem, ft_slope, ft_slope_sem, ft_pairs, ft_slope_gauss,
/// ft_slope_gauss_sem (1/Pa), mean and std of the work over w (Pa).
pub fn work_table(windows: &[f64], tables: &Tables) -> Table {
    let m = &tables.moments;
    let (mt, mv) = (f64s(m, "t"), strs(m, "variable"));
    let (mn, mmean, mstd) = (u64s(m, "n"), f64s(m, "mean"), f64s(m, "std"));
    let hgt = &tables.histograms;
    let (ht, hv) = (f64s(hgt, "t"), strs(hgt, "variable"));
    let (hlo, hhi, hc) = (f64s(hgt, "bin_lo"), f64s(hgt, "bin_hi"), u64s(hgt, "count"));
    // Row indices by (variable, t): one pass over each table.
    let mut moment_row: HashMap<(&str, u64), usize> = HashMap::new();
    for (i, (v, t)) in mv.iter().zip(mt).enumerate() {
        moment_row.insert((v.as_str(), t.to_bits()), i);
    }
    let mut hist_rows: HashMap<(&str, u64), Vec<usize>> = HashMap::new();
    for (i, (v, t)) in hv.iter().zip(ht).enumerate() {
        // Interior bins only, without the out-of-range rows.
        if hlo[i].is_finite() && hhi[i].is_finite() {
            hist_rows
                .entry((v.as_str(), t.to_bits()))
                .or_default()
                .push(i);
        }
    }
    let mut cols: [Vec<f64>; 11] = Default::default();
    let (mut n_col, mut pairs_col) = (Vec::new(), Vec::new());
    for &w in windows {
        let wname = super::plan::work_name(w);
        let nname = super::plan::neg_work_name(w);
        for r in 0..mt.len() {
            if mv[r] != wname || mn[r] == 0 {
                continue;
            }
            let t = mt[r];
            let neg = moment_row.get(&(nname.as_str(), t.to_bits()));
            let (p, psem) = neg.map_or((f64::NAN, f64::NAN), |&i| {
                let p = mmean[i];
                (p, (p * (1.0 - p) / mn[i] as f64).sqrt())
            });
            let empty = Vec::new();
            let rows = hist_rows
                .get(&(wname.as_str(), t.to_bits()))
                .unwrap_or(&empty);
            let ft = ft_slope_histogram(
                &rows.iter().map(|&i| hlo[i]).collect::<Vec<_>>(),
                &rows.iter().map(|&i| hhi[i]).collect::<Vec<_>>(),
                &rows.iter().map(|&i| hc[i]).collect::<Vec<_>>(),
            );
            let (g, gsem) = ft_slope_gaussian(mmean[r], mstd[r], mn[r]);
            for (c, x) in cols
                .iter_mut()
                .zip([t, w, p, psem, ft.slope, ft.sem, g, gsem, mmean[r], mstd[r]])
            {
                c.push(x);
            }
            n_col.push(mn[r]);
            pairs_col.push(ft.pairs as u64);
        }
    }
    let [t, w, p, psem, s, ssem, g, gsem, mean, std, _] = cols;
    let mut out = Table::default();
    out.push("t", ColumnData::F64(t));
    out.push("window", ColumnData::F64(w));
    out.push("n", ColumnData::U64(n_col));
    out.push("p_neg", ColumnData::F64(p));
    out.push("p_neg_sem", ColumnData::F64(psem));
    out.push("ft_slope", ColumnData::F64(s));
    out.push("ft_slope_sem", ColumnData::F64(ssem));
    out.push("ft_pairs", ColumnData::U64(pairs_col));
    out.push("ft_slope_gauss", ColumnData::F64(g));
    out.push("ft_slope_gauss_sem", ColumnData::F64(gsem));
    out.push("mean", ColumnData::F64(mean));
    out.push("std", ColumnData::F64(std));
    out
}
