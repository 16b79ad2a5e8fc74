//! The owned n-d array every reader in this crate produces and every writer consumes.
//!
//! Data is always held in C (row-major) order: readers reorder Fortran-order and strided sources once,
//! so callers never have to think about memory layout.

use crate::error::{Origin, PyIoError, Result};

/// The element types this crate reads and writes. All are little-endian (or byte-order free) on disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DType {
    Bool,
    U8,
    I8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
    /// numpy `<U{n}`: fixed-width UTF-32 strings of `n` code points.
    Unicode(usize),
}

impl DType {
    /// Bytes per element on disk.
    pub fn item_size(self) -> usize {
        match self {
            Self::Bool | Self::U8 | Self::I8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::I64 | Self::U64 | Self::F64 => 8,
            Self::Unicode(width) => 4 * width,
        }
    }

    /// The numpy type string without byte order, e.g. `f8`, `b1`, `U5`.
    pub fn type_code(self) -> String {
        match self {
            Self::Bool => "b1".into(),
            Self::U8 => "u1".into(),
            Self::I8 => "i1".into(),
            Self::I16 => "i2".into(),
            Self::U16 => "u2".into(),
            Self::I32 => "i4".into(),
            Self::U32 => "u4".into(),
            Self::I64 => "i8".into(),
            Self::U64 => "u8".into(),
            Self::F32 => "f4".into(),
            Self::F64 => "f8".into(),
            Self::Unicode(width) => format!("U{width}"),
        }
    }

    /// `|` for single-byte types, `<` otherwise, as numpy writes it.
    pub fn byte_order(self) -> char {
        match self {
            Self::Bool | Self::U8 | Self::I8 => '|',
            _ => '<',
        }
    }

    /// The full numpy descr, e.g. `<f8`, `|b1`, `<U5`.
    pub fn descr(self) -> String {
        format!("{}{}", self.byte_order(), self.type_code())
    }

    /// Parses a numpy descr such as `<f8` (npy headers).
    pub(crate) fn from_descr(descr: &str, origin: &Origin) -> Result<Self> {
        let mut chars = descr.chars();
        match chars.next() {
            Some(order @ ('<' | '>' | '|' | '=')) => {
                Self::from_parts(order, chars.as_str(), descr, origin)
            }
            _ => Self::from_parts('|', descr, descr, origin),
        }
    }

    /// Parses a byte order and a type code (pickled `numpy.dtype` objects carry them separately).
    pub(crate) fn from_parts(
        order: char,
        code: &str,
        descr: &str,
        origin: &Origin,
    ) -> Result<Self> {
        let refuse = |reason| PyIoError::UnsupportedDtype {
            origin: origin.clone(),
            descr: descr.into(),
            reason,
        };
        let dtype = match code {
            "b1" | "?" => Self::Bool,
            "u1" | "B" => Self::U8,
            "i1" | "b" => Self::I8,
            "i2" => Self::I16,
            "u2" => Self::U16,
            "i4" => Self::I32,
            "u4" => Self::U32,
            "i8" => Self::I64,
            "u8" => Self::U64,
            "f4" => Self::F32,
            "f8" => Self::F64,
            _ => match code.split_at_checked(1) {
                Some(("U", digits)) => match digits.parse::<usize>() {
                    Ok(width) if (1..=u32::MAX as usize / 4).contains(&width) => {
                        Self::Unicode(width)
                    }
                    _ => return Err(refuse("a unicode width must be a number from 1 to 2^30")),
                },
                Some(("O", _)) => return Err(refuse("object arrays hold pickled Python objects")),
                Some(("S" | "a", _)) => {
                    return Err(refuse("byte-string arrays are not supported; use <U"));
                }
                Some(("V", _)) => return Err(refuse("void/structured dtypes are not supported")),
                Some(("f", _)) => return Err(refuse("only f4 and f8 floats are supported")),
                Some(("c", _)) => return Err(refuse("complex numbers are not supported")),
                Some(("M" | "m", _)) => return Err(refuse("datetimes are not supported")),
                _ => return Err(refuse("unknown type code")),
            },
        };
        match order {
            '<' => Ok(dtype),
            '|' if dtype.item_size() <= 1 && !matches!(dtype, Self::Unicode(_)) => Ok(dtype),
            '|' => Err(refuse(
                "'|' (no byte order) is only valid for single-byte types",
            )),
            '>' if dtype.item_size() <= 1 && !matches!(dtype, Self::Unicode(_)) => Ok(dtype),
            '>' => Err(refuse("big-endian data is not supported")),
            _ => Err(refuse(
                "native byte order '=' does not say which byte order the writer had",
            )),
        }
    }
}

