//! Built-in materials and the resolution of `[material]` into the constants a
//! model needs. Sources are given per entry; see MODEL.md's material table.

use super::schema::Material;
use crate::error::{Error, Result};

pub struct BuiltinMaterial {
    pub name: &'static str,
    pub source: &'static str,
    pub values: Material,
}

fn entry(name: &'static str, source: &'static str, v: [Option<f64>; 6]) -> BuiltinMaterial {
    let [rho, cv, y1, tm, eta_m, b] = v;
    BuiltinMaterial {
        name,
        source,
        values: Material {
            name: None,
            rho,
            y: None,
            eta: None,
            y1,
            tm,
            eta_m,
            b,
            cv,
        },
    }
}

/// rho (kg/m^3), Cv (J/(kg K)), Y1 (Pa), Tm (K), eta_m (Pa s), B (K).
pub fn builtin_materials() -> Vec<BuiltinMaterial> {
    vec![
        entry(
            "HMX",
            "rho, Cv: Saurel et al. 2018 App. A; Y1 from Y(300 K) = 0.26 GPa; \
             Tm, eta_m, B fitted to Bedrov, Smith and Sewell, J. Chem. Phys. 112, 7203 (2000)",
            [
                Some(1903.0),
                Some(1444.0),
                Some(5.72e8),
                Some(550.0),
                Some(0.45),
                Some(7750.0),
            ],
        ),
        entry(
            "HMX-draft",
            "the research draft's B = 5765 K; Y1 and eta_m from Nesterenko's book example",
            [
                Some(1903.0),
                Some(1444.0),
                Some(4.0e8),
                Some(550.0),
                Some(2.0e-3),
                Some(5765.0),
            ],
        ),
        entry(
            "copper",
            "Nesterenko, Dynamics of Heterogeneous Materials (2001), example values",
            [
                Some(8930.0),
                Some(385.0),
                Some(4.0e8),
                Some(1356.0),
                Some(2.0e-3),
                Some(5765.26),
            ],
        ),
        entry(
            "Al-6061",
            "MatWeb, Al 6061-T6: Y(300 K) = 276 MPa, so Y1 = Y/(1 - 300/855); no viscosity data",
            [
                Some(2700.0),
                Some(896.0),
                Some(2.76e8 / (1.0 - 300.0 / 855.0)),
                Some(855.0),
                None,
                None,
            ],
        ),
    ]
}

pub fn find_material(name: &str) -> Result<BuiltinMaterial> {
    let all = builtin_materials();
    let names: Vec<&str> = all.iter().map(|m| m.name).collect();
    let available = names.join(", ");
    all.into_iter()
        .find(|m| m.name.eq_ignore_ascii_case(name))
        .ok_or(Error::UnknownBuiltin {
            kind: "material",
            name: name.to_string(),
            available,
        })
}

/// Constants of the isothermal model at temperature `t0` (K).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct IsothermalMaterial {
    /// Solid density (kg/m^3).
    pub rho: f64,
    /// Yield stress (Pa).
    #[serde(rename = "Y")]
    pub y: f64,
    /// Viscosity (Pa s).
    pub eta: f64,
}

