//! One fuzz target per input format pdhuman reads. Each takes arbitrary bytes, runs the same entry
//! point the generator uses, and then exercises what a successful parse hands on (conversions,
//! the forward pass, retargeting), so a bug that only shows on a *parsed* value is found too.
//!
//! A target must never panic, abort or allocate what the input merely claims: returning an error
//! is the only acceptable reaction to bad bytes. The libFuzzer binaries in `fuzz_targets/` and the
//! replay harness (`src/bin/replay.rs`) both call these functions.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use pdhuman_body::{BodyModel, NUM_BODY_JOINTS, SmplParams};
use pdhuman_pose::{BvhSkeleton, parse_bvh, retarget_bvh};
use pdhuman_pyio::{NpyArray, NpzReader, Origin, PyValue};

/// Every target by name, in the order `scripts/fuzz.sh` runs them.
pub const TARGETS: &[(&str, fn(&[u8]))] = &[
    ("npy", npy),
    ("npz", npz),
    ("pickle", pickle),
    ("torch", torch),
    ("recipe", recipe),
    ("bvh", bvh),
    ("amass", amass),
    ("environment", environment),
    ("wheel", wheel),
    ("body", body),
];

/// Most members or frames a target walks: enough to reach every code path, bounded so one input
/// cannot make a single execution slow.
const WALK_LIMIT: usize = 64;

/// A `.npy` file, then every conversion a caller may ask of the array.
pub fn npy(data: &[u8]) {
    if let Ok(array) = NpyArray::from_npy_bytes(data, &Origin::file("fuzz.npy")) {
        exercise_array(&array);
    }
}

/// An `.npz` archive: every member as an array and as a pickled object array.
pub fn npz(data: &[u8]) {
    let Ok(mut reader) = NpzReader::new(Cursor::new(data), Origin::file("fuzz.npz")) else {
        return;
    };
    let names: Vec<String> = reader.names().iter().take(WALK_LIMIT).cloned().collect();
    for name in names {
        if let Ok(array) = reader.get(&name) {
            exercise_array(&array);
        }
        if let Ok(value) = reader.get_pickled(&name) {
            exercise_value(&value, 0);
        }
    }
}

/// A pickle stream (SMPL `.pkl`, HumanData object arrays).
pub fn pickle(data: &[u8]) {
    if let Ok(value) = pdhuman_pyio::load_pickle_from_bytes(data, &Origin::file("fuzz.pkl")) {
        exercise_value(&value, 0);
    }
}

/// A torch `.pth` checkpoint (a zip of a pickle and raw storages), as the anny wheel holds them.
pub fn torch(data: &[u8]) {
    if let Ok(value) = pdhuman_pyio::load_torch_from_bytes(data, &Origin::file("fuzz.pth")) {
        exercise_value(&value, 0);
    }
}

/// A recipe; a valid one must survive its own canonical form unchanged.
pub fn recipe(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let source = Path::new("fuzz/recipe.toml");
    let Ok(recipe) = pdhuman_recipe::Recipe::from_str(text, source) else { return };
    let canonical = recipe
        .to_canonical_toml()
        .expect("a parsed recipe serialises to TOML");
    let again = pdhuman_recipe::Recipe::from_str(&canonical, source)
        .unwrap_or_else(|e| panic!("the canonical TOML of a valid recipe is refused: {e}\n{canonical}"));
    assert_eq!(again, recipe, "the canonical TOML changes the recipe:\n{canonical}");
}

/// A BVH file, its forward kinematics and its retargeting onto SMPL with every skeleton map.
pub fn bvh(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(bvh) = parse_bvh(text, Path::new("fuzz.bvh")) else { return };
    let _ = bvh.rest_positions();
    for frame in 0..bvh.frame_count().min(WALK_LIMIT) {
        let _ = bvh.global_rotations(frame);
    }
    for skeleton in [BvhSkeleton::Auto, BvhSkeleton::Cmu, BvhSkeleton::Mixamo] {
        let _ = retarget_bvh(&bvh, skeleton, 1 + bvh.frame_count() / WALK_LIMIT);
    }
}

