"""Cross-checks the Rust open body against the numpy spec of Anny (anny_numpy_ref.py).

    python3 check_open_body.py --wheel anny-0.6.2-py3-none-any.whl --cases cases.json --out ref.npz \
        [--model open_body_v2.npz --report report.json]

cases.json: {"cases": [{"name": str, "phenotype": {label: value}, "pose": null | (104, 4, 4) nested list}]}
ref.npz gets the reference mesh (faces, face_uv, uv, template) and per case `<name>_rest`,
`<name>_vertices` and `<name>_bone_poses`. With --model, the report says how far the model's
v_template is from the spec's forward pass at the stored phenotype and T-pose deltas (mapped to SMPL's
frame), and whether its faces, UVs and bone labels equal the spec's.
"""
import argparse, json, os, sys, tempfile, zipfile

import numpy as np

# Members the spec reads; the rest of the wheel (SOMA, rigify, topologies, textures) is not unpacked.
NEEDED_PREFIXES = (
    "anny/data/mpfb2/3dobjs/base.obj",
    "anny/data/mpfb2/targets/macrodetails/",
    "anny/data/mpfb2/targets/breast/",
    "anny/data/mpfb2/rigs/standard/rig.default.json",
    "anny/data/mpfb2/rigs/standard/weights.default.json",
    "anny/data/cached/anny.pth",
    "anny/data/keypoints/coco.pth",
)


def load_reference(wheel, workdir):
    with zipfile.ZipFile(wheel) as z:
        for name in z.namelist():
            if name.startswith(NEEDED_PREFIXES):
                z.extract(name, workdir)
    os.environ["ANNY_ROOT"] = os.path.join(workdir, "anny")
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import anny_numpy_ref

    return anny_numpy_ref.AnnyRef()


def anny_to_smpl(points):
    """(x, y, z)_smpl = (x, z, -y)_anny: Z up / facing -Y  ->  Y up / facing +Z."""
    p = np.asarray(points)
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], axis=-1)


def check_model(ref, path):
    model = np.load(path)
    labels = [str(s) for s in model["anny_bone_labels"]]
    phenotype = dict(zip(["gender", "age", "muscle", "weight", "height", "proportions"], model["anny_phenotype"].tolist()))
    out = ref.forward(phenotype, model["anny_tpose_deltas"])
    expected = anny_to_smpl(out["vertices"])
    template = model["v_template"]
    report = {
        "v_template_max_error_m": float(np.abs(template - expected).max()),
        "faces_equal": bool(np.array_equal(model["f"], ref.faces)),
        "ft_equal": bool(np.array_equal(model["ft"], ref.face_uv)),
        "vt_max_error": float(np.abs(model["vt"] - ref.uv).max()),
        "bone_labels_equal": labels == list(ref.bone_labels),
        "shapedirs_shape": list(model["shapedirs"].shape),
        "posedirs_all_zero": bool(not model["posedirs"].any()),
    }
    return report


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--wheel", required=True)
    parser.add_argument("--cases", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--model")
    parser.add_argument("--report")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as workdir:
        ref = load_reference(args.wheel, workdir)
    arrays = dict(faces=ref.faces, face_uv=ref.face_uv, uv=ref.uv, template=ref.template,
                  base_mesh_vertex_indices=ref.base_mesh_vertex_indices)
    with open(args.cases) as f:
        cases = json.load(f)["cases"]
    for case in cases:
        pose = None if case["pose"] is None else np.array(case["pose"], dtype=np.float64)
        out = ref.forward(case["phenotype"], pose)
        arrays[case["name"] + "_rest"] = out["rest_vertices"]
        arrays[case["name"] + "_vertices"] = out["vertices"]
        arrays[case["name"] + "_bone_poses"] = out["bone_poses"]
    np.savez(args.out, **arrays)
    if args.model:
        report = check_model(ref, args.model)
        with open(args.report, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
