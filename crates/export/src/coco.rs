//! `pdhuman export coco`: COCO-style person keypoint annotations, for tools that read COCO
//! (pycocotools, MMPose, Detectron2).
//!
//! COCO's 17 keypoints are face and limb landmarks; SMPL's 24 joints are skeleton joints. The
//! limbs map one to one (shoulders, elbows, wrists, hips, knees, ankles; SMPL's hip joints sit a
//! few centimetres inside COCO's annotated hip points, so expect a small offset there), while
//! nose, eyes and ears have no SMPL joint: they are written as (0, 0, 0), COCO's "not labelled".
//! Visibility: 2 where the record's `joints_visible` is true, 1 where the joint is inside the image
//! but hidden behind the body, 0 (with x = y = 0) outside the image. The segmentation is the person
//! mask (body, garments, hair, shoes: what COCO's annotators outline) as uncompressed RLE, and
//! `area` its pixel count; the box stays the body's `bbox_xywh`.

use serde::Serialize;

use pdhuman_format::Split;
use pdhuman_format::humandata::record_tau;
use pdhuman_format::record::SampleRecord;

use crate::ExportError;
use crate::source::Dataset;

/// COCO's person keypoint names, in COCO's order.
pub const COCO_KEYPOINTS: [&str; 17] = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
];

/// The SMPL joint (architecture order) behind each COCO keypoint; `None` where SMPL has none.
pub const SMPL_JOINT_OF_COCO: [Option<usize>; 17] = [
    None,
    None,
    None,
    None,
    None,
    Some(16),
    Some(17),
    Some(18),
    Some(19),
    Some(20),
    Some(21),
    Some(1),
    Some(2),
    Some(4),
    Some(5),
    Some(7),
    Some(8),
];

