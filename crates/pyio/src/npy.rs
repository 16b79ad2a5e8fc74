//! The `.npy` container: magic, version, a Python-literal header dict, then raw C- or Fortran-order data.

use std::io::Write;
use std::path::Path;

use crate::array::{DType, NpyArray};
use crate::error::{Origin, PyIoError, Result};

const MAGIC: &[u8] = b"\x93NUMPY";
/// numpy pads the preamble so the data starts on a 64-byte boundary; we do the same.
const ALIGN: usize = 64;
/// Nesting deeper than this cannot come from numpy and would only risk stack exhaustion.
const MAX_LITERAL_DEPTH: usize = 16;

/// The parsed header fields.
pub(crate) struct Header {
    pub(crate) descr: String,
    pub(crate) fortran_order: bool,
    pub(crate) shape: Vec<usize>,
}

impl NpyArray {
    /// Parses a complete `.npy` file held in memory. `origin` names it in errors.
    pub fn from_npy_bytes(bytes: &[u8], origin: &Origin) -> Result<Self> {
        let (header, data_start) = parse_preamble(bytes, origin)?;
        let dtype = DType::from_descr(&header.descr, origin)?;
        Self::from_raw(
            dtype,
            header.shape,
            header.fortran_order,
            &bytes[data_start..],
            origin,
        )
    }

    /// Reads a `.npy` file.
    pub fn read_npy(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let (bytes, origin) = crate::error::read_file(path)?;
        Self::from_npy_bytes(&bytes, &origin)
    }

    /// Writes this array as a `.npy` stream (C order, header version 1.0 unless the header needs 2.0).
    pub fn write_npy(&self, out: &mut impl Write) -> std::io::Result<()> {
        out.write_all(&preamble(&self.dtype().descr(), self.shape()))?;
        self.write_data(out)
    }

    /// The size in bytes of what [`Self::write_npy`] writes.
    pub fn npy_size(&self) -> u64 {
        preamble(&self.dtype().descr(), self.shape()).len() as u64 + self.data_size()
    }
}

/// Splits off and parses the magic, version and header; returns the header and where the data starts.
pub(crate) fn parse_preamble(bytes: &[u8], origin: &Origin) -> Result<(Header, usize)> {
    let truncated = |offset: usize, needed: usize| PyIoError::Truncated {
        origin: origin.clone(),
        what: ".npy preamble",
        offset: offset as u64,
        needed: needed as u64,
        available: bytes.len().saturating_sub(offset) as u64,
    };
    let bad = |field, expected: &str, found: String| PyIoError::NpyHeader {
        origin: origin.clone(),
        field,
        expected: expected.into(),
        found,
    };
    if bytes.len() < MAGIC.len() + 2 {
        return Err(truncated(0, MAGIC.len() + 2));
    }
    if &bytes[..MAGIC.len()] != MAGIC {
        return Err(bad(
            "magic",
            "\\x93NUMPY",
            format!("{:?}", String::from_utf8_lossy(&bytes[..MAGIC.len()])),
        ));
    }
    let (major, minor) = (bytes[6], bytes[7]);
    let (len_size, utf8) = match (major, minor) {
        (1, 0) => (2, false),
        (2, 0) => (4, false),
        (3, 0) => (4, true),
        _ => {
            return Err(bad(
                "version",
                "1.0, 2.0 or 3.0",
                format!("{major}.{minor}"),
            ));
        }
    };
    let len_end = 8 + len_size;
    let len_bytes = bytes
        .get(8..len_end)
        .ok_or_else(|| truncated(8, len_size))?;
    let header_len = len_bytes
        .iter()
        .rev()
        .fold(0usize, |acc, &b| (acc << 8) | usize::from(b));
    let header_bytes = bytes
        .get(len_end..len_end.saturating_add(header_len))
        .ok_or_else(|| truncated(len_end, header_len))?;
    let text: String = if utf8 {
        std::str::from_utf8(header_bytes)
            .map_err(|e| bad("header", "UTF-8 text", e.to_string()))?
            .to_string()
    } else {
        header_bytes.iter().map(|&b| char::from(b)).collect()
    };
    Ok((parse_header_dict(&text, origin)?, len_end + header_len))
}

/// A Python literal as it may appear in an npy header.
#[derive(Debug, Clone, PartialEq)]
enum Literal {
    Str(String),
    Int(u64),
    Bool(bool),
    None,
    Tuple(Vec<Literal>),
    List(Vec<Literal>),
    Dict(Vec<(Literal, Literal)>),
}

