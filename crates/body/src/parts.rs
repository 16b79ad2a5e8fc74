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
