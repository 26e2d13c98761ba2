//! Value checks on a parsed scene. Each failure names the key and the value.

pub mod planned;

use super::schema::{Loading, Material, Noise, Scene, Shells};
use crate::error::{Error, Result};
pub use crate::sections::check::{MAX_HISTOGRAM_BINS, MAX_OUTPUT_TIMES, MAX_PATHS, num};
pub(crate) use crate::sections::check::{finite, non_negative, positive};

/// Upper bounds that keep a run finite in time and memory.
pub const MAX_STEPS: f64 = 1.0e11;
pub const MAX_SHELLS: u32 = 4096;

fn material(m: &Material) -> Result<()> {
    let checks: [(&str, Option<f64>, &str, bool); 8] = [
        ("material.rho", m.rho, "kg/m^3", true),
        ("material.Y", m.y, "Pa", false),
        ("material.eta", m.eta, "Pa s", false),
        ("material.Y1", m.y1, "Pa", false),
        ("material.Tm", m.tm, "K", true),
        ("material.eta_m", m.eta_m, "Pa s", false),
        ("material.B", m.b, "K", false),
        ("material.cv", m.cv, "J/(kg K)", true),
    ];
    for (key, val, unit, strict) in checks {
        if let Some(x) = val {
            if strict {
                positive(key, x, unit)?;
            } else {
                non_negative(key, x, unit)?;
            }
        }
    }
    Ok(())
}

fn loading(l: &Loading) -> Result<()> {
    match l {
        Loading::Step { p } => {
            finite("loading.P", *p)?;
        }
        Loading::Ramp { p, rise } => {
            finite("loading.P", *p)?;
            positive("loading.rise", *rise, "s")?;
        }
        Loading::Pulse { p, duration } => {
            finite("loading.P", *p)?;
            positive("loading.duration", *duration, "s")?;
        }
        Loading::Table { times, values } => {
            if times.is_empty() {
                return Err(Error::invalid(
                    "loading.times",
                    "[]",
                    "a table needs at least one point",
                ));
            }
            if times.len() != values.len() {
                return Err(Error::invalid(
                    "loading.values",
                    format!("{} values", values.len()),
                    format!(
                        "must have as many entries as loading.times ({})",
                        times.len()
                    ),
                ));
            }
            for (i, t) in times.iter().enumerate() {
                non_negative(&format!("loading.times[{i}]"), *t, "s")?;
                if i > 0 && *t <= times[i - 1] {
                    return Err(Error::invalid(
                        format!("loading.times[{i}]"),
                        num(*t),
                        format!(
                            "times must increase strictly (previous {})",
                            num(times[i - 1])
                        ),
                    ));
                }
            }
            for (i, v) in values.iter().enumerate() {
                finite(&format!("loading.values[{i}]"), *v)?;
            }
        }
    }
    Ok(())
}

/// The model works with a0^3, b^3 = a^3 + V and V = b0^3 - a0^3: each must be
/// a normal, finite double, or the run divides by zero (b = a) or by inf.
fn geometry_representable(g: &super::schema::Geometry) -> Result<()> {
    let normal = |x: f64| x.is_finite() && x >= f64::MIN_POSITIVE;
    let a3 = g.a0.powi(3);
    if !normal(a3) {
        return Err(Error::invalid(
            "geometry.a0",
            num(g.a0),
            format!(
                "a0^3 = {} m^3 is not a normal double; the radius is out of range (SI units: m)",
                num(a3)
            ),
        ));
    }
    let (key, value, vol) = match (g.b0, g.alpha0) {
        (Some(b0), _) => ("geometry.b0", b0, b0.powi(3) - a3),
        (None, Some(al)) => ("geometry.alpha0", al, a3 / (al - 1.0)),
        (None, None) => return Ok(()),
    };
    if !normal(vol) || !(a3 + vol).is_finite() {
        return Err(Error::invalid(
            key,
            num(value),
            format!(
                "the shell volume b0^3 - a0^3 = {} m^3 (with geometry.a0 = {}) is not a normal, \
                 finite double",
                num(vol),
                num(g.a0)
            ),
        ));
    }
    Ok(())
}

/// The checks of the values run-time overrides change (paths, seed, chunk).
pub fn ensemble(s: &Scene) -> Result<()> {
    crate::sections::check::ensemble(&s.ensemble)?;
    sample_paths(s)
}

fn sample_paths(s: &Scene) -> Result<()> {
    let o = &s.output;
    if o.sample_paths > s.ensemble.paths {
        return Err(Error::invalid(
            "output.sample_paths",
            o.sample_paths,
            format!("cannot exceed ensemble.paths = {}", s.ensemble.paths),
        ));
    }
    Ok(())
}