impl std::fmt::Display for DType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.descr())
    }
}

/// Typed element storage, in C order.
#[derive(Debug, Clone, PartialEq)]
pub enum ArrayData {
    Bool(Vec<bool>),
    U8(Vec<u8>),
    I8(Vec<i8>),
    I16(Vec<i16>),
    U16(Vec<u16>),
    I32(Vec<i32>),
    U32(Vec<u32>),
    I64(Vec<i64>),
    U64(Vec<u64>),
    F32(Vec<f32>),
    F64(Vec<f64>),
    /// Strings of at most `width` code points (trailing NULs stripped, as numpy does).
    Unicode {
        width: usize,
        values: Vec<String>,
    },
}

/// Runs `$body` with `$v` bound to the vector of every variant; `$wrap` rebuilds the same variant.
macro_rules! each_variant {
    ($data:expr, $v:ident => $body:expr, unicode $w:ident, $s:ident => $ubody:expr) => {
        match $data {
            ArrayData::Bool($v) => $body,
            ArrayData::U8($v) => $body,
            ArrayData::I8($v) => $body,
            ArrayData::I16($v) => $body,
            ArrayData::U16($v) => $body,
            ArrayData::I32($v) => $body,
            ArrayData::U32($v) => $body,
            ArrayData::I64($v) => $body,
            ArrayData::U64($v) => $body,
            ArrayData::F32($v) => $body,
            ArrayData::F64($v) => $body,
            ArrayData::Unicode {
                width: $w,
                values: $s,
            } => $ubody,
        }
    };
}

/// Numeric element types with a fixed little-endian encoding.
trait LeElement: Copy {
    const SIZE: usize;
    fn read_le(bytes: &[u8]) -> Self;
    fn write_le(self, out: &mut Vec<u8>);
}

