//! Drawing poses: the recipe's settings ([`PoseSampling`]), library poses with seeded perturbations
//! and a sampler that mixes library and motion-file sources by weight.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::amass::load_amass;
use crate::bvh::read_bvh;
use crate::collision::CollisionCheck;
use crate::error::PoseError;
use crate::joints::{NUM_BODY_JOINTS, SmplJoint};
use crate::library::{EulerPose, LibraryPose, MotionFrame, library};
use crate::limits::{BODY_LIMITS, body_joint};
use crate::retarget::{BvhSkeleton, retarget_bvh};

/// How poses are drawn. Every field has a default, so an empty table is a valid setting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseSampling {
    /// Standard deviation, in degrees, of the Gaussian noise added to each Euler angle of each body
    /// joint of a library pose (the result is then clamped to the joint limits).
    pub perturbation_std_deg: f64,
    /// Per-joint overrides of `perturbation_std_deg`, by SMPL joint name (not `pelvis`).
    pub joint_std_deg: BTreeMap<SmplJoint, f64>,
    /// Standard deviation, in degrees, of the noise on a library pose's global orientation.
    pub global_orient_std_deg: f64,
    /// Where poses come from, drawn with probability proportional to `weight`.
    pub sources: Vec<PoseSource>,
    /// Rejection of self-intersecting poses (applied by the caller, who has the posed joints).
    pub collision: CollisionCheck,
}

impl Default for PoseSampling {
    fn default() -> Self {
        Self {
            perturbation_std_deg: 8.0,
            joint_std_deg: BTreeMap::new(),
            global_orient_std_deg: 3.0,
            sources: vec![PoseSource::Library { weight: 1.0 }],
            collision: CollisionCheck::default(),
        }
    }
}

/// One pose source. In TOML: `[[pose.sources]]` with `kind = "library" | "amass" | "bvh"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PoseSource {
    /// The built-in library, perturbed.
    Library {
        #[serde(default = "unit_weight")]
        weight: f64,
    },
    /// AMASS-style `.npz` files; frames are used as they are (no perturbation, no clamping).
    Amass {
        #[serde(default = "unit_weight")]
        weight: f64,
        files: Vec<PathBuf>,
        /// Keep every `stride`-th frame.
        #[serde(default = "default_stride")]
        stride: usize,
    },
    /// BVH files retargeted onto SMPL; frames are used as they are.
    Bvh {
        #[serde(default = "unit_weight")]
        weight: f64,
        files: Vec<PathBuf>,
        #[serde(default = "default_stride")]
        stride: usize,
        #[serde(default)]
        skeleton: BvhSkeleton,
    },
}

fn unit_weight() -> f64 {
    1.0
}

/// Mocap runs at 30-120 fps; neighbouring frames are near duplicates.
fn default_stride() -> usize {
    10
}

impl PoseSource {
    fn weight(&self) -> f64 {
        match self {
            PoseSource::Library { weight }
            | PoseSource::Amass { weight, .. }
            | PoseSource::Bvh { weight, .. } => *weight,
        }
    }
}

/// A drawn pose, ready for the body model, and where it came from (the record's `pose_source`).
#[derive(Debug, Clone, PartialEq)]
pub struct SampledPose {
    pub global_orient: [f64; 3],
    pub body_pose: [[f64; 3]; NUM_BODY_JOINTS],
    /// `library:<name>#<k>`, `amass:<file name>#<frame>` or `bvh:<file name>#<frame>`.
    pub source: String,
}

impl PoseSampling {
    /// Checks every number and list; errors name the field.
    pub fn validate(&self) -> Result<(), PoseError> {
        let setting = |field: String, expected: &str, found: String| PoseError::Setting {
            field,
            expected: expected.to_string(),
            found,
        };
        let non_negative = |field: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(setting(
                    field.to_string(),
                    "a finite number >= 0",
                    v.to_string(),
                ))
            }
        };
        non_negative("perturbation_std_deg", self.perturbation_std_deg)?;
        non_negative("global_orient_std_deg", self.global_orient_std_deg)?;
        non_negative("collision.tolerance_m", self.collision.tolerance_m)?;
        for (joint, std) in &self.joint_std_deg {
            if *joint == SmplJoint::Pelvis {
                return Err(setting(
                    "joint_std_deg.pelvis".into(),
                    "a body joint (the pelvis is the global orientation: use global_orient_std_deg)",
                    "pelvis".into(),
                ));
            }
            non_negative(&format!("joint_std_deg.{}", joint.name()), *std)?;
        }
        if self.sources.is_empty() {
            return Err(setting(
                "sources".into(),
                "at least one pose source",
                "none".into(),
            ));
        }
        for (i, source) in self.sources.iter().enumerate() {
            non_negative(&format!("sources[{i}].weight"), source.weight())?;
            if let PoseSource::Amass { files, stride, .. } | PoseSource::Bvh { files, stride, .. } =
                source
            {
                if files.is_empty() {
                    return Err(setting(
                        format!("sources[{i}].files"),
                        "at least one file",
                        "[]".into(),
                    ));
                }
                if *stride == 0 {
                    return Err(setting(
                        format!("sources[{i}].stride"),
                        "at least 1",
                        "0".into(),
                    ));
                }
            }
        }
        let total: f64 = self.sources.iter().map(PoseSource::weight).sum();
        if total <= 0.0 {
            return Err(setting(
                "sources[].weight".into(),
                "a positive sum",
                total.to_string(),
            ));
        }
        Ok(())
    }

    fn joint_std(&self, joint: SmplJoint) -> f64 {
        self.joint_std_deg
            .get(&joint)
            .copied()
            .unwrap_or(self.perturbation_std_deg)
    }
}

