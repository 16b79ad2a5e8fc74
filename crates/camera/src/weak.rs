use serde::Serialize;

use crate::{CameraError, Intrinsics};

/// Side of the square network input the weak-perspective parameters refer to (HMR, SPIN and
/// Zolly all crop to 224 x 224).
pub const CROP_SIZE_PX: f64 = 224.0;

/// Multiplier on `max(w, h)` of the tight body box. 1.0 because Zolly's loader itself squares the
/// box with no margin (`w = h = max(w, h)`) and leaves any enlargement to its augmentation.
pub const DEFAULT_CROP_SCALE: f64 = 1.0;

/// A square crop of the full image in continuous pixel coordinates: top-left corner (x, y) and
/// side `size`, all in full-image pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CropBox {
    pub x: f64,
    pub y: f64,
    pub size: f64,
}

impl CropBox {
    /// The square sharing the centre of the tight box `bbox_xywh` = [x, y, w, h] with side
    /// `max(w, h) * crop_scale`. The crop may extend past the image borders.
    pub fn around_bbox(bbox_xywh: [f64; 4], crop_scale: f64) -> Result<Self, CameraError> {
        let [x, y, w, h] = bbox_xywh;
        if bbox_xywh.iter().any(|v| !v.is_finite()) || w < 0.0 || h < 0.0 || w.max(h) <= 0.0 {
            return Err(CameraError::InvalidWeakPerspective {
                field: "bbox_xywh",
                expected: "finite [x, y, w, h] with w, h >= 0 and max(w, h) > 0",
                found: format!("{bbox_xywh:?}"),
            });
        }
        if !(crop_scale.is_finite() && crop_scale > 0.0) {
            return Err(CameraError::InvalidWeakPerspective {
                field: "crop_scale",
                expected: "a positive finite scale",
                found: crop_scale.to_string(),
            });
        }
        let size = w.max(h) * crop_scale;
        Ok(Self {
            x: x + w / 2.0 - size / 2.0,
            y: y + h / 2.0 - size / 2.0,
            size,
        })
    }

    pub fn centre(&self) -> [f64; 2] {
        [self.x + self.size / 2.0, self.y + self.size / 2.0]
    }

    /// The 2x3 affine map from crop pixels (0..224) to full-image pixels:
    /// `u = x + u_crop * size / 224`. Both sides use the continuous convention (corner at 0,
    /// pixel centres at i + 0.5), so crop corners go to box corners and no half-pixel shift
    /// appears; this is the paper's crop-to-image transform.
    pub fn crop_to_image(&self) -> [[f64; 3]; 2] {
        let k = self.size / CROP_SIZE_PX;
        [[k, 0.0, self.x], [0.0, k, self.y]]
    }

    /// The inverse of [`CropBox::crop_to_image`]: full-image pixels to crop pixels.
    pub fn image_to_crop(&self) -> [[f64; 3]; 2] {
        let k = CROP_SIZE_PX / self.size;
        [[k, 0.0, -k * self.x], [0.0, k, -k * self.y]]
    }
}

/// Weak-perspective (scaled orthographic) camera of a sample for the 224 x 224 crop, in the
/// paper's parametrisation.
///
/// Derivation. In crop-normalised coordinates, `n_x = (u - c_u) / (S/2)` (-1 at the crop's left
/// edge, +1 at its right edge, `c_u` the crop centre, S its side in image pixels). The perspective
/// image of a camera-frame point at depth `Z = T_z` (the pelvis depth) is `u = fx X / T_z + cx`,
/// so
///
/// `n_x = (2 fx / (S T_z)) * (X + (cx - c_u) T_z / fx)`,
///
/// which is the weak-perspective form `n_x = s (X + tx)` with `s = 2 fx / (S T_z)` and
/// `tx = (cx - c_u) T_z / fx`; likewise `ty = (cy - c_v) T_z / fy`. Square pixels (fx = fy) let
/// one s serve both axes. The crop's focal length in its own pixels is `fx * 224 / S`, and
/// `s T_z 224 / 2` equals it: the paper's relation `f = s T_z h / 2` holds by construction.
///
/// X here is the camera-frame coordinate. HMR-style pipelines apply (s, tx, ty) to SMPL vertices
/// without `transl` (`X = V + transl`); their translation is `(tx + transl_x, ty + transl_y)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WeakPerspective {
    pub crop: CropBox,
    pub s: f64,
    pub tx: f64,
    pub ty: f64,
    /// Focal length in crop pixels, `s * T_z * 224 / 2`.
    pub f_crop: f64,
}

