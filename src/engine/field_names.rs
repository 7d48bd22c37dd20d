//! Reads the field names of a params struct from its `Deserialize` impl, so the engine can
//! tell which matrix axes bind a param and `pipe stages` can list params, without a second,
//! hand-written list that could drift from the struct.
//!
//! It works by offering a deserializer that records the `fields` serde passes to
//! `deserialize_struct` and then gives up.

use serde::de::{self, Deserialize, Deserializer, Visitor};
use std::fmt;

/// The top-level field names of `T`'s params struct (empty for non-struct types).
pub(crate) fn field_names<'de, T: Deserialize<'de>>() -> Vec<&'static str> {
    let mut names = Vec::new();
    let _ = T::deserialize(Recorder(&mut names));
    names
}

struct Recorder<'a>(&'a mut Vec<&'static str>);

#[derive(Debug)]
struct Stop;

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("field names recorded")
    }
}

impl std::error::Error for Stop {}

impl de::Error for Stop {
    fn custom<M: fmt::Display>(_: M) -> Self {
        Stop
    }
}

impl<'de> Deserializer<'de> for Recorder<'_> {
    type Error = Stop;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
        Err(Stop)
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _visitor: V,
    ) -> Result<V::Value, Stop> {
        self.0.extend_from_slice(fields);
        Err(Stop)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf option unit unit_struct newtype_struct seq tuple
        tuple_struct map enum identifier ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize)]
    #[expect(dead_code, reason = "only the field names are read")]
    struct P {
        alpha: f64,
        #[serde(rename = "grid")]
        g: u32,
    }

    #[test]
    fn reads_serde_field_names() {
        assert_eq!(field_names::<P>(), ["alpha", "grid"]);
    }
}
