//! A `deps:` entry (its placeholders filled in) → the files it names: one file, every file
//! under a folder, or every file a glob matches. Whatever it names must stay inside the
//! project folder, after `..` and after every symbolic link, and be a regular file: a
//! missing path, an absolute one, a link out of the project, a FIFO or a device is refused
//! with a message the loader places at the entry.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Component, Path, PathBuf};

use crate::engine::deps::glob;
use crate::engine::regular_file::describe;

/// Folders a folder or glob dep never descends into: tools write into them as a side
/// effect of reading the files beside them (Python's bytecode cache, a checkout's
/// metadata), which would make every run change its own key.
const SKIPPED_DIRS: &[&str] = &["__pycache__", ".git"];

/// What an entry names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Shape {
    /// One file: its key is the file's digest.
    File,
    /// Every file under a folder, by name relative to it.
    Folder,
    /// Every file a glob matches, by name relative to the glob's fixed prefix.
    Glob,
}

/// An entry resolved to files.
#[derive(Clone, Debug)]
pub(crate) struct Resolved {
    pub(crate) shape: Shape,
    /// What `{deps.NAME}` stands for: paths relative to the pipeline's folder (the folder
    /// the command runs in): the file, the folder, or each matched file.
    pub(crate) shown: Vec<String>,
    /// The file, the folder, or the glob's fixed prefix, relative to the pipeline's folder:
    /// what the names in the key are relative to (`.` for a glob without one).
    pub(crate) base: String,
    /// Each file: its name in the key (relative to the folder or glob prefix; empty for a
    /// single file) and its resolved path.
    pub(crate) files: Vec<(String, PathBuf)>,
}

/// Resolves `pattern`, relative to the pipeline folder `dir`, inside the project folder
/// `root` (both canonical).
pub(crate) fn resolve(root: &Path, dir: &Path, pattern: &str) -> Result<Resolved, String> {
    let rel = Path::new(pattern);
    if pattern.is_empty() {
        return Err("is empty: name a file, a folder or a glob".into());
    }
    if rel.is_absolute() {
        return Err(format!(
            "`{pattern}` is an absolute path: deps are relative to the pipeline's folder, so that every clone of the project hashes the same files"
        ));
    }
    if pattern.contains('\0') {
        return Err("holds a NUL character".into());
    }
    let segments: Vec<&str> = pattern
        .split('/')
        .filter(|s| !s.is_empty() && *s != ".")
        .collect();
    let fixed = segments.iter().take_while(|s| !glob::is_glob(s)).count();
    let base = within(root, dir, &segments[..fixed].join("/"), pattern)?;
    if fixed < segments.len() {
        let rest = segments[fixed..].join("/");
        if segments[fixed..].contains(&"..") {
            return Err(format!("`{pattern}` has `..` after a glob character"));
        }
        return glob_files(root, dir, &base, &rest, pattern);
    }
    let meta = match fs::symlink_metadata(&base) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(format!(
                "`{pattern}` does not exist in the pipeline's folder"
            ));
        }
        Err(e) => return Err(format!("`{pattern}` cannot be read: {e}")),
    };
    let (path, meta) = follow(root, &base, meta, pattern)?;
    let base_shown = shown_path(dir, &base);
    let shown = vec![base_shown.clone()];
    if meta.is_dir() {
        let mut files = Vec::new();
        let mut seen = BTreeSet::new();
        walk(root, &path, "", pattern, &mut seen, &mut files)?;
        Ok(Resolved {
            shape: Shape::Folder,
            shown,
            base: base_shown,
            files,
        })
    } else if meta.is_file() {
        Ok(Resolved {
            shape: Shape::File,
            shown,
            base: base_shown,
            files: vec![(String::new(), path)],
        })
    } else {
        Err(format!(
            "`{pattern}` is {}: a dep is a regular file, a folder or a glob",
            describe(&meta)
        ))
    }
}

/// `dir/text` with `..` folded, refused when it leaves `root`.
fn within(root: &Path, dir: &Path, text: &str, pattern: &str) -> Result<PathBuf, String> {
    let mut out = dir.to_path_buf();
    for c in Path::new(text).components() {
        match c {
            Component::Normal(s) => out.push(s),
            Component::ParentDir => {
                out.pop();
            }
            _ => {}
        }
    }
    if out.starts_with(root) {
        Ok(out)
    } else {
        Err(format!(
            "`{pattern}` leaves the project folder (the nearest folder above the pipeline with `pipe.toml`, `cache/` or `.git`): a dep must be a file of the project"
        ))
    }
}

/// A path's target when it is a symbolic link (which must stay inside `root`), with its
/// metadata.
fn follow(
    root: &Path,
    path: &Path,
    meta: fs::Metadata,
    pattern: &str,
) -> Result<(PathBuf, fs::Metadata), String> {
    if !meta.file_type().is_symlink() {
        return Ok((path.to_path_buf(), meta));
    }
    let target = fs::canonicalize(path)
        .map_err(|e| format!("`{pattern}`: the link `{}` is broken ({e})", path.display()))?;
    if !target.starts_with(root) {
        return Err(format!(
            "`{pattern}`: `{}` links to `{}`, outside the project folder `{}`",
            path.display(),
            target.display(),
            root.display()
        ));
    }
    let meta = fs::metadata(&target)
        .map_err(|e| format!("`{pattern}`: `{}` cannot be read: {e}", target.display()))?;
    Ok((target, meta))
}

