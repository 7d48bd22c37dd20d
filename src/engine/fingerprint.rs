//! [`Fingerprint`]: the cache key of a stage instance, and [`Digest`]: the name of a blob.
//!
//! A fingerprint is blake3 over the canonical JSON (sorted keys, no whitespace, shortest
//! round-trip floats) of the instance's [`KeyComponents`]:
//!
//! | component | hashed | why |
//! |---|---|---|
//! | key schema tag `pipe-key-v1` | ✓ | a change to this table disowns every old entry at once |
//! | `kind` | ✓ | two kinds never share an entry |
//! | the kind's `VERSION` | ✓ | a code change that alters outputs; bumped by hand, reviewed in the diff |
//! | the resolved params (the kind's params struct, defaults filled in, serialized) | ✓ | what the stage computes from; `--set` and matrix values land here |
//! | each input's **output digest** (the digest of the upstream's output manifest), by input name; gathered inputs as a list of (matrix values, digest) | ✓ | an upstream rerun that writes identical bytes changes nothing downstream (early cutoff) |
//! | the stage id (YAML key) and instance name | ✗ | renaming a stage reruns nothing |
//! | each `deps:` entry, by name: a file's **content digest**, or each file's name (relative to the dep's folder or glob prefix) and digest | ✓ | editing a script or data file reruns what reads it; its path and mtime never join, so clones at other paths share |
//! | the instance name / the pipeline folder **relative to the project folder**, for a stage whose `key_context` names them (a `command` with `{instance}` / `{pipeline_dir}` in its arguments) | ✓ | they change what such a stage runs; nothing absolute joins a key |
//! | `numerics`, the CPU pin (`PIPE_ISA`: portable, baseline, native) of a kind that runs in a libtorch worker, with every variable it sets | ✓ | libtorch's kernels decide its bytes; results of different pins, or of a pin whose variables changed, never stand for each other |
//! | `threads`, a libtorch worker instance's declared thread count when above one (`resources: { threads }`; it runs with exactly that many, whatever `--jobs` is) | ✓ | two threads sum a convolution's gradients in another order than one: a DAA detector trained on two threads has other bytes |
//! | upstream fingerprints | ✗ | only what upstream *wrote* matters |
//! | `--jobs`, `resources` (but a worker's `threads` above), wall clock, host, cache path, `pipe`'s own version | ✗ | they must not change results; `VERSION` is the deliberate lever |
//! | the pipeline file's path and other stages | ✗ | an instance depends only on its own definition and inputs |
//!
//! Edge cases: non-finite floats are rejected when the file is read (JSON has no NaN, so
//! NaN and "absent" would collide); `-0.0` and `0.0` hash differently, which only costs a
//! rerun; integers and floats are distinct (`1` vs `1.0`) for the same reason.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A blake3 digest, shown as 64 hex digits.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Digest([u8; 32]);

impl Digest {
    /// The digest of `bytes`.
    pub fn of(bytes: &[u8]) -> Digest {
        Digest(*blake3::hash(bytes).as_bytes())
    }

    pub(crate) fn from_hash(hash: blake3::Hash) -> Digest {
        Digest(*hash.as_bytes())
    }

    /// 64 hex digits.
    pub fn to_hex(&self) -> String {
        blake3::Hash::from_bytes(self.0).to_hex().to_string()
    }

    /// The first 12 hex digits, for tables.
    pub fn short(&self) -> String {
        self.to_hex()[..12].to_string()
    }
}

impl fmt::Display for Digest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_hex())
    }
}

impl fmt::Debug for Digest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Digest({})", self.short())
    }
}

impl FromStr for Digest {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        blake3::Hash::from_hex(s)
            .map(|h| Digest(*h.as_bytes()))
            .map_err(|_| format!("`{s}` is not a 64-digit hex digest"))
    }
}

impl Serialize for Digest {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_hex())
    }
}

