//! Test fixtures shared by the pdhuman crates (a dev-dependency only, never shipped).
//!
//! [`stick_figure`] is a small synthetic SMPL-format body: SMPL's 24-joint tree with one marker
//! vertex per joint (so `J_regressor` picks joint j's location from vertex j), plus whatever
//! vertices a test adds with [`add_vertex`]. [`write_smpl_npz`] and [`write_smpl_pkl`] write such a
//! body with python3 and numpy the way the SMPL release files are laid out, optionally broken.
//! [`smpl_format_body`] is a renderable body with SMPL's 6,890 vertices, for the code that serves
//! SMPL's topology, with [`write_regressor_npy`] for the regressor files beside it. [`box_mesh`] is
//! a closed box for inside tests and ray casts.

mod body;
mod mesh;
mod python;
mod smpl_format;

pub use body::{
    STICK_FIGURE_JOINTS, add_vertex, busy_parts, marker_parts, noise, rounded_to_f32, stick_figure,
};
pub use mesh::box_mesh;
pub use python::{python, write_regressor_npy, write_smpl_npz, write_smpl_pkl};
pub use smpl_format::{
    SMPL_FORMAT_ROOT, smpl_format_body, smpl_format_extra_regressor, smpl_format_h36m_regressor,
};
