//! File → [`Pipeline`], the entry point: the file is read (regular, bounded, UTF-8) and
//! parsed; structure, kinds and inputs are checked on the located YAML tree (`read.rs`),
//! cycles on the stage graph (`graph.rs`), every problem collected; then the matrix is
//! expanded and each instance's params are built (deserialized and validated) by its kind
//! (`expand.rs`).

use std::path::Path;

use crate::engine::deps::DepStamps;
use crate::engine::pipeline::deps::{DepResolver, project_root};
use crate::engine::pipeline::expand::expand;
use crate::engine::pipeline::graph::{check_cycles, topo_order};
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::raw::Override;
use crate::engine::pipeline::read::read_stages;
use crate::engine::pipeline::references::check_references;
use crate::engine::pipeline::yaml::{self, Loc};
use crate::engine::pipeline::{Pipeline, PipelineError};
use crate::engine::registry::StageRegistry;
use crate::engine::regular_file::read_regular;

/// The most instances a pipeline may expand to unless the caller allows more.
pub const DEFAULT_MAX_INSTANCES: usize = 1_000_000;

/// How [`load_with`] loads.
#[derive(Clone, Copy, Debug)]
pub struct LoadOptions<'a> {
    /// A file whose sweeps would expand to more instances is refused with the count
    /// before the instances are made.
    pub max_instances: usize,
    /// Where the digests of dep files are remembered by their stat (none: each file is
    /// hashed once per load).
    pub stamps: Option<&'a DepStamps>,
    /// Undeclared reads (a file the command names that no `deps:` lists) are errors, not
    /// warnings (`--strict-deps`).
    pub strict_deps: bool,
}

impl Default for LoadOptions<'_> {
    fn default() -> Self {
        LoadOptions {
            max_instances: DEFAULT_MAX_INSTANCES,
            stamps: None,
            strict_deps: false,
        }
    }
}

/// Reads, validates and expands the pipeline at `file` (at most
/// [`DEFAULT_MAX_INSTANCES`] instances).
pub fn load(
    file: &Path,
    registry: &StageRegistry,
    overrides: &[Override],
) -> Result<Pipeline, PipelineError> {
    load_with(file, registry, overrides, &LoadOptions::default())
}

/// The pipeline file's text: a regular file of at most [`MAX_FILE_BYTES`], UTF-8 (a FIFO, a
/// device or a huge file is refused before anything is read from it).
fn read_text(file: &Path) -> Result<String, PipelineError> {
    let read_error = |source| PipelineError::Read {
        file: file.to_path_buf(),
        source,
    };
    let bytes = read_regular(file, MAX_FILE_BYTES).map_err(read_error)?;
    String::from_utf8(bytes).map_err(|e| {
        read_error(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("is not UTF-8 text ({e})"),
        ))
    })
}

/// The YAML tree of `text`, or the one problem that stops every other check.
fn parse_yaml(text: &str) -> Result<yaml::Node, Problem> {
    yaml::parse(text).map_err(|e| {
        let hint = if e.message.contains("budget") {
            "the file exceeds pipe's limits on YAML size, nesting and alias expansion; write it out without alias chains"
        } else {
            "fix the syntax; every other check waits for a file that parses"
        };
        Problem::new(e.loc, format!("invalid YAML: {}", e.message)).hint(hint)
    })
}

/// [`load`] with `options`.
pub fn load_with(
    file: &Path,
    registry: &StageRegistry,
    overrides: &[Override],
    options: &LoadOptions<'_>,
) -> Result<Pipeline, PipelineError> {
    let invalid = |problems: Vec<Problem>| PipelineError::Invalid {
        file: file.to_path_buf(),
        problems,
    };
    let text = read_text(file)?;
    let name = pipeline_name(file).map_err(|p| invalid(vec![p]))?;
    let root = parse_yaml(&text).map_err(|p| invalid(vec![p]))?;

    let dir = file
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    // Absolute, so that commands (which run in it) and the paths handed to them agree.
    let dir = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    let project = project_root(&dir);
    let no_stamps = DepStamps::none();
    let mut deps = DepResolver::new(
        project.clone(),
        dir.clone(),
        options.stamps.unwrap_or(&no_stamps),
    );

    let mut problems = Vec::new();
    let stages = read_stages(&root, registry, overrides, &mut problems).unwrap_or_default();
    check_cycles(&stages, &mut problems);
    // Params are checked even when the structure has problems, so that one pass reports
    // everything: stages on a cycle, and those reading a broken stage, are left out.
    let order = topo_order(&stages);
    let (stage_defs, instances) = expand(
        &stages,
        &order,
        registry,
        options.max_instances,
        &mut deps,
        &mut problems,
    );
    let mut warnings = Vec::new();
    if problems.is_empty() {
        check_references(
            &stages,
            &stage_defs,
            &instances,
            &dir,
            &mut warnings,
            &mut problems,
        );
    }
    if options.strict_deps {
        problems.extend(warnings.drain(..).map(|w| Problem {
            hint: Some(
                "declare it under the stage's `deps:`, or run without `--strict-deps`".into(),
            ),
            ..w
        }));
    }
    if !problems.is_empty() {
        problems.sort();
        problems.dedup();
        return Err(invalid(problems));
    }
    if let Some(stamps) = options.stamps {
        stamps.save();
    }
    Ok(Pipeline {
        file: file.to_path_buf(),
        dir,
        root: project,
        warnings,
        name,
        stages: stage_defs,
        instances,
    })
}

/// The largest pipeline file read.
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// The pipeline's name, its file's stem: it names `reports/<name>/`, so it must be a plain
/// folder name.
fn pipeline_name(file: &Path) -> Result<String, Problem> {
    let name = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let bad = name.is_empty()
        || name == "."
        || name == ".."
        || name.contains(['/', '\\'])
        || name.chars().any(char::is_control);
    if bad {
        Err(Problem::new(
            Loc::default(),
            format!(
                "the file name `{}` gives the pipeline the name `{name}`, which cannot name its reports folder",
                file.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned())
            ),
        )
        .hint("rename the file, e.g. `experiment.yaml`: its stem names `reports/<stem>/`"))
    } else {
        Ok(name)
    }
}
