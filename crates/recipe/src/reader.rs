//! A typed view of one TOML table that reports errors with the recipe file and the dotted key,
//! rejects unknown keys with a suggestion, and falls back to defaults for absent keys.

use toml::Value;

use crate::RecipeError;

pub(crate) struct Table<'a> {
    file: &'a str,
    /// Dotted path of this table; empty at the top level.
    path: String,
    /// `None` when the table is absent from the recipe: every key takes its default.
    map: Option<&'a toml::Table>,
}

impl<'a> Table<'a> {
    /// Wraps `map`, failing on the first key (in key order) that `allowed` does not list.
    pub(crate) fn new(
        file: &'a str,
        path: String,
        map: Option<&'a toml::Table>,
        allowed: &[&'static str],
    ) -> Result<Self, RecipeError> {
        if let Some(unknown) = map.and_then(|m| m.keys().find(|k| !allowed.contains(&k.as_str()))) {
            return Err(RecipeError::UnknownKey {
                file: file.to_owned(),
                key: unknown.clone(),
                location: if path.is_empty() {
                    "at the top level".to_owned()
                } else {
                    format!("in [{path}]")
                },
                suggestion: suggest(unknown, allowed),
            });
        }
        Ok(Self { file, path, map })
    }

    pub(crate) fn file(&self) -> &'a str {
        self.file
    }

    /// The dotted name of `key` in this table, as messages show it.
    pub(crate) fn field(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    pub(crate) fn invalid(
        &self,
        key: &str,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> RecipeError {
        RecipeError::Invalid {
            file: self.file.to_owned(),
            field: self.field(key),
            expected: expected.into(),
            found: found.into(),
        }
    }

    /// The raw value of `key`, for sub-schemas other crates define.
    pub(crate) fn raw(&self, key: &str) -> Option<&'a Value> {
        self.value(key)
    }

    fn value(&self, key: &str) -> Option<&'a Value> {
        self.map.and_then(|m| m.get(key))
    }

    /// The sub-table `key` (absent = all defaults), checked against its own allowed keys.
    pub(crate) fn table(
        &self,
        key: &str,
        allowed: &[&'static str],
    ) -> Result<Table<'a>, RecipeError> {
        let map = match self.value(key) {
            None => None,
            Some(Value::Table(t)) => Some(t),
            Some(other) => return Err(self.invalid(key, "a table", describe(other))),
        };
        Table::new(self.file, self.field(key), map, allowed)
    }

    pub(crate) fn required_string(
        &self,
        key: &str,
        expected: &'static str,
    ) -> Result<String, RecipeError> {
        match self.value(key) {
            None => Err(RecipeError::Missing {
                file: self.file.to_owned(),
                field: self.field(key),
                expected,
            }),
            Some(_) => self.string(key, ""),
        }
    }

    pub(crate) fn string(&self, key: &str, default: &str) -> Result<String, RecipeError> {
        match self.value(key) {
            None => Ok(default.to_owned()),
            Some(Value::String(s)) => Ok(s.clone()),
            Some(other) => Err(self.invalid(key, "a string", describe(other))),
        }
    }

    pub(crate) fn boolean(&self, key: &str, default: bool) -> Result<bool, RecipeError> {
        match self.value(key) {
            None => Ok(default),
            Some(Value::Boolean(b)) => Ok(*b),
            Some(other) => Err(self.invalid(key, "a boolean", describe(other))),
        }
    }

    pub(crate) fn integer(&self, key: &str, default: i64) -> Result<i64, RecipeError> {
        match self.value(key) {
            None => Ok(default),
            Some(Value::Integer(i)) => Ok(*i),
            Some(other) => Err(self.invalid(key, "an integer", describe(other))),
        }
    }

    /// A finite number; TOML integers are accepted where a float is meant (`fov_deg = [10, 140]`).
    pub(crate) fn number(&self, key: &str, default: f64) -> Result<f64, RecipeError> {
        match self.value(key) {
            None => Ok(default),
            Some(v) => {
                finite_number(v).ok_or_else(|| self.invalid(key, "a finite number", describe(v)))
            }
        }
    }

    pub(crate) fn numbers(&self, key: &str, default: &[f64]) -> Result<Vec<f64>, RecipeError> {
        match self.value(key) {
            None => Ok(default.to_vec()),
            Some(Value::Array(items)) => items
                .iter()
                .map(|v| {
                    finite_number(v).ok_or_else(|| {
                        self.invalid(
                            key,
                            "an array of finite numbers",
                            format!("an element {}", describe(v)),
                        )
                    })
                })
                .collect(),
            Some(other) => Err(self.invalid(key, "an array of finite numbers", describe(other))),
        }
    }

    /// A `[min, max]` pair of finite numbers (ordering is checked by whoever knows the bounds).
    pub(crate) fn pair(&self, key: &str, default: [f64; 2]) -> Result<[f64; 2], RecipeError> {
        let values = self.numbers(key, &default)?;
        <[f64; 2]>::try_from(values.as_slice()).map_err(|_| {
            self.invalid(
                key,
                "a [min, max] array of two finite numbers",
                format!("an array of {} numbers", values.len()),
            )
        })
    }
}

fn finite_number(value: &Value) -> Option<f64> {
    match value {
        // Recipe integers are small; the conversion is exact below 2^53.
        Value::Integer(i) => Some(*i as f64),
        Value::Float(f) if f.is_finite() => Some(*f),
        _ => None,
    }
}

/// A short description of a TOML value for "found ..." in messages.
pub(crate) fn describe(value: &Value) -> String {
    match value {
        Value::String(s) => format!("the string \"{s}\""),
        Value::Integer(i) => format!("the integer {i}"),
        Value::Float(f) => format!("the number {f}"),
        Value::Boolean(b) => format!("the boolean {b}"),
        Value::Datetime(d) => format!("the date-time {d}"),
        Value::Array(a) => format!("an array of {} values", a.len()),
        Value::Table(_) => "a table".to_owned(),
    }
}

/// The allowed key closest to a misspelt one: a small edit distance, or a prefix relation
/// (`fov` -> `fov_deg`), whichever is closest by edit distance.
fn suggest(unknown: &str, allowed: &[&'static str]) -> Option<&'static str> {
    let max_distance = (unknown.chars().count() / 3).max(2);
    allowed
        .iter()
        .map(|&candidate| (strsim::levenshtein(unknown, candidate), candidate))
        .filter(|&(distance, candidate)| {
            distance <= max_distance
                || candidate.starts_with(unknown)
                || unknown.starts_with(candidate)
        })
        .min_by_key(|&(distance, _)| distance)
        .map(|(_, candidate)| candidate)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions_cover_typos_and_missing_units() {
        let keys = ["fov_deg", "distance_m", "fill", "roll_deg"];
        assert_eq!(suggest("fov", &keys), Some("fov_deg"));
        assert_eq!(suggest("distance", &keys), Some("distance_m"));
        assert_eq!(suggest("fil", &keys), Some("fill"));
        assert_eq!(suggest("rol_deg", &keys), Some("roll_deg"));
        assert_eq!(suggest("background", &keys), None);
    }
}
