//! The flow scene's material: elasticity, yield surface, flow potential
//! and Perzyna viscosity, checked and resolved.

use super::{absent, need, opt};
use crate::error::{Error, Result};
use crate::flow::loading::Elastic;
use crate::flow::perzyna::Perzyna;
use crate::flow::potential::Potential;
use crate::flow::scene::{
    Cone, ElasticitySpec, FlowSpec, PotentialKind, ViscosityLaw, ViscositySpec, YieldKind,
    YieldSpec,
};
use crate::flow::yield_surface::{YieldSurface, mohr_coulomb_match};
use crate::sections::check::{finite, non_negative, num, positive};

pub(super) fn elastic(e: &ElasticitySpec) -> Result<Elastic> {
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

pub(super) fn yield_surface(y: &YieldSpec) -> Result<YieldSurface> {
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

pub(super) fn potential(f: &FlowSpec, y: &YieldSpec) -> Result<Potential> {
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

pub(super) fn viscosity(v: &ViscositySpec, y: &YieldSurface, pot: &Potential) -> Result<Perzyna> {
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