/// Draws a library pose uniformly, then a perturbation index `k`, and returns
/// [`perturbed_library_pose`]. `sampling` should have passed [`PoseSampling::validate`].
pub fn sample_library_pose<R: Rng + ?Sized>(rng: &mut R, sampling: &PoseSampling) -> SampledPose {
    let poses = library();
    let pose = &poses[rng.random_range(0..poses.len())];
    let k: u32 = rng.random();
    perturbed_library_pose(pose, k, sampling)
}

/// Library pose `pose` with perturbation `k`: the noise comes from a ChaCha8 stream seeded by `k`
/// alone, so `library:<name>#<k>` plus the sampling settings reproduce the pose exactly.
pub fn perturbed_library_pose(pose: &LibraryPose, k: u32, sampling: &PoseSampling) -> SampledPose {
    let euler = perturbed_euler(pose, k, sampling);
    let smpl = euler.to_smpl();
    SampledPose {
        global_orient: smpl.global_orient,
        body_pose: smpl.body_pose,
        source: format!("library:{}#{k}", pose.name),
    }
}

/// The perturbed anatomical Euler angles behind [`perturbed_library_pose`]. The stream always yields
/// 3 normals for the global orientation then 3 per body joint in order, whatever the deviations.
pub(crate) fn perturbed_euler(pose: &LibraryPose, k: u32, sampling: &PoseSampling) -> EulerPose {
    let mut noise = ChaCha8Rng::seed_from_u64(u64::from(k));
    let mut normal = move || -> f64 { noise.sample(StandardNormal) };
    let mut euler = pose.euler();
    for angle in &mut euler.global_deg {
        *angle += sampling.global_orient_std_deg * normal();
    }
    for (slot, angles) in euler.body_deg.iter_mut().enumerate() {
        let std = sampling.joint_std(body_joint(slot));
        let noisy = angles.map(|a| a + std * normal());
        *angles = BODY_LIMITS[slot].clamp(noisy);
    }
    euler
}

/// A loaded pose source.
#[derive(Debug)]
enum Loaded {
    Library,
    /// Frames of all files of one source; `prefix` is `amass` or `bvh`.
    Motion {
        prefix: &'static str,
        frames: Vec<(String, MotionFrame)>,
    },
}

/// Draws poses from all configured sources. Loading reads every motion file once.
#[derive(Debug)]
pub struct PoseSampler {
    sampling: PoseSampling,
    sources: Vec<(f64, Loaded)>,
}

impl PoseSampler {
    /// Validates `sampling` and loads its motion files; relative paths are resolved against
    /// `base_dir` (the recipe's directory).
    pub fn load(sampling: &PoseSampling, base_dir: &Path) -> Result<Self, PoseError> {
        sampling.validate()?;
        let mut sources = Vec::with_capacity(sampling.sources.len());
        for source in &sampling.sources {
            let loaded = match source {
                PoseSource::Library { .. } => Loaded::Library,
                PoseSource::Amass { files, stride, .. } => {
                    let mut frames = Vec::new();
                    for file in files {
                        let motion = load_amass(base_dir.join(file), *stride)?;
                        let name = file_name(file);
                        frames.extend(motion.frames.into_iter().map(|f| (name.clone(), f)));
                    }
                    Loaded::Motion {
                        prefix: "amass",
                        frames,
                    }
                }
                PoseSource::Bvh {
                    files,
                    stride,
                    skeleton,
                    ..
                } => {
                    let mut frames = Vec::new();
                    for file in files {
                        let bvh = read_bvh(base_dir.join(file))?;
                        let motion = retarget_bvh(&bvh, *skeleton, *stride)?;
                        let name = file_name(file);
                        frames.extend(motion.frames.into_iter().map(|f| (name.clone(), f)));
                    }
                    Loaded::Motion {
                        prefix: "bvh",
                        frames,
                    }
                }
            };
            sources.push((source.weight(), loaded));
        }
        Ok(Self {
            sampling: sampling.clone(),
            sources,
        })
    }

    pub fn sampling(&self) -> &PoseSampling {
        &self.sampling
    }

    /// Picks a source by weight (in the recipe's order), then a library pose or a motion frame
    /// uniformly.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> SampledPose {
        let total: f64 = self.sources.iter().map(|(w, _)| w).sum();
        let mut pick = rng.random::<f64>() * total;
        let chosen = self
            .sources
            .iter()
            .find(|(w, _)| {
                let hit = *w > 0.0 && pick < *w;
                pick -= w;
                hit
            })
            .or_else(|| self.sources.iter().rev().find(|(w, _)| *w > 0.0))
            .map(|(_, s)| s);
        match chosen {
            Some(Loaded::Motion { prefix, frames }) if !frames.is_empty() => {
                let (name, frame) = &frames[rng.random_range(0..frames.len())];
                SampledPose {
                    global_orient: frame.pose.global_orient,
                    body_pose: frame.pose.body_pose,
                    source: format!("{prefix}:{name}#{}", frame.frame),
                }
            }
            // Loaders never return a motion source without frames; the guard keeps this panic-free.
            _ => sample_library_pose(rng, &self.sampling),
        }
    }
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}
