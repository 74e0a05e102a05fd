//! Field readers that agree with the JSON Schema: an integer may be written `3` or `3.0`
//! (JSON Schema's `integer`), and an optional field is absent or a value, never `null`.

use serde::de::{self, Deserialize, Deserializer, Visitor};

struct Int;

/// The largest integer every JSON reader holds exactly (2^53).
const EXACT: f64 = 9_007_199_254_740_992.0;

impl Visitor<'_> for Int {
    type Value = usize;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("an integer >= 0")
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<usize, E> {
        usize::try_from(v).map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<usize, E> {
        usize::try_from(v).map_err(|_| E::invalid_value(de::Unexpected::Signed(v), &self))
    }

    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)] // checked: integral, in range
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<usize, E> {
        if v.fract() == 0.0 && (0.0..=EXACT).contains(&v) {
            Ok(v as usize)
        } else {
            Err(E::invalid_value(de::Unexpected::Float(v), &self))
        }
    }
}

/// An integer >= 0, written as JSON Schema's `integer` allows.
pub(crate) fn int<'de, D: Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    d.deserialize_any(Int)
}

/// An optional integer >= 0: present means a value (not `null`).
pub(crate) fn int_present<'de, D: Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
    int(d).map(Some)
}

/// An optional field: present means a value (not `null`).
pub(crate) fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Option<T>, D::Error> {
    T::deserialize(d).map(Some)
}
