//! Value checks of a flow scene and its resolution into a `FlowModel`. Each
//! failure is `Error::Invalid` naming the key and the value.

use super::loading::{Control, Elastic, TensorPath};
use super::noise::{FlowNoise, Gating, Strength, Structure};
use super::perzyna::Perzyna;
use super::potential::Potential;
use super::scene::*;
use super::solver::FlowModel;
use super::tensor::{COMPONENTS, Sym, asymmetry, from_rows, from_voigt};
use super::yield_surface::{YieldSurface, mohr_coulomb_match};
use crate::error::{Error, Result};
use crate::sections::Times;
use crate::sections::check::{
    MAX_HISTOGRAM_BINS, MAX_OUTPUT_TIMES, MAX_PATHS, finite, non_negative, num, positive,
};

/// Largest relative asymmetry |a_ij - a_ji| / max|a| accepted in a tensor.
pub const SYMMETRY_TOL: f64 = 1e-12;
/// Most steps one path may take.
pub const MAX_STEPS_PER_PATH: f64 = 1e9;

fn need(key: &str, x: Option<f64>, why: &str) -> Result<f64> {
    x.ok_or_else(|| Error::invalid(key, "missing", why.to_string()))
}

fn absent<T: std::fmt::Debug>(key: &str, x: &Option<T>, why: &str) -> Result<()> {
    match x {
        None => Ok(()),
        Some(v) => Err(Error::invalid(
            key,
            format!("{v:?}").to_lowercase(),
            why.to_string(),
        )),
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or("(none)".to_string(), num)
}

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| num(*x)).collect();
    format!("[{}]", items.join(", "))
}

/// A tensor from its written form: length, finiteness and symmetry checked.
pub fn tensor(key: &str, t: &TensorSpec) -> Result<Sym> {
    let bad_len = |shown: String| {
        Error::invalid(
            key,
            shown,
            "a tensor needs 6 components [xx, yy, zz, yz, xz, xy] or 3 rows of 3",
        )
    };
    let rows: [[f64; 3]; 3] = match t {
        TensorSpec::Voigt(v) => {
            if v.len() != 6 {
                return Err(bad_len(format!("{} ({} numbers)", list(v), v.len())));
            }
            for (i, x) in v.iter().enumerate() {
                finite(&format!("{key}.{}", COMPONENTS[i]), *x)?;
            }
            let s = from_voigt([v[0], v[1], v[2], v[3], v[4], v[5]]);
            return Ok(s);
        }
        TensorSpec::Rows(r) => {
            if r.len() != 3 || r.iter().any(|row| row.len() != 3) {
                let shown: Vec<String> = r.iter().map(|row| list(row)).collect();
                return Err(bad_len(format!("[{}]", shown.join(", "))));
            }
            let mut m = [[0.0; 3]; 3];
            for (i, row) in r.iter().enumerate() {
                for (j, x) in row.iter().enumerate() {
                    m[i][j] = finite(&format!("{key}[{i}][{j}]"), *x)?;
                }
            }
            m
        }
    };
    if asymmetry(&rows) > SYMMETRY_TOL {
        let (mut bi, mut bj, mut d) = (0, 1, -1.0);
        for (i, row) in rows.iter().enumerate() {
            for (j, x) in row.iter().enumerate() {
                let e = (x - rows[j][i]).abs();
                if e > d {
                    (bi, bj, d) = (i, j, e);
                }
            }
        }
        return Err(Error::invalid(
            format!("{key}[{bi}][{bj}]"),
            num(rows[bi][bj]),
            format!(
                "the tensor is not symmetric: [{bj}][{bi}] = {}",
                num(rows[bj][bi])
            ),
        ));
    }
    Ok(from_rows(&rows))
}

fn elastic(e: &ElasticitySpec) -> Result<Elastic> {
    match (e.e, e.nu, e.g, e.k) {
        (Some(ye), Some(nu), None, None) => {
            positive("elasticity.E", ye, "Pa")?;
            finite("elasticity.nu", nu)?;
            if !(nu > -1.0 && nu < 0.5) {
                return Err(Error::invalid(
                    "elasticity.nu",
                    num(nu),
                    "Poisson's ratio must lie in (-1, 0.5)",
                ));
            }
            Ok(Elastic::from_e_nu(ye, nu))
        }
        (None, None, Some(g), Some(k)) => Ok(Elastic {
            g: positive("elasticity.G", g, "Pa")?,
            k: positive("elasticity.K", k, "Pa")?,
        }),
        _ => Err(Error::invalid(
            "elasticity",
            format!(
                "E = {}, nu = {}, G = {}, K = {}",
                opt(e.e),
                opt(e.nu),
                opt(e.g),
                opt(e.k)
            ),
            "give E (Pa) and nu, or G and K (Pa)",
        )),
    }
}

