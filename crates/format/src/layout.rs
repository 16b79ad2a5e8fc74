//! Where everything lives inside a dataset directory (contract section 1).

use std::path::{Path, PathBuf};

use crate::split::Split;

/// The five per-sample images, each in its own folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageKind {
    Rgb,
    Iuv,
    Depth,
    Distortion,
    /// The person mask: body, garments, hair and shoes.
    Mask,
}

impl ImageKind {
    pub const ALL: [ImageKind; 5] = [
        ImageKind::Rgb,
        ImageKind::Iuv,
        ImageKind::Depth,
        ImageKind::Distortion,
        ImageKind::Mask,
    ];

    pub fn folder(self) -> &'static str {
        match self {
            ImageKind::Rgb => "rgb",
            ImageKind::Iuv => "iuv",
            ImageKind::Depth => "depth",
            ImageKind::Distortion => "distortion",
            ImageKind::Mask => "mask",
        }
    }
}

/// Relative path of a sample's image, with `/` separators (as records store it).
pub fn image_path(split: Split, kind: ImageKind, id: &str, extension: &str) -> String {
    format!("images/{split}/{}/{id}.{extension}", kind.folder())
}

pub const DATASET_JSON: &str = "dataset.json";
pub const LOCK_FILE: &str = ".pdhuman.lock";

pub fn samples_path(root: &Path, split: Split) -> PathBuf {
    root.join("samples").join(format!("{split}.jsonl"))
}

pub fn protocols_json_path(root: &Path) -> PathBuf {
    root.join("protocols").join("protocols.json")
}

pub fn protocol_list_path(root: &Path, split: Split, k: usize) -> PathBuf {
    root.join("protocols").join(format!("{split}_p{k}.txt"))
}

pub fn humandata_path(root: &Path, split: Split, protocol: Option<usize>) -> PathBuf {
    let name = match protocol {
        None => format!("pdhuman_{split}.npz"),
        Some(k) => format!("pdhuman_{split}_p{k}.npz"),
    };
    root.join("humandata").join(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_has_its_own_folder_as_the_contract_names_it() {
        let folders = ImageKind::ALL.map(ImageKind::folder);
        assert_eq!(folders, ["rgb", "iuv", "depth", "distortion", "mask"]);
        assert_eq!(
            image_path(Split::Test, ImageKind::Mask, "00000007", "png"),
            "images/test/mask/00000007.png"
        );
    }
}
