//! Check 6, weak perspective: the crop is the square around `bbox_xywh`; (s, tx, ty) reproduce
//! the joints' perspective projection up to the weak-perspective error itself; `f_crop` is the
//! paper's relation; `bbox_xywh` is the tight box of the body's pixels.

use crate::dataset::{JOINTS, Record};
use crate::geometry::{
    intrinsics_of, project, square_crop, weak_perspective_error_bound, weak_project,
};
use crate::report::Probe;

/// Side of the network input the weak-perspective parameters refer to.
pub const CROP_PX: f64 = 224.0;
/// Round-off allowance on top of the exact error bound (pixels).
pub const WEAK_SLACK_PX: f64 = 1e-6;
const EXACT_TOL: f64 = 1e-9;

/// `tight_box`: the box of the stored mask, or of the projected vertices without images; `None`
/// when it could not be computed (the failure is reported where that happened).
pub fn check_weak(p: &mut Probe, record: &Record, tight_box: Option<[f64; 4]>) {
    let weak = &record.weak;
    let crop = square_crop(record.bbox_xywh);
    for k in 0..3 {
        p.close(
            &format!("weak_perspective.crop[{k}] vs square around bbox_xywh"),
            None,
            weak.crop[k],
            crop[k],
            EXACT_TOL,
        );
    }
    let k = intrinsics_of(&record.camera.k);
    for j in 0..JOINTS {
        let joint = record.joints3d_cam[j];
        let Some(persp) = project(&k, joint) else {
            continue;
        };
        let w = weak_project(weak.crop, weak.s, [weak.tx, weak.ty], joint);
        let error = ((w[0] - persp[0]).powi(2) + (w[1] - persp[1]).powi(2)).sqrt();
        let bound = weak_perspective_error_bound(w, [k.cx, k.cy], joint[2], record.t_z);
        p.close(
            &format!("joint {j}: |weak - perspective| px within |Z - T_z|/Z bound"),
            None,
            error,
            bound.min(error),
            WEAK_SLACK_PX,
        );
    }
    p.rel(
        "f_crop vs s T_z 224/2",
        None,
        weak.f_crop,
        weak.s * record.t_z * CROP_PX / 2.0,
        EXACT_TOL,
    );
    p.rel(
        "f_crop vs focal_px 224/crop size",
        None,
        weak.f_crop,
        record.camera.focal_px * CROP_PX / weak.crop[2],
        EXACT_TOL,
    );
    if let Some(expected) = tight_box {
        for (c, name) in ["x", "y", "w", "h"].iter().enumerate() {
            p.close(
                &format!("bbox_xywh {name} vs tight box"),
                None,
                record.bbox_xywh[c],
                expected[c],
                1e-6,
            );
        }
    }
}
