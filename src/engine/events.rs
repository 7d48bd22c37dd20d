//! [`Event`]s: what the engine tells whoever watches a run. The engine never prints; the
//! CLI renders events as progress bars or plain lines, tests record them.

use std::time::Duration;

/// Something that happened during a run.
#[derive(Clone, Debug)]
pub enum Event<'a> {
    /// The run begins with this many instances.
    Planned {
        /// Instances in the pipeline.
        total: usize,
    },
    /// An instance's result was found in the cache.
    Cached {
        /// Its name.
        instance: &'a str,
    },
    /// An instance started computing.
    Started {
        /// Its name.
        instance: &'a str,
    },
    /// A running instance reported progress.
    Progress {
        /// Its name.
        instance: &'a str,
        /// Units done.
        done: u64,
        /// Units in all.
        total: u64,
    },
    /// An instance finished and its result was published.
    Finished {
        /// Its name.
        instance: &'a str,
        /// How long it ran.
        elapsed: Duration,
    },
    /// An instance failed.
    Failed {
        /// Its name.
        instance: &'a str,
        /// The error and its causes, one per line.
        error: &'a str,
    },
    /// An instance did not run because an input failed.
    Skipped {
        /// Its name.
        instance: &'a str,
        /// The failed instance upstream.
        because: &'a str,
    },
    /// Something the user should know that is not a failure (e.g. a corrupt entry set aside).
    Warning {
        /// The message.
        message: &'a str,
    },
}

/// Receives events; called from several threads.
pub trait Observer: Send + Sync {
    /// One event.
    fn on_event(&self, event: &Event<'_>);
}

/// Ignores everything.
pub struct Silent;

impl Observer for Silent {
    fn on_event(&self, _event: &Event<'_>) {}
}
