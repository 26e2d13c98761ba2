//! The flow scene's `[output]`: times, variables, quantiles, histograms
//! and work windows.

use crate::error::{Error, Result};
use crate::flow::scene::{ControlKind, FlowScene};
use crate::flow::tensor::COMPONENTS;
use crate::sections::check::{num, positive};

/// Every variable a flow scene can record, with its unit.
pub fn known_variables() -> Vec<(String, &'static str)> {
    let mut v = Vec::new();
    for c in COMPONENTS {
        v.push((format!("eps_p_{c}"), "-"));
    }
    for c in COMPONENTS {
        v.push((format!("eps_{c}"), "-"));
    }
    for c in COMPONENTS {
        v.push((format!("sigma_{c}"), "Pa"));
    }
    for (n, u) in [
        ("eps_p_v", "-"),
        ("eps_p_eq", "-"),
        ("eps_v", "-"),
        ("kappa", "-"),
        ("p", "Pa"),
        ("q", "Pa"),
        ("f", "Pa"),
        ("lambda", "1/s"),
        ("W_p", "Pa"),
        ("angle", "rad"),
        ("steps", "-"),
        ("rejected", "-"),
    ] {
        v.push((n.to_string(), u));
    }
    v
}

pub(super) fn output(s: &FlowScene) -> Result<()> {
    let o = &s.output;
    positive("output.t_end", o.t_end, "s")?;
    crate::sections::check::times(&o.times, o.t_end)?;
    let known = known_variables();
    if o.variables.is_empty() {
        return Err(Error::invalid(
            "output.variables",
            "[]",
            "name at least one variable",
        ));
    }
    let strain_free = s.loading.control == ControlKind::Stress;
    for (i, v) in o.variables.iter().enumerate() {
        let key = format!("output.variables[{i}]");
        if !known.iter().any(|(n, _)| n == v) {
            let names: Vec<&str> = known.iter().map(|(n, _)| n.as_str()).collect();
            return Err(Error::invalid(
                key,
                format!("\"{v}\""),
                format!("unknown variable; known: {}", names.join(", ")),
            ));
        }
        if o.variables[..i].contains(v) {
            return Err(Error::invalid(key, format!("\"{v}\""), "listed twice"));
        }
        if strain_free && v.starts_with("eps_") && !v.starts_with("eps_p") {
            return Err(Error::invalid(
                key,
                format!("\"{v}\""),
                "the total strain is recorded under strain or triaxial control only",
            ));
        }
    }
    crate::sections::check::quantiles(&o.quantiles)?;
    crate::sections::check::quantile_accuracy(o.quantile_accuracy)?;
    crate::sections::check::histogram_bins(o.histogram_bins)?;
    for (name, [lo, hi]) in &o.histogram_range {
        let key = format!("output.histogram_range.{name}");
        if !o.variables.contains(name) {
            return Err(Error::invalid(
                key,
                format!("[{}, {}]", num(*lo), num(*hi)),
                "names a variable that is not recorded",
            ));
        }
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(Error::invalid(
                key,
                format!("[{}, {}]", num(*lo), num(*hi)),
                "needs finite lo < hi",
            ));
        }
    }
    for (i, w) in o.work_windows.iter().enumerate() {
        let key = format!("output.work_windows[{i}]");
        positive(&key, *w, "s")?;
        if *w > o.t_end {
            return Err(Error::invalid(
                key,
                num(*w),
                format!("is longer than output.t_end = {}", num(o.t_end)),
            ));
        }
        if o.work_windows[..i].contains(w) {
            return Err(Error::invalid(key, num(*w), "listed twice"));
        }
    }
    Ok(())
}
