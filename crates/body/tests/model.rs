//! `BodyModel::from_parts`: the sparse storage it builds, every validation it does with the error
//! naming the key and index, and the per-triangle parts of a model.

use pdhuman_body::{BodyError, BodyModel, BodyModelParts, Mask, Uvs};
use pdhuman_testkit::{add_vertex, stick_figure};

fn rejected(parts: BodyModelParts) -> BodyError {
    match BodyModel::from_parts("test.npz", parts) {
        Ok(_) => panic!("the model was accepted, expected an error"),
        Err(err) => err,
    }
}

#[test]
fn weights_are_stored_sparsely_and_densify_back() {
    let mut parts = stick_figure(2, false);
    let vertex = add_vertex(&mut parts, [0.0; 3], &[(3, 0.25), (9, 0.75)]);
    let model = BodyModel::from_parts("test.npz", parts.clone()).unwrap();
    assert_eq!(model.skin_weights(vertex), &[(3, 0.25), (9, 0.75)]);
    assert_eq!(model.skin_weights(5), &[(5, 1.0)]);
    assert_eq!(model.j_regressor_row(7), &[(7, 1.0)]);
    assert_eq!(model.to_parts(), parts);
}

#[test]
fn regressor_rows_are_sorted_and_zeros_dropped() {
    let mut parts = stick_figure(0, false);
    parts.j_regressor[2] = vec![(9, 0.5), (4, 0.0), (1, 0.5)];
    let model = BodyModel::from_parts("test.npz", parts).unwrap();
    assert_eq!(model.j_regressor_row(2), &[(1, 0.5), (9, 0.5)]);
}

#[test]
fn face_index_out_of_range_names_the_face_and_key() {
    let mut parts = stick_figure(0, false);
    parts.faces = vec![[0, 1, 2], [3, 24, 5]];
    let err = rejected(parts);
    assert!(matches!(
        err,
        BodyError::IndexOutOfRange { ref key, row: 1, found: 24, count: 24, .. } if key == "f"
    ));
    let message = err.to_string();
    assert!(
        message.contains("test.npz") && message.contains("`f`"),
        "{message}"
    );
}

#[test]
fn uv_faces_must_match_faces_and_vt() {
    let mut parts = stick_figure(0, false);
    parts.faces = vec![[0, 1, 2]];
    parts.uvs = Some(Uvs {
        vt: vec![[0.0, 0.0]; 3],
        ft: vec![],
    });
    assert!(matches!(rejected(parts.clone()), BodyError::Shape { ref key, .. } if key == "ft"));
    parts.uvs = Some(Uvs {
        vt: vec![[0.0, 0.0]; 3],
        ft: vec![[0, 1, 3]],
    });
    assert!(matches!(
        rejected(parts),
        BodyError::IndexOutOfRange { ref key, found: 3, count: 3, .. } if key == "ft"
    ));
}

