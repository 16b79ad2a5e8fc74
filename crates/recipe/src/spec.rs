//! The parsed recipe: every key resolved to its value or default, and every path resolved
//! against the recipe's directory. Field order is the serialisation order (`dataset.json` and
//! the canonical TOML), so it must not change without changing dataset identity.

use std::path::PathBuf;

use pdhuman_body::Gender;
use pdhuman_camera::CameraRanges;
use pdhuman_pose::PoseSampling;
use pdhuman_render::Antialiasing;
use pdhuman_wardrobe::{BottomKind, HairStyle, Named, ShoeKind, TopKind};
use serde::{Deserialize, Serialize, Serializer};

/// Largest accepted image side: beyond this a render is almost certainly a typo, and the label
/// buffers would not fit in GPU memory anyway.
pub const MAX_IMAGE_SIDE_PX: i64 = 8192;

/// Sample ids are the index zero-padded to 8 digits (contract section 1).
pub const MAX_SPLIT_COUNT: i64 = 100_000_000;

/// File extensions accepted as background photographs.
pub const BACKGROUND_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// A fully resolved recipe. Field order is the serialisation order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recipe {
    /// Recipe name (required), recorded in `dataset.json`.
    pub name: String,
    /// Master seed; sample i of a split draws from `seed_for(seed, split, i)`.
    pub seed: u64,
    pub image: ImageSpec,
    pub camera: CameraSpec,
    pub body: BodySpec,
    pub splits: Splits,
    pub appearance: AppearanceSpec,
    /// `[pose]`: where poses come from and how library poses are perturbed (the pose crate's
    /// settings; motion-file paths are kept as written and resolve against `base_dir`).
    pub pose: PoseSampling,
    /// The recipe file's directory, where relative paths resolve; not part of the identity.
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// `[image]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImageSpec {
    /// Pixels, 1..=8192 (default 512).
    pub width: u32,
    /// Pixels, 1..=8192 (default 512).
    pub height: u32,
    /// Encoding of the RGB image (default png); label images are always PNG/EXR.
    pub rgb_format: RgbFormat,
    /// JPEG quality 1..=100 (default 95), used only when `rgb_format = "jpeg"`.
    pub jpeg_quality: u8,
    /// Antialiasing of the RGB image (default fxaa); label images never are. On lavapipe FXAA
    /// costs a few per cent of the render time and 4x MSAA about doubles it
    /// (docs/PERFORMANCE.md).
    pub antialiasing: Antialiasing,
}

/// `image.rgb_format`, spelt `"png"` or `"jpeg"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RgbFormat {
    Png,
    Jpeg,
}

/// `[camera]`: the sampler's ranges (keys flattened into the table) and the validity limits
/// every sample must meet (contract section 4).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraSpec {
    #[serde(flatten)]
    pub ranges: CameraRanges,
    /// Near plane in metres: no body vertex may be closer to the camera (default 0.01).
    pub near_m: f64,
    /// Smallest fraction of body vertices that must project inside the image, in (0, 1]
    /// (default 0.6).
    pub min_visible_fraction: f64,
}

/// `[body]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodySpec {
    /// `"open"` (the CC0 body built from the anny wheel) or a path to a SMPL-format `.npz`/`.pkl`.
    pub model: BodySource,
    /// Standard deviation of each shape coefficient (default 1.0).
    pub betas_std: f64,
    /// Draws with |beta| > betas_clip are redrawn (a truncated normal, not clamping; default 2.5).
    pub betas_clip: f64,
    /// Gender label recorded with every sample (default neutral).
    pub gender: Gender,
}

/// `body.model`: where the body model comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum BodySource {
    /// `"open"`: the CC0 open body, built from the anny wheel into the cache on first use.
    Open,
    /// A SMPL-format `.npz` or `.pkl` file.
    File(RecipePath),
}

/// `[splits.train]` and `[splits.test]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Splits {
    pub train: SplitSpec,
    pub test: SplitSpec,
}

/// One split: how many samples and which tau they must have. A sample is kept iff
/// `tau_min <= tau < tau_max` (Zolly's data: tau < 5, test tau >= 1.4).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SplitSpec {
    /// Number of samples, 1..=10^8.
    pub count: u64,
    pub tau_min: f64,
    pub tau_max: f64,
    /// Protocol thresholds, strictly increasing, inside [tau_min, tau_max): protocol k holds
    /// the samples with tau >= protocols[k-1].
    pub protocols: Vec<f64>,
}

