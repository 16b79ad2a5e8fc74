//! Small f64 rotation toolkit: row-major 3x3 matrices, axis-angle (Rodrigues) in both directions,
//! the crate's Euler convention and the shortest rotation between two directions.
//!
//! Matrices stay row-major arrays, whose exact conventions (and arithmetic order) the crate relies
//! on; vector arithmetic is glam's `DVec3`.

use glam::DVec3;

/// A rotation matrix, row-major: `m[row][col]`, acting on column vectors (`v' = m v`).
pub type Mat3 = [[f64; 3]; 3];

pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

pub fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, cell) in row.iter_mut().enumerate() {
            *cell = (0..3).map(|k| a[r][k] * b[k][c]).sum();
        }
    }
    out
}

pub fn transpose(m: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (r, row) in m.iter().enumerate() {
        for (c, value) in row.iter().enumerate() {
            out[c][r] = *value;
        }
    }
    out
}

pub fn apply(m: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// `v / |v|`, or `None` for a (near-)zero vector, which has no direction. Divides by the length
/// (glam's `normalize` multiplies by its reciprocal, which rounds differently).
pub fn normalized(v: DVec3) -> Option<DVec3> {
    let n = v.length();
    (n > 1e-12).then(|| v / n)
}

/// Rotation by `angle` radians about the unit `axis` (Rodrigues' formula).
pub fn about_axis(axis: DVec3, angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let [x, y, z] = axis.to_array();
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

/// Axis-angle vector (direction = axis, length = angle in radians) to a matrix.
pub fn from_axis_angle(v: [f64; 3]) -> Mat3 {
    let v = DVec3::from(v);
    match normalized(v) {
        Some(axis) => about_axis(axis, v.length()),
        None => IDENTITY,
    }
}

/// Matrix to axis-angle with the angle in [0, pi]. Goes through a unit quaternion (Shepperd's
/// branch choice) so that angles near pi, where the skew part of the matrix vanishes, stay exact.
pub fn to_axis_angle(m: &Mat3) -> [f64; 3] {
    let trace = m[0][0] + m[1][1] + m[2][2];
    // (w, x, y, z), computed from the largest of the four diagonal combinations for stability.
    let q = if trace > m[0][0].max(m[1][1]).max(m[2][2]) {
        let s = (1.0 + trace).sqrt() * 2.0;
        [
            0.25 * s,
            (m[2][1] - m[1][2]) / s,
            (m[0][2] - m[2][0]) / s,
            (m[1][0] - m[0][1]) / s,
        ]
    } else if m[0][0] >= m[1][1] && m[0][0] >= m[2][2] {
        let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
        [
            (m[2][1] - m[1][2]) / s,
            0.25 * s,
            (m[0][1] + m[1][0]) / s,
            (m[0][2] + m[2][0]) / s,
        ]
    } else if m[1][1] >= m[2][2] {
        let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
        [
            (m[0][2] - m[2][0]) / s,
            (m[0][1] + m[1][0]) / s,
            0.25 * s,
            (m[1][2] + m[2][1]) / s,
        ]
    } else {
        let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
        [
            (m[1][0] - m[0][1]) / s,
            (m[0][2] + m[2][0]) / s,
            (m[1][2] + m[2][1]) / s,
            0.25 * s,
        ]
    };
    // q and -q are the same rotation; w >= 0 picks the angle in [0, pi].
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    let (w, v) = (q[0] * sign, [q[1] * sign, q[2] * sign, q[3] * sign]);
    let sin_half = DVec3::from(v).length();
    if sin_half < 1e-15 {
        return [0.0; 3];
    }
    let angle = 2.0 * sin_half.atan2(w);
    v.map(|c| c / sin_half * angle)
}

pub fn rot_x(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

pub fn rot_y(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

pub fn rot_z(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// The crate's Euler convention, angles `[x, y, z]` in degrees: `R = Rz(z) · Ry(y) · Rx(x)`, i.e. a
/// vector is turned about the parent's fixed X axis first, then Y, then Z. See docs/POSES.md for why
/// this order reads well for SMPL limbs.
pub fn from_euler_deg(e: [f64; 3]) -> Mat3 {
    let [x, y, z] = e.map(f64::to_radians);
    mul(&rot_z(z), &mul(&rot_y(y), &rot_x(x)))
}

/// The shortest rotation that turns unit vector `from` into unit vector `to`. Antiparallel inputs
/// turn by pi about any axis perpendicular to `from`.
pub fn between(from: DVec3, to: DVec3) -> Mat3 {
    let c = from.dot(to).clamp(-1.0, 1.0);
    match normalized(from.cross(to)) {
        Some(axis) => about_axis(axis, c.acos()),
        None if c > 0.0 => IDENTITY,
        None => {
            let helper = if from.x.abs() < 0.9 {
                DVec3::X
            } else {
                DVec3::Y
            };
            let axis = normalized(from.cross(helper)).unwrap_or(DVec3::Z);
            about_axis(axis, std::f64::consts::PI)
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn assert_mat_close(a: &Mat3, b: &Mat3, tol: f64) {
        for r in 0..3 {
            for c in 0..3 {
                assert!(
                    (a[r][c] - b[r][c]).abs() < tol,
                    "matrices differ at [{r}][{c}]: {a:?} vs {b:?}"
                );
            }
        }
    }

    #[test]
    fn elementary_rotations_turn_axes_right_handedly() {
        let quarter = std::f64::consts::FRAC_PI_2;
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12);
        assert!(close(
            apply(&rot_x(quarter), [0.0, 1.0, 0.0]),
            [0.0, 0.0, 1.0]
        ));
        assert!(close(
            apply(&rot_y(quarter), [0.0, 0.0, 1.0]),
            [1.0, 0.0, 0.0]
        ));
        assert!(close(
            apply(&rot_z(quarter), [1.0, 0.0, 0.0]),
            [0.0, 1.0, 0.0]
        ));
    }

    #[test]
    fn axis_angle_round_trips_including_near_pi() {
        let cases = [
            [0.3, -0.2, 0.1],
            [0.0, 0.0, 0.0],
            [1e-9, 0.0, 0.0],
            [0.0, std::f64::consts::PI - 1e-7, 0.0],
            [2.0, 1.0, -1.5],
        ];
        for v in cases {
            let m = from_axis_angle(v);
            let back = to_axis_angle(&m);
            assert_mat_close(&from_axis_angle(back), &m, 1e-9);
            if DVec3::from(v).length() < std::f64::consts::PI {
                for i in 0..3 {
                    assert!((back[i] - v[i]).abs() < 1e-6, "{v:?} -> {back:?}");
                }
            }
        }
    }

    #[test]
    fn euler_order_is_x_then_y_then_z() {
        // Independent closed form: x = 90 then z = 90 takes +Y to +Z (by X) and keeps it there (Z).
        let m = from_euler_deg([90.0, 0.0, 90.0]);
        let v = apply(&m, [0.0, 1.0, 0.0]);
        assert!((v[2] - 1.0).abs() < 1e-12, "{v:?}");
        // y = 90 then z = 90: +X goes to -Z (by Y), which Z leaves alone.
        let v = apply(&from_euler_deg([0.0, 90.0, 90.0]), [1.0, 0.0, 0.0]);
        assert!((v[2] + 1.0).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn between_maps_from_onto_to() {
        let pairs = [
            ([1.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
            ([0.0, 1.0, 0.0], [0.0, 1.0, 0.0]),
            ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]),
        ];
        for (from, to) in pairs {
            let v = apply(&between(from.into(), to.into()), from);
            assert!(
                (0..3).all(|i| (v[i] - to[i]).abs() < 1e-12),
                "{v:?} vs {to:?}"
            );
        }
    }
}
