//! Labels derived from a rendered sample: the distortion image, tau, the body's box and which
//! joints are visible. Also the vertex-based figures that need no image (records-only mode).
//!
//! All of this is computed from the label targets (never from RGB), so it describes exactly the
//! surface seen through each pixel centre.

use pdhuman_camera::Intrinsics;

/// A joint hidden behind the body surface by more than this (metres) counts as occluded.
///
/// SMPL joints sit inside the body: the skin in front of a visible hip joint is about 10–12 cm
/// nearer the camera than the joint itself, a visible elbow about 4 cm. An arm or the torso in
/// front of a joint puts the surface 20 cm or more nearer. 0.15 m separates the two cases.
pub const JOINT_OCCLUSION_TOLERANCE_M: f64 = 0.15;

/// How far (pixels) from a joint's projection the depth test looks for body pixels. A joint
/// near the silhouette's edge may project a pixel or two outside the mask.
pub const JOINT_MASK_RADIUS_PX: i64 = 2;

/// The distortion image: `T_z / z` on body pixels (z > 0), 0 on background.
///
/// Computed in f64 and rounded once to f32, so each pixel is the correctly rounded quotient.
pub fn distortion_image(depth: &[f32], t_z: f64) -> Vec<f32> {
    depth
        .iter()
        .map(|&z| {
            if z > 0.0 {
                (t_z / f64::from(z)) as f32
            } else {
                0.0
            }
        })
        .collect()
}

/// tau: the largest value of the distortion image (0 for an empty image).
pub fn tau(distortion: &[f32]) -> f32 {
    distortion.iter().copied().fold(0.0, f32::max)
}

/// The tight box `[x, y, w, h]` (pixel edges, contract convention) of body pixels, or `None`
/// when no pixel shows the body.
pub fn body_bbox(depth: &[f32], width: u32) -> Option<[f64; 4]> {
    let width = width as usize;
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, _) in depth.iter().enumerate().filter(|(_, z)| **z > 0.0) {
        let (x, y) = (i % width, i / width);
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x + 1);
        y1 = y1.max(y + 1);
    }
    (x0 != usize::MAX).then(|| [x0 as f64, y0 as f64, (x1 - x0) as f64, (y1 - y0) as f64])
}

/// Whether a camera-frame point projects inside the image.
pub fn in_frame(intrinsics: &Intrinsics, p_cam: [f64; 3]) -> Option<[f64; 2]> {
    intrinsics.project(p_cam).filter(|&[u, v]| {
        (0.0..f64::from(intrinsics.width)).contains(&u)
            && (0.0..f64::from(intrinsics.height)).contains(&v)
    })
}

/// Per joint: inside the image and not hidden behind the body. A joint is visible when some body
/// pixel within [`JOINT_MASK_RADIUS_PX`] of its projection has a surface depth no more than
/// [`JOINT_OCCLUSION_TOLERANCE_M`] in front of the joint.
pub fn joints_visible(
    joints_cam: &[[f64; 3]],
    intrinsics: &Intrinsics,
    depth: &[f32],
) -> Vec<bool> {
    let (w, h) = (i64::from(intrinsics.width), i64::from(intrinsics.height));
    joints_cam
        .iter()
        .map(|&joint| {
            let Some([u, v]) = in_frame(intrinsics, joint) else {
                return false;
            };
            let (col, row) = (u.floor() as i64, v.floor() as i64);
            let r = JOINT_MASK_RADIUS_PX;
            (row - r..=row + r).filter(|y| (0..h).contains(y)).any(|y| {
                (col - r..=col + r).filter(|x| (0..w).contains(x)).any(|x| {
                    let z = f64::from(depth[(y * w + x) as usize]);
                    z > 0.0 && z >= joint[2] - JOINT_OCCLUSION_TOLERANCE_M
                })
            })
        })
        .collect()
}

/// Figures computed from the posed vertices alone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VertexFigures {
    /// Largest `T_z / z` over vertices in front of the camera (0 if none).
    pub tau_vertices: f64,
    /// Smallest vertex z (may be negative when part of the body is behind the camera).
    pub min_depth_m: f64,
    /// Fraction of vertices in front of the near plane that project inside the image.
    pub visible_vertex_fraction: f64,
    /// Tight box of the projections of the in-frame vertices, clipped to the image.
    pub projected_bbox: Option<[f64; 4]>,
}

