//! Checks shared by stage params: each returns the issues of one value.

use crate::engine::ParamIssue;

/// The issues among `checks` (each `None` when its value is fine).
pub(crate) fn issues<const N: usize>(checks: [Option<ParamIssue>; N]) -> Vec<ParamIssue> {
    checks.into_iter().flatten().collect()
}

/// Whether a param holds its type's default (for `skip_serializing_if`, so a param added
/// with its default leaves existing fingerprints as they were).
pub(crate) fn is_default<T: Default + PartialEq>(x: &T) -> bool {
    *x == T::default()
}

/// α must lie in [−1, 1].
pub(crate) fn alpha(path: &str, alpha: f64) -> Option<ParamIssue> {
    (!(-1.0..=1.0).contains(&alpha))
        .then(|| ParamIssue::new(path, format!("must be in [-1, 1], got {alpha}")))
}

/// A finite number > 0.
pub(crate) fn positive(path: &str, x: f64) -> Option<ParamIssue> {
    (!(x.is_finite() && x > 0.0))
        .then(|| ParamIssue::new(path, format!("must be a finite number > 0, got {x}")))
}

/// A finite number ≥ 0.
pub(crate) fn non_negative(path: &str, x: f64) -> Option<ParamIssue> {
    (!(x.is_finite() && x >= 0.0))
        .then(|| ParamIssue::new(path, format!("must be a finite number ≥ 0, got {x}")))
}

/// At least `min`.
pub(crate) fn at_least(path: &str, n: usize, min: usize) -> Option<ParamIssue> {
    (n < min).then(|| ParamIssue::new(path, format!("must be at least {min}, got {n}")))
}

/// Finite and strictly increasing.
pub(crate) fn increasing(path: &str, points: &[f64]) -> Option<ParamIssue> {
    let bad = points.is_empty()
        || points.iter().any(|x| !x.is_finite())
        || points.windows(2).any(|w| w[0] >= w[1]);
    bad.then(|| ParamIssue::new(path, "must be finite, non-empty and strictly increasing"))
}
