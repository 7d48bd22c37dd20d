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
use serde_json::Value;

use crate::backends::remote::signing::RecordSignature;
use crate::backends::remote::{Remote, RemoteError};
use crate::engine::fingerprint::{Digest, Fingerprint};
use crate::engine::store::{Manifest, RECORD_SCHEMA, Record};

/// The largest record or manifest taken from a remote.
pub(super) const MAX_METADATA_BYTES: u64 = 64 << 20;
/// The largest blob a record carries inline.
pub(super) const INLINE_MAX: u64 = 64 << 10;
/// The most inlined bytes a push puts in one record (larger results upload more blobs).
pub(super) const INLINE_TOTAL: u64 = 1 << 20;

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
        let bytes = match self.inline.get(&outputs) {
            Some(b) => Cow::Borrowed(b.as_slice()),
            None => {
                let mut b = Vec::new();
                match remote.get(&name, &mut b, MAX_METADATA_BYTES) {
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
        let Ok(manifest) = serde_json::from_slice::<Manifest>(&bytes) else {
            return Ok(Err(format!("its manifest {name} does not parse")));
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
    let mut bytes = Vec::new();
    match remote.get(&name, &mut bytes, MAX_METADATA_BYTES) {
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

fn parse(bytes: &[u8], fp: &Fingerprint, remote: &dyn Remote) -> Result<Served, Refused> {
    let broken = Refused::Broken;
    let mut value: Value =
        serde_json::from_slice(bytes).map_err(|e| broken(format!("it is not JSON: {e}")))?;
    let schema = value.get("schema").and_then(Value::as_u64);
    if schema != Some(u64::from(RECORD_SCHEMA)) {
        return Err(Refused::OtherFormat(format!(
            "is of another cache format (schema {}; this pipe reads {RECORD_SCHEMA})",
            schema.map_or_else(|| "none".to_string(), |s| s.to_string())
        )));
    }
    let object = value
        .as_object_mut()
        .ok_or_else(|| broken("it is not a JSON object".into()))?;
    let inline = object.remove("inline");
    let signature = object
        .remove("signature")
        .map(serde_json::from_value::<RecordSignature>)
        .transpose()
        .map_err(|e| broken(format!("its signature does not parse: {e}")))?;
    let record: Record =
        serde_json::from_value(value).map_err(|e| broken(format!("it does not parse: {e}")))?;
    if record.fingerprint != *fp || record.key.fingerprint() != *fp {
        return Err(broken("it does not belong to its key".into()));
    }
    remote
        .policy()
        .signing
        .check(fp, &record.outputs, &record.log, signature.as_ref())
        .map_err(broken)?;
    let inline = match inline {
        None => BTreeMap::new(),
        Some(v) => decode_inline(v).map_err(broken)?,
    };
    Ok(Served { record, inline })
}

fn decode_inline(v: Value) -> Result<BTreeMap<Digest, Vec<u8>>, String> {
    let Value::Object(parts) = v else {
        return Err("its `inline` is not an object".into());
    };
    let mut out = BTreeMap::new();
    for (hex, text) in parts {
        let d = Digest::from_str(&hex)
            .map_err(|_| format!("its inline part `{hex:.16}` is not named by a digest"))?;
        let text = text
            .as_str()
            .ok_or_else(|| format!("its inline part {} is not a string", d.short()))?;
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
            .decode(text)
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
