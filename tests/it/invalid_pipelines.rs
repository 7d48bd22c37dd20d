//! One fixture per kind of mistake (tests/fixtures/invalid): each exits with
//! `INVALID_PIPELINE` (3) and a message naming file:line:column, snapshotted.

use std::process::Command;

#[test]
fn each_invalid_fixture_is_rejected_with_a_located_message() {
    let fixtures = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/invalid");
    insta::glob!("../fixtures/invalid", "*.yaml", |path| {
        let name = path.file_name().unwrap().to_str().unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_pipe"))
            .args(["plan", name, "--cache", "/nonexistent/never-created"])
            .current_dir(fixtures)
            .output()
            .unwrap();
        let code = out.status.code().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(code, 3, "{name}: {stderr}");
        assert!(
            stderr.contains(&format!("{name}:")),
            "{name}: message names no file: {stderr}"
        );
        insta::assert_snapshot!(format!("exit code: {code}\n{stderr}"));
    });
}
