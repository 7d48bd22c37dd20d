//! A whole run against the local store: hold the cache for the run, execute, record the
//! run's journal (for `pipe why` and gc), and publish report stages under `reports/`.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use crate::engine::events::Observer;
use crate::engine::pipeline::Pipeline;
use crate::engine::scheduler::{RunOptions, execute_pipeline};
use crate::engine::store::{Journal, JournalEntry, LocalStore, Store, StoreError, io_err};
use crate::engine::summary::RunSummary;

/// Runs `pipeline`; with `reports`, copies the results of publishing stages to
/// `reports/<pipeline>/<stage>/` (one folder per instance for a matrixed stage).
pub fn run(
    pipeline: &Pipeline,
    store: &LocalStore,
    observer: &dyn Observer,
    options: RunOptions,
    reports: Option<&Path>,
) -> Result<RunSummary, StoreError> {
    let _guard = store.begin_run()?;
    let executed = execute_pipeline(pipeline, store, observer, options);
    let journal = Journal {
        pipeline: pipeline.file.display().to_string(),
        finished_unix: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        instances: pipeline
            .instances
            .iter()
            .enumerate()
            .map(|(i, inst)| JournalEntry {
                name: inst.name.clone(),
                fingerprint: executed.keys[i].as_ref().map(|k| k.fingerprint()),
                key: executed.keys[i].clone(),
                outputs: executed.artifacts[i].as_ref().map(|a| a.record.outputs),
            })
            .collect(),
    };
    store.write_journal(&journal)?;
    if let Some(root) = reports {
        for stage in pipeline.stages.iter().filter(|s| s.publish) {
            for &i in &stage.instances {
                let Some(a) = &executed.artifacts[i] else {
                    continue;
                };
                let inst = &pipeline.instances[i];
                let mut dest = root.join(&pipeline.name).join(&stage.id);
                if !inst.axes.is_empty() {
                    dest = dest.join(&inst.name);
                }
                publish(store, &a.record.outputs, &a.manifest, &dest)?;
            }
        }
    }
    Ok(executed.summary)
}

/// Replaces `dest` with a copy of an artifact's files (staged beside it, then renamed).
pub fn publish(
    store: &dyn Store,
    outputs: &crate::engine::fingerprint::Digest,
    manifest: &crate::engine::store::Manifest,
    dest: &Path,
) -> Result<(), StoreError> {
    let view = store.view(outputs, manifest)?;
    let parent = dest
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    fs::create_dir_all(&parent).map_err(io_err("create", &parent))?;
    let tmp = parent.join(format!(
        ".{}.tmp-{}",
        dest.file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&tmp);
    for rel in manifest.files.keys() {
        let target = tmp.join(rel);
        if let Some(p) = target.parent() {
            fs::create_dir_all(p).map_err(io_err("create", p))?;
        }
        fs::copy(view.join(rel), &target).map_err(io_err("copy", &target))?;
        let mut perms = fs::metadata(&target)
            .map_err(io_err("stat", &target))?
            .permissions();
        #[expect(
            clippy::permissions_set_readonly_false,
            reason = "reports are the user's to edit"
        )]
        perms.set_readonly(false);
        fs::set_permissions(&target, perms).map_err(io_err("chmod", &target))?;
    }
    fs::create_dir_all(&tmp).map_err(io_err("create", &tmp))?;
    let old = parent.join(format!(
        ".{}.old-{}",
        dest.file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        std::process::id()
    ));
    if dest.exists() {
        fs::rename(dest, &old).map_err(io_err("replace", dest))?;
    }
    fs::rename(&tmp, dest).map_err(io_err("publish", dest))?;
    let _ = fs::remove_dir_all(&old);
    Ok(())
}
