//! The checker's own camera math: projection in the contract's pixel convention, the look-at
//! basis, the weak-perspective error bound and Zolly's crop intrinsics. Written from the contract,
//! not shared with the generator's camera crate.

use glam::DVec3;

use crate::raycast::Intrinsics;

pub type Mat3 = [[f64; 3]; 3];

pub fn mat_vec(m: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

pub fn transpose(m: &Mat3) -> Mat3 {
    [0, 1, 2].map(|i| [m[0][i], m[1][i], m[2][i]])
}

pub fn det(m: &Mat3) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Largest absolute entry of `R R^T - I`.
pub fn orthonormality_error(r: &Mat3) -> f64 {
    let rrt = mat_mul(r, &transpose(r));
    let mut worst: f64 = 0.0;
    for (i, row) in rrt.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            worst = worst.max((v - if i == j { 1.0 } else { 0.0 }).abs());
        }
    }
    worst
}

/// The intrinsics of a 3x3 K (zero skew assumed; the camera check verifies it).
pub fn intrinsics_of(k: &Mat3) -> Intrinsics {
    Intrinsics {
        fx: k[0][0],
        fy: k[1][1],
        cx: k[0][2],
        cy: k[1][2],
    }
}

/// The focal length that gives a horizontal field of view `fov_deg` on an image `width` wide:
/// `f = (W/2) / tan(fov/2)`.
pub fn focal_from_fov(fov_deg: f64, width: u32) -> f64 {
    f64::from(width) / 2.0 / (fov_deg.to_radians() / 2.0).tan()
}

/// `(fx X/Z + cx, fy Y/Z + cy)`; `None` at or behind the camera plane.
pub fn project(k: &Intrinsics, p: [f64; 3]) -> Option<[f64; 2]> {
    (p[2] > 0.0).then(|| [k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy])
}

/// Whether continuous pixel coordinates lie inside a `width x height` image.
pub fn in_image([u, v]: [f64; 2], [width, height]: [u32; 2]) -> bool {
    (0.0..f64::from(width)).contains(&u) && (0.0..f64::from(height)).contains(&v)
}

/// The world-to-camera rotation of a camera at `position` aimed at `target` with SMPL's Y up,
/// rolled by `roll_deg` about the optical axis (positive turns the image content clockwise).
/// Rows are the camera's right, down and forward axes in world coordinates.
pub fn look_at_rotation(position: [f64; 3], target: [f64; 3], roll_deg: f64) -> Mat3 {
    // `v / v.length()` rather than glam's `normalize` (a multiply by the reciprocal), so the axes
    // keep the rounding the checker was validated with.
    let direction = DVec3::from(target) - DVec3::from(position);
    let forward = direction / direction.length();
    let across = forward.cross(DVec3::Y);
    let right = across / across.length();
    let down = forward.cross(right);
    let (s, c) = roll_deg.to_radians().sin_cos();
    let rolled_right = c * right - s * down;
    let rolled_down = s * right + c * down;
    [rolled_right, rolled_down, forward].map(|axis| axis.to_array())
}

/// Where a camera at `distance` from `centre` sits for an azimuth (0 = in front of the body on
/// +Z, positive toward +X) and an elevation (positive = above).
pub fn orbit_position(
    centre: [f64; 3],
    distance: f64,
    azimuth_deg: f64,
    elevation_deg: f64,
) -> [f64; 3] {
    let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    let dir = [e.cos() * a.sin(), e.sin(), e.cos() * a.cos()];
    [0, 1, 2].map(|k| centre[k] + distance * dir[k])
}

/// The square crop `[x, y, size]` around a box `[x, y, w, h]`: same centre, side `max(w, h)`
/// (what Zolly's loader does to `bbox_xywh`).
pub fn square_crop([x, y, w, h]: [f64; 4]) -> [f64; 3] {
    let size = w.max(h);
    [x + w / 2.0 - size / 2.0, y + h / 2.0 - size / 2.0, size]
}

/// The weak-perspective image of a camera-frame point in full-image pixels for the crop
/// `[x, y, size]`: `c + (size/2) s (X + t)`.
pub fn weak_project(crop: [f64; 3], s: f64, t: [f64; 2], p: [f64; 3]) -> [f64; 2] {
    let half = crop[2] / 2.0;
    [
        crop[0] + half + half * s * (p[0] + t[0]),
        crop[1] + half + half * s * (p[1] + t[1]),
    ]
}

/// The largest distance between the weak-perspective and the perspective image of a point at
/// depth `z` when the weak model is exact at depth `t_z`: the weak image's offset from the
/// principal point times `|z - t_z| / z`. (Perspective offset = weak offset * t_z / z.)
pub fn weak_perspective_error_bound(weak: [f64; 2], principal: [f64; 2], z: f64, t_z: f64) -> f64 {
    let offset = ((weak[0] - principal[0]).powi(2) + (weak[1] - principal[1]).powi(2)).sqrt();
    offset * (z - t_z).abs() / z
}

