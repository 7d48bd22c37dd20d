//! A remote in an S3 bucket (AWS or any S3-compatible server), every request signed with
//! SigV4 ([`sigv4`](super::sigv4)): objects at `<prefix>cas/<hex>` and `<prefix>ac/<hex>`,
//! read with GET/HEAD and written with one PUT each — or, above the part size, a multipart
//! upload, which S3 makes visible only when it completes. Either way a reader sees a whole
//! object or none, and a killed upload leaves nothing under the object's name. Bodies are
//! signed with their SHA-256 (the file is read once to hash it, once to send it), so a server
//! that checks payloads rejects a body changed on the way.

use std::fs::File;
use std::io::{Read, Seek as _, SeekFrom, Write};
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use sha2::{Digest as _, Sha256};
use ureq::SendBody;
use ureq::http::{Request, Response};

use crate::backends::remote::sigv4::{self, Credentials, EMPTY_SHA256};
use crate::backends::remote::{Listed, Remote, RemoteError, dates, xml};

/// Where a bucket is and how it is addressed.
#[derive(Debug, Clone)]
pub struct S3Location {
    /// `http://host[:port]` of the server.
    pub endpoint: String,
    /// The bucket.
    pub bucket: String,
    /// A prefix for every object (`""` or ending in `/`).
    pub prefix: String,
    /// The region the signatures name.
    pub region: String,
}

/// An S3 bucket (path-style addressing: `<endpoint>/<bucket>/<prefix><name>`).
pub struct S3Remote {
    name: String,
    at: S3Location,
    host: String,
    creds: Option<Credentials>,
    writable: bool,
    part_size: u64,
    /// Parts of one multipart upload in flight at once.
    parts_at_once: usize,
    agent: ureq::Agent,
}

/// The default part size of multipart uploads, and the size above which they are used.
pub const DEFAULT_PART_SIZE: u64 = 64 << 20;

/// A response's status and body (error bodies are short XML documents).
struct Answer {
    status: u16,
    body: String,
    etag: Option<String>,
    length: u64,
}

impl S3Remote {
    /// The remote `name` at `at`, signing with `creds` (anonymous requests without), with
    /// multipart uploads in parts of `part_size` bytes for larger files.
    pub fn new(
        name: &str,
        at: S3Location,
        creds: Option<Credentials>,
        writable: bool,
        part_size: u64,
    ) -> S3Remote {
        let agent = super::agent(at.endpoint.starts_with("https://"), false);
        let host = at
            .endpoint
            .split_once("://")
            .map_or(at.endpoint.as_str(), |(_, rest)| rest)
            .trim_end_matches('/')
            .to_string();
        S3Remote {
            name: name.to_string(),
            at,
            host,
            creds,
            writable,
            part_size: part_size.max(1),
            parts_at_once: 1,
            agent,
        }
    }

    /// This remote with up to `n` parts of a multipart upload in flight at once.
    pub fn with_parts_at_once(mut self, n: usize) -> S3Remote {
        self.parts_at_once = n.max(1);
        self
    }

    fn path(&self, name: &str) -> String {
        format!("/{}/{}{name}", self.at.bucket, self.at.prefix)
    }

    /// A signed request for object `name`.
    fn request(
        &self,
        method: &str,
        name: &str,
        query: &[(&str, String)],
        payload_sha256: &str,
    ) -> ureq::http::request::Builder {
        self.request_at(method, &self.path(name), query, payload_sha256)
    }

    /// A signed request for `path` (`/bucket` or `/bucket/key`).
    fn request_at(
        &self,
        method: &str,
        path: &str,
        query: &[(&str, String)],
        payload_sha256: &str,
    ) -> ureq::http::request::Builder {
        let q = sigv4::canonical_query(query);
        let url = format!(
            "{}{}{}{q}",
            self.at.endpoint.trim_end_matches('/'),
            sigv4::uri_encode(path, true),
            if q.is_empty() { "" } else { "?" }
        );
        let mut b = Request::builder()
            .method(method)
            .uri(url)
            .header("host", &self.host);
        if let Some(creds) = &self.creds {
            let secs = SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            let req = sigv4::Request {
                method,
                host: &self.host,
                path,
                query,
                headers: &[],
                payload_sha256,
            };
            for (k, v) in sigv4::sign(creds, &self.at.region, &req, &dates::amz_date(secs)) {
                b = b.header(k, v);
            }
        }
        b
    }

