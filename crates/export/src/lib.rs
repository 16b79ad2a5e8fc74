//! For the people who use a pdhuman dataset: a contact sheet of samples, plots of the dataset's
//! statistics, and exports to the formats training and viewing tools read (WebDataset tar shards,
//! COCO person keypoints, a glTF scene of one sample's body and camera).
//!
//! Everything reads a finished dataset directory through the contract (`docs/FORMAT.md`) and
//! writes deterministic bytes: the same dataset gives the same files.

pub mod coco;
pub mod draw;
mod error;
pub mod glb;
pub mod plots;
pub mod preview;
pub mod source;
pub mod wear;
pub mod webdataset;

pub use error::ExportError;
