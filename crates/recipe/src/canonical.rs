//! The canonical TOML text. `toml` writes every nested table as a `[header]` section, so a
//! shaped density would become `[camera.fov_deg]` after the camera's other keys; this pass puts
//! it back inline, in its key's place, as a recipe writes it.

use toml_edit::{DocumentMut, Item, Value};

use crate::file::CAMERA_KEYS;

/// `text` (the output of `toml::to_string` for a recipe) with every table under `[camera]`
/// written inline and the camera keys in schema order.
pub(crate) fn inline_camera_densities(text: &str) -> Result<String, toml_edit::TomlError> {
    let mut document: DocumentMut = text.parse()?;
    if let Some(camera) = document.get_mut("camera").and_then(Item::as_table_mut) {
        for (mut key, item) in camera.iter_mut() {
            if let Item::Table(table) = item {
                let inline = std::mem::take(table).into_inline_table();
                *item = Item::Value(Value::InlineTable(inline));
                // A header's key carries no `key = value` spacing; the defaults have it.
                key.leaf_decor_mut().clear();
            }
        }
        let position = |key: &str| CAMERA_KEYS.iter().position(|k| *k == key);
        camera.sort_values_by(|a, _, b, _| position(a.get()).cmp(&position(b.get())));
    }
    Ok(document.to_string())
}