    fn run(
        &self,
        action: &'static str,
        name: &str,
        req: Result<Request<SendBody<'_>>, ureq::http::Error>,
    ) -> Result<Response<ureq::Body>, RemoteError> {
        let req = req.map_err(|e| self.object_error(action, name, &e.to_string()))?;
        let sending = super::content_length(req.headers());
        self.agent
            .run(super::with_deadlines(&self.agent, req, sending))
            .map_err(|e| self.transport_error(action, name, &e))
    }

    /// Runs `req` and reads its (short) answer.
    fn answer(
        &self,
        action: &'static str,
        name: &str,
        req: Result<Request<SendBody<'_>>, ureq::http::Error>,
    ) -> Result<Answer, RemoteError> {
        let mut resp = self.run(action, name, req)?;
        let etag = resp
            .headers()
            .get("etag")
            .and_then(|v| v.to_str().ok())
            .map(str::to_string);
        let status = resp.status().as_u16();
        let length = super::content_length(resp.headers());
        let body = resp
            .body_mut()
            .with_config()
            .limit(1 << 20)
            .read_to_string()
            .unwrap_or_default();
        Ok(Answer {
            status,
            body,
            etag,
            length,
        })
    }

    fn object_error(&self, action: &'static str, name: &str, detail: &str) -> RemoteError {
        RemoteError::Object {
            remote: self.describe(),
            action,
            name: name.to_string(),
            detail: detail.to_string(),
        }
    }

    /// The error for an unexpected answer, with S3's error code when it sent one.
    fn status_error(&self, action: &'static str, name: &str, a: &Answer) -> RemoteError {
        let code = xml::field(&a.body, "Code");
        let what = code.map_or_else(
            || format!("HTTP {}", a.status),
            |c| format!("HTTP {} {c}", a.status),
        );
        let denied = a.status == 401
            || a.status == 403
            || matches!(
                code,
                Some("SignatureDoesNotMatch" | "InvalidAccessKeyId" | "AccessDenied")
            );
        if denied {
            return RemoteError::Denied {
                remote: self.describe(),
                detail: format!(
                    "{action} `{name}`: {what} (check the credentials: AWS_ACCESS_KEY_ID/AWS_SECRET_ACCESS_KEY, or the profile in ~/.aws/credentials)"
                ),
            };
        }
        if code == Some("NoSuchBucket") {
            return RemoteError::Unreachable {
                remote: self.describe(),
                detail: format!("bucket `{}` does not exist", self.at.bucket),
            };
        }
        self.object_error(action, name, &what)
    }

    fn transport_error(&self, action: &'static str, name: &str, e: &ureq::Error) -> RemoteError {
        super::transport_error(self.describe(), action, name, e)
    }

    fn open(&self, from: &Path) -> Result<(File, u64), RemoteError> {
        let file = File::open(from)
            .map_err(|e| self.object_error("read", &from.display().to_string(), &e.to_string()))?;
        let len = file
            .metadata()
            .map_err(|e| self.object_error("read", &from.display().to_string(), &e.to_string()))?
            .len();
        Ok((file, len))
    }

    /// The hex SHA-256 of `len` bytes of `file` from `offset`, leaving it at `offset`.
    fn hash_range(
        &self,
        file: &mut File,
        offset: u64,
        len: u64,
        from: &Path,
    ) -> Result<String, RemoteError> {
        let io = |e: std::io::Error| {
            self.object_error("read", &from.display().to_string(), &e.to_string())
        };
        file.seek(SeekFrom::Start(offset)).map_err(io)?;
        let mut h = HashWriter(Sha256::new());
        std::io::copy(&mut (&mut *file).take(len), &mut h).map_err(io)?;
        file.seek(SeekFrom::Start(offset)).map_err(io)?;
        Ok(sigv4::hex(&h.0.finalize()))
    }

    /// PUTs `len` bytes of `file` from `offset` as object `name` (with `query`: one part).
    fn put_range(
        &self,
        name: &str,
        query: &[(&str, String)],
        file: &mut File,
        offset: u64,
        len: u64,
        from: &Path,
    ) -> Result<Answer, RemoteError> {
        let sha = self.hash_range(file, offset, len, from)?;
        let mut body = (&mut *file).take(len);
        let req = self
            .request("PUT", name, query, &sha)
            .header("content-length", len)
            .body(SendBody::from_reader(&mut body));
        self.answer("write", name, req)
    }
}

