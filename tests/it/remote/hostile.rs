//! A hostile or broken remote, on a folder and on nginx: a record whose manifest names paths
//! outside the cache, secrets that must not reach a stage or a message, `trust = []`,
//! records far larger than any honest one, FIFOs where objects should be, a planted blob,
//! and HTTP servers that accept and never answer or drip a byte a second
//! (`tests/support/bad_http.py`). Each is refused or outlived with one warning, and what
//! the consumer gets is honest bytes.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use super::*;
use crate::support::{Ran, TestProject, files_under, mkfifo, sh, within, writable};

fn b64(bytes: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn hex(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

fn rewrite(path: &Path, bytes: &[u8]) {
    if path.exists() {
        writable(path);
    }
    std::fs::write(path, bytes).unwrap();
}

/// [`two`] with `a` publishing its files to `reports/`.
fn published() -> String {
    two().replace(
        "  a:\n    kind: command\n",
        "  a:\n    kind: command\n    publish: true\n",
    )
}

/// Every path under `root` whose name holds `mark`.
fn named(root: &Path, mark: &str) -> Vec<String> {
    let mut found = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().contains(mark) {
                found.push(e.path().display().to_string());
            }
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                stack.push(e.path());
            }
        }
    }
    found
}

/// A record on the remote whose manifest names `evil` beside `x`: the manifest and the
/// file inlined, so the record alone is the whole forgery (as any writer can make it).
pub(super) fn escapes(fresh: fn() -> TestRemote) {
    let r = fresh();
    let a = member(&r, "");
    a.pipeline("two", &published());
    a.run("two", &["--push"]).success();
    let (path, rec) = record_of_a(&a, &r.root);
    let honest = manifest_of(&r.root, &rec);
    let outside = tempfile::tempdir().unwrap();
    let victim = outside.path().join("victim.txt");
    std::fs::write(&victim, "the victim's own bytes\n").unwrap();
    let mark = format!("ESC{}", fresh_prefix());
    let ups = "../".repeat(40);
    for evil in [
        format!("../{mark}-rel/pwned.txt"),
        format!("x/../../../../{mark}-mid/pwned.txt"),
        format!("{ups}tmp/{mark}-up/pwned.txt"),
        victim.display().to_string(),
        format!("./{mark}-dot"),
        format!("a//{mark}-empty"),
    ] {
        let pwned = b"pwned\n";
        let mut manifest = honest.clone();
        manifest["files"][evil.as_str()] =
            serde_json::json!({ "digest": hex(pwned), "size": pwned.len(), "executable": false });
        let mbytes = serde_json::to_vec(&manifest).unwrap();
        let mut forged = rec.clone();
        forged["outputs"] = Value::String(hex(&mbytes));
        forged["inline"][hex(&mbytes)] = Value::String(b64(&mbytes));
        forged["inline"][hex(pwned)] = Value::String(b64(pwned));
        rewrite(&path, &serde_json::to_vec(&forged).unwrap());
        let b = member(&r, "");
        b.pipeline("two", &published());
        let run = b.run("two", &[]).success();
        // `a` is computed here; `b`, whose key it feeds the same digest, is pulled.
        assert_eq!(run.ran(), ["a"], "{evil}: {}", run.stderr);
        let warned: Vec<&str> = run
            .stderr
            .lines()
            .filter(|l| l.contains("warning"))
            .collect();
        assert_eq!(warned.len(), 1, "{evil}: {}", run.stderr);
        assert!(
            warned[0].contains("team") && warned[0].contains("its file path"),
            "{evil}: {}",
            warned[0]
        );
        assert_eq!(output_of(&b, "b"), "honest\n", "{evil}");
        let c = member(&r, "");
        c.pipeline("two", &published());
        let pull = c.pipe(&["cache", "pull", "pipelines/two.yaml"]);
        assert!(
            pull.stderr.contains("its file path"),
            "{evil}: {}",
            pull.stderr
        );
        // Nothing was written outside: not in the project, its parent, the remote, `/tmp`
        // or `/`; the victim is untouched, and no folder was made read-only on the way.
        for root in [
            b.path().parent().unwrap(),
            c.path(),
            r.root.as_path(),
            outside.path(),
        ] {
            assert_eq!(named(root, &mark), Vec::<String>::new(), "{evil}");
        }
        for top in ["/tmp", "/"] {
            let leaked: Vec<_> = std::fs::read_dir(top)
                .unwrap()
                .flatten()
                .filter(|e| e.file_name().to_string_lossy().contains(&mark))
                .collect();
            assert!(leaked.is_empty(), "{evil}: {leaked:?}");
        }
        assert_eq!(
            std::fs::read_to_string(&victim).unwrap(),
            "the victim's own bytes\n"
        );
        use std::os::unix::fs::PermissionsExt as _;
        let mode = std::fs::metadata(outside.path())
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(
            mode & 0o200,
            0o200,
            "{evil}: a folder outside was made read-only"
        );
    }
}

