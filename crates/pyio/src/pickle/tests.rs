//! Pickles written by real Python (numpy, plus stand-in `chumpy` and `scipy.sparse` modules whose
//! GLOBAL names match the real ones), compared against the same arrays saved by `np.savez`.

use std::path::Path;

use super::*;
use crate::array::{ArrayData, NpyArray};
use crate::npz::NpzReader;
use crate::test_python::{python, temp_dir};

/// Stand-ins for chumpy and scipy: pickling only needs their module and class names to match.
fn write_fake_modules(dir: &Path) {
    let files = [
        ("chumpy/__init__.py", ""),
        (
            "chumpy/ch.py",
            "import copyreg\nclass Ch(object):\n    def __init__(self, x):\n        self.x = x\n        self._dirty_vars = set()\n    \
             def __reduce_ex__(self, protocol):\n        state = dict(self.__dict__)\n        del state['_dirty_vars']\n        \
             return (copyreg._reconstructor, (Ch, object, None), state)\n",
        ),
        ("scipy/__init__.py", ""),
        (
            "scipy/sparse/__init__.py",
            "from scipy.sparse._csc import csc_matrix\n",
        ),
        (
            "scipy/sparse/_csc.py",
            "class csc_matrix(object):\n    def __init__(self, data, indices, indptr, shape):\n        \
             self.data, self.indices, self.indptr, self._shape = data, indices, indptr, shape\n        self.maxprint = 50\n",
        ),
    ];
    for (name, text) in files {
        let path = dir.join(name);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }
}

#[test]
fn numpy_arrays_in_pickles_match_np_savez() {
    let tmp = temp_dir();
    let dir = tmp.path();
    python(&format!(
        r#"
import numpy as np, pickle, os
d = {dir:?}
arrays = dict(
    f8=np.arange(12.0).reshape(3, 4), f8_again=np.linspace(-1, 1, 5), fortran=np.asfortranarray(np.arange(6.0).reshape(2, 3)),
    f4=np.array([1.5, -2.25], np.float32), i8=np.array([[1, -2]], np.int64), u4=np.array([7], np.uint32),
    b1=np.array([True, False]), u1=np.arange(3, dtype=np.uint8), s=np.array(['ab', 'c\u00e9']), zero_d=np.array(3.25),
)
np.savez(os.path.join(d, 'expected.npz'), **arrays)
for protocol in (2, 3, 4, 5):
    with open(os.path.join(d, f'p{{protocol}}.pkl'), 'wb') as f:
        pickle.dump(dict(arrays, scalar=np.float64(0.5), label='x', n=3), f, protocol=protocol)
"#
    ));
    let mut expected = NpzReader::open(dir.join("expected.npz")).unwrap();
    for protocol in 2..=5 {
        let value = load_pickle(dir.join(format!("p{protocol}.pkl"))).unwrap();
        for name in expected.names().to_vec() {
            let got = value
                .require(&name)
                .unwrap()
                .as_array()
                .unwrap_or_else(|| panic!("p{protocol} {name} is not an array"));
            assert_eq!(
                got,
                &expected.get(&name).unwrap(),
                "protocol {protocol}, array {name}"
            );
        }
        assert_eq!(
            value.require("scalar").unwrap().to_array().unwrap(),
            NpyArray::scalar_f64(0.5)
        );
        assert_eq!(value.get("label").and_then(PyValue::as_str), Some("x"));
        assert_eq!(value.get("n").and_then(PyValue::as_i64), Some(3));
    }
}

#[test]
fn smpl_like_pickle_with_chumpy_and_sparse() {
    let tmp = temp_dir();
    let dir = tmp.path();
    write_fake_modules(dir);
    python(&format!(
        r#"
import sys, os, pickle, numpy as np
d = {dir:?}
sys.path.insert(0, d)
from chumpy.ch import Ch
from scipy.sparse import csc_matrix
rng = np.random.default_rng(0)
dense = np.where(rng.random((4, 6)) < 0.4, rng.random((4, 6)), 0.0)
cols = [np.nonzero(dense[:, j])[0] for j in range(6)]
indptr = np.cumsum([0] + [len(c) for c in cols]).astype(np.int32)
indices = np.concatenate(cols).astype(np.int32)
data = np.concatenate([dense[c, j] for j, c in enumerate(cols)])
model = dict(v_template=Ch(rng.random((5, 3))), shapedirs=Ch(rng.random((5, 3, 2))), f=np.array([[0, 1, 2]], np.uint32),
             J_regressor=csc_matrix(data, indices, indptr, (4, 6)), kintree_table=np.array([[-1, 0]]), bs_type='lrotmin')
model['alias'] = model['v_template']  # pickled as a memo reference to the object before its BUILD
with open(os.path.join(d, 'model.pkl'), 'wb') as f:
    pickle.dump(model, f, protocol=2)
np.savez(os.path.join(d, 'expected.npz'), v_template=model['v_template'].x, shapedirs=model['shapedirs'].x, J=dense)
"#
    ));
    let model = load_pickle(dir.join("model.pkl")).unwrap();
    let mut expected = NpzReader::open(dir.join("expected.npz")).unwrap();
    let v_template = model.require("v_template").unwrap();
    assert_eq!(v_template.class(), Some(("chumpy.ch", "Ch")));
    assert_eq!(
        v_template.to_array().unwrap(),
        expected.get("v_template").unwrap()
    );
    // Only correct if BUILD mutated the memoised object in place, as Python does.
    assert_eq!(
        model.require("alias").unwrap().to_array().unwrap(),
        expected.get("v_template").unwrap()
    );
    assert_eq!(
        model.require("shapedirs").unwrap().to_array().unwrap(),
        expected.get("shapedirs").unwrap()
    );
    let j = model.require("J_regressor").unwrap();
    assert_eq!(j.class(), Some(("scipy.sparse._csc", "csc_matrix")));
    assert_eq!(j.to_sparse().unwrap().format, SparseFormat::Csc);
    assert_eq!(j.to_array().unwrap(), expected.get("J").unwrap());
    assert_eq!(
        model.require("f").unwrap().to_array().unwrap().data(),
        &ArrayData::U32(vec![0, 1, 2])
    );
    assert_eq!(
        model
            .require("kintree_table")
            .unwrap()
            .to_array()
            .unwrap()
            .to_i64()
            .unwrap(),
        vec![-1, 0]
    );
    assert_eq!(
        model.get("bs_type").and_then(PyValue::as_str),
        Some("lrotmin")
    );
    let err = model.require("posedirs").unwrap_err().to_string();
    assert!(
        err.contains("posedirs") && err.contains("v_template"),
        "{err}"
    );
}

