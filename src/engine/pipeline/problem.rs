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

/// "did you mean `x`?" for the closest of `candidates` to `word`, if any is close.
pub(crate) fn did_you_mean<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    candidates
        .into_iter()
        .map(|c| (edit_distance(word, c), c))
        .filter(|(d, c)| *d <= c.len().max(word.len()).div_ceil(3))
        .min()
        .map(|(_, c)| format!("did you mean `{c}`?"))
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggests_close_names_only() {
        assert_eq!(
            did_you_mean("alfa", ["alpha", "grid"]).as_deref(),
            Some("did you mean `alpha`?")
        );
        assert_eq!(did_you_mean("zzzzzz", ["alpha", "grid"]), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
