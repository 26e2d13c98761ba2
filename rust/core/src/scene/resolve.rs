//! `[loading]` and `[noise]` as written (a kind plus keys) into the typed
//! variants, with a clear error for a key the kind lacks or does not take.

use super::schema::{Loading, LoadingKind, LoadingSpec, Noise, NoiseKind, NoiseSpec, Spatial};
use crate::error::{Error, Result};

fn need<T: Clone>(section: &str, kind: &str, key: &str, unit: &str, v: &Option<T>) -> Result<T> {
    v.clone().ok_or_else(|| {
        Error::invalid(
            format!("{section}.{key}"),
            "missing",
            format!("{section} kind \"{kind}\" needs {key} ({unit})"),
        )
    })
}

fn forbid<T: std::fmt::Debug>(
    section: &str,
    kind: &str,
    key: &str,
    takes: &str,
    v: &Option<T>,
) -> Result<()> {
    match v {
        None => Ok(()),
        Some(x) => Err(Error::invalid(
            format!("{section}.{key}"),
            format!("{x:?}"),
            format!("is not a key of {section} kind \"{kind}\" (it takes {takes})"),
        )),
    }
}

pub fn loading(s: &LoadingSpec) -> Result<Loading> {
    let l = "loading";
    Ok(match s.kind {
        LoadingKind::Step => {
            let k = "step";
            forbid(l, k, "rise", "P", &s.rise)?;
            forbid(l, k, "duration", "P", &s.duration)?;
            forbid(l, k, "times", "P", &s.times)?;
            forbid(l, k, "values", "P", &s.values)?;
            Loading::Step {
                p: need(l, k, "P", "Pa", &s.p)?,
            }
        }
        LoadingKind::Ramp => {
            let k = "ramp";
            forbid(l, k, "duration", "P and rise", &s.duration)?;
            forbid(l, k, "times", "P and rise", &s.times)?;
            forbid(l, k, "values", "P and rise", &s.values)?;
            Loading::Ramp {
                p: need(l, k, "P", "Pa", &s.p)?,
                rise: need(l, k, "rise", "s", &s.rise)?,
            }
        }
        LoadingKind::Pulse => {
            let k = "pulse";
            forbid(l, k, "rise", "P and duration", &s.rise)?;
            forbid(l, k, "times", "P and duration", &s.times)?;
            forbid(l, k, "values", "P and duration", &s.values)?;
            Loading::Pulse {
                p: need(l, k, "P", "Pa", &s.p)?,
                duration: need(l, k, "duration", "s", &s.duration)?,
            }
        }
        LoadingKind::Table => {
            let k = "table";
            forbid(l, k, "P", "times and values", &s.p)?;
            forbid(l, k, "rise", "times and values", &s.rise)?;
            forbid(l, k, "duration", "times and values", &s.duration)?;
            Loading::Table {
                times: need(l, k, "times", "s", &s.times)?,
                values: need(l, k, "values", "Pa", &s.values)?,
            }
        }
    })
}

pub fn noise(s: &NoiseSpec) -> Result<Noise> {
    Ok(match s.kind {
        NoiseKind::None => {
            forbid("noise", "none", "sigma0", "no other keys", &s.sigma0)?;
            forbid("noise", "none", "spatial", "no other keys", &s.spatial)?;
            Noise::None
        }
        NoiseKind::Constant => Noise::Constant {
            sigma0: need("noise", "constant", "sigma0", "Pa s^0.5", &s.sigma0)?,
            spatial: s.spatial.unwrap_or(Spatial::Uniform),
        },
    })
}
