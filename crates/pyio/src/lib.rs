//! Python and numpy file formats for pdhuman: `.npy`/`.npz` read and write, a pickle VM for reading
//! torch `.pth` checkpoints and SMPL `.pkl` models, and a pickle writer for `np.savez`-style dicts.
//!
//! Everything that comes from a file is untrusted: sizes in headers are checked against the bytes that
//! are actually there before anything is allocated, and errors name the file, the member or key, the
//! byte offset where relevant, what was expected and what was found.

mod array;
mod error;
mod npy;
mod npz;
mod pickle;
#[cfg(test)]
mod test_python;
mod torch;

pub use array::{ArrayData, DType, NpyArray};
pub use error::{Origin, PyIoError, Result};
pub use npz::{Compression, NpzReader, NpzWriter};
pub use pickle::{
    MAX_DENSE_ELEMENTS, PyValue, SparseFormat, SparseMatrix, load_pickle, load_pickle_from_bytes,
};
pub use torch::{load_torch, load_torch_from_bytes};
