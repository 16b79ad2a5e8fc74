//! The pdhuman dataset format (docs/FORMAT.md): where every file of a dataset directory lives,
//! what its records and `dataset.json` hold, and the files derived from them (protocols,
//! HumanData, statistics, merged shards).
//!
//! This crate reads and writes the format and nothing else: it knows no renderer, sampler or
//! recipe, so a reader of datasets (`pdhuman-export`) builds without a GPU stack. The record's
//! clothing vocabulary ([`record::Outfit`], [`record::Garment`], [`record::FabricRecord`]) lives
//! here, as the record's own plain types: the generator draws them and converts them to what
//! the renderer paints, so the format stays the one place that says what a record holds.
//!
//! Files are encoded in memory and written atomically ([`files::write_atomic`]), so an
//! interrupted run never leaves a half-written file under its final name.

pub mod against_paper;
pub mod diff;
mod exr_writer;
pub mod files;
pub mod finish;
pub mod humandata;
pub mod journal;
pub mod layout;
pub mod manifest;
pub mod merge;
pub mod protocols;
pub mod record;
pub mod split;
pub mod stats;

pub use split::{Split, UnknownSplit};