/// Python 2 wrote SMPL: GLOBAL text names, `str` raw data (SHORT_BINSTRING/BINSTRING), int flags, and a
/// dtype shared through the memo after it was BUILT. Hand-assembled here because python3 cannot emit it.
#[test]
fn python2_style_pickle() {
    let mut p = b"\x80\x02}q\x00(U\x01aq\x01cnumpy.core.multiarray\n_reconstruct\nq\x02cnumpy\nndarray\nq\x03K\x00\x85U\x01b\x87Rq\x04(K\x01K\x02\x85cnumpy\ndtype\nq\x05U\x02f8K\x00K\x01\x87Rq\x06(K\x03U\x01<NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tbK\x00U\x10".to_vec();
    p.extend(1.5f64.to_le_bytes());
    p.extend(255.0f64.to_le_bytes()); // contains byte 0x6f.. and 0xe0: non-ASCII latin-1 characters
    p.extend(b"tbU\x01bh\x02h\x03K\x00\x85U\x01b\x87R(K\x01K\x01\x85h\x06K\x00T\x08\x00\x00\x00");
    p.extend((-3.0f64).to_le_bytes());
    p.extend(b"tbU\x01c\x8a\x09\x00\x00\x00\x00\x00\x00\x00\x00\x00u.");
    let value = load_pickle_from_bytes(&p, &Origin::file("py2.pkl")).unwrap();
    assert_eq!(
        value
            .require("a")
            .unwrap()
            .to_array()
            .unwrap()
            .to_f64()
            .unwrap(),
        vec![1.5, 255.0]
    );
    assert_eq!(
        value
            .require("b")
            .unwrap()
            .to_array()
            .unwrap()
            .to_f64()
            .unwrap(),
        vec![-3.0]
    );
    assert_eq!(value.get("c").and_then(PyValue::as_i64), Some(0));
}

#[test]
fn hostile_or_unsupported_pickles_fail_cleanly() {
    let origin = Origin::file("bad.pkl");
    let err = |bytes: &[u8]| load_pickle_from_bytes(bytes, &origin).unwrap_err();
    // EMPTY_SET (protocol 4) is outside the subset: the error names it and its offset.
    let e = err(b"\x80\x04\x8f.");
    assert!(
        matches!(
            e,
            PyIoError::UnsupportedOpcode {
                opcode: 0x8f,
                offset: 2,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("EMPTY_SET") && e.to_string().contains("bad.pkl"));
    // A length far beyond the input is a truncation error, not an allocation.
    assert!(matches!(
        err(b"\x80\x04\x8e\xff\xff\xff\xff\xff\xff\xff\x7f"),
        PyIoError::Truncated { .. }
    ));
    assert!(
        matches!(err(b"\x80\x02K\x01"), PyIoError::Truncated { .. }),
        "no STOP"
    );
    assert!(
        matches!(err(b"\x80\x02t."), PyIoError::Pickle { offset: 2, .. }),
        "TUPLE without MARK"
    );
    assert!(
        matches!(err(b"\x80\x02h\x05."), PyIoError::Pickle { offset: 2, .. }),
        "unknown memo key"
    );
    assert!(
        matches!(err(b"\x80\x02K\x01K\x02a."), PyIoError::Pickle { .. }),
        "APPEND to an int"
    );
    assert!(
        err(b"\x80\x02\x8a\x09\x00\x00\x00\x00\x00\x00\x00\x00\x01.")
            .to_string()
            .contains("64 bits")
    );
    assert!(err(b"\x80\x06N.").to_string().contains("protocol 6"));
    // Each step doubles a list through the memo: 40 steps would be 2^40 elements once copied out.
    let mut bomb = b"\x80\x02]q\x00".to_vec();
    for _ in 0..40 {
        bomb.extend(b"h\x00h\x00\x86q\x00");
    }
    bomb.push(b'.');
    assert!(err(&bomb).to_string().contains("4x the input"));
    // A list that contains itself, and very deep nesting, are refused rather than recursed into.
    assert!(
        err(b"\x80\x02]q\x00h\x00a.")
            .to_string()
            .contains("nesting")
    );
    let mut deep = b"\x80\x02".to_vec();
    deep.extend(std::iter::repeat_n(b"]".as_slice(), 10_000).flatten());
    deep.extend(std::iter::repeat_n(b"a".as_slice(), 9_999).flatten());
    deep.push(b'.');
    assert!(err(&deep).to_string().contains("nesting"));
}