#[test]
fn negative_and_unnormalised_weights_are_rejected() {
    let mut parts = stick_figure(0, false);
    add_vertex(&mut parts, [0.0; 3], &[(1, 1.1), (2, -0.1)]);
    let err = rejected(parts);
    assert!(
        matches!(
            err,
            BodyError::NegativeWeight {
                vertex: 24,
                joint: 2,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("`weights`"));

    let mut parts = stick_figure(0, false);
    add_vertex(&mut parts, [0.0; 3], &[(1, 0.5), (2, 0.498)]);
    let err = rejected(parts);
    assert!(
        matches!(err, BodyError::WeightSum { vertex: 24, .. }),
        "{err}"
    );

    // Within the tolerance (float32 rounding of real SMPL files) is fine.
    let mut parts = stick_figure(0, false);
    add_vertex(&mut parts, [0.0; 3], &[(1, 0.5), (2, 0.4995)]);
    assert!(BodyModel::from_parts("test.npz", parts).is_ok());
}

#[test]
fn non_finite_values_name_key_and_index() {
    let mut parts = stick_figure(2, false);
    parts.shapedirs[7] = f64::NAN;
    let err = rejected(parts);
    assert!(matches!(err, BodyError::NonFinite { ref key, index: 7, .. } if key == "shapedirs"));
    let mut parts = stick_figure(0, true);
    parts.posedirs.as_mut().unwrap()[3] = f64::NEG_INFINITY;
    assert!(
        matches!(rejected(parts), BodyError::NonFinite { ref key, index: 3, .. } if key == "posedirs")
    );
}

#[test]
fn kintree_must_be_rooted_and_topologically_ordered() {
    let mut parts = stick_figure(0, false);
    parts.parents[5] = Some(7);
    let err = rejected(parts);
    assert!(matches!(err, BodyError::Kintree { .. }));
    assert!(err.to_string().contains("joint 5 with parent 7"), "{err}");

    let mut parts = stick_figure(0, false);
    parts.parents[0] = Some(1);
    assert!(matches!(rejected(parts), BodyError::Kintree { .. }));
    let mut parts = stick_figure(0, false);
    parts.parents[3] = None;
    assert!(rejected(parts).to_string().contains("joint 3 without one"));
}

#[test]
fn array_lengths_must_agree_with_the_vertex_count() {
    let mut parts = stick_figure(3, false);
    parts.shapedirs.pop();
    assert!(matches!(rejected(parts), BodyError::Shape { ref key, .. } if key == "shapedirs"));
    let mut parts = stick_figure(0, false);
    parts.weights.pop();
    assert!(matches!(rejected(parts), BodyError::Shape { ref key, .. } if key == "weights"));
    let mut parts = stick_figure(0, false);
    parts.j_regressor.pop();
    assert!(matches!(rejected(parts), BodyError::Shape { ref key, .. } if key == "J_regressor"));
    let mut parts = stick_figure(0, false);
    parts.j_regressor[4] = vec![(24, 1.0)];
    assert!(matches!(
        rejected(parts),
        BodyError::IndexOutOfRange { ref key, row: 4, .. } if key == "J_regressor"
    ));
}

#[test]
fn extras_need_a_known_prefix_and_a_full_image() {
    let mut parts = stick_figure(0, false);
    let mask = Mask {
        height: 2,
        width: 3,
        data: vec![0, 1, 2, 3, 4, 5],
    };
    parts.extras.insert("tex_eyes".to_owned(), mask.clone());
    let model = BodyModel::from_parts("test.npz", parts.clone()).unwrap();
    assert_eq!(model.extra("tex_eyes"), Some(&mask));

    let mut bad_name = parts.clone();
    bad_name.extras.insert("eyes".to_owned(), mask.clone());
    assert!(matches!(rejected(bad_name), BodyError::Invalid { ref key, .. } if key == "eyes"));
    parts.extras.insert(
        "skin_face".to_owned(),
        Mask {
            data: vec![0; 5],
            ..mask
        },
    );
    assert!(matches!(rejected(parts), BodyError::Shape { ref key, .. } if key == "skin_face"));
}

#[test]
fn each_face_takes_the_joint_with_the_largest_summed_weight() {
    let mut parts = stick_figure(0, false);
    let a = add_vertex(&mut parts, [0.0; 3], &[(4, 0.6), (7, 0.4)]) as u32;
    let b = add_vertex(&mut parts, [0.0; 3], &[(7, 1.0)]) as u32;
    let c = add_vertex(&mut parts, [0.0; 3], &[(4, 0.5), (23, 0.5)]) as u32;
    let d = add_vertex(&mut parts, [0.0; 3], &[(23, 0.5), (4, 0.5)]) as u32;
    parts.faces = vec![
        [a, a, b],  // joint 4: 1.2, joint 7: 1.4
        [a, c, c],  // joint 4: 1.6
        [c, d, 23], // joint 23: 2.0, joint 4: 1.0
        [c, d, c],  // tie 1.5 / 1.5 between joints 4 and 23: the lower index wins
    ];
    let model = BodyModel::from_parts("parts", parts).unwrap();
    assert_eq!(model.triangle_parts(), vec![8, 5, 24, 5]);
}
