//! Which fields of two JSON values differ, with both values: what `merge` and `generate` say when
//! two `dataset.json` files do not describe the same dataset (`seed: 1 vs 99`,
//! `recipe.camera.fov_deg: [10, 140] vs [20, 100]`).

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

use serde_json::Value;

/// A value longer than this is shortened in a message; the message is for a person, and
/// `dataset.json` holds the whole value.
const MAX_VALUE_CHARS: usize = 72;

/// Differences listed in full; the rest are counted.
const MAX_LISTED: usize = 12;

/// One field in which two values differ: its path and both values, compact.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Difference {
    /// `seed`, `recipe.camera.fov_deg`, `recipe.camera.distance_m.points[2]`,
    /// `assets[id=polyhaven-blender-data/city.exr].sha256`.
    pub field: String,
    /// The first value, or `(absent)`.
    pub left: String,
    /// The second value, or `(absent)`.
    pub right: String,
}

impl Difference {
    pub fn new(
        field: impl Into<String>,
        left: impl Into<String>,
        right: impl Into<String>,
    ) -> Self {
        Difference {
            field: field.into(),
            left: left.into(),
            right: right.into(),
        }
    }

    /// The first component of the path: `recipe` for `recipe.camera.fov_deg`.
    pub fn top_field(&self) -> &str {
        let end = self.field.find(['.', '[']).unwrap_or(self.field.len());
        &self.field[..end]
    }
}

impl fmt::Display for Difference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {} vs {}", self.field, self.left, self.right)
    }
}

/// The differences between two datasets' identities, in field order.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Differences(pub Vec<Difference>);

impl Differences {
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The top-level fields that differ, for a sentence: `seed`, `recipe and seed`,
    /// `recipe, seed and body`.
    pub fn summary(&self) -> String {
        let mut fields: Vec<&str> = Vec::new();
        for d in &self.0 {
            if !fields.contains(&d.top_field()) {
                fields.push(d.top_field());
            }
        }
        match fields.as_slice() {
            [] => "identity".to_string(),
            [one] => (*one).to_string(),
            [init @ .., last] => format!("{} and {last}", init.join(", ")),
        }
    }
}

/// One difference per line, each indented, the first after a line break; past
/// [`MAX_LISTED`] the rest are counted.
impl fmt::Display for Differences {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for d in self.0.iter().take(MAX_LISTED) {
            write!(f, "\n  {d}")?;
        }
        if self.0.len() > MAX_LISTED {
            write!(f, "\n  ... and {} more", self.0.len() - MAX_LISTED)?;
        }
        Ok(())
    }
}

/// Every place where `left` and `right` differ, below `path` (empty at the top), in key order.
///
/// Objects are compared key by key; arrays of objects or arrays element by element (arrays of
/// objects that each have a unique string `id`, such as `assets`, by id, so one asset more or
/// less is one difference); anything else, an array of numbers included, as a whole.
pub fn differences(path: &str, left: &Value, right: &Value) -> Vec<Difference> {
    let mut out = Vec::new();
    collect(path, Some(left), Some(right), &mut out);
    out
}

