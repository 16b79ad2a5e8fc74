//! Check 3b, keypoints: the record's `smpl_54` and `h36m` blocks against the body's landmark vertices
//! and regressors applied to the posed mesh the checker recomputed, and their projections. A joint
//! the body provides must be in the record; one it does not provide must be `null`.

use pdhuman_body::BodyKeypoints;

use super::body::{JOINT_TOL_M, JOINT2D_TOL_PX};
use crate::dataset::{H36M, JOINTS, Keypoint, Record, SMPL_54};
use crate::geometry::{intrinsics_of, project};
use crate::report::Probe;

/// What the body gives for each keypoint of a posed mesh, computed here from the landmark ids and the
/// regressor rows (`smpl_54` order, then the 17 H36M joints or `None`).
pub struct ExpectedKeypoints {
    pub smpl_54: Vec<Option<[f64; 3]>>,
    pub h36m: Option<Vec<[f64; 3]>>,
}

fn regress(rows: &[Vec<(u32, f64)>], vertices: &[[f64; 3]]) -> Vec<[f64; 3]> {
    rows.iter()
        .map(|row| {
            let mut p = [0.0; 3];
            for &(v, w) in row {
                for k in 0..3 {
                    p[k] += w * vertices[v as usize][k];
                }
            }
            p
        })
        .collect()
}

pub fn expected_keypoints(
    body: &BodyKeypoints,
    vertices: &[[f64; 3]],
    joints: &[[f64; 3]; JOINTS],
) -> ExpectedKeypoints {
    let mut smpl_54: Vec<Option<[f64; 3]>> = joints.iter().copied().map(Some).collect();
    match body.landmarks {
        Some(ids) => smpl_54.extend(ids.iter().map(|&v| Some(vertices[v as usize]))),
        None => smpl_54.extend([None; pdhuman_body::NUM_LANDMARKS]),
    }
    match &body.extra {
        Some(r) => smpl_54.extend(regress(r.rows(), vertices).into_iter().map(Some)),
        None => smpl_54.extend([None; pdhuman_body::NUM_EXTRA_JOINTS]),
    }
    ExpectedKeypoints {
        smpl_54,
        h36m: body.h36m.as_ref().map(|r| regress(r.rows(), vertices)),
    }
}

fn check_point(p: &mut Probe, what: &str, record: &Record, have: &Keypoint, want: [f64; 3]) {
    for k in 0..3 {
        p.close(
            &format!("{what}.cam[{k}]"),
            None,
            have.cam[k],
            want[k],
            JOINT_TOL_M,
        );
    }
    let uv = project(&intrinsics_of(&record.camera.k), have.cam);
    p.require(
        &format!("{what} in front of the camera"),
        None,
        uv.is_some(),
        || (format!("z = {}", have.cam[2]), "z > 0".into()),
    );
    if let Some(uv) = uv {
        for k in 0..2 {
            let label = format!("{what}.image[{k}] vs K {what}.cam");
            p.close(&label, None, have.image[k], uv[k], JOINT2D_TOL_PX);
        }
    }
}

/// Which `smpl_54` joints the body provides: the 24 joints always, the landmarks and the extra joints
/// when it has them.
pub fn provided(body: &BodyKeypoints) -> [bool; SMPL_54] {
    let landmarks = JOINTS + pdhuman_body::NUM_LANDMARKS;
    std::array::from_fn(|j| {
        j < JOINTS
            || (j < landmarks && body.landmarks.is_some())
            || (j >= landmarks && body.extra.is_some())
    })
}

pub fn check_keypoints(p: &mut Probe, record: &Record, expected: &ExpectedKeypoints) {
    let Some(keypoints) = &record.keypoints else {
        return p.require("keypoints", None, false, || {
            (
                "missing".into(),
                "the smpl_54 and h36m keypoints block".into(),
            )
        });
    };
    for (j, (have, want)) in keypoints.smpl_54.iter().zip(&expected.smpl_54).enumerate() {
        let what = format!("keypoints.smpl_54[{j}]");
        match (have, want) {
            (Some(have), Some(want)) => check_point(p, &what, record, have, *want),
            (None, None) => {}
            (None, Some(_)) => p.require(&what, None, false, || {
                ("null".into(), "the keypoint the body provides".into())
            }),
            (Some(_), None) => p.require(&what, None, false, || {
                (
                    "a keypoint".into(),
                    "null (the body does not provide it)".into(),
                )
            }),
        }
    }
    p.equal(
        "keypoints.smpl_54 length",
        None,
        keypoints.smpl_54.len(),
        SMPL_54,
    );
    match (&keypoints.h36m, &expected.h36m) {
        (Some(have), Some(want)) => {
            for (j, (have, want)) in have.iter().zip(want).enumerate().take(H36M) {
                check_point(p, &format!("keypoints.h36m[{j}]"), record, have, *want);
            }
        }
        (None, None) => {}
        (have, _) => p.require("keypoints.h36m", None, false, || {
            (
                if have.is_some() { "17 joints" } else { "null" }.into(),
                "what the body's H36M regressor gives".into(),
            )
        }),
    }
}
