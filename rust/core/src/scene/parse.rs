//! Scene text (TOML) or any serde source (a Python dict) into a `Scene`, with
//! the key path of the first problem in the message, in the project's words:
//! the key, the value, and what is allowed. No serde, toml or pythonize
//! wording reaches the user (`invalid type: ...`, `expected u64`, a caret at
//! line 1, column 1 for a missing section).

use super::schema::Scene;
use crate::error::{Error, Result};

/// Parse a TOML scene; `origin` (a file name or built-in name) prefixes errors.
pub fn from_toml(text: &str, origin: &str) -> Result<Scene> {
    let de = toml::Deserializer::parse(text).map_err(|e| syntax_error(origin, text, &e))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let line = inner.span().map(|s| line_of(text, s.start));
        Error::Parse(describe(&path, inner.message(), Some(origin), line))
    })
}

/// Deserialize a scene from any serde data source (a Python dict through
/// pythonize), reporting the key path first: `geometry.a0 = "big": must be
/// a number (m, the initial pore radius)`.
pub fn from_deserializer<'de, D>(de: D) -> Result<Scene>
where
    D: serde::Deserializer<'de>,
    D::Error: std::fmt::Display,
{
    crate::sections::de::with_key_path(de, |path, inner| describe(path, inner, None, None))
}

pub fn to_toml(scene: &Scene) -> String {
    // Serializing these plain structs cannot fail: every map key is a string.
    toml::to_string(scene).unwrap_or_else(|e| format!("# cannot serialize scene: {e}\n"))
}