macro_rules! le_element {
    ($($t:ty),*) => {$(
        impl LeElement for $t {
            const SIZE: usize = size_of::<$t>();
            fn read_le(bytes: &[u8]) -> Self {
                let mut buf = [0u8; size_of::<$t>()];
                buf.copy_from_slice(bytes);
                <$t>::from_le_bytes(buf)
            }
            fn write_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    )*};
}
le_element!(u8, i8, i16, u16, i32, u32, i64, u64, f32, f64);

impl LeElement for bool {
    const SIZE: usize = 1;
    fn read_le(bytes: &[u8]) -> Self {
        bytes[0] != 0
    }
    fn write_le(self, out: &mut Vec<u8>) {
        out.push(u8::from(self));
    }
}

fn decode_le<T: LeElement>(raw: &[u8]) -> Vec<T> {
    raw.chunks_exact(T::SIZE).map(T::read_le).collect()
}

impl ArrayData {
    /// Number of elements.
    pub fn len(&self) -> usize {
        each_variant!(self, v => v.len(), unicode _w, s => s.len())
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The dtype these elements are written as.
    pub fn dtype(&self) -> DType {
        match self {
            Self::Bool(_) => DType::Bool,
            Self::U8(_) => DType::U8,
            Self::I8(_) => DType::I8,
            Self::I16(_) => DType::I16,
            Self::U16(_) => DType::U16,
            Self::I32(_) => DType::I32,
            Self::U32(_) => DType::U32,
            Self::I64(_) => DType::I64,
            Self::U64(_) => DType::U64,
            Self::F32(_) => DType::F32,
            Self::F64(_) => DType::F64,
            Self::Unicode { width, .. } => DType::Unicode(*width),
        }
    }

    /// Decodes `raw`, whose length the caller has checked to be a multiple of the item size.
    pub(crate) fn decode(dtype: DType, raw: &[u8], origin: &Origin) -> Result<Self> {
        Ok(match dtype {
            DType::Bool => Self::Bool(decode_le(raw)),
            DType::U8 => Self::U8(raw.to_vec()),
            DType::I8 => Self::I8(decode_le(raw)),
            DType::I16 => Self::I16(decode_le(raw)),
            DType::U16 => Self::U16(decode_le(raw)),
            DType::I32 => Self::I32(decode_le(raw)),
            DType::U32 => Self::U32(decode_le(raw)),
            DType::I64 => Self::I64(decode_le(raw)),
            DType::U64 => Self::U64(decode_le(raw)),
            DType::F32 => Self::F32(decode_le(raw)),
            DType::F64 => Self::F64(decode_le(raw)),
            // Zero-width elements take no bytes, so their count cannot be checked against the input.
            DType::Unicode(0) => return Err(zero_width(origin)),
            DType::Unicode(width) => {
                let values = raw
                    .chunks_exact(4 * width)
                    .enumerate()
                    .map(|(index, item)| decode_utf32(item, index, origin))
                    .collect::<Result<_>>()?;
                Self::Unicode { width, values }
            }
        })
    }

    /// Appends the little-endian encoding of elements `range` to `out`.
    pub(crate) fn encode_range(&self, range: std::ops::Range<usize>, out: &mut Vec<u8>) {
        fn put<T: LeElement>(values: &[T], out: &mut Vec<u8>) {
            values.iter().for_each(|&x| x.write_le(out));
        }
        each_variant!(self, v => put(&v[range], out), unicode width, values => {
            for value in &values[range] {
                let mut count = 0;
                for c in value.chars() {
                    out.extend_from_slice(&u32::from(c).to_le_bytes());
                    count += 1;
                }
                out.resize(out.len() + 4 * (width - count), 0);
            }
        })
    }

    /// Elements at `offset + sum(index_k * strides[k])` for every C-order index of `shape`.
    /// The caller has checked with [`strided_extent`] that every position is in bounds.
    pub(crate) fn gather(&self, offset: usize, shape: &[usize], strides: &[usize]) -> Self {
        each_variant!(self, v => gather_into(v, offset, shape, strides).into(),
        unicode width, values => Self::Unicode {
            width: *width,
            values: gather_into(values, offset, shape, strides),
        })
    }
}

macro_rules! from_vec {
    ($($variant:ident($t:ty)),*) => {$(
        impl From<Vec<$t>> for ArrayData {
            fn from(v: Vec<$t>) -> Self {
                Self::$variant(v)
            }
        }
    )*};
}
from_vec!(
    Bool(bool),
    U8(u8),
    I8(i8),
    I16(i16),
    U16(u16),
    I32(i32),
    U32(u32),
    I64(i64),
    U64(u64),
    F32(f32),
    F64(f64)
);

fn zero_width(origin: &Origin) -> PyIoError {
    PyIoError::Value {
        origin: origin.clone(),
        what: "unicode array".into(),
        expected: "a width of at least 1 character".into(),
        found: "width 0".into(),
    }
}

fn decode_utf32(item: &[u8], index: usize, origin: &Origin) -> Result<String> {
    let mut text = String::with_capacity(item.len() / 4);
    for unit in item.chunks_exact(4).map(u32::read_le) {
        let c = char::from_u32(unit).ok_or_else(|| PyIoError::Value {
            origin: origin.clone(),
            what: format!("unicode element {index}"),
            expected: "UTF-32 code points".into(),
            found: format!("0x{unit:08x}"),
        })?;
        text.push(c);
    }
    text.truncate(text.trim_end_matches('\0').len());
    Ok(text)
}

/// Checks that a strided view stays inside `len` elements and returns its element count.
pub(crate) fn strided_extent(
    len: usize,
    offset: usize,
    shape: &[usize],
    strides: &[usize],
) -> Option<usize> {
    let numel = checked_numel(shape)?;
    if numel == 0 {
        return Some(0);
    }
    let mut last = offset;
    for (&size, &stride) in shape.iter().zip(strides) {
        last = last.checked_add((size - 1).checked_mul(stride)?)?;
    }
    (last < len).then_some(numel)
}

/// Product of the dimensions, or `None` on overflow.
pub(crate) fn checked_numel(shape: &[usize]) -> Option<usize> {
    shape.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d))
}

