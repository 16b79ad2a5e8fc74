//! Typed reads of written values: a key's value or its default, with errors that name the file,
//! the line and column, the dotted key, what was expected and what was found.

use pdhuman_camera::{Density, Shape};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use toml::Value;

use crate::error::{Location, RecipeError};
use crate::file::Written;

/// The recipe text and its name, for messages.
#[derive(Clone, Copy)]
pub(crate) struct Source<'a> {
    pub file: &'a str,
    pub text: &'a str,
}

impl Source<'_> {
    pub(crate) fn location(&self, value: &Written) -> Location {
        Location::of_offset(self.text, value.span().start)
    }
}

/// One table of the recipe, read key by key.
pub(crate) struct Table<'a> {
    source: Source<'a>,
    /// Dotted path of this table; empty at the top level.
    path: &'static str,
}

impl<'a> Table<'a> {
    pub(crate) fn new(source: Source<'a>, path: &'static str) -> Self {
        Self { source, path }
    }

    /// The table at dotted `path` in the same recipe (e.g. `appearance.wardrobe`).
    pub(crate) fn nested(&self, path: &'static str) -> Table<'a> {
        Table::new(self.source, path)
    }

    pub(crate) fn file(&self) -> &'a str {
        self.source.file
    }

    /// Where `value` is written; `None` for a default.
    pub(crate) fn location(&self, value: Option<&Written>) -> Option<Location> {
        value.map(|value| self.source.location(value))
    }

    /// The dotted name of `key` in this table, as messages show it.
    pub(crate) fn field(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// `key` (written as `value`, or `None` where the default is at fault) is not what was
    /// expected.
    pub(crate) fn invalid(
        &self,
        key: &str,
        value: Option<&Written>,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> RecipeError {
        RecipeError::Invalid {
            file: self.source.file.to_owned(),
            at: self.location(value),
            field: self.field(key),
            expected: expected.into(),
            found: found.into(),
        }
    }

    pub(crate) fn required_string(
        &self,
        key: &str,
        value: Option<&Written>,
        expected: &'static str,
    ) -> Result<String, RecipeError> {
        match value {
            None => Err(RecipeError::Missing {
                file: self.source.file.to_owned(),
                field: self.field(key),
                expected,
            }),
            Some(_) => self.string(key, value, ""),
        }
    }

    pub(crate) fn string(
        &self,
        key: &str,
        value: Option<&Written>,
        default: &str,
    ) -> Result<String, RecipeError> {
        match value.map(|v| (v, v.get_ref())) {
            None => Ok(default.to_owned()),
            Some((_, Value::String(s))) => Ok(s.clone()),
            Some((v, other)) => Err(self.invalid(key, Some(v), "a string", describe(other))),
        }
    }

    pub(crate) fn boolean(
        &self,
        key: &str,
        value: Option<&Written>,
        default: bool,
    ) -> Result<bool, RecipeError> {
        match value.map(|v| (v, v.get_ref())) {
            None => Ok(default),
            Some((_, Value::Boolean(b))) => Ok(*b),
            Some((v, other)) => Err(self.invalid(key, Some(v), "a boolean", describe(other))),
        }
    }

    pub(crate) fn integer(
        &self,
        key: &str,
        value: Option<&Written>,
        default: i64,
    ) -> Result<i64, RecipeError> {
        match value.map(|v| (v, v.get_ref())) {
            None => Ok(default),
            Some((_, Value::Integer(i))) => Ok(*i),
            Some((v, other)) => Err(self.invalid(key, Some(v), "an integer", describe(other))),
        }
    }

    /// A finite number; TOML integers are accepted where a float is meant (`fov_deg = [10, 140]`).
    pub(crate) fn number(
        &self,
        key: &str,
        value: Option<&Written>,
        default: f64,
    ) -> Result<f64, RecipeError> {
        match value {
            None => Ok(default),
            Some(v) => finite_number(v.get_ref()).ok_or_else(|| {
                self.invalid(key, Some(v), "a finite number", describe(v.get_ref()))
            }),
        }
    }

    pub(crate) fn numbers(
        &self,
        key: &str,
        value: Option<&Written>,
        default: &[f64],
    ) -> Result<Vec<f64>, RecipeError> {
        const EXPECTED: &str = "an array of finite numbers";
        match value.map(|v| (v, v.get_ref())) {
            None => Ok(default.to_vec()),
            Some((v, Value::Array(items))) => items
                .iter()
                .map(|item| {
                    finite_number(item).ok_or_else(|| {
                        let found = format!("an element {}", describe(item));
                        self.invalid(key, Some(v), EXPECTED, found)
                    })
                })
                .collect(),
            Some((v, other)) => Err(self.invalid(key, Some(v), EXPECTED, describe(other))),
        }
    }

    /// A `[min, max]` pair of finite numbers (ordering is checked by whoever knows the bounds).
    pub(crate) fn pair(
        &self,
        key: &str,
        value: Option<&Written>,
        default: [f64; 2],
    ) -> Result<[f64; 2], RecipeError> {
        let values = self.numbers(key, value, &default)?;
        <[f64; 2]>::try_from(values.as_slice()).map_err(|_| {
            self.invalid(
                key,
                value,
                "a [min, max] array of two finite numbers",
                format!("an array of {} numbers", values.len()),
            )
        })
    }

    /// A sampling density: a `[min, max]` pair (uniform) or a table naming a shape (the camera
    /// crate's [`Shape`]; whether its support fits the key is checked by whoever knows the
    /// bounds).
    pub(crate) fn density(
        &self,
        key: &str,
        value: Option<&Written>,
        default: &Density,
    ) -> Result<Density, RecipeError> {
        const EXPECTED: &str = "a [min, max] pair (uniform) or a density table such as \
            { density = \"power\", range = [min, max], exponent = 2 } or \
            { density = \"piecewise_linear\", points = [[x, weight], ...] }";
        match value.map(|v| (v, v.get_ref())) {
            None => Ok(default.clone()),
            Some((v, Value::Array(_))) => self.pair(key, Some(v), [0.0; 2]).map(Density::Uniform),
            Some((v, table @ Value::Table(_))) => Shape::deserialize(table.clone())
                .map(Density::Shaped)
                .map_err(|e| self.invalid(key, Some(v), EXPECTED, e.to_string())),
            Some((v, other)) => Err(self.invalid(key, Some(v), EXPECTED, describe(other))),
        }
    }

    /// One of the words a serde enum is spelt with in files (`"msaa4"`); `expected` lists them.
    pub(crate) fn keyword<T: DeserializeOwned>(
        &self,
        key: &str,
        value: Option<&Written>,
        default: T,
        expected: &'static str,
    ) -> Result<T, RecipeError> {
        match value {
            None => Ok(default),
            Some(v) => T::deserialize(v.get_ref().clone())
                .map_err(|_| self.invalid(key, Some(v), expected, describe(v.get_ref()))),
        }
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
