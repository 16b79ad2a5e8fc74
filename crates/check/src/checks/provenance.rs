//! Check 0, provenance: the files a dataset's labels depend on are the files `dataset.json`
//! names. The body model (its sha256, vertex count and landmark flags: whether it provides
//! SMPL's 21 landmarks, the 9 extra joints and the 17 H36M joints), the keypoint regressor files
//! beside a SMPL body, and, where they are found on this machine, the environment maps and the
//! motion files of the recipe's `[pose]`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use pdhuman_body::{BodyKeypoints, BodyModel};

use crate::dataset::{AssetRef, Manifest};
use crate::files::sha256_hex;
use crate::report::{CheckResult, Probe, Stat};

/// `dataset.json` asset kinds whose files this check finds.
pub const KEYPOINT_REGRESSOR: &str = "keypoint_regressor";
pub const ENVIRONMENT: &str = "environment";
pub const MOTION_FILE: &str = "motion_file";

/// Where the input files `dataset.json` names lie on this machine.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct InputDirs {
    /// The directory of the recipe the dataset was made from: the recipe's relative paths (an
    /// environment folder, motion files) resolve against it. Without it only absolute paths are
    /// found.
    pub recipe_dir: Option<PathBuf>,
    /// Installed asset sets by name, each its folder: an environment id `NAME/FILE` is
    /// `FILE` in the folder of set `NAME`.
    pub asset_sets: BTreeMap<String, PathBuf>,
}

/// What this machine holds of the body, for comparison with `dataset.json`.
pub struct BodyFile<'a> {
    pub path: &'a Path,
    pub bytes: &'a [u8],
    pub model: &'a BodyModel,
    pub keypoints: &'a BodyKeypoints,
}

pub fn check_provenance(
    result: &mut CheckResult,
    manifest: &Manifest,
    body: &BodyFile,
    dirs: &InputDirs,
) {
    let recorded = &manifest.body;
    let mut p = Probe::new(body.path.display().to_string());
    p.equal(
        "body model sha256 vs dataset.json body.sha256",
        None,
        sha256_hex(body.bytes),
        recorded.sha256.clone(),
    );
    p.equal(
        "body model vertices vs dataset.json body.vertices",
        None,
        body.model.num_vertices() as u64,
        recorded.vertices,
    );
    let flags = [
        (
            "landmarks",
            body.keypoints.landmarks.is_some(),
            recorded.landmarks,
        ),
        (
            "extra_joints",
            body.keypoints.extra.is_some(),
            recorded.extra_joints,
        ),
        (
            "h36m_joints",
            body.keypoints.h36m.is_some(),
            recorded.h36m_joints,
        ),
    ];
    for (flag, provided, recorded) in flags {
        p.equal(
            &format!("body model provides {flag} vs dataset.json body.{flag}"),
            None,
            provided,
            recorded,
        );
    }
    result.add(p);
    check_regressors(result, manifest, body);

    let mut not_found = 0;
    for asset in &manifest.assets {
        let path = match locate(asset, manifest, dirs) {
            Located::NotCompared => continue,
            Located::Unresolved(why) => {
                not_found += 1;
                result
                    .notes
                    .push(format!("{} {}: not compared, {why}", asset.kind, asset.id));
                continue;
            }
            Located::At(path) => path,
        };
        let bytes = match std::fs::read(&path) {
            Ok(bytes) => bytes,
            Err(e) => {
                not_found += 1;
                result.notes.push(format!(
                    "{} {}: not compared, {}: {e}",
                    asset.kind,
                    asset.id,
                    path.display()
                ));
                continue;
            }
        };
        let mut p = Probe::new(path.display().to_string());
        p.equal(
            &format!("{} {} sha256 vs dataset.json assets", asset.kind, asset.id),
            None,
            sha256_hex(&bytes),
            asset.sha256.clone(),
        );
        result.add(p);
    }
    if not_found > 0 {
        result
            .stats
            .push(Stat::count("input files not found", not_found));
    }
}

/// The regressor files the body reads (beside a SMPL model) and those `dataset.json` lists must
/// be the same files with the same bytes.
fn check_regressors(result: &mut CheckResult, manifest: &Manifest, body: &BodyFile) {
    let listed: BTreeMap<&str, &AssetRef> = manifest
        .assets
        .iter()
        .filter(|a| a.kind == KEYPOINT_REGRESSOR)
        .map(|a| (a.id.as_str(), a))
        .collect();
    let read: Vec<String> = body
        .keypoints
        .regressor_files
        .iter()
        .map(|f| f.file_name())
        .collect();
    let names: BTreeSet<&str> = listed
        .keys()
        .copied()
        .chain(read.iter().map(String::as_str))
        .collect();
    let dir = body.path.parent().unwrap_or_else(|| Path::new(""));
    for name in names {
        let path = dir.join(name);
        let mut p = Probe::new(path.display().to_string());
        let what = format!("{KEYPOINT_REGRESSOR} {name}");
        match (listed.get(name), read.iter().any(|r| r == name)) {
            (Some(asset), true) => match std::fs::read(&path) {
                Ok(bytes) => {
                    p.equal(
                        &format!("{what} sha256 vs dataset.json assets"),
                        None,
                        sha256_hex(&bytes),
                        asset.sha256.clone(),
                    );
                }
                Err(e) => p.require(&what, None, false, || {
                    (e.to_string(), "the file beside the body model".into())
                }),
            },
            (None, _) => p.require(&what, None, false, || {
                (
                    "not in dataset.json assets".into(),
                    "listed with its sha256 (the body's keypoints are regressed with it)".into(),
                )
            }),
            (Some(_), false) => p.require(&what, None, false, || {
                (
                    "listed in dataset.json assets".into(),
                    format!("a file the body model {} reads", body.path.display()),
                )
            }),
        }
        result.add(p);
    }
}

enum Located {
    /// Not a file (a procedural map), or an asset this check does not look for.
    NotCompared,
    /// A file that cannot be looked for here, and why.
    Unresolved(String),
    At(PathBuf),
}

/// Where an environment map or motion file of `dataset.json` lies here: an id `NAME/FILE` of an
/// installed set in the set's folder, `file/FILE` in the recipe's environment folder, a motion
/// file at its path as the recipe wrote it.
fn locate(asset: &AssetRef, manifest: &Manifest, dirs: &InputDirs) -> Located {
    let resolve = |written: &str| -> Result<PathBuf, String> {
        let path = Path::new(written);
        if path.is_absolute() {
            return Ok(path.to_path_buf());
        }
        dirs.recipe_dir
            .as_ref()
            .map(|dir| dir.join(path))
            .ok_or_else(|| {
                format!("the recipe's path {written:?} is relative; pass --recipe FILE to find it")
            })
    };
    let found = match asset.kind.as_str() {
        ENVIRONMENT => match asset.id.split_once('/') {
            Some(("procedural", _)) => return Located::NotCompared,
            Some(("file", name)) => resolve(&manifest.environments).map(|dir| dir.join(name)),
            Some((set, name)) => dirs
                .asset_sets
                .get(set)
                .map(|dir| dir.join(name))
                .ok_or_else(|| format!("no installed asset set {set:?} is known")),
            None => Err("the id names no folder".into()),
        },
        MOTION_FILE => resolve(&asset.id),
        _ => return Located::NotCompared,
    };
    match found {
        Ok(path) => Located::At(path),
        Err(why) => Located::Unresolved(why),
    }
}
