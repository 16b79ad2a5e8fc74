//! The two splits of a dataset, by name everywhere a file or record names them.

use std::cmp::Ordering;
use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A split of the dataset. Serializes as its name (`"train"`, `"test"`), as records, manifests
/// and file names have always spelled it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Test,
}

impl Split {
    /// Both splits, in the order they are generated.
    pub const ALL: [Split; 2] = [Split::Train, Split::Test];

    /// The name in file names, records and the manifest.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
        }
    }
}

/// Splits order by name, so a map keyed by split (the manifest's `splits`, `protocols.json`)
/// lists them as it did when it was keyed by the name: `test` before `train`.
impl Ord for Split {
    fn cmp(&self, other: &Self) -> Ordering {
        self.name().cmp(other.name())
    }
}

impl PartialOrd for Split {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A split name that is neither `train` nor `test`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown split {name:?}: expected \"train\" or \"test\"")]
pub struct UnknownSplit {
    pub name: String,
}

impl FromStr for Split {
    type Err = UnknownSplit;

    fn from_str(name: &str) -> Result<Self, UnknownSplit> {
        Split::ALL
            .into_iter()
            .find(|split| split.name() == name)
            .ok_or_else(|| UnknownSplit {
                name: name.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn names_parse_back_and_anything_else_is_named_in_the_error() {
        for split in Split::ALL {
            assert_eq!(split.name().parse::<Split>(), Ok(split));
            assert_eq!(split.to_string(), split.name());
        }
        let err = "val".parse::<Split>().unwrap_err();
        assert_eq!(err.name, "val");
        assert!(err.to_string().contains("\"val\""), "{err}");
        assert!("Test".parse::<Split>().is_err());
    }

    #[test]
    fn serializes_as_its_name_and_maps_keep_name_order() {
        assert_eq!(serde_json::to_string(&Split::Train).unwrap(), "\"train\"");
        assert_eq!(
            serde_json::from_str::<Split>("\"test\"").unwrap(),
            Split::Test
        );
        assert!(serde_json::from_str::<Split>("\"val\"").is_err());
        let by_split: BTreeMap<Split, u8> = [(Split::Train, 1), (Split::Test, 2)].into();
        let by_name: BTreeMap<&str, u8> = [("train", 1), ("test", 2)].into();
        assert_eq!(
            serde_json::to_string(&by_split).unwrap(),
            serde_json::to_string(&by_name).unwrap()
        );
        assert_eq!(
            serde_json::from_str::<BTreeMap<Split, u8>>(r#"{"test":2,"train":1}"#).unwrap(),
            by_split
        );
    }
}
