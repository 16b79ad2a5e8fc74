//! End-to-end tests: the `pdhuman` binary on real inputs (the open body from the anny wheel,
//! Mesa lavapipe), checked against independent readers (numpy, the image and exr crates).

mod appearance;
mod check;
mod cli;
mod export;
mod garments;
mod generate;
mod humandata;
mod robustness;
mod slurm;
mod stats;
mod util;
