//! The flow scene's loading: tensors as written, the loading history and
//! its control mode, checked and resolved.

use super::material::elastic;
use super::{SYMMETRY_TOL, absent, list, need};
use crate::error::{Error, Result};
use crate::flow::loading::{Control, TensorPath};
use crate::flow::scene::{ControlKind, FlowLoadingSpec, FlowScene, PathKind, TensorSpec};
use crate::flow::tensor::{COMPONENTS, Sym, asymmetry, from_rows, from_voigt};
use crate::sections::check::{finite, non_negative, num, positive};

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

pub(super) fn control(s: &FlowScene) -> Result<Control> {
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
