//! PDHuman recipes: a TOML file that fixes everything a dataset depends on apart from the
//! generator version and the body model's bytes. Parsing rejects unknown keys (with a
//! suggestion), fills defaults (the paper's PDHuman values), validates every field with an error
//! that names the file and the dotted key, and resolves paths against the recipe's directory.
//!
//! The parsed [`Recipe`] serialises (serde, or [`Recipe::to_canonical_toml`]) in a fixed field
//! order with every default written out; dataset identity is checked by comparing that form.
//! The key-by-key reference is the table in this crate's README.

mod error;
mod reader;

use std::path::{Path, PathBuf};

use pdhuman_camera::CameraRanges;
use pdhuman_pose::PoseSampling;
use serde::{Serialize, Serializer};

pub use error::RecipeError;
use reader::Table;

/// Largest accepted image side: beyond this a render is almost certainly a typo, and the label
/// buffers would not fit in GPU memory anyway.
pub const MAX_IMAGE_SIDE_PX: i64 = 8192;

/// Sample ids are the index zero-padded to 8 digits (contract section 1).
pub const MAX_SPLIT_COUNT: i64 = 100_000_000;

const TOP_KEYS: &[&str] = &[
    "name",
    "seed",
    "image",
    "camera",
    "body",
    "splits",
    "appearance",
    "pose",
];
const IMAGE_KEYS: &[&str] = &[
    "width",
    "height",
    "rgb_format",
    "jpeg_quality",
    "antialiasing",
];
const CAMERA_KEYS: &[&str] = &[
    "fov_deg",
    "distance_m",
    "fill",
    "azimuth_deg",
    "elevation_deg",
    "roll_deg",
    "look_at_offset_m",
    "near_m",
    "min_visible_fraction",
];
const BODY_KEYS: &[&str] = &["model", "betas_std", "betas_clip", "gender"];
const SPLITS_KEYS: &[&str] = &["train", "test"];
const SPLIT_KEYS: &[&str] = &["count", "tau_min", "tau_max", "protocols"];
const APPEARANCE_KEYS: &[&str] = &[
    "environments",
    "clothing",
    "backgrounds",
    "background_probability",
];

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
    /// Antialiasing of the RGB image (default msaa4); label images never are.
    pub antialiasing: Antialiasing,
}

impl Default for ImageSpec {
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            rgb_format: RgbFormat::Png,
            jpeg_quality: 95,
            antialiasing: Antialiasing::Msaa4,
        }
    }
}

/// `image.antialiasing`: 4x MSAA, or none. On lavapipe 4x MSAA about doubles the render time
/// (docs/PERFORMANCE.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Antialiasing {
    Msaa4,
    None,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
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

impl Default for CameraSpec {
    fn default() -> Self {
        Self {
            ranges: CameraRanges::default(),
            near_m: 0.01,
            min_visible_fraction: 0.6,
        }
    }
}

/// `[body]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodySpec {
    /// `"open"` (the CC0 body built from the anny wheel) or a path to a SMPL-format `.npz`/`.pkl`.
    pub model: BodyModel,
    /// Standard deviation of each shape coefficient (default 1.0).
    pub betas_std: f64,
    /// Draws with |beta| > betas_clip are redrawn (a truncated normal, not clamping; default 2.5).
    pub betas_clip: f64,
    /// Gender label recorded with every sample (default neutral).
    pub gender: Gender,
}

