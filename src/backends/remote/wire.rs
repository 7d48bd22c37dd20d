//! A result's record as a remote holds it: the local record's fields, plus its small blobs
//! inlined (`inline`: digest → base64, each at most [`INLINE_MAX`]) so a small hit is one
//! request, and a `signature` ([`signing`](crate::backends::remote::signing)). Records without
//! either (older pushes) read as before. What a record says is checked before anything of it
//! is used: the format, the key, the signature where the remote's rules ask for one, and each
//! inlined part against its digest and bound.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::str::FromStr as _;

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use serde::Deserialize;
use serde_json::Value;
use serde_json::value::RawValue;

use crate::backends::remote::signing::RecordSignature;
use crate::backends::remote::{Remote, RemoteError, budget};
use crate::engine::fingerprint::{Digest, Fingerprint};
use crate::engine::store::{Manifest, RECORD_SCHEMA, Record};

/// The largest blob a record carries inline.
pub(super) const INLINE_MAX: u64 = 64 << 10;
/// The most inlined bytes a push puts in one record (larger results upload more blobs).
pub(super) const INLINE_TOTAL: u64 = 1 << 20;
/// The largest key (its params, inputs and deps) a remote's record may hold: it is the one
/// part parsed into a tree of values, so it is measured first.
const MAX_KEY_BYTES: usize = 1 << 20;
/// The largest record taken from a remote: its inlined blobs (as base64) and its other
/// fields. Anything larger is refused after reading that many bytes, before parsing.
pub(super) const MAX_RECORD_BYTES: u64 = INLINE_TOTAL.div_ceil(3) * 4 + (2 << 20);
/// The largest manifest taken from a remote (a result of ~500,000 files).
pub(super) const MAX_MANIFEST_BYTES: u64 = 64 << 20;

/// The folder of blobs on a remote, and of records.
pub(super) const BLOBS: &str = "cas/";
pub(super) const RECORDS: &str = "ac/";

pub(super) fn blob_name(d: &Digest) -> String {
    format!("{BLOBS}{}", d.to_hex())
}

pub(super) fn record_name(fp: &Fingerprint) -> String {
    format!("{RECORDS}{}", fp.to_hex())
}

/// A record's manifest as served, and its bytes (borrowed from the record when inlined).
pub(super) type ServedManifest<'a> = (Manifest, Cow<'a, [u8]>);

/// A record a remote serves, checked, with its inlined blobs.
#[derive(Debug)]
pub(super) struct Served {
    pub(super) record: Record,
    pub(super) inline: BTreeMap<Digest, Vec<u8>>,
}

impl Served {
    /// The manifest the record names — inlined, else read from `remote` (bounded) and checked
    /// against its digest — with the inline parts checked against it, and its bytes.
    /// `Ok(Err(why))` when it cannot be served.
    pub(super) fn manifest(
        &self,
        remote: &dyn Remote,
    ) -> Result<Result<ServedManifest<'_>, String>, RemoteError> {
        let outputs = self.record.outputs;
        let name = blob_name(&outputs);
        let _permit;
        let bytes = match self.inline.get(&outputs) {
            Some(b) => Cow::Borrowed(b.as_slice()),
            None => {
                _permit = budget::METADATA.take(MAX_MANIFEST_BYTES);
                let mut b = Vec::new();
                match remote.get(&name, &mut b, MAX_MANIFEST_BYTES) {
                    Ok(true) => {}
                    Ok(false) => return Ok(Err(format!("its manifest {name} is missing"))),
                    Err(e @ RemoteError::TooLarge { .. }) => {
                        return Ok(Err(format!("its manifest: {e}")));
                    }
                    Err(e) => return Err(e),
                }
                if Digest::of(&b) != outputs {
                    return Ok(Err(format!(
                        "its manifest {name} does not match its digest"
                    )));
                }
                Cow::Owned(b)
            }
        };
        let manifest = match serde_json::from_slice::<Manifest>(&bytes) {
            Ok(m) => m,
            Err(e) => return Ok(Err(format!("its manifest {name} is refused: {e}"))),
        };
        if let Err(why) = self.check_inline(&manifest) {
            return Ok(Err(why));
        }
        Ok(Ok((manifest, bytes)))
    }

    /// Why the inlined parts do not fit `manifest`, if they do not: each must be the
    /// manifest, the log or one of its files (of that file's size).
    fn check_inline(&self, manifest: &Manifest) -> Result<(), String> {
        for (d, bytes) in &self.inline {
            if *d == self.record.outputs || *d == self.record.log {
                continue;
            }
            match manifest.files.values().find(|f| f.digest == *d) {
                Some(f) if f.size == bytes.len() as u64 => {}
                Some(f) => {
                    return Err(format!(
                        "its inline part {} has {} bytes, its manifest says {}",
                        d.short(),
                        bytes.len(),
                        f.size
                    ));
                }
                None => {
                    return Err(format!("it inlines {}, a blob it does not name", d.short()));
                }
            }
        }
        Ok(())
    }
}

