use thiserror::Error;

/// Everything that can go wrong when building or sampling a camera. Each message names the
/// quantity (with the recipe key where one exists), what was expected and what was found.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CameraError {
    #[error("field of view: expected a finite angle in (0, 180) degrees, found {fov_deg}")]
    InvalidFov { fov_deg: f64 },

    #[error("image size: expected width and height of at least 1 pixel, found {width}x{height}")]
    InvalidImageSize { width: u32, height: u32 },

    #[error(transparent)]
    InvalidRange(#[from] RangeError),

    #[error("body extent `{field}`: expected {expected}, found {found}")]
    InvalidBody {
        field: &'static str,
        expected: &'static str,
        found: String,
    },

    /// The drawn ranges cannot produce a value inside the filter (`distance_m` when the fill is
    /// drawn, `fill` when the distance is) for this body, or do so so rarely that `draws`
    /// attempts all failed.
    #[error(
        "no camera inside distance_m [{}, {}] m and fill [{}, {}] after {draws} draws \
         (framing {framing:?}): a body of bounding radius {radius_m} m at fov_deg [{}, {}] \
         reaches only [{reachable_min:.4}, {reachable_max:.4}] of the filtered one; widen \
         `distance_m`, `fill` or `fov_deg`",
        distance_m[0], distance_m[1], fill[0], fill[1], fov_deg[0], fov_deg[1]
    )]
    IncompatibleRanges {
        draws: u32,
        radius_m: f64,
        framing: crate::Framing,
        fov_deg: [f64; 2],
        fill: [f64; 2],
        distance_m: [f64; 2],
        reachable_min: f64,
        reachable_max: f64,
    },

    /// The optical axis is parallel to the world's up axis, so "up" cannot fix the roll.
    #[error(
        "look-at: the viewing direction is parallel to the world up axis (elevation \
         {elevation_deg} degrees); expected an elevation strictly inside (-90, 90)"
    )]
    DegenerateLookAt { elevation_deg: f64 },

    #[error("camera orbit `{field}`: expected {expected}, found {found}")]
    InvalidOrbit {
        field: &'static str,
        expected: &'static str,
        found: String,
    },

    #[error("weak perspective `{field}`: expected {expected}, found {found}")]
    InvalidWeakPerspective {
        field: &'static str,
        expected: &'static str,
        found: String,
    },
}

/// A sampler range (named by its recipe key in `[camera]`) that is unusable; the recipe crate
/// adds the file and table to it.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("camera range `{field}`: expected {expected}, found {found}")]
pub struct RangeError {
    pub field: &'static str,
    pub expected: &'static str,
    pub found: String,
}