#[test]
fn a_dir_remote_cannot_make_a_pull_write_outside_the_cache() {
    escapes(dir_remote);
}

#[test]
fn nginx_cannot_make_a_pull_write_outside_the_cache() {
    if http_remote().is_some() {
        escapes(|| http_remote().unwrap());
    }
}

/// Secret values no stage log, output, remote object or message may hold.
const SECRETS: [(&str, &str); 4] = [
    (
        "PIPE_REMOTE_TEAM_PASSWORD_FILE",
        "/nonexistent/pw-Quokka7731",
    ),
    ("PIPE_REMOTE_OTHER_TOKEN", "tok-Wombat5521"),
    ("AWS_SECRET_ACCESS_KEY", "aws-Numbat9034"),
    ("AWS_SESSION_TOKEN", "sess-Bilby4417"),
];

pub(super) fn secrets_stay_in_pipe(fresh: fn() -> TestRemote) {
    let r = fresh();
    let keys = tempfile::tempdir().unwrap();
    let key_file = keys.path().join("ci");
    let made = TestProject::new();
    let public = made
        .pipe(&["cache", "keygen", key_file.to_str().unwrap()])
        .success()
        .stdout
        .trim()
        .to_string();
    let key = std::fs::read_to_string(&key_file)
        .unwrap()
        .trim()
        .to_string();
    let body = key.trim_start_matches("ed25519-secret:").to_string();
    let mut env: Vec<(String, String)> = SECRETS
        .iter()
        .map(|(k, v)| ((*k).to_string(), (*v).to_string()))
        .collect();
    env.push(("PIPE_REMOTE_TEAM_SIGNING_KEY".into(), key.clone()));
    let p = member(&r, &format!("trust = [\"{public}\"]\n")).with_env(&env);
    p.pipeline(
        "env",
        &format!(
            "version: 1\nstages:\n  a:\n    kind: command\n    params: {{ argv: {}, outputs: [env.txt] }}\n",
            sh("env; env > {out}/env.txt; echo \"$AWS_SECRET_ACCESS_KEY\" >&2")
        ),
    );
    let run = p.run("env", &["--push"]).success();
    assert_eq!(run.ran(), ["a"], "{}", run.stderr);
    let mut values: Vec<&str> = SECRETS.iter().map(|(_, v)| *v).collect();
    values.push(&body);
    let look = |what: &str, text: &str| {
        for v in &values {
            assert!(!text.contains(v), "{what} holds a secret ({v}):\n{text}");
        }
    };
    let show = p.pipe(&["show", "pipelines/env.yaml", "a"]).success();
    look("the stage's log", &show.stdout);
    let out = crate::support::outputs_of(&p, "env", "a");
    let env_txt = std::fs::read_to_string(out.join("env.txt")).unwrap();
    assert!(env_txt.contains("PIPE_OUT="), "{env_txt}");
    look("the stage's output", &env_txt);
    look("pipe's messages", &format!("{}{}", run.stdout, run.stderr));
    let mut objects = 0;
    for (name, bytes) in files_under(&r.root) {
        look(
            &format!("remote object {name}"),
            &String::from_utf8_lossy(&bytes),
        );
        // Inlined logs are base64 inside a record.
        if let Ok(rec) = serde_json::from_slice::<Value>(&bytes) {
            for part in rec["inline"].as_object().into_iter().flatten() {
                let bytes = {
                    use base64::Engine as _;
                    base64::engine::general_purpose::STANDARD
                        .decode(part.1.as_str().unwrap())
                        .unwrap()
                };
                look("an inlined part", &String::from_utf8_lossy(&bytes));
            }
        }
        objects += 1;
    }
    assert!(objects >= 1, "nothing was pushed");
    // The same secrets in a broken pipe.toml: quoted with the key masked.
    std::fs::write(
        p.path().join("pipe.toml"),
        format!(
            "[cache]\nremote = \"team\"\n\n[remotes.team]\n{}signing_key = \"{key}\"\n",
            r.toml
        ),
    )
    .unwrap();
    let bad = p.pipe(&["plan", "pipelines/env.yaml"]);
    assert_eq!(bad.code, 2, "{}", bad.stderr);
    assert!(bad.stderr.contains("signing_key"), "{}", bad.stderr);
    look("a pipe.toml error", &bad.stderr);
    // A signing key pasted into `trust`.
    std::fs::write(
        p.path().join("pipe.toml"),
        format!(
            "[cache]\nremote = \"team\"\n\n[remotes.team]\n{}trust = [\"{key}\"]\n",
            r.toml
        ),
    )
    .unwrap();
    let bad = p.pipe(&["plan", "pipelines/env.yaml"]);
    assert_eq!(bad.code, 2, "{}", bad.stderr);
    assert!(bad.stderr.contains("is a signing key"), "{}", bad.stderr);
    look("a trust error", &bad.stderr);
}

