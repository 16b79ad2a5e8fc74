//! One line of `samples/{split}.jsonl` (contract section 3), written and read back.
//!
//! The record is plain data so that resume, merge, HumanData export and the statistics read
//! exactly what was written; field names follow the contract.

use serde::{Deserialize, Serialize};

use pdhuman_camera::{Camera, WeakPerspective};

use crate::split::Split;

/// A file of the sample, relative to the dataset root, with its SHA-256.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileRef {
    pub path: String,
    pub sha256: String,
}

/// The five images of a sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleFiles {
    pub rgb: FileRef,
    pub iuv: FileRef,
    pub depth: FileRef,
    pub distortion: FileRef,
    pub mask: FileRef,
}

impl SampleFiles {
    /// The files in [`crate::layout::ImageKind::ALL`]'s order.
    pub fn all(&self) -> [&FileRef; 5] {
        [
            &self.rgb,
            &self.iuv,
            &self.depth,
            &self.distortion,
            &self.mask,
        ]
    }
}

/// The camera as the contract records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraRecord {
    #[serde(rename = "K")]
    pub k: [[f64; 3]; 3],
    pub fov_deg: f64,
    pub focal_px: f64,
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    pub t: [f64; 3],
    pub position_world: [f64; 3],
    pub distance_m: f64,
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
    pub roll_deg: f64,
    pub look_at_offset: [f64; 3],
}

impl From<&Camera> for CameraRecord {
    fn from(c: &Camera) -> Self {
        Self {
            k: c.intrinsics.k_matrix(),
            fov_deg: c.intrinsics.fov_deg(),
            focal_px: c.intrinsics.fx,
            r: c.rotation,
            t: c.translation,
            position_world: c.position_world,
            distance_m: c.distance_m,
            azimuth_deg: c.azimuth_deg,
            elevation_deg: c.elevation_deg,
            roll_deg: c.roll_deg,
            look_at_offset: c.look_at_offset,
        }
    }
}

/// SMPL parameters in the camera frame (what Zolly reads) and in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyRecord {
    pub model_sha256: String,
    pub gender: String,
    pub betas: Vec<f64>,
    pub global_orient: [f64; 3],
    pub body_pose: Vec<[f64; 3]>,
    pub transl: [f64; 3],
    pub global_orient_world: [f64; 3],
    pub transl_world: [f64; 3],
    pub pose_source: String,
}

/// The square crop and the weak-perspective camera of the 224x224 crop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WeakPerspectiveRecord {
    /// `[x, y, size]` in full-image pixels.
    pub crop: [f64; 3],
    pub s: f64,
    pub tx: f64,
    pub ty: f64,
    pub f_crop: f64,
}

impl From<&WeakPerspective> for WeakPerspectiveRecord {
    fn from(w: &WeakPerspective) -> Self {
        Self {
            crop: [w.crop.x, w.crop.y, w.crop.size],
            s: w.s,
            tx: w.tx,
            ty: w.ty,
            f_crop: w.f_crop,
        }
    }
}

/// How the sample looks: environment, background, skin, clothing, light.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AppearanceRecord {
    /// The environment lighting the body (and behind it unless `background` is set).
    pub environment: String,
    pub environment_rotation_deg: f64,
    pub exposure: f64,
    /// 0 = the lightest of `appearance::SKIN_TONES`, 5 = the darkest; `skin_tone` blends the two
    /// neighbours.
    pub skin_tone_position: f64,
    pub skin_tone: [f64; 3],
    pub roughness: f64,
    /// The photograph behind the body, or `None` when the environment is the background.
    pub background: Option<BackgroundRecord>,
    /// Factor on the environment's light; `None` in records-only mode for a sample with a
    /// photograph (the tint comes from its pixels).
    pub light_tint: Option<[f64; 3]>,
    /// The painted outfit; `None` when the recipe has `clothing = false`.
    pub clothing: Option<Outfit>,
    /// Hair painted on the scalp; `None` is bald.
    pub hair: Option<Garment>,
    /// What the person wears with geometry (`appearance.garments = "geometry"`): the top and the
    /// bottom; absent for painted outfits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub garments: Option<Vec<WornGarment>>,
    /// The hair's style with geometry (`short`, `bob`, `long`, `ponytail`, `bun` or `bald`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hair_style: Option<String>,
    /// Footwear with geometry: `sneakers`, `boots` or `barefoot`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shoes: Option<String>,
}

/// A garment with geometry as recorded: `appearance.garments[i]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WornGarment {
    /// `t_shirt`, `long_sleeve`, `loose_shirt`, `jacket`, `trousers`, `jeans`, `shorts`,
    /// `skirt` or `dress`.
    #[serde(rename = "type")]
    pub kind: String,
    /// How far it stands off the body on average, metres.
    pub ease_m: f64,
    /// `cotton`, `denim`, `knit` or `leather`.
    pub fabric: String,
}

/// A top, a bottom and maybe shoes: `appearance.clothing`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outfit {
    pub top: Garment,
    pub bottom: Garment,
    pub shoes: Option<Garment>,
}

impl Outfit {
    /// The garments worn, top first.
    pub fn garments(&self) -> impl Iterator<Item = &Garment> {
        [Some(&self.top), Some(&self.bottom), self.shoes.as_ref()]
            .into_iter()
            .flatten()
    }
}

