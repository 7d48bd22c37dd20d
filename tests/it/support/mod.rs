//! `TestProject`: a temporary project folder with pipelines, run through the real binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

pub(crate) mod browser;
pub(crate) mod toy;

/// A temporary project: `pipelines/`, `cache/`, `reports/`.
pub(crate) struct TestProject {
    dir: tempfile::TempDir,
    /// Variables every `pipe` of the project runs with (credentials of a remote).
    env: Vec<(String, String)>,
}

/// What one `pipe` invocation did.
pub(crate) struct Ran {
    pub(crate) code: i32,
    pub(crate) stdout: String,
    pub(crate) stderr: String,
}

impl Ran {
    /// The JSON run summary (`--json`).
    pub(crate) fn summary(&self) -> Value {
        serde_json::from_str(&self.stdout)
            .unwrap_or_else(|e| panic!("no JSON summary ({e}):\n{}\n{}", self.stdout, self.stderr))
    }

    /// Names of instances with `status`, sorted.
    pub(crate) fn with_status(&self, status: &str) -> Vec<String> {
        let mut names: Vec<String> = self.summary()["instances"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|i| i["status"] == status)
            .map(|i| i["name"].as_str().unwrap().to_string())
            .collect();
        names.sort();
        names
    }

    pub(crate) fn ran(&self) -> Vec<String> {
        self.with_status("ran")
    }

    pub(crate) fn success(self) -> Self {
        assert_eq!(
            self.code, 0,
            "pipe failed:\n{}\n{}",
            self.stdout, self.stderr
        );
        self
    }
}

impl TestProject {
    pub(crate) fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("pipelines")).unwrap();
        std::fs::create_dir_all(dir.path().join("cache")).unwrap();
        TestProject {
            dir,
            env: Vec::new(),
        }
    }

    pub(crate) fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Writes `pipelines/<name>.yaml`.
    pub(crate) fn pipeline(&self, name: &str, text: &str) -> &Self {
        std::fs::write(self.pipeline_path(name), text).unwrap();
        self
    }

    pub(crate) fn pipeline_path(&self, name: &str) -> PathBuf {
        self.path().join("pipelines").join(format!("{name}.yaml"))
    }

    pub(crate) fn command(&self, args: &[&str]) -> Command {
        self.command_under(&[], args)
    }

    /// [`command`](Self::command) run through `wrapper` (`prlimit --data=…`, say): the
    /// wrapper's argv, then `pipe` and `args`.
    pub(crate) fn command_under(&self, wrapper: &[&str], args: &[&str]) -> Command {
        let mut c = match wrapper.split_first() {
            Some((program, rest)) => {
                let mut c = Command::new(program);
                c.args(rest).arg(pipe_bin());
                c
            }
            None => Command::new(pipe_bin()),
        };
        c.args(args)
            .current_dir(self.path())
            .env_remove("PIPE_CACHE")
            // Hermetic S3 credentials: only what a test passes.
            .env_remove("AWS_ACCESS_KEY_ID")
            .env_remove("AWS_SECRET_ACCESS_KEY")
            .env_remove("AWS_SESSION_TOKEN")
            .env_remove("AWS_PROFILE")
            .env("AWS_SHARED_CREDENTIALS_FILE", "/nonexistent")
            .env("AWS_CONFIG_FILE", "/nonexistent")
            .env("PIPE_USER_CONFIG", "/nonexistent")
            .env_remove("PIPE_CA_BUNDLE")
            .env_remove("SSL_CERT_FILE")
            .envs(self.env.iter().map(|(k, v)| (k, v)));
        c
    }

    /// The same project, whose commands run with `env` set.
    pub(crate) fn with_env(mut self, env: &[(String, String)]) -> Self {
        self.env.extend_from_slice(env);
        self
    }

    pub(crate) fn pipe(&self, args: &[&str]) -> Ran {
        finish(self.command(args).output().unwrap())
    }

    /// `pipe run pipelines/<name>.yaml --json` plus `extra`.
    pub(crate) fn run(&self, name: &str, extra: &[&str]) -> Ran {
        let file = format!("pipelines/{name}.yaml");
        let mut args = vec!["run", file.as_str(), "--json"];
        args.extend_from_slice(extra);
        self.pipe(&args)
    }

    /// Files under `cache/v1/<sub>`.
    pub(crate) fn cache_entries(&self, sub: &str) -> Vec<PathBuf> {
        let dir = self.path().join("cache/v1").join(sub);
        let Ok(rd) = std::fs::read_dir(dir) else {
            return Vec::new();
        };
        let mut v: Vec<PathBuf> = rd.map(|e| e.unwrap().path()).collect();
        v.sort();
        v
    }
}

