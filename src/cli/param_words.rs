//! A params schema (JSON Schema, from the params struct) in words for `pipe stages KIND`:
//! "integer ≥ 0", "number", "one of `cpu`, `cuda`", "list of numbers", with its default
//! and doc comment.

use serde_json::Value;

/// One param, described.
pub(crate) struct ParamWords {
    pub(crate) name: String,
    pub(crate) kind: String,
    pub(crate) required: bool,
    pub(crate) default: Option<String>,
    pub(crate) doc: Option<String>,
}

/// Each of `fields` (in the struct's order) as `schema` describes it.
pub(crate) fn describe(schema: &Value, fields: &[&str]) -> Vec<ParamWords> {
    let required: Vec<&str> = schema["required"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(Value::as_str)
        .collect();
    fields
        .iter()
        .map(|&name| {
            let prop = &schema["properties"][name];
            let target = resolve(schema, prop);
            ParamWords {
                name: name.to_string(),
                kind: words(schema, prop),
                required: required.contains(&name),
                default: prop
                    .get("default")
                    .or_else(|| target.get("default"))
                    .map(Value::to_string),
                doc: prop
                    .get("description")
                    .or_else(|| target.get("description"))
                    .and_then(Value::as_str)
                    .map(|d| d.split_whitespace().collect::<Vec<_>>().join(" ")),
            }
        })
        .collect()
}

/// The definition a `$ref` points to (else the node itself).
fn resolve<'a>(root: &'a Value, node: &'a Value) -> &'a Value {
    match node.get("$ref").and_then(Value::as_str) {
        Some(r) => r
            .strip_prefix("#/$defs/")
            .and_then(|name| root["$defs"].get(name))
            .unwrap_or(node),
        None => node,
    }
}

/// A schema node in words.
fn words(root: &Value, node: &Value) -> String {
    let node = resolve(root, node);
    if let Some(values) = node.get("enum").and_then(Value::as_array) {
        return one_of(values.iter());
    }
    if let Some(c) = node.get("const") {
        return format!("`{}`", text(c));
    }
    for alt in ["oneOf", "anyOf"] {
        if let Some(variants) = node.get(alt).and_then(Value::as_array) {
            // Unit variants documented one by one, or an `Option`.
            let consts: Option<Vec<&Value>> = variants
                .iter()
                .map(|v| {
                    resolve(root, v)
                        .get("const")
                        .or_else(|| single_enum(resolve(root, v)))
                })
                .collect();
            if let Some(c) = consts {
                return one_of(c.into_iter());
            }
            let non_null: Vec<&Value> = variants
                .iter()
                .filter(|v| v.get("type").and_then(Value::as_str) != Some("null"))
                .collect();
            if let [one] = non_null.as_slice()
                && non_null.len() < variants.len()
            {
                return format!("{} or null", words(root, one));
            }
            return variants
                .iter()
                .map(|v| words(root, v))
                .collect::<Vec<_>>()
                .join(" or ");
        }
    }
    match node.get("type") {
        Some(Value::String(t)) => typed(root, node, t),
        Some(Value::Array(ts)) => {
            let ts: Vec<&str> = ts.iter().filter_map(Value::as_str).collect();
            let main: Vec<String> = ts
                .iter()
                .filter(|t| **t != "null")
                .map(|t| typed(root, node, t))
                .collect();
            let s = main.join(" or ");
            if ts.contains(&"null") {
                format!("{s} or null")
            } else {
                s
            }
        }
        _ => "any value".to_string(),
    }
}

fn single_enum(node: &Value) -> Option<&Value> {
    match node
        .get("enum")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
    {
        Some([one]) => Some(one),
        _ => None,
    }
}

fn typed(root: &Value, node: &Value, t: &str) -> String {
    let range = |base: &str| {
        let (lo, hi) = (node.get("minimum"), node.get("maximum"));
        match (lo, hi) {
            (Some(l), Some(h)) => format!("{base} in [{l}, {h}]"),
            (Some(l), None) => format!("{base} ≥ {l}"),
            (None, Some(h)) => format!("{base} ≤ {h}"),
            (None, None) => base.to_string(),
        }
    };
    match t {
        "integer" => range("integer"),
        "number" => range("number"),
        "string" => "string".to_string(),
        "boolean" => "true or false".to_string(),
        "array" => match node.get("items") {
            Some(items)
                if node.get("minItems").is_some()
                    && node.get("minItems") == node.get("maxItems") =>
            {
                format!(
                    "list of {} {}",
                    node["minItems"],
                    plural(&words(root, items))
                )
            }
            Some(items) => format!("list of {}", plural(&words(root, items))),
            None => "list".to_string(),
        },
        "object" => match node.get("additionalProperties") {
            Some(v) if v.is_object() => format!("mapping of names to {}", plural(&words(root, v))),
            _ => "mapping".to_string(),
        },
        other => other.to_string(),
    }
}

/// "integer ≥ 0" → "integers ≥ 0", "number" → "numbers".
fn plural(w: &str) -> String {
    for (one, many) in [
        ("integer", "integers"),
        ("number", "numbers"),
        ("string", "strings"),
    ] {
        if let Some(rest) = w.strip_prefix(one) {
            return format!("{many}{rest}");
        }
    }
    w.to_string()
}

fn one_of<'a>(values: impl Iterator<Item = &'a Value>) -> String {
    let names: Vec<String> = values.map(|v| format!("`{}`", text(v))).collect();
    format!("one of {}", names.join(", "))
}

fn text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_read_as_words() {
        let schema = serde_json::json!({
            "properties": {
                "epochs": { "type": "integer", "format": "uint", "minimum": 0, "default": 5, "description": "Passes." },
                "device": { "$ref": "#/$defs/Device", "default": "cpu" },
                "band": { "type": "array", "items": { "type": "number" }, "minItems": 2, "maxItems": 2 },
                "seed": { "type": "integer", "format": "uint64", "minimum": 0 },
                "note": { "type": ["string", "null"] }
            },
            "required": ["seed"],
            "$defs": { "Device": { "type": "string", "enum": ["cpu", "cuda"] } }
        });
        let w = describe(&schema, &["epochs", "device", "band", "seed", "note"]);
        assert_eq!(w[0].kind, "integer ≥ 0");
        assert_eq!(w[0].default.as_deref(), Some("5"));
        assert_eq!(w[0].doc.as_deref(), Some("Passes."));
        assert_eq!(w[1].kind, "one of `cpu`, `cuda`");
        assert_eq!(w[2].kind, "list of 2 numbers");
        assert!(w[3].required && !w[0].required);
        assert_eq!(w[4].kind, "string or null");
    }
}