fn yield_surface(y: &YieldSpec) -> Result<YieldSurface> {
    let h = match y.h {
        None => 0.0,
        Some(h) => non_negative("yield.H", h, "Pa; softening is not supported")?,
    };
    match y.kind {
        YieldKind::VonMises => {
            for (key, v) in [
                ("yield.alpha", y.alpha),
                ("yield.k", y.k),
                ("yield.friction_angle", y.friction_angle),
                ("yield.cohesion", y.cohesion),
            ] {
                absent(
                    key,
                    &v,
                    "is a Drucker-Prager key; von_mises takes sigma_y and H",
                )?;
            }
            absent("yield.cone", &y.cone, "is a Drucker-Prager key")?;
            let sy = need("yield.sigma_y", y.sigma_y, "von_mises needs sigma_y (Pa)")?;
            Ok(YieldSurface::VonMises {
                sigma_y: non_negative("yield.sigma_y", sy, "Pa")?,
                h,
            })
        }
        YieldKind::DruckerPrager => {
            absent("yield.sigma_y", &y.sigma_y, "is a von_mises key")?;
            match (y.alpha, y.k, y.friction_angle, y.cohesion) {
                (Some(a), Some(k), None, None) => {
                    absent(
                        "yield.cone",
                        &y.cone,
                        "applies to friction_angle and cohesion",
                    )?;
                    Ok(YieldSurface::DruckerPrager {
                        alpha: non_negative("yield.alpha", a, "dimensionless")?,
                        k: non_negative("yield.k", k, "Pa")?,
                        h,
                    })
                }
                (None, None, Some(phi), c) => {
                    finite("yield.friction_angle", phi)?;
                    if !(0.0..90.0).contains(&phi) {
                        return Err(Error::invalid(
                            "yield.friction_angle",
                            num(phi),
                            "must lie in [0, 90) degrees",
                        ));
                    }
                    let c = non_negative("yield.cohesion", c.unwrap_or(0.0), "Pa")?;
                    let (alpha, k) =
                        mohr_coulomb_match(phi.to_radians(), c, y.cone.unwrap_or(Cone::Outer));
                    Ok(YieldSurface::DruckerPrager { alpha, k, h })
                }
                _ => Err(Error::invalid(
                    "yield",
                    format!(
                        "alpha = {}, k = {}, friction_angle = {}, cohesion = {}",
                        opt(y.alpha),
                        opt(y.k),
                        opt(y.friction_angle),
                        opt(y.cohesion)
                    ),
                    "drucker_prager takes alpha and k, or friction_angle (degrees) and cohesion (Pa)",
                )),
            }
        }
    }
}

fn potential(f: &FlowSpec, y: &YieldSpec) -> Result<Potential> {
    match f.potential {
        PotentialKind::Associated => {
            absent("flow.beta", &f.beta, "needs potential = \"drucker_prager\"")?;
            absent(
                "flow.dilatancy_angle",
                &f.dilatancy_angle,
                "needs potential = \"drucker_prager\"",
            )?;
            Ok(Potential::Associated)
        }
        PotentialKind::DruckerPrager => match (f.beta, f.dilatancy_angle) {
            (Some(b), None) => Ok(Potential::DruckerPrager {
                beta: finite("flow.beta", b)?,
            }),
            (None, Some(psi)) => {
                finite("flow.dilatancy_angle", psi)?;
                if !(psi > -90.0 && psi < 90.0) {
                    return Err(Error::invalid(
                        "flow.dilatancy_angle",
                        num(psi),
                        "must lie in (-90, 90) degrees",
                    ));
                }
                let (beta, _) =
                    mohr_coulomb_match(psi.to_radians(), 0.0, y.cone.unwrap_or(Cone::Outer));
                Ok(Potential::DruckerPrager { beta })
            }
            _ => Err(Error::invalid(
                "flow",
                format!(
                    "beta = {}, dilatancy_angle = {}",
                    opt(f.beta),
                    opt(f.dilatancy_angle)
                ),
                "a drucker_prager potential takes beta or dilatancy_angle (degrees), one of them",
            )),
        },
    }
}

