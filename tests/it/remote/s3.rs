//! An S3 server that checks signatures as the remote.

use super::scenarios::*;
use super::trust::signed;
use super::*;

#[test]
fn a_team_shares_pendulum_quick_through_s3() {
    if let Some(r) = s3_remote() {
        team_shares_pendulum_quick(&r);
    }
}

#[test]
fn a_poisoned_s3_remote_is_caught_every_time_and_nothing_wrong_enters_the_cache() {
    if s3_remote().is_some() {
        poisoned(|| s3_remote().unwrap());
    }
}

#[test]
fn concurrent_pushes_and_pulls_on_s3_never_see_a_record_without_its_blobs() {
    if let Some(r) = s3_remote() {
        concurrent(&r);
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

#[test]
fn gc_on_s3_removes_only_what_no_record_names() {
    if let Some(r) = s3_remote() {
        remote_gc(&r);
    }
}

#[test]
fn s3_requiring_signatures_serves_only_records_its_trusted_key_signed() {
    if s3_remote().is_some() {
        signed(|| s3_remote().unwrap());
    }
}
