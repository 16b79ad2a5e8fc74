//! Keys that name files: a keyword (`"open"`, `"default"`, `"procedural"`, `"none"`) or a path, resolved
//! against the recipe's directory and checked to hold what the generator will open. The keywords
//! win over files of those names; `"./open"` means a file.

use std::path::Path;

use toml::Value;

use crate::error::RecipeError;
use crate::file::Written;
use crate::spec::{BACKGROUND_EXTENSIONS, Backgrounds, BodySource, Environments, RecipePath};
use crate::written::{Table, describe};

/// Resolves `written` against the recipe's directory.
fn recipe_path(written: &str, base_dir: &Path) -> RecipePath {
    RecipePath {
        as_written: written.to_owned(),
        resolved: base_dir.join(written),
    }
}

fn bad_path(
    table: &Table,
    key: &str,
    value: &Written,
    path: RecipePath,
    expected: &'static str,
    found: String,
) -> RecipeError {
    RecipeError::BadPath {
        file: table.file().to_owned(),
        at: table.location(Some(value)),
        field: table.field(key),
        resolved: path.resolved,
        expected,
        found,
    }
}

/// `body.model`: `"open"` or an existing SMPL-format `.npz`/`.pkl` file.
pub(crate) fn body_source(
    table: &Table,
    value: Option<&Written>,
    base_dir: &Path,
) -> Result<BodySource, RecipeError> {
    const EXPECTED: &str = "\"open\" or an existing SMPL-format .npz or .pkl file";
    let written = table.string("model", value, "open")?;
    let Some(value) = value.filter(|_| written != "open") else {
        return Ok(BodySource::Open);
    };
    let path = recipe_path(&written, base_dir);
    if !path.resolved.is_file() {
        let found = "no such file".to_owned();
        return Err(bad_path(table, "model", value, path, EXPECTED, found));
    }
    let extension = path.resolved.extension().and_then(|e| e.to_str());
    if !matches!(extension, Some("npz" | "pkl")) {
        let found = format!("a file with extension {:?}", extension.unwrap_or(""));
        return Err(bad_path(table, "model", value, path, EXPECTED, found));
    }
    Ok(BodySource::File(path))
}

/// `appearance.environments`: `"default"`, `"procedural"` or a folder with at least one
/// `.exr`/`.hdr` map.
pub(crate) fn environments(
    table: &Table,
    value: Option<&Written>,
    base_dir: &Path,
) -> Result<Environments, RecipeError> {
    const EXPECTED: &str =
        "\"default\", \"procedural\" or a folder holding .exr or .hdr environment maps";
    let written = table.string("environments", value, "default")?;
    let Some(value) = value else {
        return Ok(Environments::Default);
    };
    match written.as_str() {
        "default" => return Ok(Environments::Default),
        "procedural" => return Ok(Environments::Procedural),
        _ => {}
    }
    let path = recipe_path(&written, base_dir);
    let is_map = |file: &Path| {
        matches!(
            file.extension().and_then(|x| x.to_str()),
            Some("exr" | "hdr")
        )
    };
    match count_files(&path.resolved, is_map) {
        Err(e) => Err(bad_path(
            table,
            "environments",
            value,
            path,
            EXPECTED,
            e.to_string(),
        )),
        Ok(0) => {
            let found = "a folder with no .exr or .hdr file".to_owned();
            Err(bad_path(
                table,
                "environments",
                value,
                path,
                EXPECTED,
                found,
            ))
        }
        Ok(_) => Ok(Environments::Folder(path)),
    }
}

/// How many entries of `folder` `wanted` accepts.
fn count_files(folder: &Path, wanted: impl Fn(&Path) -> bool) -> std::io::Result<usize> {
    Ok(std::fs::read_dir(folder)?
        .filter_map(Result::ok)
        .filter(|entry| wanted(&entry.path()))
        .count())
}

fn is_photo(path: &Path) -> bool {
    path.extension()
        .and_then(|x| x.to_str())
        .is_some_and(|x| BACKGROUND_EXTENSIONS.contains(&x.to_ascii_lowercase().as_str()))
}

/// `appearance.backgrounds`: `"none"`, a folder with at least one photograph, or a non-empty
/// list of existing photographs. Whether the files decode is checked when the generator opens
/// them.
pub(crate) fn backgrounds(
    table: &Table,
    value: Option<&Written>,
    base_dir: &Path,
) -> Result<Backgrounds, RecipeError> {
    const EXPECTED: &str =
        "\"none\", a folder holding .png/.jpg/.jpeg photographs, or a list of such files";
    let Some(value) = value else {
        return Ok(Backgrounds::None);
    };
    match value.get_ref() {
        Value::String(written) if written == "none" => Ok(Backgrounds::None),
        Value::String(written) => {
            let path = recipe_path(written, base_dir);
            match count_files(&path.resolved, is_photo) {
                Err(e) => Err(bad_path(
                    table,
                    "backgrounds",
                    value,
                    path,
                    EXPECTED,
                    e.to_string(),
                )),
                Ok(0) => {
                    let found = "a folder with no .png, .jpg or .jpeg file".to_owned();
                    Err(bad_path(table, "backgrounds", value, path, EXPECTED, found))
                }
                Ok(_) => Ok(Backgrounds::Folder(path)),
            }
        }
        Value::Array(items) if !items.is_empty() => items
            .iter()
            .enumerate()
            .map(|(i, item)| photo_file(table, value, &format!("backgrounds[{i}]"), item, base_dir))
            .collect::<Result<_, _>>()
            .map(Backgrounds::Files),
        other => Err(table.invalid("backgrounds", Some(value), EXPECTED, describe(other))),
    }
}

/// One element of a `backgrounds` list (`field` is `backgrounds[i]`; `list` is where the list
/// is written, as toml keeps no span for array elements).
fn photo_file(
    table: &Table,
    list: &Written,
    field: &str,
    item: &Value,
    base_dir: &Path,
) -> Result<RecipePath, RecipeError> {
    const EXPECTED: &str = "an existing .png, .jpg or .jpeg file";
    let Value::String(written) = item else {
        return Err(table.invalid(field, Some(list), "a file path string", describe(item)));
    };
    let path = recipe_path(written, base_dir);
    if !path.resolved.is_file() {
        let found = "no such file".to_owned();
        return Err(bad_path(table, field, list, path, EXPECTED, found));
    }
    if !is_photo(&path.resolved) {
        let extension = path.resolved.extension().and_then(|e| e.to_str());
        let found = format!("a file with extension {:?}", extension.unwrap_or(""));
        return Err(bad_path(table, field, list, path, EXPECTED, found));
    }
    Ok(path)
}
