//! The limbs as capsules: a segment from each joint to its child with the radius of the skin
//! around it at rest. Garments over one limb that a pose buries in another (an arm pressed to the
//! chest, thighs together under a skirt) are pushed out of that limb's capsule, however deep.

use glam::Vec3;

/// One limb: the segment from `joint` to `child`, `radius` from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Capsule {
    pub joint: usize,
    pub child: usize,
    pub radius: f32,
}

/// Which share of a limb's skin the capsule keeps outside: a little inside the typical surface,
/// so cloth lying on the skin of a neighbour is not pushed off it.
const RADIUS_QUANTILE: f64 = 0.4;

impl Capsule {
    /// A capsule per joint with a child (its first child: the spine for the pelvis, the neck for
    /// spine3), its radius the [`RADIUS_QUANTILE`] of the part's rest vertices' distances to it.
    pub fn fit(
        rest: &[Vec3],
        vertex_joint: &[u8],
        joints: &[[f32; 3]; 24],
        parents: &[Option<usize>; 24],
    ) -> Vec<Capsule> {
        let joints = joints.map(Vec3::from);
        (0..24)
            .filter_map(|joint| {
                let child = (0..24).find(|&c| parents[c] == Some(joint))?;
                let mut distances: Vec<f32> = rest
                    .iter()
                    .zip(vertex_joint)
                    .filter(|&(_, &j)| usize::from(j) == joint)
                    .map(|(&p, _)| segment_distance(p, joints[joint], joints[child]))
                    .collect();
                if distances.is_empty() {
                    return None;
                }
                distances.sort_by(f32::total_cmp);
                let radius = distances[((distances.len() - 1) as f64 * RADIUS_QUANTILE) as usize];
                Some(Capsule {
                    joint,
                    child,
                    radius,
                })
            })
            .collect()
    }

    /// `p` moved out of the capsule between the posed joints to `margin` beyond its surface, or
    /// `None` when it is outside already. `span` is the part of the segment (0 at `joint`, 1 at
    /// `child`) that counts: `[0, 1]` for the whole limb, less to leave out the end at a joint the
    /// cloth's own part shares with it.
    pub fn push_out(
        &self,
        p: Vec3,
        joints: &[Vec3; 24],
        margin: f32,
        span: [f32; 2],
    ) -> Option<Vec3> {
        let (a, b) = (joints[self.joint], joints[self.child]);
        let axis = b - a;
        let t = ((p - a).dot(axis) / axis.length_squared().max(1e-12)).clamp(span[0], span[1]);
        let centre = a + axis * t;
        let away = p - centre;
        let d = away.length();
        (d < self.radius).then(|| {
            let dir = if d > 1e-6 {
                away / d
            } else {
                axis.any_orthonormal_vector()
            };
            centre + dir * (self.radius + margin)
        })
    }
}

/// The distance from `p` to the segment `a`-`b`.
fn segment_distance(p: Vec3, a: Vec3, b: Vec3) -> f32 {
    let axis = b - a;
    let t = ((p - a).dot(axis) / axis.length_squared().max(1e-12)).clamp(0.0, 1.0);
    (a + axis * t).distance(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    const WHOLE: [f32; 2] = [0.0, 1.0];

    #[test]
    fn points_inside_are_pushed_radially_to_the_surface_and_points_outside_stay() {
        let mut joints = [Vec3::ZERO; 24];
        joints[1] = Vec3::new(0.0, 1.0, 0.0);
        let c = Capsule {
            joint: 0,
            child: 1,
            radius: 0.1,
        };
        let out = c
            .push_out(Vec3::new(0.03, 0.5, 0.04), &joints, 0.002, WHOLE)
            .unwrap();
        assert!(
            (out - Vec3::new(0.102 * 0.6, 0.5, 0.102 * 0.8)).length() < 1e-6,
            "{out}"
        );
        assert_eq!(
            c.push_out(Vec3::new(0.2, 0.5, 0.0), &joints, 0.002, WHOLE),
            None
        );
        // Past the end, towards the hemispherical cap.
        let cap = c
            .push_out(Vec3::new(0.0, 1.05, 0.0), &joints, 0.0, WHOLE)
            .unwrap();
        assert!((cap - Vec3::new(0.0, 1.1, 0.0)).length() < 1e-6, "{cap}");
        // A span that leaves out the first 30 % keeps points near the joint where they are, and
        // ends in a cap of its own there.
        let near_joint = Vec3::new(0.03, 0.1, 0.0);
        assert!(c.push_out(near_joint, &joints, 0.0, WHOLE).is_some());
        assert_eq!(c.push_out(near_joint, &joints, 0.0, [0.3, 1.0]), None);
        let trimmed = c
            .push_out(Vec3::new(0.0, 0.25, 0.0), &joints, 0.0, [0.3, 1.0])
            .unwrap();
        assert!(
            (trimmed - Vec3::new(0.0, 0.2, 0.0)).length() < 1e-6,
            "{trimmed}"
        );
    }

    #[test]
    fn a_cylinder_of_points_fits_its_radius() {
        let joints: [[f32; 3]; 24] =
            std::array::from_fn(|j| if j == 1 { [0.0, 1.0, 0.0] } else { [0.0; 3] });
        let mut parents = [Some(0); 24];
        parents[0] = None;
        let rest: Vec<Vec3> = (0..200)
            .map(|i| {
                let a = i as f32 * 0.7;
                Vec3::new(0.05 * a.cos(), 0.1 + 0.004 * i as f32, 0.05 * a.sin())
            })
            .collect();
        let capsules = Capsule::fit(&rest, &[0; 200], &joints, &parents);
        assert_eq!(capsules.len(), 1, "only joint 0 has a child and vertices");
        assert!(
            (capsules[0].radius - 0.05).abs() < 1e-5,
            "{:?}",
            capsules[0]
        );
    }
}
