//! PDHuman recipes: a TOML file that fixes everything a dataset depends on apart from the
//! generator version and the body model's bytes. Parsing is serde's, with unknown keys denied in
//! every table (and a did-you-mean suggestion added); a pass after it fills defaults (the paper's
//! PDHuman values), validates every field with an error that names the file, the line and
//! column, and the dotted key, and resolves paths against the recipe's directory.
//!
//! The parsed [`Recipe`] serialises (serde, or [`Recipe::to_canonical_toml`]) in a fixed field
//! order with every default written out; dataset identity is checked by comparing that form.
//! The key-by-key reference is the table in this crate's README.
//!
//! Modules: `file` is the file as written (the serde schema), `validate` turns it into a
//! [`Recipe`] (`spec`) using `written`'s typed reads, `assets` checks the keys that name files,
//! `defaults` holds every default, `canonical` writes the canonical TOML's densities inline,
//! `suggest` the did-you-mean and `error` the errors.

mod assets;
mod canonical;
mod defaults;
mod error;
mod file;
mod spec;
mod suggest;
mod validate;
mod written;

use std::path::Path;

pub use error::{Location, RecipeError};
pub use spec::{
    AppearanceSpec, BACKGROUND_EXTENSIONS, Backgrounds, BodySource, BodySpec, CameraSpec,
    Environments, GarmentStyle, ImageSpec, MAX_IMAGE_SIDE_PX, MAX_SPLIT_COUNT, Recipe, RecipePath,
    RgbFormat, SplitSpec, Splits, WardrobeMix, Weights,
};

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
        let written = file::parse(text, &file)?;
        let base_dir = source.parent().unwrap_or(Path::new(""));
        let source = written::Source { file: &file, text };
        validate::recipe(written, source, base_dir)
    }

    /// The canonical TOML form: fixed key order, every default written out. Parsing it gives the
    /// same recipe back, and serialising that gives the same text.
    pub fn to_canonical_toml(&self) -> Result<String, RecipeError> {
        let serialise_error = |message: String| RecipeError::Serialise {
            name: self.name.clone(),
            message,
        };
        let text = toml::to_string(self).map_err(|e| serialise_error(e.to_string()))?;
        canonical::inline_camera_densities(&text).map_err(|e| serialise_error(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use pdhuman_camera::{CameraRanges, Density, Framing, Shape};
    use pdhuman_render::Antialiasing;

    use super::*;
    use crate::file::{APPEARANCE_KEYS, BODY_KEYS, CAMERA_KEYS, IMAGE_KEYS, SPLIT_KEYS};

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
        assert_eq!(recipe.camera.ranges.fov_deg.support(), [10.0, 140.0]);
        // The fitted distance density lies inside the paper's camera radius [0.5, 10] m.
        assert_eq!(recipe.camera.ranges.distance_m.support(), [0.5, 4.0]);
        assert_eq!(recipe.camera.ranges.framing, Framing::Distance);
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
        assert_eq!(
            recipe.camera.ranges.fov_deg,
            Density::Uniform([20.0, 100.0])
        );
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
    fn antialiasing_is_fxaa_unless_chosen() {
        assert_eq!(ImageSpec::default().antialiasing, Antialiasing::Fxaa);
        let text = "name = \"fast\"\n[image]\nantialiasing = \"none\"\n";
        let recipe = Recipe::from_str(text, "fast.toml").unwrap();
        assert_eq!(recipe.image.antialiasing, Antialiasing::None);
    }

    #[test]
    fn unknown_keys_are_named_with_a_suggestion() {
        assert_eq!(
            error_of("name = \"x\"\n[camera]\nfov = [10, 140]\n"),
            "unknown key `fov` in [camera] of bad.toml:3:1; did you mean `fov_deg`?"
        );
        assert_eq!(
            error_of("name = \"x\"\nsed = 3\n"),
            "unknown key `sed` at the top level of bad.toml:2:1; did you mean `seed`?"
        );
        assert_eq!(
            error_of("name = \"x\"\n[splits.test]\ntau_mx = 4\n"),
            "unknown key `tau_mx` in [splits.test] of bad.toml:3:1; did you mean `tau_max`?"
        );
        assert_eq!(
            error_of("name = \"x\"\n[splits.validation]\ncount = 4\n"),
            "unknown key `validation` in [splits] of bad.toml:2:9"
        );
    }

    #[test]
    fn invalid_values_name_the_field_the_expectation_and_the_value() {
        let cases: &[(&str, &[&str])] = &[
            (
                "[camera]\nfov_deg = [10, 190]",
                &[
                    "bad.toml:3:11:",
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
                "[camera]\nfov_deg = { density = \"beta\", range = [10, 140] }",
                &[
                    "`camera.fov_deg`",
                    "density table",
                    "unknown variant `beta`",
                ],
            ),
            (
                "[camera]\nfov_deg = { density = \"power\", range = [10, 140], exponnt = 2 }",
                &["`camera.fov_deg`", "unknown field `exponnt`"],
            ),
            (
                "[camera]\nfov_deg = { density = \"power\", range = [10, 190], exponent = 2 }",
                &[
                    "`camera.fov_deg`",
                    "0 < min <= max < 180",
                    "found a density over [10, 190]",
                ],
            ),
            (
                "[camera]\nfill = { density = \"power\", range = [0.3, 1.2], exponent = -2 }",
                &[
                    "`camera.fill`",
                    "exponent: a finite number > -1",
                    "found -2",
                ],
            ),
            (
                "[camera]\nelevation_deg = { density = \"piecewise_linear\", points = [[0, 1], [0, 2]] }",
                &[
                    "`camera.elevation_deg`",
                    "x strictly increasing",
                    "x = 0 followed by x = 0",
                ],
            ),
            (
                "[camera]\nazimuth_deg = \"all\"",
                &[
                    "`camera.azimuth_deg`",
                    "[min, max] pair (uniform) or a density table",
                    "found the string \"all\"",
                ],
            ),
            (
                "[camera]\nframing = \"dolly\"",
                &[
                    "`camera.framing`",
                    "\"fill\" or \"distance\"",
                    "found the string \"dolly\"",
                ],
            ),
            (
                "[camera]\nframing = \"fill\"",
                &[
                    "`camera.distance_m`",
                    "this key filters",
                    "found a density table",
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
                &[
                    "bad.toml:3:11:",
                    "`splits.test.tau_max`",
                    "above tau_min = 1.4",
                    "found 1.2",
                ],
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
                &[
                    "bad.toml:3:9:",
                    "`image.width`",
                    "an integer",
                    "found the string \"512\"",
                ],
            ),
            (
                "[image]\nrgb_format = \"gif\"",
                &["`image.rgb_format`", "\"png\" or \"jpeg\"", "\"gif\""],
            ),
            (
                "[image]\nantialiasing = \"smaa\"",
                &[
                    "`image.antialiasing`",
                    "\"fxaa\", \"msaa4\" or \"none\"",
                    "\"smaa\"",
                ],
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
            (
                "[splits.train]\ntau_min = 6",
                &[
                    "bad.toml: `splits.train.tau_max`",
                    "above tau_min = 6",
                    "found 5",
                ],
            ),
            (
                "[pose]\nperturbation_std = 3",
                &["bad.toml:3:1:", "`pose.perturbation_std`", "unknown field"],
            ),
            ("seed = -1", &["`seed`", "an integer >= 0", "found -1"]),
            (
                "image = 3",
                &["bad.toml:2:9:", "`image`", "a table", "found the integer 3"],
            ),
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
            &["bad.toml is not valid TOML", "line 2, column 8"],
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
                text.contains(&format!("\n{key} = "))
                    || text.contains(&format!("[appearance.{key}.")),
                "`{key}` missing from:\n{text}"
            );
        }
        let off =
            Recipe::from_str("name = \"x\"\n[appearance]\nclothing = false", "x.toml").unwrap();
        assert!(!off.appearance.clothing);
        assert_eq!(
            error_of("name = \"x\"\n[appearance]\nclothng = true\n"),
            "unknown key `clothng` in [appearance] of bad.toml:3:1; did you mean `clothing`?"
        );
        assert_eq!(
            error_of("name = \"x\"\n[appearance]\nbackground = \"none\"\n"),
            "unknown key `background` in [appearance] of bad.toml:3:1; did you mean `backgrounds`?"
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
        let BodySource::File(model) = &recipe.body.model else {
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
        for (text, expected) in [
            ("", Environments::Default),
            (
                "[appearance]\nenvironments = \"default\"",
                Environments::Default,
            ),
            (
                "[appearance]\nenvironments = \"procedural\"",
                Environments::Procedural,
            ),
        ] {
            let recipe = write(text).unwrap();
            assert_eq!(recipe.appearance.environments, expected, "{text:?}");
            let keyword = if expected == Environments::Default {
                "default"
            } else {
                "procedural"
            };
            let canonical = recipe.to_canonical_toml().unwrap();
            assert!(
                canonical.contains(&format!("environments = \"{keyword}\"")),
                "{canonical}"
            );
        }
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
    fn a_recipe_that_writes_the_fill_but_no_framing_draws_the_fill() {
        let text = "name = \"old\"\n[camera]\nfov_deg = [10, 140]\ndistance_m = [0.5, 10]\nfill = [0.3, 1.2]\n";
        let recipe = Recipe::from_str(text, "old.toml").unwrap();
        assert_eq!(recipe.camera.ranges.framing, Framing::Fill);
        // ... and serialises without the key, as before `framing` existed.
        let json = serde_json::to_string(&recipe.camera).unwrap();
        assert!(!json.contains("framing"), "{json}");
        let canonical = recipe.to_canonical_toml().unwrap();
        assert_eq!(Recipe::from_str(&canonical, "old.toml").unwrap(), recipe);
        let default = Recipe::from_str("name = \"new\"", "new.toml").unwrap();
        assert_eq!(default.camera.ranges.framing, Framing::Distance);
    }

    #[test]
    fn shaped_densities_are_read_and_written_back() {
        let text = "name = \"shaped\"\n[camera]\n\
            fov_deg = { density = \"power\", range = [10, 140], exponent = 2 }\n\
            elevation_deg = { density = \"piecewise_linear\", points = [[-20, 1], [40, 0]] }\n";
        let recipe = Recipe::from_str(text, "shaped.toml").unwrap();
        let power = Shape::Power {
            range: [10.0, 140.0],
            exponent: 2.0,
        };
        assert_eq!(recipe.camera.ranges.fov_deg, Density::Shaped(power));
        let linear = Shape::PiecewiseLinear {
            points: vec![[-20.0, 1.0], [40.0, 0.0]],
        };
        assert_eq!(recipe.camera.ranges.elevation_deg, Density::Shaped(linear));
        let canonical = recipe.to_canonical_toml().unwrap();
        assert!(
            canonical.contains(
                "\nfov_deg = { density = \"power\", range = [10.0, 140.0], exponent = 2.0 }\n"
            ),
            "{canonical}"
        );
        assert_eq!(Recipe::from_str(&canonical, "shaped.toml").unwrap(), recipe);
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
                "\"camera\":{\"fov_deg\":{\"density\":\"piecewise_linear\",\"points\":[[10.0,"
            ),
            "{json}"
        );
        assert!(
            json.contains("]]},\"fill\":[0.35,1.5],\"framing\":\"distance\",\"azimuth_deg\""),
            "{json}"
        );
        assert!(json.contains("\"body\":{\"model\":\"open\""), "{json}");
    }
}
