use std::path::PathBuf;

use thiserror::Error;

/// Recipe problems. Every message starts from the recipe file and names the dotted key
/// (`camera.fov_deg`), what was expected and what was found.
#[derive(Debug, Error)]
pub enum RecipeError {
    #[error("cannot read recipe {file}: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },

    #[error("{file} is not valid TOML: {message}")]
    Syntax { file: String, message: String },

    #[error(
        "unknown key `{key}` {location} of {file}{}",
        suggestion.map(|s| format!("; did you mean `{s}`?")).unwrap_or_default()
    )]
    UnknownKey {
        file: String,
        key: String,
        /// `in [camera]` or `at the top level`.
        location: String,
        suggestion: Option<&'static str>,
    },

    #[error("{file}: missing required key `{field}` (expected {expected})")]
    Missing {
        file: String,
        field: String,
        expected: &'static str,
    },

    #[error("{file}: `{field}`: expected {expected}, found {found}")]
    Invalid {
        file: String,
        field: String,
        expected: String,
        found: String,
    },

    /// A path in the recipe (resolved against the recipe's directory) that is not usable.
    #[error("{file}: `{field}` resolves to {}: expected {expected}, found {found}", resolved.display())]
    BadPath {
        file: String,
        field: String,
        resolved: PathBuf,
        expected: &'static str,
        found: String,
    },

    #[error("cannot serialise recipe `{name}` to TOML: {message}")]
    Serialise { name: String, message: String },
}
