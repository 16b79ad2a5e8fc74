//! torch "zip" checkpoints (`torch.save` since PyTorch 1.6), read without torch.
//!
//! The archive holds `<prefix>/data.pkl` and one raw little-endian storage per `<prefix>/data/<key>`.
//! Tensors are pickled as `torch._utils._rebuild_tensor_v2(storage, offset, size, stride, ...)` where
//! the storage is a persistent id `('storage', torch.FloatStorage, key, location, numel)`; views keep
//! the full storage, so offset and stride must be honoured.

use std::collections::BTreeMap;
use std::io::{Cursor, Read, Seek};
use std::path::Path;

use zip::ZipArchive;

use crate::array::{ArrayData, DType, NpyArray, checked_numel, strided_extent};
use crate::error::{Origin, PyIoError, Result};
use crate::npz::read_zip_member;
use crate::pickle::{self, PyValue, vm};

/// Loads a torch checkpoint file. Tensors (and `nn.Parameter`s) become [`PyValue::Array`] in their
/// storage dtype and in C order; `OrderedDict`s become [`PyValue::Dict`].
pub fn load_torch(path: impl AsRef<Path>) -> Result<PyValue> {
    let path = path.as_ref();
    let (bytes, origin) = crate::error::read_file(path)?;
    load_torch_from_bytes(&bytes, &origin)
}

/// Loads a torch checkpoint held in memory, e.g. a member read straight from a wheel; `origin` names it.
pub fn load_torch_from_bytes(bytes: &[u8], origin: &Origin) -> Result<PyValue> {
    let mut archive = ZipArchive::new(Cursor::new(bytes)).map_err(|source| PyIoError::Zip {
        origin: origin.clone(),
        source,
    })?;
    let names: Vec<String> = (0..archive.len())
        .map(|i| archive.name_for_index(i).unwrap_or_default().to_string())
        .collect();
    let pickle_name = names
        .iter()
        .find(|n| n.ends_with("/data.pkl") || *n == "data.pkl")
        .ok_or_else(|| PyIoError::MissingKey {
            origin: origin.clone(),
            key: "<prefix>/data.pkl".into(),
            available: names.clone(),
        })?
        .clone();
    let prefix = &pickle_name[..pickle_name.len() - "data.pkl".len()];
    let mut storages = Storages {
        archive: &mut archive,
        names: &names,
        prefix,
        origin,
        loaded: BTreeMap::new(),
    };
    if let Some(order) = storages.member(&format!("{prefix}byteorder"))?
        && order != b"little"
    {
        return Err(PyIoError::Value {
            origin: origin.child(&format!("{prefix}byteorder")),
            what: "storage byte order".into(),
            expected: "little".into(),
            found: String::from_utf8_lossy(&order).into_owned(),
        });
    }
    let pickle_bytes = storages.member(&pickle_name)?.unwrap_or_default();
    let pickle_origin = origin.child(&pickle_name);
    let mut budget = vm::Budget::for_input(bytes.len());
    vm::load(
        &pickle_bytes,
        &pickle_origin,
        &mut budget,
        &mut |value, budget| {
            let value = pickle::resolve_standard(value, &pickle_origin)?;
            resolve_torch(value, &mut storages, budget).map_err(|e| e.at(&pickle_origin))
        },
    )
}

/// Storage members, decoded once each and shared by every tensor that views them.
struct Storages<'a, R: Read + Seek> {
    archive: &'a mut ZipArchive<R>,
    names: &'a [String],
    prefix: &'a str,
    origin: &'a Origin,
    loaded: BTreeMap<String, ArrayData>,
}

impl<R: Read + Seek> Storages<'_, R> {
    fn member(&mut self, name: &str) -> Result<Option<Vec<u8>>> {
        match self.names.iter().position(|n| n == name) {
            Some(index) => read_zip_member(self.archive, index, &self.origin.child(name)).map(Some),
            None => Ok(None),
        }
    }

    fn get(&mut self, key: &str, dtype: DType, numel: usize) -> Result<&ArrayData> {
        if !self.loaded.contains_key(key) {
            let name = format!("{}data/{key}", self.prefix);
            let origin = self.origin.child(&name);
            let bytes = self.member(&name)?.ok_or_else(|| PyIoError::MissingKey {
                origin: self.origin.clone(),
                key: name.clone(),
                available: self.names.to_vec(),
            })?;
            // Storages may be padded; the pickle's numel says how many elements are real.
            let needed = numel
                .checked_mul(dtype.item_size())
                .filter(|&n| n <= bytes.len())
                .ok_or_else(|| PyIoError::DataLength {
                    origin: origin.clone(),
                    shape: vec![numel as u64],
                    dtype: dtype.descr(),
                    expected: (numel as u64).saturating_mul(dtype.item_size() as u64),
                    found: bytes.len() as u64,
                })?;
            let data = ArrayData::decode(dtype, &bytes[..needed], &origin)?;
            self.loaded.insert(key.to_string(), data);
        }
        self.loaded
            .get(key)
            .ok_or_else(|| PyIoError::value("storage cache", key.to_string(), "nothing"))
    }
}

