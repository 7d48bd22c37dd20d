//! Shared caches on each kind of remote — `dir` (a folder standing in for a shared
//! filesystem), `http` (a real nginx) and `s3` (a real S3 server that checks signatures): the
//! team scenario, poisoned remotes, unusable remotes and credentials, and killed pushes.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;

use crate::support::{
    Ran, TestProject, files_under, fingerprint_of, finish, pendulum_quick, sh, writable,
};

/// A remote for a test: its files on this machine (to poison and inspect), what `pipe.toml`
/// says of it, and the credentials its members push with.
struct TestRemote {
    _keep: Option<tempfile::TempDir>,
    root: PathBuf,
    toml: String,
    env: Vec<(String, String)>,
}

/// A `dir` remote in a fresh temporary folder.
fn dir_remote() -> TestRemote {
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
fn http_remote() -> Option<TestRemote> {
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
fn https_remote() -> Option<TestRemote> {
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
fn s3_remote() -> Option<TestRemote> {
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
fn fresh_prefix() -> String {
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
fn member(remote: &TestRemote, extra: &str) -> TestProject {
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

#[test]
fn a_team_shares_pendulum_quick_through_a_dir_remote() {
    team_shares_pendulum_quick(&dir_remote());
}

#[test]
fn a_team_shares_pendulum_quick_through_nginx() {
    if let Some(r) = http_remote() {
        team_shares_pendulum_quick(&r);
    }
}

#[test]
fn a_team_shares_pendulum_quick_through_s3() {
    if let Some(r) = s3_remote() {
        team_shares_pendulum_quick(&r);
    }
}

fn team_shares_pendulum_quick(remote: &TestRemote) {
    let a = member(remote, "");
    a.pipeline("pendulum-quick", &pendulum_quick());
    let first = a
        .run("pendulum-quick", &["--jobs", "2", "--push"])
        .success();
    assert_eq!(first.ran().len(), 37);
    // B: a fresh clone with an empty local cache computes nothing.
    let b = member(remote, "");
    b.pipeline("pendulum-quick", &pendulum_quick());
    let pulled = b.run("pendulum-quick", &["--jobs", "2"]).success();
    assert!(pulled.ran().is_empty(), "B computed {:?}", pulled.ran());
    assert_eq!(pulled.summary()["counts"]["cached"], 37);
    let report = |p: &TestProject| files_under(&p.path().join("reports/pendulum-quick"));
    assert_eq!(report(&a), report(&b), "B's reports differ from A's");
    // B changes one α: only what depends on it runs, and B pushes it.
    let edited = pendulum_quick().replace("&alphas [0, 0.5]", "&alphas [0, 0.2]");
    assert_ne!(edited, pendulum_quick());
    b.pipeline("pendulum-quick", &edited);
    let changed = b
        .run("pendulum-quick", &["--jobs", "2", "--push"])
        .success();
    let ran = changed.ran();
    assert!(!ran.is_empty());
    assert!(
        ran.iter().all(|n| n.contains("alpha=0.2") || n == "report"),
        "{ran:?}"
    );
    // A pulls them and then computes nothing either.
    a.pipeline("pendulum-quick", &edited);
    let pull = a
        .pipe(&["cache", "pull", "pipelines/pendulum-quick.yaml"])
        .success();
    assert!(
        pull.stdout.contains(&format!("{} pulled", ran.len())),
        "{}",
        pull.stdout
    );
    assert!(a.run("pendulum-quick", &[]).success().ran().is_empty());
    let status = a
        .pipe(&["cache", "status", "pipelines/pendulum-quick.yaml"])
        .success();
    assert!(status.stderr.contains("37 local"), "{}", status.stderr);
}

const TWO: &str = "version: 1\nstages:\n  a:\n    kind: command\n    params: { argv: SHA, outputs: [x] }\n  b:\n    kind: command\n    inputs: { x: a }\n    params: { argv: SHB, outputs: [x] }\n";

fn two() -> String {
    TWO.replace("SHA", &sh("echo honest > {out}/x"))
        .replace("SHB", &sh("cat {inputs.x}/x > {out}/x"))
}

/// `a`'s record on the remote, parsed, and its path.
fn record_of_a(p: &TestProject, remote: &Path) -> (PathBuf, Value) {
    let path = remote.join("ac").join(fingerprint_of(p, "two", "a"));
    let v = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    (path, v)
}

/// The file `x` of `instance`'s cached result in `two`.
fn output_of(p: &TestProject, instance: &str) -> String {
    String::from_utf8(x_of(p, "two", instance)).unwrap()
}

/// The bytes of file `x` of `instance`'s cached result in pipeline `name`, through
/// `pipe show`'s outputs folder.
fn x_of(p: &TestProject, name: &str, instance: &str) -> Vec<u8> {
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

#[test]
fn a_poisoned_dir_remote_is_caught_every_time_and_nothing_wrong_enters_the_cache() {
    poisoned(dir_remote);
}

#[test]
fn a_poisoned_http_remote_is_caught_every_time_and_nothing_wrong_enters_the_cache() {
    if http_remote().is_some() {
        poisoned(|| http_remote().unwrap());
    }
}

#[test]
fn a_poisoned_s3_remote_is_caught_every_time_and_nothing_wrong_enters_the_cache() {
    if s3_remote().is_some() {
        poisoned(|| s3_remote().unwrap());
    }
}

fn poisoned(fresh: fn() -> TestRemote) {
    type Poison = fn(&Path, &Path, &Value);
    let poisons: [(&str, Poison); 4] = [
        ("a blob's bytes altered", |remote, _, rec| {
            let manifest: Value = serde_json::from_slice(
                &std::fs::read(remote.join("cas").join(rec["outputs"].as_str().unwrap())).unwrap(),
            )
            .unwrap();
            let blob = remote
                .join("cas")
                .join(manifest["files"]["x"]["digest"].as_str().unwrap());
            writable(&blob);
            // Of another size, so that an honest push replaces it (one of the same size is
            // caught by every pull, but a push takes it as there).
            std::fs::write(&blob, "evil, and longer\n").unwrap();
        }),
        ("a blob deleted", |remote, _, rec| {
            std::fs::remove_file(remote.join("cas").join(rec["log"].as_str().unwrap())).unwrap();
        }),
        ("a record pointing at a missing blob", |_, path, rec| {
            let mut rec = rec.clone();
            rec["outputs"] = Value::String("ab".repeat(32));
            writable(path);
            std::fs::write(path, serde_json::to_vec(&rec).unwrap()).unwrap();
        }),
        ("a garbage record", |_, path, _| {
            writable(path);
            std::fs::write(path, b"{\"schema\": 1, \"garbage\": tru").unwrap();
        }),
    ];
    for (what, poison) in poisons {
        let r = fresh();
        let remote = r.root.clone();
        let a = member(&r, "");
        a.pipeline("two", &two());
        a.run("two", &["--push"]).success();
        let (path, rec) = record_of_a(&a, &remote);
        poison(&remote, &path, &rec);
        // A run recomputes `a` locally, warning about the remote's copy.
        let b = member(&r, "");
        b.pipeline("two", &two());
        let run = b.run("two", &[]).success();
        assert!(
            run.ran().contains(&"a".to_string()),
            "{what}: {:?}",
            run.ran()
        );
        assert!(run.stderr.contains("rejected"), "{what}: {}", run.stderr);
        assert_eq!(b.pipe(&["cache", "verify"]).code, 0, "{what}");
        assert_eq!(
            output_of(&b, "b"),
            "honest\n",
            "{what}: a wrong result was served"
        );
        // A pull fails, naming the remote and the object; nothing of it is kept.
        let c = member(&r, "");
        c.pipeline("two", &two());
        let pull = c.pipe(&["cache", "pull", "pipelines/two.yaml"]);
        assert_eq!(pull.code, 6, "{what}: {}{}", pull.stdout, pull.stderr);
        assert!(
            pull.stderr.contains("rejected") && pull.stderr.contains("team"),
            "{what}: {}",
            pull.stderr
        );
        assert!(
            c.cache_entries("ac").is_empty(),
            "{what}: a record entered the cache"
        );
        // An honest member's push repairs the remote (a blob of the wrong size or missing is
        // uploaded again, the record rewritten): a fresh member then computes nothing.
        a.pipe(&["cache", "push", "pipelines/two.yaml"]).success();
        let d = member(&r, "");
        d.pipeline("two", &two());
        let healed = d.run("two", &[]).success();
        assert!(healed.ran().is_empty(), "{what}: {:?}", healed.ran());
        assert!(
            !healed.stderr.contains("rejected"),
            "{what}: {}",
            healed.stderr
        );
    }
}

#[test]
fn unusable_remotes_say_so_and_offline_touches_none() {
    let base = dir_remote();
    let remote = base.root.clone();
    let gone = TestRemote {
        toml: format!(
            "kind = \"dir\"\npath = \"{}\"\n",
            remote.join("not-there").display()
        ),
        ..dir_remote()
    };
    let p = member(&gone, "");
    p.pipeline("two", &two());
    // Unreachable: one warning, computed locally.
    let r = p.run("two", &[]).success();
    assert_eq!(r.ran().len(), 2);
    assert_eq!(
        r.stderr.matches("cannot be reached").count(),
        1,
        "{}",
        r.stderr
    );
    // --offline: not a word about it.
    let q = member(&gone, "");
    q.pipeline("two", &two());
    let off = q.run("two", &["--offline"]).success();
    assert!(!off.stderr.contains("remote"), "{}", off.stderr);
    // --require-remote: the instances fail instead (exit 4).
    let s = member(&gone, "");
    s.pipeline("two", &two());
    let req = s.run("two", &["--require-remote"]);
    assert_eq!(req.code, 4, "{}", req.stderr);
    assert!(req.stderr.contains("cannot be reached"), "{}", req.stderr);
    // Pushing to it: exit 6.
    let push = p.pipe(&["cache", "push", "pipelines/two.yaml"]);
    assert_eq!(push.code, 6, "{}", push.stderr);
    assert!(push.stderr.contains("cannot be reached"), "{}", push.stderr);
    // A read-only remote serves pulls and refuses pushes with exit 6.
    let ro = member(&base, "read_only = true\n");
    ro.pipeline("two", &two());
    ro.run("two", &[]).success();
    let refused = ro.pipe(&["cache", "push", "pipelines/two.yaml"]);
    assert_eq!(refused.code, 6, "{}", refused.stderr);
    assert!(refused.stderr.contains("read-only"), "{}", refused.stderr);
    assert!(
        std::fs::read_dir(&remote).unwrap().next().is_none(),
        "a read-only remote was written"
    );
    // A remote the file does not define is a usage error.
    let bad = p.pipe(&[
        "cache",
        "push",
        "pipelines/two.yaml",
        "--remote",
        "elsewhere",
    ]);
    assert_eq!(bad.code, 2, "{}", bad.stderr);
}

/// Every record on `remote` has all its blobs there.
fn consistent(remote: &Path) -> Result<usize, String> {
    let Ok(records) = std::fs::read_dir(remote.join("ac")) else {
        return Ok(0);
    };
    let mut n = 0;
    for e in records {
        let rec: Value = serde_json::from_slice(&std::fs::read(e.unwrap().path()).unwrap())
            .map_err(|e| format!("a partial record: {e}"))?;
        let blob = |d: &str| remote.join("cas").join(d);
        let outputs = rec["outputs"].as_str().unwrap();
        let manifest: Value = serde_json::from_slice(
            &std::fs::read(blob(outputs))
                .map_err(|_| "a record without its manifest".to_string())?,
        )
        .map_err(|e| format!("a partial manifest: {e}"))?;
        for f in manifest["files"].as_object().unwrap().values() {
            if !blob(f["digest"].as_str().unwrap()).is_file() {
                return Err("a record without one of its blobs".into());
            }
        }
        if !blob(rec["log"].as_str().unwrap()).is_file() {
            return Err("a record without its log".into());
        }
        n += 1;
    }
    Ok(n)
}

#[test]
fn concurrent_pushes_and_pulls_on_a_dir_never_see_a_record_without_its_blobs() {
    concurrent(&dir_remote());
}

#[test]
fn concurrent_pushes_and_pulls_on_nginx_never_see_a_record_without_its_blobs() {
    if let Some(r) = http_remote() {
        concurrent(&r);
    }
}

#[test]
fn concurrent_pushes_and_pulls_on_s3_never_see_a_record_without_its_blobs() {
    if let Some(r) = s3_remote() {
        concurrent(&r);
    }
}

/// Two clients push the same eight results at once while a third pulls again and again:
/// every pull takes whole results or none, never a rejected one, and the remote ends whole.
fn concurrent(r: &TestRemote) {
    let big = sh("head -c 1500000 /dev/urandom > {out}/x");
    let file = format!(
        "version: 1\nstages:\n  a:\n    kind: command\n    matrix: {{ vars.i: [1, 2, 3, 4, 5, 6, 7, 8] }}\n    params: {{ argv: {big}, outputs: [x] }}\n"
    );
    let a = member(r, "");
    a.pipeline("wide", &file);
    a.run("wide", &[]).success();
    // B holds the same results (copied cache), as if it had computed them too.
    let b = member(r, "");
    b.pipeline("wide", &file);
    let copy = Command::new("cp")
        .arg("-a")
        .arg(a.path().join("cache"))
        .arg(b.path())
        .status()
        .unwrap();
    assert!(copy.success());
    b.run("wide", &[]).success();
    let c = member(r, "");
    c.pipeline("wide", &file);
    let pushers: Vec<_> = [&a, &b]
        .iter()
        .map(|p| {
            p.command(&["cache", "push", "pipelines/wide.yaml"])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let mut pulls = 0;
    loop {
        let pull = c.pipe(&["cache", "pull", "pipelines/wide.yaml"]);
        assert!(
            !pull.stderr.contains("rejected"),
            "a pull saw a partial result: {}",
            pull.stderr
        );
        pulls += 1;
        if pull.code == 0 && c.cache_entries("ac").len() == 8 || pulls > 200 {
            break;
        }
    }
    for child in pushers {
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert_eq!(consistent(&r.root).unwrap(), 8);
    assert_eq!(c.cache_entries("ac").len(), 8, "after {pulls} pulls");
    assert_eq!(c.pipe(&["cache", "verify"]).code, 0);
}

#[test]
fn killed_pushes_to_a_dir_never_leave_a_record_without_its_blobs() {
    killed_pushes(&dir_remote());
}

#[test]
fn killed_pushes_to_nginx_never_leave_a_record_without_its_blobs() {
    if let Some(r) = http_remote() {
        killed_pushes(&r);
    }
}

#[test]
fn killed_pushes_to_s3_never_leave_a_record_without_its_blobs() {
    if let Some(r) = s3_remote() {
        killed_pushes(&r);
    }
}

#[test]
fn results_above_the_part_size_go_to_s3_in_parts_and_come_back_whole() {
    let Some(r) = s3_remote() else { return };
    let a = member(&r, "");
    let big = sh("head -c 12000000 /dev/urandom > {out}/x");
    let file = format!(
        "version: 1\nstages:\n  a:\n    kind: command\n    params: {{ argv: {big}, outputs: [x] }}\n"
    );
    a.pipeline("big", &file);
    a.run("big", &["--push"]).success();
    let push = a.pipe(&["cache", "push", "pipelines/big.yaml"]).success();
    assert!(push.stdout.contains("pushed 1 result"), "{}", push.stdout);
    // The 12 MB blob (three parts of 5 MiB or less) is whole on the server.
    let sizes: Vec<u64> = std::fs::read_dir(r.root.join("cas"))
        .unwrap()
        .map(|e| e.unwrap().metadata().unwrap().len())
        .collect();
    assert!(sizes.contains(&12_000_000), "{sizes:?}");
    let b = member(&r, "");
    b.pipeline("big", &file);
    assert!(b.run("big", &[]).success().ran().is_empty());
    assert!(
        x_of(&a, "big", "a") == x_of(&b, "big", "a"),
        "the pulled bytes differ"
    );
}

fn killed_pushes(r: &TestRemote) {
    let remote = r.root.clone();
    let is_dir = r.env.is_empty();
    let p = member(r, "");
    let big = sh("head -c 3000000 /dev/urandom > {out}/x");
    p.pipeline(
        "wide",
        &format!(
            "version: 1\nstages:\n  a:\n    kind: command\n    matrix: {{ vars.i: [1, 2, 3, 4, 5, 6, 7, 8] }}\n    params: {{ argv: {big}, outputs: [x] }}\n"
        ),
    );
    p.run("wide", &[]).success();
    // Each push goes to a fresh prefix of the remote: deleting one while the server may still
    // be finishing a killed client's last request would race with that request, not test
    // the push.
    let leaf = remote.file_name().unwrap().to_string_lossy().into_owned();
    let use_prefix = |sub: &str| {
        let toml = r
            .toml
            .replace(&format!("{leaf}\"\n"), &format!("{leaf}/{sub}\"\n"));
        std::fs::write(
            p.path().join("pipe.toml"),
            format!("[cache]\nremote = \"team\"\n\n[remotes.team]\n{toml}"),
        )
        .unwrap();
        let root = remote.join(sub);
        if is_dir {
            std::fs::create_dir_all(&root).unwrap();
        }
        root
    };
    let mut complete = 0;
    for k in 0..24u64 {
        let remote = use_prefix(&format!("k{k}"));
        let mut child = p
            .command(&["cache", "push", "pipelines/wide.yaml"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(2 + (k * 7) % 60));
        let _ = child.kill();
        let status = child.wait().unwrap();
        let n = consistent(&remote).unwrap_or_else(|e| panic!("kill {k}: {e}"));
        if status.success() {
            assert_eq!(n, 8);
            complete += 1;
        }
    }
    assert!(
        complete < 24,
        "no push was ever interrupted: the test proves nothing"
    );
    // After the kills, a full push completes the remote.
    let remote = use_prefix("k23");
    let done: Ran = finish(
        p.command(&["cache", "push", "pipelines/wide.yaml"])
            .output()
            .unwrap(),
    )
    .success();
    assert!(done.stdout.contains("pushed 8 results"), "{}", done.stdout);
    assert_eq!(consistent(&remote).unwrap(), 8);
}

#[test]
fn nginx_with_wrong_credentials_or_none_or_no_server_says_which() {
    if http_remote().is_some() {
        credentials(
            || http_remote().unwrap(),
            &[
                ("PIPE_REMOTE_TEAM_USER", "pipe"),
                ("PIPE_REMOTE_TEAM_PASSWORD", "wrong"),
            ],
            "401",
        );
    }
}

#[test]
fn s3_with_wrong_credentials_or_none_or_no_server_says_which() {
    if s3_remote().is_some() {
        credentials(
            || s3_remote().unwrap(),
            &[
                ("AWS_ACCESS_KEY_ID", "pipeak"),
                ("AWS_SECRET_ACCESS_KEY", "wrong"),
            ],
            "403",
        );
    }
}

/// `toml` with its server moved to port 9 of 127.0.0.1, where nothing listens.
fn on_port_9(toml: &str) -> String {
    let at = toml.find("127.0.0.1:").unwrap() + "127.0.0.1:".len();
    let digits = toml[at..].bytes().take_while(u8::is_ascii_digit).count();
    format!("{}9{}", &toml[..at], &toml[at + digits..])
}

/// `wrong` credentials are refused with `status`; none can read (nginx) or not (S3) but
/// never write; the right ones push; a server that is down warns once.
fn credentials(fresh: fn() -> TestRemote, wrong: &[(&str, &str)], status: &str) {
    let r = fresh();
    let wrong = TestRemote {
        env: wrong
            .iter()
            .map(|(k, v)| ((*k).to_string(), (*v).to_string()))
            .collect(),
        ..fresh()
    };
    let p = member(&wrong, "");
    p.pipeline("two", &two());
    let run = p.run("two", &[]).success();
    assert_eq!(run.ran().len(), 2);
    let push = p.pipe(&["cache", "push", "pipelines/two.yaml"]);
    assert_eq!(push.code, 6, "{}", push.stderr);
    assert!(
        push.stderr.contains("refused access") && push.stderr.contains(status),
        "{}",
        push.stderr
    );
    assert!(
        !push.stderr.contains("wrong"),
        "a password was printed: {}",
        push.stderr
    );
    // No credentials: reads work (anonymous), writes are refused.
    let anonymous = TestRemote {
        env: Vec::new(),
        ..fresh()
    };
    let q = member(&anonymous, "");
    q.pipeline("two", &two());
    q.run("two", &[]).success();
    assert_eq!(q.pipe(&["cache", "push", "pipelines/two.yaml"]).code, 6);
    // The right ones: pushed, and a fresh member pulls instead of computing.
    let good = member(&r, "");
    good.pipeline("two", &two());
    good.run("two", &["--push"]).success();
    let other = member(&r, "");
    other.pipeline("two", &two());
    assert!(other.run("two", &[]).success().ran().is_empty());
    // No server on the port: one warning, computed locally; push exits 6.
    let down = TestRemote {
        toml: on_port_9(&r.toml),
        ..fresh()
    };
    let d = member(&down, "");
    d.pipeline("two", &two());
    let run = d.run("two", &[]).success();
    assert_eq!(
        run.stderr.matches("cannot be reached").count(),
        1,
        "{}",
        run.stderr
    );
    assert_eq!(d.pipe(&["cache", "push", "pipelines/two.yaml"]).code, 6);
    let off = d.run("two", &["--offline"]).success();
    assert!(!off.stderr.contains("reached"), "{}", off.stderr);
}

#[test]
fn gc_on_a_dir_remote_removes_only_what_no_record_names() {
    remote_gc(&dir_remote());
}

#[test]
fn gc_on_nginx_removes_only_what_no_record_names() {
    if let Some(r) = http_remote() {
        remote_gc(&r);
    }
}

#[test]
fn gc_on_s3_removes_only_what_no_record_names() {
    if let Some(r) = s3_remote() {
        remote_gc(&r);
    }
}

/// A remote where `a`'s record was lost (its blobs unreferenced, as a killed push leaves
/// them) and a garbage record sits: gc keeps young blobs, then removes exactly those blobs
/// and that record, and what is left is consistent and still serves `b`.
fn remote_gc(r: &TestRemote) {
    let remote = r.root.clone();
    let a = member(r, "");
    a.pipeline("two", &two());
    a.run("two", &["--push"]).success();
    let (record, rec) = record_of_a(&a, &remote);
    // `a` and `b` write the same file, so they share their manifest: `a`'s log is its own.
    let log = remote.join("cas").join(rec["log"].as_str().unwrap());
    writable(&record);
    std::fs::remove_file(&record).unwrap();
    let garbage = remote.join("ac").join("cd".repeat(32));
    std::fs::write(&garbage, b"not a record").unwrap();
    let gc = |extra: &[&str]| {
        let mut args = vec!["cache", "gc", "--remote"];
        args.extend_from_slice(extra);
        a.pipe(&args)
    };
    // A dry run removes nothing.
    let dry = gc(&["--min-age", "0s", "--dry-run"]).success();
    assert!(
        dry.stdout.contains("would remove record") && dry.stdout.contains("not JSON"),
        "{}",
        dry.stdout
    );
    assert!(
        log.is_file() && garbage.is_file(),
        "a dry run removed something"
    );
    // The broken record goes at once; young blobs stay (a push in flight may have just
    // written them), old ones go.
    let young = gc(&[]).success();
    assert!(!garbage.exists(), "{}", young.stdout);
    assert!(
        log.is_file()
            && young
                .stdout
                .contains("unreferenced blobs younger than 24h kept"),
        "{}",
        young.stdout
    );
    let done = gc(&["--min-age", "0s"]).success();
    assert!(!log.exists(), "{}", done.stdout);
    assert_eq!(consistent(&remote).unwrap(), 1);
    // `b` is still served: a fresh member recomputes only `a`, whose record is gone.
    let b = member(r, "");
    b.pipeline("two", &two());
    assert_eq!(b.run("two", &[]).success().ran(), vec!["a".to_string()]);
    // A second gc finds nothing more; a read-only remote refuses one (exit 6).
    let again = gc(&["--min-age", "0s"]).success();
    assert!(
        again
            .stdout
            .contains("removed 0 broken records, 0 unreferenced blobs"),
        "{}",
        again.stdout
    );
    let ro = member(r, "read_only = true\n");
    assert_eq!(ro.pipe(&["cache", "gc", "--remote"]).code, 6);
    assert_eq!(
        ro.pipe(&["cache", "gc", "--remote", "--min-age", "soon"])
            .code,
        2
    );
}

#[test]
fn a_users_own_file_adds_a_remote_and_overrides_the_projects_choice() {
    let team = dir_remote();
    let mine = dir_remote();
    let user = tempfile::tempdir().unwrap();
    let file = user.path().join("pipe.toml");
    std::fs::write(
        &file,
        format!(
            "[cache]\nremote = \"mine\"\npush = true\n\n[remotes.mine]\n{}",
            mine.toml
        ),
    )
    .unwrap();
    let p =
        member(&team, "").with_env(&[("PIPE_USER_CONFIG".to_string(), file.display().to_string())]);
    p.pipeline("two", &two());
    // The user's file picks its own remote and pushes by default.
    p.run("two", &[]).success();
    assert_eq!(consistent(&mine.root).unwrap(), 2);
    assert_eq!(consistent(&team.root).unwrap(), 0);
    // The project's remotes are still there by name; PIPE_REMOTE wins over both files.
    let push = p.pipe(&["cache", "push", "pipelines/two.yaml", "--remote", "team"]);
    assert_eq!(push.code, 0, "{}", push.stderr);
    assert_eq!(consistent(&team.root).unwrap(), 2);
    let unknown = p.pipe(&["cache", "status", "pipelines/two.yaml", "--remote", "nope"]);
    assert_eq!(unknown.code, 2);
    assert!(
        unknown.stderr.contains("defined: mine, team"),
        "{}",
        unknown.stderr
    );
}

#[test]
fn https_with_the_servers_ca_shares_results_and_without_it_says_why() {
    let Some(r) = https_remote() else { return };
    assert!(r.toml.contains("https://"), "{}", r.toml);
    let a = member(&r, "");
    a.pipeline("two", &two());
    a.run("two", &["--push"]).success();
    assert_eq!(consistent(&r.root).unwrap(), 2);
    let b = member(&r, "");
    b.pipeline("two", &two());
    assert!(b.run("two", &[]).success().ran().is_empty());
    // Without the CA (the system's bundle does not have it): one warning naming TLS and the
    // certificate, the run computes locally, a push exits 6.
    let untrusting = TestRemote {
        env: r
            .env
            .iter()
            .filter(|(k, _)| k != "PIPE_CA_BUNDLE")
            .cloned()
            .collect(),
        ..https_remote().unwrap()
    };
    let c = member(&untrusting, "");
    c.pipeline("two", &two());
    let run = c.run("two", &[]).success();
    assert_eq!(run.ran().len(), 2);
    assert_eq!(run.stderr.matches("TLS").count(), 1, "{}", run.stderr);
    assert!(run.stderr.contains("certificate"), "{}", run.stderr);
    let push = c.pipe(&["cache", "push", "pipelines/two.yaml"]);
    assert_eq!(push.code, 6, "{}", push.stderr);
}
