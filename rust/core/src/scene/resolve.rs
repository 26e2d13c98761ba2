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
    let (kind, takes) = match s.kind {
        NoiseKind::None => ("none", "no other keys"),
        NoiseKind::Constant => ("constant", "sigma0, spatial"),
        NoiseKind::DraftFd => ("draft_fd", "c_fd, sigma_m, spatial"),
        NoiseKind::Fdt => ("fdt", "theta"),
    };
    let uses = |key: &str| takes.split(", ").any(|k| k == key);
    let keys: [(&str, Option<String>); 5] = [
        ("sigma0", s.sigma0.map(|x| format!("{x:?}"))),
        (
            "spatial",
            s.spatial.map(|x| format!("{x:?}").to_lowercase()),
        ),
        ("c_fd", s.c_fd.map(|x| format!("{x:?}"))),
        ("sigma_m", s.sigma_m.map(|x| format!("{x:?}"))),
        ("theta", s.theta.map(|x| format!("{x:?}"))),
    ];
    for (key, v) in keys {
        if !uses(key) {
            forbid("noise", kind, key, takes, &v)?;
        }
    }
    Ok(match s.kind {
        NoiseKind::None => Noise::None,
        NoiseKind::Constant => Noise::Constant {
            sigma0: need("noise", kind, "sigma0", "Pa s^0.5", &s.sigma0)?,
            spatial: s.spatial.unwrap_or(Spatial::Uniform),
        },
        NoiseKind::DraftFd => Noise::DraftFd {
            c_fd: need("noise", kind, "c_fd", "Pa s / (K m)", &s.c_fd)?,
            sigma_m: s.sigma_m.unwrap_or(0.0),
            spatial: s.spatial.unwrap_or(Spatial::Uniform),
        },
        NoiseKind::Fdt => Noise::Fdt {
            theta: need("noise", kind, "theta", "J", &s.theta)?,
        },
    })
}
