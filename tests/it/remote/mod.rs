//! Shared caches on each kind of remote — `dir` (a folder standing in for a shared
//! filesystem), `http` (a real nginx) and `s3` (a real S3 server that checks signatures),
//! one file each; the scenarios they share (the team, poisoned remotes, concurrent and
//! killed pushes, credentials, gc) are in `scenarios.rs`, signed records in `trust.rs`, the
//! remotes and helpers here.

mod dir;
mod hostile;
mod http;
mod s3;
mod scenarios;
mod trust;

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::support::{TestProject, fingerprint_of, sh};

/// A remote for a test: its files on this machine (to poison and inspect), what `pipe.toml`
/// says of it, and the credentials its members push with.
pub(super) struct TestRemote {
    pub(super) _keep: Option<tempfile::TempDir>,
    pub(super) root: PathBuf,
    pub(super) toml: String,
    pub(super) env: Vec<(String, String)>,
}

/// A `dir` remote in a fresh temporary folder.
pub(super) fn dir_remote() -> TestRemote {
    let d = tempfile::tempdir().unwrap();
    let root = d.path().join("remote");
    std::fs::create_dir_all(&root).unwrap();
    TestRemote {
        toml: format!("kind = \"dir\"\npath = \"{}\"\n", root.display()),
        root,
        _keep: Some(d),
        env: Vec::new(),
    }
}

/// An `http` remote under a fresh prefix of the nginx of `scripts/nginx/up.sh`
/// (`PIPE_HTTP_CACHE`; `scripts/test` starts it and sets `PIPE_TEST_HTTP=1`, which makes
/// these tests mandatory).
pub(super) fn http_remote() -> Option<TestRemote> {
    let Ok(url) = std::env::var("PIPE_HTTP_CACHE") else {
        assert!(
            std::env::var_os("PIPE_TEST_HTTP").is_none(),
            "PIPE_TEST_HTTP is set but PIPE_HTTP_CACHE is not: `eval \"$(bash scripts/nginx/up.sh)\"`"
        );
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "skipped: no HTTP cache (PIPE_HTTP_CACHE is unset)"
        );
        return None;
    };
    let prefix = fresh_prefix();
    let data = std::env::var("PIPE_NGINX_DIR").unwrap_or_else(|_| "/tmp/pipe-httpcache".into());
    Some(TestRemote {
        _keep: None,
        root: Path::new(&data).join("data").join(&prefix),
        toml: format!("kind = \"http\"\nurl = \"{url}/{prefix}\"\n"),
        env: vec![
            ("PIPE_REMOTE_TEAM_USER".into(), "pipe".into()),
            ("PIPE_REMOTE_TEAM_PASSWORD".into(), "secret".into()),
        ],
    })
}

/// The `http` remote of [`http_remote`] over TLS (`PIPE_HTTPS_CACHE`, its CA in
/// `PIPE_HTTPS_CA`), trusting that CA through `PIPE_CA_BUNDLE`.
pub(super) fn https_remote() -> Option<TestRemote> {
    let mut r = http_remote()?;
    let url =
        std::env::var("PIPE_HTTPS_CACHE").expect("scripts/nginx/up.sh exports PIPE_HTTPS_CACHE");
    let ca = std::env::var("PIPE_HTTPS_CA").expect("scripts/nginx/up.sh exports PIPE_HTTPS_CA");
    r.toml = r
        .toml
        .replace(&std::env::var("PIPE_HTTP_CACHE").unwrap(), &url);
    r.env.push(("PIPE_CA_BUNDLE".into(), ca));
    Some(r)
}

/// An `s3` remote under a fresh prefix of the bucket of `scripts/s3/up.sh` (`PIPE_S3_CACHE`
/// = `http://host:port/bucket`; `scripts/test` starts it and sets `PIPE_TEST_S3=1`, which
/// makes these tests mandatory). Its objects are files under the server's folder.
pub(super) fn s3_remote() -> Option<TestRemote> {
    let Ok(url) = std::env::var("PIPE_S3_CACHE") else {
        assert!(
            std::env::var_os("PIPE_TEST_S3").is_none(),
            "PIPE_TEST_S3 is set but PIPE_S3_CACHE is not: `eval \"$(bash scripts/s3/up.sh)\"`"
        );
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "skipped: no S3 server (PIPE_S3_CACHE is unset)"
        );
        return None;
    };
    let (endpoint, bucket) = url.rsplit_once('/').unwrap();
    let key = |v: &str, default: &str| std::env::var(v).unwrap_or_else(|_| default.into());
    let prefix = fresh_prefix();
    let data = key("PIPE_S3_DIR", "/tmp/pipe-s3");
    Some(TestRemote {
        _keep: None,
        root: Path::new(&data).join("data").join(bucket).join(&prefix),
        toml: format!(
            "kind = \"s3\"\nendpoint = \"{endpoint}\"\nbucket = \"{bucket}\"\npart_mb = 5\nprefix = \"{prefix}\"\n"
        ),
        env: vec![
            (
                "AWS_ACCESS_KEY_ID".into(),
                key("PIPE_S3_ACCESS_KEY", "pipeak"),
            ),
            (
                "AWS_SECRET_ACCESS_KEY".into(),
                key("PIPE_S3_SECRET_KEY", "pipesk"),
            ),
        ],
    })
}

