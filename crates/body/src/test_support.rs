//! Small synthetic SMPL-format models for the tests: SMPL's 24-joint tree with one marker vertex
//! per joint (so `J_regressor` picks joint j's location from vertex j), plus whatever vertices a
//! test adds.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::joints::{Gender, NUM_BODY_JOINTS, NUM_POSE_BASIS, SMPL_PARENTS};
use crate::model::{BodyModelParts, Mask, Uvs};

/// Rest locations of the 24 joints: a plausible stick figure in SMPL's frame (Y up, left at +X).
pub(crate) const JOINTS: [[f64; 3]; NUM_BODY_JOINTS] = [
    [0.0, 0.9, 0.0],      // pelvis
    [0.1, 0.85, 0.0],     // left_hip
    [-0.1, 0.85, 0.0],    // right_hip
    [0.0, 1.0, -0.02],    // spine1
    [0.11, 0.45, 0.01],   // left_knee
    [-0.11, 0.45, 0.01],  // right_knee
    [0.0, 1.12, -0.01],   // spine2
    [0.12, 0.06, -0.02],  // left_ankle
    [-0.12, 0.06, -0.02], // right_ankle
    [0.0, 1.2, 0.0],      // spine3
    [0.13, 0.0, 0.1],     // left_foot
    [-0.13, 0.0, 0.1],    // right_foot
    [0.0, 1.45, 0.0],     // neck
    [0.08, 1.38, 0.0],    // left_collar
    [-0.08, 1.38, 0.0],   // right_collar
    [0.0, 1.55, 0.03],    // head
    [0.2, 1.4, 0.0],      // left_shoulder
    [-0.2, 1.4, 0.0],     // right_shoulder
    [0.5, 1.4, 0.0],      // left_elbow
    [-0.5, 1.4, 0.0],     // right_elbow
    [0.75, 1.4, 0.0],     // left_wrist
    [-0.75, 1.4, 0.0],    // right_wrist
    [0.83, 1.4, 0.0],     // left_hand
    [-0.83, 1.4, 0.0],    // right_hand
];

/// The marker-vertex model with `num_betas` zero shape components and, if asked, zero posedirs.
pub(crate) fn marker_model(num_betas: usize, with_posedirs: bool) -> BodyModelParts {
    let mut parts = BodyModelParts {
        v_template: Vec::new(),
        faces: Vec::new(),
        uvs: None,
        parents: SMPL_PARENTS,
        shapedirs: Vec::new(),
        num_betas,
        posedirs: with_posedirs.then(Vec::new),
        j_regressor: (0..NUM_BODY_JOINTS as u32)
            .map(|j| vec![(j, 1.0)])
            .collect(),
        weights: Vec::new(),
        gender: Gender::Neutral,
        extras: BTreeMap::new(),
    };
    for (joint, location) in JOINTS.iter().enumerate() {
        add_vertex(&mut parts, *location, &[(joint, 1.0)]);
    }
    parts
}

/// Appends a vertex with the given skinning weights and zero blend shapes; returns its index.
pub(crate) fn add_vertex(
    parts: &mut BodyModelParts,
    location: [f64; 3],
    weights: &[(usize, f64)],
) -> usize {
    let mut row = [0.0; NUM_BODY_JOINTS];
    for &(joint, weight) in weights {
        row[joint] = weight;
    }
    parts.v_template.push(location);
    parts.weights.push(row);
    let num_betas = parts.num_betas;
    parts
        .shapedirs
        .extend(std::iter::repeat_n(0.0, 3 * num_betas));
    if let Some(posedirs) = &mut parts.posedirs {
        posedirs.extend(std::iter::repeat_n(0.0, 3 * NUM_POSE_BASIS));
    }
    parts.v_template.len() - 1
}

/// A deterministic pseudo-random value in [-1, 1) (tests need varied but reproducible data).
pub(crate) fn noise(seed: u64) -> f64 {
    let mut x = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(0x2545_F491_4F6C_DD1D);
    x ^= x >> 33;
    x = x.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    x ^= x >> 33;
    (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// A model whose every array is busy: random shapedirs and posedirs, vertices blended over two
/// joints (weights that sum to exactly 1), faces, UVs, a mask and a gender.
pub(crate) fn busy_parts() -> BodyModelParts {
    let mut parts = marker_model(4, true);
    for i in 0..40u64 {
        let joint = (i as usize * 7) % NUM_BODY_JOINTS;
        let other = (joint + 5) % NUM_BODY_JOINTS;
        let location = std::array::from_fn(|k| noise(i * 3 + k as u64));
        add_vertex(&mut parts, location, &[(joint, 0.75), (other, 0.25)]);
    }
    for (i, value) in parts.shapedirs.iter_mut().enumerate() {
        *value = 0.01 * noise(1000 + i as u64);
    }
    for (i, value) in parts.posedirs.iter_mut().flatten().enumerate() {
        *value = 0.01 * noise(50_000 + i as u64);
    }
    parts.j_regressor[15] = vec![(30, 0.25), (31, 0.5), (40, 0.25)];
    let vertex_count = parts.v_template.len() as u32;
    parts.faces = (0..vertex_count - 2).map(|i| [i, i + 1, i + 2]).collect();
    parts.uvs = Some(Uvs {
        vt: (0..10u64)
            .map(|i| [noise(7000 + i).abs(), noise(8000 + i).abs()])
            .collect(),
        ft: (0..parts.faces.len() as u32)
            .map(|i| [i % 10, (i + 3) % 10, (i + 7) % 10])
            .collect(),
    });
    parts.gender = Gender::Female;
    parts.extras.insert(
        "tex_eyes".to_owned(),
        Mask {
            height: 2,
            width: 3,
            data: vec![0, 255, 1, 2, 3, 4],
        },
    );
    parts
}

/// `parts` as a float32 file stores it: every float rounded to the nearest f32.
pub(crate) fn rounded_to_f32(mut parts: BodyModelParts) -> BodyModelParts {
    let round = |value: &mut f64| *value = *value as f32 as f64;
    parts.v_template.iter_mut().flatten().for_each(round);
    parts.shapedirs.iter_mut().for_each(round);
    parts.posedirs.iter_mut().flatten().for_each(round);
    parts
        .j_regressor
        .iter_mut()
        .flatten()
        .for_each(|(_, weight)| round(weight));
    parts.weights.iter_mut().flatten().for_each(round);
    if let Some(uvs) = &mut parts.uvs {
        uvs.vt.iter_mut().flatten().for_each(round);
    }
    parts
}

/// Runs a python3 script with arguments, failing the test with python's stderr if it fails.
pub(crate) fn python(script: &str, args: &[&std::ffi::OsStr]) -> String {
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
pub(crate) fn write_npz_with_python(
    dir: &Path,
    name: &str,
    parts: &BodyModelParts,
    edit: &str,
) -> PathBuf {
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
pub(crate) fn write_pkl_with_python(
    dir: &Path,
    name: &str,
    parts: &BodyModelParts,
    edit: &str,
) -> PathBuf {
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