impl Literal {
    fn describe(&self) -> String {
        match self {
            Self::Str(s) => format!("{s:?}"),
            Self::Int(i) => i.to_string(),
            Self::Bool(b) => if *b { "True" } else { "False" }.into(),
            Self::None => "None".into(),
            Self::Tuple(items) => format!("a tuple of {} items", items.len()),
            Self::List(items) => format!("a list of {} items", items.len()),
            Self::Dict(items) => format!("a dict of {} items", items.len()),
        }
    }
}

fn parse_header_dict(text: &str, origin: &Origin) -> Result<Header> {
    let bad = |field, expected: &str, found: String| PyIoError::NpyHeader {
        origin: origin.clone(),
        field,
        expected: expected.into(),
        found,
    };
    let mut parser = LiteralParser {
        chars: text.char_indices().peekable(),
        text,
    };
    let literal = parser
        .value(0)
        .map_err(|found| bad("header", "a Python dict literal", found))?;
    parser.skip_space();
    if let Some((at, _)) = parser.chars.peek() {
        return Err(bad(
            "header",
            "only whitespace after the dict",
            format!("{:?}", &text[*at..]),
        ));
    }
    let Literal::Dict(entries) = literal else {
        return Err(bad("header", "a dict", literal.describe()));
    };
    let field = |name: &'static str| {
        let mut matches = entries
            .iter()
            .filter(|(k, _)| *k == Literal::Str(name.into()));
        match (matches.next(), matches.next()) {
            (Some((_, v)), None) => Ok(v),
            (None, _) => Err(bad(
                name,
                "a key present exactly once",
                "no such key".into(),
            )),
            (Some(_), Some(_)) => Err(bad(
                name,
                "a key present exactly once",
                "a repeated key".into(),
            )),
        }
    };
    if entries.len() != 3 {
        let keys: Vec<String> = entries.iter().map(|(k, _)| k.describe()).collect();
        return Err(bad(
            "header",
            "exactly the keys descr, fortran_order, shape",
            keys.join(", "),
        ));
    }
    let descr = match field("descr")? {
        Literal::Str(s) => s.clone(),
        Literal::List(_) => {
            return Err(PyIoError::UnsupportedDtype {
                origin: origin.clone(),
                descr: "[...]".into(),
                reason: "structured (record) dtypes are not supported",
            });
        }
        other => return Err(bad("descr", "a dtype string", other.describe())),
    };
    let fortran_order = match field("fortran_order")? {
        Literal::Bool(b) => *b,
        other => return Err(bad("fortran_order", "True or False", other.describe())),
    };
    let shape = match field("shape")? {
        Literal::Tuple(dims) => dims
            .iter()
            .map(|d| match d {
                Literal::Int(n) => usize::try_from(*n)
                    .map_err(|_| bad("shape", "dimensions that fit in memory", n.to_string())),
                other => Err(bad("shape", "non-negative integers", other.describe())),
            })
            .collect::<Result<Vec<_>>>()?,
        other => return Err(bad("shape", "a tuple", other.describe())),
    };
    Ok(Header {
        descr,
        fortran_order,
        shape,
    })
}

/// Recursive-descent parser for the literal subset numpy writes (and py2's `3L` integers).
struct LiteralParser<'a> {
    chars: std::iter::Peekable<std::str::CharIndices<'a>>,
    text: &'a str,
}

