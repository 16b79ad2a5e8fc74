//! Resolving what a command reads: the recipe with its overrides and the body model.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use pdhuman_body::BodyModel;
use pdhuman_format::manifest::BodyInfo;
use pdhuman_recipe::{BodySource, Recipe};
use pdhuman_render::EnvironmentLibrary;

use crate::CacheArgs;

/// A loaded body model and how `dataset.json` names it.
pub struct LoadedBody {
    pub model: BodyModel,
    pub info: BodyInfo,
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
    let info = BodyInfo {
        kind: kind.to_string(),
        file_name: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        sha256: model.sha256().unwrap_or_default().to_string(),
    };
    Ok(LoadedBody { model, info })
}
