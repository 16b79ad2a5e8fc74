//! The generic value tree a pickle becomes, with helpers to navigate it and turn known objects into arrays.

use crate::array::NpyArray;
use crate::error::{Origin, PyIoError, Result};

use super::objects::{self, SparseMatrix};

/// A Python value read from a pickle. Objects are not executed: a class instance appears as the
/// GLOBAL/REDUCE/BUILD/NEWOBJ steps that would create it, except numpy arrays and torch tensors, which
/// the loaders turn into [`PyValue::Array`].
#[derive(Debug, Clone, PartialEq)]
pub enum PyValue {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    /// Python 3 `str`, or a Python 2 `str` decoded as latin-1.
    Str(String),
    Bytes(Vec<u8>),
    Tuple(Vec<PyValue>),
    List(Vec<PyValue>),
    /// Insertion-ordered key/value pairs (also what `collections.OrderedDict()` becomes).
    Dict(Vec<(PyValue, PyValue)>),
    /// A reference to `module.name` (a class or function), not resolved.
    Global {
        module: String,
        name: String,
    },
    /// `callable(*args)`.
    Reduce {
        callable: Box<PyValue>,
        args: Box<PyValue>,
    },
    /// `object.__setstate__(state)`.
    Build {
        object: Box<PyValue>,
        state: Box<PyValue>,
    },
    /// `class.__new__(class, *args)`.
    NewObj {
        class: Box<PyValue>,
        args: Box<PyValue>,
    },
    /// A BINPERSID reference the loader did not resolve.
    PersistentId(Box<PyValue>),
    /// A numpy array or torch tensor, already decoded.
    Array(NpyArray),
}

impl PyValue {
    /// A short description for error messages, e.g. `str`, `tuple of 3`, `array <f8 [2, 3]`, `object chumpy.ch.Ch`.
    pub fn describe(&self) -> String {
        match self {
            Self::None => "None".into(),
            Self::Bool(_) => "bool".into(),
            Self::Int(_) => "int".into(),
            Self::Float(_) => "float".into(),
            Self::Str(_) => "str".into(),
            Self::Bytes(_) => "bytes".into(),
            Self::Tuple(v) => format!("tuple of {}", v.len()),
            Self::List(v) => format!("list of {}", v.len()),
            Self::Dict(v) => format!("dict of {}", v.len()),
            Self::Global { module, name } => format!("global {module}.{name}"),
            Self::PersistentId(_) => "persistent id".into(),
            Self::Array(a) => format!("array {} {:?}", a.dtype(), a.shape()),
            Self::Reduce { .. } | Self::Build { .. } | Self::NewObj { .. } => match self.class() {
                Some((module, name)) => format!("object {module}.{name}"),
                None => "object of unknown class".into(),
            },
        }
    }

    /// The string, for `Str`.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Self::Str(s) => Some(s),
            _ => None,
        }
    }

    /// The integer, for `Int` and `Bool` (Python's bool is an int).
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            Self::Int(i) => Some(*i),
            Self::Bool(b) => Some(i64::from(*b)),
            _ => None,
        }
    }

    /// The number, for `Float`, `Int` and `Bool`.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Self::Float(f) => Some(*f),
            _ => self.as_i64().map(|i| i as f64),
        }
    }

    /// The flag, for `Bool` (and the ints 0/1 that Python 2 pickles use for flags).
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Self::Bool(b) => Some(*b),
            Self::Int(0) => Some(false),
            Self::Int(1) => Some(true),
            _ => None,
        }
    }

    /// The items, for `Tuple` and `List`.
    pub fn as_items(&self) -> Option<&[PyValue]> {
        match self {
            Self::Tuple(v) | Self::List(v) => Some(v),
            _ => None,
        }
    }

    /// The key/value pairs, for `Dict`.
    pub fn as_dict(&self) -> Option<&[(PyValue, PyValue)]> {
        match self {
            Self::Dict(v) => Some(v),
            _ => None,
        }
    }

    /// The array, for `Array`.
    pub fn as_array(&self) -> Option<&NpyArray> {
        match self {
            Self::Array(a) => Some(a),
            _ => None,
        }
    }

    /// True for the global `module.name`.
    pub fn is_global(&self, module: &str, name: &str) -> bool {
        matches!(self, Self::Global { module: m, name: n } if m == module && n == name)
    }

    /// Looks up a str key in a dict (the last entry wins, as with Python's repeated SETITEM).
    pub fn get(&self, key: &str) -> Option<&PyValue> {
        self.as_dict()?
            .iter()
            .rev()
            .find(|(k, _)| k.as_str() == Some(key))
            .map(|(_, v)| v)
    }

    /// Like [`Self::get`], but a missing key (or a non-dict) is an error listing the str keys present.
    pub fn require(&self, key: &str) -> Result<&PyValue> {
        self.get(key).ok_or_else(|| match self.as_dict() {
            Some(pairs) => PyIoError::MissingKey {
                origin: Origin::default(),
                key: key.into(),
                available: pairs
                    .iter()
                    .map(|(k, _)| k.as_str().map_or_else(|| k.describe(), str::to_string))
                    .collect(),
            },
            None => PyIoError::value(format!("lookup of key {key:?}"), "a dict", self.describe()),
        })
    }

    /// The class `(module, name)` of an object: the callable of a REDUCE (or the class passed to
    /// `copyreg._reconstructor`), the class of a NEWOBJ, or the class of a BUILD's object.
    pub fn class(&self) -> Option<(&str, &str)> {
        fn global(v: &PyValue) -> Option<(&str, &str)> {
            match v {
                PyValue::Global { module, name } => Some((module, name)),
                _ => None,
            }
        }
        match self {
            Self::Build { object, .. } => object.class(),
            Self::NewObj { class, .. } => global(class),
            Self::Reduce { callable, args } => {
                let reconstructor = callable.is_global("copy_reg", "_reconstructor")
                    || callable.is_global("copyreg", "_reconstructor");
                match args.as_items() {
                    Some([class, ..]) if reconstructor => global(class),
                    _ => global(callable),
                }
            }
            _ => None,
        }
    }

    /// The `__setstate__` argument of a BUILD.
    pub fn state(&self) -> Option<&PyValue> {
        match self {
            Self::Build { state, .. } => Some(state),
            _ => None,
        }
    }

    /// Converts to an array: numpy arrays and tensors as they are, chumpy `Ch` objects via their `x`
    /// array, and scipy sparse matrices (CSC/CSR) densified to `<f8` (rows, cols).
    pub fn to_array(&self) -> Result<NpyArray> {
        match self {
            Self::Array(a) => Ok(a.clone()),
            _ if objects::is_chumpy(self) => objects::chumpy_x(self)?.to_array(),
            _ if objects::is_sparse(self) => self.to_sparse()?.to_dense(),
            _ => Err(PyIoError::value(
                "conversion to an array",
                "a numpy array, torch tensor, chumpy Ch or scipy sparse matrix",
                self.describe(),
            )),
        }
    }

    /// Reads a pickled `scipy.sparse.csc_matrix` / `csr_matrix` (as SMPL's `J_regressor`).
    pub fn to_sparse(&self) -> Result<SparseMatrix> {
        objects::sparse_from_value(self)
    }
}