fn viscosity(v: &ViscositySpec, y: &YieldSurface, pot: &Potential) -> Result<Perzyna> {
    match v.law {
        ViscosityLaw::Perzyna => {
            absent(
                "viscosity.eta",
                &v.eta,
                "is the j2_draft law's key; perzyna takes eta_v",
            )?;
            let eta_v = need("viscosity.eta_v", v.eta_v, "perzyna needs eta_v (s)")?;
            let m = v.m.unwrap_or(1.0);
            let f_ref = match v.f_ref {
                Some(f) => positive("viscosity.f_ref", f, "Pa")?,
                None if y.strength() > 0.0 => y.strength(),
                None => {
                    return Err(Error::invalid(
                        "viscosity.f_ref",
                        "missing",
                        "the yield strength is 0, so give f_ref (Pa)",
                    ));
                }
            };
            Ok(Perzyna {
                eta_v: positive("viscosity.eta_v", eta_v, "s")?,
                m: positive("viscosity.m", m, "dimensionless")?,
                f_ref,
            })
        }
        ViscosityLaw::J2Draft => {
            for (key, x) in [
                ("viscosity.eta_v", v.eta_v),
                ("viscosity.m", v.m),
                ("viscosity.f_ref", v.f_ref),
            ] {
                absent(key, &x, "is a perzyna key; j2_draft takes eta (Pa s)")?;
            }
            let YieldSurface::VonMises { sigma_y, .. } = *y else {
                return Err(Error::invalid(
                    "viscosity.law",
                    "j2_draft",
                    "the draft's J2 law needs yield.kind = \"von_mises\"",
                ));
            };
            if !pot.is_associated() {
                return Err(Error::invalid(
                    "viscosity.law",
                    "j2_draft",
                    "the draft's J2 law is associated: flow.potential must be \"associated\"",
                ));
            }
            positive("yield.sigma_y", sigma_y, "Pa; the draft law divides by it")?;
            let eta = need("viscosity.eta", v.eta, "j2_draft needs eta (Pa s)")?;
            Ok(Perzyna::draft_j2(
                positive("viscosity.eta", eta, "Pa s")?,
                sigma_y,
            ))
        }
    }
}

fn history(l: &FlowLoadingSpec, t_end: f64) -> Result<TensorPath> {
    let kind = l.kind.ok_or_else(|| {
        Error::invalid(
            "loading.kind",
            "missing",
            "stress and strain control need kind = constant | ramp | cyclic | path",
        )
    })?;
    let get = |key: &str, x: &Option<TensorSpec>| -> Result<Sym> {
        match x {
            Some(t) => tensor(&format!("loading.{key}"), t),
            None => Err(Error::invalid(
                format!("loading.{key}"),
                "missing",
                format!("kind = {kind:?} needs it").to_lowercase(),
            )),
        }
    };
    let not = |key: &str, present: bool| -> Result<()> {
        if present {
            Err(Error::invalid(
                format!("loading.{key}"),
                "given",
                format!("is not a key of kind = {kind:?}").to_lowercase(),
            ))
        } else {
            Ok(())
        }
    };
    let (has_v, has_ft) = (l.value.is_some(), l.from.is_some() || l.to.is_some());
    let (has_tv, has_rise, has_per) = (
        l.times.is_some() || l.values.is_some(),
        l.rise.is_some(),
        l.period.is_some(),
    );
    match kind {
        PathKind::Constant => {
            not("from", has_ft)?;
            not("times", has_tv)?;
            not("rise", has_rise)?;
            not("period", has_per)?;
            Ok(TensorPath::constant(get("value", &l.value)?))
        }
        PathKind::Ramp => {
            not("value", has_v)?;
            not("times", has_tv)?;
            not("period", has_per)?;
            let rise = need("loading.rise", l.rise, "a ramp needs rise (s)")?;
            Ok(TensorPath::ramp(
                get("from", &l.from)?,
                get("to", &l.to)?,
                positive("loading.rise", rise, "s")?,
            ))
        }
        PathKind::Cyclic => {
            not("value", has_v)?;
            not("times", has_tv)?;
            not("rise", has_rise)?;
            let period = need("loading.period", l.period, "a cycle needs period (s)")?;
            Ok(TensorPath::cyclic(
                get("from", &l.from)?,
                get("to", &l.to)?,
                positive("loading.period", period, "s")?,
                t_end,
            ))
        }
        PathKind::Path => {
            not("value", has_v)?;
            not("from", has_ft)?;
            not("rise", has_rise)?;
            not("period", has_per)?;
            let times = l.times.as_ref().ok_or_else(|| {
                Error::invalid(
                    "loading.times",
                    "missing",
                    "a path needs times (s) and values",
                )
            })?;
            let values = l.values.as_ref().ok_or_else(|| {
                Error::invalid(
                    "loading.values",
                    "missing",
                    "a path needs times (s) and values",
                )
            })?;
            if times.is_empty() || times.len() != values.len() {
                return Err(Error::invalid(
                    "loading.values",
                    format!("{} tensors for {} times", values.len(), times.len()),
                    "a path needs one tensor per time (at least one)",
                ));
            }
            for (i, t) in times.iter().enumerate() {
                let key = format!("loading.times[{i}]");
                non_negative(&key, *t, "s")?;
                if i > 0 && *t <= times[i - 1] {
                    return Err(Error::invalid(
                        key,
                        num(*t),
                        format!(
                            "times must increase strictly (previous {})",
                            num(times[i - 1])
                        ),
                    ));
                }
            }
            let vals = values
                .iter()
                .enumerate()
                .map(|(i, v)| tensor(&format!("loading.values[{i}]"), v))
                .collect::<Result<Vec<_>>>()?;
            Ok(TensorPath {
                times: times.clone(),
                values: vals,
            })
        }
    }
}

