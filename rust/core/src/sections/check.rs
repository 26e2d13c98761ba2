//! Value checks shared by every scene: each failure is `Error::Invalid`
//! naming the key and the value as the scene file writes it.

use super::ensemble::Ensemble;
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