impl Default for BodySpec {
    fn default() -> Self {
        Self {
            model: BodyModel::Open,
            betas_std: 1.0,
            betas_clip: 2.5,
            gender: Gender::Neutral,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum BodyModel {
    Open,
    File(RecipePath),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Gender {
    Neutral,
    Male,
    Female,
}

/// `[splits.train]` and `[splits.test]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Splits {
    pub train: SplitSpec,
    pub test: SplitSpec,
}

impl Default for Splits {
    fn default() -> Self {
        Self {
            train: SplitSpec {
                count: 126_198,
                tau_min: 1.0,
                tau_max: 5.0,
                protocols: Vec::new(),
            },
            test: SplitSpec {
                count: 27_448,
                tau_min: 1.4,
                tau_max: 5.0,
                protocols: vec![1.4, 1.8, 2.2, 2.6, 3.0],
            },
        }
    }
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
    /// `"procedural"` or a folder holding `.exr`/`.hdr` environment maps.
    pub environments: Environments,
    /// Paint a seeded outfit on every body (default true); false shows the skin everywhere.
    pub clothing: bool,
    /// Photographs shown behind the body instead of the environment (default none).
    pub backgrounds: Backgrounds,
    /// Probability in [0, 1] that a sample uses a background photograph rather than its
    /// environment map as the background, when there are photographs (default 1).
    pub background_probability: f64,
}

impl Default for AppearanceSpec {
    fn default() -> Self {
        Self {
            environments: Environments::Procedural,
            clothing: true,
            backgrounds: Backgrounds::None,
            background_probability: 1.0,
        }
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

/// File extensions accepted as background photographs.
pub const BACKGROUND_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

#[derive(Debug, Clone, PartialEq)]
pub enum Environments {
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

impl Serialize for BodyModel {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            BodyModel::Open => serializer.serialize_str("open"),
            BodyModel::File(path) => serializer.serialize_str(&path.as_written),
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
            Environments::Procedural => serializer.serialize_str("procedural"),
            Environments::Folder(path) => serializer.serialize_str(&path.as_written),
        }
    }
}

impl Recipe {
    /// Reads and validates the recipe at `path`; relative paths inside resolve against its
    /// directory.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, RecipeError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| RecipeError::Io {
            file: path.display().to_string(),
            source,
        })?;
        Self::from_str(&text, path)
    }

    /// Parses recipe text. `source` names the recipe in messages, and its parent directory is
    /// where relative paths in the recipe resolve (the current directory if it has none).
    pub fn from_str(text: &str, source: impl AsRef<Path>) -> Result<Self, RecipeError> {
        let source = source.as_ref();
        let file = source.display().to_string();
        let document: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| RecipeError::Syntax {
                    file: file.clone(),
                    message: e.to_string().trim_end().to_owned(),
                })?;
        let base_dir = source.parent().unwrap_or(Path::new(""));
        let root = Table::new(&file, String::new(), Some(&document), TOP_KEYS)?;

        let name = root.required_string("name", "a non-empty recipe name")?;
        if name.trim().is_empty() {
            return Err(root.invalid("name", "a non-empty recipe name", "an empty string"));
        }
        let seed = root.integer("seed", 0)?;
        let seed = u64::try_from(seed)
            .map_err(|_| root.invalid("seed", "an integer >= 0", seed.to_string()))?;
        Ok(Self {
            name,
            seed,
            image: read_image(&root.table("image", IMAGE_KEYS)?)?,
            camera: read_camera(&root.table("camera", CAMERA_KEYS)?)?,
            body: read_body(&root.table("body", BODY_KEYS)?, base_dir)?,
            splits: read_splits(&root.table("splits", SPLITS_KEYS)?)?,
            appearance: read_appearance(&root.table("appearance", APPEARANCE_KEYS)?, base_dir)?,
            pose: read_pose(&root, "pose")?,
            base_dir: base_dir.to_path_buf(),
        })
    }

    /// The canonical TOML form: fixed key order, every default written out. Parsing it gives the
    /// same recipe back, and serialising that gives the same text.
    pub fn to_canonical_toml(&self) -> Result<String, RecipeError> {
        toml::to_string(self).map_err(|e| RecipeError::Serialise {
            name: self.name.clone(),
            message: e.to_string(),
        })
    }
}

fn bounded_integer<T: TryFrom<i64>>(
    table: &Table,
    key: &str,
    default: T,
    range: std::ops::RangeInclusive<i64>,
    expected: &str,
) -> Result<T, RecipeError>
where
    i64: From<T>,
{
    let value = table.integer(key, i64::from(default))?;
    if !range.contains(&value) {
        return Err(table.invalid(key, expected, value.to_string()));
    }
    T::try_from(value).map_err(|_| table.invalid(key, expected, value.to_string()))
}

fn read_image(table: &Table) -> Result<ImageSpec, RecipeError> {
    let default = ImageSpec::default();
    let side = |key, default| {
        bounded_integer(
            table,
            key,
            default,
            1..=MAX_IMAGE_SIDE_PX,
            "an image side of 1..=8192 pixels",
        )
    };
    let rgb_format = match table.string("rgb_format", "png")?.as_str() {
        "png" => RgbFormat::Png,
        "jpeg" => RgbFormat::Jpeg,
        other => {
            return Err(table.invalid("rgb_format", "\"png\" or \"jpeg\"", format!("\"{other}\"")));
        }
    };
    let antialiasing = match table.string("antialiasing", "msaa4")?.as_str() {
        "msaa4" => Antialiasing::Msaa4,
        "none" => Antialiasing::None,
        other => {
            return Err(table.invalid(
                "antialiasing",
                "\"msaa4\" or \"none\"",
                format!("\"{other}\""),
            ));
        }
    };
    Ok(ImageSpec {
        width: side("width", default.width)?,
        height: side("height", default.height)?,
        rgb_format,
        antialiasing,
        jpeg_quality: bounded_integer(
            table,
            "jpeg_quality",
            default.jpeg_quality,
            1..=100,
            "a JPEG quality of 1..=100",
        )?,
    })
}