impl WeakPerspective {
    /// Parameters that reproduce the perspective projection exactly at depth `pelvis_depth_m`.
    pub fn new(
        intrinsics: &Intrinsics,
        pelvis_depth_m: f64,
        crop: CropBox,
    ) -> Result<Self, CameraError> {
        let invalid = |field, expected, found: String| {
            Err(CameraError::InvalidWeakPerspective {
                field,
                expected,
                found,
            })
        };
        if !(pelvis_depth_m.is_finite() && pelvis_depth_m > 0.0) {
            return invalid(
                "T_z",
                "a pelvis depth > 0 (in front of the camera)",
                pelvis_depth_m.to_string(),
            );
        }
        if intrinsics.fx != intrinsics.fy {
            return invalid(
                "intrinsics",
                "square pixels (fx == fy)",
                format!("fx = {}, fy = {}", intrinsics.fx, intrinsics.fy),
            );
        }
        if !(crop.size.is_finite() && crop.size > 0.0 && crop.x.is_finite() && crop.y.is_finite()) {
            return invalid("crop", "a finite square with size > 0", format!("{crop:?}"));
        }
        let [centre_u, centre_v] = crop.centre();
        let s = 2.0 * intrinsics.fx / (crop.size * pelvis_depth_m);
        Ok(Self {
            crop,
            s,
            tx: (intrinsics.cx - centre_u) * pelvis_depth_m / intrinsics.fx,
            ty: (intrinsics.cy - centre_v) * pelvis_depth_m / intrinsics.fy,
            f_crop: s * pelvis_depth_m * CROP_SIZE_PX / 2.0,
        })
    }

    /// The weak-perspective image of a camera-frame point, in full-image pixels:
    /// `c + (S/2) s (X + t)`. Compare with [`Intrinsics::project`] to measure how far a body
    /// departs from the weak-perspective assumption.
    pub fn weak_perspective_project(&self, p_cam: [f64; 3]) -> [f64; 2] {
        let [centre_u, centre_v] = self.crop.centre();
        let half = self.crop.size / 2.0;
        [
            centre_u + half * self.s * (p_cam[0] + self.tx),
            centre_v + half * self.s * (p_cam[1] + self.ty),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b}");
    }

    fn apply(m: &[[f64; 3]; 2], [u, v]: [f64; 2]) -> [f64; 2] {
        [
            m[0][0] * u + m[0][1] * v + m[0][2],
            m[1][0] * u + m[1][1] * v + m[1][2],
        ]
    }

    #[test]
    fn crop_squares_the_box_about_its_centre() {
        let crop = CropBox::around_bbox([100.0, 50.0, 80.0, 200.0], DEFAULT_CROP_SCALE).unwrap();
        assert_eq!(
            crop,
            CropBox {
                x: 40.0,
                y: 50.0,
                size: 200.0
            }
        );
        assert_eq!(crop.centre(), [140.0, 150.0]);
        let scaled = CropBox::around_bbox([100.0, 50.0, 80.0, 200.0], 1.2).unwrap();
        assert_close(scaled.size, 240.0, 1e-12);
        assert_eq!(scaled.centre(), [140.0, 150.0]);
    }

