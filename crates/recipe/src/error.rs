use std::fmt;
use std::path::PathBuf;

use thiserror::Error;

/// Recipe problems. Every message starts from the recipe file, with the line and column where
/// the offending key or value is written (`ci.toml:3:11`), and names the dotted key
/// (`camera.fov_deg`), what was expected and what was found.
#[derive(Debug, Error)]
pub enum RecipeError {
    #[error("cannot read recipe {file}: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },

    /// The text is not TOML; the message carries toml's line, column and excerpt.
    #[error("{file} is not valid TOML: {message}")]
    Syntax { file: String, message: String },

    #[error(
        "unknown key `{key}` {table} of {file}{}{}",
        suffix(at),
        suggestion.map(|s| format!("; did you mean `{s}`?")).unwrap_or_default()
    )]
    UnknownKey {
        file: String,
        at: Option<Location>,
        key: String,
        /// `in [camera]` or `at the top level`.
        table: String,
        suggestion: Option<&'static str>,
    },

    #[error("{file}: missing required key `{field}` (expected {expected})")]
    Missing {
        file: String,
        field: String,
        expected: &'static str,
    },

    /// `at` is `None` when the value at fault was not written: a default that conflicts with a
    /// written key (`tau_max` below a written `tau_min`).
    #[error("{file}{}: `{field}`: expected {expected}, found {found}", suffix(at))]
    Invalid {
        file: String,
        at: Option<Location>,
        field: String,
        expected: String,
        found: String,
    },

    /// A value the recipe's serde schema itself refuses (a key written as a value that must be a
    /// table, or a `[pose]` setting the pose crate's schema rejects), in the schema's words.
    #[error("{file}{}: `{field}`: {message}", suffix(at))]
    Schema {
        file: String,
        at: Option<Location>,
        field: String,
        message: String,
    },

    /// A path in the recipe (resolved against the recipe's directory) that is not usable.
    #[error(
        "{file}{}: `{field}` resolves to {}: expected {expected}, found {found}",
        suffix(at),
        resolved.display()
    )]
    BadPath {
        file: String,
        at: Option<Location>,
        field: String,
        resolved: PathBuf,
        expected: &'static str,
        found: String,
    },

    #[error("cannot serialise recipe `{name}` to TOML: {message}")]
    Serialise { name: String, message: String },
}

/// A line and column in the recipe text, both counted from 1 (columns in characters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
    pub column: usize,
}

impl Location {
    /// Where byte `offset` of `text` is (toml's spans start on character boundaries).
    pub(crate) fn of_offset(text: &str, offset: usize) -> Self {
        let before = text.get(..offset).unwrap_or(text);
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Self {
            line: before.matches('\n').count() + 1,
            column: before[line_start..].chars().count() + 1,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// `:line:column` after the file name, or nothing where the value was not written.
fn suffix(at: &Option<Location>) -> String {
    at.map(|at| format!(":{at}")).unwrap_or_default()
}
