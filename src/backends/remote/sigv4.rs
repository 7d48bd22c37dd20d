//! AWS Signature Version 4, as S3 checks it: a canonical form of the request, hashed and
//! signed with a key derived from the secret, the date, the region and the service. Pure
//! functions of their inputs (the clock is the caller's), so the signer is tested against
//! the worked example of the S3 documentation.

use std::fmt;

use hmac::{Hmac, Mac as _};
use sha2::{Digest as _, Sha256};

/// The SHA-256 of no bytes, the payload hash of a request without a body.
pub const EMPTY_SHA256: &str = "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855";

/// An access key and its secret (and a session token for temporary credentials). The
/// secret is never shown.
#[derive(Clone)]
pub struct Credentials {
    /// `AWS_ACCESS_KEY_ID`.
    pub access_key: String,
    /// `AWS_SECRET_ACCESS_KEY`.
    pub secret_key: String,
    /// `AWS_SESSION_TOKEN`, for temporary credentials.
    pub session_token: Option<String>,
}

impl fmt::Debug for Credentials {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Credentials({}, secret hidden)", self.access_key)
    }
}

/// One request to sign.
pub struct Request<'a> {
    /// `GET`, `PUT`, …
    pub method: &'a str,
    /// The `Host` header as sent (`host` or `host:port`).
    pub host: &'a str,
    /// The path, not yet encoded (`/bucket/cas/ab…`).
    pub path: &'a str,
    /// Query parameters, not yet encoded.
    pub query: &'a [(&'a str, String)],
    /// Further headers to sign (lower-case names), such as `range`.
    pub headers: &'a [(&'a str, String)],
    /// The hex SHA-256 of the body.
    pub payload_sha256: &'a str,
}

