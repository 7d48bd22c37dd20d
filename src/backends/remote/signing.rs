//! Signed records: a remote whose `pipe.toml` entry lists `trust = ["ed25519:…", …]` serves a
//! record only if one of those keys signed it, so whoever can write the bucket cannot make a
//! key name another result's (valid, content-addressed) outputs. A push signs each record
//! with the key from `PIPE_REMOTE_<NAME>_SIGNING_KEY` (the key itself) or
//! `PIPE_REMOTE_<NAME>_SIGNING_KEY_FILE` (a file holding it); keys are never printed and never
//! read from `pipe.toml`. `pipe cache keygen FILE` makes a pair.
//!
//! What is signed is the record's key and what it names: its fingerprint, its manifest's
//! digest (which fixes every output file by digest and size) and its log's digest, under a
//! domain tag. Inlined parts are checked against those digests, so they are covered too.

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use ring::signature::{ED25519, Ed25519KeyPair, KeyPair as _, UnparsedPublicKey};
use serde::{Deserialize, Serialize};

use crate::engine::fingerprint::{Digest, Fingerprint};

/// How a public key is written (`trust`, `pipe cache keygen`).
const PUBLIC_PREFIX: &str = "ed25519:";
/// How a signing key is written (its PKCS#8 document, base64).
const SECRET_PREFIX: &str = crate::process::secrets::SIGNING_KEY_PREFIX;
/// What a signature is over, before the record's digests.
const DOMAIN: &str = "pipe record signature v1";

/// A record's signature, as the remote stores it beside the record's fields.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordSignature {
    /// The signer's public key (`ed25519:<base64>`).
    pub signer: String,
    /// The signature, base64.
    pub value: String,
}

/// A remote's rules for records: whose signatures it takes, and the key this client signs
/// its pushes with.
pub struct Signing {
    trust: Vec<[u8; 32]>,
    key: Option<Ed25519KeyPair>,
}

impl std::fmt::Debug for Signing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never the key.
        write!(
            f,
            "Signing(trusts {} keys, {})",
            self.trust.len(),
            if self.key.is_some() {
                "signs"
            } else {
                "does not sign"
            }
        )
    }
}

/// The bytes a signature is over.
fn message(fingerprint: &Fingerprint, outputs: &Digest, log: &Digest) -> Vec<u8> {
    format!(
        "{DOMAIN}\n{}\n{}\n{}\n",
        fingerprint.to_hex(),
        outputs.to_hex(),
        log.to_hex()
    )
    .into_bytes()
}

/// A public key as `trust` and `keygen` write it.
pub fn public_text(key: &[u8]) -> String {
    format!("{PUBLIC_PREFIX}{}", BASE64.encode(key))
}

/// Parses a public key of `trust`.
pub fn parse_public(text: &str) -> Result<[u8; 32], String> {
    if text.contains(SECRET_PREFIX) {
        return Err(format!(
            "an entry is a signing key (not shown here): `trust` lists public keys (`{PUBLIC_PREFIX}…`, as `pipe cache keygen` prints); keep the signing key secret, in PIPE_REMOTE_<NAME>_SIGNING_KEY_FILE"
        ));
    }
    let b64 = text.trim().strip_prefix(PUBLIC_PREFIX).ok_or_else(|| {
        format!("`{text}` is not a public key (`{PUBLIC_PREFIX}<base64>`, as `pipe cache keygen` prints)")
    })?;
    let bytes = BASE64
        .decode(b64)
        .map_err(|e| format!("`{text}` is not a public key: {e}"))?;
    <[u8; 32]>::try_from(bytes.as_slice())
        .map_err(|_| format!("`{text}` is not a public key: an Ed25519 key has 32 bytes"))
}

/// Parses a signing key (`ed25519-secret:<base64>`); the message never quotes it.
pub fn parse_secret(text: &str) -> Result<Ed25519KeyPair, String> {
    let b64 = text.trim().strip_prefix(SECRET_PREFIX).ok_or_else(|| {
        format!("it does not start with `{SECRET_PREFIX}` (`pipe cache keygen` makes one)")
    })?;
    let der = BASE64
        .decode(b64)
        .map_err(|_| "it is not base64".to_string())?;
    Ed25519KeyPair::from_pkcs8(&der).map_err(|_| "it is not an Ed25519 key".to_string())
}

/// A fresh key pair: the signing key's text and the public key's.
pub fn generate() -> Result<(String, String), String> {
    let rng = ring::rand::SystemRandom::new();
    let doc = Ed25519KeyPair::generate_pkcs8(&rng).map_err(|_| "no randomness".to_string())?;
    let pair = Ed25519KeyPair::from_pkcs8(doc.as_ref()).map_err(|_| "a bad key".to_string())?;
    Ok((
        format!("{SECRET_PREFIX}{}", BASE64.encode(doc.as_ref())),
        public_text(pair.public_key().as_ref()),
    ))
}

impl Signing {
    /// Trusting `trust` (public keys; empty: records are taken unsigned, as before), signing
    /// with `key` when given.
    pub fn new(trust: Vec<[u8; 32]>, key: Option<Ed25519KeyPair>) -> Signing {
        Signing { trust, key }
    }

    /// No trust list and no key: records are taken as they are and pushed unsigned.
    pub const NONE: Signing = Signing {
        trust: Vec::new(),
        key: None,
    };

    /// Whether records must be signed by a trusted key to be served.
    pub fn requires_signatures(&self) -> bool {
        !self.trust.is_empty()
    }