/// Strides (in elements) of a Fortran-order array of this shape.
pub(crate) fn fortran_strides(shape: &[usize]) -> Vec<usize> {
    let mut strides = Vec::with_capacity(shape.len());
    let mut step = 1usize;
    for &d in shape {
        strides.push(step);
        step = step.saturating_mul(d);
    }
    strides
}

fn gather_into<T: Clone>(src: &[T], offset: usize, shape: &[usize], strides: &[usize]) -> Vec<T> {
    let numel = checked_numel(shape).unwrap_or(0);
    let mut out = Vec::with_capacity(numel);
    if numel == 0 {
        return out;
    }
    let mut index = vec![0usize; shape.len()];
    let mut position = offset;
    loop {
        out.push(src[position].clone());
        // Odometer increment over the C-order index, updating the source position incrementally.
        let mut axis = shape.len();
        loop {
            if axis == 0 {
                return out;
            }
            axis -= 1;
            index[axis] += 1;
            position = position.wrapping_add(strides[axis]);
            if index[axis] < shape[axis] {
                break;
            }
            position = position.wrapping_sub(strides[axis].wrapping_mul(index[axis]));
            index[axis] = 0;
        }
    }
}

/// An owned n-d array in C order: what `.npy` files, npz members, pickled numpy arrays and torch
/// tensors all become.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    shape: Vec<usize>,
    data: ArrayData,
}

impl NpyArray {
    /// Builds an array, checking that `shape` holds exactly `data.len()` elements and that strings fit
    /// their declared width.
    pub fn new(shape: Vec<usize>, data: ArrayData) -> Result<Self> {
        let numel = checked_numel(&shape);
        if numel != Some(data.len()) {
            return Err(PyIoError::value(
                format!("array of shape {shape:?}"),
                format!(
                    "{} elements",
                    numel.map_or("an addressable number of".into(), |n| n.to_string())
                ),
                format!("{} elements", data.len()),
            ));
        }
        if let ArrayData::Unicode { width, values } = &data {
            if *width == 0 {
                return Err(zero_width(&Origin::default()));
            }
            if let Some((index, long)) = values
                .iter()
                .enumerate()
                .find(|(_, s)| s.chars().count() > *width)
            {
                return Err(PyIoError::value(
                    format!("string element {index}"),
                    format!("at most {width} characters"),
                    format!("{} characters", long.chars().count()),
                ));
            }
        }
        Ok(Self { shape, data })
    }

    /// An `<f4` array.
    pub fn from_f32(shape: &[usize], data: Vec<f32>) -> Result<Self> {
        Self::new(shape.to_vec(), data.into())
    }

    /// An `<f8` array.
    pub fn from_f64(shape: &[usize], data: Vec<f64>) -> Result<Self> {
        Self::new(shape.to_vec(), data.into())
    }

    /// An `<i4` array.
    pub fn from_i32(shape: &[usize], data: Vec<i32>) -> Result<Self> {
        Self::new(shape.to_vec(), data.into())
    }

    /// An `<i8` array.
    pub fn from_i64(shape: &[usize], data: Vec<i64>) -> Result<Self> {
        Self::new(shape.to_vec(), data.into())
    }

    /// A `|u1` array.
    pub fn from_u8(shape: &[usize], data: Vec<u8>) -> Result<Self> {
        Self::new(shape.to_vec(), data.into())
    }

    /// A `|b1` array.
    pub fn from_bool(shape: &[usize], data: Vec<bool>) -> Result<Self> {
        Self::new(shape.to_vec(), data.into())
    }

    /// A `<U{n}` array whose width `n` is the longest string's character count (at least 1, as numpy).
    pub fn from_strings(shape: &[usize], values: Vec<String>) -> Result<Self> {
        let width = values
            .iter()
            .map(|s| s.chars().count())
            .max()
            .unwrap_or(0)
            .max(1);
        Self::new(shape.to_vec(), ArrayData::Unicode { width, values })
    }

    /// A 0-d `|b1` scalar.
    pub fn scalar_bool(value: bool) -> Self {
        Self {
            shape: Vec::new(),
            data: ArrayData::Bool(vec![value]),
        }
    }

