//! A stage's `matrix:`: axes whose cartesian product (one `zip:` group moving together as
//! one axis, `exclude:` entries removed, `include:` entries added) gives its instances.
//!
//! ```yaml
//! matrix:
//!   alpha: [0, 0.2, 0.5]          # an axis binds the param of the same name
//!   lambda: [1, 10]
//!   zip: { seed: [1, 2], data_seed: [11, 12] }   # move together: (1, 11), (2, 12)
//!   exclude: [{ alpha: 0, lambda: 10 }]          # drops every row that matches
//!   include: [{ alpha: 0.99, lambda: 1, seed: 1, data_seed: 11 }]   # a full row
//!   block: { range: 10 }                         # the integers 0, 1, …, 9 ([start, end] too)
//! ```
//! An axis name is a param path (`grid.theta` binds a nested param). Every row has the same
//! axes, so instance names and fan-out stay unambiguous.

mod rows;
use rows::{check_rows, read_zip};
use std::collections::{BTreeMap, BTreeSet};

use crate::engine::did_you_mean::did_you_mean;
use crate::engine::pipeline::fields::mapping;
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::yaml::{Loc, Node, Value};

/// One row: axis name → value.
pub(crate) type Row = BTreeMap<String, serde_json::Value>;

/// A parsed `matrix:` block.
#[derive(Clone, Debug, Default)]
pub(crate) struct Matrix {
    axes: Vec<(String, Vec<serde_json::Value>)>,
    zip: Vec<(String, Vec<serde_json::Value>)>,
    include: Vec<Row>,
    exclude: Vec<Row>,
    pub(crate) loc: Loc,
}

impl Matrix {
    /// Replaces the values of the plain axis `name` (`--set 'train.lambda=[0, 0.1, 1]'`);
    /// `Ok(false)` when it has no such axis.
    pub(crate) fn replace_axis(
        &mut self,
        name: &str,
        values: Vec<serde_json::Value>,
    ) -> Result<bool, String> {
        if self.zip.iter().any(|(n, _)| n == name) {
            return Err(format!(
                "axis `{name}` moves with a `zip:` group, so its values cannot be replaced alone; edit the file"
            ));
        }
        let Some(axis) = self.axes.iter_mut().find(|(n, _)| n == name) else {
            return Ok(false);
        };
        if values.is_empty() {
            return Err(format!("axis `{name}` needs at least one value"));
        }
        let mut seen = BTreeSet::new();
        for v in &values {
            if !seen.insert(v.to_string()) {
                return Err(format!("value {v} is given twice for axis `{name}`"));
            }
        }
        axis.1 = values;
        Ok(true)
    }

    /// The axis names (own axes; every row has exactly these).
    pub(crate) fn axis_names(&self) -> BTreeSet<&str> {
        let mut names: BTreeSet<&str> = self
            .axes
            .iter()
            .chain(&self.zip)
            .map(|(n, _)| n.as_str())
            .collect();
        if names.is_empty()
            && let Some(first) = self.include.first()
        {
            names = first.keys().map(String::as_str).collect();
        }
        names
    }

    /// How many rows the product and includes give at most (before `exclude`), or `None`
    /// past `usize`: known before anything is allocated.
    pub(crate) fn max_rows(&self) -> Option<usize> {
        let product = if self.axes.is_empty() && self.zip.is_empty() {
            0
        } else {
            let zip = self.zip.first().map_or(1, |(_, v)| v.len());
            self.axes
                .iter()
                .try_fold(zip, |n, (_, values)| n.checked_mul(values.len()))?
        };
        product.checked_add(self.include.len())
    }

    /// Whether the matrix gives no row at all, decided without building the rows of a matrix
    /// too large to expand (the budget check refuses those).
    fn has_no_rows(&self) -> bool {
        match self.max_rows() {
            Some(0) => true,
            _ if !self.include.is_empty() || self.exclude.is_empty() => false,
            Some(n) if n <= crate::engine::pipeline::DEFAULT_MAX_INSTANCES => {
                self.rows().is_empty()
            }
            _ => false,
        }
    }