/// 1-based line of byte `pos` of `text`.
fn line_of(text: &str, pos: usize) -> usize {
    let pos = pos.min(text.len());
    text.as_bytes()[..pos]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// A TOML syntax error (not a scene problem): where it is and what the
/// parser says, without the parser's source excerpt.
fn syntax_error(origin: &str, text: &str, e: &toml::de::Error) -> Error {
    let msg = e.message().trim_end().replace('\n', "; ");
    let msg = one_line(&msg);
    match e.span() {
        Some(s) => {
            let line = line_of(text, s.start);
            let src = one_line(text.lines().nth(line - 1).unwrap_or("").trim());
            Error::Parse(format!(
                "{origin}: line {line}: not valid TOML ({msg}): `{src}`"
            ))
        }
        None => Error::Parse(format!("{origin}: not valid TOML ({msg})")),
    }
}

pub(crate) use crate::sections::de::VALUE_MARK;

/// The sections of a pore scene and what each holds (for unknown-key and
/// missing-section messages).
const SECTIONS: &[(&str, &str, &str)] = &[
    (
        "model",
        "",
        "give model = \"pore\", or \"flow\" for the flow rule",
    ),
    ("description", "", "a string"),
    (
        "material",
        "name, rho, Y, eta, Y1, Tm, eta_m, B, cv",
        "give name = \"HMX\" or rho, Y, eta",
    ),
    (
        "geometry",
        "a0, b0, alpha0",
        "give a0 and b0 (m), or a0 and alpha0",
    ),
    (
        "loading",
        "kind, P, rise, duration, times, values",
        "give kind = \"step\" and P (Pa)",
    ),
    (
        "physics",
        "thermal, shells, spatial_rtol, discretization, inertia, T0",
        "",
    ),
    ("noise", "kind, sigma0, spatial, c_fd, sigma_m, theta", ""),
    (
        "solver",
        "method, dt, brownian, adaptive, rtol, atol, dt_min, dt_max, richardson",
        "",
    ),
    ("ensemble", "paths, seed, chunk, target_sem", ""),
    (
        "ensemble.target_sem",
        "relative, absolute, variables, times, batch",
        "give relative or absolute",
    ),
    (
        "output",
        "t_end, times, variables, quantiles, sample_paths, collapse, collapsed, \
         quantile_accuracy, histogram_bins, histogram_range, hotspot_T, T_ign, profiles",
        "give t_end (s)",
    ),
];

const VARIABLES: &str = "a, v, alpha, b, porosity, P, T_surface, T_max, hotspot_radius, heat, \
                         kinetic, work, noise_work, balance, steps, rejected";

/// What a key of the pore schema allows, in the project's words. Indices
/// (`[2]`) are looked up as `[]`.
pub fn allowed(path: &str) -> Option<String> {
    let key = strip_indices(path);
    let s = |x: &str| Some(x.to_string());
    match key.as_str() {
        "model" => s("\"pore\" (or \"flow\" for the flow rule)"),
        "description" => s("a string"),
        "material"
        | "geometry"
        | "loading"
        | "physics"
        | "noise"
        | "solver"
        | "ensemble"
        | "output"
        | "ensemble.target_sem" => Some(format!(
            "a table of {}",
            SECTIONS.iter().find(|x| x.0 == key).map_or("keys", |x| x.1)
        )),
        "material.name" => Some(format!(
            "the name of a built-in material ({})",
            super::material::builtin_materials()
                .iter()
                .map(|m| m.name)
                .collect::<Vec<_>>()
                .join(", ")
        )),
        "material.rho" => s("a number (kg/m^3, the solid density)"),
        "material.Y" => s("a number (Pa, the yield stress)"),
        "material.eta" => s("a number (Pa s, the viscosity)"),
        "material.Y1" => s("a number (Pa, the cold yield stress of Y(T))"),
        "material.Tm" => s("a number (K, the melting temperature)"),
        "material.eta_m" => s("a number (Pa s, the viscosity at the melting point)"),
        "material.B" => s("a number (K, the Arrhenius constant of eta(T))"),
        "material.cv" => s("a number (J/(kg K), the specific heat)"),
        "geometry.a0" => s("a number (m, the initial pore radius)"),
        "geometry.b0" => s("a number (m, the initial outer radius)"),
        "geometry.alpha0" => s("a number (the initial distension b0^3/(b0^3 - a0^3), > 1)"),
        "loading.kind" => s("one of \"step\", \"ramp\", \"pulse\", \"table\""),
        "loading.P" => s("a number (Pa, the applied pressure)"),
        "loading.rise" => s("a number (s, the ramp's rise time)"),
        "loading.duration" => s("a number (s, the pulse duration)"),
        "loading.times" => s("a list of times (s)"),
        "loading.times[]" => s("a number (s)"),
        "loading.values" => s("a list of pressures (Pa)"),
        "loading.values[]" => s("a number (Pa)"),
        "physics.thermal" => s("true or false"),
        "physics.shells" => s("a whole number of shells (2 to 4096) or \"auto\""),
        "physics.spatial_rtol" => s("a number (the relative spatial error of shells = \"auto\")"),
        "physics.inertia" => s("true, false or \"auto\""),
        "physics.discretization" => s("\"nodes\" or \"cells\""),
        "physics.T0" => s("a number (K, the initial temperature)"),
        "noise.kind" => s("one of \"none\", \"constant\", \"draft_fd\", \"fdt\""),
        "noise.sigma0" => s("a number (Pa s^0.5, or Pa m^0.5 s^0.5 for white noise)"),
        "noise.spatial" => s("\"uniform\" or \"white\""),
        "noise.c_fd" => s("a number (Pa s/(K m))"),
        "noise.sigma_m" => s("a number (Pa s^0.5)"),
        "noise.theta" => s("a number (J, the fluctuation energy)"),
        "solver.method" => s("one of \"euler\", \"heun\", \"implicit\", \"platen15\", \"auto\""),
        "solver.dt" => s("a number (s, the largest step)"),
        "solver.brownian" => s("\"stream\" or \"tree\""),
        "solver.adaptive" | "solver.richardson" | "output.profiles" => s("true or false"),
        "solver.rtol" => s("a number (the relative tolerance, in (0, 1))"),
        "solver.atol" => s("a number (m, the absolute tolerance on a)"),
        "solver.dt_min" => s("a number (s, the smallest adaptive step)"),
        "solver.dt_max" => s("a number (s, the base step of adaptive runs)"),
        "ensemble.paths" => s("a whole number of paths (>= 1)"),
        "ensemble.seed" => s("a whole number (>= 0)"),
        "ensemble.chunk" => s("a whole number of paths per work item (>= 1)"),
        "ensemble.target_sem.relative" => s("a number (sem / |mean|, > 0)"),
        "ensemble.target_sem.absolute" => s("a number (the variable's unit, > 0)"),
        "ensemble.target_sem.variables" => s("a list of output variable names"),
        "ensemble.target_sem.variables[]" | "output.variables[]" => {
            Some(format!("one of {VARIABLES}"))
        }
        "ensemble.target_sem.times" => s("a list of output times (s)"),
        "ensemble.target_sem.times[]" | "output.times[]" => s("a number (s)"),
        "ensemble.target_sem.batch" => s("a whole number of paths, a multiple of 64"),
        "output.t_end" => s("a number (s, the end of the simulated window)"),
        "output.times" => s("a count of output times (a whole number >= 2) or a list of times (s)"),
        "output.variables" => Some(format!("a list of variable names ({VARIABLES})")),
        "output.quantiles" => s("a list of numbers strictly between 0 and 1"),
        "output.quantiles[]" => s("a number strictly between 0 and 1"),
        "output.sample_paths" => s("a whole number of paths (>= 0)"),
        "output.collapse" => s("a number (the collapse radius as a fraction of a0, in (0, 1))"),
        "output.collapsed" => s("\"freeze\" or \"drop\""),
        "output.quantile_accuracy" => s("a number in [1e-4, 0.1]"),
        "output.histogram_bins" => s("a whole number of bins (0 to 10000)"),
        "output.histogram_range" => s("a table of variable = [lo, hi]"),
        "output.hotspot_T" => s("a number (K)"),
        "output.T_ign" => s("a number (K, the ignition threshold)"),
        k if k.starts_with("output.histogram_range.") => {
            if k.ends_with("[]") {
                s("a number (the variable's unit)")
            } else {
                s("a list [lo, hi] of two numbers")
            }
        }
        _ => None,
    }
}

fn strip_indices(path: &str) -> String {
    let mut out = String::with_capacity(path.len());
    let mut in_index = false;
    for c in path.chars() {
        match c {
            '[' => {
                in_index = true;
                out.push_str("[]");
            }
            ']' => in_index = false,
            _ if in_index => {}
            _ => out.push(c),
        }
    }
    out
}

/// `a`, `b` and `c` from serde's "`a`, `b`, `c`" listing.
fn unquote_list(s: &str) -> String {
    s.replace('`', "")
}

/// The offending value from serde's description of it (`string "big"`,
/// `integer `5``, `floating point `1.5``, `boolean `true``, `sequence`,
/// `map`): `Ok(value)` for a scalar, `Err(words)` for a list or table.
fn unexpected(desc: &str) -> std::result::Result<String, String> {
    let d = desc.trim();
    if let Some(s) = d.strip_prefix("string ") {
        return Ok(s.to_string());
    }
    for p in ["integer ", "floating point ", "boolean ", "character "] {
        if let Some(v) = d.strip_prefix(p) {
            // `5`, or `1180591620717411303424` as u128
            return Ok(between(v, "`", "`").unwrap_or(v).to_string());
        }
    }
    if d.contains("variant") {
        return Err("a table".into());
    }
    Err(match d {
        "sequence" => "a list".into(),
        "map" => "a table".into(),
        "unit value" | "unit" | "null" => "None".into(),
        "option" => "an optional value".into(),
        other => other.trim_matches('`').to_string(),
    })
}

/// serde's "expected ..." (a type) in words, for a key without an entry.
fn expected_words(exp: &str) -> String {
    let e = exp.trim();
    match e {
        "f64" | "f32" => "a number".into(),
        "u64" | "u32" | "u16" | "u8" | "usize" => "a whole number (>= 0)".into(),
        "i64" | "i32" => "a whole number".into(),
        "a boolean" | "bool" => "true or false".into(),
        "a string" => "a string".into(),
        "a sequence" => "a list".into(),
        _ => unquote_list(e),
    }
}

/// The key of the `field` of the table at `parent` ("." is the top).
fn join(parent: &str, field: &str) -> String {
    if parent == "." || parent.is_empty() {
        field.to_string()
    } else {
        format!("{parent}.{field}")
    }
}

fn between<'a>(s: &'a str, open: &str, close: &str) -> Option<&'a str> {
    let i = s.find(open)? + open.len();
    let j = s[i..].find(close)? + i;
    Some(&s[i..j])
}

