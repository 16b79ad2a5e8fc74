//! Variety of the default recipe: 500 records-only training samples of `manifests/pdhuman.toml`
//! use many library poses inside their joint limits, skin from light to dark, every garment type
//! and every environment; the same sample id always looks the same; and every one of PolyHaven's
//! CC0 maps, at its calibrated exposure, shows the body at about one brightness.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use pdhuman_format::record::{GARMENT_TYPES, PATTERNS};
use pdhuman_generator::appearance::{EXPOSURE_RANGE, SKIN_TONES};
use pdhuman_pose::{BODY_LIMITS, JOINT_NAMES};
use serde_json::Value;

use crate::util::*;

const COUNT: usize = 500;

fn generate_records(dir: &Path, count: usize) -> Vec<Value> {
    let out = dir.display().to_string();
    let recipe = recipe("pdhuman.toml");
    let count = count.to_string();
    run_ok(&[
        "generate",
        "--recipe",
        &recipe,
        "--out",
        &out,
        "--records-only",
        "--split",
        "train",
        "--count",
        &count,
        "--quiet",
    ]);
    records(dir, "train")
}

/// The two `[x, y, z]` anatomical Euler solutions (degrees) of `R = Rz(z) Ry(y) Rx(x)` for an
/// axis-angle rotation, computed here from Rodrigues' formula (independent of the pose crate).
fn euler_solutions(axis_angle: [f64; 3]) -> [[f64; 3]; 2] {
    let angle = axis_angle.iter().map(|c| c * c).sum::<f64>().sqrt();
    let [x, y, z] = if angle > 0.0 {
        axis_angle.map(|c| c / angle)
    } else {
        [1.0, 0.0, 0.0]
    };
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let r = [
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
        [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
    ];
    let ey = (-r[2][0]).clamp(-1.0, 1.0).asin();
    let ex = r[2][1].atan2(r[2][2]);
    let ez = r[1][0].atan2(r[0][0]);
    let first = [ex, ey, ez].map(f64::to_degrees);
    let wrap = |a: f64| (a + 540.0).rem_euclid(360.0) - 180.0;
    [
        first,
        [
            wrap(first[0] + 180.0),
            wrap(180.0 - first[1]),
            wrap(first[2] + 180.0),
        ],
    ]
}

/// Whether body-pose slot `slot` (SMPL joint slot + 1) has an Euler decomposition inside its
/// limits, right-side joints un-mirrored as docs/POSES.md describes.
fn within_limits(slot: usize, axis_angle: [f64; 3], tolerance_deg: f64) -> bool {
    let limits = BODY_LIMITS[slot];
    let right = JOINT_NAMES[slot + 1].starts_with("right_");
    euler_solutions(axis_angle).iter().any(|e| {
        let e = if right { [e[0], -e[1], -e[2]] } else { *e };
        [limits.x, limits.y, limits.z]
            .iter()
            .zip(e)
            .all(|(range, v)| range[0] - tolerance_deg <= v && v <= range[1] + tolerance_deg)
    })
}

fn triple(value: &Value) -> [f64; 3] {
    std::array::from_fn(|k| value[k].as_f64().unwrap())
}

#[test]
fn the_default_recipe_gives_varied_poses_skins_clothes_and_environments() {
    let dir = tempfile::tempdir().unwrap();
    let records = generate_records(dir.path(), COUNT);
    assert_eq!(records.len(), COUNT);

    // Poses: at least 40 distinct library poses, each joint inside its limits, and about a
    // quarter captured motion (the recipe's weights 2.7 : 1) when the clips are installed.
    let mut poses = BTreeSet::new();
    let mut captured = 0;
    for r in &records {
        let source = r["body"]["pose_source"].as_str().unwrap();
        if source.starts_with("deepmimic:") {
            captured += 1;
            continue;
        }
        let name = source
            .strip_prefix("library:")
            .and_then(|s| s.split('#').next());
        poses.insert(
            name.unwrap_or_else(|| panic!("neither a library pose nor a clip: {source}"))
                .to_string(),
        );
        for (slot, joint) in r["body"]["body_pose"]
            .as_array()
            .unwrap()
            .iter()
            .enumerate()
        {
            let aa = triple(joint);
            assert!(
                within_limits(slot, aa, 0.01),
                "{}: {} = {aa:?} outside {:?} ({source})",
                r["id"],
                JOINT_NAMES[slot + 1],
                BODY_LIMITS[slot]
            );
        }
    }
    assert!(
        poses.len() >= 40,
        "only {} library poses: {poses:?}",
        poses.len()
    );
    // The clips are in use when dataset.json lists them (without them the library serves alone).
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("dataset.json")).unwrap())
            .unwrap();
    let clips = manifest["assets"]
        .as_array()
        .unwrap()
        .iter()
        .any(|a| a["kind"] == "motion");
    assert_eq!(
        clips,
        captured > 0,
        "motion assets listed: {clips}, captured poses: {captured}"
    );
    if clips {
        assert!(
            (0.2..0.3).contains(&(captured as f64 / COUNT as f64)),
            "{captured} of {COUNT} poses captured"
        );
    }

    // Skin from light to dark: both ends of the palette are reached within a tenth of a step.
    let positions: Vec<f64> = records
        .iter()
        .map(|r| r["appearance"]["skin_tone_position"].as_f64().unwrap())
        .collect();
    let last = (SKIN_TONES.len() - 1) as f64;
    assert!(
        positions.iter().any(|&p| p < 0.1) && positions.iter().any(|&p| p > last - 0.1),
        "{positions:?}"
    );
    let luminance = |r: &Value| triple(&r["appearance"]["skin_tone"]).iter().sum::<f64>();
    let lightest = records.iter().map(luminance).fold(0.0, f64::max);
    let darkest = records.iter().map(luminance).fold(f64::INFINITY, f64::min);
    assert!(
        lightest > 4.0 * darkest,
        "skin luminance spans only {darkest}..{lightest}"
    );

    // Clothing: every garment type and every pattern is worn.
    let mut types = BTreeMap::new();
    let mut patterns = BTreeSet::new();
    for r in &records {
        let clothing = &r["appearance"]["clothing"];
        for slot in ["top", "bottom", "shoes"] {
            if clothing[slot].is_null() {
                continue;
            }
            *types
                .entry(clothing[slot]["type"].as_str().unwrap().to_string())
                .or_insert(0) += 1;
            patterns.insert(
                clothing[slot]["fabric"]["pattern"]
                    .as_str()
                    .unwrap()
                    .to_string(),
            );
        }
        assert!(r["appearance"]["background"].is_null());
        assert_eq!(triple(&r["appearance"]["light_tint"]), [1.0; 3]);
    }
    for kind in GARMENT_TYPES {
        assert!(types.contains_key(kind), "{kind} never worn: {types:?}");
    }
    for pattern in PATTERNS {
        assert!(
            patterns.contains(pattern),
            "{pattern} never used: {patterns:?}"
        );
    }

    // Environments: every one listed in dataset.json lights some sample.
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("dataset.json")).unwrap())
            .unwrap();
    let listed: BTreeSet<String> = manifest["assets"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["kind"] == "environment")
        .map(|a| a["id"].as_str().unwrap().to_string())
        .collect();
    // "default": PolyHaven's 8 CC0 maps when the cache holds them, else the procedural set.
    let photographic = listed
        .iter()
        .all(|id| id.starts_with("polyhaven-blender-data/"));
    if photographic {
        assert_eq!(listed.len(), 8, "{listed:?}");
    } else {
        assert!(listed.len() >= 10, "{listed:?}");
    }
    let used: BTreeSet<String> = records
        .iter()
        .map(|r| r["appearance"]["environment"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(used, listed);
}

/// The same sample id gives the same pose, shape, clothes and environment whatever else the run
/// makes: sample 7 of a 10-sample run equals sample 7 of a 20-sample run.
#[test]
fn a_sample_id_always_looks_the_same() {
    let small = tempfile::tempdir().unwrap();
    let large = tempfile::tempdir().unwrap();
    let a = generate_records(small.path(), 10);
    let b = generate_records(large.path(), 20);
    for key in ["body", "appearance", "camera"] {
        assert_eq!(a[7][key], b[7][key], "{key} of sample 7 differs");
    }
    assert_ne!(a[7]["appearance"], a[8]["appearance"]);
}

/// Rendered samples per map in the exposure test, and their width and height.
const EXPOSURE_SAMPLES: usize = 32;
const EXPOSURE_SIZE: u32 = 128;
/// The band every map's median body luminance must lie in, and the largest ratio of the brightest
/// map's to the darkest's (docs/SCENES.md, Exposure).
const BODY_LUMINANCE_BAND: [f64; 2] = [0.25, 0.5];
const MAX_MAP_SPREAD: f64 = 1.6;

/// Median of a non-empty list.
fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    0.5 * (values[(n - 1) / 2] + values[n / 2])
}