fn storage_dtype(class: &str) -> Option<DType> {
    Some(match class {
        "DoubleStorage" => DType::F64,
        "FloatStorage" => DType::F32,
        "LongStorage" => DType::I64,
        "IntStorage" => DType::I32,
        "ShortStorage" => DType::I16,
        "CharStorage" => DType::I8,
        "ByteStorage" => DType::U8,
        "BoolStorage" => DType::Bool,
        _ => return None,
    })
}

fn resolve_torch<R: Read + Seek>(
    value: PyValue,
    storages: &mut Storages<'_, R>,
    budget: &mut vm::Budget,
) -> Result<PyValue> {
    let PyValue::Reduce { callable, args } = &value else {
        return Ok(value);
    };
    if callable.is_global("torch._utils", "_rebuild_parameter") {
        return match args.as_items() {
            Some([data @ PyValue::Array(_), ..]) => Ok(data.clone()),
            _ => Err(PyIoError::value(
                "torch _rebuild_parameter arguments",
                "(tensor, requires_grad, hooks)",
                args.describe(),
            )),
        };
    }
    if !callable.is_global("torch._utils", "_rebuild_tensor_v2") {
        return Ok(value);
    }
    let bad = |what: &str, expected: &str, found: String| {
        PyIoError::value(format!("torch tensor {what}"), expected, found)
    };
    let Some([PyValue::PersistentId(pid), offset, size, stride, ..]) = args.as_items() else {
        return Err(bad(
            "arguments",
            "(storage, offset, size, stride, ...)",
            args.describe(),
        ));
    };
    let Some([kind, class, key, _location, numel]) = pid.as_items() else {
        return Err(bad(
            "storage id",
            "('storage', class, key, location, numel)",
            pid.describe(),
        ));
    };
    let class_name = match class {
        PyValue::Global { module, name }
            if module == "torch" && kind.as_str() == Some("storage") =>
        {
            name
        }
        _ => {
            return Err(bad(
                "storage id",
                "('storage', torch.<Type>Storage, ...)",
                format!("({}, {})", kind.describe(), class.describe()),
            ));
        }
    };
    let dtype = storage_dtype(class_name).ok_or_else(|| {
        bad(
            "storage type",
            "Double/Float/Long/Int/Short/Char/Byte/BoolStorage",
            class_name.clone(),
        )
    })?;
    let key = key
        .as_str()
        .ok_or_else(|| bad("storage key", "a str", key.describe()))?;
    let to_usize = |v: &PyValue, what: &str| {
        v.as_i64()
            .and_then(|i| usize::try_from(i).ok())
            .ok_or_else(|| bad(what, "a non-negative int", v.describe()))
    };
    let dims = |v: &PyValue, what: &str| -> Result<Vec<usize>> {
        v.as_items()
            .ok_or_else(|| bad(what, "a tuple of ints", v.describe()))?
            .iter()
            .map(|d| to_usize(d, what))
            .collect()
    };
    let (numel, offset, shape, strides) = (
        to_usize(numel, "storage numel")?,
        to_usize(offset, "offset")?,
        dims(size, "size")?,
        dims(stride, "stride")?,
    );
    if shape.len() != strides.len() {
        return Err(bad(
            "stride",
            &format!("{} strides, one per dimension", shape.len()),
            strides.len().to_string(),
        ));
    }
    let view_numel = checked_numel(&shape).ok_or_else(|| {
        bad(
            "size",
            "a size whose element count fits in memory",
            format!("{shape:?}"),
        )
    })?;
    budget.spend(
        (view_numel as u64).saturating_mul(dtype.item_size() as u64),
        &Origin::default(),
    )?;
    let storage = storages.get(key, dtype, numel)?;
    strided_extent(storage.len(), offset, &shape, &strides).ok_or_else(|| {
        bad(
            "view",
            &format!(
                "offset and strides inside its storage of {} elements",
                storage.len()
            ),
            format!("offset {offset}, size {shape:?}, stride {strides:?}"),
        )
    })?;
    NpyArray::new(shape.clone(), storage.gather(offset, &shape, &strides)).map(PyValue::Array)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::npz::NpzReader;
    use crate::test_python::{python, temp_dir};

    /// Writes a torch-format zip without torch: stand-in `torch` modules give the GLOBAL names, a
    /// persistent_id hook the storage ids. Expected views come from numpy's `as_strided`.
    const FAKE_TORCH: &str = r#"
import sys, os, pickle, zipfile, collections, numpy as np
d = sys.argv[1] if len(sys.argv) > 1 else DIR
os.makedirs(os.path.join(d, 'torch'), exist_ok=True)
open(os.path.join(d, 'torch', '__init__.py'), 'w').write(''.join(f'class {n}Storage: pass\n' for n in ['Double', 'Float', 'Long', 'Int', 'Bool', 'Half']))
open(os.path.join(d, 'torch', '_utils.py'), 'w').write('def _rebuild_tensor_v2(*a): pass\ndef _rebuild_parameter(*a): pass\n')
sys.path.insert(0, d)
import torch, torch._utils
class Storage:
    def __init__(self, cls, key, array): self.cls, self.key, self.array = cls, key, array
class Tensor:
    def __init__(self, storage, offset, size, stride): self.args = (storage, offset, size, stride)
    def __reduce__(self): return (torch._utils._rebuild_tensor_v2, self.args + (False, collections.OrderedDict()))
    def numpy(self):
        s, offset, size, stride = self.args
        return np.array(np.lib.stride_tricks.as_strided(s.array[offset:], shape=size, strides=[x * s.array.itemsize for x in stride]))
class Parameter:
    def __init__(self, t): self.t = t
    def __reduce__(self): return (torch._utils._rebuild_parameter, (self.t, True, collections.OrderedDict()))
class Pickler(pickle.Pickler):
    def persistent_id(self, obj):
        return ('storage', obj.cls, obj.key, 'cpu', obj.array.size) if isinstance(obj, Storage) else None
def save(path, obj, storages, prefix='archive'):
    import io
    buf = io.BytesIO(); Pickler(buf, protocol=2).dump(obj)
    with zipfile.ZipFile(path, 'w') as z:
        z.writestr(prefix + '/data.pkl', buf.getvalue()); z.writestr(prefix + '/byteorder', 'little')
        for s in storages: z.writestr(prefix + '/data/' + s.key, s.array.tobytes())
s0 = Storage(torch.DoubleStorage, '0', np.arange(64.0) * 0.5)
s1 = Storage(torch.FloatStorage, '1', np.linspace(0, 1, 10).astype(np.float32))
s2 = Storage(torch.LongStorage, '2', np.array([5, -6, 7, 2**40, -1], np.int64))
s3 = Storage(torch.IntStorage, '3', np.array([], np.int32))
s4 = Storage(torch.BoolStorage, '4', np.array([True, False, True]))
t = dict(rot=Tensor(s0, 0, (4, 3, 3), (16, 4, 1)), t=Tensor(s1, 2, (2, 3), (1, 2)), scalar=Tensor(s2, 3, (), ()),
         empty=Tensor(s3, 0, (0,), (1,)), shared=Tensor(s0, 5, (2, 2), (8, 1)), flags=Tensor(s4, 0, (3,), (1,)))
obj = collections.OrderedDict(t)
obj['param'] = Parameter(t['rot']); obj['meta'] = dict(names=['a', 'b'], w=0.5)
save(os.path.join(d, 'ok.pth'), obj, [s0, s1, s2, s3, s4])
np.savez(os.path.join(d, 'expected.npz'), **{k: v.numpy() for k, v in t.items()})
save(os.path.join(d, 'oob.pth'), dict(x=Tensor(s1, 5, (3, 3), (3, 1))), [s1])
save(os.path.join(d, 'half.pth'), dict(x=Tensor(Storage(torch.HalfStorage, '0', np.zeros(2, np.float16)), 0, (2,), (1,))), [])
"#;

    #[test]
    fn strided_views_dtypes_and_parameters_match_numpy() {
        let tmp = temp_dir();
        let dir = tmp.path();
        python(&FAKE_TORCH.replace("DIR", &format!("{dir:?}")));
        let value = load_torch(dir.join("ok.pth")).unwrap();
        let mut expected = NpzReader::open(dir.join("expected.npz")).unwrap();
        for name in ["rot", "t", "scalar", "empty", "shared", "flags"] {
            assert_eq!(
                value.require(name).unwrap().as_array(),
                Some(&expected.get(name).unwrap()),
                "tensor {name}"
            );
        }
        assert_eq!(
            value.require("param").unwrap(),
            value.require("rot").unwrap()
        );
        assert_eq!(
            value.require("rot").unwrap().as_array().unwrap().dtype(),
            DType::F64
        );
        assert_eq!(
            value.require("t").unwrap().as_array().unwrap().dtype(),
            DType::F32
        );
        let meta = value.require("meta").unwrap();
        assert_eq!(meta.get("w").and_then(PyValue::as_f64), Some(0.5));
        assert_eq!(
            meta.get("names")
                .and_then(PyValue::as_items)
                .map(|v| v.len()),
            Some(2)
        );

        let oob = load_torch(dir.join("oob.pth")).unwrap_err().to_string();
        assert!(
            oob.contains("oob.pth [archive/data.pkl]") && oob.contains("inside its storage of 10"),
            "{oob}"
        );
        let half = load_torch(dir.join("half.pth")).unwrap_err().to_string();
        assert!(half.contains("HalfStorage"), "{half}");
        let bytes = std::fs::read(dir.join("ok.pth")).unwrap();
        let cut = load_torch_from_bytes(&bytes[..bytes.len() - 30], &Origin::file("cut.pth"))
            .unwrap_err()
            .to_string();
        assert!(cut.contains("cut.pth"), "{cut}");
    }

    /// The real Anny checkpoint, read from the wheel. Golden numbers were derived once with python,
    /// numpy and /work/shared/reference/pth_nontorch.py (numpy's `sum`, hence the tolerance).
    #[test]
    fn anny_checkpoint_from_the_wheel() {
        let Some(home) = std::env::var_os("HOME") else {
            return;
        };
        let wheel = Path::new(&home).join(".cache/pdhuman/anny-0.6.2-py3-none-any.whl");
        if !wheel.exists() {
            eprintln!(
                "skipping: {} not present (pip download anny==0.6.2 --no-deps)",
                wheel.display()
            );
            return;
        }
        let mut archive = ZipArchive::new(std::fs::File::open(&wheel).unwrap()).unwrap();
        let member = "anny/data/cached/anny.pth";
        let index = archive.index_for_name(member).unwrap();
        let bytes = read_zip_member(&mut archive, index, &Origin::member(&wheel, member)).unwrap();
        let anny = load_torch_from_bytes(&bytes, &Origin::member(&wheel, member)).unwrap();

        let array = |key: &str| anny.require(key).unwrap().as_array().unwrap().clone();
        let close =
            |a: f64, b: f64| assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} vs {b}");
        let rot = array("reference_bone_orientations");
        assert_eq!(rot.shape(), &[104, 3, 3]);
        let rot = rot.to_f64().unwrap();
        let row50 = [
            -0.7527580416726144,
            0.5079288249679395,
            -0.41876442000711905,
            -0.05223644690122459,
            -0.6802147774260576,
            -0.7311492393392434,
            -0.6562215207628793,
            -0.5285037041856065,
            0.5385695408670517,
        ];
        assert_eq!(rot[50 * 9..51 * 9], row50);
        assert_eq!(rot[104 * 9 - 1], 0.9966920254242932);
        close(rot.iter().sum(), -78.1938608634056);
        close(rot.iter().map(|x| x.abs()).sum(), 424.6650152450733);

        let heads = array("template_bone_heads");
        assert_eq!((heads.shape(), heads.dtype()), (&[104, 3][..], DType::F64));
        assert_eq!(
            heads.to_f64().unwrap()[..3],
            [0.0, -0.014449999999999985, 0.072685]
        );
        let blend = array("bone_orientation_blendshapes");
        assert_eq!(blend.shape(), &[1136, 104, 3, 3]);
        close(blend.to_f64().unwrap().iter().sum(), -1430.5797595811346);
        assert_eq!(array("bone_heads_blendshapes").shape(), &[1136, 104, 3]);
        close(
            array("bone_template_orientation_matrices")
                .to_f64()
                .unwrap()
                .iter()
                .sum(),
            -145.56202638761786,
        );

        let labels = anny.require("bone_labels").unwrap().as_items().unwrap();
        assert_eq!(
            (labels.len(), labels[0].as_str(), labels[103].as_str()),
            (104, Some("root"), Some("eye.R"))
        );
        let shapes = anny
            .require("blendshape_labels")
            .unwrap()
            .as_items()
            .unwrap();
        assert_eq!(
            (shapes.len(), shapes[0].as_str()),
            (1136, Some("universal:male-newborn-minmuscle-minweight"))
        );
        assert_eq!(anny.get("aim_weight").and_then(PyValue::as_f64), Some(0.5));
        assert_eq!(
            anny.get("bone_orientation_weighting_strategy")
                .and_then(PyValue::as_str),
            Some("skinning_squared")
        );
    }
}
