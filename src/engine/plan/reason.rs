//! [`Reason`]: why an instance would run, as data (cargo's `DirtyReason`): `pipe plan` and
//! `pipe why` render it with [`Display`](std::fmt::Display), `pipe plan --json` writes it
//! tagged, and tests match on it.

use std::fmt;

use serde::Serialize;

/// One reason an instance would run.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Reason {
    /// It was not in the pipeline's last run.
    New,
    /// Its key is what the last run computed, but the cache does not hold the result.
    Missing,
    /// The cache holds a result for its key that failed verification.
    Corrupt {
        /// What is wrong with it.
        why: String,
    },
    /// Its key is not known yet: an upstream instance will run first.
    WaitsFor {
        /// The upstream instance.
        upstream: String,
    },
    /// Its stage's kind changed.
    KindChanged {
        /// The kind of the last run.
        from: String,
        /// The kind now.
        to: String,
    },
    /// The kind's code version changed.
    VersionChanged {
        /// The kind.
        kind: String,
        /// The version of the last run.
        from: u32,
        /// The version now.
        to: u32,
    },
    /// A param appeared.
    ParamAdded {
        /// Its dotted path (`params.grid.theta`).
        path: String,
        /// Its value.
        value: serde_json::Value,
    },
    /// A param disappeared.
    ParamRemoved {
        /// Its dotted path.
        path: String,
    },
    /// A param's value changed.
    ParamChanged {
        /// Its dotted path.
        path: String,
        /// The value of the last run.
        from: serde_json::Value,
        /// The value now.
        to: serde_json::Value,
    },
    /// An input was bound that the last run did not have.
    InputAdded {
        /// The input's name.
        name: String,
    },
    /// An input the last run had is no longer bound.
    InputRemoved {
        /// The input's name.
        name: String,
    },
    /// A gathering input gathers a different number of results.
    InputCountChanged {
        /// The input's name.
        name: String,
        /// Results gathered by the last run.
        from: usize,
        /// Results gathered now.
        to: usize,
    },
    /// An upstream result bound to an input holds different bytes.
    InputChanged {
        /// The input's name.
        name: String,
    },
    /// A file of a dep holds other bytes, appeared or disappeared.
    DepChanged {
        /// The dep's name.
        name: String,
        /// The file, as the project names it (`train.py`, `data/raw/b.csv`).
        file: String,
        /// What happened to it.
        change: FileChange,
    },
    /// A dep was declared that the last run did not have.
    DepAdded {
        /// Its name.
        name: String,
    },
    /// A dep the last run had is no longer declared.
    DepRemoved {
        /// Its name.
        name: String,
    },
    /// A context value the stage reads (`instance`, `pipeline_dir`) changed.
    ContextChanged {
        /// Which value.
        name: String,
    },
}

/// What happened to one file of a dep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FileChange {
    /// Its bytes differ.
    Changed,
    /// It is new (in a folder or glob).
    Added,
    /// It is gone (from a folder or glob).
    Removed,
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reason::New => write!(f, "new: not in this pipeline's last run"),
            Reason::Missing => write!(
                f,
                "unchanged, but its result is not in the cache (it never finished, or gc removed it)"
            ),
            Reason::Corrupt { why } => write!(f, "its cached result is corrupt ({why})"),
            Reason::WaitsFor { upstream } => write!(f, "waits for `{upstream}`, which will run"),
            Reason::KindChanged { from, to } => write!(f, "kind changed: `{from}` → `{to}`"),
            Reason::VersionChanged { kind, from, to } => {
                write!(f, "code version of `{kind}` changed: {from} → {to}")
            }
            Reason::ParamAdded { path, value } => write!(f, "`{path}` added: {value}"),
            Reason::ParamRemoved { path } => write!(f, "`{path}` removed"),
            Reason::ParamChanged { path, from, to } => {
                write!(f, "`{path}` changed: {from} → {to}")
            }
            Reason::InputAdded { name } => write!(f, "input `{name}` is new"),
            Reason::InputRemoved { name } => write!(f, "input `{name}` was removed"),
            Reason::InputCountChanged { name, from, to } => {
                write!(f, "input `{name}` gathers {to} results, was {from}")
            }
            Reason::InputChanged { name } => {
                write!(
                    f,
                    "input `{name}` changed: upstream wrote different outputs"
                )
            }
            Reason::DepChanged { name, file, change } => {
                let what = match change {
                    FileChange::Changed => "changed",
                    FileChange::Added => "added",
                    FileChange::Removed => "removed",
                };
                if name == file {
                    write!(f, "dep `{file}` {what}")
                } else {
                    write!(f, "dep `{name}`: `{file}` {what}")
                }
            }
            Reason::DepAdded { name } => write!(f, "dep `{name}` is new"),
            Reason::DepRemoved { name } => write!(f, "dep `{name}` was removed"),
            Reason::ContextChanged { name } => write!(f, "its `{name}` changed"),
        }
    }
}