#[test]
fn no_secret_reaches_a_stage_a_dir_remote_or_a_message() {
    secrets_stay_in_pipe(dir_remote);
}

#[test]
fn no_secret_reaches_a_stage_nginx_or_a_message() {
    if http_remote().is_some() {
        secrets_stay_in_pipe(|| http_remote().unwrap());
    }
}

#[test]
fn an_empty_trust_list_is_refused_when_the_file_is_read() {
    let r = dir_remote();
    let p = member(&r, "trust = []\n");
    p.pipeline("two", &two());
    for args in [
        vec!["run", "pipelines/two.yaml"],
        vec!["plan", "pipelines/two.yaml"],
        vec!["cache", "status", "pipelines/two.yaml"],
    ] {
        let r = p.pipe(&args);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(
            r.stderr.contains("`trust = []` trusts no key"),
            "{}",
            r.stderr
        );
        assert!(r.stderr.contains("pipe.toml"), "{}", r.stderr);
    }
    assert!(p.cache_entries("ac").is_empty());
}

/// Sixteen independent instances.
fn sixteen() -> String {
    format!(
        "version: 1\nstages:\n  a:\n    kind: command\n    matrix: {{ vars.n: [{}] }}\n    params: {{ argv: {}, outputs: [x] }}\n",
        (1..=16)
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        sh("echo honest {vars.n} > {out}/x")
    )
}

