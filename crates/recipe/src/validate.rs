//! The pass after parsing: every written value is typed, range-checked and combined with the
//! defaults into a [`Recipe`]. Errors name the key and where it is written.

use std::path::Path;

use pdhuman_camera::{CameraRanges, Framing};
use pdhuman_pose::PoseSampling;

use crate::assets;
use crate::error::RecipeError;
use crate::file::{
    AppearanceTable, BodyTable, CameraTable, ImageTable, RecipeFile, Section, SplitTable,
    SplitsTable, Written,
};
use crate::spec::{
    AppearanceSpec, BodySpec, CameraSpec, GarmentStyle, ImageSpec, MAX_IMAGE_SIDE_PX,
    MAX_SPLIT_COUNT, Recipe, SplitSpec, Splits, WardrobeMix, Weights,
};
use crate::suggest::suggest;
use crate::written::{Source, Table, describe};
use pdhuman_wardrobe::Named;

/// Checks `file` (the text of `source`) and resolves its paths against `base_dir`.
pub(crate) fn recipe(
    file: RecipeFile,
    source: Source,
    base_dir: &Path,
) -> Result<Recipe, RecipeError> {
    let root = Table::new(source, "");
    let name = root.required_string("name", file.name.as_ref(), "a non-empty recipe name")?;
    if name.trim().is_empty() {
        let expected = "a non-empty recipe name";
        return Err(root.invalid("name", file.name.as_ref(), expected, "an empty string"));
    }
    let seed = root.integer("seed", file.seed.as_ref(), 0)?;
    let seed = u64::try_from(seed).map_err(|_| {
        root.invalid(
            "seed",
            file.seed.as_ref(),
            "an integer >= 0",
            seed.to_string(),
        )
    })?;
    let Section(pose) = file.pose;
    Ok(Recipe {
        name,
        seed,
        image: image(&Table::new(source, "image"), &file.image.0)?,
        camera: camera(&Table::new(source, "camera"), &file.camera.0)?,
        body: body(&Table::new(source, "body"), &file.body.0, base_dir)?,
        splits: splits(source, &file.splits.0)?,
        appearance: appearance(
            &Table::new(source, "appearance"),
            &file.appearance.0,
            base_dir,
        )?,
        pose: checked_pose(&root, pose)?,
        base_dir: base_dir.to_path_buf(),
    })
}

fn bounded_integer<T: TryFrom<i64>>(
    table: &Table,
    key: &str,
    value: Option<&Written>,
    default: T,
    range: std::ops::RangeInclusive<i64>,
    expected: &str,
) -> Result<T, RecipeError>
where
    i64: From<T>,
{
    let number = table.integer(key, value, i64::from(default))?;
    let out_of_range = || table.invalid(key, value, expected, number.to_string());
    if !range.contains(&number) {
        return Err(out_of_range());
    }
    T::try_from(number).map_err(|_| out_of_range())
}

fn image(table: &Table, written: &ImageTable) -> Result<ImageSpec, RecipeError> {
    let default = ImageSpec::default();
    let side = |key, value, default| {
        let expected = "an image side of 1..=8192 pixels";
        bounded_integer(table, key, value, default, 1..=MAX_IMAGE_SIDE_PX, expected)
    };
    let rgb_format = table.keyword(
        "rgb_format",
        written.rgb_format.as_ref(),
        default.rgb_format,
        "\"png\" or \"jpeg\"",
    )?;
    let antialiasing = table.keyword(
        "antialiasing",
        written.antialiasing.as_ref(),
        default.antialiasing,
        "\"fxaa\", \"msaa4\" or \"none\"",
    )?;
    Ok(ImageSpec {
        width: side("width", written.width.as_ref(), default.width)?,
        height: side("height", written.height.as_ref(), default.height)?,
        rgb_format,
        jpeg_quality: bounded_integer(
            table,
            "jpeg_quality",
            written.jpeg_quality.as_ref(),
            default.jpeg_quality,
            1..=100,
            "a JPEG quality of 1..=100",
        )?,
        antialiasing,
    })
}