    /// The rows, in order: product (first axis slowest), then includes.
    pub(crate) fn rows(&self) -> Vec<Row> {
        let mut rows: Vec<Row> = if self.axes.is_empty() && self.zip.is_empty() {
            Vec::new()
        } else {
            vec![Row::new()]
        };
        for (name, values) in &self.axes {
            rows = rows
                .iter()
                .flat_map(|r| {
                    values.iter().map(move |v| {
                        let mut r = r.clone();
                        r.insert(name.clone(), v.clone());
                        r
                    })
                })
                .collect();
        }
        if let Some((_, first)) = self.zip.first() {
            rows = rows
                .iter()
                .flat_map(|r| {
                    (0..first.len()).map(move |i| {
                        let mut r = r.clone();
                        for (name, values) in &self.zip {
                            r.insert(name.clone(), values[i].clone());
                        }
                        r
                    })
                })
                .collect();
        }
        rows.retain(|r| {
            !self
                .exclude
                .iter()
                .any(|e| e.iter().all(|(k, v)| r.get(k) == Some(v)))
        });
        if !self.include.is_empty() {
            let mut have: std::collections::HashSet<String> = rows.iter().map(row_key).collect();
            for inc in &self.include {
                if have.insert(row_key(inc)) {
                    rows.push(inc.clone());
                }
            }
        }
        rows
    }
}

/// A row as one comparable string (its JSON; maps are sorted).
fn row_key(row: &Row) -> String {
    serde_json::to_string(row).expect("rows serialize")
}

/// Parses `node`; `fields` are the kind's params, which axes must bind.
pub(crate) fn parse_matrix(
    node: &Node,
    fields: &[&str],
    kind: &str,
    problems: &mut Vec<Problem>,
) -> Option<Matrix> {
    let entries = mapping(
        node,
        "`matrix`",
        "write `matrix: { alpha: [0, 0.2, 0.5] }`",
        problems,
    )?;
    let before = problems.len();
    let mut m = Matrix {
        loc: node.loc,
        ..Matrix::default()
    };
    let mut include = Vec::new();
    let mut exclude = Vec::new();
    for (key, value) in entries {
        match key.name.as_str() {
            "include" => include.extend(read_rows(value, "include", problems)),
            "exclude" => exclude.extend(read_rows(value, "exclude", problems)),
            "zip" => read_zip(value, fields, kind, &mut m, problems),
            _ => {
                if let Some(values) = read_axis(
                    &key.name,
                    key.loc,
                    value,
                    fields,
                    kind,
                    Repeats::Refused,
                    problems,
                ) {
                    m.axes.push((key.name.clone(), values));
                }
            }
        }
    }
    check_rows(node.loc, fields, kind, &m, &include, &exclude, problems);
    m.include = include.into_iter().map(|(_, r)| r).collect();
    m.exclude = exclude.into_iter().map(|(_, r)| r).collect();
    if problems.len() > before {
        return None;
    }
    if m.has_no_rows() {
        problems.push(
            Problem::new(node.loc, "the matrix has no rows")
                .hint("`exclude` removed every combination, or the matrix has no axes"),
        );
        return None;
    }
    Some(m)
}

fn binds(axis: &str, fields: &[&str]) -> bool {
    let head = axis.split('.').next().unwrap_or(axis);
    fields.contains(&head)
}