    /// A 0-d `<i8` scalar.
    pub fn scalar_i64(value: i64) -> Self {
        Self {
            shape: Vec::new(),
            data: ArrayData::I64(vec![value]),
        }
    }

    /// A 0-d `<f8` scalar.
    pub fn scalar_f64(value: f64) -> Self {
        Self {
            shape: Vec::new(),
            data: ArrayData::F64(vec![value]),
        }
    }

    /// A 0-d `<U{n}` scalar.
    pub fn scalar_str(value: &str) -> Self {
        let width = value.chars().count().max(1);
        Self {
            shape: Vec::new(),
            data: ArrayData::Unicode {
                width,
                values: vec![value.to_string()],
            },
        }
    }

    /// Dimensions; empty for a 0-d scalar.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// Element type.
    pub fn dtype(&self) -> DType {
        self.data.dtype()
    }

    /// Number of elements (1 for a 0-d scalar).
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// True when the array has no elements.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The typed elements in C order.
    pub fn data(&self) -> &ArrayData {
        &self.data
    }

    /// Consumes the array, returning its typed elements in C order.
    pub fn into_data(self) -> ArrayData {
        self.data
    }

    /// All elements as `f64` in C order (bool as 0/1; 64-bit integers above 2^53 round).
    pub fn to_f64(&self) -> Result<Vec<f64>> {
        self.map_numeric("f64", |x| x, |x| x as f64)
    }

    /// All elements as `f32` in C order (f64 values round to nearest).
    pub fn to_f32(&self) -> Result<Vec<f32>> {
        self.map_numeric("f32", |x| x as f32, |x| x)
    }

    /// All elements as `i64` in C order. Floats are accepted only when every value is an integer in range,
    /// because some converted body models store face indices as floats.
    pub fn to_i64(&self) -> Result<Vec<i64>> {
        let wrong = |index: usize, found: String| {
            PyIoError::value(
                format!("element {index} of a {} array", self.dtype()),
                "a value that fits i64",
                found,
            )
        };
        let from_float = |values: Vec<f64>| {
            values
                .into_iter()
                .enumerate()
                .map(|(i, x)| {
                    // 2^63 is exactly representable; the valid range is [-2^63, 2^63).
                    if x.fract() == 0.0 && x >= -(2f64.powi(63)) && x < 2f64.powi(63) {
                        Ok(x as i64)
                    } else {
                        Err(wrong(i, x.to_string()))
                    }
                })
                .collect()
        };
        match &self.data {
            ArrayData::Bool(v) => Ok(v.iter().map(|&b| i64::from(b)).collect()),
            ArrayData::U8(v) => Ok(v.iter().map(|&x| i64::from(x)).collect()),
            ArrayData::I8(v) => Ok(v.iter().map(|&x| i64::from(x)).collect()),
            ArrayData::I16(v) => Ok(v.iter().map(|&x| i64::from(x)).collect()),
            ArrayData::U16(v) => Ok(v.iter().map(|&x| i64::from(x)).collect()),
            ArrayData::I32(v) => Ok(v.iter().map(|&x| i64::from(x)).collect()),
            ArrayData::U32(v) => Ok(v.iter().map(|&x| i64::from(x)).collect()),
            ArrayData::I64(v) => Ok(v.clone()),
            ArrayData::U64(v) => v
                .iter()
                .enumerate()
                .map(|(i, &x)| i64::try_from(x).map_err(|_| wrong(i, x.to_string())))
                .collect(),
            ArrayData::F32(v) => from_float(v.iter().map(|&x| f64::from(x)).collect()),
            ArrayData::F64(v) => from_float(v.clone()),
            ArrayData::Unicode { .. } => Err(self.not_numeric("i64")),
        }
    }

    /// The strings of a `<U` array in C order.
    pub fn to_strings(&self) -> Result<Vec<String>> {
        match &self.data {
            ArrayData::Unicode { values, .. } => Ok(values.clone()),
            _ => Err(PyIoError::value(
                "array",
                "a <U string array",
                self.dtype().descr(),
            )),
        }
    }

