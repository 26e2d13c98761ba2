//! Scene dicts from Python: a value of the wrong type is a `SceneError` in
//! the core's words, naming the dotted key and the value.

use crate::errors::SceneError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A scene from a Python dict. A value of the wrong type is a `SceneError`
/// naming the dotted key, the value and what the key takes, e.g.
/// ``scene key `loading.P` = '1 GPa' (str): must be a number``, never the
/// conversion's own exception text.
pub fn depythonize_scene<T: serde::de::DeserializeOwned>(d: &Bound<'_, PyAny>) -> PyResult<T> {
    if !d.is_instance_of::<PyDict>() {
        return Err(SceneError::new_err(format!(
            "scene = {}: must be a dict of sections (the TOML file's layout), not {}",
            short_repr(d),
            type_name(d)
        )));
    }
    let mut de = pythonize::Depythonizer::from_object(d);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        // A segment serde could not name (a map key) ends the path at its parent.
        let mut path = e.path().to_string();
        while let Some(p) = path.strip_suffix(".?") {
            path = p.to_string();
        }
        let value = lookup(d, e.path());
        let inner = e.into_inner().to_string();
        // The core's words first (the same as for a TOML file); Python's own
        // conversion texts it does not know become what the key takes.
        let core = stochpore_core::scene::parse::describe(&path, inner.trim_end(), None, None);
        let msg = if core.contains("TypeError") || core.contains("OverflowError") {
            conversion_message(&path, value.as_ref(), inner.trim_end())
        } else {
            match (value, core.strip_prefix(&format!("{path}:"))) {
                // The value, when the words lack it: `loading.P = '1 GPa': got a string ...`.
                (Some(v), Some(rest)) if !v.is_instance_of::<PyDict>() => {
                    format!("{path} = {}:{rest}", short_repr(&v))
                }
                _ => core,
            }
        };
        SceneError::new_err(msg)
    })
}

/// The value at a serde path inside nested dicts and lists, if it is there.
fn lookup<'py>(
    root: &Bound<'py, PyAny>,
    path: &serde_path_to_error::Path,
) -> Option<Bound<'py, PyAny>> {
    use serde_path_to_error::Segment;
    let mut cur = root.clone();
    for seg in path.iter() {
        cur = match seg {
            Segment::Map { key } => cur.get_item(key.as_str()).ok()?,
            Segment::Seq { index } => cur.get_item(*index).ok()?,
            Segment::Enum { .. } => return None,
            Segment::Unknown => break,
        };
    }
    Some(cur)
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map_or_else(|_| "object".into(), |n| n.to_string())
}

fn short_repr(v: &Bound<'_, PyAny>) -> String {
    let r = v.repr().map_or_else(|_| "?".into(), |r| r.to_string());
    if r.chars().count() > 80 {
        format!("{}...", r.chars().take(77).collect::<String>())
    } else {
        r
    }
}

/// The message of a scene dict that does not convert: the key, the value and
/// what is allowed. Python's own conversion texts ("TypeError: must be real
/// number, not str") become what the key takes.
fn conversion_message(path: &str, value: Option<&Bound<'_, PyAny>>, inner: &str) -> String {
    let allowed = [
        ("must be real number", "must be a number"),
        (
            "cannot be interpreted as an integer",
            "must be a whole number",
        ),
        ("to 'PyInt'", "must be a whole number"),
        ("negative int to unsigned", "must be a whole number >= 0"),
        ("too big to convert", "must be a whole number below 2^64"),
        ("too large to convert", "must be a whole number below 2^64"),
        ("out of range", "must be a whole number below 2^64"),
        ("to 'PyString'", "must be a string"),
        ("to 'str'", "must be a string"),
        ("to 'PyBool'", "must be true or false"),
        ("to 'PyMapping'", "must be a table (a dict)"),
        ("to 'PyDict'", "must be a table (a dict)"),
        ("to 'PySequence'", "must be a list"),
        ("to 'PyList'", "must be a list"),
        (
            "unsupported type",
            "must be a number, string, bool, list or dict",
        ),
        (
            "unexpected type",
            "must be a number, string, bool, list or dict",
        ),
        ("dict keys must have type str", "must have string keys"),
        (
            "str or dict for enum",
            "must be a string (one of the names the key takes)",
        ),
    ]
    .iter()
    .find(|(pat, _)| inner.contains(pat))
    .map(|(_, allowed)| *allowed);
    let key = if path == "." || path.is_empty() {
        "scene"
    } else {
        path
    };
    match (value, allowed) {
        (Some(v), Some(allowed)) => {
            format!("{key} = {} ({}): {allowed}", short_repr(v), type_name(v))
        }
        (None, Some(allowed)) => format!("{key}: {allowed}"),
        // serde's own messages ("unknown field `x`", "unknown variant"): the
        // core says them in the project's words, led by the key, as for TOML.
        _ => stochpore_core::scene::parse::describe(path, inner, None, None),
    }
}
