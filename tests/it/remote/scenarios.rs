//! What every kind of remote is put through, each a function its backend's tests call.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;

use super::*;
use crate::support::{Ran, TestProject, files_under, finish, pendulum_quick, sh, writable};

pub(super) fn team_shares_pendulum_quick(remote: &TestRemote) {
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
    assert_eq!(pulled.summary()["counts"]["pulled"], 37);
    assert_eq!(pulled.summary()["counts"]["cached"], 0);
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

pub(super) fn poisoned(fresh: fn() -> TestRemote) {
    type Poison = fn(&Path, &Path, &Value);
    let poisons: [(&str, Poison); 8] = [
        ("a blob's bytes altered", |remote, _, rec| {
            let manifest = manifest_of(remote, rec);
            let blob = remote
                .join("cas")
                .join(manifest["files"]["pad"]["digest"].as_str().unwrap());
            writable(&blob);
            // Of another size, so that an honest push replaces it (one of the same size is
            // caught by every pull, but a push takes it as there).
            std::fs::write(&blob, "evil, and longer\n").unwrap();
        }),
        ("a blob deleted", |remote, _, rec| {
            let manifest = manifest_of(remote, rec);
            let pad = manifest["files"]["pad"]["digest"].as_str().unwrap();
            std::fs::remove_file(remote.join("cas").join(pad)).unwrap();
        }),
        ("a record pointing at a missing blob", |_, path, rec| {
            let mut rec = rec.clone();
            rec["outputs"] = Value::String("ab".repeat(32));
            rewrite(path, &rec);
        }),
        ("a garbage record", |_, path, _| {
            writable(path);
            std::fs::write(path, b"{\"schema\": 1, \"garbage\": tru").unwrap();
        }),
        ("an inline blob's bytes altered", |remote, path, rec| {
            let x = manifest_of(remote, rec)["files"]["x"]["digest"].clone();
            let mut rec = rec.clone();
            rec["inline"][x.as_str().unwrap()] = Value::String(base64_of(b"evil!!\n"));
            rewrite(path, &rec);
        }),
        ("an inline log altered", |_, path, rec| {
            let log = rec["log"].as_str().unwrap().to_string();
            let mut rec = rec.clone();
            rec["inline"][log.as_str()] = Value::String(base64_of(b"a forged log\n"));
            rewrite(path, &rec);
        }),
        ("an inline part above the bound", |_, path, rec| {
            let big = vec![b'p'; 70_000];
            let mut rec = rec.clone();
            rec["inline"][blake3::hash(&big).to_hex().as_str()] = Value::String(base64_of(&big));
            rewrite(path, &rec);
        }),
        ("an inline blob the record does not name", |_, path, rec| {
            let other = b"another result's bytes\n";
            let mut rec = rec.clone();
            rec["inline"][blake3::hash(other).to_hex().as_str()] = Value::String(base64_of(other));
            rewrite(path, &rec);
        }),
    ];
    for (what, poison) in poisons {
        let r = fresh();
        let remote = r.root.clone();
        let a = member(&r, "");
        a.pipeline("two", &padded());
        a.run("two", &["--push"]).success();
        let (path, rec) = record_of_a(&a, &remote);
        poison(&remote, &path, &rec);
        // A run recomputes `a` locally, warning about the remote's copy.
        let b = member(&r, "");
        b.pipeline("two", &padded());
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
        c.pipeline("two", &padded());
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
        d.pipeline("two", &padded());
        let healed = d.run("two", &[]).success();
        assert!(healed.ran().is_empty(), "{what}: {:?}", healed.ran());
        assert!(
            !healed.stderr.contains("rejected"),
            "{what}: {}",
            healed.stderr
        );
    }
}

/// Two clients push the same eight results at once while a third pulls again and again:
/// every pull takes whole results or none, never a rejected one, and the remote ends whole.
pub(super) fn concurrent(r: &TestRemote) {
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

pub(super) fn killed_pushes(r: &TestRemote) {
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

/// `wrong` credentials are refused with `status`; none can read (nginx) or not (S3) but
/// never write; the right ones push; a server that is down warns once.
pub(super) fn credentials(fresh: fn() -> TestRemote, wrong: &[(&str, &str)], status: &str) {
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

/// A remote where `a`'s record was lost (its blobs unreferenced, as a killed push leaves
/// them) and a garbage record sits: gc keeps young blobs, then removes exactly those blobs
/// and that record, and what is left is consistent and still serves `b`.
pub(super) fn remote_gc(r: &TestRemote) {
    let remote = r.root.clone();
    let a = member(r, "");
    a.pipeline("two", &padded());
    a.run("two", &["--push"]).success();
    let (record, rec) = record_of_a(&a, &remote);
    // `a`'s `pad` is the one blob of it beside its record (the rest is inlined there).
    let pad = manifest_of(&remote, &rec)["files"]["pad"]["digest"].clone();
    let pad = remote.join("cas").join(pad.as_str().unwrap());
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
        pad.is_file() && garbage.is_file(),
        "a dry run removed something"
    );
    // The broken record goes at once; young blobs stay (a push in flight may have just
    // written them), old ones go.
    let young = gc(&[]).success();
    assert!(!garbage.exists(), "{}", young.stdout);
    assert!(
        pad.is_file()
            && young
                .stdout
                .contains("unreferenced blobs younger than 24h kept"),
        "{}",
        young.stdout
    );
    let done = gc(&["--min-age", "0s"]).success();
    assert!(!pad.exists(), "{}", done.stdout);
    assert_eq!(consistent(&remote).unwrap(), 1);
    // `b` is still served: a fresh member recomputes only `a`, whose record is gone.
    let b = member(r, "");
    b.pipeline("two", &padded());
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

/// `rec` written over the record at `path`.
fn rewrite(path: &Path, rec: &Value) {
    writable(path);
    std::fs::write(path, serde_json::to_vec(rec).unwrap()).unwrap();
}

fn base64_of(bytes: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}
