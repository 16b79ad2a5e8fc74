//! `dataset.json`: what a dataset was made from, so that anyone can tell whether two directories
//! hold the same dataset, and whether a run can resume or shards can merge.
//!
//! No timestamps: the file is part of the byte-identical output.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::diff::Differences;
use crate::split::Split;

/// Bumped when the layout or a field's meaning changes.
pub const SCHEMA_VERSION: u32 = 2;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeneratorInfo {
    pub name: String,
    pub version: String,
}

impl GeneratorInfo {
    pub fn current() -> Self {
        Self {
            name: "pdhuman".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }
}

/// The body model a dataset was posed with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyInfo {
    /// `open` (built from the anny wheel) or `file` (a user's SMPL-format model).
    pub kind: String,
    pub file_name: String,
    pub sha256: String,
    /// The mesh's vertex count: SMPL's 6,890, or another topology that Zolly's SMPL cannot rebuild.
    pub vertices: usize,
    /// Whether the body provides SMPL's 21 vertex landmarks, SPIN's 9 extra joints and the 17 H36M
    /// joints (records and HumanData carry exactly these).
    pub landmarks: bool,
    pub extra_joints: bool,
    pub h36m_joints: bool,
}

impl BodyInfo {
    /// Per `smpl_54` joint, whether the body provides it: the 24 joints always.
    pub fn provides_smpl_54(&self) -> [bool; pdhuman_body::NUM_SMPL_54] {
        let landmarks_end = pdhuman_body::NUM_BODY_JOINTS + pdhuman_body::NUM_LANDMARKS;
        std::array::from_fn(|j| {
            j < pdhuman_body::NUM_BODY_JOINTS
                || (j < landmarks_end && self.landmarks)
                || (j >= landmarks_end && self.extra_joints)
        })
    }
}

/// An input file or generated asset that the images depend on.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AssetInfo {
    pub kind: String,
    pub id: String,
    pub sha256: String,
    /// Environments only: texels of the file that were negative, NaN or infinite and were read
    /// as 0 (lossy EXR compressions leave a few).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clamped_texels: Option<u64>,
    /// Environments only: the exposure the map is calibrated to from its own light, around which
    /// each sample's `appearance.exposure` varies (docs/SCENES.md, Exposure).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exposure_calibration: Option<f64>,
    /// Motion clips: the licence of the set they come from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub license: Option<String>,
}

/// Which part of the index space a directory holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardInfo {
    /// 0-based shard number K of `--shard K/N`.
    pub index: u64,
    /// N.
    pub count: u64,
}

/// Per split: the index range this directory holds and how generation went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplitSummary {
    /// The split's size in the recipe.
    pub count: u64,
    /// Half-open index range `[start, end)` held here (the whole split unless sharded).
    pub range: [u64; 2],
    /// Samples finished.
    pub done: u64,
    /// Rejected draws by reason, summed over the finished samples.
    pub rejections: BTreeMap<String, u64>,
}

impl SplitSummary {
    /// Whether every sample of the range held here is finished.
    pub fn is_complete(&self) -> bool {
        self.done == self.range[1] - self.range[0]
    }
}

/// The content of `dataset.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetManifest {
    pub schema_version: u32,
    pub generator: GeneratorInfo,
    /// `false` while a run is in progress or after it was interrupted.
    pub complete: bool,
    /// `images` or `records-only`.
    pub mode: String,
    /// The fully resolved recipe (defaults and command-line overrides applied).
    pub recipe: serde_json::Value,
    pub seed: u64,
    pub body: BodyInfo,
    pub assets: Vec<AssetInfo>,
    /// The adapter that rendered the images (`None` in records-only mode).
    pub renderer: Option<serde_json::Value>,
    pub shard: Option<ShardInfo>,
    pub splits: BTreeMap<Split, SplitSummary>,
}

/// The top-level fields of `dataset.json` that make the bytes what they are: shard layout and
/// progress are not part of a dataset's identity.
const IDENTITY_FIELDS: [&str; 8] = [
    "schema_version",
    "generator",
    "mode",
    "recipe",
    "seed",
    "body",
    "assets",
    "renderer",
];

impl DatasetManifest {
    /// Every field of the identity (recipe, seed, body, assets, renderer, mode, generator and
    /// schema versions) in which `other` differs from `self`, with both values; empty when
    /// both describe the same dataset. The recipe's own `seed` is left out when it only repeats
    /// a difference of `seed` (the `--seed` override sets both).
    pub fn identity_differences(&self, other: &DatasetManifest) -> Differences {
        let identity = |m: &DatasetManifest| {
            let mut value = serde_json::to_value(m).expect("manifest fields are plain data");
            if let serde_json::Value::Object(map) = &mut value {
                map.retain(|key, _| IDENTITY_FIELDS.contains(&key.as_str()));
            }
            value
        };
        let mut found = crate::diff::differences("", &identity(self), &identity(other));
        let seed = found.iter().find(|d| d.field == "seed").cloned();
        found.retain(|d| {
            !(d.field == "recipe.seed"
                && seed
                    .as_ref()
                    .is_some_and(|s| (&s.left, &s.right) == (&d.left, &d.right)))
        });
        Differences(found)
    }

    /// Pretty JSON with a trailing newline.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).expect("manifest fields are plain data");
        text.push('\n');
        text
    }

    /// Reads `dataset.json` from a dataset directory; `Ok(None)` if it does not exist.
    pub fn read(root: &Path) -> Result<Option<Self>, ManifestError> {
        let path = root.join(crate::layout::DATASET_JSON);
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => {
                return Err(ManifestError::Io {
                    path: path.display().to_string(),
                    source,
                });
            }
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|source| ManifestError::Parse {
                path: path.display().to_string(),
                source,
            })
    }
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ManifestError {
    #[error("reading {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path} is not a pdhuman dataset.json: {source}")]
    Parse {
        path: String,
        source: serde_json::Error,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(seed: u64) -> DatasetManifest {
        DatasetManifest {
            schema_version: SCHEMA_VERSION,
            generator: GeneratorInfo::current(),
            complete: true,
            mode: "images".into(),
            recipe: serde_json::json!({"seed": seed, "camera": {"fov_deg": [10.0, 140.0]}}),
            seed,
            body: BodyInfo {
                kind: "open".into(),
                file_name: "open_body.npz".into(),
                sha256: "ab".repeat(32),
                vertices: 13718,
                landmarks: true,
                extra_joints: true,
                h36m_joints: true,
            },
            assets: Vec::new(),
            renderer: None,
            shard: None,
            splits: BTreeMap::new(),
        }
    }

    #[test]
    fn identity_differences_name_each_field_and_ignore_progress() {
        let a = manifest(1);
        let mut b = manifest(1);
        b.complete = false;
        b.shard = Some(ShardInfo { index: 0, count: 2 });
        assert!(a.identity_differences(&b).is_empty());

        let mut c = manifest(99);
        c.recipe["camera"]["fov_deg"] = serde_json::json!([20.0, 100.0]);
        c.body.landmarks = false;
        let found: Vec<String> = a
            .identity_differences(&c)
            .0
            .iter()
            .map(ToString::to_string)
            .collect();
        // The recipe's seed repeats the seed's difference and is not listed twice.
        assert_eq!(
            found,
            [
                "body.landmarks: true vs false",
                "recipe.camera.fov_deg: [10, 140] vs [20, 100]",
                "seed: 1 vs 99",
            ]
        );
    }
}
