//! A remote behind HTTP, as Bazel's HTTP cache and nginx's WebDAV module serve one: objects
//! at `<url>/cas/<hex>` and `<url>/ac/<hex>`, read with GET/HEAD and written with one PUT
//! each (streamed from the file; the server renames a finished upload into place, so readers
//! never see part of one). Credentials arrive as a ready `Authorization` value and are never
//! shown.

use std::fs::File;
use std::io::{Read as _, Write};
use std::path::Path;

use crate::engine::remote::{Listed, Remote, RemoteError, dates, xml};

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
        let agent = super::agent(true);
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
        let mut req = self.agent.get(&self.url(name));
        if let Some(a) = &self.authorization {
            req = req.header("Authorization", a);
        }
        let mut resp = req
            .call()
            .map_err(|e| self.transport_error("read", name, &e))?;
        match resp.status().as_u16() {
            200 => {}
            404 => return Ok(false),
            s => return Err(self.status_error("read", name, s)),
        }
        let reader = resp.body_mut().with_config().limit(u64::MAX / 2).reader();
        let copied =
            std::io::copy(&mut reader.take(limit.saturating_add(1)), sink).map_err(|e| {
                RemoteError::Object {
                    remote: self.describe(),
                    action: "read",
                    name: name.to_string(),
                    detail: e.to_string(),
                }
            })?;
        if copied > limit {
            return Err(RemoteError::Object {
                remote: self.describe(),
                action: "read",
                name: name.to_string(),
                detail: format!("larger than {limit} bytes"),
            });
        }
        Ok(true)
    }

    fn size(&self, name: &str) -> Result<Option<u64>, RemoteError> {
        let mut req = self.agent.head(&self.url(name));
        if let Some(a) = &self.authorization {
            req = req.header("Authorization", a);
        }
        let resp = req
            .call()
            .map_err(|e| self.transport_error("look up", name, &e))?;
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
        let mut req = self.agent.put(&self.url(name));
        if let Some(a) = &self.authorization {
            req = req.header("Authorization", a);
        }
        let resp = req
            .send(&file)
            .map_err(|e| self.transport_error("write", name, &e))?;
        match resp.status().as_u16() {
            200 | 201 | 204 => Ok(()),
            s => Err(self.status_error("write", name, s)),
        }
    }

    /// WebDAV `PROPFIND` with `Depth: 1` on the folder (nginx's dav-ext module answers it;
    /// a plain Bazel cache cannot be listed, so `gc` does not apply to one).
    fn list(&self, folder: &str) -> Result<Vec<Listed>, RemoteError> {
        let mut b = ureq::http::Request::builder()
            .method("PROPFIND")
            .uri(self.url(folder))
            .header("Depth", "1");
        if let Some(a) = &self.authorization {
            b = b.header("Authorization", a);
        }
        let req = b.body(()).map_err(|e| RemoteError::Object {
            remote: self.describe(),
            action: "list",
            name: folder.to_string(),
            detail: e.to_string(),
        })?;
        let mut resp = self
            .agent
            .run(req)
            .map_err(|e| self.transport_error("list", folder, &e))?;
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
        let mut req = self.agent.delete(&self.url(name));
        if let Some(a) = &self.authorization {
            req = req.header("Authorization", a);
        }
        let resp = req
            .call()
            .map_err(|e| self.transport_error("delete", name, &e))?;
        match resp.status().as_u16() {
            200 | 204 | 404 => Ok(()),
            s => Err(self.status_error("delete", name, s)),
        }
    }
}