/// COCO's person skeleton: 1-based keypoint pairs.
pub const COCO_SKELETON: [[u32; 2]; 19] = [
    [16, 14],
    [14, 12],
    [17, 15],
    [15, 13],
    [12, 13],
    [6, 12],
    [7, 13],
    [6, 7],
    [6, 8],
    [7, 9],
    [8, 10],
    [9, 11],
    [2, 3],
    [1, 2],
    [1, 3],
    [2, 4],
    [3, 5],
    [4, 6],
    [5, 7],
];

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CocoFile {
    pub info: Info,
    pub images: Vec<Image>,
    pub annotations: Vec<Annotation>,
    pub categories: Vec<Category>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Info {
    pub description: String,
    pub version: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Image {
    pub id: u64,
    /// The RGB file, relative to the dataset root.
    pub file_name: String,
    pub width: u32,
    pub height: u32,
    /// pdhuman's split and sample id, to find the record again.
    pub split: Split,
    pub sample_id: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Annotation {
    pub id: u64,
    pub image_id: u64,
    pub category_id: u64,
    /// `[x, y, w, h]`, the record's tight box.
    pub bbox: [f64; 4],
    pub area: f64,
    pub iscrowd: u8,
    /// `None` for a records-only dataset (no mask to encode).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub segmentation: Option<Rle>,
    /// 17 x (x, y, v), flattened.
    pub keypoints: Vec<f64>,
    pub num_keypoints: usize,
    /// The sample's distortion figures, for filtering by protocol.
    pub tau: f64,
    pub fov_deg: f64,
    #[serde(rename = "T_z")]
    pub t_z: f64,
}

/// Uncompressed RLE as pycocotools reads it: alternating run lengths of 0 and 1 over the mask
/// in column-major order, starting with a (possibly empty) run of 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rle {
    pub counts: Vec<u64>,
    /// `[height, width]`.
    pub size: [u32; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Category {
    pub id: u64,
    pub name: String,
    pub supercategory: String,
    pub keypoints: Vec<String>,
    pub skeleton: Vec<[u32; 2]>,
}

/// Builds the COCO file for `splits` (all of the dataset's when empty); image and annotation ids
/// count from 1 in split order, then index order.
pub fn export_coco(dataset: &Dataset, splits: &[Split]) -> Result<CocoFile, ExportError> {
    let splits = if splits.is_empty() {
        dataset.splits()
    } else {
        splits.to_vec()
    };
    let (mut images, mut annotations) = (Vec::new(), Vec::new());
    for &split in &splits {
        for record in dataset.records(split)? {
            let id = images.len() as u64 + 1;
            let segmentation = match record.files {
                Some(_) => Some(mask_rle(
                    &dataset.load_person(&record, "the COCO segmentation")?.mask,
                    record.image_size,
                )),
                None => None,
            };
            let file_name = record
                .files
                .as_ref()
                .map(|f| f.rgb.path.clone())
                .unwrap_or_default();
            images.push(Image {
                id,
                file_name,
                width: record.image_size[0],
                height: record.image_size[1],
                split,
                sample_id: record.id.clone(),
            });
            annotations.push(annotation(id, &record, segmentation));
        }
    }
    Ok(CocoFile {
        info: Info {
            description: "PDHuman regenerated by pdhuman".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        },
        images,
        annotations,
        categories: vec![Category {
            id: 1,
            name: "person".into(),
            supercategory: "person".into(),
            keypoints: COCO_KEYPOINTS.iter().map(|s| s.to_string()).collect(),
            skeleton: COCO_SKELETON.to_vec(),
        }],
    })
}

fn annotation(id: u64, record: &SampleRecord, segmentation: Option<Rle>) -> Annotation {
    let keypoints = coco_keypoints(record);
    let num_keypoints = keypoints.chunks(3).filter(|k| k[2] > 0.0).count();
    let [_, _, w, h] = record.bbox_xywh;
    let area = match &segmentation {
        Some(rle) => rle.counts.iter().skip(1).step_by(2).sum::<u64>() as f64,
        None => w * h,
    };
    Annotation {
        id,
        image_id: id,
        category_id: 1,
        bbox: record.bbox_xywh,
        area,
        iscrowd: 0,
        segmentation,
        keypoints,
        num_keypoints,
        tau: record_tau(record),
        fov_deg: record.camera.fov_deg,
        t_z: record.t_z,
    }
}

/// The 17 COCO keypoints of a record as (x, y, v) triples.
pub fn coco_keypoints(record: &SampleRecord) -> Vec<f64> {
    let [width, height] = record.image_size.map(f64::from);
    let mut out = Vec::with_capacity(51);
    for joint in SMPL_JOINT_OF_COCO {
        let found = joint.and_then(|j| {
            Some((
                *record.joints2d.get(j)?,
                record.joints_visible.get(j).copied().unwrap_or(false),
            ))
        });
        match found {
            Some(([x, y], visible)) if (0.0..width).contains(&x) && (0.0..height).contains(&y) => {
                out.extend([x, y, if visible { 2.0 } else { 1.0 }]);
            }
            _ => out.extend([0.0, 0.0, 0.0]),
        }
    }
    out
}

/// The nonzero pixels of a row-major image (a mask, or part labels) as column-major
/// uncompressed RLE.
pub fn mask_rle(mask: &[u8], [width, height]: [u32; 2]) -> Rle {
    let mut counts = Vec::new();
    let (mut current, mut run) = (false, 0u64);
    for x in 0..width as usize {
        for y in 0..height as usize {
            let inside = mask[y * width as usize + x] > 0;
            if inside != current {
                counts.push(run);
                (current, run) = (inside, 0);
            }
            run += 1;
        }
    }
    counts.push(run);
    Rle {
        counts,
        size: [height, width],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rle_runs_are_column_major_and_start_with_background() {
        // 3 wide, 2 high, row-major:  0 1 1
        //                             1 1 0
        // Column-major: col 0 = [0, 1], col 1 = [1, 1], col 2 = [1, 0] → 0 | 1 1 1 1 | 0.
        let rle = mask_rle(&[0, 255, 255, 255, 255, 0], [3, 2]);
        assert_eq!(rle.counts, vec![1, 4, 1]);
        assert_eq!(rle.size, [2, 3]);
        // A mask starting with the body gets an empty leading background run.
        assert_eq!(mask_rle(&[255, 0], [2, 1]).counts, vec![0, 1, 1]);
    }

    #[test]
    fn the_mapped_joints_are_coco_limbs_of_the_same_side() {
        let names = pdhuman_body::SMPL_JOINT_NAMES;
        for (coco, smpl) in COCO_KEYPOINTS.iter().zip(SMPL_JOINT_OF_COCO) {
            match smpl {
                Some(j) => assert_eq!(&names[j], coco, "COCO {coco} ← SMPL {}", names[j]),
                None => assert!(
                    ["nose", "left_eye", "right_eye", "left_ear", "right_ear"].contains(coco)
                ),
            }
        }
        assert!(
            COCO_SKELETON
                .iter()
                .flatten()
                .all(|&k| (1..=17).contains(&k))
        );
    }
}
