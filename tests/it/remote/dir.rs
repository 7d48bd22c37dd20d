//! A folder as the remote (a shared filesystem), and what a project's remotes say of themselves.

use super::scenarios::*;
use super::trust::signed;
use super::*;

#[test]
fn a_team_shares_pendulum_quick_through_a_dir_remote() {
    team_shares_pendulum_quick(&dir_remote());
}

#[test]
fn a_poisoned_dir_remote_is_caught_every_time_and_nothing_wrong_enters_the_cache() {
    poisoned(dir_remote);
}

#[test]
fn concurrent_pushes_and_pulls_on_a_dir_never_see_a_record_without_its_blobs() {
    concurrent(&dir_remote());
}

#[test]
fn killed_pushes_to_a_dir_never_leave_a_record_without_its_blobs() {
    killed_pushes(&dir_remote());
}

#[test]
fn gc_on_a_dir_remote_removes_only_what_no_record_names() {
    remote_gc(&dir_remote());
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
fn a_dir_remote_that_requires_signatures_serves_only_records_its_trusted_key_signed() {
    signed(dir_remote);
}