/// A prefix no other test uses.
pub(super) fn fresh_prefix() -> String {
    format!(
        "t{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos()
    )
}

/// A project whose `pipe.toml` names `remote` as `team`, with `extra` lines in its entry.
pub(super) fn member(remote: &TestRemote, extra: &str) -> TestProject {
    let p = TestProject::new().with_env(&remote.env);
    std::fs::write(
        p.path().join("pipe.toml"),
        format!(
            "[cache]\nremote = \"team\"\n\n[remotes.team]\n{}{extra}",
            remote.toml
        ),
    )
    .unwrap();
    p
}

pub(super) const TWO: &str = "version: 1\nstages:\n  a:\n    kind: command\n    params: { argv: SHA, outputs: [x] }\n  b:\n    kind: command\n    inputs: { x: a }\n    params: { argv: SHB, outputs: [x] }\n";

pub(super) fn two() -> String {
    TWO.replace("SHA", &sh("echo honest > {out}/x"))
        .replace("SHB", &sh("cat {inputs.x}/x > {out}/x"))
}

/// [`TWO`] with `a` also writing `pad`, a file too large to travel inline (so its result has
/// a blob of its own on the remote, apart from the record).
pub(super) fn padded() -> String {
    TWO.replace(
        "SHA",
        &sh("echo honest > {out}/x && head -c 100000 /dev/zero | tr '\\0' p > {out}/pad"),
    )
    .replace("outputs: [x] }\n  b", "outputs: [x, pad] }\n  b")
    .replace("SHB", &sh("cat {inputs.x}/x > {out}/x"))
}

/// `a`'s record on the remote, parsed, and its path.
pub(super) fn record_of_a(p: &TestProject, remote: &Path) -> (PathBuf, Value) {
    record_of(p, "two", "a", remote)
}

/// `instance`'s record in pipeline `name` on the remote, parsed, and its path.
pub(super) fn record_of(
    p: &TestProject,
    name: &str,
    instance: &str,
    remote: &Path,
) -> (PathBuf, Value) {
    let path = remote.join("ac").join(fingerprint_of(p, name, instance));
    let v = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    (path, v)
}

/// Blob `digest` of record `rec`: inlined in it, else the remote's file (`None`: neither).
pub(super) fn blob_of(remote: &Path, rec: &Value, digest: &str) -> Option<Vec<u8>> {
    use base64::Engine as _;
    match rec["inline"][digest].as_str() {
        Some(b64) => Some(
            base64::engine::general_purpose::STANDARD
                .decode(b64)
                .unwrap(),
        ),
        None => std::fs::read(remote.join("cas").join(digest)).ok(),
    }
}

/// The manifest record `rec` names, parsed.
pub(super) fn manifest_of(remote: &Path, rec: &Value) -> Value {
    let bytes = blob_of(remote, rec, rec["outputs"].as_str().unwrap()).unwrap();
    serde_json::from_slice(&bytes).unwrap()
}

/// The file `x` of `instance`'s cached result in `two`.
pub(super) fn output_of(p: &TestProject, instance: &str) -> String {
    String::from_utf8(x_of(p, "two", instance)).unwrap()
}

/// The bytes of file `x` of `instance`'s cached result in pipeline `name`, through
/// `pipe show`'s outputs folder.
pub(super) fn x_of(p: &TestProject, name: &str, instance: &str) -> Vec<u8> {
    let file = format!("pipelines/{name}.yaml");
    let show = p.pipe(&["show", &file, instance]).success();
    let line = show
        .stdout
        .lines()
        .find(|l| l.starts_with("outputs"))
        .unwrap();
    let folder = line.split('(').nth(1).unwrap().trim_end_matches(')');
    std::fs::read(Path::new(folder).join("x")).unwrap()
}

/// Every record on `remote` has all its blobs there (inlined in it or beside it).
pub(super) fn consistent(remote: &Path) -> Result<usize, String> {
    let Ok(records) = std::fs::read_dir(remote.join("ac")) else {
        return Ok(0);
    };
    let mut n = 0;
    for e in records {
        let rec: Value = serde_json::from_slice(&std::fs::read(e.unwrap().path()).unwrap())
            .map_err(|e| format!("a partial record: {e}"))?;
        let has = |d: &Value| blob_of(remote, &rec, d.as_str().unwrap()).is_some();
        let manifest: Value = serde_json::from_slice(
            &blob_of(remote, &rec, rec["outputs"].as_str().unwrap())
                .ok_or_else(|| "a record without its manifest".to_string())?,
        )
        .map_err(|e| format!("a partial manifest: {e}"))?;
        for f in manifest["files"].as_object().unwrap().values() {
            if !has(&f["digest"]) {
                return Err("a record without one of its blobs".into());
            }
        }
        if !has(&rec["log"]) {
            return Err("a record without its log".into());
        }
        n += 1;
    }
    Ok(n)
}

/// `toml` with its server moved to port 9 of 127.0.0.1, where nothing listens.
pub(super) fn on_port_9(toml: &str) -> String {
    let at = toml.find("127.0.0.1:").unwrap() + "127.0.0.1:".len();
    let digits = toml[at..].bytes().take_while(u8::is_ascii_digit).count();
    format!("{}9{}", &toml[..at], &toml[at + digits..])
}