impl LiteralParser<'_> {
    fn skip_space(&mut self) {
        while self.chars.next_if(|(_, c)| c.is_whitespace()).is_some() {}
    }

    fn found_here(&mut self) -> String {
        match self.chars.peek() {
            // 20 characters, not bytes: a latin-1 header decodes to multi-byte UTF-8.
            Some(&(at, _)) => format!(
                "{:?} at character {at}",
                self.text[at..].chars().take(20).collect::<String>()
            ),
            None => "the end of the header".into(),
        }
    }

    fn value(&mut self, depth: usize) -> std::result::Result<Literal, String> {
        if depth > MAX_LITERAL_DEPTH {
            return Err(format!("nesting deeper than {MAX_LITERAL_DEPTH}"));
        }
        self.skip_space();
        match self.chars.peek().map(|&(_, c)| c) {
            Some(quote @ ('\'' | '"')) => {
                self.chars.next();
                let mut s = String::new();
                loop {
                    match self.chars.next() {
                        Some((_, c)) if c == quote => return Ok(Literal::Str(s)),
                        Some((_, '\\')) => s.extend(self.chars.next().map(|(_, c)| c)),
                        Some((_, c)) => s.push(c),
                        None => return Err("an unterminated string".into()),
                    }
                }
            }
            Some('(') => self.sequence(')', depth).map(Literal::Tuple),
            Some('[') => self.sequence(']', depth).map(Literal::List),
            Some('{') => {
                self.chars.next();
                let mut entries = Vec::new();
                loop {
                    self.skip_space();
                    if self.chars.next_if(|&(_, c)| c == '}').is_some() {
                        return Ok(Literal::Dict(entries));
                    }
                    let key = self.value(depth + 1)?;
                    self.skip_space();
                    if self.chars.next_if(|&(_, c)| c == ':').is_none() {
                        return Err(format!("':' expected, found {}", self.found_here()));
                    }
                    entries.push((key, self.value(depth + 1)?));
                    self.separator('}')?;
                }
            }
            Some(c) if c.is_ascii_digit() => {
                let mut n: u64 = 0;
                while let Some((_, d)) = self.chars.next_if(|(_, c)| c.is_ascii_digit()) {
                    n = n
                        .checked_mul(10)
                        .and_then(|n| n.checked_add(u64::from(d) - u64::from('0')))
                        .ok_or("an integer beyond 2^64")?;
                }
                self.chars.next_if(|&(_, c)| c == 'L');
                Ok(Literal::Int(n))
            }
            Some(c) if c.is_ascii_alphabetic() => {
                let mut word = String::new();
                while let Some((_, c)) = self
                    .chars
                    .next_if(|(_, c)| c.is_ascii_alphanumeric() || *c == '_')
                {
                    word.push(c);
                }
                match word.as_str() {
                    "True" => Ok(Literal::Bool(true)),
                    "False" => Ok(Literal::Bool(false)),
                    "None" => Ok(Literal::None),
                    _ => Err(format!("the name {word:?}")),
                }
            }
            _ => Err(self.found_here()),
        }
    }

    /// Parses `(a, b, )`-style items after the opening bracket at the cursor.
    fn sequence(&mut self, close: char, depth: usize) -> std::result::Result<Vec<Literal>, String> {
        self.chars.next();
        let mut items = Vec::new();
        loop {
            self.skip_space();
            if self.chars.next_if(|&(_, c)| c == close).is_some() {
                return Ok(items);
            }
            items.push(self.value(depth + 1)?);
            self.separator(close)?;
        }
    }

    /// After an item: a comma, or the closing bracket left for the caller's loop to consume.
    fn separator(&mut self, close: char) -> std::result::Result<(), String> {
        self.skip_space();
        match self.chars.peek() {
            Some(&(_, ',')) => {
                self.chars.next();
                Ok(())
            }
            Some(&(_, c)) if c == close => Ok(()),
            _ => Err(format!(
                "',' or '{close}' expected, found {}",
                self.found_here()
            )),
        }
    }
}

