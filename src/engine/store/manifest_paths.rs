//! The paths a manifest names, checked before anything is laid out or published from it: a
//! manifest comes from the local cache or from a remote, and a remote's writer (or a signer
//! with a bug) must not be able to name a file outside the folder it is laid out in. A path
//! is relative, written with `/`, and each of its parts is a plain name: no empty part, no
//! `.` or `..`, no NUL; and no file is also another file's folder.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::engine::store::{FileEntry, Manifest};

/// The longest path a manifest may name (Linux's `PATH_MAX`).
const MAX_PATH: usize = 4096;

/// A manifest as it parses, before its paths are checked.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Unchecked {
    files: BTreeMap<String, FileEntry>,
}

impl TryFrom<Unchecked> for Manifest {
    type Error = String;

    fn try_from(u: Unchecked) -> Result<Manifest, String> {
        for path in u.files.keys() {
            check_output_path(path)?;
        }
        for path in u.files.keys() {
            // Sorted, so a path's descendants follow it at once (`a`, `a/b`; `a-b` sorts
            // before `a/`, `a0` after every `a/…`).
            let folder = format!("{path}/");
            if let Some((under, _)) = u.files.range(folder.clone()..).next()
                && under.starts_with(&folder)
            {
                return Err(format!(
                    "it names `{}` both as a file and as the folder of `{}`",
                    shown(path),
                    shown(under)
                ));
            }
        }
        Ok(Manifest { files: u.files })
    }
}

/// Why `path` cannot be a file of a stage's output folder, if it cannot.
pub fn check_output_path(path: &str) -> Result<(), String> {
    let bad = |why: &str| Err(format!("its file path `{}` {why}", shown(path)));
    if path.is_empty() {
        return bad("is empty");
    }
    if path.len() > MAX_PATH {
        return bad(&format!("is longer than {MAX_PATH} bytes"));
    }
    if path.starts_with('/') {
        return bad("is absolute");
    }
    if path.contains('\0') {
        return bad("holds a NUL byte");
    }
    for part in path.split('/') {
        match part {
            "" => return bad("has an empty part"),
            "." | ".." => return bad(&format!("has a `{part}` part")),
            _ => {}
        }
    }
    Ok(())
}

/// `path` for a message: at most 120 characters, control characters escaped.
fn shown(path: &str) -> String {
    let mut s: String = path
        .chars()
        .take(120)
        .flat_map(char::escape_default)
        .collect();
    if path.chars().count() > 120 {
        s.push('…');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(files: &[&str]) -> Result<Manifest, String> {
        let entry =
            serde_json::json!({ "digest": "00".repeat(32), "size": 0, "executable": false });
        let files: serde_json::Map<String, serde_json::Value> = files
            .iter()
            .map(|f| ((*f).to_string(), entry.clone()))
            .collect();
        serde_json::from_value(serde_json::json!({ "files": files })).map_err(|e| e.to_string())
    }

    #[test]
    fn plain_relative_paths_are_taken() {
        let m = parse(&["x", "a/b/c.npy", "a-b", "a0", ".hidden", "..x", "a/..b"]).unwrap();
        assert_eq!(m.files.len(), 7);
    }

    #[test]
    fn paths_that_could_leave_their_folder_are_refused() {
        for bad in [
            "../x",
            "a/../../x",
            "/etc/passwd",
            "a//b",
            "a/",
            "./x",
            "a/./b",
            "..",
            "",
            "a\0b",
        ] {
            let e = parse(&[bad]).unwrap_err();
            assert!(e.contains("its file path"), "{bad:?}: {e}");
        }
        assert!(parse(&[&"x".repeat(5000)]).is_err());
    }

    #[test]
    fn a_file_cannot_also_be_a_folder() {
        let e = parse(&["a", "a-b", "a/b"]).unwrap_err();
        assert!(e.contains("both as a file and as the folder"), "{e}");
        assert!(parse(&["a", "a-b", "ab/c"]).is_ok());
    }
}
