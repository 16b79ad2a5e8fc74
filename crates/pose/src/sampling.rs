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
use crate::deepmimic::{read_deepmimic, retarget_deepmimic};
use crate::error::PoseError;
use crate::joints::{NUM_BODY_POSE_JOINTS, SmplJoint};
use crate::library::{EulerPose, LibraryPose, MotionFrame, SmplPose, library};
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
    /// Where poses come from, drawn with probability proportional to `weight`. An empty
    /// `[pose]` table keeps the default mix; a recipe that lists sources replaces it.
    pub sources: Vec<PoseSource>,
    /// Rejection of self-intersecting poses (applied by the caller, who has the posed joints).
    pub collision: CollisionCheck,
}

impl Default for PoseSampling {
    /// The library (weight 2.7) and pybullet's DeepMimic clips (weight 1, 27 %); docs/POSES.md,
    /// "The default mix".
    fn default() -> Self {
        Self {
            perturbation_std_deg: 8.0,
            joint_std_deg: BTreeMap::new(),
            global_orient_std_deg: 3.0,
            sources: vec![
                PoseSource::Library { weight: 2.7 },
                PoseSource::Deepmimic {
                    weight: 1.0,
                    files: ClipFiles::Default,
                    stride: unit_stride(),
                    augment: true,
                },
            ],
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
    /// DeepMimic clips (JSON, 44 numbers a frame) retargeted onto SMPL. `files = "default"` means
    /// the 15 clips pybullet ships, from the cache once `pdhuman assets fetch` has installed them;
    /// without them the source is left out and the sampler says so ([`PoseSampler::fell_back`]).
    Deepmimic {
        #[serde(default = "unit_weight")]
        weight: f64,
        files: ClipFiles,
        /// Keep every `stride`-th frame (default 1: the clips are short, 25 to 227 frames).
        #[serde(default = "unit_stride")]
        stride: usize,
        /// Mirror each drawn frame left to right with probability 1/2 and perturb it as library
        /// poses are (default true): 15 clips hold few distinct poses, and both sides of each motion
        /// are as human as the captured one ([`augmented_frame`]). `false` uses frames as they are.
        #[serde(default = "yes")]
        augment: bool,
    },
}

/// Where a DeepMimic source's clips are: the installed default set or the user's files.
#[derive(Debug, Clone, PartialEq)]
pub enum ClipFiles {
    Default,
    Paths(Vec<PathBuf>),
}

impl Serialize for ClipFiles {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            ClipFiles::Default => serializer.serialize_str("default"),
            ClipFiles::Paths(paths) => paths.serialize(serializer),
        }
    }
}

