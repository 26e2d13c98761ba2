//! Output times, written as a count or as a list (s).

use super::de::{VALUE_MARK, whole};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Output times: a count of uniform times over [0, t_end], or an explicit list (s).
#[derive(Debug, Clone, PartialEq)]
pub enum Times {
    Count(u64),
    List(Vec<f64>),
}

impl Times {
    /// The output times (s) over [0, t_end]: a count is uniform and ends
    /// exactly at t_end; a list is taken as written.
    pub fn resolve(&self, t_end: f64) -> Vec<f64> {
        match self {
            Times::Count(n) => {
                let n = *n as usize;
                (0..n)
                    .map(|i| {
                        if i + 1 == n {
                            t_end
                        } else {
                            t_end * i as f64 / (n - 1) as f64
                        }
                    })
                    .collect()
            }
            Times::List(v) => v.clone(),
        }
    }
}

impl Serialize for Times {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Times::Count(n) => s.serialize_u64(*n),
            Times::List(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Times {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Times;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a count of output times (integer >= 2) or a list of times in s")
            }
            fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<Times, E> {
                Ok(Times::Count(n))
            }
            fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<Times, E> {
                u64::try_from(n).map(Times::Count).map_err(|_| {
                    E::custom(format!(
                        "{}{n}: a count of output times must be >= 2 (it includes 0 and t_end)",
                        VALUE_MARK
                    ))
                })
            }
            fn visit_f64<E: serde::de::Error>(self, x: f64) -> Result<Times, E> {
                whole(x).map(Times::Count).ok_or_else(|| {
                    E::custom(format!(
                        "{}{x}: must be a count of output times (a whole number >= 2) or a \
                         list of times (s)",
                        VALUE_MARK
                    ))
                })
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Times, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(Times::List(v))
            }
        }
        d.deserialize_any(V)
    }
}