/// Every file under `folder`, named `prefix/…`, in name order; folders reached twice
/// through links are walked once.
fn walk(
    root: &Path,
    folder: &Path,
    prefix: &str,
    pattern: &str,
    seen: &mut BTreeSet<PathBuf>,
    files: &mut Vec<(String, PathBuf)>,
) -> Result<(), String> {
    let canonical = fs::canonicalize(folder).unwrap_or_else(|_| folder.to_path_buf());
    if !seen.insert(canonical) {
        return Ok(());
    }
    let read = fs::read_dir(folder)
        .map_err(|e| format!("`{pattern}`: cannot list `{}`: {e}", folder.display()))?;
    let mut entries: Vec<(String, PathBuf)> = Vec::new();
    for entry in read {
        let entry =
            entry.map_err(|e| format!("`{pattern}`: cannot list `{}`: {e}", folder.display()))?;
        let Ok(name) = entry.file_name().into_string() else {
            return Err(format!(
                "`{pattern}`: `{}` has a name that is not UTF-8",
                entry.path().display()
            ));
        };
        entries.push((name, entry.path()));
    }
    entries.sort();
    for (name, path) in entries {
        let meta = fs::symlink_metadata(&path)
            .map_err(|e| format!("`{pattern}`: `{}` cannot be read: {e}", path.display()))?;
        let (target, meta) = follow(root, &path, meta, pattern)?;
        let rel = if prefix.is_empty() {
            name.clone()
        } else {
            format!("{prefix}/{name}")
        };
        if meta.is_dir() {
            if !SKIPPED_DIRS.contains(&name.as_str()) {
                walk(root, &target, &rel, pattern, seen, files)?;
            }
        } else if meta.is_file() {
            files.push((rel, target));
        } else {
            return Err(format!(
                "`{pattern}`: `{}` is {}: a dep folder holds regular files only",
                path.display(),
                describe(&meta)
            ));
        }
    }
    Ok(())
}

fn glob_files(
    root: &Path,
    dir: &Path,
    base: &Path,
    rest: &str,
    pattern: &str,
) -> Result<Resolved, String> {
    let mut all = Vec::new();
    if base.is_dir() {
        let meta = fs::symlink_metadata(base).map_err(|e| format!("`{pattern}`: {e}"))?;
        let (base_target, _) = follow(root, base, meta, pattern)?;
        walk(
            root,
            &base_target,
            "",
            pattern,
            &mut BTreeSet::new(),
            &mut all,
        )?;
    }
    let files: Vec<(String, PathBuf)> = all
        .into_iter()
        .filter(|(name, _)| glob::matches(rest, name))
        .collect();
    if files.is_empty() {
        return Err(format!("`{pattern}` matches no file"));
    }
    let shown = files
        .iter()
        .map(|(name, _)| shown_path(dir, &base.join(name)))
        .collect();
    Ok(Resolved {
        shape: Shape::Glob,
        shown,
        base: shown_path(dir, base),
        files,
    })
}

/// `path` relative to `dir` (both absolute and folded), with `..` where it lies outside.
fn shown_path(dir: &Path, path: &Path) -> String {
    let d: Vec<Component> = dir.components().collect();
    let p: Vec<Component> = path.components().collect();
    let common = d.iter().zip(&p).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..d.len() {
        out.push("..");
    }
    for c in &p[common..] {
        out.push(c.as_os_str());
    }
    if out.as_os_str().is_empty() {
        ".".into()
    } else {
        out.display().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn project() -> (tempfile::TempDir, PathBuf, PathBuf) {
        let t = tempfile::tempdir().unwrap();
        let root = fs::canonicalize(t.path()).unwrap();
        let dir = root.join("pipelines");
        fs::create_dir_all(dir.join("data/sub")).unwrap();
        fs::create_dir_all(dir.join("data/__pycache__")).unwrap();
        fs::write(dir.join("train.py"), "print(1)").unwrap();
        fs::write(dir.join("data/a.csv"), "1").unwrap();
        fs::write(dir.join("data/sub/b.csv"), "2").unwrap();
        fs::write(dir.join("data/__pycache__/x.pyc"), "junk").unwrap();
        fs::write(root.join("shared.py"), "s").unwrap();
        (t, root, dir)
    }

    #[test]
    fn files_folders_and_globs() {
        let (_t, root, dir) = project();
        let f = resolve(&root, &dir, "train.py").unwrap();
        assert_eq!(
            (f.shape, f.shown.clone()),
            (Shape::File, vec!["train.py".to_string()])
        );
        let d = resolve(&root, &dir, "data/").unwrap();
        let names: Vec<&str> = d.files.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["a.csv", "sub/b.csv"], "bytecode caches are skipped");
        assert_eq!(d.shown, ["data"]);
        let g = resolve(&root, &dir, "data/**/*.csv").unwrap();
        assert_eq!(g.shown, ["data/a.csv", "data/sub/b.csv"]);
        assert_eq!(g.base, "data");
        let up = resolve(&root, &dir, "../shared.py").unwrap();
        assert_eq!(up.shown, ["../shared.py"]);
    }

    #[test]
    fn what_leaves_the_project_or_is_no_file_is_refused() {
        let (_t, root, dir) = project();
        for (pattern, says) in [
            ("../../x", "leaves the project folder"),
            ("/etc/passwd", "absolute path"),
            ("nope.py", "does not exist"),
            ("data/*.txt", "matches no file"),
        ] {
            let e = resolve(&root, &dir, pattern).unwrap_err();
            assert!(e.contains(says), "{pattern}: {e}");
        }
        std::os::unix::fs::symlink("/etc/hostname", dir.join("out.txt")).unwrap();
        let e = resolve(&root, &dir, "out.txt").unwrap_err();
        assert!(e.contains("outside the project folder"), "{e}");
        std::os::unix::fs::symlink("/etc", dir.join("data/etc")).unwrap();
        let e = resolve(&root, &dir, "data").unwrap_err();
        assert!(e.contains("outside the project folder"), "{e}");
    }
}