fn read_camera(table: &Table) -> Result<CameraSpec, RecipeError> {
    let default = CameraSpec::default();
    let d = &default.ranges;
    let ranges = CameraRanges {
        fov_deg: table.pair("fov_deg", d.fov_deg)?,
        distance_m: table.pair("distance_m", d.distance_m)?,
        fill: table.pair("fill", d.fill)?,
        azimuth_deg: table.pair("azimuth_deg", d.azimuth_deg)?,
        elevation_deg: table.pair("elevation_deg", d.elevation_deg)?,
        roll_deg: table.number("roll_deg", d.roll_deg)?,
        look_at_offset_m: table.number("look_at_offset_m", d.look_at_offset_m)?,
    };
    // The camera crate owns the rules for its ranges; only the file and table are added here.
    ranges
        .validate()
        .map_err(|e| table.invalid(e.field, e.expected, e.found))?;
    let near_m = table.number("near_m", default.near_m)?;
    if !(near_m > 0.0 && near_m < ranges.distance_m[0]) {
        return Err(table.invalid(
            "near_m",
            format!(
                "a near plane > 0 and below distance_m's minimum {} m",
                ranges.distance_m[0]
            ),
            near_m.to_string(),
        ));
    }
    let min_visible_fraction =
        table.number("min_visible_fraction", default.min_visible_fraction)?;
    if !(min_visible_fraction > 0.0 && min_visible_fraction <= 1.0) {
        return Err(table.invalid(
            "min_visible_fraction",
            "a fraction in (0, 1]",
            min_visible_fraction.to_string(),
        ));
    }
    Ok(CameraSpec {
        ranges,
        near_m,
        min_visible_fraction,
    })
}

fn positive(table: &Table, key: &str, default: f64) -> Result<f64, RecipeError> {
    let value = table.number(key, default)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(table.invalid(key, "a number > 0", value.to_string()))
    }
}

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
    path: RecipePath,
    expected: &'static str,
    found: String,
) -> RecipeError {
    RecipeError::BadPath {
        file: table.file().to_owned(),
        field: table.field(key),
        resolved: path.resolved,
        expected,
        found,
    }
}

fn read_body(table: &Table, base_dir: &Path) -> Result<BodySpec, RecipeError> {
    let default = BodySpec::default();
    const MODEL_EXPECTED: &str = "\"open\" or an existing SMPL-format .npz or .pkl file";
    let model = match table.string("model", "open")?.as_str() {
        "open" => BodyModel::Open,
        written => {
            let path = recipe_path(written, base_dir);
            let extension = path.resolved.extension().and_then(|e| e.to_str());
            if !path.resolved.is_file() {
                return Err(bad_path(
                    table,
                    "model",
                    path,
                    MODEL_EXPECTED,
                    "no such file".to_owned(),
                ));
            }
            if !matches!(extension, Some("npz" | "pkl")) {
                let found = format!("a file with extension {:?}", extension.unwrap_or(""));
                return Err(bad_path(table, "model", path, MODEL_EXPECTED, found));
            }
            BodyModel::File(path)
        }
    };
    let gender = match table.string("gender", "neutral")?.as_str() {
        "neutral" => Gender::Neutral,
        "male" => Gender::Male,
        "female" => Gender::Female,
        other => {
            return Err(table.invalid(
                "gender",
                "\"neutral\", \"male\" or \"female\"",
                format!("\"{other}\""),
            ));
        }
    };
    Ok(BodySpec {
        model,
        betas_std: positive(table, "betas_std", default.betas_std)?,
        betas_clip: positive(table, "betas_clip", default.betas_clip)?,
        gender,
    })
}

fn read_splits(table: &Table) -> Result<Splits, RecipeError> {
    let default = Splits::default();
    Ok(Splits {
        train: read_split(&table.table("train", SPLIT_KEYS)?, &default.train)?,
        test: read_split(&table.table("test", SPLIT_KEYS)?, &default.test)?,
    })
}

fn read_split(table: &Table, default: &SplitSpec) -> Result<SplitSpec, RecipeError> {
    let count = table.integer("count", default.count as i64)?;
    if !(1..=MAX_SPLIT_COUNT).contains(&count) {
        return Err(table.invalid(
            "count",
            "a sample count of 1..=100000000 (ids have 8 digits)",
            count.to_string(),
        ));
    }
    let tau_min = table.number("tau_min", default.tau_min)?;
    if tau_min < 0.0 {
        return Err(table.invalid("tau_min", "a tau threshold >= 0", tau_min.to_string()));
    }
    let tau_max = table.number("tau_max", default.tau_max)?;
    if tau_max <= tau_min {
        return Err(table.invalid(
            "tau_max",
            format!("a value above tau_min = {tau_min}"),
            tau_max.to_string(),
        ));
    }
    let protocols = table.numbers("protocols", &default.protocols)?;
    let in_range = protocols.iter().all(|t| (tau_min..tau_max).contains(t));
    let increasing = protocols.windows(2).all(|w| w[0] < w[1]);
    if !(in_range && increasing) {
        return Err(table.invalid(
            "protocols",
            format!(
                "strictly increasing thresholds in [tau_min, tau_max) = [{tau_min}, {tau_max})"
            ),
            format!("{protocols:?}"),
        ));
    }
    Ok(SplitSpec {
        count: count as u64,
        tau_min,
        tau_max,
        protocols,
    })
}