/// One message for a deserialization error at `path` (serde_path_to_error's
/// form, "." at the top) whose underlying message is `inner`. With an
/// `origin` (a TOML file) the message starts with it; otherwise with the key.
pub fn describe(path: &str, inner: &str, origin: Option<&str>, line: Option<usize>) -> String {
    one_line(&describe_raw(path, inner, origin, line))
}

/// `s` on one line: control characters (a newline in a value) escaped.
fn one_line(s: &str) -> String {
    s.chars()
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect()
}

fn describe_raw(path: &str, inner: &str, origin: Option<&str>, line: Option<usize>) -> String {
    let inner = inner.trim();
    let at = |key: &str, text: String| -> String {
        let located = match line {
            Some(l) => format!("{text} (line {l})"),
            None => text,
        };
        match origin {
            Some(o) => format!("{o}: {key}{located}"),
            None => format!("{key}{located}"),
        }
    };
    let allowed_or = |key: &str, fallback: String| allowed(key).unwrap_or(fallback);
    // Missing sections and keys: no line (the span is the enclosing table).
    if let Some(field) = inner
        .strip_prefix("missing field `")
        .and_then(|r| r.strip_suffix('`'))
    {
        let key = join(path, field);
        let section = SECTIONS.iter().find(|s| s.0 == key);
        let hint = section.map(|s| s.2).unwrap_or("");
        let is_section = section.is_some_and(|s| !s.1.is_empty());
        return match (origin, is_section) {
            (Some(o), true) => format!(
                "{o}: missing section [{key}]{}",
                if hint.is_empty() {
                    String::new()
                } else {
                    format!(" ({hint})")
                }
            ),
            (None, true) => format!("{key}: missing section ({hint})"),
            (o, false) => {
                let what = if hint.is_empty() {
                    format!("give {}", allowed_or(&key, "a value".into()))
                } else {
                    hint.to_string()
                };
                match o {
                    Some(o) => format!("{o}: missing key {key} ({what})"),
                    None => format!("{key}: missing ({what})"),
                }
            }
        };
    }
    if let Some(rest) = inner.strip_prefix("unknown field `") {
        let field = rest.split('`').next().unwrap_or("");
        // serde_path_to_error puts the unknown key itself at the path's end.
        let path = match path.strip_suffix(field) {
            Some("") => ".",
            Some(p) if p.ends_with('.') => &p[..p.len() - 1],
            _ => path,
        };
        let key = join(path, field);
        let parent = if path == "." || path.is_empty() {
            "the scene".to_string()
        } else {
            format!("[{}]", strip_indices(path))
        };
        let takes = SECTIONS
            .iter()
            .find(|s| s.0 == strip_indices(path))
            .map(|s| s.1.to_string())
            .or_else(|| {
                between(rest, "expected one of ", "\u{0}")
                    .or_else(|| rest.split("expected one of ").nth(1))
                    .map(unquote_list)
            });
        let takes = if path == "." || path.is_empty() {
            Some(
                "model, description, [material], [geometry], [loading], [physics], [noise], \
                 [solver], [ensemble], [output]"
                    .to_string(),
            )
        } else {
            takes
        };
        let text = match takes {
            Some(t) => format!(": unknown key; {parent} takes {t}"),
            None => format!(": unknown key; {parent} takes no keys"),
        };
        return at(&key, text);
    }
    if let Some(field) = inner
        .strip_prefix("duplicate field `")
        .and_then(|r| r.strip_suffix('`'))
    {
        return at(&join(path, field), ": given twice".into());
    }
    let key = if path == "." || path.is_empty() {
        "scene".to_string()
    } else {
        path.to_string()
    };
    if let Some(rest) = inner.strip_prefix(VALUE_MARK) {
        return at(&key, format!(" = {rest}"));
    }
    if let Some(rest) = inner.strip_prefix("unknown variant `") {
        let value = rest.split('`').next().unwrap_or("");
        let allowed = allowed_or(
            &key,
            rest.split("expected ")
                .nth(1)
                .map(unquote_list)
                .unwrap_or_else(|| "another value".into()),
        );
        return at(&key, format!(" = \"{value}\": must be {allowed}"));
    }
    for prefix in ["invalid type: ", "invalid value: "] {
        if let Some(rest) = inner.strip_prefix(prefix) {
            let (got, exp) = match rest.rfind(", expected ") {
                Some(i) => (&rest[..i], &rest[i + ", expected ".len()..]),
                None => (rest, ""),
            };
            let allowed = allowed_or(&key, expected_words(exp));
            return match unexpected(got) {
                Ok(v) => at(&key, format!(" = {v}: must be {allowed}")),
                Err(words) => at(&key, format!(": got {words}; must be {allowed}")),
            };
        }
    }
    if let Some(rest) = inner.strip_prefix("invalid length ") {
        let n = rest.split(',').next().unwrap_or("?");
        let allowed = allowed_or(
            &key,
            rest.split("expected ")
                .nth(1)
                .map(expected_words)
                .unwrap_or_default(),
        );
        return at(&key, format!(": got {n} entries; must be {allowed}"));
    }
    // Anything else (a Python type error through pythonize, a number out of
    // range): what the key allows, and the source's words as the detail.
    match allowed(&key) {
        Some(a) => {
            let got = python_type(inner)
                .map(|t| format!("got {t}; "))
                .unwrap_or_default();
            at(&key, format!(": {got}must be {a}"))
        }
        None => at(&key, format!(": {inner}")),
    }
}

