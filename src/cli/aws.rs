//! S3 credentials and region the way AWS's own tools find them: `AWS_ACCESS_KEY_ID`,
//! `AWS_SECRET_ACCESS_KEY` (and `AWS_SESSION_TOKEN`) from the environment, else the profile
//! (`AWS_PROFILE`, the remote's `profile`, or `default`) in `~/.aws/credentials`
//! (`AWS_SHARED_CREDENTIALS_FILE`); the region from the remote's `region`, `AWS_REGION`,
//! `AWS_DEFAULT_REGION`, the profile in `~/.aws/config` (`AWS_CONFIG_FILE`), else
//! `us-east-1`.

use std::path::{Path, PathBuf};

use crate::backends::remote::sigv4::Credentials;

fn env(name: &str) -> Option<String> {
    std::env::var(name).ok().filter(|v| !v.is_empty())
}

fn aws_file(var: &str, leaf: &str) -> Option<PathBuf> {
    env(var)
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".aws").join(leaf)))
}

/// The `key = value` pairs of section `[section]` of an INI file's text.
fn ini_section(text: &str, section: &str) -> Vec<(String, String)> {
    let mut inside = false;
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('#') || line.starts_with(';') || line.is_empty() {
            continue;
        }
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            inside = name.trim() == section;
            continue;
        }
        if inside && let Some((k, v)) = line.split_once('=') {
            out.push((k.trim().to_string(), v.trim().to_string()));
        }
    }
    out
}

fn profile_name(profile: Option<&str>) -> String {
    env("AWS_PROFILE")
        .or_else(|| profile.map(str::to_string))
        .unwrap_or_else(|| "default".into())
}

/// The credentials to sign with, `None` for anonymous requests (a public bucket).
pub(crate) fn credentials(profile: Option<&str>) -> Option<Credentials> {
    if let (Some(access_key), Some(secret_key)) =
        (env("AWS_ACCESS_KEY_ID"), env("AWS_SECRET_ACCESS_KEY"))
    {
        return Some(Credentials {
            access_key,
            secret_key,
            session_token: env("AWS_SESSION_TOKEN"),
        });
    }
    let text =
        std::fs::read_to_string(aws_file("AWS_SHARED_CREDENTIALS_FILE", "credentials")?).ok()?;
    let pairs = ini_section(&text, &profile_name(profile));
    let get = |k: &str| pairs.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
    Some(Credentials {
        access_key: get("aws_access_key_id")?,
        secret_key: get("aws_secret_access_key")?,
        session_token: get("aws_session_token"),
    })
}

/// The region to sign for.
pub(crate) fn region(configured: Option<&str>, profile: Option<&str>) -> String {
    if let Some(r) = configured
        .map(str::to_string)
        .or_else(|| env("AWS_REGION"))
        .or_else(|| env("AWS_DEFAULT_REGION"))
    {
        return r;
    }
    let name = profile_name(profile);
    let section = if name == "default" {
        name
    } else {
        format!("profile {name}")
    };
    aws_file("AWS_CONFIG_FILE", "config")
        .and_then(|f| std::fs::read_to_string(f).ok())
        .and_then(|t| {
            ini_section(&t, &section)
                .into_iter()
                .find(|(k, _)| k == "region")
                .map(|(_, v)| v)
        })
        .unwrap_or_else(|| "us-east-1".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_one_section_of_an_ini_file() {
        let t = "[default]\naws_access_key_id = A\n# c\n[lab]\naws_access_key_id=B\naws_secret_access_key = S\n";
        assert_eq!(
            ini_section(t, "default"),
            vec![("aws_access_key_id".into(), "A".into())]
        );
        assert_eq!(ini_section(t, "lab").len(), 2);
        assert!(ini_section(t, "none").is_empty());
    }
}