/// A remote's record for a key, as read and checked.
pub(super) enum RemoteRecord {
    /// The remote has none.
    Absent,
    /// It parses, has this cache format, belongs to its key and passes the remote's rules.
    Valid(Box<Served>),
    /// It is of another cache format (another `pipe`'s): why, for messages.
    OtherFormat(String),
    /// It cannot be served: why.
    Broken(String),
}

/// Reads and checks the record `remote` holds for `fp`.
pub(super) fn read_record(
    remote: &dyn Remote,
    fp: &Fingerprint,
) -> Result<RemoteRecord, RemoteError> {
    let name = record_name(fp);
    let _permit = budget::METADATA.take(MAX_RECORD_BYTES);
    let mut bytes = Vec::new();
    match remote.get(&name, &mut bytes, MAX_RECORD_BYTES) {
        Ok(true) => {}
        Ok(false) => return Ok(RemoteRecord::Absent),
        Err(e @ RemoteError::TooLarge { .. }) => return Ok(RemoteRecord::Broken(e.to_string())),
        Err(e) => return Err(e),
    }
    Ok(match parse(&bytes, fp, remote) {
        Ok(served) => RemoteRecord::Valid(Box::new(served)),
        Err(Refused::OtherFormat(why)) => RemoteRecord::OtherFormat(format!("record {name} {why}")),
        Err(Refused::Broken(why)) => RemoteRecord::Broken(format!("record {name}: {why}")),
    })
}

enum Refused {
    OtherFormat(String),
    Broken(String),
}

/// A record's schema alone (every other field skipped unread), to tell another format from
/// a broken record.
#[derive(Deserialize)]
struct Schema {
    schema: Option<u64>,
}

/// A record as a remote serves it: the local record's fields, its inlined blobs and its
/// signature. Parsed straight into these types (no tree of values): only its key is parsed
/// into one, after its size is checked. A round-trip test keeps it beside [`Record`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Wire<'a> {
    schema: u32,
    fingerprint: Fingerprint,
    #[serde(borrow)]
    key: &'a RawValue,
    instance: String,
    outputs: Digest,
    log: Digest,
    started_unix: u64,
    duration_s: f64,
    host: String,
    pipe_version: String,
    #[serde(default)]
    numerics: BTreeMap<String, String>,
    #[serde(default)]
    inline: BTreeMap<String, String>,
    signature: Option<RecordSignature>,
}

fn parse(bytes: &[u8], fp: &Fingerprint, remote: &dyn Remote) -> Result<Served, Refused> {
    let broken = Refused::Broken;
    let schema = serde_json::from_slice::<Schema>(bytes)
        .map_err(|e| broken(format!("it is not JSON: {e}")))?
        .schema;
    if schema != Some(u64::from(RECORD_SCHEMA)) {
        return Err(Refused::OtherFormat(format!(
            "is of another cache format (schema {}; this pipe reads {RECORD_SCHEMA})",
            schema.map_or_else(|| "none".to_string(), |s| s.to_string())
        )));
    }
    let wire: Wire<'_> =
        serde_json::from_slice(bytes).map_err(|e| broken(format!("it does not parse: {e}")))?;
    if wire.key.get().len() > MAX_KEY_BYTES {
        return Err(broken(format!(
            "its key is larger than {} KiB",
            MAX_KEY_BYTES >> 10
        )));
    }
    let key = serde_json::from_str(wire.key.get())
        .map_err(|e| broken(format!("its key does not parse: {e}")))?;
    let record = Record {
        schema: wire.schema,
        fingerprint: wire.fingerprint,
        key,
        instance: wire.instance,
        outputs: wire.outputs,
        log: wire.log,
        started_unix: wire.started_unix,
        duration_s: wire.duration_s,
        host: wire.host,
        pipe_version: wire.pipe_version,
        numerics: wire.numerics,
    };
    if record.fingerprint != *fp || record.key.fingerprint() != *fp {
        return Err(broken("it does not belong to its key".into()));
    }
    remote
        .policy()
        .signing
        .check(fp, &record.outputs, &record.log, wire.signature.as_ref())
        .map_err(broken)?;
    let inline = decode_inline(wire.inline).map_err(broken)?;
    Ok(Served { record, inline })
}

