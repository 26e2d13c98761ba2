//! `stochpore sweep`: a scene run over the cartesian product of parameter
//! values given as `--set section.key=v1,v2,...`, gathered into one tidy
//! moments table whose first columns are the parameters.

use serde_json::Value;
use std::path::Path;
use stochpore_core::Scene;
use stochpore_core::ensemble::{Column, ColumnData, Table};
use stochpore_core::error::{Error, Result};

/// One `--set`: a dotted scene key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub key: String,
    pub values: Vec<Value>,
    /// The values as written, for string columns and messages.
    pub raw: Vec<String>,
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

/// Parse `section.key=v1,v2`.
pub fn parse_axis(spec: &str) -> Result<Axis> {
    let Some((key, vals)) = spec.split_once('=') else {
        return Err(Error::invalid(
            "--set",
            spec,
            "expected section.key=value[,value...], e.g. loading.P=1e9,2e9",
        ));
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) || !key.contains('.') {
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

/// `base` with `key` (dotted) set to `value`; errors name the key.
pub fn with_value(base: &Scene, sets: &[(&str, &Value)]) -> Result<Scene> {
    let mut doc = serde_json::to_value(base)
        .map_err(|e| Error::invalid("scene", "<scene>", e.to_string()))?;
    for &(key, value) in sets {
        let parts: Vec<&str> = key.split('.').collect();
        let mut node = &mut doc;
        for (i, part) in parts.iter().enumerate() {
            let Some(obj) = node.as_object_mut() else {
                return Err(Error::invalid(
                    key,
                    value,
                    format!("`{}` is not a table of the scene", parts[..i].join(".")),
                ));
            };
            if i + 1 == parts.len() {
                obj.insert(part.to_string(), value.clone());
                break;
            }
            node = obj
                .entry(part.to_string())
                .or_insert_with(|| Value::Object(Default::default()));
        }
    }
    let scene = stochpore_core::scene::parse::from_deserializer(doc)?;
    stochpore_core::scene::validate::validate(&scene)?;
    Ok(scene)
}

/// Every combination of the axes' values, the first axis varying slowest:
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

/// The parameter column of one axis: f64 when every value is a number,
/// else the values as written.
pub fn axis_column(ax: &Axis, picks: &[usize]) -> ColumnData {
    if ax.values.iter().all(Value::is_number) {
        ColumnData::F64(
            picks
                .iter()
                .map(|&i| ax.values[i].as_f64().unwrap_or(f64::NAN))
                .collect(),
        )
    } else {
        ColumnData::Str(picks.iter().map(|&i| ax.raw[i].clone()).collect())
    }
}

/// Append `t`'s rows to `all` (which starts empty); the columns must match.
pub fn append(all: &mut Table, t: Table) -> Result<()> {
    if all.columns.is_empty() {
        *all = t;
        return Ok(());
    }
    let names = |t: &Table| t.columns.iter().map(|c| c.name.clone()).collect::<Vec<_>>();
    if names(all) != names(&t) {
        return Err(Error::invalid(
            "--set",
            names(&t).join(","),
            format!(
                "the sweep points give different columns ({}); sweep keys that keep the \
                 output layout",
                names(all).join(",")
            ),
        ));
    }
    for (Column { data: a, .. }, Column { data: b, .. }) in all.columns.iter_mut().zip(t.columns) {
        match (a, b) {
            (ColumnData::F64(a), ColumnData::F64(b)) => a.extend(b),
            (ColumnData::U64(a), ColumnData::U64(b)) => a.extend(b),
            (ColumnData::Str(a), ColumnData::Str(b)) => a.extend(b),
            _ => {
                return Err(Error::invalid(
                    "--set",
                    "<columns>",
                    "column types differ between sweep points",
                ));
            }
        }
    }
    Ok(())
}

/// The table as a JSON object of columns (NaN as null).
pub fn write_json(t: &Table, path: &Path) -> Result<()> {
    let mut m = serde_json::Map::new();
    for c in &t.columns {
        let v = match &c.data {
            ColumnData::F64(v) => serde_json::json!(v),
            ColumnData::U64(v) => serde_json::json!(v),
            ColumnData::Str(v) => serde_json::json!(v),
        };
        m.insert(c.name.clone(), v);
    }
    std::fs::write(path, Value::Object(m).to_string()).map_err(|e| Error::Output {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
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
        let base = Scene::load("iso-bench").unwrap();
        let v = Value::from(1e9);
        let e = with_value(&base, &[("loading.Px", &v)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("loading.Px"), "{e}");
        let neg = Value::from(-1.0);
        let e = with_value(&base, &[("geometry.a0", &neg)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("geometry.a0"), "{e}");
    }

    #[test]
    fn product_varies_the_last_axis_fastest() {
        let a = parse_axis("loading.P=1,2").unwrap();
        let b = parse_axis("geometry.a0=3,4,5").unwrap();
        let p = points(&[a, b]);
        assert_eq!(p.len(), 6);
        assert_eq!(p[0], vec![0, 0]);
        assert_eq!(p[1], vec![0, 1]);
        assert_eq!(p[5], vec![1, 2]);
    }
}
