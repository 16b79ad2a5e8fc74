//! Python pickles: a VM that reads them into [`PyValue`] trees, and a writer for numpy dicts.

mod numpy;
mod objects;
mod value;
pub(crate) mod vm;
pub(crate) mod write;

use std::path::Path;

use crate::error::{Origin, PyIoError, Result};

pub use objects::{MAX_DENSE_ELEMENTS, SparseFormat, SparseMatrix};
pub use value::PyValue;

/// Reads a pickle file (e.g. an SMPL `.pkl`). numpy arrays inside become [`PyValue::Array`]; Python 2
/// `str` values are decoded as latin-1 (like `pickle.load(f, encoding="latin1")`).
pub fn load_pickle(path: impl AsRef<Path>) -> Result<PyValue> {
    let path = path.as_ref();
    let (bytes, origin) = crate::error::read_file(path)?;
    load_pickle_from_bytes(&bytes, &origin)
}

/// Reads a pickle held in memory; `origin` names it in errors.
pub fn load_pickle_from_bytes(bytes: &[u8], origin: &Origin) -> Result<PyValue> {
    let mut budget = vm::Budget::for_input(bytes.len());
    vm::load(bytes, origin, &mut budget, &mut |value, _| {
        resolve_standard(value, origin)
    })
}

/// Decodes what every loader understands: Python 3 `bytes` pickled at protocol 2, then numpy arrays.
pub(crate) fn resolve_standard(value: PyValue, origin: &Origin) -> Result<PyValue> {
    numpy::resolve(protocol2_bytes(value, origin)?, origin)
}

/// Protocol 2 has no bytes opcode, so Python 3 writes `_codecs.encode(text, 'latin1')`, or `bytes()`
/// for empty bytes.
fn protocol2_bytes(value: PyValue, origin: &Origin) -> Result<PyValue> {
    let PyValue::Reduce { callable, args } = &value else {
        return Ok(value);
    };
    if (callable.is_global("builtins", "bytes") || callable.is_global("__builtin__", "bytes"))
        && args.as_items() == Some(&[])
    {
        return Ok(PyValue::Bytes(Vec::new()));
    }
    if !callable.is_global("_codecs", "encode") {
        return Ok(value);
    }
    match args.as_items() {
        Some([PyValue::Str(text), PyValue::Str(encoding)])
            if matches!(encoding.as_str(), "latin1" | "latin-1" | "iso-8859-1") =>
        {
            text.chars()
                .map(|c| u8::try_from(u32::from(c)))
                .collect::<std::result::Result<Vec<u8>, _>>()
                .map(PyValue::Bytes)
                .map_err(|_| PyIoError::Value {
                    origin: origin.clone(),
                    what: "_codecs.encode text".into(),
                    expected: "latin-1 characters".into(),
                    found: "a character above U+00FF".into(),
                })
        }
        _ => Ok(value),
    }
}

#[cfg(test)]
mod tests;