fn axis_binds_nothing(axis: &str, loc: Loc, fields: &[&str], kind: &str) -> Problem {
    let hint = did_you_mean(axis, fields.iter().copied()).unwrap_or_else(|| {
        format!(
            "an axis sets the param of its name; kind `{kind}` has params {}",
            fields
                .iter()
                .map(|f| format!("`{f}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    });
    Problem::new(
        loc,
        format!("matrix axis `{axis}` binds no param of kind `{kind}`"),
    )
    .hint(hint)
}

/// Whether an axis may list a value twice (a zipped one may: its tuples must differ).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Repeats {
    Allowed,
    Refused,
}

/// The first tuple of the zipped axes that occurs twice, as `(a=1, b=2)`.
fn repeated_tuple(zip: &[(String, Vec<serde_json::Value>)]) -> Option<String> {
    let len = zip.first().map_or(0, |(_, v)| v.len());
    let mut seen = std::collections::HashSet::new();
    (0..len).find_map(|i| {
        let tuple = zip
            .iter()
            .map(|(name, values)| format!("{name}={}", values[i]))
            .collect::<Vec<_>>()
            .join(", ");
        (!seen.insert(tuple.clone())).then(|| format!("({tuple})"))
    })
}

fn read_axis(
    name: &str,
    loc: Loc,
    value: &Node,
    fields: &[&str],
    kind: &str,
    repeats: Repeats,
    problems: &mut Vec<Problem>,
) -> Option<Vec<serde_json::Value>> {
    if !binds(name, fields) {
        problems.push(axis_binds_nothing(name, loc, fields, kind));
        return None;
    }
    if let Some(entries) = value.as_map()
        && let [(key, bounds)] = entries
        && key.name == "range"
    {
        return read_range(name, bounds, problems);
    }
    let Value::Seq(items) = &value.value else {
        problems.push(
            Problem::new(
                value.loc,
                format!(
                    "matrix axis `{name}` must be a list of values, found {}",
                    value.describe()
                ),
            )
            .hint(format!(
                "write `{name}: [a, b, c]`, or `{name}: {{ range: 10 }}` for 0, 1, …, 9"
            )),
        );
        return None;
    };
    if items.is_empty() {
        problems.push(Problem::new(
            value.loc,
            format!("matrix axis `{name}` has no values"),
        ));
        return None;
    }
    let mut values = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for item in items {
        if !is_scalar(item) {
            problems.push(Problem::new(
                item.loc,
                format!("matrix values are scalars, found {}", item.describe()),
            ));
            return None;
        }
        if matches!(item.value, Value::Float(f) if !f.is_finite()) {
            problems.push(Problem::new(
                item.loc,
                format!("matrix axis `{name}` lists a non-finite number; values must be finite"),
            ));
            return None;
        }
        let v = item.to_json();
        if !seen.insert(v.to_string()) && repeats == Repeats::Refused {
            problems.push(Problem::new(
                item.loc,
                format!("matrix axis `{name}` lists `{v}` twice"),
            ));
            return None;
        }
        values.push(v);
    }
    Some(values)
}

/// The most values one `range` axis may give (the pipeline's instance limit applies too).
const RANGE_MAX: i64 = 100_000;

/// `range: n` (0, 1, …, n − 1) or `range: [start, end]` (start, …, end − 1): integers.
fn read_range(
    name: &str,
    bounds: &Node,
    problems: &mut Vec<Problem>,
) -> Option<Vec<serde_json::Value>> {
    let pair = match &bounds.value {
        Value::Int(n) => Some((0, *n)),
        Value::Seq(items) => match items.as_slice() {
            [a, b] => match (&a.value, &b.value) {
                (Value::Int(a), Value::Int(b)) => Some((*a, *b)),
                _ => None,
            },
            _ => None,
        },
        _ => None,
    };
    let Some((start, end)) = pair else {
        problems.push(
            Problem::new(
                bounds.loc,
                format!(
                    "`range` of matrix axis `{name}` must be an integer n or a pair [start, end] of integers, found {}",
                    bounds.describe()
                ),
            )
            .hint(format!("write `{name}: {{ range: 10 }}` or `{name}: {{ range: [10, 20] }}`")),
        );
        return None;
    };
    if end <= start || end - start > RANGE_MAX {
        problems.push(
            Problem::new(
                bounds.loc,
                format!(
                    "`range` of matrix axis `{name}` gives {} values; it must give 1 to {RANGE_MAX}",
                    end.saturating_sub(start).max(0)
                ),
            )
            .hint("the range is half-open: [start, end) with start < end"),
        );
        return None;
    }
    Some((start..end).map(serde_json::Value::from).collect())
}

fn is_scalar(n: &Node) -> bool {
    matches!(
        n.value,
        Value::Bool(_) | Value::Int(_) | Value::Float(_) | Value::Str(_)
    )
}

fn read_rows(node: &Node, what: &str, problems: &mut Vec<Problem>) -> Vec<(Loc, Row)> {
    let Value::Seq(items) = &node.value else {
        problems.push(Problem::new(
            node.loc,
            format!("`{what}` is a list of mappings, found {}", node.describe()),
        ));
        return Vec::new();
    };
    let mut rows = Vec::new();
    for item in items {
        let Some(entries) = item.as_map() else {
            problems.push(Problem::new(
                item.loc,
                format!(
                    "an `{what}` entry is a mapping of axis to value, found {}",
                    item.describe()
                ),
            ));
            continue;
        };
        let mut row = Row::new();
        for (k, v) in entries {
            if !is_scalar(v) {
                problems.push(Problem::new(
                    v.loc,
                    format!("matrix values are scalars, found {}", v.describe()),
                ));
                continue;
            }
            row.insert(k.name.clone(), v.to_json());
        }
        rows.push((item.loc, row));
    }
    rows
}

#[cfg(test)]
mod tests;
