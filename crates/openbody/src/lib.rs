//! The open default body: an SMPL-format body model built from the CC0 MakeHuman data shipped in the
//! `anny==0.6.2` wheel, so pdhuman runs without the licensed SMPL model.
//!
//! [`AnnyModel`] is a Rust port of the default `anny.Anny()` forward pass; the SMPL conversion (frame,
//! T-pose template, 24 joints, merged weights, joint regressor, PCA shape space) is described in
//! `docs/OPEN_BODY.md`.

mod anny;
mod cached;
mod error;
mod obj;
mod phenotype;
mod rig;
mod shapes;
mod topology;
mod wheel;

pub use anny::{AnnyModel, PosedBody, RestBody, nearest_rotation};
pub use error::OpenBodyError;
pub use phenotype::Phenotype;
pub use topology::Topology;
pub use wheel::{ANNY_VERSION, WHEEL_FILE_NAME, Wheel};
