//! Writes the pickle numpy stores for a 0-d object array holding a dict of arrays, i.e. what
//! `np.savez(path, smpl=dict(betas=..., ...))` puts in `smpl.npy` after its `|O` header.
//!
//! The pickle uses `numpy.core.multiarray._reconstruct`, which numpy 1.x and 2.x both load without
//! warnings, and no memo (nothing is shared), so the bytes depend only on the input.

use crate::array::{DType, NpyArray};

/// The array flags numpy records in a pickled dtype's state.
const FLAGS_UNICODE: i64 = 8;
const FLAGS_OBJECT: i64 = 63;

struct Pickler {
    out: Vec<u8>,
}

impl Pickler {
    fn op(&mut self, op: u8) {
        self.out.push(op);
    }

    fn int(&mut self, value: i64) {
        if let Ok(small) = u8::try_from(value) {
            self.out.extend([b'K', small]);
        } else if let Ok(word) = i32::try_from(value) {
            self.op(b'J');
            self.out.extend(word.to_le_bytes());
        } else {
            self.out.extend([b'\x8a', 8]);
            self.out.extend(value.to_le_bytes());
        }
    }

    fn str(&mut self, text: &str) {
        self.op(b'X');
        self.out.extend((text.len() as u32).to_le_bytes());
        self.out.extend(text.as_bytes());
    }

    fn global(&mut self, module: &str, name: &str) {
        self.op(b'c');
        self.out.extend(format!("{module}\n{name}\n").as_bytes());
    }

    /// `_reconstruct(ndarray, (0,), b'b')`: an empty array that the following BUILD fills in.
    fn empty_ndarray(&mut self) {
        self.global("numpy.core.multiarray", "_reconstruct");
        self.global("numpy", "ndarray");
        self.int(0);
        self.op(b'\x85');
        self.out.extend(b"C\x01b");
        self.op(b'\x87');
        self.op(b'R');
    }

    /// `numpy.dtype(code, False, True)` + BUILD `(3, order, None, None, None, elsize, alignment, flags)`.
    fn dtype(&mut self, order: &str, code: &str, elsize: i64, alignment: i64, flags: i64) {
        self.global("numpy", "dtype");
        self.str(code);
        self.out.extend(b"\x89\x88\x87R(");
        self.int(3);
        self.str(order);
        self.out.extend(b"NNN");
        for v in [elsize, alignment, flags] {
            self.int(v);
        }
        self.out.extend(b"tb");
    }

    /// A whole array: reconstruct, then BUILD `(1, shape, dtype, False, raw_bytes)`.
    fn ndarray(&mut self, array: &NpyArray) {
        self.empty_ndarray();
        self.op(b'(');
        self.int(1);
        self.op(b'(');
        for &d in array.shape() {
            self.int(d as i64);
        }
        self.op(b't');
        let dtype = array.dtype();
        let order = dtype.byte_order().to_string();
        match dtype {
            DType::Unicode(width) => self.dtype(
                &order,
                &dtype.type_code(),
                4 * width as i64,
                4,
                FLAGS_UNICODE,
            ),
            _ => self.dtype(&order, &dtype.type_code(), -1, -1, 0),
        }
        self.op(b'\x89');
        let size = array.data_size();
        match u32::try_from(size) {
            Ok(small) => {
                self.op(b'B');
                self.out.extend(small.to_le_bytes());
            }
            Err(_) => {
                self.op(b'\x8e');
                self.out.extend(size.to_le_bytes());
            }
        }
        array.data().encode_range(0..array.len(), &mut self.out);
        self.out.extend(b"tb");
    }
}

/// The pickle of a 0-d object array whose single element is `{name: array, ...}` (in the given order).
pub(crate) fn object_array_of_dict(entries: &[(&str, &NpyArray)]) -> Vec<u8> {
    let mut p = Pickler {
        out: b"\x80\x04".to_vec(),
    };
    p.empty_ndarray();
    p.op(b'(');
    p.int(1);
    p.op(b')');
    p.dtype("|", "O8", -1, -1, FLAGS_OBJECT);
    p.op(b'\x89');
    p.out.extend(b"]}(");
    for (name, array) in entries {
        p.str(name);
        p.ndarray(array);
    }
    p.out.extend(b"uatb.");
    p.out
}
