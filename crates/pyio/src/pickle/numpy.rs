//! Recognises pickled numpy arrays (`_reconstruct` + BUILD, protocol-5 `_frombuffer`, and numpy
//! scalars) and decodes them into [`NpyArray`], for numpy 1.x (`numpy.core`) and 2.x (`numpy._core`).

use super::value::PyValue;
use crate::array::{DType, NpyArray};
use crate::error::{Origin, PyIoError, Result};

fn is_numpy_core(module: &str, submodule: &str) -> bool {
    module
        .strip_prefix("numpy.core.")
        .or_else(|| module.strip_prefix("numpy._core."))
        == Some(submodule)
}

fn numpy_function(value: &PyValue, submodule: &str, function: &str) -> bool {
    matches!(value, PyValue::Global { module, name } if name == function && is_numpy_core(module, submodule))
}

/// Replaces a numpy array or scalar node by [`PyValue::Array`]; every other value passes through.
pub(crate) fn resolve(value: PyValue, origin: &Origin) -> Result<PyValue> {
    match &value {
        PyValue::Build { object, state } => match &**object {
            PyValue::Reduce { callable, args }
                if numpy_function(callable, "multiarray", "_reconstruct") =>
            {
                check_reconstruct_args(args, origin)?;
                ndarray_from_state(state, origin)
            }
            _ => Ok(value),
        },
        PyValue::Reduce { callable, args }
            if numpy_function(callable, "numeric", "_frombuffer") =>
        {
            frombuffer(args, origin).map(PyValue::Array)
        }
        PyValue::Reduce { callable, args } if numpy_function(callable, "multiarray", "scalar") => {
            match args.as_items() {
                Some([dtype, raw]) => NpyArray::from_raw(
                    parse_dtype(dtype, origin)?,
                    Vec::new(),
                    false,
                    &raw_bytes(raw, origin)?,
                    origin,
                )
                .map(PyValue::Array),
                _ => Err(wrong(
                    origin,
                    "numpy scalar arguments",
                    "(dtype, bytes)",
                    args.describe(),
                )),
            }
        }
        _ => Ok(value),
    }
}

fn wrong(origin: &Origin, what: &str, expected: &str, found: String) -> PyIoError {
    PyIoError::Value {
        origin: origin.clone(),
        what: what.into(),
        expected: expected.into(),
        found,
    }
}

/// `_reconstruct(numpy.ndarray, (0,), b'b')`: only plain ndarrays (no subclasses such as np.matrix).
fn check_reconstruct_args(args: &PyValue, origin: &Origin) -> Result<()> {
    match args.as_items() {
        Some([class, ..]) if class.is_global("numpy", "ndarray") => Ok(()),
        _ => Err(wrong(
            origin,
            "numpy _reconstruct arguments",
            "(numpy.ndarray, shape, typecode)",
            args.describe(),
        )),
    }
}

/// The ndarray `__setstate__` tuple: `([version,] shape, dtype, is_fortran, raw_data)`.
///
/// Object arrays carry a list of Python values instead of bytes: a 0-d one becomes its element (what
/// `.item()` gives, e.g. the dict `np.savez(smpl=dict(...))` stores), a 1-d one a [`PyValue::List`].
fn ndarray_from_state(state: &PyValue, origin: &Origin) -> Result<PyValue> {
    let (shape, dtype, fortran, raw) = match state.as_items() {
        Some([_, shape, dtype, fortran, raw]) | Some([shape, dtype, fortran, raw]) => {
            (shape, dtype, fortran, raw)
        }
        _ => {
            return Err(wrong(
                origin,
                "numpy array state",
                "(version, shape, dtype, is_fortran, data)",
                state.describe(),
            ));
        }
    };
    let fortran = fortran.as_bool().ok_or_else(|| {
        wrong(
            origin,
            "numpy array is_fortran flag",
            "a bool",
            fortran.describe(),
        )
    })?;
    let shape = parse_shape(shape, origin)?;
    let (order, code) = dtype_parts(dtype, origin)?;
    if code.starts_with('O') {
        return match (shape.as_slice(), raw) {
            ([], PyValue::List(items)) if items.len() == 1 => Ok(items[0].clone()),
            ([n], PyValue::List(items)) if items.len() == *n => Ok(PyValue::List(items.clone())),
            _ => Err(wrong(
                origin,
                "numpy object array",
                "0-d or 1-d with one list item per element",
                format!("shape {shape:?}, data {}", raw.describe()),
            )),
        };
    }
    let dtype = DType::from_parts(order, code, &format!("{order}{code}"), origin)?;
    NpyArray::from_raw(dtype, shape, fortran, &raw_bytes(raw, origin)?, origin).map(PyValue::Array)
}