    /// False if any float element is NaN or infinite; integer, bool and string arrays are always finite.
    pub fn all_finite(&self) -> bool {
        match &self.data {
            ArrayData::F32(v) => v.iter().all(|x| x.is_finite()),
            ArrayData::F64(v) => v.iter().all(|x| x.is_finite()),
            _ => true,
        }
    }

    fn not_numeric(&self, target: &str) -> PyIoError {
        PyIoError::value(
            format!("conversion to {target}"),
            "a numeric array",
            self.dtype().descr(),
        )
    }

    /// Converts every numeric variant; `from64` handles f64 (the only lossy source for f32 targets).
    fn map_numeric<T>(
        &self,
        target: &str,
        from64: impl Fn(f64) -> T,
        from32: impl Fn(f32) -> T,
    ) -> Result<Vec<T>> {
        Ok(match &self.data {
            ArrayData::Bool(v) => v.iter().map(|&b| from64(f64::from(u8::from(b)))).collect(),
            ArrayData::U8(v) => v.iter().map(|&x| from64(f64::from(x))).collect(),
            ArrayData::I8(v) => v.iter().map(|&x| from64(f64::from(x))).collect(),
            ArrayData::I16(v) => v.iter().map(|&x| from64(f64::from(x))).collect(),
            ArrayData::U16(v) => v.iter().map(|&x| from64(f64::from(x))).collect(),
            ArrayData::I32(v) => v.iter().map(|&x| from64(f64::from(x))).collect(),
            ArrayData::U32(v) => v.iter().map(|&x| from64(f64::from(x))).collect(),
            ArrayData::I64(v) => v.iter().map(|&x| from64(x as f64)).collect(),
            ArrayData::U64(v) => v.iter().map(|&x| from64(x as f64)).collect(),
            ArrayData::F32(v) => v.iter().map(|&x| from32(x)).collect(),
            ArrayData::F64(v) => v.iter().map(|&x| from64(x)).collect(),
            ArrayData::Unicode { .. } => return Err(self.not_numeric(target)),
        })
    }

    /// Builds an array from raw little-endian bytes laid out in C or Fortran order, checking the byte
    /// count against the shape before allocating anything.
    pub(crate) fn from_raw(
        dtype: DType,
        shape: Vec<usize>,
        fortran_order: bool,
        raw: &[u8],
        origin: &Origin,
    ) -> Result<Self> {
        let expected = checked_numel(&shape).and_then(|n| n.checked_mul(dtype.item_size()));
        if expected != Some(raw.len()) {
            return Err(PyIoError::DataLength {
                origin: origin.clone(),
                shape: shape.iter().map(|&d| d as u64).collect(),
                dtype: dtype.descr(),
                expected: expected.map_or(u64::MAX, |n| n as u64),
                found: raw.len() as u64,
            });
        }
        let mut data = ArrayData::decode(dtype, raw, origin)?;
        if fortran_order && shape.len() > 1 {
            data = data.gather(0, &shape, &fortran_strides(&shape));
        }
        Self::new(shape, data).map_err(|e| e.at(origin))
    }

    /// Writes the elements' little-endian bytes in bounded chunks (no full second copy in memory).
    pub(crate) fn write_data(&self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        const CHUNK_ELEMENTS: usize = 1 << 14;
        let mut buf = Vec::new();
        let mut start = 0;
        while start < self.len() {
            let end = (start + CHUNK_ELEMENTS).min(self.len());
            buf.clear();
            self.data.encode_range(start..end, &mut buf);
            out.write_all(&buf)?;
            start = end;
        }
        Ok(())
    }

