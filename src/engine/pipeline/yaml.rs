//! The YAML front end: text → a tree of [`Node`]s that remember where they came from.
//!
//! This file and `load.rs` are the only ones that know a YAML crate exists (`serde-saphyr`,
//! with its resource budgets on, so a hostile file cannot exhaust memory through aliases or
//! depth). Everything downstream validates the located tree, so it can report every problem
//! of a file at once with its line and column, which serde's first-error-wins deserialization
//! into typed structs cannot.

use std::fmt;

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_saphyr::{Budget, DuplicateKeyPolicy, NonFiniteFloatPolicy, Options, Spanned};

/// A line and column in a pipeline file (both 1-based; 0 when unknown).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Loc {
    /// 1-based line.
    pub line: u64,
    /// 1-based column.
    pub column: u64,
}

impl fmt::Display for Loc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

impl From<serde_saphyr::Location> for Loc {
    fn from(l: serde_saphyr::Location) -> Self {
        Loc {
            line: l.line(),
            column: l.column(),
        }
    }
}

/// A YAML value with its location.
#[derive(Clone, Debug)]
pub(crate) struct Node {
    pub(crate) value: Value,
    pub(crate) loc: Loc,
}

/// A mapping key with its location.
#[derive(Clone, Debug)]
pub(crate) struct Key {
    pub(crate) name: String,
    pub(crate) loc: Loc,
}

/// The shapes a YAML node can take. Mappings keep their order and their duplicates, so that
/// validation can point at the second `train:`.
#[derive(Clone, Debug)]
pub(crate) enum Value {
    Null,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Seq(Vec<Node>),
    Map(Vec<(Key, Node)>),
}

impl Node {
    pub(crate) fn as_map(&self) -> Option<&[(Key, Node)]> {
        match &self.value {
            Value::Map(m) => Some(m),
            _ => None,
        }
    }

    pub(crate) fn as_str(&self) -> Option<&str> {
        match &self.value {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }

    /// What kind of value this is, for messages ("expected a mapping, found a string").
    pub(crate) fn describe(&self) -> &'static str {
        match self.value {
            Value::Null => "null",
            Value::Bool(_) => "a boolean",
            Value::Int(_) => "an integer",
            Value::Float(_) => "a number",
            Value::Str(_) => "a string",
            Value::Seq(_) => "a sequence",
            Value::Map(_) => "a mapping",
        }
    }

    /// Every non-finite number in this node: its path below the node and location.
    pub(crate) fn non_finite(&self, path: &str, out: &mut Vec<(String, Loc, f64)>) {
        match &self.value {
            Value::Float(f) if !f.is_finite() => out.push((path.to_string(), self.loc, *f)),
            Value::Seq(items) => {
                for (i, item) in items.iter().enumerate() {
                    item.non_finite(&format!("{path}[{i}]"), out);
                }
            }
            Value::Map(entries) => {
                for (k, v) in entries {
                    let p = if path.is_empty() {
                        k.name.clone()
                    } else {
                        format!("{path}.{}", k.name)
                    };
                    v.non_finite(&p, out);
                }
            }
            _ => {}
        }
    }

    /// The JSON form of this node (the form params are deserialized and hashed from). Of
    /// duplicate keys the last wins; validation has already reported them.
    pub(crate) fn to_json(&self) -> serde_json::Value {
        use serde_json::Value as J;
        match &self.value {
            Value::Null => J::Null,
            Value::Bool(b) => J::Bool(*b),
            Value::Int(i) => J::from(*i),
            Value::Float(f) => serde_json::Number::from_f64(*f).map_or(J::Null, J::Number),
            Value::Str(s) => J::String(s.clone()),
            Value::Seq(items) => J::Array(items.iter().map(Node::to_json).collect()),
            Value::Map(entries) => J::Object(
                entries
                    .iter()
                    .map(|(k, v)| (k.name.clone(), v.to_json()))
                    .collect(),
            ),
        }
    }
}

/// A YAML syntax (or budget) error with its location.
#[derive(Debug)]
pub(crate) struct SyntaxError {
    pub(crate) loc: Loc,
    pub(crate) message: String,
}

/// Limits for pipeline files: generous for real pipelines, fatal for YAML bombs.
fn options() -> Options {
    let mut budget = Budget::default();
    budget.max_events = 2_000_000;
    budget.max_aliases = 10_000;
    budget.max_anchors = 10_000;
    budget.max_depth = 64;
    budget.max_documents = 1;
    budget.max_nodes = 1_000_000;
    budget.max_total_scalar_bytes = 64 * 1024 * 1024;
    let mut options = Options::default();
    options.budget = Some(budget);
    options.duplicate_keys = DuplicateKeyPolicy::PassThrough;
    // YAML 1.2 booleans only: `n`, `y`, `on`, `off` stay strings.
    options.strict_booleans = true;
    // `.nan` and `.inf` reach validation, which names the param they were given for.
    options.non_finite_float_policy = NonFiniteFloatPolicy::PassThrough;
    options
}

/// Parses one YAML document into a located tree.
pub(crate) fn parse(text: &str) -> Result<Node, SyntaxError> {
    match serde_saphyr::from_str_with_options::<Spanned<Raw>>(text, options()) {
        Ok(spanned) => Ok(spanned.into()),
        Err(err) => {
            let loc = err.location().map(Loc::from).unwrap_or_default();
            Err(SyntaxError {
                loc,
                message: first_line(&err.to_string()),
            })
        }
    }
}