fn camera(table: &Table, written: &CameraTable) -> Result<CameraSpec, RecipeError> {
    let default = CameraSpec::default();
    let d = &default.ranges;
    let ranges = CameraRanges {
        fov_deg: table.density("fov_deg", written.fov_deg.as_ref(), &d.fov_deg)?,
        distance_m: table.density("distance_m", written.distance_m.as_ref(), &d.distance_m)?,
        fill: table.density("fill", written.fill.as_ref(), &d.fill)?,
        framing: table.keyword(
            "framing",
            written.framing.as_ref(),
            default_framing(written, d.framing),
            "\"fill\" or \"distance\"",
        )?,
        azimuth_deg: table.density("azimuth_deg", written.azimuth_deg.as_ref(), &d.azimuth_deg)?,
        elevation_deg: table.density(
            "elevation_deg",
            written.elevation_deg.as_ref(),
            &d.elevation_deg,
        )?,
        roll_deg: table.number("roll_deg", written.roll_deg.as_ref(), d.roll_deg)?,
        look_at_offset_m: table.number(
            "look_at_offset_m",
            written.look_at_offset_m.as_ref(),
            d.look_at_offset_m,
        )?,
    };
    // The camera crate owns the rules for its ranges; only the file, table and place are added.
    ranges.validate().map_err(|e| {
        let value = written.range(e.field);
        table.invalid(e.field, value, e.expected, e.found)
    })?;
    let [distance_min, _] = ranges.distance_m.support();
    let near_m = table.number("near_m", written.near_m.as_ref(), default.near_m)?;
    if !(near_m > 0.0 && near_m < distance_min) {
        return Err(table.invalid(
            "near_m",
            written.near_m.as_ref(),
            format!(
                "a near plane > 0 and below distance_m's minimum {} m",
                distance_min
            ),
            near_m.to_string(),
        ));
    }
    let min_visible_fraction = table.number(
        "min_visible_fraction",
        written.min_visible_fraction.as_ref(),
        default.min_visible_fraction,
    )?;
    if !(min_visible_fraction > 0.0 && min_visible_fraction <= 1.0) {
        return Err(table.invalid(
            "min_visible_fraction",
            written.min_visible_fraction.as_ref(),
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

/// Before `framing` existed every recipe drew the fill, so one that writes `fill` but no
/// `framing` keeps that meaning (and its datasets' identity); otherwise the built-in default.
fn default_framing(written: &CameraTable, built_in: Framing) -> Framing {
    if written.fill.is_some() {
        Framing::Fill
    } else {
        built_in
    }
}

fn positive(
    table: &Table,
    key: &str,
    value: Option<&Written>,
    default: f64,
) -> Result<f64, RecipeError> {
    let number = table.number(key, value, default)?;
    if number > 0.0 {
        Ok(number)
    } else {
        Err(table.invalid(key, value, "a number > 0", number.to_string()))
    }
}

fn body(table: &Table, written: &BodyTable, base_dir: &Path) -> Result<BodySpec, RecipeError> {
    let default = BodySpec::default();
    Ok(BodySpec {
        model: assets::body_source(table, written.model.as_ref(), base_dir)?,
        betas_std: positive(
            table,
            "betas_std",
            written.betas_std.as_ref(),
            default.betas_std,
        )?,
        betas_clip: positive(
            table,
            "betas_clip",
            written.betas_clip.as_ref(),
            default.betas_clip,
        )?,
        gender: table.keyword(
            "gender",
            written.gender.as_ref(),
            default.gender,
            "\"neutral\", \"male\" or \"female\"",
        )?,
    })
}

fn splits(source: Source, written: &SplitsTable) -> Result<Splits, RecipeError> {
    let default = Splits::default();
    Ok(Splits {
        train: split(
            &Table::new(source, "splits.train"),
            &written.train.0,
            &default.train,
        )?,
        test: split(
            &Table::new(source, "splits.test"),
            &written.test.0,
            &default.test,
        )?,
    })
}

fn split(
    table: &Table,
    written: &SplitTable,
    default: &SplitSpec,
) -> Result<SplitSpec, RecipeError> {
    let count = table.integer("count", written.count.as_ref(), default.count as i64)?;
    if !(1..=MAX_SPLIT_COUNT).contains(&count) {
        return Err(table.invalid(
            "count",
            written.count.as_ref(),
            "a sample count of 1..=100000000 (ids have 8 digits)",
            count.to_string(),
        ));
    }
    let tau_min = table.number("tau_min", written.tau_min.as_ref(), default.tau_min)?;
    if tau_min < 0.0 {
        return Err(table.invalid(
            "tau_min",
            written.tau_min.as_ref(),
            "a tau threshold >= 0",
            tau_min.to_string(),
        ));
    }
    let tau_max = table.number("tau_max", written.tau_max.as_ref(), default.tau_max)?;
    if tau_max <= tau_min {
        return Err(table.invalid(
            "tau_max",
            written.tau_max.as_ref(),
            format!("a value above tau_min = {tau_min}"),
            tau_max.to_string(),
        ));
    }
    let protocols = table.numbers("protocols", written.protocols.as_ref(), &default.protocols)?;
    let in_range = protocols.iter().all(|t| (tau_min..tau_max).contains(t));
    let increasing = protocols.windows(2).all(|w| w[0] < w[1]);
    if !(in_range && increasing) {
        return Err(table.invalid(
            "protocols",
            written.protocols.as_ref(),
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

/// `[pose]` was read by the pose crate's own serde schema; its values are validated by the pose
/// crate too, and errors are reported as this recipe's.
fn checked_pose(root: &Table, pose: PoseSampling) -> Result<PoseSampling, RecipeError> {
    pose.validate()
        .map_err(|e| root.invalid("pose", None, "valid pose settings", e.to_string()))?;
    Ok(pose)
}

fn appearance(
    table: &Table,
    written: &AppearanceTable,
    base_dir: &Path,
) -> Result<AppearanceSpec, RecipeError> {
    let environments = assets::environments(table, written.environments.as_ref(), base_dir)?;
    let default = AppearanceSpec::default();
    let background_probability = table.number(
        "background_probability",
        written.background_probability.as_ref(),
        default.background_probability,
    )?;
    if !(0.0..=1.0).contains(&background_probability) {
        return Err(table.invalid(
            "background_probability",
            written.background_probability.as_ref(),
            "a probability in [0, 1]",
            background_probability.to_string(),
        ));
    }
    let wardrobe = match &written.wardrobe {
        None => default.wardrobe,
        Some(w) => {
            let t = table.nested("appearance.wardrobe");
            let d = default.wardrobe;
            WardrobeMix {
                tops: weights(&t, "tops", w.tops.as_ref(), d.tops)?,
                bottoms: weights(&t, "bottoms", w.bottoms.as_ref(), d.bottoms)?,
                hair: weights(&t, "hair", w.hair.as_ref(), d.hair)?,
                shoes: weights(&t, "shoes", w.shoes.as_ref(), d.shoes)?,
            }
        }
    };
    Ok(AppearanceSpec {
        environments,
        clothing: table.boolean("clothing", written.clothing.as_ref(), default.clothing)?,
        garments: garment_style(table, written.garments.as_ref())?,
        wardrobe,
        backgrounds: assets::backgrounds(table, written.backgrounds.as_ref(), base_dir)?,
        background_probability,
    })
}

/// `appearance.garments`: `"geometry"` (the default) or `"painted"`.
fn garment_style(table: &Table, value: Option<&Written>) -> Result<GarmentStyle, RecipeError> {
    let name = table.string("garments", value, GarmentStyle::NAMES[0])?;
    match name.as_str() {
        "geometry" => Ok(GarmentStyle::Geometry),
        "painted" => Ok(GarmentStyle::Painted),
        other => Err(table.invalid(
            "garments",
            value,
            "\"geometry\" or \"painted\"",
            found_name(other, &GarmentStyle::NAMES),
        )),
    }
}

/// One `[appearance.wardrobe]` table of weights by name, e.g. `hair = { short = 2, bald = 1 }`.
fn weights<K: Named>(
    table: &Table,
    key: &str,
    value: Option<&Written>,
    default: Weights<K>,
) -> Result<Weights<K>, RecipeError> {
    let Some(v) = value else {
        return Ok(default);
    };
    let names: Vec<&'static str> = K::ALL.iter().map(|k| k.name()).collect();
    let expected = format!(
        "a table of non-negative weights, not all zero, by name ({})",
        names.join(", ")
    );
    let toml::Value::Table(entries) = v.get_ref() else {
        return Err(table.invalid(key, Some(v), expected, describe(v.get_ref())));
    };
    let mut weights = Vec::new();
    for (name, weight) in entries {
        let Some(kind) = K::from_name(name) else {
            return Err(table.invalid(key, Some(v), expected, found_name(name, &names)));
        };
        let weight = match weight {
            toml::Value::Integer(i) => *i as f64,
            toml::Value::Float(f) => *f,
            other => {
                let found = format!("`{name}` = {}", describe(other));
                return Err(table.invalid(key, Some(v), expected, found));
            }
        };
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(table.invalid(key, Some(v), expected, format!("`{name}` = {weight}")));
        }
        weights.push((kind, weight));
    }
    if weights.iter().all(|w| w.1 == 0.0) {
        return Err(table.invalid(key, Some(v), expected, "no positive weight"));
    }
    // In the kinds' order, whatever order the file wrote them in.
    weights.sort_by_key(|w| K::ALL.iter().position(|k| *k == w.0));
    Ok(Weights(weights))
}

/// An unknown name as found, with the closest known one.
fn found_name(name: &str, known: &[&'static str]) -> String {
    match suggest(name, known) {
        Some(close) => format!("{name:?}; did you mean {close:?}?"),
        None => format!("{name:?}"),
    }
}