/// The Python type named in a pythonize / PyErr message (`... not str`,
/// `'float' object cannot be interpreted as an integer`), if any.
fn python_type(msg: &str) -> Option<String> {
    let name = if let Some(i) = msg.rfind(", not ") {
        msg[i + 6..].trim_matches(|c: char| !c.is_alphanumeric() && c != '_')
    } else if let Some(i) = msg.find("' object") {
        msg[..i].rsplit('\'').next().unwrap_or("")
    } else if msg.contains("expected either a str or dict") {
        return Some("a value that is not a string".into());
    } else {
        return None;
    };
    let words = match name {
        "str" => "a string",
        "float" => "a float",
        "int" => "an integer",
        "list" => "a list",
        "dict" => "a dict",
        "tuple" => "a tuple",
        "bool" => "a bool",
        "NoneType" => "None",
        "" => return None,
        other => return Some(format!("a {other}")),
    };
    Some(words.into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_key_value_and_allowed() {
        let d = |p, i| describe(p, i, None, None);
        assert_eq!(
            d("geometry.a0", "invalid type: string \"big\", expected f64"),
            "geometry.a0 = \"big\": must be a number (m, the initial pore radius)"
        );
        assert_eq!(
            d(
                "ensemble.paths",
                "invalid value: integer `-64`, expected u64"
            ),
            "ensemble.paths = -64: must be a whole number of paths (>= 1)"
        );
        assert_eq!(
            d("geometry.a0", "invalid type: sequence, expected f64"),
            "geometry.a0: got a list; must be a number (m, the initial pore radius)"
        );
        assert_eq!(
            d("geometry", "missing field `a0`"),
            "geometry.a0: missing (give a number (m, the initial pore radius))"
        );
        assert_eq!(
            describe(".", "missing field `material`", Some("scene.toml"), Some(1)),
            "scene.toml: missing section [material] (give name = \"HMX\" or rho, Y, eta)"
        );
        assert_eq!(
            describe(".", "missing field `model`", Some("s.toml"), None),
            "s.toml: missing key model (give model = \"pore\", or \"flow\" for the flow rule)"
        );
        assert!(
            d(
                "noise.color",
                "unknown field `color`, expected one of `kind`, `sigma0`"
            )
            .starts_with("noise.color: unknown key; [noise] takes kind, sigma0, spatial")
        );
        assert_eq!(
            d(
                "solver.method",
                "unknown variant `rk4`, expected one of `euler`, `heun`"
            ),
            "solver.method = \"rk4\": must be one of \"euler\", \"heun\", \"implicit\", \
             \"platen15\", \"auto\""
        );
        assert_eq!(
            d("geometry.a0", "TypeError: must be real number, not str"),
            "geometry.a0: got a string; must be a number (m, the initial pore radius)"
        );
        assert_eq!(
            d("noise.kind", "expected either a str or dict for enum"),
            "noise.kind: got a value that is not a string; must be one of \"none\", \
             \"constant\", \"draft_fd\", \"fdt\""
        );
        assert_eq!(
            d(
                "output.quantiles[2]",
                "invalid type: string \"x\", expected f64"
            ),
            "output.quantiles[2] = \"x\": must be a number strictly between 0 and 1"
        );
    }
}
