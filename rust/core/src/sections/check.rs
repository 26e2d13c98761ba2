//! Value checks shared by every scene: each failure is `Error::Invalid`
//! naming the key and the value as the scene file writes it.

use super::ensemble::Ensemble;
use super::times::Times;
use crate::error::{Error, Result};

/// Upper bounds that keep a run finite in time and memory.
pub const MAX_OUTPUT_TIMES: u64 = 100_000;
pub const MAX_PATHS: u64 = 1 << 40;
pub const MAX_HISTOGRAM_BINS: u32 = 10_000;

/// A number as a message shows it: plain in [1e-3, 1e6), otherwise in
/// exponent form (`1e-12`, not `0.000000000001`), so that it reads like the
/// scene file. Shortest round-trip digits either way.
pub fn num(x: f64) -> String {
    let m = x.abs();
    if !x.is_finite() || m == 0.0 || (1e-3..1e6).contains(&m) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

pub(crate) fn finite(key: &str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::invalid(key, num(x), "must be a finite number"))
    }
}

pub(crate) fn positive(key: &str, x: f64, unit: &str) -> Result<f64> {
    finite(key, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(Error::invalid(key, num(x), format!("must be > 0 ({unit})")))
    }
}

pub(crate) fn non_negative(key: &str, x: f64, unit: &str) -> Result<f64> {
    finite(key, x)?;
    if x >= 0.0 {
        Ok(x)
    } else {
        Err(Error::invalid(
            key,
            num(x),
            format!("must be >= 0 ({unit})"),
        ))
    }
}

/// `[ensemble]` paths and chunk (its target is checked against the recorded
/// variables by `target::check`).
pub fn ensemble<V>(e: &Ensemble<V>) -> Result<()> {
    if e.paths == 0 || e.paths > MAX_PATHS {
        return Err(Error::invalid(
            "ensemble.paths",
            e.paths,
            format!("must be between 1 and {MAX_PATHS}"),
        ));
    }
    if e.chunk == 0 {
        return Err(Error::invalid("ensemble.chunk", 0, "must be >= 1 path"));
    }
    Ok(())
}

/// `output.quantile_accuracy`: the sketches' relative value accuracy.
pub fn quantile_accuracy(x: f64) -> Result<()> {
    finite("output.quantile_accuracy", x)?;
    if !(1e-4..=0.1).contains(&x) {
        return Err(Error::invalid(
            "output.quantile_accuracy",
            num(x),
            "the relative accuracy of quantiles must lie in [1e-4, 0.1]",
        ));
    }
    Ok(())
}

/// `output.times` over [0, t_end] (s): a count of 2 to `MAX_OUTPUT_TIMES`
/// uniform times, or an increasing list inside the window.
pub fn times(times: &Times, t_end: f64) -> Result<()> {
    match times {
        Times::Count(n) => {
            // Uniform times are t_end i / (n - 1): t_end (n - 1) must be finite.
            if !(t_end * (*n as f64 - 1.0)).is_finite() {
                return Err(Error::invalid(
                    "output.t_end",
                    num(t_end),
                    format!("is too large for {n} uniform output times (s)"),
                ));
            }
            if *n < 2 || *n > MAX_OUTPUT_TIMES {
                return Err(Error::invalid(
                    "output.times",
                    n,
                    format!(
                        "a count of times must be between 2 and {MAX_OUTPUT_TIMES} (it includes 0 and t_end)"
                    ),
                ));
            }
        }
        Times::List(v) => {
            if v.is_empty() || v.len() as u64 > MAX_OUTPUT_TIMES {
                return Err(Error::invalid(
                    "output.times",
                    format!("{} entries", v.len()),
                    format!("a list of times needs 1 to {MAX_OUTPUT_TIMES} entries"),
                ));
            }
            for (i, t) in v.iter().enumerate() {
                let key = format!("output.times[{i}]");
                non_negative(&key, *t, "s")?;
                if *t > t_end {
                    return Err(Error::invalid(
                        key,
                        num(*t),
                        format!("lies after output.t_end = {}", num(t_end)),
                    ));
                }
                if i > 0 && *t <= v[i - 1] {
                    return Err(Error::invalid(
                        key,
                        num(*t),
                        format!("times must increase strictly (previous {})", num(v[i - 1])),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// `output.quantiles`: each strictly between 0 and 1, each its own column.
pub fn quantiles(qs: &[f64]) -> Result<()> {
    let mut names: Vec<String> = Vec::new();
    for (i, q) in qs.iter().enumerate() {
        let key = format!("output.quantiles[{i}]");
        finite(&key, *q)?;
        if *q <= 0.0 || *q >= 1.0 {
            return Err(Error::invalid(
                key,
                num(*q),
                "a quantile must lie strictly between 0 and 1",
            ));
        }
        let name = crate::ensemble::quantile_column(*q);
        if names.contains(&name) {
            return Err(Error::invalid(
                key,
                num(*q),
                format!("gives the column name {name} twice"),
            ));
        }
        names.push(name);
    }
    Ok(())
}

/// `output.histogram_bins`.
pub fn histogram_bins(n: u32) -> Result<()> {
    if n > MAX_HISTOGRAM_BINS {
        return Err(Error::invalid(
            "output.histogram_bins",
            n,
            format!("at most {MAX_HISTOGRAM_BINS} bins (0 records no histograms)"),
        ));
    }
    Ok(())
}
