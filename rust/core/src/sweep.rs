//! Parameter sweeps: a scene document changed at dotted keys over the
//! cartesian product of their values. Both faces expand sweeps here (the CLI's
//! `--set key=v1,v2` and `stochpore.sweep`), so the point order, the key rules
//! and their messages are the same everywhere; each face then validates and
//! runs the points.

use crate::error::{Error, Result};
use serde_json::Value;

/// One swept key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub key: String,
    pub values: Vec<Value>,
    /// The values as written (the CLI's text; JSON for values given as data),
    /// for string columns and messages.
    pub raw: Vec<String>,
}

impl Axis {
    /// An axis of values given as data (`stochpore.sweep`'s dict).
    pub fn new(key: &str, values: Vec<Value>) -> Result<Axis> {
        check_key(key)?;
        if values.is_empty() {
            return Err(Error::Parse(format!(
                "sweep {key}: needs at least one value, got an empty list"
            )));
        }
        let raw = values
            .iter()
            .map(|v| match v {
                Value::String(s) => s.clone(),
                v => v.to_string(),
            })
            .collect();
        Ok(Axis {
            key: key.to_string(),
            values,
            raw,
        })
    }
}

/// A sweep key is a dotted path into the scene document, at least two deep.
pub fn check_key(key: &str) -> Result<()> {
    if key.split('.').count() < 2 || key.split('.').any(str::is_empty) {
        return Err(Error::Parse(format!(
            "sweep key '{key}': must be a dotted scene key such as 'loading.P' or 'geometry.a0'"
        )));
    }
    Ok(())
}

/// Split at commas outside brackets and quotes, so that a list value such as
/// `output.times=[0,1e-9]` stays whole.
fn split_values(s: &str) -> Vec<String> {
    let (mut out, mut cur, mut depth, mut quote) = (Vec::new(), String::new(), 0i32, None);
    for ch in s.chars() {
        match (ch, quote) {
            ('"' | '\'', None) => quote = Some(ch),
            (c, Some(q)) if c == q => quote = None,
            ('[' | '{', None) => depth += 1,
            (']' | '}', None) => depth -= 1,
            (',', None) if depth == 0 => {
                out.push(std::mem::take(&mut cur));
                continue;
            }
            _ => {}
        }
        cur.push(ch);
    }
    out.push(cur);
    out.into_iter().map(|v| v.trim().to_string()).collect()
}

/// A value as TOML would read it (1e9, true, [0, 1e-9], "x"); a bare word
/// that is not TOML (step, uniform) is a string.
fn parse_value(raw: &str) -> Result<Value> {
    let text = format!("v = {raw}");
    let v = match text.parse::<toml::Table>() {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or(toml::Value::String(raw.to_string())),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    serde_json::to_value(v).map_err(|e| Error::invalid("--set", raw, e.to_string()))
}

/// Parse the CLI's `section.key=v1,v2`.
pub fn parse_axis(spec: &str) -> Result<Axis> {
    let Some((key, vals)) = spec.split_once('=') else {
        return Err(Error::invalid(
            "--set",
            spec,
            "expected section.key=value[,value...], e.g. loading.P=1e9,2e9",
        ));
    };
    let key = key.trim();
    if check_key(key).is_err() {
        return Err(Error::invalid(
            "--set",
            spec,
            "the key must be a dotted scene key such as loading.P or geometry.a0",
        ));
    }
    let raw = split_values(vals);
    if raw.iter().any(String::is_empty) {
        return Err(Error::invalid(
            format!("--set {key}"),
            vals,
            "needs one or more comma-separated values",
        ));
    }
    let values = raw.iter().map(|r| parse_value(r)).collect::<Result<_>>()?;
    Ok(Axis {
        key: key.to_string(),
        values,
        raw,
    })
}

/// Set dotted `key` of the scene document `doc` (missing tables are created).
pub fn set_key(doc: &mut Value, key: &str, value: Value) -> Result<()> {
    check_key(key)?;
    let parts: Vec<&str> = key.split('.').collect();
    let mut node = doc;
    for (i, part) in parts.iter().enumerate() {
        let Some(obj) = node.as_object_mut() else {
            return Err(Error::Parse(format!(
                "sweep key '{key}': '{}' is a value, not a table of the scene",
                parts[..i].join(".")
            )));
        };
        if i + 1 == parts.len() {
            obj.insert(part.to_string(), value);
            return Ok(());
        }
        node = obj
            .entry(part.to_string())
            .or_insert_with(|| Value::Object(Default::default()));
    }
    Ok(())
}

/// Every combination of the axes' values, the last axis varying fastest:
/// per point, one value index per axis.
pub fn points(axes: &[Axis]) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new()];
    for ax in axes {
        out = out
            .into_iter()
            .flat_map(|p| {
                (0..ax.values.len()).map(move |i| {
                    let mut q = p.clone();
                    q.push(i);
                    q
                })
            })
            .collect();
    }
    out
}

/// The scene document of every point, in the order of [`points`]. A key
/// given twice is refused: its values belong in one axis.
pub fn expand(base: &Value, axes: &[Axis]) -> Result<Vec<(Vec<usize>, Value)>> {
    for (i, a) in axes.iter().enumerate() {
        if axes[..i].iter().any(|b| b.key == a.key) {
            return Err(Error::Parse(format!(
                "sweep key '{}': is given twice; list all its values in one --set",
                a.key
            )));
        }
    }
    points(axes)
        .into_iter()
        .map(|p| {
            let mut doc = base.clone();
            for (a, &i) in axes.iter().zip(&p) {
                set_key(&mut doc, &a.key, a.values[i].clone())?;
            }
            Ok((p, doc))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_split_outside_brackets() {
        let a = parse_axis("output.times=[0, 1e-9],5").unwrap();
        assert_eq!(a.raw, vec!["[0, 1e-9]", "5"]);
        assert!(a.values[0].is_array());
        let b = parse_axis("loading.kind=step,ramp").unwrap();
        assert_eq!(b.values[1], Value::String("ramp".into()));
        assert_eq!(
            parse_axis("loading.P=1e9").unwrap().values[0].as_f64(),
            Some(1e9)
        );
    }

    #[test]
    fn bad_specs_name_the_key() {
        for bad in [
            "loading.P",
            "P=1e9",
            "loading.P=",
            "loading.P=1e9,,2e9",
            ".P=1",
        ] {
            let e = parse_axis(bad).unwrap_err().to_string();
            assert!(e.contains("--set"), "{bad}: {e}");
        }
        let mut doc = serde_json::json!({"loading": {"P": 1.0}});
        let e = set_key(&mut doc, "loading.P.x", Value::from(1))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'loading.P' is a value"), "{e}");
        let e = Axis::new("P", vec![Value::from(1)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("sweep key 'P'"), "{e}");
    }

    #[test]
    fn product_varies_the_last_axis_fastest() {
        let a = parse_axis("loading.P=1,2").unwrap();
        let b = parse_axis("geometry.a0=3,4,5").unwrap();
        let p = points(&[a.clone(), b.clone()]);
        assert_eq!(p.len(), 6);
        assert_eq!(p[0], vec![0, 0]);
        assert_eq!(p[1], vec![0, 1]);
        assert_eq!(p[5], vec![1, 2]);
        let docs = expand(&serde_json::json!({}), &[a, b]).unwrap();
        assert_eq!(docs[5].1["geometry"]["a0"], Value::from(5));
    }
}
