use serde::Serialize;

use crate::CameraError;

/// Pinhole intrinsics in the contract's continuous pixel convention: the image's top-left corner
/// is (0, 0), pixel (col i, row j) covers [i, i+1) x [j, j+1) and has its centre at
/// (i + 0.5, j + 0.5). A camera-frame point projects to `(fx X/Z + cx, fy Y/Z + cy)`; OpenCV's
/// integer-centre convention is this minus 0.5.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

impl Intrinsics {
    /// Square pixels with the focal length set by the *horizontal* field of view,
    /// `f = (W/2) / tan(fov/2)`, and the principal point at the image centre (W/2, H/2). PDHuman
    /// images are square, so the horizontal and vertical FoV coincide there.
    pub fn from_fov(fov_deg: f64, width: u32, height: u32) -> Result<Self, CameraError> {
        if !(fov_deg.is_finite() && fov_deg > 0.0 && fov_deg < 180.0) {
            return Err(CameraError::InvalidFov { fov_deg });
        }
        if width == 0 || height == 0 {
            return Err(CameraError::InvalidImageSize { width, height });
        }
        let half_width = f64::from(width) / 2.0;
        let focal = half_width / (fov_deg.to_radians() / 2.0).tan();
        Ok(Self {
            fx: focal,
            fy: focal,
            cx: half_width,
            cy: f64::from(height) / 2.0,
            width,
            height,
        })
    }

    /// `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`, row-major.
    pub fn k_matrix(&self) -> [[f64; 3]; 3] {
        [
            [self.fx, 0.0, self.cx],
            [0.0, self.fy, self.cy],
            [0.0, 0.0, 1.0],
        ]
    }

    /// The horizontal field of view in degrees, `2 atan(W / (2 fx))`: the inverse of
    /// [`Intrinsics::from_fov`] when the principal point is centred.
    pub fn fov_deg(&self) -> f64 {
        (2.0 * (f64::from(self.width) / (2.0 * self.fx)).atan()).to_degrees()
    }

    /// Projects a camera-frame point to pixels; `None` for points on or behind the camera plane
    /// (Z <= 0), where the pinhole model has no image.
    pub fn project(&self, p_cam: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y, z] = p_cam;
        (z > 0.0).then(|| [self.fx * x / z + self.cx, self.fy * y / z + self.cy])
    }

    /// The camera-frame ray through pixel position (u, v), scaled so that its z component is 1:
    /// `depth * ray` is the point at that depth, which is what depth-image consumers need.
    pub fn unproject_ray(&self, u: f64, v: f64) -> [f64; 3] {
        [(u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b} (tolerance {tol})");
    }

    #[test]
    fn focal_follows_the_horizontal_fov() {
        // 90 degrees: tan(45) = 1, so f = W/2.
        let k = Intrinsics::from_fov(90.0, 512, 512).unwrap();
        assert_close(k.fx, 256.0, 1e-12);
        assert_eq!((k.cx, k.cy), (256.0, 256.0));
        // 60 degrees on 128 px: f = 64 / tan(30) = 64 sqrt(3).
        let k = Intrinsics::from_fov(60.0, 128, 96).unwrap();
        assert_close(k.fx, 64.0 * 3f64.sqrt(), 1e-12);
        assert_eq!(k.fx, k.fy);
        assert_eq!((k.cx, k.cy), (64.0, 48.0));
        assert_eq!(
            k.k_matrix(),
            [[k.fx, 0.0, 64.0], [0.0, k.fy, 48.0], [0.0, 0.0, 1.0]]
        );
    }

    #[test]
    fn fov_focal_round_trip() {
        for fov in [10.0, 37.5, 98.6, 140.0, 179.0] {
            let k = Intrinsics::from_fov(fov, 512, 512).unwrap();
            assert_close(k.fov_deg(), fov, 1e-9);
        }
    }

    #[test]
    fn optical_axis_hits_the_principal_point() {
        let k = Intrinsics::from_fov(75.0, 640, 480).unwrap();
        assert_eq!(k.project([0.0, 0.0, 3.7]), Some([320.0, 240.0]));
        // The centre of pixel (319, 239) is half a pixel up-left of the principal point.
        let ray = k.unproject_ray(319.5, 239.5);
        assert_close(ray[0], -0.5 / k.fx, 1e-15);
        assert_close(ray[1], -0.5 / k.fy, 1e-15);
    }

    #[test]
    fn project_unproject_round_trip() {
        let k = Intrinsics::from_fov(120.0, 512, 384).unwrap();
        for &(u, v, depth) in &[(0.0, 0.0, 0.3), (511.5, 10.25, 2.0), (100.0, 383.9, 9.5)] {
            let ray = k.unproject_ray(u, v);
            let p = [ray[0] * depth, ray[1] * depth, ray[2] * depth];
            let [u2, v2] = k.project(p).unwrap();
            assert_close(u2, u, 1e-9);
            assert_close(v2, v, 1e-9);
        }
    }

    #[test]
    fn points_behind_the_camera_do_not_project() {
        let k = Intrinsics::from_fov(60.0, 64, 64).unwrap();
        assert_eq!(k.project([0.1, 0.1, 0.0]), None);
        assert_eq!(k.project([0.1, 0.1, -1.0]), None);
    }

    #[test]
    fn invalid_fov_and_size_are_errors() {
        for fov in [0.0, 180.0, -5.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                Intrinsics::from_fov(fov, 64, 64),
                Err(CameraError::InvalidFov { .. })
            ));
        }
        let err = Intrinsics::from_fov(60.0, 0, 64).unwrap_err();
        assert_eq!(
            err.to_string(),
            "image size: expected width and height of at least 1 pixel, found 0x64"
        );
    }
}