    /// The signature of a record with these digests, if this client signs.
    pub fn sign(
        &self,
        fingerprint: &Fingerprint,
        outputs: &Digest,
        log: &Digest,
    ) -> Option<RecordSignature> {
        let key = self.key.as_ref()?;
        let sig = key.sign(&message(fingerprint, outputs, log));
        Some(RecordSignature {
            signer: public_text(key.public_key().as_ref()),
            value: BASE64.encode(sig.as_ref()),
        })
    }

    /// Why a push to a remote with these rules must not happen, if it must not: one that
    /// requires signatures takes none that its pullers would refuse.
    pub fn push_refusal(&self, remote: &str) -> Option<String> {
        if !self.requires_signatures() {
            return None;
        }
        let Some(key) = &self.key else {
            return Some(format!(
                "remote {remote} takes only signed records (`trust` in pipe.toml), and no signing key is set (PIPE_REMOTE_<NAME>_SIGNING_KEY or _SIGNING_KEY_FILE)"
            ));
        };
        let own = key.public_key().as_ref();
        (!self.trust.iter().any(|t| t.as_slice() == own)).then(|| {
            format!(
                "remote {remote} does not trust this signing key ({}): its pullers would refuse every record pushed",
                public_text(own)
            )
        })
    }

    /// Checks a record's signature against the trusted keys: `Err(why)` when it must not be
    /// served. Without `trust`, every record passes (signed or not).
    pub fn check(
        &self,
        fingerprint: &Fingerprint,
        outputs: &Digest,
        log: &Digest,
        signature: Option<&RecordSignature>,
    ) -> Result<(), String> {
        if !self.requires_signatures() {
            return Ok(());
        }
        let Some(sig) = signature else {
            return Err("it is unsigned, and only signed records are trusted".into());
        };
        let signer = parse_public(&sig.signer).map_err(|e| format!("its signer: {e}"))?;
        if !self.trust.contains(&signer) {
            return Err(format!(
                "it is signed by {}, which is not trusted",
                public_text(&signer)
            ));
        }
        let value = BASE64
            .decode(&sig.value)
            .map_err(|_| "its signature is not base64".to_string())?;
        UnparsedPublicKey::new(&ED25519, signer)
            .verify(&message(fingerprint, outputs, log), &value)
            .map_err(|_| "its signature does not match it".to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn digests() -> (Fingerprint, Digest, Digest) {
        (
            Digest::of(b"key"),
            Digest::of(b"manifest"),
            Digest::of(b"log"),
        )
    }

    #[test]
    fn a_trusted_signature_passes_and_every_change_fails() {
        let (secret, public) = generate().unwrap();
        let (other_secret, _) = generate().unwrap();
        let trusted = parse_public(&public).unwrap();
        let signer = Signing::new(vec![trusted], Some(parse_secret(&secret).unwrap()));
        let (fp, out, log) = digests();
        let sig = signer.sign(&fp, &out, &log).unwrap();
        assert_eq!(sig.signer, public);
        assert_eq!(signer.check(&fp, &out, &log, Some(&sig)), Ok(()));
        assert!(signer.push_refusal("team").is_none());
        // Another result's outputs under the same signature.
        let swapped = signer.check(&fp, &Digest::of(b"other"), &log, Some(&sig));
        assert!(swapped.unwrap_err().contains("does not match"));
        assert!(
            signer
                .check(&Digest::of(b"k2"), &out, &log, Some(&sig))
                .is_err()
        );
        // Unsigned; signed by a key not in the list; a signer swapped in over a good value.
        assert!(
            signer
                .check(&fp, &out, &log, None)
                .unwrap_err()
                .contains("unsigned")
        );
        let stranger = Signing::new(vec![], Some(parse_secret(&other_secret).unwrap()));
        let foreign = stranger.sign(&fp, &out, &log).unwrap();
        assert!(
            signer
                .check(&fp, &out, &log, Some(&foreign))
                .unwrap_err()
                .contains("not trusted")
        );
        let forged = RecordSignature {
            signer: public.clone(),
            value: foreign.value,
        };
        assert!(signer.check(&fp, &out, &log, Some(&forged)).is_err());
        // Without trust, anything passes; a stranger's push to a trusting remote is refused.
        assert_eq!(stranger.check(&fp, &out, &log, None), Ok(()));
        let refusing = Signing::new(vec![trusted], Some(parse_secret(&other_secret).unwrap()));
        assert!(
            refusing
                .push_refusal("team")
                .unwrap()
                .contains("does not trust")
        );
        let keyless = Signing::new(vec![trusted], None);
        assert!(
            keyless
                .push_refusal("team")
                .unwrap()
                .contains("no signing key")
        );
    }

    #[test]
    fn bad_keys_are_refused_without_quoting_a_secret() {
        assert!(
            parse_public("ed25519:AAAA")
                .unwrap_err()
                .contains("32 bytes")
        );
        assert!(parse_public("rsa:xyz").is_err());
        let e = parse_secret("ed25519-secret:bm90IGEga2V5").unwrap_err();
        assert!(!e.contains("bm90IGEga2V5"), "{e}");
        assert!(
            parse_secret("hunter2")
                .unwrap_err()
                .contains("does not start")
        );
        let (secret, _) = generate().unwrap();
        let debug = format!(
            "{:?}",
            Signing::new(vec![], Some(parse_secret(&secret).unwrap()))
        );
        assert!(!debug.contains(&secret[20..40]), "{debug}");
    }
}
