//! The recipe file as written: one serde struct per table, each denying unknown keys, every key
//! optional (absent = its default). Values stay TOML values with their spans, so that the
//! validation pass can say in the recipe's words, and with the line and column, what was expected
//! and what was found (`expected an integer, found the string "512"`), which serde's own type
//! errors (`invalid type: string "512", expected i64`) cannot.

use std::fmt;
use std::marker::PhantomData;

use pdhuman_pose::PoseSampling;
use serde::de::value::MapAccessDeserializer;
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use toml::{Spanned, Value};

use crate::error::{Location, RecipeError};
use crate::suggest::suggest;
use crate::written::describe;

/// One key's value as written, with its byte span in the recipe text.
pub(crate) type Written = Spanned<Value>;

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RecipeFile {
    pub name: Option<Written>,
    pub seed: Option<Written>,
    #[serde(default)]
    pub image: Section<ImageTable>,
    #[serde(default)]
    pub camera: Section<CameraTable>,
    #[serde(default)]
    pub body: Section<BodyTable>,
    #[serde(default)]
    pub splits: Section<SplitsTable>,
    #[serde(default)]
    pub appearance: Section<AppearanceTable>,
    /// The pose crate's own schema, which denies unknown keys itself.
    #[serde(default)]
    pub pose: Section<PoseSampling>,
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ImageTable {
    pub width: Option<Written>,
    pub height: Option<Written>,
    pub rgb_format: Option<Written>,
    pub jpeg_quality: Option<Written>,
    pub antialiasing: Option<Written>,
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CameraTable {
    pub fov_deg: Option<Written>,
    pub distance_m: Option<Written>,
    pub fill: Option<Written>,
    pub framing: Option<Written>,
    pub azimuth_deg: Option<Written>,
    pub elevation_deg: Option<Written>,
    pub roll_deg: Option<Written>,
    pub look_at_offset_m: Option<Written>,
    pub near_m: Option<Written>,
    pub min_visible_fraction: Option<Written>,
}

impl CameraTable {
    /// The written value of the range key a camera [`pdhuman_camera::RangeError`] names.
    pub(crate) fn range(&self, key: &str) -> Option<&Written> {
        match key {
            "fov_deg" => self.fov_deg.as_ref(),
            "distance_m" => self.distance_m.as_ref(),
            "fill" => self.fill.as_ref(),
            "framing" => self.framing.as_ref(),
            "azimuth_deg" => self.azimuth_deg.as_ref(),
            "elevation_deg" => self.elevation_deg.as_ref(),
            "roll_deg" => self.roll_deg.as_ref(),
            "look_at_offset_m" => self.look_at_offset_m.as_ref(),
            _ => None,
        }
    }
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BodyTable {
    pub model: Option<Written>,
    pub betas_std: Option<Written>,
    pub betas_clip: Option<Written>,
    pub gender: Option<Written>,
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SplitsTable {
    #[serde(default)]
    pub train: Section<SplitTable>,
    #[serde(default)]
    pub test: Section<SplitTable>,
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SplitTable {
    pub count: Option<Written>,
    pub tau_min: Option<Written>,
    pub tau_max: Option<Written>,
    pub protocols: Option<Written>,
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AppearanceTable {
    pub environments: Option<Written>,
    pub clothing: Option<Written>,
    pub garments: Option<Written>,
    pub wardrobe: Option<WardrobeTable>,
    pub backgrounds: Option<Written>,
    pub background_probability: Option<Written>,
}

/// `[appearance.wardrobe]`: weights by name for each kind of thing a person wears.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct WardrobeTable {
    pub tops: Option<Written>,
    pub bottoms: Option<Written>,
    pub hair: Option<Written>,
    pub shoes: Option<Written>,
}

/// The keys each recipe table accepts, in field order, for did-you-mean suggestions (serde's
/// unknown-field error lists them only as text). A test checks them against the structs above.
pub(crate) const TOP_KEYS: &[&str] = &[
    "name",
    "seed",
    "image",
    "camera",
    "body",
    "splits",
    "appearance",
    "pose",
];
pub(crate) const IMAGE_KEYS: &[&str] = &[
    "width",
    "height",
    "rgb_format",
    "jpeg_quality",
    "antialiasing",
];
pub(crate) const CAMERA_KEYS: &[&str] = &[
    "fov_deg",
    "distance_m",
    "fill",
    "framing",
    "azimuth_deg",
    "elevation_deg",
    "roll_deg",
    "look_at_offset_m",
    "near_m",
    "min_visible_fraction",
];
pub(crate) const BODY_KEYS: &[&str] = &["model", "betas_std", "betas_clip", "gender"];
pub(crate) const SPLITS_KEYS: &[&str] = &["train", "test"];
pub(crate) const SPLIT_KEYS: &[&str] = &["count", "tau_min", "tau_max", "protocols"];
pub(crate) const APPEARANCE_KEYS: &[&str] = &[
    "environments",
    "clothing",
    "garments",
    "wardrobe",
    "backgrounds",
    "background_probability",
];
pub(crate) const WARDROBE_KEYS: &[&str] = &["tops", "bottoms", "hair", "shoes"];

/// The keys of the recipe table at dotted `path` (empty = the top level); `None` for `[pose]`,
/// whose schema the pose crate owns.
fn keys_of(path: &str) -> Option<&'static [&'static str]> {
    Some(match path {
        "" => TOP_KEYS,
        "image" => IMAGE_KEYS,
        "camera" => CAMERA_KEYS,
        "body" => BODY_KEYS,
        "splits" => SPLITS_KEYS,
        "splits.train" | "splits.test" => SPLIT_KEYS,
        "appearance" => APPEARANCE_KEYS,
        "appearance.wardrobe" => WARDROBE_KEYS,
        _ => return None,
    })
}

/// Parses `text` into the file's tables. `file` names the recipe in errors.
pub(crate) fn parse(text: &str, file: &str) -> Result<RecipeFile, RecipeError> {
    let document: toml_edit::de::Deserializer =
        text.parse()
            .map_err(|e: toml_edit::de::Error| RecipeError::Syntax {
                file: file.to_owned(),
                message: e.to_string().trim_end().to_owned(),
            })?;
    serde_path_to_error::deserialize(document).map_err(|e| schema_error(e, text, file))
}

/// A schema error in the recipe's terms: an unknown key in one of the recipe's tables becomes
/// [`RecipeError::UnknownKey`] with a suggestion; anything else keeps the schema's message.
fn schema_error(
    error: serde_path_to_error::Error<toml_edit::de::Error>,
    text: &str,
    file: &str,
) -> RecipeError {
    let at = error
        .inner()
        .span()
        .map(|span| Location::of_offset(text, span.start));
    let field = error.path().to_string();
    let keys: Vec<String> = error
        .path()
        .iter()
        .map(|segment| match segment {
            serde_path_to_error::Segment::Map { key } => key.clone(),
            other => other.to_string(),
        })
        .collect();
    if let Some((key, table)) = keys.split_last() {
        let table = table.join(".");
        if let Some(allowed) = keys_of(&table).filter(|allowed| !allowed.contains(&key.as_str())) {
            return RecipeError::UnknownKey {
                file: file.to_owned(),
                at,
                key: key.clone(),
                table: if table.is_empty() {
                    "at the top level".to_owned()
                } else {
                    format!("in [{table}]")
                },
                suggestion: suggest(key, allowed),
            };
        }
    }
    RecipeError::Schema {
        file: file.to_owned(),
        at,
        field,
        message: error.into_inner().message().to_owned(),
    }
}

/// A table key (`[camera]`, `[splits.test]`): absent means every key takes its default, and a
/// value that is not a table is reported as `expected a table, found ...`.
#[derive(Debug, Default)]
pub(crate) struct Section<T>(pub T);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Section<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(SectionVisitor(PhantomData))
    }
}

struct SectionVisitor<T>(PhantomData<T>);

impl<T> SectionVisitor<T> {
    fn not_a_table<E: de::Error>(found: Value) -> E {
        E::custom(format!("expected a table, found {}", describe(&found)))
    }
}

impl<'de, T: Deserialize<'de>> Visitor<'de> for SectionVisitor<T> {
    type Value = Section<T>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a table")
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
        T::deserialize(MapAccessDeserializer::new(map)).map(Section)
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Self::Value, E> {
        Err(Self::not_a_table(Value::Boolean(v)))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        Err(Self::not_a_table(Value::Integer(v)))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        Err(Self::not_a_table(Value::Float(v)))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        Err(Self::not_a_table(Value::String(v.to_owned())))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element()? {
            items.push(item);
        }
        Err(Self::not_a_table(Value::Array(items)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every listed key of every leaf table is accepted by its struct, so the lists and the
    /// structs cannot drift apart unnoticed.
    #[test]
    fn key_lists_match_the_schema() {
        for (table, keys) in [
            ("image", IMAGE_KEYS),
            ("camera", CAMERA_KEYS),
            ("body", BODY_KEYS),
            ("splits.train", SPLIT_KEYS),
            ("splits.test", SPLIT_KEYS),
            ("appearance", APPEARANCE_KEYS),
            ("appearance.wardrobe", WARDROBE_KEYS),
        ] {
            assert_eq!(keys_of(table), Some(keys));
            let text: String = keys
                .iter()
                .map(|key| match *key {
                    "wardrobe" => "wardrobe = {}\n".to_owned(),
                    _ => format!("{key} = 0\n"),
                })
                .collect();
            parse(&format!("[{table}]\n{text}"), "keys.toml").unwrap();
        }
        let text: String = SPLITS_KEYS
            .iter()
            .map(|k| format!("[splits.{k}]\n"))
            .collect();
        parse(&text, "keys.toml").unwrap();
        let text: String = TOP_KEYS
            .iter()
            .map(|key| match *key {
                "name" | "seed" => format!("{key} = 0\n"),
                table => format!("[{table}]\n"),
            })
            .collect();
        parse(&text, "keys.toml").unwrap();
    }
}
