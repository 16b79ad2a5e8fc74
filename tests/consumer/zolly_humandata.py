"""Loads pdhuman's HumanData files the way Zolly's training does, through MMHuman3D v0.9.0's
HumanData.load and convert_kps semantics (re-implemented here from the published name tables in
python/tests/data/, because mmhuman3d itself needs mmcv and torch), and checks what Zolly gets.

Usage: zolly_humandata.py DATASET_DIR SMPL_54_EXPECTED H36M_EXPECTED
Prints one line per file: name, samples, smpl_54 joints present, h36m joints present.
"""

import json
import os
import sys

import numpy as np

TABLES = os.path.join(os.path.dirname(__file__), "..", "..", "python", "tests", "data",
                      "mmhuman3d_v0.9.0_keypoint_conventions.json")
CONVENTIONS = json.load(open(TABLES))["conventions"]
BBOX_SCALE = 1.2


def load_human_data(path):
    """HumanData.load: 0-d arrays become their item, the three bookkeeping keys become attributes,
    a 4-column bbox_xywh gets a fifth column of ones; every other key passes through."""
    data, attributes = {}, {}
    with np.load(path, allow_pickle=True) as npz:
        for key, value in dict(npz).items():
            if isinstance(value, np.ndarray) and value.shape == ():
                value = value.item()
            if key in ("__key_strict__", "__data_len__", "__keypoints_compressed__"):
                attributes[key] = value
            elif key == "bbox_xywh" and value.shape[1] == 4:
                data[key] = np.hstack([value, np.ones([value.shape[0], 1])])
            else:
                data[key] = value
    return data, attributes


def convert_kps(keypoints, src, dst, mask):
    """convert_kps(approximate=False): joints matched by name; the mask follows the source mask."""
    src_names, dst_names = CONVENTIONS[src], CONVENTIONS[dst]
    out = np.zeros(keypoints.shape[:-2] + (len(dst_names), keypoints.shape[-1]), keypoints.dtype)
    out_mask = np.zeros(len(dst_names), np.uint8)
    for d, name in enumerate(dst_names):
        if name in src_names:
            s = src_names.index(name)
            out[..., d, :] = keypoints[..., s, :]
            out_mask[d] = mask[s]
    return out, out_mask


def read_exr(path):
    import OpenEXR
    with OpenEXR.File(path) as f:
        channels = f.channels()
        return np.asarray(channels[next(iter(channels))].pixels, np.float64)


def check_file(root, path, smpl_54_expected, h36m_expected):
    data, attributes = load_human_data(path)
    n = int(attributes["__data_len__"])
    assert not attributes["__keypoints_compressed__"]
    counts = []
    for convention, expected in (("smpl_54", smpl_54_expected), ("h36m", h36m_expected)):
        for dim in ("keypoints2d", "keypoints3d"):
            kps, mask = convert_kps(data[dim], "human_data", convention, data[dim + "_mask"])
            assert int(mask.sum()) == expected, (path, convention, dim, int(mask.sum()), expected)
            # Every joint the mask provides is a point in front of the camera with confidence 1.
            if n and dim == "keypoints3d":
                assert np.all(kps[:, mask == 1, 3] == 1) and np.all(kps[:, mask == 1, 2] > 0)
        counts.append(int(mask.sum()))
    # Zolly supervises the 14 LSP joints it predicts: all of them must be provided.
    lsp, lsp_mask = convert_kps(data["keypoints2d"], "human_data", "lsp", data["keypoints2d_mask"])
    assert lsp_mask.sum() == 14, (path, lsp_mask)
    misc = data["misc"]
    body = json.load(open(os.path.join(root, "dataset.json")))["body"]
    assert str(misc["body_model"]) == body["file_name"] and str(misc["body_model_sha256"]) == body["sha256"]
    assert int(misc["body_model_vertices"]) == body["vertices"]
    records = {}
    for split in ("train", "test"):
        p = os.path.join(root, "samples", f"{split}.jsonl")
        if os.path.exists(p):
            for line in open(p):
                r = json.loads(line)
                records[r["files"]["rgb"]["path"]] = r
    for i in range(n):
        r = records[str(data["image_path"][i])]
        depth = read_exr(os.path.join(root, r["files"]["depth"]["path"]))
        # The box: the tight box of the depth image's body pixels, scaled 1.2 about its centre.
        rows, cols = np.nonzero(depth > 0)
        x0, y0, x1, y1 = cols.min(), rows.min(), cols.max() + 1, rows.max() + 1
        w, h = x1 - x0, y1 - y0
        expected_box = [x0 + w / 2 - 0.6 * w, y0 + h / 2 - 0.6 * h, 1.2 * w, 1.2 * h, 1.0]
        np.testing.assert_allclose(data["bbox_xywh"][i], expected_box, rtol=1e-6, atol=1e-4)
        # Zolly's distortion target: transl z / depth; its maximum is distortion_max.
        transl_z = float(data["smpl"]["transl"][i, 2])
        d_max = (transl_z / depth[depth > 0]).max()
        assert abs(float(data["distortion_max"][i]) - d_max) <= 1e-5 * d_max, (path, i, data["distortion_max"][i], d_max)
    return n, counts


def main():
    root, smpl_54_expected, h36m_expected = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    folder = os.path.join(root, "humandata")
    for name in sorted(os.listdir(folder)):
        n, (smpl_54, h36m) = check_file(root, os.path.join(folder, name), smpl_54_expected, h36m_expected)
        print(f"{name} samples {n} smpl_54 {smpl_54}/54 h36m {h36m}/17")


if __name__ == "__main__":
    main()
