//! The noise model as a scene writes it (`NoiseSpec`) and resolved (`Noise`).
//! Units: sigma0 in Pa s^0.5 (uniform) or Pa m^0.5 s^0.5 (white).

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Spatial {
    /// One random stress across the whole shell.
    #[default]
    Uniform,
    /// Independent at every radius (white in r and t).
    White,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseKind {
    #[default]
    None,
    Constant,
    /// The draft's fluctuation-dissipation strength, from the shell temperatures.
    DraftFd,
    /// Consistent fluctuation-dissipation: a random pressure at "temperature" theta.
    Fdt,
}

/// `[noise]` as written (flat, like `[loading]`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    pub kind: NoiseKind,
    /// Pa s^0.5 (uniform) or Pa m^0.5 s^0.5 (white).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma0: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spatial: Option<Spatial>,
    /// draft_fd: coefficient of sigma^2 = c_fd int 2 T eta dr + sigma_m^2
    /// (Pa s / (K m), so that sigma is in Pa s^0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c_fd: Option<f64>,
    /// draft_fd: floor strength (Pa s^0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<f64>,
    /// fdt: the fluctuation energy Theta (J); k_B T is thermal noise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta: Option<f64>,
}

/// The noise model, resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Noise {
    None,
    /// Constant strength sigma0: Pa s^0.5 (uniform) or Pa m^0.5 s^0.5 (white).
    Constant {
        sigma0: f64,
        spatial: Spatial,
    },
    /// sigma^2 = c_fd int_a^b 2 T eta(T) dr + sigma_m^2, with the given structure.
    DraftFd {
        c_fd: f64,
        sigma_m: f64,
        spatial: Spatial,
    },
    /// Random pressure of intensity 2 theta gamma / (16 pi^2 a^4), theta in J.
    Fdt {
        theta: f64,
    },
}

impl From<Noise> for NoiseSpec {
    fn from(n: Noise) -> Self {
        match n {
            Noise::None => NoiseSpec::default(),
            Noise::Constant { sigma0, spatial } => NoiseSpec {
                kind: NoiseKind::Constant,
                sigma0: Some(sigma0),
                spatial: Some(spatial),
                ..NoiseSpec::default()
            },
            Noise::DraftFd {
                c_fd,
                sigma_m,
                spatial,
            } => NoiseSpec {
                kind: NoiseKind::DraftFd,
                c_fd: Some(c_fd),
                sigma_m: Some(sigma_m),
                spatial: Some(spatial),
                ..NoiseSpec::default()
            },
            Noise::Fdt { theta } => NoiseSpec {
                kind: NoiseKind::Fdt,
                theta: Some(theta),
                ..NoiseSpec::default()
            },
        }
    }
}