/// Zolly's `render_gt_iuvd_real`: the full-image intrinsics mapped into the `res x res` crop of
/// the square box with centre `centre` and side `scale`:
/// `f' = f / scale * res`, `c' = res/2 - res (c_box - c_img) / scale`.
pub fn zolly_crop_intrinsics(k: &Intrinsics, centre: [f64; 2], scale: f64, res: u32) -> Intrinsics {
    let r = f64::from(res);
    Intrinsics {
        fx: k.fx / scale * r,
        fy: k.fy / scale * r,
        cx: r / 2.0 - r * (centre[0] - k.cx) / scale,
        cy: r / 2.0 - r * (centre[1] - k.cy) / scale,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b}");
    }

    #[test]
    fn focal_from_fov_closed_forms() {
        close(focal_from_fov(90.0, 512), 256.0, 1e-9); // tan 45 = 1
        close(focal_from_fov(60.0, 512), 256.0 * 3f64.sqrt(), 1e-9); // tan 30 = 1/sqrt 3
    }

    #[test]
    fn projection_uses_continuous_pixel_centres() {
        let k = Intrinsics {
            fx: 100.0,
            fy: 100.0,
            cx: 64.0,
            cy: 64.0,
        };
        assert_eq!(project(&k, [0.0, 0.0, 2.0]), Some([64.0, 64.0]));
        assert_eq!(project(&k, [0.2, -0.1, 2.0]), Some([74.0, 59.0]));
        assert_eq!(project(&k, [0.2, -0.1, 0.0]), None);
        assert!(in_image([0.0, 127.999], [128, 128]));
        assert!(!in_image([128.0, 3.0], [128, 128]));
    }

    #[test]
    fn look_at_from_the_front_maps_the_body_left_to_image_right() {
        // Camera on +Z looking at the origin: right = +X, down = -Y, forward = -Z.
        let r = look_at_rotation([0.0, 0.0, 3.0], [0.0; 3], 0.0);
        assert_eq!(r, [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]);
        close(det(&r), 1.0, 1e-15);
        // 90 degrees of roll turns right into down: the right axis becomes -down.
        let rolled = look_at_rotation([0.0, 0.0, 3.0], [0.0; 3], 90.0);
        for k in 0..3 {
            close(rolled[0][k], -r[1][k], 1e-15);
            close(rolled[1][k], r[0][k], 1e-15);
        }
        assert!(orthonormality_error(&rolled) < 1e-15);
        let p = orbit_position([1.0, 0.0, 0.0], 2.0, 90.0, 0.0);
        close(p[0], 3.0, 1e-12);
        close(p[2], 0.0, 1e-12);
    }

    #[test]
    fn weak_perspective_error_bound_is_attained() {
        let k = Intrinsics {
            fx: 200.0,
            fy: 200.0,
            cx: 256.0,
            cy: 256.0,
        };
        let (t_z, crop) = (2.0, [100.0, 120.0, 300.0]);
        // s and t that make the weak camera exact at depth t_z (contract section 3).
        let centre = [crop[0] + crop[2] / 2.0, crop[1] + crop[2] / 2.0];
        let s = 2.0 * k.fx / (crop[2] * t_z);
        let t = [
            (k.cx - centre[0]) * t_z / k.fx,
            (k.cy - centre[1]) * t_z / k.fy,
        ];
        let p = [0.3, -0.4, 1.5];
        let weak = weak_project(crop, s, t, p);
        let persp = project(&k, p).unwrap();
        let error = ((weak[0] - persp[0]).powi(2) + (weak[1] - persp[1]).powi(2)).sqrt();
        close(
            error,
            weak_perspective_error_bound(weak, [k.cx, k.cy], p[2], t_z),
            1e-9,
        );
        let on_plane = [0.3, -0.4, t_z];
        let w = weak_project(crop, s, t, on_plane);
        let q = project(&k, on_plane).unwrap();
        close(w[0], q[0], 1e-9);
        close(w[1], q[1], 1e-9);
    }

    #[test]
    fn zolly_crop_maps_the_box_onto_the_crop() {
        let k = Intrinsics {
            fx: 300.0,
            fy: 300.0,
            cx: 256.0,
            cy: 256.0,
        };
        let crop = square_crop([100.0, 50.0, 80.0, 200.0]);
        assert_eq!(crop, [40.0, 50.0, 200.0]);
        let centre = [crop[0] + crop[2] / 2.0, crop[1] + crop[2] / 2.0];
        let kc = zolly_crop_intrinsics(&k, centre, crop[2], 56);
        // A point that projects to the box's top-left corner lands on the crop's (0, 0), and
        // one at the box centre on (28, 28).
        let z = 2.0;
        let at = |u: f64, v: f64| [(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z];
        let corner = project(&kc, at(40.0, 50.0)).unwrap();
        close(corner[0], 0.0, 1e-9);
        close(corner[1], 0.0, 1e-9);
        let mid = project(&kc, at(140.0, 150.0)).unwrap();
        close(mid[0], 28.0, 1e-9);
        close(mid[1], 28.0, 1e-9);
        close(kc.fx, 300.0 * 56.0 / 200.0, 1e-12);
    }
}
