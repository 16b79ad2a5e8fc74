//! python3 with numpy for the tests: running scripts, and writing bodies as SMPL-format files.

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use pdhuman_body::{BodyModelParts, NUM_BODY_JOINTS, NUM_POSE_BASIS};

/// Runs a python3 script with arguments, failing the test with python's stderr if it fails.
pub fn python(script: &str, args: &[&OsStr]) -> String {
    let output = std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("python3 with numpy is installed for the tests");
    assert!(
        output.status.success(),
        "python3 failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// The parts as JSON for the python writers below (floats print exactly, so nothing is lost).
fn parts_json(parts: &BodyModelParts) -> String {
    let vertex_count = parts.v_template.len();
    let mut j_regressor = vec![0.0; NUM_BODY_JOINTS * vertex_count];
    for (joint, row) in parts.j_regressor.iter().enumerate() {
        for &(vertex, weight) in row {
            j_regressor[joint * vertex_count + vertex as usize] = weight;
        }
    }
    let posedirs = parts
        .posedirs
        .clone()
        .unwrap_or_else(|| vec![0.0; vertex_count * 3 * NUM_POSE_BASIS]);
    let extras: BTreeMap<_, _> = parts
        .extras
        .iter()
        .map(|(name, mask)| {
            (
                name,
                serde_json::json!({"h": mask.height, "w": mask.width, "data": mask.data}),
            )
        })
        .collect();
    serde_json::json!({
        "v_template": parts.v_template.as_flattened(),
        "f": parts.faces.as_flattened(),
        "shapedirs": parts.shapedirs,
        "num_betas": parts.num_betas,
        "posedirs": posedirs,
        "J_regressor": j_regressor,
        "weights": parts.weights.as_flattened(),
        "parents": parts.parents.map(|parent| parent.map_or(-1, |p| p as i64)),
        "vt": parts.uvs.as_ref().map(|uvs| uvs.vt.as_flattened().to_vec()),
        "ft": parts.uvs.as_ref().map(|uvs| uvs.ft.as_flattened().to_vec()),
        "gender": parts.gender.as_str(),
        "extras": extras,
    })
    .to_string()
}

/// Python that turns the JSON of [`parts_json`] (argv[1]) into the dict `a` of SMPL-format arrays,
/// laid out and typed as the SMPL release files are (float32, uint32 faces, 2^32-1 as root parent).
const SMPL_ARRAYS_PY: &str = r#"
import json, sys
import numpy as np
d = json.load(open(sys.argv[1]))
V = len(d["v_template"]) // 3
a = {
    "v_template": np.array(d["v_template"], np.float32).reshape(V, 3),
    "f": np.array(d["f"], np.uint32).reshape(-1, 3),
    "shapedirs": np.array(d["shapedirs"], np.float32).reshape(V, 3, d["num_betas"]),
    "posedirs": np.array(d["posedirs"], np.float32).reshape(V, 3, 207),
    "J_regressor": np.array(d["J_regressor"], np.float32).reshape(24, V),
    "weights": np.array(d["weights"], np.float32).reshape(V, 24),
    "kintree_table": np.array([[4294967295] + d["parents"][1:], list(range(24))], np.int64),
}
if d["vt"] is not None:
    a["vt"] = np.array(d["vt"], np.float32).reshape(-1, 2)
    a["ft"] = np.array(d["ft"], np.uint32).reshape(-1, 3)
for name, m in d["extras"].items():
    a[name] = np.array(m["data"], np.uint8).reshape(m["h"], m["w"])
a["gender"] = np.array(d["gender"])
"#;

/// Writes `parts` as an SMPL-format `.npz` with numpy, after running `edit` (python that may change
/// the dict `a`, to make broken files). Returns the path.
pub fn write_smpl_npz(dir: &Path, name: &str, parts: &BodyModelParts, edit: &str) -> PathBuf {
    run_writer(
        dir,
        name,
        parts,
        &format!("{edit}\nnp.savez(sys.argv[2], **a)\n"),
    )
}

/// Writes `parts` as a pickle laid out like the SMPL release `.pkl` files (protocol 2; chumpy `Ch`
/// objects for the dense arrays, a scipy `csc_matrix` for `J_regressor`, no gender), using stand-in
/// `chumpy.ch.Ch` and `scipy.sparse._csc.csc_matrix` classes in fake modules under `dir`. `edit` may
/// change the dict `d` before it is pickled.
pub fn write_smpl_pkl(dir: &Path, name: &str, parts: &BodyModelParts, edit: &str) -> PathBuf {
    let script = format!(
        r#"
import os, pickle
fake = os.path.join(os.path.dirname(sys.argv[2]), "fake_modules")
for package in ["chumpy", "scipy", "scipy/sparse"]:
    os.makedirs(os.path.join(fake, package), exist_ok=True)
    open(os.path.join(fake, package, "__init__.py"), "w").close()
with open(os.path.join(fake, "chumpy", "ch.py"), "w") as out:
    out.write("class Ch(object):\n    def __init__(self, x):\n        self.x = x\n")
with open(os.path.join(fake, "scipy", "sparse", "_csc.py"), "w") as out:
    out.write("class csc_matrix(object):\n"
              "    def __init__(self, data, indices, indptr, shape):\n"
              "        self.data, self.indices, self.indptr, self._shape = data, indices, indptr, shape\n")
sys.path.insert(0, fake)
from chumpy.ch import Ch
from scipy.sparse._csc import csc_matrix

J = a.pop("J_regressor").astype(np.float64)
columns = [np.nonzero(J[:, c])[0] for c in range(J.shape[1])]
indptr = np.cumsum([0] + [len(rows) for rows in columns]).astype(np.int32)
indices = np.concatenate(columns).astype(np.int32)
data = np.concatenate([J[rows, c] for c, rows in enumerate(columns)])
del a["gender"]
d = {{k: Ch(v) if k in ("v_template", "shapedirs", "posedirs", "weights") else v for k, v in a.items()}}
d["J_regressor"] = csc_matrix(data, indices, indptr, J.shape)
d["bs_style"] = "lbs"
{edit}
with open(sys.argv[2], "wb") as out:
    pickle.dump(d, out, protocol=2)
"#
    );
    run_writer(dir, name, parts, &script)
}

/// Runs [`SMPL_ARRAYS_PY`] on `parts`, then `tail`, which writes the file `dir/name` (argv[2]).
fn run_writer(dir: &Path, name: &str, parts: &BodyModelParts, tail: &str) -> PathBuf {
    let json = dir.join(format!("{name}.json"));
    std::fs::write(&json, parts_json(parts)).unwrap();
    let path = dir.join(name);
    python(
        &format!("{SMPL_ARRAYS_PY}\n{tail}"),
        &[json.as_os_str(), path.as_os_str()],
    );
    path
}

/// Writes a `(J, V)` regressor as `dir/name` with numpy's `np.save` (float32, as SPIN's files).
pub fn write_regressor_npy(
    dir: &Path,
    name: &str,
    rows: &[Vec<(u32, f64)>],
    vertex_count: usize,
) -> PathBuf {
    let path = dir.join(name);
    let entries: Vec<(usize, u32, f64)> = rows
        .iter()
        .enumerate()
        .flat_map(|(j, row)| row.iter().map(move |&(v, w)| (j, v, w)))
        .collect();
    let json = serde_json::json!({"shape": [rows.len(), vertex_count], "entries": entries});
    python(
        "import json, sys, numpy as np\n\
         d = json.loads(sys.argv[1])\n\
         a = np.zeros(d['shape'], np.float32)\n\
         for j, v, w in d['entries']:\n    a[j, v] = w\n\
         np.save(sys.argv[2], a)\n",
        &[OsStr::new(&json.to_string()), path.as_os_str()],
    );
    path
}