impl<'de> Deserialize<'de> for Digest {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// The cache key of one stage instance: a [`Digest`] of its [`KeyComponents`].
pub type Fingerprint = Digest;

/// What an input contributes to a key.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum InputKey {
    /// A plain input: the upstream's output digest.
    One(Digest),
    /// A gathering input: each gathered instance's matrix values and output digest.
    Many(Vec<GatheredKey>),
}

/// One gathered upstream result.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct GatheredKey {
    /// Its matrix values.
    pub axes: BTreeMap<String, serde_json::Value>,
    /// Its output digest.
    pub outputs: Digest,
}

/// What a `deps:` entry contributes to a key.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum DepKey {
    /// A single file: its content digest.
    File(Digest),
    /// A folder or glob: each file's name (relative to the folder or the glob's prefix)
    /// and content digest.
    Tree(BTreeMap<String, Digest>),
}

/// Everything hashed into a fingerprint (see the module table).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyComponents {
    /// The kind.
    pub kind: String,
    /// The kind's `VERSION`.
    pub version: u32,
    /// The resolved params.
    pub params: serde_json::Value,
    /// Input name → what it contributes.
    pub inputs: BTreeMap<String, InputKey>,
    /// Dep name → its content (`deps:`); absent for stages without deps, so their keys
    /// are unchanged.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub deps: BTreeMap<String, DepKey>,
    /// Context values the stage reads (`instance`, `pipeline_dir`; see
    /// `Stage::key_context`); absent for stages that read none, so their keys are unchanged.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub context: BTreeMap<String, String>,
}

const KEY_SCHEMA: &str = "pipe-key-v1";

impl KeyComponents {
    /// The fingerprint: blake3 over the canonical JSON of the schema tag and `self`.
    pub fn fingerprint(&self) -> Fingerprint {
        #[derive(Serialize)]
        struct Tagged<'a> {
            schema: &'static str,
            key: &'a KeyComponents,
        }
        let bytes = canonical_json(&Tagged {
            schema: KEY_SCHEMA,
            key: self,
        });
        Digest::of(&bytes)
    }
}

/// Canonical JSON: through `serde_json::Value`, whose maps are sorted, written compactly.
pub(crate) fn canonical_json<T: Serialize>(value: &T) -> Vec<u8> {
    let v = serde_json::to_value(value).expect("keys serialize to JSON");
    serde_json::to_vec(&v).expect("JSON values serialize")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(params: serde_json::Value) -> KeyComponents {
        KeyComponents {
            kind: "k".into(),
            version: 1,
            params,
            inputs: BTreeMap::new(),
            deps: BTreeMap::new(),
            context: BTreeMap::new(),
        }
    }

    #[test]
    fn field_order_does_not_matter() {
        let a = key(serde_json::json!({"a": 1, "b": 2}));
        let b = key(serde_json::from_str(r#"{"b": 2, "a": 1}"#).unwrap());
        assert_eq!(a.fingerprint(), b.fingerprint());
    }

    #[test]
    fn every_component_matters() {
        let base = key(serde_json::json!({"a": 1}));
        let mut other = base.clone();
        other.version = 2;
        assert_ne!(base.fingerprint(), other.fingerprint());
        let mut other = base.clone();
        other.kind = "j".into();
        assert_ne!(base.fingerprint(), other.fingerprint());
        let mut other = base.clone();
        other
            .inputs
            .insert("x".into(), InputKey::One(Digest::of(b"x")));
        assert_ne!(base.fingerprint(), other.fingerprint());
        let mut other = base.clone();
        other.context.insert("instance".into(), "a".into());
        assert_ne!(base.fingerprint(), other.fingerprint());
        let mut other = base.clone();
        other
            .deps
            .insert("script".into(), DepKey::File(Digest::of(b"print(1)")));
        assert_ne!(base.fingerprint(), other.fingerprint());
        assert_ne!(
            base.fingerprint(),
            key(serde_json::json!({"a": 1.0})).fingerprint()
        );
    }

    #[test]
    fn digests_round_trip_through_hex() {
        let d = Digest::of(b"hello");
        assert_eq!(d.to_hex().parse::<Digest>().unwrap(), d);
        assert!("zz".parse::<Digest>().is_err());
    }
}