/// `[pose]` is the pose crate's own serde schema (it rejects unknown keys itself); its values are
/// validated by the pose crate, and errors are reported as this recipe's.
fn read_pose(root: &Table, key: &str) -> Result<PoseSampling, RecipeError> {
    let Some(value) = root.raw(key) else {
        return Ok(PoseSampling::default());
    };
    let sampling: PoseSampling = value.clone().try_into().map_err(|e: toml::de::Error| {
        root.invalid(
            key,
            "a [pose] table as documented in docs/POSES.md",
            e.message().to_owned(),
        )
    })?;
    sampling
        .validate()
        .map_err(|e| root.invalid(key, "valid pose settings", e.to_string()))?;
    Ok(sampling)
}

fn read_appearance(table: &Table, base_dir: &Path) -> Result<AppearanceSpec, RecipeError> {
    const EXPECTED: &str = "\"procedural\" or a folder holding .exr or .hdr environment maps";
    let environments = match table.string("environments", "procedural")?.as_str() {
        "procedural" => Environments::Procedural,
        written => {
            let path = recipe_path(written, base_dir);
            let maps = match std::fs::read_dir(&path.resolved) {
                Ok(entries) => entries
                    .filter_map(Result::ok)
                    .filter(|e| {
                        let name = e.path();
                        matches!(
                            name.extension().and_then(|x| x.to_str()),
                            Some("exr" | "hdr")
                        )
                    })
                    .count(),
                Err(e) => {
                    return Err(bad_path(
                        table,
                        "environments",
                        path,
                        EXPECTED,
                        e.to_string(),
                    ));
                }
            };
            if maps == 0 {
                return Err(bad_path(
                    table,
                    "environments",
                    path,
                    EXPECTED,
                    "a folder with no .exr or .hdr file".to_owned(),
                ));
            }
            Environments::Folder(path)
        }
    };
    let default = AppearanceSpec::default();
    let background_probability =
        table.number("background_probability", default.background_probability)?;
    if !(0.0..=1.0).contains(&background_probability) {
        return Err(table.invalid(
            "background_probability",
            "a probability in [0, 1]",
            background_probability.to_string(),
        ));
    }
    Ok(AppearanceSpec {
        environments,
        clothing: table.boolean("clothing", default.clothing)?,
        backgrounds: read_backgrounds(table, base_dir)?,
        background_probability,
    })
}

fn is_photo(path: &Path) -> bool {
    path.extension()
        .and_then(|x| x.to_str())
        .is_some_and(|x| BACKGROUND_EXTENSIONS.contains(&x.to_ascii_lowercase().as_str()))
}

