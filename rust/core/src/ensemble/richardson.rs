//! Weak Richardson extrapolation of a pair of runs (dt/2 and dt).

use super::table::{ColumnData, Table, Tables};
use crate::error::Error;

pub(super) fn single_run(what: &str) -> Error {
    Error::invalid(
        "solver.richardson",
        "true",
        format!("makes two runs (dt and dt/2); {what} take one: set richardson = false"),
    )
}

/// Weak Richardson extrapolation of the moments: mean 2 m_f - m_c and std
/// sqrt(2 s_f^2 - s_c^2) (clipped at 0), with sem = std / sqrt(n). The fine
/// run's other columns and tables stand (quantiles, extremes, events).
pub(super) fn extrapolate(mut fine: Tables, coarse: &Tables) -> Tables {
    let col = |t: &Table, name: &str| match t.column(name) {
        Some(ColumnData::F64(v)) => v.clone(),
        _ => Vec::new(),
    };
    let (mf, sf, mc, sc) = (
        col(&fine.moments, "mean"),
        col(&fine.moments, "std"),
        col(&coarse.moments, "mean"),
        col(&coarse.moments, "std"),
    );
    let n: Vec<f64> = match fine.moments.column("n") {
        Some(ColumnData::U64(v)) => v.iter().map(|&x| x as f64).collect(),
        _ => Vec::new(),
    };
    let mean: Vec<f64> = mf.iter().zip(&mc).map(|(f, c)| 2.0 * f - c).collect();
    let std: Vec<f64> = sf
        .iter()
        .zip(&sc)
        .map(|(f, c)| (2.0 * f * f - c * c).max(0.0).sqrt())
        .collect();
    let sem: Vec<f64> = std.iter().zip(&n).map(|(s, n)| s / n.sqrt()).collect();
    for c in &mut fine.moments.columns {
        match c.name.as_str() {
            "mean" => c.data = ColumnData::F64(mean.clone()),
            "std" => c.data = ColumnData::F64(std.clone()),
            "sem" => c.data = ColumnData::F64(sem.clone()),
            _ => {}
        }
    }
    fine
}