fn control(s: &FlowScene) -> Result<Control> {
    let l = &s.loading;
    let el = match &s.elasticity {
        Some(e) => Some(elastic(e)?),
        None => None,
    };
    let need_el = |what: &str| {
        el.ok_or_else(|| {
            Error::invalid(
                "elasticity",
                "missing",
                format!("{what} control needs elastic constants: E and nu, or G and K (Pa)"),
            )
        })
    };
    match l.control {
        ControlKind::Stress | ControlKind::Strain => {
            absent("loading.confining", &l.confining, "is a triaxial key")?;
            absent("loading.axial_rate", &l.axial_rate, "is a triaxial key")?;
            let path = history(l, s.output.t_end)?;
            if l.control == ControlKind::Stress {
                Ok(Control::Stress(path))
            } else {
                Ok(Control::Strain {
                    path,
                    elastic: need_el("strain")?,
                })
            }
        }
        ControlKind::Triaxial => {
            absent(
                "loading.kind",
                &l.kind,
                "the triaxial test takes confining and axial_rate",
            )?;
            for (key, present) in [
                ("loading.value", l.value.is_some()),
                ("loading.from", l.from.is_some()),
                ("loading.to", l.to.is_some()),
                ("loading.times", l.times.is_some()),
                ("loading.values", l.values.is_some()),
                ("loading.rise", l.rise.is_some()),
                ("loading.period", l.period.is_some()),
            ] {
                if present {
                    return Err(Error::invalid(
                        key,
                        "given",
                        "the triaxial test takes confining (Pa) and axial_rate (1/s) only",
                    ));
                }
            }
            let pc = need(
                "loading.confining",
                l.confining,
                "triaxial needs confining (Pa)",
            )?;
            let rate = need(
                "loading.axial_rate",
                l.axial_rate,
                "triaxial needs axial_rate (1/s)",
            )?;
            finite("loading.axial_rate", rate)?;
            if rate == 0.0 {
                return Err(Error::invalid(
                    "loading.axial_rate",
                    num(rate),
                    "must be nonzero (1/s; positive compresses)",
                ));
            }
            Ok(Control::Triaxial {
                confining: non_negative("loading.confining", pc, "Pa")?,
                rate,
                elastic: need_el("triaxial")?,
            })
        }
    }
}

fn noise(n: &FlowNoiseSpec) -> Result<Option<FlowNoise>> {
    let structure = match n.structure {
        StructureSpec::None => {
            for (key, x) in [
                ("noise.sigma", n.sigma),
                ("noise.rate_ref", n.rate_ref),
                ("noise.m", n.m),
                ("noise.lambda_ref", n.lambda_ref),
            ] {
                absent(
                    key,
                    &x,
                    "needs a noise structure (isotropic, deviatoric, normal_plane)",
                )?;
            }
            return Ok(None);
        }
        StructureSpec::Isotropic => Structure::Isotropic,
        StructureSpec::Deviatoric => Structure::Deviatoric,
        StructureSpec::NormalPlane => Structure::NormalPlane,
    };
    let sigma = need(
        "noise.sigma",
        n.sigma,
        "a noise structure needs sigma (s^-1/2)",
    )?;
    let sigma = non_negative("noise.sigma", sigma, "s^-1/2")?;
    let strength = match n.strength {
        StrengthSpec::Constant => {
            absent(
                "noise.rate_ref",
                &n.rate_ref,
                "needs strength = \"stress_rate\"",
            )?;
            absent("noise.m", &n.m, "needs strength = \"stress_rate\"")?;
            Strength::Constant { sigma }
        }
        StrengthSpec::StressRate => {
            let r = need(
                "noise.rate_ref",
                n.rate_ref,
                "strength = \"stress_rate\" needs rate_ref (Pa/s)",
            )?;
            Strength::StressRate {
                sigma,
                rate_ref: positive("noise.rate_ref", r, "Pa/s")?,
                m: non_negative("noise.m", n.m.unwrap_or(1.0), "dimensionless")?,
            }
        }
    };
    let gating = match n.gating {
        GatingSpec::Always | GatingSpec::Yielding => {
            absent("noise.lambda_ref", &n.lambda_ref, "needs gating = \"rate\"")?;
            if n.gating == GatingSpec::Always {
                Gating::Always
            } else {
                Gating::Yielding
            }
        }
        GatingSpec::Rate => {
            let l = need(
                "noise.lambda_ref",
                n.lambda_ref,
                "gating = \"rate\" needs lambda_ref (1/s)",
            )?;
            Gating::Rate {
                lambda_ref: positive("noise.lambda_ref", l, "1/s")?,
            }
        }
    };
    if sigma == 0.0 {
        return Ok(None);
    }
    Ok(Some(FlowNoise {
        structure,
        gating,
        strength,
    }))
}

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
    ] {
        v.push((n.to_string(), u));
    }
    v
}

