//! Which settings a report may pool: trials it aggregates into one row must differ only in
//! what it aggregates over (their seeds). A setting that varies inside a row — a `lambda`
//! axis added to a sweep the report groups by α only — would be averaged away without a
//! word, so the report refuses it, naming the setting and its values.

use std::collections::{BTreeMap, BTreeSet};

use serde_json::Value;

/// Each leaf of `v` by its dotted path (`model.data.size`).
fn leaves(v: &Value, at: &str, out: &mut BTreeMap<String, String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let path = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                leaves(x, &path, out);
            }
        }
        other => {
            out.insert(at.to_string(), other.to_string());
        }
    }
}

/// The first setting (dotted path) whose value differs between `members`, with its values,
/// among the leaves `compared` keeps; `None` when they all agree.
pub fn differing_setting(
    members: &[Value],
    compared: impl Fn(&str) -> bool,
) -> Option<(String, BTreeSet<String>)> {
    let mut values: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for m in members {
        let mut l = BTreeMap::new();
        leaves(m, "", &mut l);
        for (path, v) in l.into_iter().filter(|(p, _)| compared(p)) {
            values.entry(path).or_default().insert(v);
        }
    }
    values.into_iter().find(|(_, vs)| vs.len() > 1)
}

/// Whether a dotted path names a seed (what a report aggregates over).
pub fn is_seed(path: &str) -> bool {
    path.rsplit('.')
        .next()
        .is_some_and(|leaf| leaf.ends_with("seed"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn names_the_one_setting_that_differs_and_ignores_seeds() {
        let a = json!({ "model": { "lambda": 0.1, "seed": 1, "data": { "size": 10, "seed": 4 } } });
        let b = json!({ "model": { "lambda": 1.0, "seed": 2, "data": { "size": 10, "seed": 5 } } });
        let same =
            json!({ "model": { "lambda": 0.1, "seed": 3, "data": { "size": 10, "seed": 6 } } });
        let keep = |p: &str| !is_seed(p);
        assert_eq!(differing_setting(&[a.clone(), same], keep), None);
        let (path, values) = differing_setting(&[a, b], keep).unwrap();
        assert_eq!(path, "model.lambda");
        assert_eq!(values, BTreeSet::from(["0.1".into(), "1.0".into()]));
        assert!(is_seed("model.data.noise_seed") && !is_seed("model.seeds_used.n"));
    }
}
