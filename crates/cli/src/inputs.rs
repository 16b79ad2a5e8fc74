//! Resolving what a command reads: the recipe with its overrides and the body model.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use pdhuman_body::{BodyKeypoints, BodyModel, SMPL_VERTEX_COUNT};
use pdhuman_format::manifest::BodyInfo;
use pdhuman_recipe::{BodySource, Recipe};
use pdhuman_render::EnvironmentLibrary;

use crate::CacheArgs;

/// A loaded body model, its keypoints beyond the 24 joints and how `dataset.json` names it.
pub struct LoadedBody {
    pub model: BodyModel,
    pub keypoints: BodyKeypoints,
    pub info: BodyInfo,
}

/// The warning for a body whose meshes Zolly's SMPL cannot rebuild from the recorded parameters, or
/// `None` for SMPL's topology.
pub fn non_smpl_body_warning(file_name: &str, vertices: usize) -> Option<String> {
    (vertices != SMPL_VERTEX_COUNT).then(|| {
        format!(
            "warning: the body model {} has {} vertices, not SMPL's {SMPL_VERTEX_COUNT}: its `smpl` \
             parameters are not SMPL parameters, and Zolly's SMPL_NEUTRAL will not reproduce these \
             meshes (every online IUV and distortion target would be misaligned). To train Zolly, \
             regenerate with your SMPL model: `pdhuman generate --body DIR/SMPL_NEUTRAL.npz ...` \
             with J_regressor_extra.npy and J_regressor_h36m.npy in DIR.",
            file_name, vertices
        )
    })
}

/// The open body's file in the cache, built from the anny wheel on first use (a few seconds;
/// the stages are reported on stderr).
pub fn open_body_file(cache: &CacheArgs) -> Result<PathBuf> {
    Ok(pdhuman_openbody::ensure_open_body(
        &cache.dir(),
        cache.wheel.as_deref(),
        &mut report_stage,
    )?)
}

/// The recipe's environments and photographs; prints on stderr (unless `quiet`) when
/// `environments = "default"` falls back to the procedural set.
pub fn load_environments(
    recipe: &Recipe,
    cache: &CacheArgs,
    quiet: bool,
) -> Result<EnvironmentLibrary> {
    let loaded = pdhuman_generator::scene::environments(recipe, &cache.dir())
        .context("loading the recipe's environment maps")?;
    if let (Some(note), false) = (&loaded.fallback_note, quiet) {
        eprintln!("{note}");
    }
    Ok(loaded.library)
}

/// The recipe's pose sources; prints on stderr (unless `quiet`) when a default clip source falls
/// back to the library.
pub fn load_poses(
    recipe: &Recipe,
    cache: &CacheArgs,
    quiet: bool,
) -> Result<pdhuman_generator::poses::RecipePoses> {
    let poses = pdhuman_generator::poses::recipe_poses(recipe, &cache.dir())
        .context("loading the recipe's pose sources")?;
    if let (Some(note), false) = (&poses.fallback_note, quiet) {
        eprintln!("{note}");
    }
    Ok(poses)
}

/// Prints one progress line per stage of a long set-up step.
pub fn report_stage(stage: &str) {
    eprintln!("{stage}");
}

/// Loads `--body FILE` if given, else the recipe's body (the open body or a file).
pub fn load_body(
    recipe: &Recipe,
    body_override: Option<&Path>,
    cache: &CacheArgs,
) -> Result<LoadedBody> {
    let (path, kind) = match (body_override, &recipe.body.model) {
        (Some(path), _) => (path.to_path_buf(), "file"),
        (None, BodySource::File(path)) => (path.resolved.clone(), "file"),
        (None, BodySource::Open) => (open_body_file(cache)?, "open"),
    };
    let model = BodyModel::load(&path)
        .with_context(|| format!("loading the body model {}", path.display()))?;
    let keypoints = BodyKeypoints::load(&path, &model)
        .with_context(|| format!("loading the keypoints of the body model {}", path.display()))?;
    let info = BodyInfo {
        kind: kind.to_string(),
        file_name: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        sha256: model.sha256().unwrap_or_default().to_string(),
        vertices: model.num_vertices(),
        landmarks: keypoints.landmarks.is_some(),
        extra_joints: keypoints.extra.is_some(),
        h36m_joints: keypoints.h36m.is_some(),
    };
    Ok(LoadedBody {
        model,
        keypoints,
        info,
    })
}