/// The median luminance (Rec. 709 weights on the sRGB-encoded values, 0 to 1) of a sample's
/// body pixels, the pixels its IUV image gives a part.
fn body_median_luminance(root: &Path, record: &Value) -> f64 {
    let file = |kind: &str| root.join(record["files"][kind]["path"].as_str().unwrap());
    let rgb = image::open(file("rgb")).unwrap().into_rgb8();
    let iuv = image::open(file("iuv")).unwrap().into_rgb16();
    let luminance: Vec<f64> = rgb
        .pixels()
        .zip(iuv.pixels())
        .filter(|(_, label)| label[0] > 0)
        .map(|(p, _)| {
            (0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])) / 255.0
        })
        .collect();
    assert!(
        !luminance.is_empty(),
        "a sample without body pixels: {record}"
    );
    median(luminance)
}

/// Each of PolyHaven's 8 CC0 maps lights the same 32 rendered training samples of the default
/// recipe (a folder holding that map alone, so every draw but the map is the same): the body's
/// median luminance lies in [`BODY_LUMINANCE_BAND`] under every map, and the brightest map's is at
/// most [`MAX_MAP_SPREAD`] times the darkest's (0.30 under sunset to 0.36 under night, 1.18x,
/// when written; before the maps were calibrated 0.13 under night to 0.39 under interior, 2.9x).
/// `dataset.json` gives each map's calibration, and every sample's exposure varies around it
/// within the drawn range.
#[test]
fn every_cc0_map_shows_the_body_at_about_one_brightness() {
    let cache = pdhuman_openbody::default_cache_dir();
    let set = pdhuman_assets::polyhaven_blender_data();
    let Some(folder) = pdhuman_assets::installed(&set, &cache).unwrap() else {
        panic!(
            "PolyHaven's CC0 maps are not installed in {}: run `pdhuman assets fetch` (or .ci/setup)",
            cache.display()
        );
    };
    let mut maps: Vec<_> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .collect();
    maps.sort();
    assert_eq!(maps.len(), 8, "{maps:?}");

    let recipe = std::fs::read_to_string(recipe("pdhuman.toml")).unwrap();
    let mut medians = BTreeMap::new();
    for map in &maps {
        let name = map.file_name().unwrap().to_string_lossy().into_owned();
        let dir = temp_dir();
        let one_map = dir.path().join("maps");
        std::fs::create_dir(&one_map).unwrap();
        std::os::unix::fs::symlink(map, one_map.join(&name)).unwrap();
        let size = EXPOSURE_SIZE.to_string();
        let this_recipe = recipe
            .replace(
                "environments = \"default\"",
                &format!("environments = \"{}\"", one_map.display()),
            )
            .replace("width = 512", &format!("width = {size}"))
            .replace("height = 512", &format!("height = {size}"));
        let recipe_path = dir.path().join("recipe.toml");
        std::fs::write(&recipe_path, this_recipe).unwrap();
        let out = dir.path().join("out");
        run_ok(&[
            "generate",
            "--recipe",
            &path_str(&recipe_path),
            "--out",
            &path_str(&out),
            "--split",
            "train",
            "--count",
            &EXPOSURE_SAMPLES.to_string(),
            "--quiet",
        ]);

        let manifest: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("dataset.json")).unwrap())
                .unwrap();
        let environment = &manifest["assets"][0];
        assert_eq!(environment["id"], format!("file/{name}"), "{manifest}");
        let calibration = environment["exposure_calibration"].as_f64().unwrap();
        let samples = records(&out, "train");
        assert_eq!(samples.len(), EXPOSURE_SAMPLES);
        let mut luminance = Vec::new();
        for record in &samples {
            let variation = record["appearance"]["exposure"].as_f64().unwrap() / calibration;
            assert!(
                (EXPOSURE_RANGE[0] * (1.0 - 1e-12)..=EXPOSURE_RANGE[1] * (1.0 + 1e-12))
                    .contains(&variation),
                "{name}: exposure {} around the calibration {calibration}",
                record["appearance"]["exposure"]
            );
            luminance.push(body_median_luminance(&out, record));
        }
        medians.insert(name, (median(luminance), calibration));
    }

    let report = format!("{medians:.3?}");
    for (name, (luminance, _)) in &medians {
        assert!(
            (BODY_LUMINANCE_BAND[0]..=BODY_LUMINANCE_BAND[1]).contains(luminance),
            "{name}: median body luminance {luminance:.3} outside {BODY_LUMINANCE_BAND:?}; all (median, calibration): {report}"
        );
    }
    let body = medians.values().map(|m| m.0);
    let (darkest, brightest) = (
        body.clone().fold(f64::INFINITY, f64::min),
        body.fold(0.0, f64::max),
    );
    assert!(
        brightest <= MAX_MAP_SPREAD * darkest,
        "brightest {brightest:.3} over darkest {darkest:.3} is above {MAX_MAP_SPREAD}: {report}"
    );
}