/// The `pipe` binary under test: this build's, or `PIPE_TEST_BIN` (to show that a test
/// fails against an older build).
pub(crate) fn pipe_bin() -> PathBuf {
    std::env::var_os("PIPE_TEST_BIN")
        .map_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_pipe")), PathBuf::from)
}

pub(crate) fn finish(out: Output) -> Ran {
    Ran {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// A `command` stage writing `text` (a shell expression) into `{out}/<file>`.
pub(crate) fn sh(script: &str) -> String {
    format!("[sh, -c, {}]", serde_json::to_string(script).unwrap())
}

/// Runs `cmd` to completion, failing the test if it takes longer than `secs` (a hang).
pub(crate) fn within(mut cmd: std::process::Command, secs: u64) -> Ran {
    use std::process::Stdio;
    use std::time::{Duration, Instant};
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "hung for {secs}s:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    finish(child.wait_with_output().unwrap())
}

/// Makes a FIFO at `path`.
pub(crate) fn mkfifo(path: &Path) {
    let ok = Command::new("mkfifo").arg(path).status().unwrap().success();
    assert!(ok, "mkfifo {}", path.display());
}

/// Every file under `root`, as (relative path, bytes), sorted.
pub(crate) fn files_under(root: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                stack.push(e.path());
            } else {
                let rel = e.path().strip_prefix(root).unwrap().display().to_string();
                out.push((rel, std::fs::read(e.path()).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// Makes a read-only cache file writable, for the tests that corrupt or poison the cache.
pub(crate) fn writable(path: &Path) {
    let mut perms = std::fs::metadata(path).unwrap().permissions();
    #[expect(
        clippy::permissions_set_readonly_false,
        reason = "the test corrupts the cache"
    )]
    perms.set_readonly(false);
    std::fs::set_permissions(path, perms).unwrap();
}

/// A `pipe.toml` whose remote `team` (the default) is the folder `path`.
pub(crate) fn dir_remote_toml(path: &Path) -> String {
    format!(
        "[cache]\nremote = \"team\"\n\n[remotes.team]\nkind = \"dir\"\npath = \"{}\"\n",
        path.display()
    )
}

/// `pipelines/pendulum-quick.yaml` as committed.
pub(crate) fn pendulum_quick() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/pipelines/pendulum-quick.yaml"
    ))
    .unwrap()
}

/// The fingerprint `pipe show` prints for `instance` of `pipelines/<name>.yaml`.
/// The read-only folder of an instance's outputs, as `pipe show` names it.
pub(crate) fn outputs_of(p: &TestProject, name: &str, instance: &str) -> PathBuf {
    let file = format!("pipelines/{name}.yaml");
    let show = p.pipe(&["show", &file, instance]).success();
    show.stdout
        .lines()
        .find_map(|l| l.strip_prefix("outputs "))
        .and_then(|l| {
            l.split_once('(')
                .map(|(_, d)| d.trim_end_matches(')').into())
        })
        .unwrap_or_else(|| panic!("`{instance}` has no outputs:\n{}", show.stdout))
}

pub(crate) fn fingerprint_of(p: &TestProject, name: &str, instance: &str) -> String {
    let file = format!("pipelines/{name}.yaml");
    let show = p.pipe(&["show", &file, instance]).success();
    show.stdout
        .lines()
        .find_map(|l| l.strip_prefix("fingerprint "))
        .unwrap_or_else(|| panic!("`{instance}` has no result:\n{}", show.stdout))
        .trim()
        .to_string()
}
