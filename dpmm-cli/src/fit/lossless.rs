//! `f64` values in JSON without loss: finite numbers as JSON numbers (exact
//! with serde_json's `float_roundtrip`), and the values JSON has no number
//! for as the strings `"inf"`, `"-inf"` and `"NaN"` (serde_json would write
//! `null`, which does not read back as an `f64`).
//!
//! A fixed `--lambda 0` makes every prior scale `tau2` infinite, so the
//! checkpoints and summaries of such a run need this.

use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};
use serde_json::Value;

/// An `f64` that serialises non-finite values as strings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lossless(pub f64);

impl Serialize for Lossless {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let v = self.0;
        if v.is_finite() {
            s.serialize_f64(v)
        } else if v.is_nan() {
            s.serialize_str("NaN")
        } else if v > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }
}

impl<'de> Deserialize<'de> for Lossless {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Lossless;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number or one of \"inf\", \"-inf\", \"NaN\"")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Lossless, E> {
                Ok(Lossless(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Lossless, E> {
                Ok(Lossless(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Lossless, E> {
                Ok(Lossless(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Lossless, E> {
                match v {
                    "inf" => Ok(Lossless(f64::INFINITY)),
                    "-inf" => Ok(Lossless(f64::NEG_INFINITY)),
                    "NaN" => Ok(Lossless(f64::NAN)),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// A JSON value for `v`: a number when finite, else `"inf"`, `"-inf"` or `"NaN"`.
#[must_use]
pub fn value(v: f64) -> Value {
    serde_json::to_value(Lossless(v)).unwrap_or(Value::Null)
}

/// A JSON array of [`value`]s.
#[must_use]
pub fn values(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|&x| value(x)).collect())
}

/// `serde(with = ...)` for one `f64`.
pub mod one {
    use super::Lossless;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    /// Serialise.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        Lossless(*v).serialize(s)
    }
    /// Deserialise.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Lossless::deserialize(d)?.0)
    }
}

/// `serde(deserialize_with = "vec::deserialize")` for `Vec<f64>` (written
/// with [`values`]).
pub mod vec {
    use super::Lossless;
    use serde::{Deserialize, Deserializer};
    /// Deserialise.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let w: Vec<Lossless> = Vec::deserialize(d)?;
        Ok(w.into_iter().map(|x| x.0).collect())
    }
}

/// `serde(with = ...)` for `Vec<Vec<f64>>`.
pub mod nested {
    use super::Lossless;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    /// Serialise.
    pub fn serialize<S: Serializer>(v: &[Vec<f64>], s: S) -> Result<S::Ok, S::Error> {
        let w: Vec<Vec<Lossless>> = v
            .iter()
            .map(|r| r.iter().map(|&x| Lossless(x)).collect())
            .collect();
        w.serialize(s)
    }
    /// Deserialise.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<f64>>, D::Error> {
        let w: Vec<Vec<Lossless>> = Vec::deserialize(d)?;
        Ok(w.into_iter()
            .map(|r| r.into_iter().map(|x| x.0).collect())
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct S {
        #[serde(with = "one")]
        a: f64,
        #[serde(with = "nested")]
        b: Vec<Vec<f64>>,
    }

    #[test]
    fn every_f64_reads_back_bit_for_bit() {
        let vals = [
            0.0,
            -0.0,
            1.0 / 3.0,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for &v in &vals {
            let s = S {
                a: v,
                b: vec![vals.to_vec(), vec![]],
            };
            let text = serde_json::to_string(&s).unwrap();
            assert!(!text.contains("null"), "{text}");
            let back: S = serde_json::from_str(&text).unwrap();
            assert_eq!(back.a.to_bits(), v.to_bits());
            for (x, y) in back.b[0].iter().zip(&vals) {
                assert_eq!(x.to_bits(), y.to_bits());
            }
            let c: Vec<f64> = vec::deserialize(values(&vals)).unwrap();
            for (x, y) in c.iter().zip(&vals) {
                assert_eq!(x.to_bits(), y.to_bits());
            }
        }
        let nan: S = serde_json::from_str(r#"{"a":"NaN","b":[[1]]}"#).unwrap();
        assert!(nan.a.is_nan() && nan.b == vec![vec![1.0]]);
        assert!(serde_json::from_str::<S>(r#"{"a":null,"b":[]}"#).is_err());
        assert_eq!(value(f64::INFINITY), serde_json::json!("inf"));
    }
}