/// Check every value of a parsed scene.
pub fn validate(s: &Scene) -> Result<()> {
    material(&s.material)?;
    let g = &s.geometry;
    positive("geometry.a0", g.a0, "m, the initial pore radius")?;
    match (g.b0, g.alpha0) {
        (Some(_), Some(_)) => {
            return Err(Error::invalid(
                "geometry.alpha0",
                num(g.alpha0.unwrap_or_default()),
                "give exactly one of geometry.b0 and geometry.alpha0, not both",
            ));
        }
        (None, None) => {
            return Err(Error::invalid(
                "geometry.b0",
                "missing",
                "give geometry.b0 (m) or geometry.alpha0 (distension > 1)",
            ));
        }
        (Some(b0), None) => {
            positive("geometry.b0", b0, "m")?;
            if b0 <= g.a0 {
                return Err(Error::invalid(
                    "geometry.b0",
                    num(b0),
                    format!("the outer radius must exceed geometry.a0 = {}", num(g.a0)),
                ));
            }
        }
        (None, Some(al)) => {
            finite("geometry.alpha0", al)?;
            if al <= 1.0 {
                return Err(Error::invalid(
                    "geometry.alpha0",
                    num(al),
                    "the distension must be > 1",
                ));
            }
        }
    }
    geometry_representable(g)?;
    loading(&super::resolve::loading(&s.loading)?)?;
    positive("physics.T0", s.physics.t0, "K")?;
    let ph = &s.physics;
    if let Shells::Count(n) = ph.shells {
        if !(2..=MAX_SHELLS).contains(&n) {
            return Err(Error::invalid(
                "physics.shells",
                n,
                format!("must be between 2 and {MAX_SHELLS}, or \"auto\""),
            ));
        }
    }
    // Below ~1e-9 the pilot's own time error (rtol / 100) would dominate.
    if !(ph.spatial_rtol.is_finite() && (1e-9..0.5).contains(&ph.spatial_rtol)) {
        return Err(Error::invalid(
            "physics.spatial_rtol",
            num(ph.spatial_rtol),
            "must be a number in [1e-9, 0.5)",
        ));
    }
    let o = &s.output;
    if !ph.thermal {
        if let Some(v) = o.variables.iter().find(|v| v.is_thermal()) {
            return Err(Error::invalid(
                "output.variables",
                v.name(),
                "needs the temperature field: set physics.thermal = true",
            ));
        }
        for (key, on) in [
            ("output.profiles", o.profiles),
            ("output.T_ign", o.t_ign.is_some()),
            ("output.hotspot_T", o.hotspot_t.is_some()),
        ] {
            if on {
                return Err(Error::invalid(
                    key,
                    "set",
                    "needs the temperature field: set physics.thermal = true",
                ));
            }
        }
    }
    if let Some(t) = o.t_ign {
        positive("output.T_ign", t, "K")?;
    }
    if let Some(t) = o.hotspot_t {
        positive("output.hotspot_T", t, "K")?;
    }
    match super::resolve::noise(&s.noise)? {
        Noise::Constant { sigma0, .. } => {
            non_negative(
                "noise.sigma0",
                sigma0,
                "Pa s^0.5, or Pa m^0.5 s^0.5 for white noise",
            )?;
        }
        Noise::DraftFd { c_fd, sigma_m, .. } => {
            non_negative("noise.c_fd", c_fd, "Pa s / (K m)")?;
            non_negative("noise.sigma_m", sigma_m, "Pa s^0.5")?;
        }
        Noise::Fdt { theta } => {
            non_negative("noise.theta", theta, "J")?;
        }
        Noise::None => {}
    }
    if s.solver.dt_is_auto() {
        positive("output.t_end", o.t_end, "s")?;
        // The plan chooses dt and then checks the steps (`steps`).
        for (key, x) in [
            ("solver.dt_min", s.solver.dt_min),
            ("solver.dt_max", s.solver.dt_max),
        ] {
            if let Some(x) = x {
                positive(key, x, "s")?;
            }
        }
    } else {
        steps(s)?;
    }
    crate::sections::check::ensemble(&s.ensemble)?;
    if let Some(t) = &s.ensemble.target_sem {
        crate::sections::target::check(t, &o.variables, |v| v.name())?;
    }
    crate::sections::mlmc::check(&s.ensemble, &o.variables, |v| v.name())?;
    crate::sections::check::times(&o.times, o.t_end)?;
    if let Some(t) = &s.ensemble.target_sem {
        // Its times must be output times: resolved against them here, once.
        let times = o.times.resolve(o.t_end);
        crate::sections::target::resolve(t, o.t_end, &times, &o.variables, o.variables.len())?;
    }
    if o.variables.is_empty() {
        return Err(Error::invalid(
            "output.variables",
            "[]",
            "name at least one variable",
        ));
    }
    for (i, v) in o.variables.iter().enumerate() {
        if o.variables[..i].contains(v) {
            return Err(Error::invalid(
                format!("output.variables[{i}]"),
                v.name(),
                "is listed twice",
            ));
        }
    }
    crate::sections::check::quantiles(&o.quantiles)?;
    sample_paths(s)?;
    finite("output.collapse", o.collapse)?;
    if o.collapse <= 0.0 || o.collapse >= 1.0 {
        return Err(Error::invalid(
            "output.collapse",
            num(o.collapse),
            "the collapse radius is a fraction of a0 strictly between 0 and 1",
        ));
    }
    // The collapse radius a_min = collapse a0 enters as a_min^3 (the
    // thermal grid's ln(m + a_min^3), the model's b^3 - a^3): a normal double.
    let a_min = o.collapse * g.a0;
    if a_min.powi(3).is_nan() || a_min.powi(3) < f64::MIN_POSITIVE {
        return Err(Error::invalid(
            "output.collapse",
            num(o.collapse),
            format!(
                "gives a collapse radius collapse * a0 = {} m whose cube is below the smallest \
                 normal double; use collapse >= {}",
                num(a_min),
                num(f64::MIN_POSITIVE.cbrt() / g.a0 * 1.0001)
            ),
        ));
    }
    // The model works with x^3 = a^3 / b^3 down to the collapse radius: it
    // must stay a normal double with room to spare (fuzz: b0 = 2e96 m).
    let vol = match (g.b0, g.alpha0) {
        (Some(b0), _) => b0.powi(3) - g.a0.powi(3),
        (None, Some(al)) => g.a0.powi(3) / (al - 1.0),
        (None, None) => 0.0,
    };
    let x3 = a_min.powi(3) / (a_min.powi(3) + vol);
    if x3.is_nan() || x3 < 1e-290 {
        let (key, value) = match (g.b0, g.alpha0) {
            (Some(b0), _) => ("geometry.b0", b0),
            (_, al) => ("geometry.alpha0", al.unwrap_or(f64::NAN)),
        };
        return Err(Error::invalid(
            key,
            num(value),
            format!(
                "makes the shell too large against the collapse radius collapse * a0 = {} m: \
                 (a/b)^3 there would be {}, below what the model computes with (1e-290)",
                num(a_min),
                num(x3)
            ),
        ));
    }
    crate::sections::check::quantile_accuracy(o.quantile_accuracy)?;
    crate::sections::check::histogram_bins(o.histogram_bins)?;
    for (var, [lo, hi]) in &o.histogram_range {
        let key = format!("output.histogram_range.{}", var.name());
        finite(&key, *lo)?;
        finite(&key, *hi)?;
        if lo >= hi {
            return Err(Error::invalid(
                key,
                format!("[{lo}, {hi}]"),
                "needs lo < hi",
            ));
        }
        if !o.variables.contains(var) {
            return Err(Error::invalid(
                key,
                format!("[{lo}, {hi}]"),
                "is for a variable not in output.variables",
            ));
        }
        if o.histogram_bins == 0 {
            return Err(Error::invalid(
                key,
                format!("[{lo}, {hi}]"),
                "set output.histogram_bins > 0 to record histograms",
            ));
        }
    }
    // Resolving the material catches missing constants and unknown names.
    let iso = super::material::at_t0(&s.material, s.physics.t0, s.physics.thermal)?;
    positive("material.rho", iso.rho, "kg/m^3")?;
    // Y and eta given directly were checked above; derived ones can overflow
    // (eta_m exp[B (1/T0 - 1/Tm)] at a small T0).
    for (key, x, law) in [
        ("material.Y", iso.y, "Y1 (1 - T0/Tm)"),
        ("material.eta", iso.eta, "eta_m exp[B (1/T0 - 1/Tm)]"),
    ] {
        if !x.is_finite() {
            return Err(Error::invalid(
                key,
                num(x),
                format!(
                    "the value derived at physics.T0 = {} K from {law} is not finite; \
                     give {} directly or raise physics.T0",
                    num(s.physics.t0),
                    &key["material.".len()..]
                ),
            ));
        }
    }
    Ok(())
}

/// The solver's step against the window: dt > 0, the adaptive keys, and a
/// step count within `MAX_STEPS`. Run by `validate` for a scene that gives
/// dt, and by the plan once it has chosen one.
pub fn steps(s: &Scene) -> Result<()> {
    let o = &s.output;
    positive("solver.dt", s.solver.dt, "s")?;
    positive("output.t_end", o.t_end, "s")?;
    s.solver.check()?;
    let steps = o.t_end / s.solver.base_dt();
    if steps > MAX_STEPS {
        return Err(Error::invalid(
            if s.solver.adaptive && s.solver.dt_max.is_some() {
                "solver.dt_max"
            } else {
                "solver.dt"
            },
            num(s.solver.base_dt()),
            format!(
                "needs {steps:.3e} steps to reach output.t_end = {}; the limit is {MAX_STEPS:e}",
                num(o.t_end)
            ),
        ));
    }
    Ok(())
}
