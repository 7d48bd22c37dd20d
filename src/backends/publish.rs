//! Copying the results of publishing stages to `reports/<pipeline>/<stage>/[<instance>/]`.
//!
//! Names from a pipeline file are untrusted: the pipeline name and stage ids are checked
//! when the file is loaded, and an instance name (which carries matrix values) becomes a
//! folder name only through [`folder_name`], so no value can form a path that leaves
//! `reports/`. Copies are written from verified blobs with ordinary permissions (0644, 0755
//! for executables), staged beside the destination and renamed into place; a concurrent
//! run publishing the same folder never makes either fail.

use std::fs;
use std::io::ErrorKind;
use std::os::unix::fs::PermissionsExt as _;
use std::path::{Path, PathBuf};

use crate::engine::fingerprint::Digest;
use crate::engine::store::local::unique;
use crate::engine::store::{Manifest, Store, StoreError, io_err};

/// The longest folder name made from an instance name (file systems allow 255 bytes).
const MAX_NAME: usize = 120;

/// A folder name for `name` that cannot leave its parent: characters other than letters,
/// digits and `-_.=,+[]@%` become `_`, and a name that had to change (or was too long)
/// gets the start of its digest appended, so two different names never share a folder.
pub fn folder_name(name: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_.=,+[]@%".contains(c);
    let mut out: String = name
        .chars()
        .map(|c| if safe(c) { c } else { '_' })
        .collect();
    let dots_only = out.chars().all(|c| c == '.');
    if out != name || out.len() > MAX_NAME || dots_only {
        out.truncate(MAX_NAME);
        out.push('~');
        out.push_str(&Digest::of(name.as_bytes()).to_hex()[..12]);
    }
    out
}

/// Replaces `dest` with a copy of an artifact's files, read back through the store (so
/// each is checked against its digest).
pub fn publish(store: &dyn Store, manifest: &Manifest, dest: &Path) -> Result<(), StoreError> {
    let parent = dest
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    fs::create_dir_all(&parent).map_err(io_err("create", &parent))?;
    let base = dest
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let tmp = parent.join(format!(".{base}.tmp-{}", unique()));
    let staged = stage_copy(store, manifest, &tmp);
    if let Err(e) = staged {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    let mut old = Vec::new();
    let mut last = None;
    for _ in 0..10 {
        match fs::rename(&tmp, dest) {
            Ok(()) => {
                last = None;
                break;
            }
            Err(e)
                if matches!(
                    e.raw_os_error(),
                    Some(libc::ENOTEMPTY | libc::EEXIST | libc::ENOTDIR | libc::EISDIR)
                ) =>
            {
                let aside = parent.join(format!(".{base}.old-{}", unique()));
                match fs::rename(dest, &aside) {
                    Ok(()) => old.push(aside),
                    Err(e) if e.kind() == ErrorKind::NotFound => {}
                    Err(e) => {
                        last = Some(io_err("replace", dest)(e));
                        break;
                    }
                }
                last = Some(io_err("publish", dest)(e));
            }
            Err(e) => {
                last = Some(io_err("publish", dest)(e));
                break;
            }
        }
    }
    for o in old {
        let _ = if o.is_dir() {
            fs::remove_dir_all(&o)
        } else {
            fs::remove_file(&o)
        };
    }
    if let Some(e) = last {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    Ok(())
}

fn stage_copy(store: &dyn Store, manifest: &Manifest, tmp: &Path) -> Result<(), StoreError> {
    fs::create_dir_all(tmp).map_err(io_err("create", tmp))?;
    for (rel, f) in &manifest.files {
        // Checked when the manifest was read; again here, where a path would be followed.
        crate::engine::store::check_output_path(rel).map_err(|reason| StoreError::Corrupt {
            path: tmp.to_path_buf(),
            reason: format!("the manifest to publish: {reason}"),
        })?;
        let target = tmp.join(rel);
        if let Some(p) = target.parent() {
            fs::create_dir_all(p).map_err(io_err("create", p))?;
        }
        let bytes = store.read_blob(&f.digest)?;
        fs::write(&target, bytes).map_err(io_err("write", &target))?;
        let mode = if f.executable { 0o755 } else { 0o644 };
        fs::set_permissions(&target, fs::Permissions::from_mode(mode))
            .map_err(io_err("chmod", &target))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::folder_name;

    #[test]
    fn folder_names_stay_inside_and_apart() {
        assert_eq!(
            folder_name("train[alpha=0.2,seed=1]"),
            "train[alpha=0.2,seed=1]"
        );
        for bad in [
            "c[x=../../escaped]",
            "c[x=/etc]",
            "..",
            "c[x=a\0b]",
            "c[x=\n]",
        ] {
            let n = folder_name(bad);
            assert!(
                !n.contains('/') && !n.contains('\0') && n != ".." && n != ".",
                "{n}"
            );
        }
        assert_ne!(folder_name("c[x=a/b]"), folder_name("c[x=a_b]"));
        assert!(folder_name(&"x".repeat(1000)).len() < 200);
    }
}
