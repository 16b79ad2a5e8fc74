//! The pdhuman generator: everything between a recipe and a finished dataset directory, written
//! in the format of `pdhuman-format`.
//!
//! Sample `i` of a split is a pure function of `(master seed, split, i)` and the inputs named in
//! `dataset.json`; see [`seed::sample_seed`].

pub mod appearance;
pub mod dressing;
pub mod garment_report;
pub mod generate;
pub mod labels;
pub mod occlusion;
pub mod poses;
pub mod progress;
pub mod sample;
pub mod scene;
pub mod seed;
