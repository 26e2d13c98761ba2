//! Scenes shipped inside the library (and so inside the wheel and the binary).

use super::{parse, schema::Scene};
use crate::error::{Error, Result};

pub struct BuiltinScene {
    pub name: &'static str,
    pub summary: &'static str,
    pub toml: &'static str,
}

pub const DEFAULT_SCENE: &str = "iso-bench";

pub const BUILTIN_SCENES: &[BuiltinScene] = &[
    BuiltinScene {
        name: "iso-bench",
        summary: "isothermal pore, 1 GPa step, uniform constant noise (the benchmark scene)",
        toml: include_str!("../../scenes/iso-bench.toml"),
    },
    BuiltinScene {
        name: "hmx-step",
        summary: "HMX at 300 K (isothermal Y, eta), 2 GPa step: cold, stiff viscous creep",
        toml: include_str!("../../scenes/hmx-step.toml"),
    },
    BuiltinScene {
        name: "hmx-hotspot",
        summary: "thermal HMX-draft pore, 1 GPa step: surface melting, ignition, T(r) profiles",
        toml: include_str!("../../scenes/hmx-hotspot.toml"),
    },
    BuiltinScene {
        name: "j2-creep",
        summary: "flow model: J2 Perzyna creep under constant shear stress, deviatoric noise",
        toml: include_str!("../../scenes/j2-creep.toml"),
    },
    BuiltinScene {
        name: "dp-triaxial",
        summary: "flow model: dense sand, Drucker-Prager 35 deg / dilatancy 10 deg, triaxial test",
        toml: include_str!("../../scenes/dp-triaxial.toml"),
    },
];

pub fn builtin_toml(name: &str) -> Result<&'static str> {
    BUILTIN_SCENES
        .iter()
        .find(|s| s.name == name)
        .map(|s| s.toml)
        .ok_or_else(|| Error::UnknownBuiltin {
            kind: "scene",
            name: name.to_string(),
            available: BUILTIN_SCENES
                .iter()
                .map(|s| s.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

pub fn builtin(name: &str) -> Result<Scene> {
    parse::from_toml(builtin_toml(name)?, name)
}
