//! [`Problem`]: one mistake in a pipeline file, with where it is and what to do about it.

use std::fmt;

use crate::engine::pipeline::yaml::Loc;

/// One mistake in a pipeline file.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Problem {
    /// Where in the file (line 0 when the problem is not in the file, e.g. a `--set`).
    pub loc: Loc,
    /// What is wrong, lowercase, with backticks around names.
    pub message: String,
    /// What to do about it, when there is something to say.
    pub hint: Option<String>,
}

impl Problem {
    pub(crate) fn new(loc: Loc, message: impl Into<String>) -> Self {
        Problem {
            loc,
            message: message.into(),
            hint: None,
        }
    }

    pub(crate) fn hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }

    pub(crate) fn maybe_hint(mut self, hint: Option<String>) -> Self {
        self.hint = hint;
        self
    }
}

/// The problems of one file, each printed as `file:line:column: error: …` (or `warning:`)
/// plus its hint.
pub(crate) struct Problems<'a> {
    pub(crate) file: &'a str,
    pub(crate) problems: &'a [Problem],
    /// `error` for problems that stop the file, `warning` for what only needs saying.
    pub(crate) severity: &'static str,
}

impl fmt::Display for Problems<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, p) in self.problems.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            let severity = self.severity;
            if p.loc.line > 0 {
                write!(f, "{}:{}: {severity}: {}", self.file, p.loc, p.message)?;
            } else {
                write!(f, "{}: {severity}: {}", self.file, p.message)?;
            }
            if let Some(h) = &p.hint {
                write!(f, "\n  hint: {h}")?;
            }
        }
        Ok(())
    }
}
