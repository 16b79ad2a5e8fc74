//! The pdhuman generator: everything between a recipe and a finished dataset directory.
//!
//! Sample `i` of a split is a pure function of `(master seed, split, i)` and the inputs named in
//! `dataset.json`; see [`seed::sample_seed`]. Files are encoded in memory and written atomically
//! ([`files::write_atomic`]) so an interrupted run never leaves a half-written file under its final
//! name.

pub mod appearance;
pub mod files;
pub mod finish;
pub mod generate;
pub mod humandata;
pub mod journal;
pub mod labels;
pub mod layout;
pub mod manifest;
pub mod merge;
pub mod progress;
pub mod protocols;
pub mod record;
pub mod sample;
pub mod scene;
pub mod seed;
pub mod stats;