/// An AMASS-style motion `.npz` (the loader takes a path, as the pose sampler calls it).
pub fn amass(data: &[u8]) {
    let Some((&stride, bytes)) = data.split_first() else { return };
    let path = scratch_file("motion.npz", bytes);
    let _ = pdhuman_pose::load_amass(&path, 1 + usize::from(stride % 4));
}

/// An environment folder holding one map; the first byte picks `.exr` or `.hdr`.
pub fn environment(data: &[u8]) {
    let Some((&kind, bytes)) = data.split_first() else { return };
    let name = if kind % 2 == 0 { "map.exr" } else { "map.hdr" };
    let folder = scratch_dir("environments");
    std::fs::write(folder.join(name), bytes).expect("the scratch folder is writable");
    let _ = pdhuman_render::EnvironmentLibrary::from_folder(&folder);
}

/// A file given as `--wheel`: the whole open-body build, which stops at the first missing or bad
/// member of a small fuzzed zip.
pub fn wheel(data: &[u8]) {
    let path = scratch_file(pdhuman_openbody::WHEEL_FILE_NAME, data);
    let _ = pdhuman_openbody::build_open_body(&path, &mut |_| {});
}

/// A SMPL-format model (`.npz` or `.pkl`, picked by the first byte), then the forward pass and
/// the per-triangle parts that a validated model must support.
pub fn body(data: &[u8]) {
    let Some((&kind, bytes)) = data.split_first() else { return };
    let name = if kind % 2 == 0 { "model.npz" } else { "model.pkl" };
    let path = scratch_file(name, bytes);
    let Ok(model) = BodyModel::load(&path) else { return };
    let mut params = SmplParams {
        betas: vec![0.5; model.num_betas()],
        global_orient: [0.1, 0.2, 0.3],
        body_pose: [[0.2, -0.1, 0.05]; NUM_BODY_JOINTS - 1],
        transl: [0.0, 0.0, 2.0],
    };
    let _ = model.forward(&params);
    params.betas.clear();
    let _ = model.forward(&params);
    let _ = model.triangle_parts();
}

fn exercise_array(array: &NpyArray) {
    let _ = array.to_f64();
    let _ = array.to_f32();
    let _ = array.to_i64();
    let _ = array.to_strings();
    let _ = array.all_finite();
}

/// Walks a parsed Python value the way readers do: conversions to arrays and sparse matrices,
/// dict lookups and descriptions, to a bounded depth.
fn exercise_value(value: &PyValue, depth: usize) {
    let _ = value.describe();
    if let Ok(array) = value.to_array() {
        exercise_array(&array);
    }
    let _ = value.to_sparse();
    let _ = value.class();
    let _ = value.state();
    if depth >= 8 {
        return;
    }
    if let Some(items) = value.as_items() {
        items.iter().take(WALK_LIMIT).for_each(|v| exercise_value(v, depth + 1));
    }
    if let Some(pairs) = value.as_dict() {
        for (key, v) in pairs.iter().take(WALK_LIMIT) {
            if let Some(key) = key.as_str() {
                let _ = value.get(key);
            }
            exercise_value(v, depth + 1);
        }
    }
}

/// Where targets that read files write their input: a directory private to this process
/// (libFuzzer and the replay harness run one input at a time per process). `/dev/shm` when the
/// machine has it, since creating a file on a disk costs milliseconds and would dominate every
/// execution; `PDHUMAN_FUZZ_SCRATCH` overrides.
pub fn scratch_root() -> PathBuf {
    let base = match std::env::var_os("PDHUMAN_FUZZ_SCRATCH") {
        Some(dir) => PathBuf::from(dir),
        None if Path::new("/dev/shm").is_dir() => PathBuf::from("/dev/shm"),
        None => std::env::temp_dir(),
    };
    base.join(format!("pdhuman-fuzz-{}", std::process::id()))
}

/// A fresh, empty folder `name` under [`scratch_root`].
fn scratch_dir(name: &str) -> PathBuf {
    let dir = scratch_root().join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the temporary directory is writable");
    dir
}

fn scratch_file(name: &str, bytes: &[u8]) -> PathBuf {
    let path = scratch_dir("files").join(name);
    std::fs::write(&path, bytes).expect("the scratch folder is writable");
    path
}
