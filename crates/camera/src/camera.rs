use glam::DVec3;

use crate::{CameraError, Intrinsics};

/// Below this length of `forward x up` the look-at basis is numerically undefined.
const PARALLEL_TO_UP_EPS: f64 = 1e-9;

/// Where a camera sits relative to the body: on the sphere of radius `distance_m` around the body
/// centre, at `azimuth_deg` (0 = in front of the body on +Z, increasing toward +X) and
/// `elevation_deg` (positive = above the body), aimed at `body centre + look_at_offset` (metres,
/// world frame) and rolled by `roll_deg` about its optical axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    pub distance_m: f64,
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
    pub roll_deg: f64,
    pub look_at_offset: [f64; 3],
}

/// A posed pinhole camera: `X_cam = rotation * X_world + translation` (OpenCV axes), plus the
/// orbit parameters it was built from, which the sample records carry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub intrinsics: Intrinsics,
    /// World-to-camera rotation, row-major; its rows are the camera's x (right), y (down) and
    /// z (forward) axes expressed in the world frame.
    pub rotation: [[f64; 3]; 3],
    pub translation: [f64; 3],
    pub position_world: [f64; 3],
    pub distance_m: f64,
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
    pub roll_deg: f64,
    pub look_at_offset: [f64; 3],
}

impl Camera {
    /// Places the camera on the orbit around `body_centre_world` (SMPL world frame, Y up) and
    /// aims it at the offset target.
    ///
    /// The unrolled basis keeps the world's up axis pointing up in the image: forward
    /// `z = normalize(target - position)`, right `x = normalize(z x Y)`, down `y = z x x`. Roll
    /// then turns the basis about z: a positive roll rotates the image content clockwise on
    /// screen (from +x toward +y, and y points down).
    pub fn look_at(
        intrinsics: Intrinsics,
        body_centre_world: [f64; 3],
        orbit: &Orbit,
    ) -> Result<Self, CameraError> {
        check_orbit(orbit)?;
        let centre = DVec3::from_array(body_centre_world);
        let (azimuth, elevation) = (
            orbit.azimuth_deg.to_radians(),
            orbit.elevation_deg.to_radians(),
        );
        let direction = DVec3::new(
            elevation.cos() * azimuth.sin(),
            elevation.sin(),
            elevation.cos() * azimuth.cos(),
        );
        let position = centre + orbit.distance_m * direction;
        let target = centre + DVec3::from_array(orbit.look_at_offset);

        let forward = (target - position).normalize_or_zero();
        let right_unnormalised = forward.cross(DVec3::Y);
        if forward == DVec3::ZERO || right_unnormalised.length() < PARALLEL_TO_UP_EPS {
            return Err(CameraError::DegenerateLookAt {
                elevation_deg: orbit.elevation_deg,
            });
        }
        let right = right_unnormalised.normalize();
        let down = forward.cross(right);

        let (sin_roll, cos_roll) = orbit.roll_deg.to_radians().sin_cos();
        let rolled_right = cos_roll * right - sin_roll * down;
        let rolled_down = sin_roll * right + cos_roll * down;

        let rotation = [
            rolled_right.to_array(),
            rolled_down.to_array(),
            forward.to_array(),
        ];
        let translation = (-DVec3::new(
            rolled_right.dot(position),
            rolled_down.dot(position),
            forward.dot(position),
        ))
        .to_array();
        Ok(Self {
            intrinsics,
            rotation,
            translation,
            position_world: position.to_array(),
            distance_m: orbit.distance_m,
            azimuth_deg: orbit.azimuth_deg,
            elevation_deg: orbit.elevation_deg,
            roll_deg: orbit.roll_deg,
            look_at_offset: orbit.look_at_offset,
        })
    }

    /// `R p + t`.
    pub fn world_to_camera(&self, p_world: [f64; 3]) -> [f64; 3] {
        let p = DVec3::from_array(p_world);
        let row = |i: usize| DVec3::from_array(self.rotation[i]).dot(p) + self.translation[i];
        [row(0), row(1), row(2)]
    }

    /// Projects a world point to pixels; `None` behind the camera.
    pub fn project_world(&self, p_world: [f64; 3]) -> Option<[f64; 2]> {
        self.intrinsics.project(self.world_to_camera(p_world))
    }
}

