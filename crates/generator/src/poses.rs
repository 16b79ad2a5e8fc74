//! The recipe's pose sources, loaded: `files = "default"` DeepMimic sources read pybullet's clips
//! from the cache when `pdhuman assets fetch` has installed them (every file sha256-checked), and
//! are left out with a note for the user when not, as `environments = "default"` falls back to
//! the procedural scenes.

use std::path::{Path, PathBuf};

use pdhuman_assets::AssetError;
use pdhuman_body::NUM_BODY_JOINTS;
use pdhuman_pose::{PoseError, PoseSampler};
use pdhuman_recipe::Recipe;
use rand_chacha::ChaCha8Rng;

use crate::sample::{DrawnPose, MotionAsset, PoseProvider};

/// A pose sampler with the installed motion files it read.
pub struct RecipePoses {
    pub sampler: PoseSampler,
    pub assets: Vec<MotionAsset>,
    /// For the user when a default clip source was left out (the clips are not installed).
    pub fallback_note: Option<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum PosesError {
    #[error(transparent)]
    Pose(#[from] PoseError),
    #[error(transparent)]
    Asset(#[from] AssetError),
}

/// The installed default DeepMimic clips in `cache_dir` (each file checked), or `None` when the
/// set is not installed.
pub fn default_clips(cache_dir: &Path) -> Result<Option<Vec<PathBuf>>, AssetError> {
    let set = pdhuman_assets::deepmimic_pybullet();
    Ok(pdhuman_assets::installed(&set, cache_dir)?
        .map(|dir| set.files.iter().map(|f| dir.join(&f.name)).collect()))
}

/// `count` poses drawn from one ChaCha8 stream seeded by `seed` (for measurements over a pose
/// set; samples draw theirs from their own streams).
pub fn draw_poses(poses: &dyn PoseProvider, count: usize, seed: u64) -> Vec<DrawnPose> {
    let mut rng = crate::seed::sample_rng(seed);
    (0..count).map(|_| poses.draw(&mut rng)).collect()
}

/// Loads the recipe's pose sources; the default clips come from `cache_dir`.
pub fn recipe_poses(recipe: &Recipe, cache_dir: &Path) -> Result<RecipePoses, PosesError> {
    let set = pdhuman_assets::deepmimic_pybullet();
    let clips = default_clips(cache_dir)?;
    let installed = clips.is_some();
    let sampler = PoseSampler::load_with_clips(&recipe.pose, &recipe.base_dir, clips.as_deref())?;
    let uses_default = recipe.pose.sources.iter().any(|s| {
        matches!(
            s,
            pdhuman_pose::PoseSource::Deepmimic {
                files: pdhuman_pose::ClipFiles::Default,
                ..
            }
        )
    });
    let assets = match (installed, uses_default) {
        (true, true) => set
            .files
            .iter()
            .map(|f| MotionAsset {
                id: format!(
                    "{}:{}",
                    set.name,
                    f.name.strip_suffix(".txt").unwrap_or(&f.name)
                ),
                sha256: f.sha256.clone(),
                license: set.license.clone(),
            })
            .collect(),
        _ => Vec::new(),
    };
    let fallback_note = sampler.fell_back().then(|| {
        format!(
            "note: the recipe's pose source kind = \"deepmimic\", files = \"default\" is left out: \
             pybullet's DeepMimic clips are not installed in {}, so poses come from the library \
             alone; run `pdhuman assets fetch` for captured motion",
            set.install_dir(cache_dir).display()
        )
    });
    Ok(RecipePoses {
        sampler,
        assets,
        fallback_note,
    })
}

impl PoseProvider for RecipePoses {
    fn draw(&self, rng: &mut ChaCha8Rng) -> DrawnPose {
        self.sampler.draw(rng)
    }

    fn intersects_itself(&self, joints: &[[f64; 3]; NUM_BODY_JOINTS], height_m: f64) -> bool {
        PoseProvider::intersects_itself(&self.sampler, joints, height_m)
    }

    fn motion_assets(&self) -> &[MotionAsset] {
        &self.assets
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Without the clips in the cache, the default recipe's poses come from the library, with a
    /// note naming the folder and the command; no motion asset is recorded. A damaged install
    /// is an error, not a silent fallback.
    #[test]
    fn the_default_mix_falls_back_to_the_library_without_the_clips() {
        let cache = tempfile::tempdir().unwrap();
        let recipe = Recipe::from_str("name = \"default\"", Path::new("default.toml")).unwrap();
        let poses = recipe_poses(&recipe, cache.path()).unwrap();
        let note = poses.fallback_note.clone().unwrap();
        assert!(
            note.contains("pdhuman assets fetch") && note.contains("motions/deepmimic-pybullet"),
            "{note}"
        );
        assert!(poses.motion_assets().is_empty());
        let drawn = draw_poses(&poses, 200, 3);
        assert!(drawn.iter().all(|p| p.source.starts_with("library:")));
        assert_eq!(drawn, draw_poses(&poses, 200, 3));

        let dir = cache.path().join("motions/deepmimic-pybullet");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("humanoid3d_walk.txt"), "{}").unwrap();
        assert!(matches!(
            recipe_poses(&recipe, cache.path()),
            Err(PosesError::Asset(_))
        ));
    }
}
