//! What a matrix row's values mean beside each other: equality (numbers by value), the
//! order of rows, the join key of a row's axes, an instance's name, and a stage's expansion
//! as its consumers and candidates see it.

use std::collections::BTreeSet;

use crate::engine::pipeline::matrix::Row;

/// Canonical text of `row` restricted to `keys`: the join key.
pub(super) fn project(row: &Row, keys: &BTreeSet<String>) -> String {
    let parts: Vec<(&String, &serde_json::Value)> =
        row.iter().filter(|(k, _)| keys.contains(*k)).collect();
    serde_json::to_string(&parts).expect("rows serialize")
}

/// Whether two axis values are equal (numbers by value: `0` and `0.0` are the same).
pub(super) fn same_value(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// Orders rows by their values, axis by axis (numbers numerically), so that a gathered
/// list does not depend on the order values are written in the file.
pub(super) fn compare_axes(a: &Row, b: &Row) -> std::cmp::Ordering {
    use serde_json::Value as J;
    fn value(a: &J, b: &J) -> std::cmp::Ordering {
        match (a, b) {
            (J::Number(x), J::Number(y)) => {
                let (x, y) = (x.as_f64().unwrap_or(0.0), y.as_f64().unwrap_or(0.0));
                x.total_cmp(&y)
            }
            (J::String(x), J::String(y)) => x.cmp(y),
            (J::Bool(x), J::Bool(y)) => x.cmp(y),
            _ => a.to_string().cmp(&b.to_string()),
        }
    }
    a.iter()
        .zip(b.iter())
        .map(|((ka, va), (kb, vb))| ka.cmp(kb).then_with(|| value(va, vb)))
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

/// `train[alpha=0.2,lambda=1]`.
pub(crate) fn instance_name(id: &str, axes: &Row) -> String {
    if axes.is_empty() {
        return id.to_string();
    }
    let parts: Vec<String> = axes
        .iter()
        .map(|(k, v)| match v {
            serde_json::Value::String(s) => format!("{k}={s}"),
            other => format!("{k}={other}"),
        })
        .collect();
    format!("{id}[{}]", parts.join(","))
}

/// A stage that expanded: the axes its instances carry and the instances.
pub(super) struct Expanded {
    pub(super) keys: BTreeSet<String>,
    pub(super) instances: Vec<usize>,
}
