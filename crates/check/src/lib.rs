//! placeholder

pub mod raycast;
