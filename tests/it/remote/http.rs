//! nginx (WebDAV) as the remote, over HTTP and HTTPS.

use super::scenarios::*;
use super::trust::signed;
use super::*;

#[test]
fn a_team_shares_pendulum_quick_through_nginx() {
    if let Some(r) = http_remote() {
        team_shares_pendulum_quick(&r);
    }
}

#[test]
fn a_poisoned_http_remote_is_caught_every_time_and_nothing_wrong_enters_the_cache() {
    if http_remote().is_some() {
        poisoned(|| http_remote().unwrap());
    }
}

#[test]
fn concurrent_pushes_and_pulls_on_nginx_never_see_a_record_without_its_blobs() {
    if let Some(r) = http_remote() {
        concurrent(&r);
    }
}

#[test]
fn killed_pushes_to_nginx_never_leave_a_record_without_its_blobs() {
    if let Some(r) = http_remote() {
        killed_pushes(&r);
    }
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
fn gc_on_nginx_removes_only_what_no_record_names() {
    if let Some(r) = http_remote() {
        remote_gc(&r);
    }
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

#[test]
fn nginx_requiring_signatures_serves_only_records_its_trusted_key_signed() {
    if http_remote().is_some() {
        signed(|| http_remote().unwrap());
    }
}
