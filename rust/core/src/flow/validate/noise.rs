//! The flow scene's `[noise]`, checked and resolved.

use super::{absent, need};
use crate::error::Result;
use crate::flow::noise::{FlowNoise, Gating, Strength, Structure};
use crate::flow::scene::{FlowNoiseSpec, GatingSpec, StrengthSpec, StructureSpec};
use crate::sections::check::{non_negative, positive};

pub(super) fn noise(n: &FlowNoiseSpec) -> Result<Option<FlowNoise>> {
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
