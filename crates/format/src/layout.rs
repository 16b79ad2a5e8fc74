//! Where everything lives inside a dataset directory (contract section 1).

use std::path::{Path, PathBuf};

use crate::split::Split;

/// The four per-sample images: folder name and file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageKind {
    Rgb,
    Iuv,
    Depth,
    Distortion,
}

impl ImageKind {
    pub const ALL: [ImageKind; 4] = [
        ImageKind::Rgb,
        ImageKind::Iuv,
        ImageKind::Depth,
        ImageKind::Distortion,
    ];

    pub fn folder(self) -> &'static str {
        match self {
            ImageKind::Rgb => "rgb",
            ImageKind::Iuv => "iuv",
            ImageKind::Depth => "depth",
            ImageKind::Distortion => "distortion",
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