fn decode_inline(parts: BTreeMap<String, String>) -> Result<BTreeMap<Digest, Vec<u8>>, String> {
    let mut out = BTreeMap::new();
    for (hex, text) in parts {
        let d = Digest::from_str(&hex)
            .map_err(|_| format!("its inline part `{hex:.16}` is not named by a digest"))?;
        let too_large = || {
            format!(
                "its inline part {} is larger than {} KiB",
                d.short(),
                INLINE_MAX >> 10
            )
        };
        // base64's length bounds the bytes before decoding them.
        if text.len() as u64 > INLINE_MAX.div_ceil(3) * 4 {
            return Err(too_large());
        }
        let bytes = BASE64
            .decode(&text)
            .map_err(|_| format!("its inline part {} is not base64", d.short()))?;
        if bytes.len() as u64 > INLINE_MAX {
            return Err(too_large());
        }
        if Digest::of(&bytes) != d {
            return Err(format!(
                "its inline part {} does not match its digest",
                d.short()
            ));
        }
        out.insert(d, bytes);
    }
    Ok(out)
}

/// The bytes of `record` as a remote holds it, with `inline` parts and `signature`.
pub(super) fn encode(
    record: &Record,
    inline: &[(Digest, Vec<u8>)],
    signature: Option<&RecordSignature>,
) -> Vec<u8> {
    let mut value = serde_json::to_value(record).expect("a record serializes");
    let object = value.as_object_mut().expect("a record is an object");
    if !inline.is_empty() {
        let parts: serde_json::Map<String, Value> = inline
            .iter()
            .map(|(d, b)| (d.to_hex(), Value::String(BASE64.encode(b))))
            .collect();
        object.insert("inline".into(), Value::Object(parts));
    }
    if let Some(sig) = signature {
        object.insert(
            "signature".into(),
            serde_json::to_value(sig).expect("a signature serializes"),
        );
    }
    serde_json::to_vec(&value).expect("a record serializes")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backends::remote::dir::DirRemote;
    use crate::engine::fingerprint::KeyComponents;

    fn record() -> Record {
        let key = KeyComponents {
            kind: "command".into(),
            version: 1,
            params: serde_json::json!({ "argv": ["sh", "-c", "true"], "nested": { "a": [1, 2] } }),
            inputs: BTreeMap::new(),
            deps: BTreeMap::new(),
            context: BTreeMap::new(),
        };
        Record {
            schema: RECORD_SCHEMA,
            fingerprint: key.fingerprint(),
            key,
            instance: "a".into(),
            outputs: Digest::of(b"{}"),
            log: Digest::of(b"log"),
            started_unix: 7,
            duration_s: 0.5,
            host: "h".into(),
            pipe_version: "0".into(),
            numerics: BTreeMap::from([("libtorch".to_string(), "2".to_string())]),
        }
    }

    /// What a push encodes, the typed parse reads back: every field of [`Record`] (a field
    /// added there and not to [`Wire`] fails here, as `Wire` denies unknown fields).
    #[test]
    fn a_pushed_record_parses_back_whole() {
        let r = record();
        let remote = DirRemote::new("t", std::path::Path::new("/nonexistent"), false);
        let inline = vec![(Digest::of(b"log"), b"log".to_vec())];
        let bytes = encode(&r, &inline, None);
        let served = parse(&bytes, &r.fingerprint, &remote)
            .ok()
            .expect("it parses");
        assert_eq!(served.record, r);
        assert_eq!(served.inline[&Digest::of(b"log")], b"log");
    }

    #[test]
    fn records_too_large_in_their_key_or_unknown_in_shape_are_refused() {
        let r = record();
        let remote = DirRemote::new("t", std::path::Path::new("/nonexistent"), false);
        let mut v = serde_json::to_value(&r).unwrap();
        v["key"]["params"] = serde_json::json!(vec![0; MAX_KEY_BYTES]);
        let why = |bytes: &[u8]| match parse(bytes, &r.fingerprint, &remote) {
            Err(Refused::Broken(w) | Refused::OtherFormat(w)) => w,
            Ok(_) => panic!("taken"),
        };
        assert!(why(&serde_json::to_vec(&v).unwrap()).contains("key is larger"));
        let mut v = serde_json::to_value(&r).unwrap();
        v["extra"] = serde_json::json!(1);
        assert!(why(&serde_json::to_vec(&v).unwrap()).contains("unknown field"));
        assert!(why(b"{\"schema\": 9}").contains("another cache format"));
        assert!(why(b"not json").contains("not JSON"));
        why(b"[1, 2]");
    }
}