    #[test]
    fn crop_transforms_map_corners_and_invert_each_other() {
        let crop = CropBox {
            x: 37.5,
            y: -12.0,
            size: 310.0,
        };
        let to_image = crop.crop_to_image();
        assert_eq!(apply(&to_image, [0.0, 0.0]), [37.5, -12.0]);
        let far = apply(&to_image, [224.0, 224.0]);
        assert_close(far[0], 347.5, 1e-12);
        assert_close(far[1], 298.0, 1e-12);
        let to_crop = crop.image_to_crop();
        for p in [[0.5, 0.5], [100.25, 400.0], [-3.0, 17.0]] {
            let back = apply(&to_crop, apply(&to_image, p));
            assert_close(back[0], p[0], 1e-9);
            assert_close(back[1], p[1], 1e-9);
        }
    }

    #[test]
    fn weak_and_perspective_agree_at_the_pelvis_depth() {
        let k = Intrinsics::from_fov(110.0, 512, 512).unwrap();
        let t_z = 1.3;
        let crop = CropBox::around_bbox([150.0, 60.0, 120.0, 380.0], 1.0).unwrap();
        let wp = WeakPerspective::new(&k, t_z, crop).unwrap();
        // On the optical axis at depth T_z both land exactly on the principal point.
        assert_eq!(wp.weak_perspective_project([0.0, 0.0, t_z]), [256.0, 256.0]);
        assert_eq!(k.project([0.0, 0.0, t_z]), Some([256.0, 256.0]));
        // Anywhere at depth T_z they agree (the weak model is exact on that plane) ...
        let p = [0.31, -0.47, t_z];
        let weak = wp.weak_perspective_project(p);
        let persp = k.project(p).unwrap();
        assert_close(weak[0], persp[0], 1e-9);
        assert_close(weak[1], persp[1], 1e-9);
        // ... and off that plane they do not: a hand 0.4 m nearer is magnified by T_z / Z.
        let near = [0.31, -0.47, t_z - 0.4];
        let weak = wp.weak_perspective_project(near);
        let persp = k.project(near).unwrap();
        assert_close(
            persp[0] - 256.0,
            (weak[0] - 256.0) * t_z / (t_z - 0.4),
            1e-9,
        );
    }

    #[test]
    fn f_crop_is_the_papers_relation_and_the_crop_focal_length() {
        let k = Intrinsics::from_fov(60.0, 512, 512).unwrap();
        let crop = CropBox::around_bbox([10.0, 20.0, 300.0, 250.0], 1.0).unwrap();
        let t_z = 2.5;
        let wp = WeakPerspective::new(&k, t_z, crop).unwrap();
        assert_close(wp.f_crop, wp.s * t_z * 224.0 / 2.0, 1e-12);
        assert_close(wp.f_crop, k.fx * 224.0 / 300.0, 1e-9);
        // The crop-normalised x of a point at depth T_z is s (X + tx).
        let p = [0.2, 0.1, t_z];
        let u = k.project(p).unwrap()[0];
        let n_x = (u - crop.centre()[0]) / (crop.size / 2.0);
        assert_close(n_x, wp.s * (p[0] + wp.tx), 1e-12);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let k = Intrinsics::from_fov(60.0, 64, 64).unwrap();
        let crop = CropBox {
            x: 0.0,
            y: 0.0,
            size: 10.0,
        };
        let err = WeakPerspective::new(&k, -1.0, crop).unwrap_err();
        assert!(err.to_string().contains("`T_z`"), "{err}");
        let err = CropBox::around_bbox([0.0, 0.0, 0.0, 0.0], 1.0).unwrap_err();
        assert!(err.to_string().contains("`bbox_xywh`"), "{err}");
        let mut stretched = k;
        stretched.fy *= 1.1;
        let err = WeakPerspective::new(&stretched, 1.0, crop).unwrap_err();
        assert!(err.to_string().contains("square pixels"), "{err}");
    }
}
