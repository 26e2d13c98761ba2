//! Value checks shared by every scene: each failure is `Error::Invalid`
//! naming the key and the value as the scene file writes it.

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