/// Sixteen records of 64 MiB of tiny JSON values, pulled at once by a `pipe` whose data
/// segment may not pass 1 GiB: refused unparsed, computed honestly.
pub(super) fn huge_records(fresh: fn() -> TestRemote) {
    let r = fresh();
    let a = member(&r, "");
    a.pipeline("sixteen", &sixteen());
    a.run("sixteen", &["--push"]).success();
    let junk = {
        let mut j = b"{\"schema\":1,\"junk\":[".to_vec();
        while j.len() < (64 << 20) {
            j.extend_from_slice(b"0,");
        }
        j.extend_from_slice(b"0]}");
        j
    };
    let records: Vec<_> = std::fs::read_dir(r.root.join("ac"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(records.len(), 16);
    for rec in &records {
        rewrite(rec, &junk);
    }
    let b = member(&r, "");
    b.pipeline("sixteen", &sixteen());
    let limit = format!("--data={}", 1u64 << 30);
    let cmd = b.command_under(
        &["prlimit", &limit, "--"],
        &["run", "pipelines/sixteen.yaml", "--json", "--jobs", "2"],
    );
    let run = within(cmd, 120);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(run.ran().len(), 16, "{}", run.stderr);
    assert!(run.stderr.contains("larger than"), "{}", run.stderr);
    for n in [1, 16] {
        assert_eq!(
            x_of(&b, "sixteen", &format!("a[vars.n={n}]")),
            format!("honest {n}\n").into_bytes()
        );
    }
    // A GiB of junk: not left on the server's disk.
    let _ = std::fs::remove_dir_all(&r.root);
}

#[test]
fn sixteen_huge_records_on_a_dir_stay_under_a_gib_and_are_computed_honestly() {
    huge_records(dir_remote);
}

#[test]
fn sixteen_huge_records_on_nginx_stay_under_a_gib_and_are_computed_honestly() {
    if http_remote().is_some() {
        huge_records(|| http_remote().unwrap());
    }
}

#[test]
fn a_fifo_where_a_record_or_blob_should_be_is_refused_at_once() {
    let r = dir_remote();
    let a = member(&r, "");
    a.pipeline("two", &padded());
    a.run("two", &["--push"]).success();
    let (path, rec) = record_of_a(&a, &r.root);
    let pad = manifest_of(&r.root, &rec)["files"]["pad"]["digest"]
        .as_str()
        .unwrap()
        .to_string();
    // A FIFO for a blob.
    let blob = r.root.join("cas").join(&pad);
    std::fs::remove_file(&blob).unwrap();
    mkfifo(&blob);
    let b = member(&r, "");
    b.pipeline("two", &padded());
    let run = within(b.command(&["run", "pipelines/two.yaml", "--json"]), 30);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("FIFO"), "{}", run.stderr);
    assert_eq!(output_of(&b, "b"), "honest\n");
    // A FIFO for a record: plan, status and run each answer at once.
    std::fs::remove_file(&path).unwrap();
    mkfifo(&path);
    let c = member(&r, "");
    c.pipeline("two", &padded());
    for args in [
        &["plan", "pipelines/two.yaml"][..],
        &["cache", "status", "pipelines/two.yaml"][..],
        &["run", "pipelines/two.yaml", "--json"][..],
    ] {
        let ran = within(c.command(args), 30);
        assert_eq!(ran.code, 0, "{args:?}: {}", ran.stderr);
    }
    assert_eq!(output_of(&c, "b"), "honest\n");
}

/// A writer plants wrong bytes of the right size where an honest blob will go, before the
/// honest push: a folder remote's push hashes what it would skip and replaces it; on an
/// HTTP remote the pull that rejects it marks it, and that cache's next push replaces it;
/// `pipe cache push --repair` replaces it from any cache.
pub(super) fn planted_blob(fresh: fn() -> TestRemote, checked_on_push: bool) {
    let r = fresh();
    let a = member(&r, "");
    a.pipeline("two", &padded());
    a.run("two", &[]).success();
    let out = crate::support::outputs_of(&a, "two", "a");
    let honest_pad = std::fs::read(out.join("pad")).unwrap();
    let pad = hex(&honest_pad);
    let planted = r.root.join("cas").join(&pad);
    // Folders the server (nginx runs as another user) can still write in.
    std::fs::create_dir_all(planted.parent().unwrap()).unwrap();
    for dir in [&r.root, &r.root.join("cas")] {
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o777)).unwrap();
    }
    std::fs::write(&planted, vec![b'E'; honest_pad.len()]).unwrap();
    a.pipe(&["cache", "push", "pipelines/two.yaml"]).success();
    let pulled_by = |who: &str| {
        let p = member(&r, "");
        p.pipeline("two", &padded());
        let run = p.run("two", &[]).success();
        assert_eq!(output_of(&p, "b"), "honest\n", "{who}");
        (p, run)
    };
    if checked_on_push {
        let (_, run) = pulled_by("after the push");
        assert!(
            run.ran().is_empty(),
            "the planted blob was kept: {}",
            run.stderr
        );
        assert_eq!(std::fs::read(&planted).unwrap(), honest_pad);
        return;
    }
    // The pull rejects it, recomputes, and its own next push replaces it.
    let (b, run) = pulled_by("the first puller");
    assert_eq!(run.ran(), ["a"], "{}", run.stderr);
    assert!(
        run.stderr.contains("does not match its digest"),
        "{}",
        run.stderr
    );
    b.pipe(&["cache", "push", "pipelines/two.yaml"]).success();
    assert_eq!(std::fs::read(&planted).unwrap(), honest_pad);
    let (_, run) = pulled_by("after the repair");
    assert!(run.ran().is_empty(), "{}", run.stderr);
    // Planted again: `--repair` from the first cache, which never pulled it.
    std::fs::write(&planted, vec![b'E'; honest_pad.len()]).unwrap();
    a.pipe(&["cache", "push", "pipelines/two.yaml"]).success();
    assert_ne!(
        std::fs::read(&planted).unwrap(),
        honest_pad,
        "a plain push reads it"
    );
    a.pipe(&["cache", "push", "--repair", "pipelines/two.yaml"])
        .success();
    assert_eq!(std::fs::read(&planted).unwrap(), honest_pad);
}

