//! Per-triangle body-part labels for the IUV part channel.

use crate::joints::NUM_BODY_JOINTS;
use crate::model::BodyModel;

impl BodyModel {
    /// The IUV part index of each face: 1 + the SMPL joint whose skinning weight is largest
    /// (0 is left for background).
    ///
    /// Evaluated per triangle at its centroid: the centroid's weights are the mean of the three
    /// corners' weights, so the joint with the largest summed corner weight wins. Ties go to the
    /// lower joint index, so the labels do not depend on float noise in the ordering.
    pub fn triangle_parts(&self) -> Vec<u8> {
        self.faces
            .iter()
            .map(|face| {
                let mut summed = [0.0; NUM_BODY_JOINTS];
                for &vertex in face {
                    for &(joint, weight) in self.skin_weights(vertex as usize) {
                        summed[usize::from(joint)] += weight;
                    }
                }
                let mut best = 0;
                for joint in 1..NUM_BODY_JOINTS {
                    if summed[joint] > summed[best] {
                        best = joint;
                    }
                }
                // best < 24, so 1 + best fits in a u8.
                1 + best as u8
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::model::BodyModel;
    use crate::test_support::{add_vertex, marker_model};

    #[test]
    fn each_face_takes_the_joint_with_the_largest_summed_weight() {
        let mut parts = marker_model(0, false);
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
}
