//! Strict readers of scene values: counts that may be written as integral
//! floats, and booleans that are only true or false.

use serde::Deserializer;

/// Deserialize a scene from any serde source; a failure becomes
/// `Error::Parse(describe(key path, message))`, so each model words its own
/// parse errors around the same key path.
pub fn with_key_path<'de, D, T>(
    de: D,
    describe: impl FnOnce(&str, &str) -> String,
) -> crate::error::Result<T>
where
    D: Deserializer<'de>,
    D::Error: std::fmt::Display,
    T: serde::Deserialize<'de>,
{
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        crate::error::Error::Parse(describe(&path, inner.trim_end()))
    })
}

/// Marker that a custom error of the scene visitors starts with a value:
/// `@ -3: a count ...` becomes `output.times = -3: a count ...`.
pub(crate) const VALUE_MARK: &str = "@ ";

/// `x` as a whole number >= 0 if it is one (1e5 is a count; 1.5 is not).
pub fn whole(x: f64) -> Option<u64> {
    (x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x < 1.8e19).then_some(x as u64)
}

/// A count: a whole number >= 0, given as an integer or as an integral float
/// (`paths = 1e5`).
pub(crate) fn count_u64<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    struct V;
    impl serde::de::Visitor<'_> for V {
        type Value = u64;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a whole number")
        }
        fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<u64, E> {
            Ok(n)
        }
        fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<u64, E> {
            u64::try_from(n).map_err(|_| {
                E::invalid_value(serde::de::Unexpected::Signed(n), &"a whole number >= 0")
            })
        }
        fn visit_f64<E: serde::de::Error>(self, x: f64) -> Result<u64, E> {
            whole(x)
                .ok_or_else(|| E::invalid_value(serde::de::Unexpected::Float(x), &"a whole number"))
        }
    }
    d.deserialize_any(V)
}

pub(crate) fn count_u32<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let n = count_u64(d)?;
    u32::try_from(n).map_err(|_| {
        serde::de::Error::invalid_value(serde::de::Unexpected::Unsigned(n), &"a smaller number")
    })
}

/// true or false only: a Python dict's "no" or 1 is not a boolean (pythonize
/// would take any object's truth value).
pub(crate) fn strict_bool<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
    struct V;
    impl serde::de::Visitor<'_> for V {
        type Value = bool;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("true or false")
        }
        fn visit_bool<E: serde::de::Error>(self, b: bool) -> Result<bool, E> {
            Ok(b)
        }
    }
    d.deserialize_any(V)
}

pub(crate) fn strict_opt_bool<'de, D: Deserializer<'de>>(d: D) -> Result<Option<bool>, D::Error> {
    strict_bool(d).map(Some)
}
