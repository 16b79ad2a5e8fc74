//! Cameras for PDHuman: pinhole intrinsics in the dataset contract's pixel convention, look-at
//! cameras on a sphere around the body, the dolly-zoom sampler of the Zolly paper (Sup. Mat. A.1)
//! and the weak-perspective crop parameters that HMR-style training pipelines consume.
//!
//! Conventions (the contract's section 2): world frame = SMPL's (Y up, the body faces +Z, its left
//! at +X); camera frame = OpenCV (x right, y down, z forward) with `X_cam = R X_world + t`; pixel
//! (col i, row j) has its centre at (i + 0.5, j + 0.5). Angles are degrees at the API, radians only
//! inside functions. Everything is `f64`.

mod camera;
mod density;
mod error;
mod intrinsics;
mod sampler;
mod weak;

pub use camera::{Camera, Orbit};
pub use density::{Density, Shape};
pub use error::{CameraError, RangeError};
pub use intrinsics::Intrinsics;
pub use sampler::{BodyExtent, CameraRanges, CameraSampler, Framing, MAX_DRAWS, SampledCamera};
pub use weak::{CROP_SIZE_PX, CropBox, DEFAULT_CROP_SCALE, WeakPerspective};