/// `_frombuffer(buffer, dtype, shape, order)` as numpy writes for pickle protocol 5.
fn frombuffer(args: &PyValue, origin: &Origin) -> Result<NpyArray> {
    let Some([raw, dtype, shape, order]) = args.as_items() else {
        return Err(wrong(
            origin,
            "numpy _frombuffer arguments",
            "(buffer, dtype, shape, order)",
            args.describe(),
        ));
    };
    let fortran = match order.as_str() {
        Some("C") => false,
        Some("F") => true,
        _ => {
            return Err(wrong(
                origin,
                "numpy _frombuffer order",
                "'C' or 'F'",
                order.describe(),
            ));
        }
    };
    NpyArray::from_raw(
        parse_dtype(dtype, origin)?,
        parse_shape(shape, origin)?,
        fortran,
        &raw_bytes(raw, origin)?,
        origin,
    )
}

fn parse_shape(shape: &PyValue, origin: &Origin) -> Result<Vec<usize>> {
    let dims = shape.as_items().ok_or_else(|| {
        wrong(
            origin,
            "numpy array shape",
            "a tuple of ints",
            shape.describe(),
        )
    })?;
    dims.iter()
        .map(|d| {
            d.as_i64()
                .and_then(|d| usize::try_from(d).ok())
                .ok_or_else(|| {
                    wrong(
                        origin,
                        "numpy array dimension",
                        "a non-negative int",
                        format!("{d:?}"),
                    )
                })
        })
        .collect()
}

/// Raw data is `bytes` (py3) or a py2 `str` that the VM decoded as latin-1; undo that losslessly.
fn raw_bytes(raw: &PyValue, origin: &Origin) -> Result<Vec<u8>> {
    match raw {
        PyValue::Bytes(b) => Ok(b.clone()),
        PyValue::Str(s) => s
            .chars()
            .map(|c| {
                u8::try_from(u32::from(c)).map_err(|_| {
                    wrong(
                        origin,
                        "numpy raw data",
                        "bytes (or a latin-1 str)",
                        format!("the character {c:?}"),
                    )
                })
            })
            .collect(),
        other => Err(wrong(origin, "numpy raw data", "bytes", other.describe())),
    }
}

fn parse_dtype(value: &PyValue, origin: &Origin) -> Result<DType> {
    let (order, code) = dtype_parts(value, origin)?;
    DType::from_parts(order, code, &format!("{order}{code}"), origin)
}

/// The byte order and type code of `numpy.dtype(code, align, copy)` followed by BUILD
/// `(version, byteorder, subarray, names, fields, ...)`.
fn dtype_parts<'v>(value: &'v PyValue, origin: &Origin) -> Result<(char, &'v str)> {
    let (reduce, state) = match value {
        PyValue::Build { object, state } => (&**object, Some(&**state)),
        other => (other, None),
    };
    let code = match reduce {
        PyValue::Reduce { callable, args } if callable.is_global("numpy", "dtype") => args
            .as_items()
            .and_then(|a| a.first())
            .and_then(PyValue::as_str),
        _ => None,
    }
    .ok_or_else(|| {
        wrong(
            origin,
            "numpy dtype",
            "numpy.dtype(code, ...)",
            value.describe(),
        )
    })?;
    let order = match state.and_then(PyValue::as_items) {
        None => '<',
        Some(items) => {
            if items
                .get(2..5)
                .is_some_and(|s| s.iter().any(|v| *v != PyValue::None))
            {
                return Err(PyIoError::UnsupportedDtype {
                    origin: origin.clone(),
                    descr: code.to_string(),
                    reason: "structured or sub-array dtypes are not supported",
                });
            }
            let order = items.get(1).and_then(PyValue::as_str);
            match order.map(|o| o.chars().collect::<Vec<_>>()).as_deref() {
                Some([c]) => *c,
                _ => {
                    return Err(wrong(
                        origin,
                        "numpy dtype byte order",
                        "'<', '>', '|' or '='",
                        format!("{order:?}"),
                    ));
                }
            }
        }
    };
    Ok((order, code))
}
