//! A remote behind HTTP, as Bazel's HTTP cache and nginx's WebDAV module serve one: objects
//! at `<url>/cas/<hex>` and `<url>/ac/<hex>`, read with GET/HEAD and written with one PUT
//! each (streamed from the file; the server renames a finished upload into place, so readers
//! never see part of one). Credentials arrive as a ready `Authorization` value and are never
//! shown.

use std::fs::File;
use std::io::Write;
use std::path::Path;

use crate::backends::remote::{Listed, Remote, RemoteError, dates, xml};

/// An HTTP cache at a base URL.
pub struct HttpRemote {
    name: String,
    base: String,
    authorization: Option<String>,
    writable: bool,
    agent: ureq::Agent,
}

impl HttpRemote {
    /// The remote `name` at `url` (`http://host:port/prefix`), sending `authorization` with
    /// every request when given.
    pub fn new(name: &str, url: &str, authorization: Option<String>, writable: bool) -> HttpRemote {
        let agent = super::agent(url.starts_with("https://"), true);
        HttpRemote {
            name: name.to_string(),
            base: url.trim_end_matches('/').to_string(),
            authorization,
            writable,
            agent,
        }
    }

    fn url(&self, name: &str) -> String {
        format!("{}/{name}", self.base)
    }

    fn status_error(&self, action: &'static str, name: &str, status: u16) -> RemoteError {
        if status == 401 || status == 403 {
            return RemoteError::Denied {
                remote: self.describe(),
                detail: format!(
                    "{action} `{name}`: HTTP {status} (check the credentials: PIPE_REMOTE_{}_TOKEN, _USER/_PASSWORD or ~/.netrc)",
                    env_name(&self.name)
                ),
            };
        }
        RemoteError::Object {
            remote: self.describe(),
            action,
            name: name.to_string(),
            detail: format!("HTTP {status}"),
        }
    }

    fn transport_error(&self, action: &'static str, name: &str, e: &ureq::Error) -> RemoteError {
        super::transport_error(self.describe(), action, name, e)
    }

    /// Sends `method` on object `name` with `headers` and `body` (of `len` bytes),
    /// authorized, under the deadlines.
    fn call(
        &self,
        action: &'static str,
        method: &str,
        name: &str,
        headers: &[(&str, &str)],
        (body, len): (impl ureq::AsSendBody, u64),
    ) -> Result<ureq::http::Response<ureq::Body>, RemoteError> {
        let mut b = ureq::http::Request::builder()
            .method(method)
            .uri(self.url(name));
        for (k, v) in headers
            .iter()
            .copied()
            .chain(self.authorization.as_deref().map(|a| ("Authorization", a)))
        {
            b = b.header(k, v);
        }
        let req = b.body(body).map_err(|e| RemoteError::Object {
            remote: self.describe(),
            action,
            name: name.to_string(),
            detail: e.to_string(),
        })?;
        self.agent
            .run(super::with_deadlines(&self.agent, req, len))
            .map_err(|e| self.transport_error(action, name, &e))
    }
}

/// The remote's name as environment variables spell it: `team-a` → `TEAM_A`.
pub fn env_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_uppercase()
            } else {
                '_'
            }
        })
        .collect()
}

impl Remote for HttpRemote {
    fn describe(&self) -> String {
        format!("`{}` (http {})", self.name, self.base)
    }

    fn writable(&self) -> bool {
        self.writable
    }

    fn get(&self, name: &str, sink: &mut dyn Write, limit: u64) -> Result<bool, RemoteError> {
        let mut resp = self.call("read", "GET", name, &[], ((), 0))?;
        match resp.status().as_u16() {
            200 => {}
            404 => return Ok(false),
            s => return Err(self.status_error("read", name, s)),
        }
        super::read_body(self, name, &mut resp, sink, limit)
    }

    fn size(&self, name: &str) -> Result<Option<u64>, RemoteError> {
        let resp = self.call("look up", "HEAD", name, &[], ((), 0))?;
        match resp.status().as_u16() {
            200 => Ok(Some(super::content_length(resp.headers()))),
            404 => Ok(None),
            s => Err(self.status_error("look up", name, s)),
        }
    }

    fn put(&self, name: &str, from: &Path) -> Result<(), RemoteError> {
        if !self.writable {
            return Err(RemoteError::ReadOnly {
                remote: self.describe(),
            });
        }
        let file = File::open(from).map_err(|e| RemoteError::Object {
            remote: self.describe(),
            action: "read",
            name: from.display().to_string(),
            detail: e.to_string(),
        })?;
        let len = file.metadata().map_or(0, |m| m.len());
        let resp = self.call("write", "PUT", name, &[], (&file, len))?;
        match resp.status().as_u16() {
            200 | 201 | 204 => Ok(()),
            s => Err(self.status_error("write", name, s)),
        }
    }

    /// WebDAV `PROPFIND` with `Depth: 1` on the folder (nginx's dav-ext module answers it;
    /// a plain Bazel cache cannot be listed, so `gc` does not apply to one).
    fn list(&self, folder: &str) -> Result<Vec<Listed>, RemoteError> {
        let mut resp = self.call("list", "PROPFIND", folder, &[("Depth", "1")], ((), 0))?;
        match resp.status().as_u16() {
            207 => {}
            404 => return Ok(Vec::new()),
            s => return Err(self.status_error("list", folder, s)),
        }
        let body = resp
            .body_mut()
            .with_config()
            .limit(1 << 30)
            .read_to_string()
            .map_err(|e| self.transport_error("list", folder, &e))?;
        let mut out = Vec::new();
        for r in xml::elements(&body, "response") {
            let Some(href) = xml::field(r, "href").map(xml::unescape) else {
                continue;
            };
            let leaf = href
                .trim_end_matches('/')
                .rsplit('/')
                .next()
                .unwrap_or_default();
            if href.ends_with('/') || leaf.is_empty() || r.contains("collection") {
                continue;
            }
            out.push(Listed {
                name: format!("{folder}{leaf}"),
                size: xml::field(r, "getcontentlength")
                    .and_then(|s| s.trim().parse().ok())
                    .unwrap_or(0),
                modified: xml::field(r, "getlastmodified").and_then(dates::http_date),
            });
        }
        Ok(out)
    }

    fn delete(&self, name: &str) -> Result<(), RemoteError> {
        if !self.writable {
            return Err(RemoteError::ReadOnly {
                remote: self.describe(),
            });
        }
        let resp = self.call("delete", "DELETE", name, &[], ((), 0))?;
        match resp.status().as_u16() {
            200 | 204 | 404 => Ok(()),
            s => Err(self.status_error("delete", name, s)),
        }
    }
}
