//! Non-numpy objects that SMPL `.pkl` files contain: chumpy `Ch` arrays and scipy sparse matrices.

use super::value::PyValue;
use crate::array::NpyArray;
use crate::error::{PyIoError, Result};

/// Densifying more elements than this (2 GiB of f64) is refused rather than attempted.
pub const MAX_DENSE_ELEMENTS: usize = 1 << 28;

/// True for an instance of a class from the `chumpy` package (e.g. `chumpy.ch.Ch`).
pub(crate) fn is_chumpy(value: &PyValue) -> bool {
    value
        .class()
        .is_some_and(|(module, _)| module == "chumpy" || module.starts_with("chumpy."))
}

/// The array a chumpy object wraps: its state dict's `x` entry.
pub(crate) fn chumpy_x(value: &PyValue) -> Result<&PyValue> {
    let state = value.state().ok_or_else(|| {
        PyIoError::value(
            "chumpy object",
            "a BUILD with a state dict",
            value.describe(),
        )
    })?;
    state.require("x").map_err(|e| match e {
        PyIoError::MissingKey {
            origin, available, ..
        } => PyIoError::MissingKey {
            origin,
            key: format!("{} state x", value.describe()),
            available,
        },
        other => other,
    })
}

/// True for an instance of `scipy.sparse.*.csc_matrix`/`csr_matrix` (or the `_array` variants).
pub(crate) fn is_sparse(value: &PyValue) -> bool {
    sparse_format(value).is_some()
}

fn sparse_format(value: &PyValue) -> Option<SparseFormat> {
    let (module, name) = value.class()?;
    if !module.starts_with("scipy.sparse") {
        return None;
    }
    match name {
        "csc_matrix" | "csc_array" => Some(SparseFormat::Csc),
        "csr_matrix" | "csr_array" => Some(SparseFormat::Csr),
        _ => None,
    }
}

/// Which axis the compressed index runs over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SparseFormat {
    /// Compressed sparse columns: `indptr` has `cols + 1` entries, `indices` are row numbers.
    Csc,
    /// Compressed sparse rows: `indptr` has `rows + 1` entries, `indices` are column numbers.
    Csr,
}

/// A validated scipy compressed sparse matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseMatrix {
    pub format: SparseFormat,
    /// (rows, cols).
    pub shape: [usize; 2],
    pub data: Vec<f64>,
    pub indices: Vec<usize>,
    pub indptr: Vec<usize>,
}

impl SparseMatrix {
    /// Checks the structure scipy guarantees: `indptr` has one entry per major line plus one, starts at 0,
    /// never decreases and ends at `nnz`; `indices` are within the minor dimension.
    pub fn new(
        format: SparseFormat,
        shape: [usize; 2],
        data: Vec<f64>,
        indices: Vec<usize>,
        indptr: Vec<usize>,
    ) -> Result<Self> {
        let (major, minor) = match format {
            SparseFormat::Csc => (shape[1], shape[0]),
            SparseFormat::Csr => (shape[0], shape[1]),
        };
        let bad = |what: &str, expected: String, found: String| {
            PyIoError::value(format!("sparse matrix {what}"), expected, found)
        };
        if indptr.len() != major.saturating_add(1) {
            return Err(bad(
                "indptr",
                format!("{} entries for shape {shape:?}", major.saturating_add(1)),
                indptr.len().to_string(),
            ));
        }
        if indices.len() != data.len() {
            return Err(bad(
                "indices",
                format!("{} entries, one per stored value", data.len()),
                indices.len().to_string(),
            ));
        }
        if indptr.first() != Some(&0)
            || indptr.last() != Some(&data.len())
            || indptr.windows(2).any(|w| w[0] > w[1])
        {
            return Err(bad(
                "indptr",
                format!("non-decreasing offsets from 0 to {}", data.len()),
                format!("{:?}...", &indptr[..indptr.len().min(8)]),
            ));
        }
        if let Some(&i) = indices.iter().find(|&&i| i >= minor) {
            return Err(bad(
                "indices",
                format!("values below {minor}"),
                i.to_string(),
            ));
        }
        Ok(Self {
            format,
            shape,
            data,
            indices,
            indptr,
        })
    }