/// Computes [`VertexFigures`] for vertices in the camera frame.
pub fn vertex_figures(
    vertices_cam: &[[f64; 3]],
    intrinsics: &Intrinsics,
    t_z: f64,
    near_m: f64,
) -> VertexFigures {
    let mut tau_vertices: f64 = 0.0;
    let mut min_depth_m = f64::INFINITY;
    let mut inside = 0usize;
    let (mut u0, mut v0, mut u1, mut v1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for &p in vertices_cam {
        min_depth_m = min_depth_m.min(p[2]);
        if p[2] > 0.0 {
            tau_vertices = tau_vertices.max(t_z / p[2]);
        }
        if p[2] < near_m {
            continue;
        }
        if let Some([u, v]) = in_frame(intrinsics, p) {
            inside += 1;
            u0 = u0.min(u);
            v0 = v0.min(v);
            u1 = u1.max(u);
            v1 = v1.max(v);
        }
    }
    VertexFigures {
        tau_vertices,
        min_depth_m,
        visible_vertex_fraction: inside as f64 / vertices_cam.len().max(1) as f64,
        projected_bbox: (inside > 0).then_some([u0, v0, u1 - u0, v1 - v0]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn intrinsics(w: u32, h: u32, f: f64) -> Intrinsics {
        Intrinsics {
            fx: f,
            fy: f,
            cx: f64::from(w) / 2.0,
            cy: f64::from(h) / 2.0,
            width: w,
            height: h,
        }
    }

    #[test]
    fn distortion_is_tz_over_z_and_zero_on_background() {
        let d = distortion_image(&[0.0, 2.0, 0.5, 4.0], 2.0);
        assert_eq!(d, vec![0.0, 1.0, 4.0, 0.5]);
        assert_eq!(tau(&d), 4.0);
        assert_eq!(tau(&[0.0; 4]), 0.0);
    }

    #[test]
    fn bbox_uses_pixel_edges() {
        // 4x3 image with body pixels at (1,0) and (2,2).
        let mut depth = vec![0.0f32; 12];
        depth[1] = 1.0;
        depth[2 * 4 + 2] = 1.0;
        assert_eq!(body_bbox(&depth, 4), Some([1.0, 0.0, 2.0, 3.0]));
        assert_eq!(body_bbox(&[0.0; 12], 4), None);
    }

    #[test]
    fn joint_visibility_uses_depth_and_frame() {
        let k = intrinsics(8, 8, 8.0);
        // Surface at z = 1 everywhere on the left half, background on the right.
        let depth: Vec<f32> = (0..64).map(|i| if i % 8 < 4 { 1.0 } else { 0.0 }).collect();
        let joints = [
            [-0.25, 0.0, 1.05], // projects to (2, 4): surface 5 cm in front: visible
            [-0.25, 0.0, 1.5],  // same pixel, 50 cm behind the surface: occluded
            [0.3, 0.0, 1.0],    // projects to (6.4, 4): no body pixel within 2 px: not visible
            [2.0, 0.0, 1.0],    // outside the image
            [0.0, 0.0, -1.0],   // behind the camera
        ];
        assert_eq!(
            joints_visible(&joints, &k, &depth),
            vec![true, false, false, false, false]
        );
    }

    #[test]
    fn vertex_figures_closed_form() {
        let k = intrinsics(10, 10, 10.0);
        let verts = [
            [0.0, 0.0, 2.0],
            [0.1, 0.1, 1.0],
            [10.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        let f = vertex_figures(&verts, &k, 2.0, 0.01);
        assert_eq!(f.tau_vertices, 2.0); // T_z / z_min over z > 0
        assert_eq!(f.min_depth_m, -1.0);
        assert_eq!(f.visible_vertex_fraction, 0.5); // two of four vertices are in frame
        assert_eq!(f.projected_bbox, Some([5.0, 5.0, 1.0, 1.0])); // (5,5) and (6,6)
    }
}