/// `[appearance]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AppearanceSpec {
    /// `"default"` (PolyHaven's CC0 set when installed, else the procedural set), `"procedural"`
    /// or a folder holding `.exr`/`.hdr` environment maps.
    pub environments: Environments,
    /// Dress every body in a seeded outfit (default true); false shows the skin everywhere
    /// (hair stays).
    pub clothing: bool,
    /// How outfits are made (default `geometry`): garments, hair and shoes with geometry over
    /// the painted outfit, or the painted outfit alone (`painted`, the look of earlier releases,
    /// byte for byte).
    pub garments: GarmentStyle,
    /// `[appearance.wardrobe]`: how often each top, bottom, hair style and footwear is drawn
    /// (with `garments = "geometry"`).
    pub wardrobe: WardrobeMix,
    /// Photographs shown behind the body instead of the environment (default none).
    pub backgrounds: Backgrounds,
    /// Probability in [0, 1] that a sample uses a background photograph rather than its
    /// environment map as the background, when there are photographs (default 1).
    pub background_probability: f64,
}

/// `appearance.garments`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GarmentStyle {
    Geometry,
    Painted,
}

impl GarmentStyle {
    pub const NAMES: [&'static str; 2] = ["geometry", "painted"];
}

/// `[appearance.wardrobe]`: weights (any non-negative numbers, not all zero) by name. Kinds left
/// out are never drawn; a table left out keeps its default.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WardrobeMix {
    pub tops: Weights<TopKind>,
    pub bottoms: Weights<BottomKind>,
    pub hair: Weights<HairStyle>,
    pub shoes: Weights<ShoeKind>,
}

/// Weights of the kinds of one table, in the kinds' order.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights<K>(pub Vec<(K, f64)>);

impl<K: Named> Weights<K> {
    /// The kind that cumulative probability `u` in [0, 1) falls on.
    pub fn pick(&self, u: f64) -> K {
        let total: f64 = self.0.iter().map(|w| w.1).sum();
        let mut left = u * total;
        for &(kind, weight) in &self.0 {
            if left < weight {
                return kind;
            }
            left -= weight;
        }
        self.0
            .iter()
            .rev()
            .find(|w| w.1 > 0.0)
            .map_or(K::ALL[0], |w| w.0)
    }
}

impl<K: Named> Serialize for Weights<K> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for &(kind, weight) in &self.0 {
            map.serialize_entry(kind.name(), &weight)?;
        }
        map.end()
    }
}

/// `appearance.backgrounds`: `"none"`, a folder of `.png`/`.jpg`/`.jpeg` files, or a list of
/// such files.
#[derive(Debug, Clone, PartialEq)]
pub enum Backgrounds {
    None,
    Folder(RecipePath),
    Files(Vec<RecipePath>),
}

/// `appearance.environments`: the installed photographic set or else the procedural one, the
/// built-in procedural skies and rooms, or a folder of maps.
#[derive(Debug, Clone, PartialEq)]
pub enum Environments {
    /// PolyHaven's CC0 HDRIs (`pdhuman assets fetch`) when the cache holds them, else
    /// [`Environments::Procedural`]; the generator resolves it and `dataset.json` names the maps.
    Default,
    Procedural,
    Folder(RecipePath),
}

/// A path from a recipe: as written (what serialises, so a dataset's identity does not depend on
/// where the recipe lives; the assets' sha256 in `dataset.json` pin their content) and resolved
/// against the recipe file's directory (what the generator opens).
#[derive(Debug, Clone, PartialEq)]
pub struct RecipePath {
    pub as_written: String,
    pub resolved: PathBuf,
}

impl Serialize for BodySource {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            BodySource::Open => serializer.serialize_str("open"),
            BodySource::File(path) => serializer.serialize_str(&path.as_written),
        }
    }
}

impl Serialize for Backgrounds {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            Backgrounds::None => serializer.serialize_str("none"),
            Backgrounds::Folder(path) => serializer.serialize_str(&path.as_written),
            Backgrounds::Files(paths) => {
                serializer.collect_seq(paths.iter().map(|p| &p.as_written))
            }
        }
    }
}

impl Serialize for Environments {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            Environments::Default => serializer.serialize_str("default"),
            Environments::Procedural => serializer.serialize_str("procedural"),
            Environments::Folder(path) => serializer.serialize_str(&path.as_written),
        }
    }
}
