//! Check 3, body: the forward pass from the recorded camera-frame parameters reproduces the
//! recorded joints and pelvis; T_z is SMPL's transl z; `joints2d` is their projection; the world-frame parameters
//! seen through the camera give the same body; the vertex figures agree.

use crate::dataset::{JOINTS, Manifest, Record};
use crate::geometry::{in_image, intrinsics_of, mat_vec, project};
use crate::report::Probe;

/// Joints and vertices: both sides are f64 forward passes of the same model.
pub const JOINT_TOL_M: f64 = 1e-5;
pub const JOINT2D_TOL_PX: f64 = 1e-3;

pub fn check_body(
    p: &mut Probe,
    record: &Record,
    manifest: &Manifest,
    vertices_cam: &[[f64; 3]],
    joints_cam: &[[f64; 3]; JOINTS],
    vertices_world: &[[f64; 3]],
) {
    for j in 0..JOINTS {
        for k in 0..3 {
            p.close(
                &format!("joints3d_cam[{j}][{k}]"),
                None,
                record.joints3d_cam[j][k],
                joints_cam[j][k],
                JOINT_TOL_M,
            );
        }
    }
    for k in 0..3 {
        p.close(
            &format!("pelvis_cam[{k}]"),
            None,
            record.pelvis_cam[k],
            joints_cam[0][k],
            JOINT_TOL_M,
        );
    }
    p.equal(
        "T_z vs body.transl[2] (Zolly's T_z: SMPL transl z in the camera frame)",
        None,
        record.t_z,
        record.body.transl[2],
    );
    p.equal(
        "transl_z vs body.transl[2]",
        None,
        record.transl_z,
        record.body.transl[2],
    );

    let k = intrinsics_of(&record.camera.k);
    for j in 0..JOINTS {
        match project(&k, record.joints3d_cam[j]) {
            Some(uv) => {
                p.close(
                    &format!("joints2d[{j}][0] vs K joints3d_cam[{j}]"),
                    None,
                    record.joints2d[j][0],
                    uv[0],
                    JOINT2D_TOL_PX,
                );
                p.close(
                    &format!("joints2d[{j}][1] vs K joints3d_cam[{j}]"),
                    None,
                    record.joints2d[j][1],
                    uv[1],
                    JOINT2D_TOL_PX,
                );
            }
            None => p.require("joints3d_cam in front of the camera", None, false, || {
                (
                    format!("joint {j} z = {}", record.joints3d_cam[j][2]),
                    "z > 0".into(),
                )
            }),
        }
        if record.joints_visible[j] {
            let inside = project(&k, record.joints3d_cam[j])
                .is_some_and(|uv| in_image(uv, record.image_size));
            p.require("joints_visible implies in the image", None, inside, || {
                (format!("joint {j} visible"), "outside the image".into())
            });
        }
    }

    // The world-frame body through the camera.
    let c = &record.camera;
    let mut worst = (0.0f64, 0usize, 0usize);
    for (v, (w, cam)) in vertices_world.iter().zip(vertices_cam).enumerate() {
        let through = mat_vec(&c.r, *w);
        for k in 0..3 {
            let d = (through[k] + c.t[k] - cam[k]).abs();
            if d > worst.0 || d.is_nan() {
                worst = (d, v, k);
            }
        }
    }
    let (_, v, axis) = worst;
    let through = mat_vec(&c.r, vertices_world[v])[axis] + c.t[axis];
    p.close(
        "world-frame body through R, t vs camera-frame body (worst vertex coordinate)",
        None,
        through,
        vertices_cam[v][axis],
        JOINT_TOL_M,
    );

    let inside = vertices_cam
        .iter()
        .filter(|v| {
            v[2] >= manifest.near_m
                && project(&k, **v).is_some_and(|uv| in_image(uv, record.image_size))
        })
        .count();
    let fraction = inside as f64 / vertices_cam.len().max(1) as f64;
    p.close(
        "visible_vertex_fraction",
        None,
        record.visible_vertex_fraction,
        fraction,
        1e-12,
    );
    p.equal("truncated", None, record.truncated, fraction < 1.0);
}
