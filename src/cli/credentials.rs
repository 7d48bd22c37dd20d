//! A remote's secrets, from the environment and the user's files, never from `pipe.toml`:
//! the key a push signs records with (`PIPE_REMOTE_<NAME>_SIGNING_KEY`, or the file
//! `…_SIGNING_KEY_FILE` names) and an `http` remote's `Authorization` (a token, a user and
//! password, or `~/.netrc`). Messages name the variable, never its value; the variables are
//! kept from stages ([`secrets`](crate::process::secrets)).

use std::path::{Path, PathBuf};

use crate::backends::remote::http::env_name;
use crate::backends::remote::signing::parse_secret;

/// The key remote `name`'s pushes are signed with: `PIPE_REMOTE_<NAME>_SIGNING_KEY`, else the
/// file `PIPE_REMOTE_<NAME>_SIGNING_KEY_FILE` names. Messages name the variable, never the key.
pub(crate) fn signing_key(name: &str) -> Result<Option<ring::signature::Ed25519KeyPair>, String> {
    let var = format!("PIPE_REMOTE_{}_SIGNING_KEY", env_name(name));
    let (text, from) = if let Ok(text) = std::env::var(&var) {
        (text, format!("${var}"))
    } else if let Some(file) = std::env::var_os(format!("{var}_FILE")) {
        let text = std::fs::read_to_string(&file).map_err(|e| {
            format!(
                ": the signing key file `{}` (${var}_FILE) cannot be read: {e}",
                Path::new(&file).display()
            )
        })?;
        (
            text,
            format!("`{}` (${var}_FILE)", Path::new(&file).display()),
        )
    } else {
        return Ok(None);
    };
    parse_secret(&text)
        .map(Some)
        .map_err(|e| format!(": the signing key in {from} is not one: {e}"))
}

/// The `Authorization` value for remote `name` on `host`: `PIPE_REMOTE_<NAME>_TOKEN`
/// (bearer), else `PIPE_REMOTE_<NAME>_USER` and `_PASSWORD` (basic), else `~/.netrc`'s
/// `machine <host>` (or `default`) entry; none without any.
pub(crate) fn credentials(name: &str, host: &str) -> Option<String> {
    let var = |suffix: &str| std::env::var(format!("PIPE_REMOTE_{}_{suffix}", env_name(name))).ok();
    if let Some(token) = var("TOKEN") {
        return Some(format!("Bearer {token}"));
    }
    if let (Some(user), Some(password)) = (var("USER"), var("PASSWORD")) {
        return Some(basic(&user, &password));
    }
    let netrc = std::env::var_os("NETRC")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".netrc")))?;
    let text = std::fs::read_to_string(netrc).ok()?;
    netrc_login(&text, host).map(|(user, password)| basic(&user, &password))
}

/// The login and password `.netrc` text gives `host` (its `machine` entry, else `default`).
fn netrc_login(text: &str, host: &str) -> Option<(String, String)> {
    let words: Vec<&str> = text.split_whitespace().collect();
    let mut found: Option<(String, String)> = None;
    let mut i = 0;
    while i < words.len() {
        let (matches, next) = match words[i] {
            "machine" => (words.get(i + 1) == Some(&host), i + 2),
            "default" => (found.is_none(), i + 1),
            _ => {
                i += 1;
                continue;
            }
        };
        let (mut login, mut password) = (None, None);
        let mut j = next;
        while j + 1 < words.len() && !matches!(words[j], "machine" | "default") {
            match words[j] {
                "login" => login = Some(words[j + 1].to_string()),
                "password" => password = Some(words[j + 1].to_string()),
                _ => {}
            }
            j += 2;
        }
        if matches && let (Some(l), Some(p)) = (login, password) {
            found = Some((l, p));
            if words[i] == "machine" {
                return found;
            }
        }
        i = j.max(i + 1);
    }
    found
}

fn basic(user: &str, password: &str) -> String {
    use base64::Engine as _;
    let b64 = base64::engine::general_purpose::STANDARD.encode(format!("{user}:{password}"));
    format!("Basic {b64}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basic_auth_is_base64_of_user_colon_password() {
        assert_eq!(basic("pipe", "secret"), "Basic cGlwZTpzZWNyZXQ=");
        assert_eq!(basic("a", "b"), "Basic YTpi");
    }

    #[test]
    fn netrc_picks_the_machine_then_default() {
        let t = "machine other login x password y\nmachine cache.lab login pipe password s3cret\ndefault login d password e\n";
        assert_eq!(
            netrc_login(t, "cache.lab"),
            Some(("pipe".into(), "s3cret".into()))
        );
        assert_eq!(netrc_login(t, "nowhere"), Some(("d".into(), "e".into())));
        assert_eq!(netrc_login("machine a login x password y", "b"), None);
    }
}