    /// Number of payload bytes [`Self::write_data`] writes.
    pub(crate) fn data_size(&self) -> u64 {
        self.len() as u64 * self.dtype().item_size() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gather_honours_offset_and_strides() {
        // A 2x2 view with strides (4, 1) starting at 1 inside a 0..12 storage picks 1,2,5,6.
        let storage = ArrayData::I64((0..12).collect());
        assert_eq!(strided_extent(12, 1, &[2, 2], &[4, 1]), Some(4));
        assert_eq!(
            storage.gather(1, &[2, 2], &[4, 1]),
            ArrayData::I64(vec![1, 2, 5, 6])
        );
        // 0-d views take a single element.
        assert_eq!(storage.gather(7, &[], &[]), ArrayData::I64(vec![7]));
    }

    #[test]
    fn strided_extent_rejects_views_past_the_end() {
        assert_eq!(strided_extent(12, 1, &[3, 4], &[4, 1]), None);
        assert_eq!(strided_extent(12, 0, &[usize::MAX, 2], &[1, 1]), None);
        assert_eq!(strided_extent(0, 5, &[0, 3], &[1, 1]), Some(0));
    }

    #[test]
    fn fortran_raw_is_reordered_to_c() {
        // Fortran bytes of [[0,1,2],[3,4,5]] are 0,3,1,4,2,5.
        let raw: Vec<u8> = [0i32, 3, 1, 4, 2, 5]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let a = NpyArray::from_raw(DType::I32, vec![2, 3], true, &raw, &Origin::default()).unwrap();
        assert_eq!(a.to_i64().unwrap(), vec![0, 1, 2, 3, 4, 5]);
    }

    #[test]
    fn from_raw_rejects_wrong_length_without_allocating_the_claim() {
        let err = NpyArray::from_raw(
            DType::F64,
            vec![1_000_000, 1_000_000],
            false,
            &[0; 8],
            &Origin::file("x.npy"),
        )
        .unwrap_err();
        assert!(
            matches!(
                err,
                PyIoError::DataLength {
                    expected: 8_000_000_000_000,
                    found: 8,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn conversions() {
        let a = NpyArray::from_f64(&[3], vec![1.0, -2.0, 3.5]).unwrap();
        assert_eq!(a.to_f32().unwrap(), vec![1.0, -2.0, 3.5]);
        assert!(a.to_i64().unwrap_err().to_string().contains("3.5"));
        assert_eq!(
            NpyArray::from_f64(&[2], vec![4.0, -1.0])
                .unwrap()
                .to_i64()
                .unwrap(),
            vec![4, -1]
        );
        let big = NpyArray::new(vec![1], ArrayData::U64(vec![u64::MAX])).unwrap();
        assert!(big.to_i64().is_err());
        assert_eq!(
            NpyArray::from_bool(&[2], vec![true, false])
                .unwrap()
                .to_f64()
                .unwrap(),
            vec![1.0, 0.0]
        );
        assert!(NpyArray::scalar_str("x").to_f64().is_err());
        assert!(
            !NpyArray::from_f32(&[2], vec![1.0, f32::NAN])
                .unwrap()
                .all_finite()
        );
        assert!(NpyArray::from_i32(&[1], vec![1]).unwrap().all_finite());
    }

    #[test]
    fn constructors_check_shape_and_width() {
        assert!(NpyArray::from_f32(&[2, 2], vec![0.0; 3]).is_err());
        let s = NpyArray::from_strings(&[2], vec!["ab".into(), "\u{e9}".into()]).unwrap();
        assert_eq!(s.dtype(), DType::Unicode(2));
        assert!(
            NpyArray::new(
                vec![1],
                ArrayData::Unicode {
                    width: 1,
                    values: vec!["ab".into()]
                }
            )
            .is_err()
        );
        assert_eq!(
            NpyArray::from_strings(&[0], vec![]).unwrap().dtype(),
            DType::Unicode(1)
        );
    }

    #[test]
    fn dtype_parsing() {
        let o = Origin::default();
        assert_eq!(DType::from_descr("<f8", &o).unwrap(), DType::F64);
        assert_eq!(DType::from_descr("|b1", &o).unwrap(), DType::Bool);
        assert_eq!(DType::from_descr("<U7", &o).unwrap(), DType::Unicode(7));
        for bad in [">f8", "|O", "|i4", "<f2", "|S3", "=f8", "<c16", "<x", "<U0"] {
            assert!(
                DType::from_descr(bad, &o).is_err(),
                "{bad} should be refused"
            );
        }
        for dtype in [
            DType::Bool,
            DType::U8,
            DType::I16,
            DType::U64,
            DType::F32,
            DType::Unicode(3),
        ] {
            assert_eq!(DType::from_descr(&dtype.descr(), &o).unwrap(), dtype);
        }
    }
}
