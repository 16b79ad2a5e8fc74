//! Asset sets pdhuman installs into its cache, as it installs the anny wheel: a pinned list of
//! files with their sha256 ([`AssetSet`]), fetched from a Debian package ([`fetch`]) and checked
//! before use ([`installed`]).
//!
//! The sets: PolyHaven's CC0 HDRIs that Debian's `blender-data` ships
//! ([`polyhaven_blender_data`]) and DeepMimic's motion clips from pybullet's wheel on PyPI
//! ([`deepmimic_pybullet`]). Their lists are `manifests/assets/*.sha256`, which `.ci/setup` checks
//! with `sha256sum -c` and this crate embeds, so both check the same hashes.

mod error;
mod fetch;
mod set;

pub use error::AssetError;
pub use fetch::{Tools, fetch};
pub use set::{
    AssetFile, AssetSet, AssetSource, all_sets, deepmimic_pybullet, installed,
    polyhaven_blender_data,
};