/// One garment: its type, where it ends on the body and its fabric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Garment {
    /// One of [`GARMENT_TYPES`].
    #[serde(rename = "type")]
    pub kind: String,
    /// The region limits in garment coordinates (docs/CLOTHING.md): for tops `hem` (torso
    /// height), `sleeve_end` (arm), `neck_radius_m`, `neck_drop_m`; for bottoms `waist` (torso
    /// height) and `hem` (leg); for shoes `top` (leg).
    pub region: std::collections::BTreeMap<String, f64>,
    pub fabric: FabricRecord,
}

/// A fabric as drawn: linear RGB colours, pattern and its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FabricRecord {
    pub colour: [f64; 3],
    pub accent: [f64; 3],
    /// `solid`, `stripes_across`, `stripes_along`, `checks` or `noise`.
    pub pattern: String,
    /// Stripes: accent share of each period; noise: seed; otherwise 0.
    pub pattern_parameter: f64,
    pub period_m: f64,
    pub roughness: f64,
}

/// Every garment type a draw can produce, as recorded.
pub const GARMENT_TYPES: [&str; 6] = [
    "short_sleeve_top",
    "long_sleeve_top",
    "trousers",
    "shorts",
    "skirt",
    "shoes",
];

/// Every pattern a fabric can have, as recorded.
pub const PATTERNS: [&str; 5] = [
    "solid",
    "stripes_across",
    "stripes_along",
    "checks",
    "noise",
];

/// A background photograph as shown: its id and the crop (`BackplateView`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BackgroundRecord {
    pub id: String,
    pub zoom: f64,
    pub centre: [f64; 2],
    pub mirrored: bool,
}

/// One keypoint: the camera-frame point (metres) and its projection (pixels, contract section 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Keypoint {
    pub cam: [f64; 3],
    pub image: [f64; 2],
}

/// The keypoints in MMHuman3D's `smpl_54` order (the 24 joints, the 21 vertex landmarks, SPIN's 9
/// extra joints) and the 17 joints of the body's H36M regressor; `null` where the body does not
/// provide a joint (or has no H36M regressor).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeypointsRecord {
    pub smpl_54: Vec<Option<Keypoint>>,
    pub h36m: Option<Vec<Keypoint>>,
}

/// One sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleRecord {
    pub id: String,
    pub split: Split,
    pub index: u64,
    pub seed: u64,
    /// `None` in records-only mode.
    pub files: Option<SampleFiles>,
    pub image_size: [u32; 2],
    pub camera: CameraRecord,
    pub body: BodyRecord,
    /// The pelvis joint in the camera frame; its z is the pelvis depth.
    pub pelvis_cam: [f64; 3],
    /// Zolly's T_z: the z of SMPL's `transl` in the camera frame (the distortion image's numerator).
    #[serde(rename = "T_z")]
    pub t_z: f64,
    pub transl_z: f64,
    pub joints3d_cam: Vec<[f64; 3]>,
    pub joints2d: Vec<[f64; 2]>,
    pub joints_visible: Vec<bool>,
    /// `None` in records written before the block existed.
    #[serde(default)]
    pub keypoints: Option<KeypointsRecord>,
    /// The tight box of the body's pixels (HumanData stores it scaled by 1.2).
    pub bbox_xywh: [f64; 4],
    pub weak_perspective: WeakPerspectiveRecord,
    /// The distortion image's maximum; `None` in records-only mode (no image).
    pub tau: Option<f64>,
    pub tau_vertices: f64,
    pub min_depth_m: f64,
    pub visible_vertex_fraction: f64,
    pub truncated: bool,
    pub appearance: AppearanceRecord,
    /// Draws rejected before this one was accepted, by reason.
    pub rejections: std::collections::BTreeMap<String, u64>,
}

/// The id of sample `index`: zero-padded to 8 digits (contract section 1).
pub fn sample_id(index: u64) -> String {
    format!("{index:08}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_list_in_the_layouts_order_and_serialise_under_the_contracts_names() {
        use crate::layout::{ImageKind, image_path};
        let file = |kind| FileRef {
            path: image_path(Split::Train, kind, "00000003", "x"),
            sha256: format!("{}-sha", kind.folder()),
        };
        let files = SampleFiles {
            rgb: file(ImageKind::Rgb),
            iuv: file(ImageKind::Iuv),
            depth: file(ImageKind::Depth),
            distortion: file(ImageKind::Distortion),
            mask: file(ImageKind::Mask),
        };
        for (file, kind) in files.all().into_iter().zip(ImageKind::ALL) {
            assert_eq!(file.path, image_path(Split::Train, kind, "00000003", "x"));
        }
        let json = serde_json::to_value(&files).unwrap();
        assert_eq!(json["mask"]["path"], "images/train/mask/00000003.x");
        assert_eq!(json["mask"]["sha256"], "mask-sha");
        assert_eq!(
            serde_json::from_value::<SampleFiles>(json).unwrap(),
            files,
            "read back as written"
        );
    }

    #[test]
    fn ids_are_zero_padded_to_eight_digits() {
        assert_eq!(sample_id(0), "00000000");
        assert_eq!(sample_id(123_456), "00123456");
    }
}