fn check_orbit(orbit: &Orbit) -> Result<(), CameraError> {
    let invalid = |field, expected, found: String| {
        Err(CameraError::InvalidOrbit {
            field,
            expected,
            found,
        })
    };
    if !(orbit.distance_m.is_finite() && orbit.distance_m > 0.0) {
        return invalid(
            "distance_m",
            "a positive finite distance",
            orbit.distance_m.to_string(),
        );
    }
    for (field, value) in [
        ("azimuth_deg", orbit.azimuth_deg),
        ("elevation_deg", orbit.elevation_deg),
        ("roll_deg", orbit.roll_deg),
    ] {
        if !value.is_finite() {
            return invalid(field, "a finite angle", value.to_string());
        }
    }
    if orbit.look_at_offset.iter().any(|c| !c.is_finite()) {
        return invalid(
            "look_at_offset",
            "three finite coordinates",
            format!("{:?}", orbit.look_at_offset),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const CENTRE: [f64; 3] = [0.1, 0.9, -0.2];

    fn orbit(azimuth_deg: f64, elevation_deg: f64, roll_deg: f64) -> Orbit {
        Orbit {
            distance_m: 3.0,
            azimuth_deg,
            elevation_deg,
            roll_deg,
            look_at_offset: [0.0; 3],
        }
    }

    fn camera(orbit: &Orbit) -> Camera {
        let k = Intrinsics::from_fov(90.0, 512, 512).unwrap();
        Camera::look_at(k, CENTRE, orbit).unwrap()
    }

    fn assert_close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }

    fn det(m: &[[f64; 3]; 3]) -> f64 {
        DVec3::from_array(m[0]).dot(DVec3::from_array(m[1]).cross(DVec3::from_array(m[2])))
    }

    #[test]
    fn rotation_is_proper_orthonormal_for_random_orbits() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..2000 {
            let o = Orbit {
                distance_m: rng.random_range(0.5..10.0),
                azimuth_deg: rng.random_range(-180.0..180.0),
                elevation_deg: rng.random_range(-85.0..85.0),
                roll_deg: rng.random_range(-180.0..180.0),
                look_at_offset: [
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                ],
            };
            let r = camera(&o).rotation;
            for i in 0..3 {
                for j in 0..3 {
                    let dot = DVec3::from_array(r[i]).dot(DVec3::from_array(r[j]));
                    assert_close(dot, if i == j { 1.0 } else { 0.0 });
                }
            }
            assert_close(det(&r), 1.0);
        }
    }

    #[test]
    fn target_projects_to_the_principal_point() {
        for (az, el, roll) in [(0.0, 0.0, 0.0), (37.0, 25.0, 0.0), (-120.0, -15.0, 8.0)] {
            let cam = camera(&orbit(az, el, roll));
            let [u, v] = cam.project_world(CENTRE).unwrap();
            assert_close(u, 256.0);
            assert_close(v, 256.0);
            assert_close(cam.world_to_camera(CENTRE)[2], 3.0);
            assert_eq!(cam.world_to_camera(cam.position_world), [0.0; 3]);
        }
        // With an offset the offset target, not the centre, lands on the principal point.
        let mut o = orbit(20.0, 10.0, 0.0);
        o.look_at_offset = [0.05, -0.08, 0.02];
        let cam = camera(&o);
        let target = [CENTRE[0] + 0.05, CENTRE[1] - 0.08, CENTRE[2] + 0.02];
        let [u, v] = cam.project_world(target).unwrap();
        assert_close(u, 256.0);
        assert_close(v, 256.0);
    }

    #[test]
    fn azimuth_and_elevation_follow_the_smpl_frame() {
        let front = camera(&orbit(0.0, 0.0, 0.0)).position_world;
        assert_close(front[0], CENTRE[0]);
        assert_close(front[1], CENTRE[1]);
        assert_close(front[2], CENTRE[2] + 3.0);
        let side = camera(&orbit(90.0, 0.0, 0.0)).position_world;
        assert_close(side[0], CENTRE[0] + 3.0);
        assert_close(side[2], CENTRE[2]);
        let above = camera(&orbit(0.0, 30.0, 0.0)).position_world;
        assert_close(above[1], CENTRE[1] + 3.0 * 0.5);
    }

    #[test]
    fn front_view_shows_the_bodys_left_on_the_image_right_and_up_as_up() {
        let cam = camera(&orbit(0.0, 0.0, 0.0));
        let left = [CENTRE[0] + 0.3, CENTRE[1], CENTRE[2]];
        let head = [CENTRE[0], CENTRE[1] + 0.3, CENTRE[2]];
        assert!(cam.project_world(left).unwrap()[0] > 256.0);
        assert!(cam.project_world(head).unwrap()[1] < 256.0);
    }

    #[test]
    fn positive_roll_turns_the_image_clockwise() {
        // A point to the image right (+x) moves down (+v) under a small positive roll.
        let unrolled = camera(&orbit(0.0, 0.0, 0.0));
        let rolled = camera(&orbit(0.0, 0.0, 10.0));
        let left = [CENTRE[0] + 0.3, CENTRE[1], CENTRE[2]];
        let [u0, v0] = unrolled.project_world(left).unwrap();
        let [u1, v1] = rolled.project_world(left).unwrap();
        let angle = (v1 - 256.0).atan2(u1 - 256.0) - (v0 - 256.0).atan2(u0 - 256.0);
        assert_close(angle.to_degrees(), 10.0);
    }

    #[test]
    fn straight_down_is_an_error_not_a_nan() {
        let k = Intrinsics::from_fov(60.0, 64, 64).unwrap();
        let err = Camera::look_at(k, CENTRE, &orbit(0.0, 90.0, 0.0)).unwrap_err();
        assert!(matches!(err, CameraError::DegenerateLookAt { .. }), "{err}");
        let mut bad = orbit(0.0, 0.0, 0.0);
        bad.distance_m = 0.0;
        let err = Camera::look_at(k, CENTRE, &bad).unwrap_err();
        assert!(err.to_string().contains("`distance_m`"), "{err}");
    }
}