/// `"none"`, a folder with at least one photograph, or a non-empty list of existing
/// photographs. Whether the files decode is checked when the generator opens them.
fn read_backgrounds(table: &Table, base_dir: &Path) -> Result<Backgrounds, RecipeError> {
    const EXPECTED: &str =
        "\"none\", a folder holding .png/.jpg/.jpeg photographs, or a list of such files";
    const FILE_EXPECTED: &str = "an existing .png, .jpg or .jpeg file";
    let Some(value) = table.raw("backgrounds") else {
        return Ok(Backgrounds::None);
    };
    match value {
        toml::Value::String(written) if written == "none" => Ok(Backgrounds::None),
        toml::Value::String(written) => {
            let path = recipe_path(written, base_dir);
            let photos = match std::fs::read_dir(&path.resolved) {
                Ok(entries) => entries
                    .filter_map(Result::ok)
                    .filter(|e| is_photo(&e.path()))
                    .count(),
                Err(e) => {
                    return Err(bad_path(
                        table,
                        "backgrounds",
                        path,
                        EXPECTED,
                        e.to_string(),
                    ));
                }
            };
            if photos == 0 {
                let found = "a folder with no .png, .jpg or .jpeg file".to_owned();
                return Err(bad_path(table, "backgrounds", path, EXPECTED, found));
            }
            Ok(Backgrounds::Folder(path))
        }
        toml::Value::Array(items) if !items.is_empty() => {
            let mut paths = Vec::with_capacity(items.len());
            for (i, item) in items.iter().enumerate() {
                let field = format!("backgrounds[{i}]");
                let toml::Value::String(written) = item else {
                    return Err(table.invalid(
                        &field,
                        "a file path string",
                        reader::describe(item),
                    ));
                };
                let path = recipe_path(written, base_dir);
                if !path.resolved.is_file() {
                    return Err(bad_path(
                        table,
                        &field,
                        path,
                        FILE_EXPECTED,
                        "no such file".to_owned(),
                    ));
                }
                if !is_photo(&path.resolved) {
                    let extension = path
                        .resolved
                        .extension()
                        .and_then(|e| e.to_str())
                        .unwrap_or("")
                        .to_owned();
                    return Err(bad_path(
                        table,
                        &field,
                        path,
                        FILE_EXPECTED,
                        format!("a file with extension {extension:?}"),
                    ));
                }
                paths.push(path);
            }
            Ok(Backgrounds::Files(paths))
        }
        other => Err(table.invalid("backgrounds", EXPECTED, reader::describe(other))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../manifests")
            .join(name)
    }

    fn error_of(text: &str) -> String {
        match Recipe::from_str(text, "bad.toml") {
            Ok(recipe) => panic!("accepted a bad recipe: {recipe:?}"),
            Err(e) => e.to_string(),
        }
    }

    fn assert_mentions(message: &str, needles: &[&str]) {
        for needle in needles {
            assert!(
                message.contains(needle),
                "`{needle}` missing from: {message}"
            );
        }
    }

    #[test]
    fn the_pdhuman_manifest_is_the_paper_recipe_and_the_defaults() {
        let recipe = Recipe::from_path(manifest("pdhuman.toml")).unwrap();
        assert_eq!(recipe.splits.train.count, 126_198);
        assert_eq!(recipe.splits.test.count, 27_448);
        assert_eq!((recipe.image.width, recipe.image.height), (512, 512));
        assert_eq!(recipe.camera.ranges.fov_deg, [10.0, 140.0]);
        assert_eq!(recipe.camera.ranges.distance_m, [0.5, 10.0]);
        assert_eq!(recipe.splits.test.protocols, [1.4, 1.8, 2.2, 2.6, 3.0]);
        assert_eq!(
            (recipe.splits.test.tau_min, recipe.splits.test.tau_max),
            (1.4, 5.0)
        );
        assert_eq!(recipe.splits.train.tau_max, 5.0);
        // The manifest spells out exactly the built-in defaults.
        let mut defaults = Recipe::from_str("name = \"pdhuman\"", "defaults.toml").unwrap();
        // Where a recipe was read from is not part of its content.
        defaults.base_dir = recipe.base_dir.clone();
        assert_eq!(recipe, defaults);
    }

    #[test]
    fn the_ci_manifest_is_tiny() {
        let recipe = Recipe::from_path(manifest("ci-tiny.toml")).unwrap();
        assert_eq!(
            (recipe.splits.train.count, recipe.splits.test.count),
            (4, 4)
        );
        assert_eq!((recipe.image.width, recipe.image.height), (128, 128));
        assert_eq!(recipe.splits.test.tau_min, 1.4);
        assert_eq!(recipe.camera, CameraSpec::default());
    }

    #[test]
    fn absent_keys_take_their_defaults_per_table_and_per_split() {
        let text = "name = \"partial\"\n[camera]\nfov_deg = [20, 100]\n[splits.test]\ncount = 10\n";
        let recipe = Recipe::from_str(text, "partial.toml").unwrap();
        assert_eq!(recipe.camera.ranges.fov_deg, [20.0, 100.0]);
        assert_eq!(recipe.camera.ranges.fill, CameraRanges::default().fill);
        assert_eq!(recipe.camera.near_m, 0.01);
        assert_eq!(recipe.splits.test.count, 10);
        assert_eq!(recipe.splits.test.tau_min, 1.4);
        assert_eq!(recipe.splits.test.protocols, [1.4, 1.8, 2.2, 2.6, 3.0]);
        assert_eq!(recipe.splits.train, Splits::default().train);
        assert_eq!(recipe.seed, 0);
        assert_eq!(recipe.image, ImageSpec::default());
        assert_eq!(recipe.body, BodySpec::default());
        assert_eq!(recipe.appearance, AppearanceSpec::default());
    }

    #[test]
    fn antialiasing_is_msaa4_unless_turned_off() {
        assert_eq!(ImageSpec::default().antialiasing, Antialiasing::Msaa4);
        let text = "name = \"fast\"\n[image]\nantialiasing = \"none\"\n";
        let recipe = Recipe::from_str(text, "fast.toml").unwrap();
        assert_eq!(recipe.image.antialiasing, Antialiasing::None);
    }

    #[test]
    fn unknown_keys_are_named_with_a_suggestion() {
        assert_eq!(
            error_of("name = \"x\"\n[camera]\nfov = [10, 140]\n"),
            "unknown key `fov` in [camera] of bad.toml; did you mean `fov_deg`?"
        );
        assert_eq!(
            error_of("name = \"x\"\nsed = 3\n"),
            "unknown key `sed` at the top level of bad.toml; did you mean `seed`?"
        );
        assert_eq!(
            error_of("name = \"x\"\n[splits.test]\ntau_mx = 4\n"),
            "unknown key `tau_mx` in [splits.test] of bad.toml; did you mean `tau_max`?"
        );
        assert_eq!(
            error_of("name = \"x\"\n[splits.validation]\ncount = 4\n"),
            "unknown key `validation` in [splits] of bad.toml"
        );
    }

    #[test]
    fn invalid_values_name_the_field_the_expectation_and_the_value() {
        let cases: &[(&str, &[&str])] = &[
            (
                "[camera]\nfov_deg = [10, 190]",
                &[
                    "bad.toml",
                    "`camera.fov_deg`",
                    "0 < min <= max < 180",
                    "found [10, 190]",
                ],
            ),
            (
                "[camera]\nfov_deg = [0, 90]",
                &["`camera.fov_deg`", "found [0, 90]"],
            ),
            (
                "[camera]\ndistance_m = [5, 1]",
                &["`camera.distance_m`", "min <= max", "found [5, 1]"],
            ),
            (
                "[camera]\nfill = [0.5]",
                &[
                    "`camera.fill`",
                    "two finite numbers",
                    "an array of 1 numbers",
                ],
            ),
            (
                "[camera]\nroll_deg = inf",
                &[
                    "`camera.roll_deg`",
                    "a finite number",
                    "found the number inf",
                ],
            ),
            (
                "[camera]\nfill = [nan, 1.0]",
                &["`camera.fill`", "finite", "found an element the number NaN"],
            ),
            (
                "[camera]\nnear_m = 0.6",
                &[
                    "`camera.near_m`",
                    "below distance_m's minimum 0.5",
                    "found 0.6",
                ],
            ),
            (
                "[camera]\nmin_visible_fraction = 1.5",
                &["`camera.min_visible_fraction`", "(0, 1]", "found 1.5"],
            ),
            (
                "[splits.train]\ncount = 0",
                &["`splits.train.count`", "1..=100000000", "found 0"],
            ),
            (
                "[splits.test]\ncount = -3",
                &["`splits.test.count`", "found -3"],
            ),
            (
                "[splits.test]\ncount = 2.5",
                &["`splits.test.count`", "an integer", "found the number 2.5"],
            ),
            (
                "[splits.test]\nprotocols = [1.8, 1.4]",
                &[
                    "`splits.test.protocols`",
                    "strictly increasing",
                    "[1.8, 1.4]",
                ],
            ),
            (
                "[splits.test]\ntau_max = 1.2",
                &["`splits.test.tau_max`", "above tau_min = 1.4", "found 1.2"],
            ),
            (
                "[image]\nwidth = 0",
                &["`image.width`", "1..=8192", "found 0"],
            ),
            (
                "[image]\nheight = 10000",
                &["`image.height`", "1..=8192", "found 10000"],
            ),
            (
                "[image]\nwidth = \"512\"",
                &["`image.width`", "an integer", "found the string \"512\""],
            ),
            (
                "[image]\nrgb_format = \"gif\"",
                &["`image.rgb_format`", "\"png\" or \"jpeg\"", "\"gif\""],
            ),
            (
                "[image]\nantialiasing = \"fxaa\"",
                &["`image.antialiasing`", "\"msaa4\" or \"none\"", "\"fxaa\""],
            ),
            (
                "[image]\njpeg_quality = 0",
                &["`image.jpeg_quality`", "1..=100"],
            ),
            (
                "[body]\nbetas_std = -1",
                &["`body.betas_std`", "a number > 0", "found -1"],
            ),
            (
                "[body]\ngender = \"other\"",
                &["`body.gender`", "\"neutral\", \"male\" or \"female\""],
            ),
            ("seed = -1", &["`seed`", "an integer >= 0", "found -1"]),
            ("image = 3", &["`image`", "a table", "found the integer 3"]),
        ];
        for (body, needles) in cases {
            assert_mentions(&error_of(&format!("name = \"x\"\n{body}\n")), needles);
        }
        assert_mentions(
            &error_of("seed = 1\n"),
            &["bad.toml", "missing required key `name`"],
        );
        assert_mentions(&error_of("name = \"\"\n"), &["`name`", "an empty string"]);
        assert_mentions(
            &error_of("name = \"x\"\n[camera\n"),
            &["bad.toml is not valid TOML"],
        );
    }

    #[test]
    fn appearance_keys_default_validate_and_suggest() {
        let recipe = Recipe::from_str("name = \"x\"", "x.toml").unwrap();
        assert!(recipe.appearance.clothing);
        assert_eq!(recipe.appearance.backgrounds, Backgrounds::None);
        assert_eq!(recipe.appearance.background_probability, 1.0);
        let text = recipe.to_canonical_toml().unwrap();
        for key in APPEARANCE_KEYS {
            assert!(
                text.contains(&format!("\n{key} = ")),
                "`{key}` missing from:\n{text}"
            );
        }
        let off =
            Recipe::from_str("name = \"x\"\n[appearance]\nclothing = false", "x.toml").unwrap();
        assert!(!off.appearance.clothing);
        assert_eq!(
            error_of("name = \"x\"\n[appearance]\nclothng = true\n"),
            "unknown key `clothng` in [appearance] of bad.toml; did you mean `clothing`?"
        );
        assert_eq!(
            error_of("name = \"x\"\n[appearance]\nbackground = \"none\"\n"),
            "unknown key `background` in [appearance] of bad.toml; did you mean `backgrounds`?"
        );
        assert_mentions(
            &error_of("name = \"x\"\n[appearance]\nclothing = \"yes\"\n"),
            &[
                "`appearance.clothing`",
                "a boolean",
                "found the string \"yes\"",
            ],
        );
        assert_mentions(
            &error_of("name = \"x\"\n[appearance]\nbackground_probability = 1.5\n"),
            &["`appearance.background_probability`", "[0, 1]", "found 1.5"],
        );
        assert_mentions(
            &error_of("name = \"x\"\n[appearance]\nbackgrounds = 3\n"),
            &[
                "`appearance.backgrounds`",
                "\"none\"",
                "found the integer 3",
            ],
        );
        assert_mentions(
            &error_of("name = \"x\"\n[appearance]\nbackgrounds = []\n"),
            &["`appearance.backgrounds`", "found an array of 0 values"],
        );
    }

    #[test]
    fn background_folders_and_lists_resolve_and_must_hold_photos() {
        let root = tempfile::tempdir().unwrap();
        for dir in ["recipes", "photos", "empty"] {
            std::fs::create_dir_all(root.path().join(dir)).unwrap();
        }
        std::fs::write(root.path().join("photos/street.JPG"), b"").unwrap();
        std::fs::write(root.path().join("photos/notes.txt"), b"").unwrap();
        let recipe_file = root.path().join("recipes/r.toml");
        let write = |text: &str| {
            std::fs::write(
                &recipe_file,
                format!("name = \"r\"\n[appearance]\n{text}\n"),
            )
            .unwrap();
            Recipe::from_path(&recipe_file)
        };
        let recipe = write("backgrounds = \"../photos\"").unwrap();
        assert!(
            matches!(&recipe.appearance.backgrounds, Backgrounds::Folder(p) if p.resolved.is_dir())
        );
        assert!(
            recipe
                .to_canonical_toml()
                .unwrap()
                .contains("backgrounds = \"../photos\"")
        );
        let recipe =
            write("backgrounds = [\"../photos/street.JPG\"]\nbackground_probability = 0.5")
                .unwrap();
        let Backgrounds::Files(files) = &recipe.appearance.backgrounds else {
            panic!("{:?}", recipe.appearance.backgrounds)
        };
        assert_eq!(
            files[0].resolved,
            root.path().join("recipes/../photos/street.JPG")
        );
        let text = recipe.to_canonical_toml().unwrap();
        assert!(
            text.contains("backgrounds = [\"../photos/street.JPG\"]"),
            "{text}"
        );
        assert_eq!(Recipe::from_str(&text, &recipe_file).unwrap(), recipe);

        let message = write("backgrounds = \"../empty\"").unwrap_err().to_string();
        assert_mentions(
            &message,
            &[
                "`appearance.backgrounds`",
                "empty",
                "no .png, .jpg or .jpeg",
            ],
        );
        let message = write("backgrounds = [\"../photos/notes.txt\"]")
            .unwrap_err()
            .to_string();
        assert_mentions(
            &message,
            &["`appearance.backgrounds[0]`", "extension \"txt\""],
        );
        let message = write("backgrounds = [\"../photos/street.JPG\", \"../photos/gone.png\"]")
            .unwrap_err()
            .to_string();
        assert_mentions(
            &message,
            &["`appearance.backgrounds[1]`", "gone.png", "no such file"],
        );
        let message = write("backgrounds = [\"../photos/street.JPG\", 7]")
            .unwrap_err()
            .to_string();
        assert_mentions(
            &message,
            &[
                "`appearance.backgrounds[1]`",
                "a file path string",
                "found the integer 7",
            ],
        );
    }

    #[test]
    fn paths_resolve_against_the_recipe_directory_and_must_exist() {
        let root = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(root.path().join("recipes")).unwrap();
        std::fs::create_dir_all(root.path().join("models")).unwrap();
        std::fs::create_dir_all(root.path().join("envs")).unwrap();
        std::fs::create_dir_all(root.path().join("empty")).unwrap();
        std::fs::write(root.path().join("models/smpl.npz"), b"").unwrap();
        std::fs::write(root.path().join("models/smpl.txt"), b"").unwrap();
        std::fs::write(root.path().join("envs/sky.hdr"), b"").unwrap();
        let recipe_file = root.path().join("recipes/r.toml");
        let write = |text: &str| {
            std::fs::write(&recipe_file, format!("name = \"r\"\n{text}\n")).unwrap();
            Recipe::from_path(&recipe_file)
        };

        let recipe = write(
            "[body]\nmodel = \"../models/smpl.npz\"\n[appearance]\nenvironments = \"../envs\"",
        )
        .unwrap();
        let BodyModel::File(model) = &recipe.body.model else {
            panic!("expected a model file, got {:?}", recipe.body.model);
        };
        assert_eq!(
            model.resolved,
            root.path().join("recipes/../models/smpl.npz")
        );
        assert!(model.resolved.is_file());
        assert!(
            matches!(&recipe.appearance.environments, Environments::Folder(p) if p.resolved.is_dir())
        );
        // What serialises is the path as written, not where this machine keeps it.
        let text = recipe.to_canonical_toml().unwrap();
        assert!(text.contains("model = \"../models/smpl.npz\""), "{text}");
        assert!(text.contains("environments = \"../envs\""), "{text}");

        let file = recipe_file.display().to_string();
        let message = write("[body]\nmodel = \"smpl.npz\"")
            .unwrap_err()
            .to_string();
        assert_mentions(
            &message,
            &[&file, "`body.model`", "recipes/smpl.npz", "no such file"],
        );
        let message = write("[body]\nmodel = \"../models/smpl.txt\"")
            .unwrap_err()
            .to_string();
        assert_mentions(
            &message,
            &["`body.model`", ".npz or .pkl", "extension \"txt\""],
        );
        let message = write("[appearance]\nenvironments = \"../nowhere\"")
            .unwrap_err()
            .to_string();
        assert_mentions(
            &message,
            &["`appearance.environments`", "nowhere", ".exr or .hdr"],
        );
        let message = write("[appearance]\nenvironments = \"../empty\"")
            .unwrap_err()
            .to_string();
        assert_mentions(
            &message,
            &[
                "`appearance.environments`",
                "a folder with no .exr or .hdr file",
            ],
        );

        let missing = root.path().join("recipes/absent.toml");
        let message = Recipe::from_path(&missing).unwrap_err().to_string();
        assert_mentions(
            &message,
            &["cannot read recipe", &missing.display().to_string()],
        );
    }

    #[test]
    fn canonical_serialisation_is_stable() {
        for name in ["pdhuman.toml", "ci-tiny.toml"] {
            let path = manifest(name);
            let recipe = Recipe::from_path(&path).unwrap();
            let first = recipe.to_canonical_toml().unwrap();
            let reparsed = Recipe::from_str(&first, &path).unwrap();
            assert_eq!(reparsed, recipe);
            assert_eq!(reparsed.to_canonical_toml().unwrap(), first);
        }
        // Defaults are written out: a one-line recipe serialises every key.
        let text = Recipe::from_str("name = \"x\"", "x.toml")
            .unwrap()
            .to_canonical_toml()
            .unwrap();
        for key in CAMERA_KEYS
            .iter()
            .chain(SPLIT_KEYS)
            .chain(IMAGE_KEYS)
            .chain(BODY_KEYS)
        {
            assert!(
                text.contains(&format!("\n{key} = ")),
                "`{key}` missing from:\n{text}"
            );
        }
        assert!(
            text.starts_with("name = \"x\"\nseed = 0\n\n[image]\n"),
            "{text}"
        );
    }

    #[test]
    fn json_keeps_the_field_order_with_camera_ranges_flattened() {
        let recipe = Recipe::from_path(manifest("ci-tiny.toml")).unwrap();
        let json = serde_json::to_string(&recipe).unwrap();
        assert!(
            json.starts_with("{\"name\":\"ci-tiny\",\"seed\":0,\"image\":{\"width\":128,"),
            "{json}"
        );
        assert!(
            json.contains(
                "\"camera\":{\"fov_deg\":[10.0,140.0],\"distance_m\":[0.5,10.0],\"fill\""
            ),
            "{json}"
        );
        assert!(json.contains("\"body\":{\"model\":\"open\""), "{json}");
    }
}
