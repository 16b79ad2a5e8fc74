//! Check 2, camera: R is a rotation, K agrees with the FoV and focal length with the principal
//! point at the image centre, distance and FoV lie in the recipe's ranges, and the extrinsics
//! agree with the recorded orbit (position on the sphere around the body, look-at target, roll).

use crate::dataset::{Manifest, Record};
use crate::geometry::{
    det, focal_from_fov, look_at_rotation, mat_vec, orbit_position, orthonormality_error,
};
use crate::report::Probe;

/// Rotation entries and derived positions are f64 computations of a few operations.
const EXACT_TOL: f64 = 1e-9;
/// The orbit is recomputed from the body's centre, itself recomputed by a forward pass.
const ORBIT_TOL_M: f64 = 1e-6;

/// `centre_world`: the centre of the axis-aligned box of the world-frame posed body (the
/// sampler's sphere centre), when the forward pass succeeded.
pub fn check_camera(
    p: &mut Probe,
    record: &Record,
    manifest: &Manifest,
    centre_world: Option<[f64; 3]>,
) {
    let c = &record.camera;
    let [w, h] = record.image_size.map(f64::from);
    p.close(
        "R R^T - I (largest entry)",
        None,
        orthonormality_error(&c.r),
        0.0,
        EXACT_TOL,
    );
    p.close("det R", None, det(&c.r), 1.0, EXACT_TOL);
    for (what, value, expected) in [
        ("K[0][1]", c.k[0][1], 0.0),
        ("K[1][0]", c.k[1][0], 0.0),
        ("K[2][0]", c.k[2][0], 0.0),
        ("K[2][1]", c.k[2][1], 0.0),
        ("K[2][2]", c.k[2][2], 1.0),
    ] {
        p.close(what, None, value, expected, 0.0);
    }
    p.rel(
        "K[0][0] vs focal_px",
        None,
        c.k[0][0],
        c.focal_px,
        EXACT_TOL,
    );
    p.rel(
        "K[1][1] vs focal_px",
        None,
        c.k[1][1],
        c.focal_px,
        EXACT_TOL,
    );
    p.rel(
        "focal_px vs (W/2)/tan(fov_deg/2)",
        None,
        c.focal_px,
        focal_from_fov(c.fov_deg, record.image_size[0]),
        EXACT_TOL,
    );
    p.close(
        "K[0][2] (principal point x)",
        None,
        c.k[0][2],
        w / 2.0,
        EXACT_TOL,
    );
    p.close(
        "K[1][2] (principal point y)",
        None,
        c.k[1][2],
        h / 2.0,
        EXACT_TOL,
    );
    p.within("fov_deg", c.fov_deg, manifest.fov_range_deg);
    p.within("distance_m", c.distance_m, manifest.distance_range_m);

    // X_cam = R X_world + t: the camera centre maps to the origin, so t = -R position.
    let rp = mat_vec(&c.r, c.position_world);
    for k in 0..3 {
        p.close(
            &format!("t[{k}] vs -R position_world"),
            None,
            c.t[k],
            -rp[k],
            EXACT_TOL * (1.0 + c.distance_m),
        );
    }
    if let Some(centre) = centre_world {
        let expected = orbit_position(centre, c.distance_m, c.azimuth_deg, c.elevation_deg);
        for k in 0..3 {
            p.close(
                &format!("position_world[{k}] vs orbit"),
                None,
                c.position_world[k],
                expected[k],
                ORBIT_TOL_M,
            );
        }
        let target = [0, 1, 2].map(|k| centre[k] + c.look_at_offset[k]);
        let r = look_at_rotation(c.position_world, target, c.roll_deg);
        for i in 0..3 {
            for j in 0..3 {
                p.close(
                    &format!("R[{i}][{j}] vs look-at"),
                    None,
                    c.r[i][j],
                    r[i][j],
                    ORBIT_TOL_M,
                );
            }
        }
    }
}