#[test]
fn a_planted_blob_on_a_dir_is_replaced_by_the_honest_push() {
    planted_blob(dir_remote, true);
}

#[test]
fn a_planted_blob_on_nginx_is_replaced_by_the_next_push_or_a_repair() {
    if http_remote().is_some() {
        planted_blob(|| http_remote().unwrap(), false);
    }
}

/// A server of `tests/support/bad_http.py` in `mode`, and its port; it ends with the test.
struct BadServer {
    child: std::process::Child,
    port: u16,
}

impl BadServer {
    fn start(mode: &str) -> BadServer {
        let mut child = Command::new("python3")
            .arg(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/tests/support/bad_http.py"
            ))
            .arg(mode)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("python3 for the misbehaving server");
        let mut line = String::new();
        use std::io::BufRead as _;
        std::io::BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        BadServer {
            port: line.trim().parse().expect("the server's port"),
            child,
        }
    }
}

impl Drop for BadServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// How long `cmd` takes, and what it did.
fn timed(cmd: Command, limit: u64) -> (Ran, Duration) {
    let start = Instant::now();
    let ran = within(cmd, limit);
    (ran, start.elapsed())
}

fn against_a_dead_server(mode: &str) {
    let server = BadServer::start(mode);
    let local = TestProject::new();
    local.pipeline("two", &padded());
    let (_, alone) = timed(local.command(&["run", "pipelines/two.yaml", "--json"]), 60);
    let dead = TestRemote {
        _keep: None,
        root: std::path::PathBuf::from("/nonexistent"),
        toml: format!(
            "kind = \"http\"\nurl = \"http://127.0.0.1:{}/pipe\"\n",
            server.port
        ),
        env: Vec::new(),
    };
    let p = member(&dead, "");
    p.pipeline("two", &padded());
    let (plan, took) = timed(p.command(&["plan", "pipelines/two.yaml"]), 60);
    assert_eq!(plan.code, 0, "{}", plan.stderr);
    assert!(took < Duration::from_secs(10), "{mode}: plan took {took:?}");
    let (status, took) = timed(p.command(&["cache", "status", "pipelines/two.yaml"]), 60);
    assert!(
        took < Duration::from_secs(10),
        "{mode}: status took {took:?}: {}",
        status.stderr
    );
    let (run, took) = timed(
        p.command(&["run", "pipelines/two.yaml", "--json", "--push"]),
        60,
    );
    assert_eq!(run.code, 0, "{mode}: {}", run.stderr);
    assert_eq!(run.ran(), ["a", "b"]);
    assert_eq!(output_of(&p, "b"), "honest\n");
    let warnings = run.stderr.matches("warning").count();
    assert_eq!(warnings, 1, "{mode}: {}", run.stderr);
    assert!(
        took < alone + Duration::from_secs(15),
        "{mode}: the run took {took:?}, alone {alone:?}"
    );
    // A server whose answers start at once (`200`, then a body it never finishes) takes
    // a push's PUTs as far as the client can tell; one that never answers, or drips its
    // headers, fails it.
    let (push, took) = timed(p.command(&["cache", "push", "pipelines/two.yaml"]), 60);
    if matches!(mode, "silent" | "drip") {
        assert_eq!(push.code, 6, "{mode}: {}", push.stderr);
        assert!(push.stderr.contains("`team`"), "{}", push.stderr);
    }
    assert!(took < Duration::from_secs(30), "{mode}: push took {took:?}");
}

#[test]
fn a_server_that_never_answers_costs_seconds_not_a_hang() {
    against_a_dead_server("silent");
}

#[test]
fn a_server_that_drips_a_byte_a_second_costs_seconds_not_a_hang() {
    against_a_dead_server("drip");
}

#[test]
fn a_server_that_drips_its_body_costs_seconds_not_a_hang() {
    against_a_dead_server("drip-body");
}

#[test]
fn a_server_that_stalls_its_body_costs_seconds_not_a_hang() {
    against_a_dead_server("stall-body");
}
