//! The secrets `pipe` reads from its environment never leave it: every process a stage runs
//! (a `command`, the worker) starts without them ([`scrub`]), and no message shows one
//! ([`redact`]). `pipe`'s own jobs on Slurm nodes are started by `sbatch`, not as stages, and
//! keep what they need to push.
//!
//! The secret variables, for a remote `NAME` (spelt as `PIPE_REMOTE_<NAME>_…` upper-cased,
//! other characters as `_`):
//!
//! | variable | what it holds |
//! |---|---|
//! | `PIPE_REMOTE_<NAME>_SIGNING_KEY`, `…_SIGNING_KEY_FILE` | the key a push signs records with, or its file |
//! | `PIPE_REMOTE_<NAME>_TOKEN` | an `http` remote's bearer token |
//! | `PIPE_REMOTE_<NAME>_PASSWORD` | an `http` remote's basic-auth password |
//! | `AWS_SECRET_ACCESS_KEY`, `AWS_SESSION_TOKEN` | an `s3` remote's credentials |
//!
//! and the `_FILE` form of each.

use std::borrow::Cow;
use std::process::Command;

/// How a signing key is written (`pipe cache keygen`): text that starts so is a secret
/// wherever it appears.
pub const SIGNING_KEY_PREFIX: &str = "ed25519-secret:";

/// What a secret is shown as.
const MASK: &str = "<redacted>";

/// Whether the environment variable `name` holds a secret of `pipe`'s (see the module table).
pub fn is_secret_var(name: &str) -> bool {
    let name = name.strip_suffix("_FILE").unwrap_or(name);
    if matches!(name, "AWS_SECRET_ACCESS_KEY" | "AWS_SESSION_TOKEN") {
        return true;
    }
    name.strip_prefix("PIPE_REMOTE_").is_some_and(|rest| {
        ["_SIGNING_KEY", "_TOKEN", "_PASSWORD"]
            .iter()
            .any(|s| rest.len() > s.len() && rest.ends_with(s))
    })
}

/// Removes every secret variable of this process's environment from `cmd`'s.
pub(crate) fn scrub(cmd: &mut Command) {
    for (name, _) in std::env::vars_os() {
        if name.to_str().is_some_and(is_secret_var) {
            cmd.env_remove(name);
        }
    }
}

/// `text` with every secret masked: a signing key (`ed25519-secret:…`) wherever it appears,
/// and the value of each secret variable of this process's environment.
pub fn redact(text: &str) -> Cow<'_, str> {
    let values: Vec<String> = std::env::vars()
        .filter(|(k, v)| is_secret_var(k) && !k.ends_with("_FILE") && v.trim().len() >= 4)
        .map(|(_, v)| v.trim().to_string())
        .collect();
    redact_with(text, &values)
}

fn redact_with<'a>(text: &'a str, values: &[String]) -> Cow<'a, str> {
    if !text.contains(SIGNING_KEY_PREFIX) && !values.iter().any(|v| text.contains(v.as_str())) {
        return Cow::Borrowed(text);
    }
    let mut masked = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(SIGNING_KEY_PREFIX) {
        masked.push_str(&rest[..at]);
        masked.push_str(SIGNING_KEY_PREFIX);
        masked.push_str(MASK);
        let key = &rest[at + SIGNING_KEY_PREFIX.len()..];
        let len = key
            .find(|c: char| !(c.is_ascii_alphanumeric() || "+/=".contains(c)))
            .unwrap_or(key.len());
        rest = &key[len..];
    }
    masked.push_str(rest);
    // The keys first: a value masked inside one would leave the rest of the key readable.
    for v in values {
        masked = masked.replace(v.as_str(), MASK);
    }
    Cow::Owned(masked)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn secret_variables_are_known_by_name() {
        for v in [
            "PIPE_REMOTE_TEAM_SIGNING_KEY",
            "PIPE_REMOTE_TEAM_SIGNING_KEY_FILE",
            "PIPE_REMOTE_TEAM_A_TOKEN",
            "PIPE_REMOTE_LAB_PASSWORD",
            "PIPE_REMOTE_LAB_PASSWORD_FILE",
            "AWS_SECRET_ACCESS_KEY",
            "AWS_SESSION_TOKEN",
        ] {
            assert!(is_secret_var(v), "{v}");
        }
        for v in [
            "PIPE_REMOTE",
            "PIPE_REMOTE_TEAM_USER",
            "PIPE_REMOTE__TOKEN_X",
            "PIPE_REMOTE_TOKEN",
            "AWS_ACCESS_KEY_ID",
            "AWS_REGION",
            "HOME",
        ] {
            assert!(!is_secret_var(v), "{v}");
        }
    }

    #[test]
    fn keys_and_secret_values_are_masked_wherever_they_appear() {
        let text =
            "line 3: signing_key = \"ed25519-secret:MFECAQEwBQYDK2VwBCIEIA+/==\" and hunter2x";
        let r = redact_with(text, &["hunter2x".to_string()]);
        assert_eq!(
            r,
            "line 3: signing_key = \"ed25519-secret:<redacted>\" and <redacted>"
        );
        assert!(matches!(redact_with("nothing here", &[]), Cow::Borrowed(_)));
        assert_eq!(
            redact_with("a ed25519-secret:AAAA b ed25519-secret:BB", &[]),
            "a ed25519-secret:<redacted> b ed25519-secret:<redacted>"
        );
        // A secret value that is a word of the key's prefix leaves the key masked whole.
        assert_eq!(
            redact_with("k = ed25519-secret:QUJD", &["secret".to_string()]),
            "k = ed25519-<redacted>:<redacted>"
        );
    }
}