    /// The dense `<f8` matrix (rows, cols) in C order; repeated entries add up, as in scipy's `toarray()`.
    pub fn to_dense(&self) -> Result<NpyArray> {
        let [rows, cols] = self.shape;
        let numel = rows
            .checked_mul(cols)
            .filter(|&n| n <= MAX_DENSE_ELEMENTS)
            .ok_or_else(|| {
                PyIoError::value(
                    "dense sparse matrix",
                    format!("at most {MAX_DENSE_ELEMENTS} elements"),
                    format!("shape {:?}", self.shape),
                )
            })?;
        let mut dense = vec![0.0; numel];
        for line in 0..self.indptr.len() - 1 {
            for k in self.indptr[line]..self.indptr[line + 1] {
                let (row, col) = match self.format {
                    SparseFormat::Csc => (self.indices[k], line),
                    SparseFormat::Csr => (line, self.indices[k]),
                };
                dense[row * cols + col] += self.data[k];
            }
        }
        NpyArray::from_f64(&self.shape, dense)
    }
}

/// Reads a pickled scipy sparse matrix from its BUILD state dict (`data`, `indices`, `indptr` and
/// `_shape` or `shape`).
pub(crate) fn sparse_from_value(value: &PyValue) -> Result<SparseMatrix> {
    let format = sparse_format(value).ok_or_else(|| {
        PyIoError::value(
            "conversion to a sparse matrix",
            "a scipy csc_matrix or csr_matrix",
            value.describe(),
        )
    })?;
    let state = value.state().ok_or_else(|| {
        PyIoError::value(
            "sparse matrix",
            "a BUILD with a state dict",
            value.describe(),
        )
    })?;
    let indices = |key: &str| -> Result<Vec<usize>> {
        state
            .require(key)?
            .to_array()?
            .to_i64()?
            .into_iter()
            .map(|i| {
                usize::try_from(i).map_err(|_| {
                    PyIoError::value(
                        format!("sparse matrix {key}"),
                        "non-negative integers",
                        i.to_string(),
                    )
                })
            })
            .collect()
    };
    let shape_value = state
        .get("_shape")
        .or_else(|| state.get("shape"))
        .ok_or_else(|| PyIoError::MissingKey {
            origin: Default::default(),
            key: "_shape (or shape)".into(),
            available: state
                .as_dict()
                .unwrap_or_default()
                .iter()
                .filter_map(|(k, _)| k.as_str().map(str::to_string))
                .collect(),
        })?;
    let shape = match shape_value.as_items() {
        Some([r, c]) => match (
            r.as_i64().and_then(|r| usize::try_from(r).ok()),
            c.as_i64().and_then(|c| usize::try_from(c).ok()),
        ) {
            (Some(r), Some(c)) => [r, c],
            _ => {
                return Err(PyIoError::value(
                    "sparse matrix shape",
                    "two non-negative ints",
                    format!("{shape_value:?}"),
                ));
            }
        },
        _ => {
            return Err(PyIoError::value(
                "sparse matrix shape",
                "a 2-tuple",
                shape_value.describe(),
            ));
        }
    };
    let data = state.require("data")?.to_array()?.to_f64()?;
    SparseMatrix::new(format, shape, data, indices("indices")?, indices("indptr")?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csc_and_csr_densify_to_the_same_matrix() {
        // [[1, 0, 2], [0, 3, 0]]
        let csc = SparseMatrix::new(
            SparseFormat::Csc,
            [2, 3],
            vec![1.0, 3.0, 2.0],
            vec![0, 1, 0],
            vec![0, 1, 2, 3],
        )
        .unwrap();
        let csr = SparseMatrix::new(
            SparseFormat::Csr,
            [2, 3],
            vec![1.0, 2.0, 3.0],
            vec![0, 2, 1],
            vec![0, 2, 3],
        )
        .unwrap();
        let expected = vec![1.0, 0.0, 2.0, 0.0, 3.0, 0.0];
        assert_eq!(csc.to_dense().unwrap().to_f64().unwrap(), expected);
        assert_eq!(csr.to_dense().unwrap().to_f64().unwrap(), expected);
    }

    #[test]
    fn invalid_structure_is_refused() {
        assert!(
            SparseMatrix::new(
                SparseFormat::Csc,
                [2, 3],
                vec![1.0],
                vec![5],
                vec![0, 1, 1, 1]
            )
            .is_err()
        );
        assert!(
            SparseMatrix::new(SparseFormat::Csc, [2, 3], vec![1.0], vec![0], vec![0, 1, 1])
                .is_err()
        );
        assert!(
            SparseMatrix::new(
                SparseFormat::Csc,
                [2, 3],
                vec![1.0],
                vec![0],
                vec![0, 2, 0, 1]
            )
            .is_err()
        );
        let huge = SparseMatrix::new(
            SparseFormat::Csr,
            [1 << 20, 1 << 20],
            vec![],
            vec![],
            vec![0; (1 << 20) + 1],
        )
        .unwrap();
        assert!(huge.to_dense().is_err());
    }
}