impl<'de> Deserialize<'de> for ClipFiles {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = ClipFiles;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"default\" or a list of DeepMimic clip files")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<ClipFiles, E> {
                if v == "default" {
                    Ok(ClipFiles::Default)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<ClipFiles, A::Error> {
                let mut paths = Vec::new();
                while let Some(path) = seq.next_element::<PathBuf>()? {
                    paths.push(path);
                }
                Ok(ClipFiles::Paths(paths))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

fn unit_weight() -> f64 {
    1.0
}

/// Mocap runs at 30-120 fps; neighbouring frames are near duplicates.
fn default_stride() -> usize {
    10
}

fn unit_stride() -> usize {
    1
}

fn yes() -> bool {
    true
}

impl PoseSource {
    fn weight(&self) -> f64 {
        match self {
            PoseSource::Library { weight }
            | PoseSource::Amass { weight, .. }
            | PoseSource::Bvh { weight, .. }
            | PoseSource::Deepmimic { weight, .. } => *weight,
        }
    }
}

/// A drawn pose, ready for the body model, and where it came from (the record's `pose_source`).
#[derive(Debug, Clone, PartialEq)]
pub struct SampledPose {
    pub global_orient: [f64; 3],
    pub body_pose: [[f64; 3]; NUM_BODY_POSE_JOINTS],
    /// `library:<name>#<k>`, `amass:<file name>#<frame>`, `bvh:<file name>#<frame>` or
    /// `deepmimic:<clip name>#<frame>` (the file name without `.txt`), augmented
    /// `deepmimic:<clip name>#<frame>~<k>` or, mirrored, `~m<k>`.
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
            let (files, stride) = match source {
                PoseSource::Library { .. } => continue,
                PoseSource::Amass { files, stride, .. } | PoseSource::Bvh { files, stride, .. } => {
                    (Some(files), *stride)
                }
                PoseSource::Deepmimic { files, stride, .. } => match files {
                    ClipFiles::Default => (None, *stride),
                    ClipFiles::Paths(files) => (Some(files), *stride),
                },
            };
            if files.is_some_and(|f| f.is_empty()) {
                return Err(setting(
                    format!("sources[{i}].files"),
                    "at least one file",
                    "[]".into(),
                ));
            }
            if stride == 0 {
                return Err(setting(
                    format!("sources[{i}].stride"),
                    "at least 1",
                    "0".into(),
                ));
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

    /// The motion files the sources name, as written (relative ones resolve against the
    /// recipe's directory), in source order, each once. The installed default DeepMimic clips of
    /// `files = "default"` are not named here.
    pub fn motion_files(&self) -> Vec<&Path> {
        let mut files: Vec<&Path> = Vec::new();
        for source in &self.sources {
            let named: &[PathBuf] = match source {
                PoseSource::Library { .. }
                | PoseSource::Deepmimic {
                    files: ClipFiles::Default,
                    ..
                } => &[],
                PoseSource::Amass { files, .. }
                | PoseSource::Bvh { files, .. }
                | PoseSource::Deepmimic {
                    files: ClipFiles::Paths(files),
                    ..
                } => files,
            };
            for file in named {
                if !files.contains(&file.as_path()) {
                    files.push(file);
                }
            }
        }
        files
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

/// The perturbed anatomical Euler angles behind [`perturbed_library_pose`].
pub(crate) fn perturbed_euler(pose: &LibraryPose, k: u32, sampling: &PoseSampling) -> EulerPose {
    perturb(pose.euler(), k, sampling)
}

/// `euler` with the seeded noise of perturbation `k`. The stream always yields 3 normals for the
/// global orientation then 3 per body joint in order, whatever the deviations. Each noisy angle is
/// clamped to its joint's limits, widened to hold the unperturbed angle: the noise never takes a
/// joint outside its range, nor further out than a captured pose already was. (Library poses lie
/// inside their limits, so for them this is the plain clamp.)
fn perturb(mut euler: EulerPose, k: u32, sampling: &PoseSampling) -> EulerPose {
    let mut noise = ChaCha8Rng::seed_from_u64(u64::from(k));
    let mut normal = move || -> f64 { noise.sample(StandardNormal) };
    for angle in &mut euler.global_deg {
        *angle += sampling.global_orient_std_deg * normal();
    }
    for (slot, angles) in euler.body_deg.iter_mut().enumerate() {
        let std = sampling.joint_std(body_joint(slot));
        let noisy = angles.map(|a| a + std * normal());
        *angles = BODY_LIMITS[slot].widened_to(*angles).clamp(noisy);
    }
    euler
}

/// A captured frame as drawn from an augmented source: mirrored when `mirror`, then perturbed
/// with perturbation `k` as library poses are.
pub fn augmented_frame(pose: &SmplPose, mirror: bool, k: u32, sampling: &PoseSampling) -> SmplPose {
    let euler = pose.to_euler();
    let euler = if mirror { euler.mirrored() } else { euler };
    perturb(euler, k, sampling).to_smpl()
}

/// A loaded pose source.
#[derive(Debug)]
enum Loaded {
    Library,
    /// Frames of all files of one source; `prefix` is `amass`, `bvh` or `deepmimic`.
    Motion {
        prefix: &'static str,
        frames: Vec<(String, MotionFrame)>,
        augment: bool,
    },
}

/// Draws poses from all configured sources. Loading reads every motion file once.
#[derive(Debug)]
pub struct PoseSampler {
    sampling: PoseSampling,
    sources: Vec<(f64, Loaded)>,
    fell_back: bool,
}

impl PoseSampler {
    /// Validates `sampling` and loads its motion files; relative paths are resolved against
    /// `base_dir` (the recipe's directory). Without the installed default clips: see
    /// [`PoseSampler::load_with_clips`].
    pub fn load(sampling: &PoseSampling, base_dir: &Path) -> Result<Self, PoseError> {
        Self::load_with_clips(sampling, base_dir, None)
    }

    /// [`PoseSampler::load`] with `default_clips`, the installed default DeepMimic clips
    /// (`files = "default"`), or `None` when they are not installed: such sources are then left
    /// out, and when no source with weight is left, the library takes their place.
    pub fn load_with_clips(
        sampling: &PoseSampling,
        base_dir: &Path,
        default_clips: Option<&[PathBuf]>,
    ) -> Result<Self, PoseError> {
        sampling.validate()?;
        let mut sources = Vec::with_capacity(sampling.sources.len());
        let mut fell_back = false;
        for source in &sampling.sources {
            let loaded = match source {
                PoseSource::Library { .. } => Loaded::Library,
                PoseSource::Deepmimic {
                    files,
                    stride,
                    augment,
                    ..
                } => {
                    let files: Vec<PathBuf> = match (files, default_clips) {
                        (ClipFiles::Paths(files), _) => {
                            files.iter().map(|f| base_dir.join(f)).collect()
                        }
                        (ClipFiles::Default, Some(installed)) => installed.to_vec(),
                        (ClipFiles::Default, None) => {
                            fell_back = true;
                            continue;
                        }
                    };
                    let mut frames = Vec::new();
                    for file in &files {
                        let clip = read_deepmimic(file)?;
                        let name = file
                            .file_stem()
                            .map_or_else(|| file_name(file), |s| s.to_string_lossy().into_owned());
                        let motion = retarget_deepmimic(&clip, *stride)?;
                        frames.extend(motion.into_iter().map(|f| (name.clone(), f)));
                    }
                    Loaded::Motion {
                        prefix: "deepmimic",
                        frames,
                        augment: *augment,
                    }
                }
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
                        augment: false,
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
                        augment: false,
                    }
                }
            };
            sources.push((source.weight(), loaded));
        }
        if !sources.iter().any(|(w, _)| *w > 0.0) {
            sources = vec![(1.0, Loaded::Library)];
        }
        Ok(Self {
            sampling: sampling.clone(),
            sources,
            fell_back,
        })
    }

    pub fn sampling(&self) -> &PoseSampling {
        &self.sampling
    }

    /// Whether a `files = "default"` DeepMimic source was left out because the clips are not
    /// installed (the caller tells the user).
    pub fn fell_back(&self) -> bool {
        self.fell_back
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
            Some(Loaded::Motion {
                prefix,
                frames,
                augment,
            }) if !frames.is_empty() => {
                let (name, frame) = &frames[rng.random_range(0..frames.len())];
                let source = format!("{prefix}:{name}#{}", frame.frame);
                if *augment {
                    let mirror: bool = rng.random();
                    let k: u32 = rng.random();
                    let pose = augmented_frame(&frame.pose, mirror, k, &self.sampling);
                    SampledPose {
                        global_orient: pose.global_orient,
                        body_pose: pose.body_pose,
                        source: format!("{source}~{}{k}", if mirror { "m" } else { "" }),
                    }
                } else {
                    SampledPose {
                        global_orient: frame.pose.global_orient,
                        body_pose: frame.pose.body_pose,
                        source,
                    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::limits::tests::rotation_within_limits;
    use crate::rotation::from_axis_angle;

    #[test]
    fn motion_files_are_the_named_files_once_each_in_source_order() {
        let sampling = PoseSampling {
            sources: vec![
                PoseSource::Library { weight: 1.0 },
                PoseSource::Bvh {
                    weight: 1.0,
                    files: vec!["b.bvh".into(), "a.bvh".into()],
                    stride: 1,
                    skeleton: BvhSkeleton::Auto,
                },
                PoseSource::Amass {
                    weight: 1.0,
                    files: vec!["walk.npz".into(), "b.bvh".into()],
                    stride: 1,
                },
                PoseSource::Deepmimic {
                    weight: 1.0,
                    files: ClipFiles::Default,
                    stride: 1,
                    augment: true,
                },
                PoseSource::Deepmimic {
                    weight: 1.0,
                    files: ClipFiles::Paths(vec!["clips/run.txt".into()]),
                    stride: 1,
                    augment: false,
                },
            ],
            ..PoseSampling::default()
        };
        let names: Vec<&Path> = ["b.bvh", "a.bvh", "walk.npz", "clips/run.txt"]
            .iter()
            .map(Path::new)
            .collect();
        assert_eq!(sampling.motion_files(), names);
        assert!(PoseSampling::default().motion_files().is_empty());
    }

    #[test]
    fn sampling_is_deterministic_for_a_seed_and_differs_across_seeds() {
        let sampling = PoseSampling::default();
        let draw = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..20)
                .map(|_| sample_library_pose(&mut rng, &sampling))
                .collect::<Vec<_>>()
        };
        assert_eq!(draw(7), draw(7));
        assert_ne!(draw(7), draw(8));
    }

    #[test]
    fn the_source_string_reproduces_the_pose() {
        let sampling = PoseSampling::default();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let drawn = sample_library_pose(&mut rng, &sampling);
        let (name, k) = drawn
            .source
            .strip_prefix("library:")
            .and_then(|s| s.split_once('#'))
            .unwrap();
        let pose = crate::library::library_pose(name).unwrap();
        assert_eq!(
            perturbed_library_pose(pose, k.parse().unwrap(), &sampling),
            drawn
        );
    }

    #[test]
    fn two_thousand_draws_use_every_pose_and_stay_inside_the_limits() {
        // A large deviation makes clamping happen often, so the limits are really exercised.
        let sampling = PoseSampling {
            perturbation_std_deg: 25.0,
            ..PoseSampling::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut used = std::collections::BTreeSet::new();
        for _ in 0..2000 {
            let pose = sample_library_pose(&mut rng, &sampling);
            let name = pose
                .source
                .strip_prefix("library:")
                .unwrap()
                .split('#')
                .next()
                .unwrap();
            used.insert(name.to_string());
            for (slot, rotation) in pose.body_pose.iter().enumerate() {
                let joint = body_joint(slot);
                assert!(
                    rotation_within_limits(joint, &from_axis_angle(*rotation), 1e-6),
                    "{}: {} = {rotation:?} outside its limits",
                    pose.source,
                    joint.name()
                );
            }
        }
        assert_eq!(used.len(), library().len());
    }

    #[test]
    fn perturbation_scale_follows_the_settings() {
        let pose = crate::library::library_pose("stand_relaxed").unwrap();
        let base = pose.euler();
        let spread = |sampling: &PoseSampling, slot: usize| {
            let deltas: Vec<f64> = (0..400u32)
                .map(|k| {
                    perturbed_euler(pose, k, sampling).body_deg[slot][1] - base.body_deg[slot][1]
                })
                .collect();
            (deltas.iter().map(|d| d * d).sum::<f64>() / deltas.len() as f64).sqrt()
        };
        let mut sampling = PoseSampling::default();
        sampling.joint_std_deg.insert(SmplJoint::Neck, 2.0);
        // Neck y has range +-60 around 0, so no clamping: the RMS is the std (8 by default, 2 here).
        let neck = SmplJoint::Neck.index() - 1;
        let spine = SmplJoint::Spine3.index() - 1;
        assert!(
            (spread(&sampling, neck) - 2.0).abs() < 0.3,
            "{}",
            spread(&sampling, neck)
        );
        assert!(
            (spread(&sampling, spine) - 8.0).abs() < 1.0,
            "{}",
            spread(&sampling, spine)
        );
        let zero = PoseSampling {
            perturbation_std_deg: 0.0,
            global_orient_std_deg: 0.0,
            ..PoseSampling::default()
        };
        assert_eq!(perturbed_euler(pose, 5, &zero), base);
    }

    #[test]
    fn settings_parse_from_toml_with_defaults_and_reject_bad_values() {
        let parsed: PoseSampling = toml::from_str(
            r#"
            perturbation_std_deg = 5.0
            joint_std_deg = { left_wrist = 15.0 }
            [[sources]]
            kind = "library"
            weight = 2.0
            [[sources]]
            kind = "bvh"
            files = ["walk.bvh"]
            skeleton = "cmu"
            "#,
        )
        .unwrap();
        assert_eq!(parsed.joint_std_deg[&SmplJoint::LeftWrist], 15.0);
        assert_eq!(parsed.global_orient_std_deg, 3.0);
        assert_eq!(
            parsed.sources[1],
            PoseSource::Bvh {
                weight: 1.0,
                files: vec!["walk.bvh".into()],
                stride: 10,
                skeleton: BvhSkeleton::Cmu
            }
        );
        parsed.validate().unwrap();
        let empty: PoseSampling = toml::from_str("").unwrap();
        assert_eq!(empty, PoseSampling::default());

        let unknown = toml::from_str::<PoseSampling>("joint_std_deg = { left_tail = 1.0 }");
        assert!(unknown.unwrap_err().to_string().contains("left_tail"));
        let bad = PoseSampling {
            sources: vec![PoseSource::Amass {
                weight: 1.0,
                files: vec!["a.npz".into()],
                stride: 0,
            }],
            ..PoseSampling::default()
        };
        let message = bad.validate().unwrap_err().to_string();
        assert!(
            message.contains("sources[0].stride") && message.contains("found 0"),
            "{message}"
        );
        let mut bad = PoseSampling::default();
        bad.joint_std_deg.insert(SmplJoint::Pelvis, 1.0);
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("global_orient_std_deg")
        );
    }
}

#[cfg(test)]
mod sampler_tests {
    use super::*;
    use crate::limits::tests::rotation_within_limits;
    use crate::retarget::tests::{cmu_skeleton, write_bvh};
    use crate::rotation::from_axis_angle;
    use crate::test_support::write_npz;

    #[test]
    fn sampler_mixes_sources_by_weight_and_names_each_frame() {
        let dir = tempfile::tempdir().unwrap();
        write_npz(
            &dir.path().join("jog.npz"),
            "d = dict(poses=np.zeros((30, 156)))",
        );
        let bvh = write_bvh(&cmu_skeleton(), &vec![vec![]; 4]);
        std::fs::write(dir.path().join("wave.bvh"), bvh).unwrap();
        let sampling: PoseSampling = toml::from_str(
            r#"
            [[sources]]
            kind = "library"
            weight = 2.0
            [[sources]]
            kind = "amass"
            files = ["jog.npz"]
            stride = 10
            [[sources]]
            kind = "bvh"
            files = ["wave.bvh"]
            stride = 1
            weight = 1.0
            [[sources]]
            kind = "library"
            weight = 0.0
            "#,
        )
        .unwrap();
        let sampler = PoseSampler::load(&sampling, dir.path()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let draws: Vec<SampledPose> = (0..4000).map(|_| sampler.sample(&mut rng)).collect();
        let count = |prefix: &str| {
            draws
                .iter()
                .filter(|d| d.source.starts_with(prefix))
                .count()
        };
        // Expected shares 1/2, 1/4, 1/4; binomial std at n = 4000 is under 32.
        assert!(
            (count("library:") as i64 - 2000).abs() < 130,
            "{}",
            count("library:")
        );
        assert!(
            (count("amass:jog.npz#") as i64 - 1000).abs() < 130,
            "{}",
            count("amass:")
        );
        assert!(
            (count("bvh:wave.bvh#") as i64 - 1000).abs() < 130,
            "{}",
            count("bvh:")
        );
        let amass_frames: std::collections::BTreeSet<_> = draws
            .iter()
            .filter_map(|d| d.source.strip_prefix("amass:jog.npz#"))
            .collect();
        assert_eq!(
            amass_frames.into_iter().collect::<Vec<_>>(),
            ["0", "10", "20"]
        );
        let mut again = ChaCha8Rng::seed_from_u64(5);
        assert_eq!(sampler.sample(&mut again), draws[0]);

        let missing = PoseSampling {
            sources: vec![PoseSource::Amass {
                weight: 1.0,
                files: vec!["absent.npz".into()],
                stride: 1,
            }],
            ..PoseSampling::default()
        };
        let message = PoseSampler::load(&missing, dir.path())
            .unwrap_err()
            .to_string();
        assert!(message.contains("absent.npz"), "{message}");
    }

    #[test]
    fn deepmimic_clips_are_named_by_stem_and_the_default_falls_back_without_them() {
        let dir = tempfile::tempdir().unwrap();
        let frame = crate::deepmimic::rest_frame(0.9);
        let row = format!("{:?}", frame.to_vec());
        let clip = format!("{{\"Loop\": \"wrap\", \"Frames\": [{row}, {row}, {row}]}}");
        std::fs::write(dir.path().join("humanoid3d_wave.txt"), &clip).unwrap();
        let with = |files: &str| -> PoseSampling {
            toml::from_str(&format!(
                "[[sources]]\nkind = \"library\"\n[[sources]]\nkind = \"deepmimic\"\nfiles = {files}\nweight = 3.0\n"
            ))
            .unwrap()
        };
        let draws = |sampler: &PoseSampler| -> Vec<String> {
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            (0..400).map(|_| sampler.sample(&mut rng).source).collect()
        };
        let listed = with("[\"humanoid3d_wave.txt\"]");
        let sampler = PoseSampler::load(&listed, dir.path()).unwrap();
        assert!(!sampler.fell_back());
        let sources = draws(&sampler);
        let clips = sources
            .iter()
            .filter(|s| s.starts_with("deepmimic:humanoid3d_wave#"))
            .count();
        // Weight 3 of 4: 300 expected, binomial std under 9.
        assert!((clips as i64 - 300).abs() < 45, "{clips}");
        let frames: std::collections::BTreeSet<_> = sources
            .iter()
            .filter_map(|s| s.strip_prefix("deepmimic:humanoid3d_wave#"))
            .map(|s| s.split('~').next().unwrap())
            .collect();
        assert_eq!(frames.into_iter().collect::<Vec<_>>(), ["0", "1", "2"]);

        let default = with("\"default\"");
        let installed = [dir.path().join("humanoid3d_wave.txt")];
        let sampler =
            PoseSampler::load_with_clips(&default, Path::new("/nonexistent"), Some(&installed))
                .unwrap();
        assert!(!sampler.fell_back());
        assert_eq!(draws(&sampler), sources);
        let sampler = PoseSampler::load(&default, dir.path()).unwrap();
        assert!(sampler.fell_back());
        assert!(draws(&sampler).iter().all(|s| s.starts_with("library:")));
        // A default clip source alone falls back to the library too.
        let mut alone = default.clone();
        alone.sources.remove(0);
        let sampler = PoseSampler::load(&alone, dir.path()).unwrap();
        assert!(sampler.fell_back() && draws(&sampler).iter().all(|s| s.starts_with("library:")));

        let message = toml::from_str::<PoseSampling>(
            "[[sources]]\nkind = \"deepmimic\"\nfiles = \"pybullet\"\n",
        )
        .unwrap_err()
        .to_string();
        assert!(message.contains("\"default\" or a list"), "{message}");
        assert_eq!(
            serde_json::to_value(&default.sources[1]).unwrap(),
            serde_json::json!({"kind": "deepmimic", "weight": 3.0, "files": "default", "stride": 1, "augment": true})
        );
    }

    /// A captured-looking pose: the library's `kick_front_right` with its right knee hyperextended
    /// 10 degrees (outside the knee's [0, 150]), as a retargeted capture may be.
    fn captured_pose() -> SmplPose {
        let mut euler = crate::library::library_pose("kick_front_right")
            .unwrap()
            .euler();
        euler.body_deg[SmplJoint::RightKnee.index() - 1][0] = -10.0;
        euler.to_smpl()
    }

    fn assert_pose_close(a: &SmplPose, b: &SmplPose, tol: f64) {
        let rotations = |p: &SmplPose| {
            std::iter::once(p.global_orient)
                .chain(p.body_pose)
                .map(from_axis_angle)
                .collect::<Vec<_>>()
        };
        for (i, (ra, rb)) in rotations(a).iter().zip(rotations(b)).enumerate() {
            let diff = (0..3)
                .flat_map(|r| (0..3).map(move |c| (ra[r][c] - rb[r][c]).abs()))
                .fold(0.0, f64::max);
            assert!(diff < tol, "joint {i}: rotations differ by {diff}");
        }
    }

    #[test]
    fn an_augmented_frame_without_noise_or_mirror_is_the_frame() {
        let pose = captured_pose();
        let still = PoseSampling {
            perturbation_std_deg: 0.0,
            global_orient_std_deg: 0.0,
            ..PoseSampling::default()
        };
        assert_pose_close(&augmented_frame(&pose, false, 17, &still), &pose, 1e-12);
        let twice = augmented_frame(&augmented_frame(&pose, true, 1, &still), true, 2, &still);
        assert_pose_close(&twice, &pose, 1e-12);
    }

    #[test]
    fn a_mirrored_frame_is_the_frame_reflected_through_the_sagittal_plane() {
        // Posed on the left/right symmetric nominal skeleton, the mirrored pose's joints are the
        // original's with x negated and left and right swapped.
        let pose = captured_pose();
        let still = PoseSampling {
            perturbation_std_deg: 0.0,
            global_orient_std_deg: 0.0,
            ..PoseSampling::default()
        };
        let mirrored = augmented_frame(&pose, true, 0, &still);
        let rest = &crate::joints::NOMINAL_REST_JOINTS;
        let original = crate::test_support::posed_joints(rest, &pose);
        let reflected = crate::test_support::posed_joints(rest, &mirrored);
        for joint in SmplJoint::ALL {
            let [x, y, z] = original[joint.index()];
            let m = reflected[joint.mirror().index()];
            let error = (m[0] + x).abs().max((m[1] - y).abs()).max((m[2] - z).abs());
            assert!(error < 1e-9, "{}: {error} m", joint.name());
        }
        // The kicking right leg is now the left one.
        let foot = |joints: &[[f64; 3]; 24], j: SmplJoint| joints[j.index()][2];
        assert!(foot(&original, SmplJoint::RightAnkle) > 0.3);
        assert!(foot(&reflected, SmplJoint::LeftAnkle) > 0.3);
    }

    #[test]
    fn augmentation_noise_stays_inside_the_limits_or_the_capture() {
        let pose = captured_pose();
        let loud = PoseSampling {
            perturbation_std_deg: 25.0,
            ..PoseSampling::default()
        };
        let knee = SmplJoint::RightKnee.index() - 1;
        let mut below_zero = 0;
        for k in 0..300 {
            let drawn = augmented_frame(&pose, false, k, &loud);
            for (slot, rotation) in drawn.body_pose.iter().enumerate() {
                let joint = body_joint(slot);
                let tolerance = if slot == knee { 10.0 + 1e-6 } else { 1e-6 };
                assert!(
                    rotation_within_limits(joint, &from_axis_angle(*rotation), tolerance),
                    "#{k}: {} = {rotation:?} outside its limits",
                    joint.name()
                );
            }
            let bend = crate::limits::anatomical_euler(
                SmplJoint::RightKnee,
                &from_axis_angle(drawn.body_pose[knee]),
            )[0];
            below_zero += usize::from(bend < 0.0);
        }
        // The noise spreads the hyperextended knee both ways, never past the captured -10.
        assert!(below_zero > 30, "{below_zero}");
    }

    #[test]
    fn augmented_clip_sources_reproduce_their_pose_and_mirror_half_the_draws() {
        let dir = tempfile::tempdir().unwrap();
        let frame = crate::deepmimic::rest_frame(0.9);
        let row = format!("{:?}", frame.to_vec());
        std::fs::write(
            dir.path().join("humanoid3d_still.txt"),
            format!("{{\"Loop\": \"none\", \"Frames\": [{row}, {row}]}}"),
        )
        .unwrap();
        let sampling: PoseSampling = toml::from_str(
            "[[sources]]\nkind = \"deepmimic\"\nfiles = [\"humanoid3d_still.txt\"]\n",
        )
        .unwrap();
        let sampler = PoseSampler::load(&sampling, dir.path()).unwrap();
        let clip = read_deepmimic(dir.path().join("humanoid3d_still.txt")).unwrap();
        let frames = retarget_deepmimic(&clip, 1).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut mirrored = 0;
        for _ in 0..400 {
            let drawn = sampler.sample(&mut rng);
            let (frame, augmentation) = drawn
                .source
                .strip_prefix("deepmimic:humanoid3d_still#")
                .and_then(|s| s.split_once('~'))
                .unwrap_or_else(|| panic!("{}", drawn.source));
            let (mirror, k) = match augmentation.strip_prefix('m') {
                Some(k) => (true, k),
                None => (false, augmentation),
            };
            mirrored += usize::from(mirror);
            let frame: usize = frame.parse().unwrap();
            let again = augmented_frame(&frames[frame].pose, mirror, k.parse().unwrap(), &sampling);
            assert_eq!(
                (again.global_orient, again.body_pose),
                (drawn.global_orient, drawn.body_pose)
            );
        }
        // 200 expected, binomial std 10.
        assert!((mirrored as i64 - 200).abs() < 50, "{mirrored}");

        let plain: PoseSampling = toml::from_str(
            "[[sources]]\nkind = \"deepmimic\"\nfiles = [\"humanoid3d_still.txt\"]\naugment = false\n",
        )
        .unwrap();
        let sampler = PoseSampler::load(&plain, dir.path()).unwrap();
        let drawn = sampler.sample(&mut rng);
        let frame: usize = drawn
            .source
            .strip_prefix("deepmimic:humanoid3d_still#")
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(drawn.body_pose, frames[frame].pose.body_pose);
    }
}
