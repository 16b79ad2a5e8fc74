//! The SMPL skeleton: joint names, the standard kinematic tree and the model's gender.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Number of joints of every SMPL-family body this crate handles (pelvis plus 23 body joints).
pub const NUM_BODY_JOINTS: usize = 24;

/// Length of SMPL's pose feature: `(R_j - I)` flattened for the 23 non-root joints.
pub const NUM_POSE_BASIS: usize = 9 * (NUM_BODY_JOINTS - 1);

/// SMPL joint names in SMPL's joint order (see docs/ARCHITECTURE.md).
pub const SMPL_JOINT_NAMES: [&str; NUM_BODY_JOINTS] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
];

/// Parent of each joint in SMPL's kinematic tree; the pelvis is the root.
///
/// Model files carry their own `kintree_table`; this is the tree every SMPL file has, for builders
/// that write SMPL-format models.
pub const SMPL_PARENTS: [Option<usize>; NUM_BODY_JOINTS] = [
    None,
    Some(0),
    Some(0),
    Some(0),
    Some(1),
    Some(2),
    Some(3),
    Some(4),
    Some(5),
    Some(6),
    Some(7),
    Some(8),
    Some(9),
    Some(9),
    Some(9),
    Some(12),
    Some(13),
    Some(14),
    Some(16),
    Some(17),
    Some(18),
    Some(19),
    Some(20),
    Some(21),
];

/// Which SMPL body a model file holds. Written lowercase, as the SMPL file names spell it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Gender {
    #[default]
    Neutral,
    Male,
    Female,
}

impl Gender {
    /// The lowercase name used in files and records.
    pub fn as_str(self) -> &'static str {
        match self {
            Gender::Neutral => "neutral",
            Gender::Male => "male",
            Gender::Female => "female",
        }
    }
}

impl fmt::Display for Gender {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The text that failed to parse as a [`Gender`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown gender `{0}`, expected `neutral`, `male` or `female`")]
pub struct UnknownGender(pub String);

impl FromStr for Gender {
    type Err = UnknownGender;

    /// Case-insensitive, because SMPL files and tools write both `male` and `MALE`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text.trim().to_ascii_lowercase().as_str() {
            "neutral" => Ok(Gender::Neutral),
            "male" => Ok(Gender::Male),
            "female" => Ok(Gender::Female),
            _ => Err(UnknownGender(text.to_owned())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smpl_parents_precede_children_and_match_the_architecture_table() {
        for (joint, parent) in SMPL_PARENTS.iter().enumerate().skip(1) {
            let parent = parent.expect("only the pelvis has no parent");
            assert!(parent < joint);
        }
        assert_eq!(SMPL_PARENTS[0], None);
        assert_eq!(SMPL_JOINT_NAMES[SMPL_PARENTS[18].unwrap()], "left_shoulder");
        assert_eq!(SMPL_JOINT_NAMES[SMPL_PARENTS[15].unwrap()], "neck");
    }

    #[test]
    fn gender_parses_case_insensitively_and_rejects_other_words() {
        assert_eq!("MALE".parse::<Gender>(), Ok(Gender::Male));
        assert_eq!(" female ".parse::<Gender>(), Ok(Gender::Female));
        assert_eq!(
            "other".parse::<Gender>(),
            Err(UnknownGender("other".to_owned()))
        );
        assert_eq!(Gender::Neutral.to_string(), "neutral");
    }

    #[test]
    fn gender_serialises_lowercase() {
        assert_eq!(
            serde_json::to_string(&Gender::Female).unwrap(),
            "\"female\""
        );
        assert_eq!(
            serde_json::from_str::<Gender>("\"male\"").unwrap(),
            Gender::Male
        );
        assert!(serde_json::from_str::<Gender>("\"Male\"").is_err());
    }
}