/// Magic, version, header length and the space-padded header dict, aligned to [`ALIGN`] bytes.
pub(crate) fn preamble(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = match dims.len() {
        0 => "()".to_string(),
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_text}, }}");
    let pad_to = |fixed: usize| (fixed + dict.len() + 1).div_ceil(ALIGN) * ALIGN - fixed;
    // Version 1.0 stores the header length in 2 bytes; 2.0 in 4.
    let (version, len_size) = if pad_to(MAGIC.len() + 4) <= usize::from(u16::MAX) {
        (1u8, 2)
    } else {
        (2u8, 4)
    };
    let header_len = pad_to(MAGIC.len() + 2 + len_size);
    let mut out = Vec::with_capacity(MAGIC.len() + 2 + len_size + header_len);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[version, 0]);
    out.extend_from_slice(&(header_len as u32).to_le_bytes()[..len_size]);
    out.extend_from_slice(dict.as_bytes());
    out.resize(out.len() + header_len - dict.len() - 1, b' ');
    out.push(b'\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::array::ArrayData;
    use crate::test_python::{python, temp_dir};

    fn npy(header: &str, data: &[u8]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&[1, 0]);
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(data);
        out
    }

    fn origin() -> Origin {
        Origin::file("t.npy")
    }

    #[test]
    fn huge_shape_claims_fail_before_allocating() {
        let bytes = npy(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000, 1000000), }\n",
            &[0; 16],
        );
        let err = NpyArray::from_npy_bytes(&bytes, &origin()).unwrap_err();
        assert!(err.to_string().contains("t.npy"), "{err}");
        assert!(
            matches!(err, PyIoError::DataLength { found: 16, .. }),
            "{err}"
        );
    }

    #[test]
    fn header_errors_are_specific() {
        let cases = [
            (
                "{'descr': '>f8', 'fortran_order': False, 'shape': (1,), }",
                "big-endian",
            ),
            (
                "{'descr': '|O', 'fortran_order': False, 'shape': (), }",
                "object",
            ),
            (
                "{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (1,), }",
                "structured",
            ),
            (
                "{'descr': '<f8', 'fortran_order': 0, 'shape': (1,), }",
                "fortran_order",
            ),
            ("{'descr': '<f8', 'shape': (1,), }", "exactly the keys"),
            (
                "{'descr': '<f8', 'fortran_order': False, 'shape': (1,)",
                "dict literal",
            ),
            (
                "{'descr': '<f8', 'fortran_order': False, 'shape': (-1,), }",
                "dict literal",
            ),
        ];
        for (header, needle) in cases {
            let err = NpyArray::from_npy_bytes(&npy(header, &[0; 8]), &origin()).unwrap_err();
            assert!(err.to_string().contains(needle), "{header}: {err}");
        }
        assert!(NpyArray::from_npy_bytes(b"\x93NUMPY\x01\x00\xff\xff{", &origin()).is_err());
        assert!(NpyArray::from_npy_bytes(b"PK\x03\x04xxxxxxxx", &origin()).is_err());
        let deep = format!("{}{}", "(".repeat(1000), ")".repeat(1000));
        assert!(NpyArray::from_npy_bytes(&npy(&deep, &[]), &origin()).is_err());
    }

    /// Found by fuzzing (fuzz/ target `npy`): a version-1 header is latin-1, so a byte >= 0x80
    /// decodes to a two-byte character, and the error excerpt sliced the text at a byte offset
    /// inside it and panicked.
    #[test]
    fn errors_quote_non_ascii_headers_without_splitting_characters() {
        // The excerpt's 20th byte falls inside the two-byte U+00CB.
        let mut header = b"{'descr': '<f4', 'fortran_order': False".to_vec();
        header.extend_from_slice(b"'shape': (2, 3),  }\xcb\xcb");
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&[1, 0]);
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(&header);
        let err = NpyArray::from_npy_bytes(&bytes, &origin()).unwrap_err();
        let message = err.to_string();
        assert!(
            matches!(
                err,
                PyIoError::NpyHeader {
                    field: "header",
                    ..
                }
            ),
            "{message}"
        );
        assert!(message.starts_with("t.npy: bad .npy header"), "{message}");
        // The excerpt is the 20 characters from the failure point, the non-ASCII ones included.
        assert!(
            message.contains("\"'shape': (2, 3),  }\u{cb}\" at character 39"),
            "{message}"
        );
    }

    #[test]
    fn py2_long_suffix_and_fortran_order() {
        let data: Vec<u8> = [1.0f32, 4.0, 2.0, 5.0, 3.0, 6.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let bytes = npy(
            "{'descr': '<f4', 'fortran_order': True, 'shape': (2L, 3L), }",
            &data,
        );
        let a = NpyArray::from_npy_bytes(&bytes, &origin()).unwrap();
        assert_eq!(a.shape(), &[2, 3]);
        assert_eq!(a.to_f64().unwrap(), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn preamble_is_aligned_and_round_trips() {
        for shape in [vec![], vec![7], vec![2, 3, 4]] {
            let pre = preamble("<f8", &shape);
            assert_eq!(pre.len() % ALIGN, 0);
            let (header, start) = parse_preamble(&pre, &origin()).unwrap();
            assert_eq!(
                (
                    header.descr.as_str(),
                    header.fortran_order,
                    header.shape,
                    start
                ),
                ("<f8", false, shape, pre.len())
            );
        }
        // A 30000-dimensional header does not fit version 1.0's 16-bit length.
        let big = preamble("<f8", &vec![1; 30000]);
        assert_eq!(big[6], 2);
        assert_eq!(
            parse_preamble(&big, &origin()).unwrap().0.shape.len(),
            30000
        );
    }

    /// numpy writes every supported dtype (including Fortran order, 0-d, v2 and v3 headers) and we read it.
    #[test]
    fn reads_what_numpy_writes() {
        let tmp = temp_dir();
        let dir = tmp.path();
        python(&format!(
            r#"
import numpy as np, os
d = {dir:?}
np.save(os.path.join(d, 'b.npy'), np.array([[True, False, True]]))
np.save(os.path.join(d, 'u1.npy'), np.array([0, 255], np.uint8))
np.save(os.path.join(d, 'i1.npy'), np.array([-128, 127], np.int8))
np.save(os.path.join(d, 'i2.npy'), np.array([-32768, 7], np.int16))
np.save(os.path.join(d, 'u2.npy'), np.array([65535], np.uint16))
np.save(os.path.join(d, 'i4.npy'), np.array([-2**31, 5], np.int32))
np.save(os.path.join(d, 'u4.npy'), np.array([2**32 - 1], np.uint32))
np.save(os.path.join(d, 'i8.npy'), np.array([-2**63, 2**62], np.int64))
np.save(os.path.join(d, 'u8.npy'), np.array([2**64 - 1], np.uint64))
np.save(os.path.join(d, 'f4.npy'), np.array([1.5, -0.25], np.float32))
np.save(os.path.join(d, 'f8.npy'), np.asfortranarray(np.arange(24.0).reshape(2, 3, 4)))
np.save(os.path.join(d, 'u.npy'), np.array(['a', 'h\u00e9llo', '\U0001f600']))
np.save(os.path.join(d, 's.npy'), np.float64(2.5))
np.save(os.path.join(d, 'e.npy'), np.zeros((0, 3)))
from numpy.lib import format as f
with open(os.path.join(d, 'v2.npy'), 'wb') as fp: f.write_array(fp, np.arange(3), version=(2, 0))
with open(os.path.join(d, 'v3.npy'), 'wb') as fp: f.write_array(fp, np.arange(3), version=(3, 0))
"#
        ));
        let read = |name: &str| NpyArray::read_npy(dir.join(name)).unwrap();
        assert_eq!(
            read("b.npy").data(),
            &ArrayData::Bool(vec![true, false, true])
        );
        assert_eq!(read("b.npy").shape(), &[1, 3]);
        assert_eq!(read("u1.npy").data(), &ArrayData::U8(vec![0, 255]));
        assert_eq!(read("i1.npy").data(), &ArrayData::I8(vec![-128, 127]));
        assert_eq!(read("i2.npy").data(), &ArrayData::I16(vec![-32768, 7]));
        assert_eq!(read("u2.npy").data(), &ArrayData::U16(vec![65535]));
        assert_eq!(read("i4.npy").data(), &ArrayData::I32(vec![i32::MIN, 5]));
        assert_eq!(read("u4.npy").data(), &ArrayData::U32(vec![u32::MAX]));
        assert_eq!(
            read("i8.npy").data(),
            &ArrayData::I64(vec![i64::MIN, 1 << 62])
        );
        assert_eq!(read("u8.npy").data(), &ArrayData::U64(vec![u64::MAX]));
        assert_eq!(read("f4.npy").data(), &ArrayData::F32(vec![1.5, -0.25]));
        let f8 = read("f8.npy");
        assert_eq!(f8.shape(), &[2, 3, 4]);
        assert_eq!(
            f8.to_f64().unwrap(),
            (0..24).map(f64::from).collect::<Vec<_>>()
        );
        let u = read("u.npy");
        assert_eq!(u.dtype(), DType::Unicode(5));
        assert_eq!(
            u.to_strings().unwrap(),
            vec!["a", "h\u{e9}llo", "\u{1f600}"]
        );
        let s = read("s.npy");
        assert_eq!((s.shape(), s.to_f64().unwrap()), (&[][..], vec![2.5]));
        assert_eq!(read("e.npy").shape(), &[0, 3]);
        assert_eq!(read("v2.npy").to_i64().unwrap(), vec![0, 1, 2]);
        assert_eq!(read("v3.npy").to_i64().unwrap(), vec![0, 1, 2]);
    }

    #[test]
    fn truncated_data_names_the_file() {
        let tmp = temp_dir();
        let dir = tmp.path();
        python(&format!(
            "import numpy as np; np.save({:?}, np.arange(10.0))",
            dir.join("a.npy")
        ));
        let bytes = std::fs::read(dir.join("a.npy")).unwrap();
        let err =
            NpyArray::from_npy_bytes(&bytes[..bytes.len() - 3], &Origin::file(dir.join("a.npy")))
                .unwrap_err();
        assert!(
            matches!(
                err,
                PyIoError::DataLength {
                    expected: 80,
                    found: 77,
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("a.npy"));
    }
}