fn collect(path: &str, left: Option<&Value>, right: Option<&Value>, out: &mut Vec<Difference>) {
    if left == right {
        return;
    }
    match (left, right) {
        (Some(Value::Object(l)), Some(Value::Object(r))) => {
            let keys: BTreeSet<&String> = l.keys().chain(r.keys()).collect();
            for key in keys {
                collect(&join(path, key), l.get(key), r.get(key), out);
            }
        }
        (Some(Value::Array(l)), Some(Value::Array(r))) => {
            if let (Some(l_ids), Some(r_ids)) = (by_id(l), by_id(r)) {
                let ids: BTreeSet<&str> = l_ids.keys().chain(r_ids.keys()).copied().collect();
                for id in ids {
                    let at = format!("{path}[id={id}]");
                    collect(&at, l_ids.get(id).copied(), r_ids.get(id).copied(), out);
                }
            } else if l.len() == r.len() && l.iter().chain(r).any(is_container) {
                for (i, (a, b)) in l.iter().zip(r).enumerate() {
                    collect(&format!("{path}[{i}]"), Some(a), Some(b), out);
                }
            } else {
                out.push(Difference::new(path, render(left), render(right)));
            }
        }
        _ => out.push(Difference::new(path, render(left), render(right))),
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn is_container(value: &Value) -> bool {
    matches!(value, Value::Object(_) | Value::Array(_))
}

/// The elements by their `id`, when every element is an object with a string `id` and no id
/// repeats.
fn by_id(items: &[Value]) -> Option<BTreeMap<&str, &Value>> {
    let mut map = BTreeMap::new();
    for item in items {
        let id = item.get("id")?.as_str()?;
        if map.insert(id, item).is_some() {
            return None;
        }
    }
    (!map.is_empty()).then_some(map)
}

/// A value as a person reads it: compact JSON, whole numbers without `.0`, shortened past
/// [`MAX_VALUE_CHARS`].
fn render(value: Option<&Value>) -> String {
    let Some(value) = value else {
        return "(absent)".to_string();
    };
    let mut text = String::new();
    write_compact(value, &mut text);
    if text.chars().count() > MAX_VALUE_CHARS {
        let mut short: String = text.chars().take(MAX_VALUE_CHARS - 3).collect();
        short.push_str("...");
        return short;
    }
    text
}

fn write_compact(value: &Value, out: &mut String) {
    match value {
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() && x.fract() == 0.0 && x.abs() < 1e15 => {
                out.push_str(&format!("{}", x as i64));
            }
            _ => out.push_str(&n.to_string()),
        },
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                write_compact(item, out);
            }
            out.push(']');
        }
        Value::Object(map) => {
            out.push('{');
            for (i, (key, item)) in map.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                out.push_str(&format!("{key:?}: "));
                write_compact(item, out);
            }
            out.push('}');
        }
        other => out.push_str(&other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn lines(left: Value, right: Value) -> Vec<String> {
        differences("", &left, &right)
            .iter()
            .map(ToString::to_string)
            .collect()
    }

    #[test]
    fn each_differing_leaf_is_named_with_both_values() {
        let left = json!({
            "seed": 1,
            "recipe": {"camera": {"fov_deg": [10.0, 140.0], "near_m": 0.01}, "name": "a"},
        });
        let right = json!({
            "seed": 99,
            "recipe": {"camera": {"fov_deg": [20.0, 100.0], "near_m": 0.01}, "name": "a"},
        });
        assert_eq!(
            lines(left, right),
            [
                "recipe.camera.fov_deg: [10, 140] vs [20, 100]",
                "seed: 1 vs 99"
            ]
        );
        assert!(differences("", &json!({"a": [1]}), &json!({"a": [1]})).is_empty());
    }

    #[test]
    fn missing_keys_tables_and_ided_lists_are_compared_where_they_differ() {
        let left = json!({
            "points": [[0.5, 1.0], [0.6, 0.25]],
            "assets": [{"id": "a", "sha256": "00"}, {"id": "b", "sha256": "11"}],
            "renderer": {"driver": "llvmpipe"},
        });
        let right = json!({
            "points": [[0.5, 1.0], [0.6, 0.3]],
            "assets": [{"id": "b", "sha256": "12"}],
            "renderer": null,
            "extra": "x",
        });
        assert_eq!(
            lines(left, right),
            [
                "assets[id=a]: {\"id\": \"a\", \"sha256\": \"00\"} vs (absent)",
                "assets[id=b].sha256: \"11\" vs \"12\"",
                "extra: (absent) vs \"x\"",
                "points[1]: [0.6, 0.25] vs [0.6, 0.3]",
                "renderer: {\"driver\": \"llvmpipe\"} vs null",
            ]
        );
    }

    #[test]
    fn long_values_are_shortened_and_long_lists_counted() {
        let long = "x".repeat(200);
        let d = &differences("body.sha256", &json!(long), &json!("y"))[0];
        assert_eq!(d.field, "body.sha256");
        assert_eq!(d.left.chars().count(), MAX_VALUE_CHARS);
        assert!(d.left.ends_with("..."), "{}", d.left);

        let many = Differences(
            (0..MAX_LISTED + 3)
                .map(|i| Difference::new(format!("recipe.k{i}"), "1", "2"))
                .collect(),
        );
        let text = many.to_string();
        assert_eq!(text.lines().count(), MAX_LISTED + 2, "{text}");
        assert!(text.ends_with("... and 3 more"), "{text}");
    }

    #[test]
    fn the_summary_names_each_top_level_field_once() {
        let d = |f: &str| Difference::new(f, "1", "2");
        let one = Differences(vec![d("seed")]);
        assert_eq!(one.summary(), "seed");
        let three = Differences(vec![
            d("recipe.camera.fov_deg"),
            d("recipe.seed"),
            d("seed"),
            d("assets[id=a].sha256"),
        ]);
        assert_eq!(three.summary(), "recipe, seed and assets");
    }
}