/// Parses a single scalar given on the command line (`--set train.alpha=0.5`).
pub(crate) fn parse_scalar(text: &str) -> Result<serde_json::Value, String> {
    let node = parse(text).map_err(|e| e.message)?;
    let mut bad = Vec::new();
    node.non_finite("", &mut bad);
    if bad.is_empty() {
        Ok(node.to_json())
    } else {
        Err("values must be finite numbers".to_string())
    }
}

fn first_line(message: &str) -> String {
    // serde-saphyr renders a source snippet after the first line; we print our own location.
    let line = message.lines().next().unwrap_or(message).trim();
    let line = line.strip_prefix("error: ").unwrap_or(line);
    // Drop serde-saphyr's own "line N column M: " prefix; the caller prints the location.
    match line.strip_prefix("line ").and_then(|r| r.split_once(": ")) {
        Some((pos, rest)) if pos.contains("column") => rest.to_string(),
        _ => line.to_string(),
    }
}

/// The unlocated shape serde sees; each child is `Spanned` so it learns its location.
struct Raw(Value);

impl From<Spanned<Raw>> for Node {
    fn from(s: Spanned<Raw>) -> Self {
        let loc = if s.referenced.line() > 0 {
            s.referenced
        } else {
            s.defined
        };
        Node {
            value: s.value.0,
            loc: loc.into(),
        }
    }
}

impl<'de> Deserialize<'de> for Raw {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(RawVisitor)
    }
}

struct RawVisitor;

impl<'de> Visitor<'de> for RawVisitor {
    type Value = Raw;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any YAML value")
    }

    fn visit_unit<E: de::Error>(self) -> Result<Raw, E> {
        Ok(Raw(Value::Null))
    }

    fn visit_none<E: de::Error>(self) -> Result<Raw, E> {
        Ok(Raw(Value::Null))
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Raw, D::Error> {
        Raw::deserialize(d)
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Raw, E> {
        Ok(Raw(Value::Bool(v)))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Raw, E> {
        Ok(Raw(Value::Int(v)))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Raw, E> {
        i64::try_from(v)
            .map(|i| Raw(Value::Int(i)))
            .map_err(|_| E::custom(format!("integer {v} is too large")))
    }

    #[expect(
        clippy::cast_precision_loss,
        reason = "i128 only for out-of-range integers"
    )]
    fn visit_i128<E: de::Error>(self, v: i128) -> Result<Raw, E> {
        i64::try_from(v)
            .map(|i| Raw(Value::Int(i)))
            .or(Ok(Raw(Value::Float(v as f64))))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Raw, E> {
        Ok(Raw(Value::Float(v)))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Raw, E> {
        Ok(Raw(Value::Str(v.to_string())))
    }

    fn visit_string<E: de::Error>(self, v: String) -> Result<Raw, E> {
        Ok(Raw(Value::Str(v)))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Raw, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element::<Spanned<Raw>>()? {
            items.push(item.into());
        }
        Ok(Raw(Value::Seq(items)))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Raw, A::Error> {
        let mut entries = Vec::new();
        while let Some(key) = map.next_key::<Spanned<KeyText>>()? {
            let value: Spanned<Raw> = map.next_value()?;
            let loc = if key.referenced.line() > 0 {
                key.referenced
            } else {
                key.defined
            };
            entries.push((
                Key {
                    name: key.value.0,
                    loc: loc.into(),
                },
                value.into(),
            ));
        }
        Ok(Raw(Value::Map(entries)))
    }
}

/// A mapping key: any scalar, read as its text.
struct KeyText(String);

impl<'de> Deserialize<'de> for KeyText {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_string(KeyVisitor)
    }
}

struct KeyVisitor;

impl Visitor<'_> for KeyVisitor {
    type Value = KeyText;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a scalar mapping key")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }

    fn visit_unit<E: de::Error>(self) -> Result<KeyText, E> {
        Ok(KeyText("null".to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nodes_know_their_lines_and_keep_duplicates() {
        let n = parse("version: 1\nstages:\n  a: {kind: x}\n  a: {kind: y}\n").unwrap();
        let map = n.as_map().unwrap();
        assert_eq!(map[0].0.name, "version");
        assert_eq!(map[0].0.loc, Loc { line: 1, column: 1 });
        let stages = map[1].1.as_map().unwrap();
        assert_eq!(stages.len(), 2);
        assert_eq!(stages[1].0.loc.line, 4);
        assert_eq!(stages[1].0.loc.column, 3);
    }

    #[test]
    fn syntax_errors_carry_a_location() {
        let err = parse("stages:\n  a: [1, 2\n").unwrap_err();
        assert!(err.loc.line >= 2, "{err:?}");
    }

    #[test]
    fn scalars_are_typed() {
        let n = parse("[1, 0.5, true, x, null, n]").unwrap();
        assert_eq!(
            n.to_json(),
            serde_json::json!([1, 0.5, true, "x", null, "n"])
        );
        let m = parse("{n: 1, y: 2}").unwrap();
        assert_eq!(m.to_json(), serde_json::json!({"n": 1, "y": 2}));
    }
}
