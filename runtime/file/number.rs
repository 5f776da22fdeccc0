//! Numbers that may not be finite, in serde, for JSON as well as TOML: the optional numbers of
//! `[simulation]`, the scenario's numbers ([`required`], [`list`]) and the values the errors
//! report ([`plain`]). JSON has no infinity or NaN (`serde_json` writes them as `null`), so a
//! number that is not finite is written as TOML spells it, a string (`"inf"`, `"-inf"`,
//! `"nan"`), and read back from either form. `stall_window = inf` (stall detection off), or an
//! error's `θ = NaN`, then survives a round trip through JSON.

use core::fmt;

use serde::de::{self, Deserializer, Visitor};
use serde::ser::Serializer;

/// TOML's spelling of `x`, when `x` is not finite.
pub(crate) fn non_finite_spelling(x: f64) -> Option<&'static str> {
    match x {
        _ if x.is_nan() => Some("nan"),
        f64::INFINITY => Some("inf"),
        f64::NEG_INFINITY => Some("-inf"),
        _ => None,
    }
}

/// The number TOML spells `text`, if it is one that is not finite (`inf`, `-inf`, `nan`).
pub(crate) fn spelled(text: &str) -> Option<f64> {
    match text {
        "inf" | "+inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        "nan" | "+nan" | "-nan" => Some(f64::NAN),
        _ => None,
    }
}

/// A number that may not be finite, through serde as the module says: an error's value (NaN
/// where the state was NaN). `null`, which JSON once held for such a number, reads as NaN.
pub(crate) mod plain {
    use serde::de::Deserializer;
    use serde::ser::Serializer;

    pub(crate) fn serialize<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
        match super::non_finite_spelling(*value) {
            Some(spelling) if serializer.is_human_readable() => serializer.serialize_str(spelling),
            _ => serializer.serialize_f64(*value),
        }
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
        if deserializer.is_human_readable() {
            Ok(deserializer
                .deserialize_any(super::Number)?
                .unwrap_or(f64::NAN))
        } else {
            serde::Deserialize::deserialize(deserializer)
        }
    }
}

/// A number that a file must give, which may not be finite, through serde as the module says:
/// the scenario's numbers. Unlike [`plain`], `null` is no number but a type error, located in the
/// file as for any other.
pub(crate) mod required {
    use serde::de::Deserializer;

    pub(crate) use super::plain::serialize;

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
        if deserializer.is_human_readable() {
            deserializer.deserialize_any(super::RequiredNumber)
        } else {
            serde::Deserialize::deserialize(deserializer)
        }
    }
}

/// An `f64` through serde as [`required`]: the elements of [`list`].
pub(crate) struct Required(pub(crate) f64);

impl serde::Serialize for Required {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        plain::serialize(&self.0, serializer)
    }
}

impl<'de> serde::Deserialize<'de> for Required {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        required::deserialize(deserializer).map(Required)
    }
}

/// A list of numbers that may not be finite, each as [`required`]: `r_max`, per-link gains, `r`.
pub(crate) mod list {
    use serde::de::Deserializer;
    use serde::ser::Serializer;

    use super::Required;

    pub(crate) fn serialize<S: Serializer>(
        values: &[f64],
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(values.iter().map(|&x| Required(x)))
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Vec<f64>, D::Error> {
        let values: Vec<Required> = serde::Deserialize::deserialize(deserializer)?;
        Ok(values.into_iter().map(|Required(x)| x).collect())
    }
}

pub(crate) fn serialize<S: Serializer>(
    value: &Option<f64>,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    match value.map(|x| (x, non_finite_spelling(x))) {
        None => serializer.serialize_none(),
        Some((_, Some(spelling))) => serializer.serialize_some(spelling),
        Some((x, None)) => serializer.serialize_some(&x),
    }
}

pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<f64>, D::Error> {
    deserializer.deserialize_option(Number)
}

/// A number, or the spelling of one that is not finite.
struct Number;

impl<'de> Visitor<'de> for Number {
    type Value = Option<f64>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(r#"a number (or "inf", "-inf", "nan")"#)
    }

    fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_some<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }

    fn visit_f64<E: de::Error>(self, x: f64) -> Result<Self::Value, E> {
        RequiredNumber.visit_f64(x).map(Some)
    }

    fn visit_i64<E: de::Error>(self, x: i64) -> Result<Self::Value, E> {
        RequiredNumber.visit_i64(x).map(Some)
    }

    fn visit_u64<E: de::Error>(self, x: u64) -> Result<Self::Value, E> {
        RequiredNumber.visit_u64(x).map(Some)
    }

    fn visit_str<E: de::Error>(self, text: &str) -> Result<Self::Value, E> {
        RequiredNumber.visit_str(text).map(Some)
    }
}

/// A number, or the spelling of one that is not finite; nothing else.
struct RequiredNumber;

impl Visitor<'_> for RequiredNumber {
    type Value = f64;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(r#"a number (or "inf", "-inf", "nan")"#)
    }

    fn visit_f64<E: de::Error>(self, x: f64) -> Result<f64, E> {
        Ok(x)
    }

    fn visit_i64<E: de::Error>(self, x: i64) -> Result<f64, E> {
        Ok(x as f64)
    }

    fn visit_u64<E: de::Error>(self, x: u64) -> Result<f64, E> {
        Ok(x as f64)
    }

    fn visit_str<E: de::Error>(self, text: &str) -> Result<f64, E> {
        spelled(text).ok_or_else(|| E::invalid_value(de::Unexpected::Str(text), &self))
    }
}