/// `s` percent-encoded as SigV4 wants: unreserved characters kept, `/` kept in paths.
pub fn uri_encode(s: &str, keep_slash: bool) -> String {
    let mut out = String::with_capacity(s.len());
    for b in s.bytes() {
        if b.is_ascii_alphanumeric()
            || matches!(b, b'-' | b'_' | b'.' | b'~')
            || (keep_slash && b == b'/')
        {
            out.push(char::from(b));
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// The query string, encoded and sorted as it is signed (and sent).
pub fn canonical_query(query: &[(&str, String)]) -> String {
    let mut pairs: Vec<(String, String)> = query
        .iter()
        .map(|(k, v)| (uri_encode(k, false), uri_encode(v, false)))
        .collect();
    pairs.sort();
    pairs
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join("&")
}

/// All headers signed, sorted by name: the request's, `host` and the `x-amz-*` ones.
fn signed_headers(req: &Request<'_>, amz_date: &str, token: Option<&str>) -> Vec<(String, String)> {
    let mut h: Vec<(String, String)> = req
        .headers
        .iter()
        .map(|(k, v)| (k.to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    h.push(("host".into(), req.host.to_string()));
    h.push((
        "x-amz-content-sha256".into(),
        req.payload_sha256.to_string(),
    ));
    h.push(("x-amz-date".into(), amz_date.to_string()));
    if let Some(t) = token {
        h.push(("x-amz-security-token".into(), t.to_string()));
    }
    h.sort();
    h
}

/// The canonical request: method, path, query, headers, their names and the payload hash.
pub fn canonical_request(req: &Request<'_>, amz_date: &str, token: Option<&str>) -> String {
    let headers = signed_headers(req, amz_date, token);
    let lines: String = headers.iter().map(|(k, v)| format!("{k}:{v}\n")).collect();
    let names: Vec<&str> = headers.iter().map(|(k, _)| k.as_str()).collect();
    format!(
        "{}\n{}\n{}\n{lines}\n{}\n{}",
        req.method,
        uri_encode(req.path, true),
        canonical_query(req.query),
        names.join(";"),
        req.payload_sha256
    )
}

fn hmac(key: &[u8], data: &str) -> Vec<u8> {
    let mut mac = Hmac::<Sha256>::new_from_slice(key).expect("HMAC takes a key of any length");
    mac.update(data.as_bytes());
    mac.finalize().into_bytes().to_vec()
}

/// Lower-case hex of `bytes`.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// The headers that sign `req` at `amz_date` (`YYYYMMDDTHHMMSSZ`) in `region`:
/// `x-amz-date`, `x-amz-content-sha256`, the session token if any, and `authorization`.
pub fn sign(
    creds: &Credentials,
    region: &str,
    req: &Request<'_>,
    amz_date: &str,
) -> Vec<(&'static str, String)> {
    let token = creds.session_token.as_deref();
    let date = &amz_date[..8];
    let scope = format!("{date}/{region}/s3/aws4_request");
    let canonical = canonical_request(req, amz_date, token);
    let to_sign = format!(
        "AWS4-HMAC-SHA256\n{amz_date}\n{scope}\n{}",
        sha256_hex(canonical.as_bytes())
    );
    let mut key = hmac(format!("AWS4{}", creds.secret_key).as_bytes(), date);
    for part in [region, "s3", "aws4_request"] {
        key = hmac(&key, part);
    }
    let signature = hex(&hmac(&key, &to_sign));
    let names: Vec<String> = signed_headers(req, amz_date, token)
        .into_iter()
        .map(|(k, _)| k)
        .collect();
    let mut out = vec![
        ("x-amz-date", amz_date.to_string()),
        ("x-amz-content-sha256", req.payload_sha256.to_string()),
    ];
    if let Some(t) = token {
        out.push(("x-amz-security-token", t.to_string()));
    }
    out.push((
        "authorization",
        format!(
            "AWS4-HMAC-SHA256 Credential={}/{scope},SignedHeaders={},Signature={signature}",
            creds.access_key,
            names.join(";")
        ),
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The S3 documentation's worked example: GET /test.txt from examplebucket, first 10 bytes.
    #[test]
    fn signs_the_documented_get_object_example() {
        let creds = Credentials {
            access_key: "AKIAIOSFODNN7EXAMPLE".into(),
            secret_key: "wJalrXUtnFEMI/K7MDENG/bPxRfiCYEXAMPLEKEY".into(),
            session_token: None,
        };
        let req = Request {
            method: "GET",
            host: "examplebucket.s3.amazonaws.com",
            path: "/test.txt",
            query: &[],
            headers: &[("range", "bytes=0-9".into())],
            payload_sha256: EMPTY_SHA256,
        };
        let canonical = canonical_request(&req, "20130524T000000Z", None);
        assert_eq!(
            sha256_hex(canonical.as_bytes()),
            "7344ae5b7ee6c3e7e6b0fe0640412a37625d1fbfff95c48bbb2dc43964946972"
        );
        let headers = sign(&creds, "us-east-1", &req, "20130524T000000Z");
        let auth = &headers
            .iter()
            .find(|(k, _)| *k == "authorization")
            .unwrap()
            .1;
        assert_eq!(
            auth,
            "AWS4-HMAC-SHA256 Credential=AKIAIOSFODNN7EXAMPLE/20130524/us-east-1/s3/aws4_request,\
             SignedHeaders=host;range;x-amz-content-sha256;x-amz-date,\
             Signature=f0e8bdb87c964420e857bd35b5d6ed310bd44f0170aba48dd91039c6036bdb41"
        );
        assert!(!format!("{creds:?}").contains("EXAMPLEKEY"));
    }

    #[test]
    fn the_empty_hash_is_sha256_of_nothing() {
        assert_eq!(sha256_hex(b""), EMPTY_SHA256);
    }

    #[test]
    fn encodes_and_sorts_the_query() {
        let q = [
            ("uploadId", "a b/c".to_string()),
            ("partNumber", "2".to_string()),
        ];
        assert_eq!(canonical_query(&q), "partNumber=2&uploadId=a%20b%2Fc");
        assert_eq!(canonical_query(&[("uploads", String::new())]), "uploads=");
        assert_eq!(uri_encode("/b/cas/ab~_-.", true), "/b/cas/ab~_-.");
    }
}
