//! Reading JSON records field by field, so that a missing or mistyped field is reported with its
//! full path (`camera.K[1][2]`) instead of serde's line and column.

use serde_json::Value;

/// A field that is missing or has the wrong type or shape.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field `{path}`: expected {expected}, found {found}")]
pub struct SchemaError {
    pub path: String,
    pub expected: String,
    pub found: String,
}

/// A possibly missing JSON value together with the path it was reached by.
#[derive(Debug, Clone)]
pub struct Field<'a> {
    value: Option<&'a Value>,
    path: String,
}

/// A short description of what a value is, for error messages.
pub fn describe(value: &Value) -> String {
    match value {
        Value::Null => "null".into(),
        Value::Bool(b) => format!("boolean {b}"),
        Value::Number(n) => format!("number {n}"),
        Value::String(s) if s.len() > 40 => format!("a string of {} bytes", s.len()),
        Value::String(s) => format!("string {s:?}"),
        Value::Array(a) => format!("an array of {}", a.len()),
        Value::Object(_) => "an object".into(),
    }
}

impl<'a> Field<'a> {
    /// The top of a document; `path` is empty for a record's own fields.
    pub fn root(value: &'a Value) -> Self {
        Field {
            value: Some(value),
            path: String::new(),
        }
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    /// The member `key` of this object (missing if this is not an object).
    pub fn get(&self, key: &str) -> Field<'a> {
        let path = if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        };
        Field {
            value: self.value.and_then(|v| v.get(key)),
            path,
        }
    }

    fn error(&self, expected: impl Into<String>) -> SchemaError {
        SchemaError {
            path: self.path.clone(),
            expected: expected.into(),
            found: self
                .value
                .map_or_else(|| "nothing (the field is missing)".into(), describe),
        }
    }

    /// The value, which must be present.
    pub fn value(&self) -> Result<&'a Value, SchemaError> {
        self.value.ok_or_else(|| self.error("a value"))
    }

    /// True when the field is present and `null`.
    pub fn is_null(&self) -> bool {
        matches!(self.value, Some(Value::Null))
    }

    pub fn f64(&self) -> Result<f64, SchemaError> {
        self.value
            .and_then(Value::as_f64)
            .ok_or_else(|| self.error("a number"))
    }

    /// `None` for `null`, else a number.
    pub fn opt_f64(&self) -> Result<Option<f64>, SchemaError> {
        if self.is_null() {
            Ok(None)
        } else {
            self.f64().map(Some)
        }
    }

    pub fn u64(&self) -> Result<u64, SchemaError> {
        self.value
            .and_then(Value::as_u64)
            .ok_or_else(|| self.error("a non-negative integer"))
    }

    pub fn str(&self) -> Result<&'a str, SchemaError> {
        self.value
            .and_then(Value::as_str)
            .ok_or_else(|| self.error("a string"))
    }

    pub fn bool(&self) -> Result<bool, SchemaError> {
        self.value
            .and_then(Value::as_bool)
            .ok_or_else(|| self.error("a boolean"))
    }

    /// The elements of an array, as fields with indexed paths.
    pub fn items(&self) -> Result<Vec<Field<'a>>, SchemaError> {
        let items = self
            .value
            .and_then(Value::as_array)
            .ok_or_else(|| self.error("an array"))?;
        Ok(items
            .iter()
            .enumerate()
            .map(|(i, v)| Field {
                value: Some(v),
                path: format!("{}[{i}]", self.path),
            })
            .collect())
    }

    /// An array of exactly `n` elements.
    pub fn items_exact(&self, n: usize) -> Result<Vec<Field<'a>>, SchemaError> {
        let items = self.items()?;
        if items.len() == n {
            Ok(items)
        } else {
            Err(self.error(format!("an array of {n}")))
        }
    }

    /// An array of numbers of any length.
    pub fn vec_f64(&self) -> Result<Vec<f64>, SchemaError> {
        self.items()?.iter().map(Field::f64).collect()
    }

    /// An array of exactly `N` numbers.
    pub fn array<const N: usize>(&self) -> Result<[f64; N], SchemaError> {
        let items = self.items_exact(N)?;
        let mut out = [0.0; N];
        for (slot, item) in out.iter_mut().zip(&items) {
            *slot = item.f64()?;
        }
        Ok(out)
    }

    /// An array of `rows` arrays of `C` numbers each.
    pub fn rows<const C: usize>(&self, rows: usize) -> Result<Vec<[f64; C]>, SchemaError> {
        self.items_exact(rows)?
            .iter()
            .map(Field::array::<C>)
            .collect()
    }

    /// A 3x3 matrix as an array of three rows.
    pub fn mat3(&self) -> Result<[[f64; 3]; 3], SchemaError> {
        let rows = self.rows::<3>(3)?;
        Ok([rows[0], rows[1], rows[2]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_full_path_and_what_was_found() {
        let v: Value =
            serde_json::json!({"camera": {"K": [[1, 0, 2], [0, 1, "x"], [0, 0, 1]]}, "n": -3});
        let root = Field::root(&v);
        let err = root.get("camera").get("K").mat3().unwrap_err();
        assert_eq!(err.path, "camera.K[1][2]");
        assert_eq!(err.found, "string \"x\"");
        let err = root.get("camera").get("fov_deg").f64().unwrap_err();
        assert_eq!(err.path, "camera.fov_deg");
        assert!(err.found.contains("missing"), "{err}");
        assert_eq!(
            root.get("n").u64().unwrap_err().expected,
            "a non-negative integer"
        );
        let err = root.get("camera").get("K").rows::<3>(4).unwrap_err();
        assert_eq!(
            (err.expected.as_str(), err.found.as_str()),
            ("an array of 4", "an array of 3")
        );
    }

    #[test]
    fn values_of_the_right_type_are_read() {
        let v: Value = serde_json::json!({"a": [1.5, 2], "t": null, "b": true, "s": "id"});
        let root = Field::root(&v);
        assert_eq!(root.get("a").array::<2>().unwrap(), [1.5, 2.0]);
        assert_eq!(root.get("t").opt_f64().unwrap(), None);
        assert!(root.get("b").bool().unwrap());
        assert_eq!(root.get("s").str().unwrap(), "id");
    }
}