/// Built-in values first, then the scene's own keys on top.
pub fn merged(m: &Material) -> Result<Material> {
    let base = match &m.name {
        Some(n) => {
            find_material(n)
                .map_err(|_| {
                    Error::invalid(
                        "material.name",
                        format!("{n:?}"),
                        format!(
                            "unknown built-in material '{}'; available: {}",
                            n.escape_debug(),
                            builtin_materials()
                                .iter()
                                .map(|m| m.name)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })?
                .values
        }
        None => Material::default(),
    };
    let pick = |own: Option<f64>, b: Option<f64>| own.or(b);
    Ok(Material {
        name: m.name.clone(),
        rho: pick(m.rho, base.rho),
        y: pick(m.y, base.y),
        eta: pick(m.eta, base.eta),
        y1: pick(m.y1, base.y1),
        tm: pick(m.tm, base.tm),
        eta_m: pick(m.eta_m, base.eta_m),
        b: pick(m.b, base.b),
        cv: pick(m.cv, base.cv),
    })
}

/// Y and eta at T0: given directly, or from Y(T) = Y1 (1 - T/Tm) and
/// eta(T) = eta_m exp[B (1/T - 1/Tm)].
pub fn isothermal(m: &Material, t0: f64) -> Result<IsothermalMaterial> {
    let m = merged(m)?;
    let rho = m.rho.ok_or_else(|| {
        Error::invalid(
            "material.rho",
            "missing",
            "give the solid density (kg/m^3) or a built-in name",
        )
    })?;
    let y = match (m.y, m.y1, m.tm) {
        (Some(y), _, _) => y,
        (None, Some(y1), Some(tm)) => y1 * (1.0 - t0 / tm).max(0.0),
        _ => {
            return Err(Error::invalid(
                "material.Y",
                "missing",
                "give Y (Pa), or Y1 (Pa) and Tm (K)",
            ));
        }
    };
    let eta = match (m.eta, m.eta_m, m.b, m.tm) {
        (Some(e), _, _, _) => e,
        // The crate's own exp kernel, not the platform's: the same bits on any machine.
        (None, Some(em), Some(b), Some(tm)) => {
            em * crate::lanes::Real::exp(b * (1.0 / t0 - 1.0 / tm))
        }
        _ => {
            return Err(Error::invalid(
                "material.eta",
                "missing",
                "give eta (Pa s), or eta_m (Pa s), B (K) and Tm (K)",
            ));
        }
    };
    Ok(IsothermalMaterial { rho, y, eta })
}

/// Constants of the thermal model: Y(T) from Y1 and Tm, eta(T) from eta_m
/// and B (a material without viscosity data, such as Al-6061, has eta = 0).
pub fn thermal(m: &Material) -> Result<crate::models::pore_thermal::ThermalMaterial> {
    for (key, given) in [("material.Y", m.y), ("material.eta", m.eta)] {
        if let Some(x) = given {
            return Err(Error::invalid(
                key,
                super::validate::num(x),
                "a thermal scene derives it from the temperature (Y1 and Tm; eta_m, B and Tm); \
                 remove it or set physics.thermal = false",
            ));
        }
    }
    let m = merged(m)?;
    let need = |key: &str, v: Option<f64>, what: &str| {
        v.ok_or_else(|| {
            Error::invalid(
                format!("material.{key}"),
                "missing",
                format!("a thermal scene needs {what}, or a built-in material name"),
            )
        })
    };
    let eta_m = m.eta_m.unwrap_or(0.0);
    let b = match (m.eta_m, m.b) {
        (Some(e), None) if e > 0.0 => {
            return Err(Error::invalid(
                "material.B",
                "missing",
                "eta_m > 0 needs the Arrhenius constant B (K)",
            ));
        }
        (_, b) => b.unwrap_or(0.0),
    };
    Ok(crate::models::pore_thermal::ThermalMaterial {
        rho: need("rho", m.rho, "the density rho (kg/m^3)")?,
        cv: need("cv", m.cv, "the specific heat cv (J/(kg K))")?,
        y1: need("Y1", m.y1, "the cold yield stress Y1 (Pa)")?,
        tm: need("Tm", m.tm, "the melting temperature Tm (K)")?,
        eta_m,
        b,
    })
}

/// The constants at T0 a plan needs for stability limits and the isothermal
/// model: a thermal scene's from Y(T) and eta(T), else `isothermal`.
pub fn at_t0(m: &Material, t0: f64, thermal: bool) -> Result<IsothermalMaterial> {
    if thermal {
        let t = self::thermal(m)?;
        Ok(IsothermalMaterial {
            rho: t.rho,
            y: t.yield_stress(t0),
            eta: t.viscosity(t0),
        })
    } else {
        isothermal(m, t0)
    }
}