struct HashWriter(Sha256);

impl Write for HashWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.update(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Remote for S3Remote {
    fn describe(&self) -> String {
        format!(
            "`{}` (s3 {}/{}/{})",
            self.name,
            self.at.endpoint.trim_end_matches('/'),
            self.at.bucket,
            self.at.prefix
        )
    }

    fn writable(&self) -> bool {
        self.writable
    }

    fn get(&self, name: &str, sink: &mut dyn Write, limit: u64) -> Result<bool, RemoteError> {
        let req = self
            .request("GET", name, &[], EMPTY_SHA256)
            .body(SendBody::none());
        let mut resp = self.run("read", name, req)?;
        let status = resp.status().as_u16();
        if status != 200 {
            let body = resp
                .body_mut()
                .with_config()
                .limit(1 << 20)
                .read_to_string()
                .unwrap_or_default();
            let a = Answer {
                status,
                body,
                etag: None,
                length: 0,
            };
            return match (status, xml::field(&a.body, "Code")) {
                (404, None | Some("NoSuchKey")) => Ok(false),
                _ => Err(self.status_error("read", name, &a)),
            };
        }
        super::read_body(self, name, &mut resp, sink, limit)
    }

    fn size(&self, name: &str) -> Result<Option<u64>, RemoteError> {
        let req = self
            .request("HEAD", name, &[], EMPTY_SHA256)
            .body(SendBody::none());
        let a = self.answer("look up", name, req)?;
        match a.status {
            200 => Ok(Some(a.length)),
            404 => Ok(None),
            _ => Err(self.status_error("look up", name, &a)),
        }
    }

    fn put(&self, name: &str, from: &Path) -> Result<(), RemoteError> {
        if !self.writable {
            return Err(RemoteError::ReadOnly {
                remote: self.describe(),
            });
        }
        let (mut file, len) = self.open(from)?;
        if len > self.part_size {
            return self.put_multipart(name, from, len);
        }
        let a = self.put_range(name, &[], &mut file, 0, len, from)?;
        match a.status {
            200 | 201 | 204 => Ok(()),
            _ => Err(self.status_error("write", name, &a)),
        }
    }

    fn list(&self, folder: &str) -> Result<Vec<Listed>, RemoteError> {
        let prefix = format!("{}{folder}", self.at.prefix);
        let mut out = Vec::new();
        let mut token: Option<String> = None;
        loop {
            let mut query = vec![("list-type", "2".to_string()), ("prefix", prefix.clone())];
            if let Some(t) = &token {
                query.push(("continuation-token", t.clone()));
            }
            let path = format!("/{}", self.at.bucket);
            let req = self
                .request_at("GET", &path, &query, EMPTY_SHA256)
                .body(SendBody::none());
            let a = self.answer("list", folder, req)?;
            if a.status != 200 {
                return Err(self.status_error("list", folder, &a));
            }
            for c in xml::elements(&a.body, "Contents") {
                let Some(key) = xml::field(c, "Key").map(xml::unescape) else {
                    continue;
                };
                let Some(name) = key.strip_prefix(&self.at.prefix) else {
                    continue;
                };
                out.push(Listed {
                    name: name.to_string(),
                    size: xml::field(c, "Size")
                        .and_then(|s| s.parse().ok())
                        .unwrap_or(0),
                    modified: xml::field(c, "LastModified").and_then(dates::iso8601),
                });
            }
            token = (xml::field(&a.body, "IsTruncated") == Some("true"))
                .then(|| xml::field(&a.body, "NextContinuationToken").map(xml::unescape))
                .flatten();
            if token.is_none() {
                return Ok(out);
            }
        }
    }

    fn delete(&self, name: &str) -> Result<(), RemoteError> {
        if !self.writable {
            return Err(RemoteError::ReadOnly {
                remote: self.describe(),
            });
        }
        let req = self
            .request("DELETE", name, &[], EMPTY_SHA256)
            .header("content-length", 0)
            .body(SendBody::none());
        let a = self.answer("delete", name, req)?;
        match a.status {
            200 | 204 | 404 => Ok(()),
            _ => Err(self.status_error("delete", name, &a)),
        }
    }
}

mod multipart;
#[cfg(test)]
mod tests;
