//! Signed records, put through every kind of remote: members trust only CI's key, so an
//! unsigned record, one a stranger signed and one whose outputs were swapped to another valid
//! result after signing are each refused with a warning naming the remote and the record,
//! and computed honestly; CI's records are served.

use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};

use super::*;
use crate::support::{TestProject, sh, writable};

/// Two independent results with different bytes.
fn pair() -> String {
    format!(
        "version: 1\nstages:\n  a:\n    kind: command\n    params: {{ argv: {}, outputs: [x] }}\n  c:\n    kind: command\n    params: {{ argv: {}, outputs: [x] }}\n",
        sh("echo honest a > {out}/x"),
        sh("echo other c > {out}/x")
    )
}

/// A key pair from `pipe cache keygen`: the signing key's file and the public key.
fn keygen(p: &TestProject, file: &Path) -> String {
    let made = p
        .pipe(&["cache", "keygen", file.to_str().unwrap()])
        .success();
    let secret = std::fs::read_to_string(file).unwrap();
    assert!(secret.starts_with("ed25519-secret:"), "{secret}");
    let mode = std::fs::metadata(file).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600, "the signing key is readable by others");
    let printed = format!("{}{}", made.stdout, made.stderr);
    assert!(
        !printed.contains(secret.trim().trim_start_matches("ed25519-secret:")),
        "keygen printed the signing key"
    );
    made.stdout.trim().to_string()
}

pub(super) fn signed(fresh: fn() -> TestRemote) {
    let r = fresh();
    let keys = tempfile::tempdir().unwrap();
    let (ci_key, stranger_key) = (keys.path().join("ci"), keys.path().join("stranger"));
    let plain = member(&r, "");
    plain.pipeline("pair", &pair());
    let ci_public = keygen(&plain, &ci_key);
    keygen(&plain, &stranger_key);
    // An existing key file is never overwritten.
    let before = std::fs::read(&ci_key).unwrap();
    let again = plain.pipe(&["cache", "keygen", ci_key.to_str().unwrap()]);
    assert_eq!(again.code, 2, "{}", again.stderr);
    assert_eq!(std::fs::read(&ci_key).unwrap(), before);

    let trust = format!("trust = [\"{ci_public}\"]\n");
    let signing = |extra: &str, key: &PathBuf| {
        let var = (
            "PIPE_REMOTE_TEAM_SIGNING_KEY_FILE".to_string(),
            key.display().to_string(),
        );
        let p = member(&r, extra).with_env(&[var]);
        p.pipeline("pair", &pair());
        p
    };
    let careful = || {
        let p = member(&r, &trust);
        p.pipeline("pair", &pair());
        p
    };
    let refused_each = |p: &TestProject, why: &str| {
        let run = p.run("pair", &[]).success();
        assert_eq!(run.ran().len(), 2, "{why}: {:?}\n{}", run.ran(), run.stderr);
        for instance in ["a", "c"] {
            let fp = crate::support::fingerprint_of(p, "pair", instance);
            let warned: Vec<&str> = run.stderr.lines().filter(|l| l.contains(&fp)).collect();
            assert_eq!(warned.len(), 1, "{why}: {}", run.stderr);
            assert!(
                warned[0].contains(why) && warned[0].contains("team"),
                "{why}: {}",
                warned[0]
            );
        }
        assert_eq!(x_of(p, "pair", "a"), b"honest a\n");
        assert_eq!(x_of(p, "pair", "c"), b"other c\n");
    };

    // Unsigned records (pushed by a member whose entry has no `trust`, without a key).
    plain.run("pair", &["--push"]).success();
    refused_each(&careful(), "unsigned");
    // A trusting member without a key, or with a key it does not trust, cannot push.
    let keyless = careful();
    keyless.run("pair", &[]).success();
    let push = keyless.pipe(&["cache", "push", "pipelines/pair.yaml"]);
    assert_eq!(push.code, 6, "{}", push.stderr);
    assert!(push.stderr.contains("no signing key"), "{}", push.stderr);
    let odd = signing(&trust, &stranger_key);
    odd.run("pair", &[]).success();
    let push = odd.pipe(&["cache", "push", "pipelines/pair.yaml"]);
    assert_eq!(push.code, 6, "{}", push.stderr);
    assert!(push.stderr.contains("does not trust"), "{}", push.stderr);
    // Records re-signed by a stranger who can write the remote (it pulls them, unchecked,
    // and pushes them again under its key).
    let stranger = signing("", &stranger_key);
    stranger.run("pair", &[]).success();
    stranger
        .pipe(&["cache", "push", "pipelines/pair.yaml"])
        .success();
    refused_each(&careful(), "not trusted");

    // CI's signed records are served to every trusting member.
    let ci = signing(&trust, &ci_key);
    ci.run("pair", &[]).success();
    ci.pipe(&["cache", "push", "pipelines/pair.yaml"]).success();
    let served = careful().run("pair", &[]).success();
    assert!(
        served.ran().is_empty(),
        "{:?}\n{}",
        served.ran(),
        served.stderr
    );
    assert!(!served.stderr.contains("rejected"), "{}", served.stderr);

    // `c`'s record rewritten after signing to name `a`'s outputs, log and inlined parts: all
    // valid, content-addressed blobs of another result.
    let (c_path, c_rec) = record_of(&ci, "pair", "c", &r.root);
    let (_, a_rec) = record_of(&ci, "pair", "a", &r.root);
    let mut swapped = c_rec.clone();
    for field in ["outputs", "log", "inline"] {
        swapped[field] = a_rec[field].clone();
    }
    writable(&c_path);
    std::fs::write(&c_path, serde_json::to_vec(&swapped).unwrap()).unwrap();
    // Without `trust`, a remote's record passes the checks a local one does: the wrong bytes
    // are served (what `trust` is for).
    let naive = member(&r, "");
    naive.pipeline("pair", &pair());
    assert!(naive.run("pair", &[]).success().ran().is_empty());
    assert_eq!(x_of(&naive, "pair", "c"), b"honest a\n");
    // With it, the swap is refused and `c` computed honestly.
    let p = careful();
    let run = p.run("pair", &[]).success();
    assert_eq!(run.ran(), vec!["c".to_string()], "{}", run.stderr);
    let warned: Vec<&str> = run
        .stderr
        .lines()
        .filter(|l| l.contains("does not match"))
        .collect();
    assert_eq!(warned.len(), 1, "{}", run.stderr);
    assert!(
        warned[0].contains("team") && warned[0].contains("ac/"),
        "{}",
        warned[0]
    );
    assert_eq!(x_of(&p, "pair", "c"), b"other c\n");
}