fn output(s: &FlowScene) -> Result<()> {
    let o = &s.output;
    positive("output.t_end", o.t_end, "s")?;
    match &o.times {
        Times::Count(n) => {
            if *n < 2 || *n > MAX_OUTPUT_TIMES {
                return Err(Error::invalid(
                    "output.times",
                    n,
                    format!("a count of times must be between 2 and {MAX_OUTPUT_TIMES}"),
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
                if *t > o.t_end || (i > 0 && *t <= v[i - 1]) {
                    return Err(Error::invalid(
                        key,
                        num(*t),
                        "times must increase strictly and lie in [0, t_end]",
                    ));
                }
            }
        }
    }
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
    for (i, q) in o.quantiles.iter().enumerate() {
        let key = format!("output.quantiles[{i}]");
        finite(&key, *q)?;
        if !(*q > 0.0 && *q < 1.0) {
            return Err(Error::invalid(
                key,
                num(*q),
                "a quantile must lie strictly between 0 and 1",
            ));
        }
        let name = crate::ensemble::quantile_column(*q);
        if o.quantiles[..i]
            .iter()
            .any(|p| crate::ensemble::quantile_column(*p) == name)
        {
            return Err(Error::invalid(
                key,
                num(*q),
                format!("duplicates column {name}"),
            ));
        }
    }
    finite("output.quantile_accuracy", o.quantile_accuracy)?;
    if !(1e-4..=0.1).contains(&o.quantile_accuracy) {
        return Err(Error::invalid(
            "output.quantile_accuracy",
            num(o.quantile_accuracy),
            "the relative accuracy of quantiles must lie in [1e-4, 0.1]",
        ));
    }
    if o.histogram_bins > MAX_HISTOGRAM_BINS {
        return Err(Error::invalid(
            "output.histogram_bins",
            o.histogram_bins,
            format!("at most {MAX_HISTOGRAM_BINS}"),
        ));
    }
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

/// Check a flow scene and build its model.
pub fn resolve(s: &FlowScene) -> Result<FlowModel> {
    let yield_surface = yield_surface(&s.yield_)?;
    let potential = potential(&s.flow, &s.yield_)?;
    let perzyna = viscosity(&s.viscosity, &yield_surface, &potential)?;
    let control = control(s)?;
    let noise = noise(&s.noise)?;
    positive("solver.dt", s.solver.dt, "s")?;
    if s.ensemble.paths == 0 || s.ensemble.paths > MAX_PATHS {
        return Err(Error::invalid(
            "ensemble.paths",
            s.ensemble.paths,
            format!("must be between 1 and {MAX_PATHS}"),
        ));
    }
    if s.ensemble.chunk == 0 {
        return Err(Error::invalid("ensemble.chunk", 0, "must be >= 1 path"));
    }
    output(s)?;
    if let Some(t) = &s.ensemble.target_sem {
        crate::sections::target::check(t, &s.output.variables, String::as_str)?;
    }
    if s.output.t_end / s.solver.dt > MAX_STEPS_PER_PATH {
        return Err(Error::invalid(
            "solver.dt",
            num(s.solver.dt),
            format!(
                "output.t_end / dt = {:.3e} steps per path exceeds {MAX_STEPS_PER_PATH:e}",
                s.output.t_end / s.solver.dt
            ),
        ));
    }
    Ok(FlowModel {
        yield_surface,
        potential,
        perzyna,
        noise,
        control,
    })
}
