//! Scene text (TOML) or any serde source (a Python dict) into a `Scene`, with
//! the key path of the first problem in the message.

use super::schema::Scene;
use crate::error::{Error, Result};

/// Parse a TOML scene; `origin` (a file name or built-in name) prefixes errors.
pub fn from_toml(text: &str, origin: &str) -> Result<Scene> {
    let de = toml::Deserializer::parse(text).map_err(|e| Error::Parse(format!("{origin}: {e}")))?;
    from_deserializer(de).map_err(|e| match e {
        Error::Parse(m) => Error::Parse(format!("{origin}: {m}")),
        other => other,
    })
}

/// Deserialize a scene from any serde data source, reporting the key path.
pub fn from_deserializer<'de, D>(de: D) -> Result<Scene>
where
    D: serde::Deserializer<'de>,
    D::Error: std::fmt::Display,
{
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        let inner = inner.trim_end();
        if path == "." || path.is_empty() {
            Error::Parse(format!("scene: {inner}"))
        } else {
            Error::Parse(format!("scene key `{path}`: {inner}"))
        }
    })
}

pub fn to_toml(scene: &Scene) -> String {
    // Serializing these plain structs cannot fail: every map key is a string.
    toml::to_string(scene).unwrap_or_else(|e| format!("# cannot serialize scene: {e}\n"))
}
