#!/usr/bin/env python3
"""How recognisable our people are to a pose detector trained on real photographs.

Runs MediaPipe Pose (BlazePose full, the model bundled in the `mediapipe==0.10.21` wheel on PyPI)
on the RGB images of one or more pdhuman datasets and scores its 12 limb keypoints (shoulders,
elbows, wrists, hips, knees, ankles) against the records' own 2D joints: the share of images in
which it finds a person, and PCK, the share of the labelled joints it puts within 0.1 of the
body's box size (the larger side of `bbox_xywh`) of ours. Only joints our records mark visible
(`joints_visible`) are scored. A detector that finds the people and their limbs as often in one
dataset as in another finds them as recognisable.

Datasets made from one recipe and seed that differ only in appearance (for example
`appearance.garments = "geometry"` and `"painted"`) hold the same cameras and poses sample for
sample where no image test rejected a draw; only such samples (same id, camera and pose source in
every dataset) are compared.

Usage (mediapipe in its own environment; it is not one of pdhuman's dependencies):
    python3 -m venv /tmp/mp && /tmp/mp/bin/pip install mediapipe==0.10.21
    /tmp/mp/bin/python scripts/pose_detector_check.py DIR_A DIR_B [--split train]
"""

import argparse
import json
import sys
from pathlib import Path

import mediapipe as mp
import numpy as np
from PIL import Image

# BlazePose landmark -> SMPL joint (both name the person's own left and right).
BLAZEPOSE_TO_SMPL = {
    11: 16, 12: 17,  # shoulders
    13: 18, 14: 19,  # elbows
    15: 20, 16: 21,  # wrists
    23: 1, 24: 2,  # hips
    25: 4, 26: 5,  # knees
    27: 7, 28: 8,  # ankles
}
PCK_THRESHOLD = 0.1


def records(dataset, split):
    with open(dataset / "samples" / f"{split}.jsonl") as lines:
        return {r["id"]: r for r in map(json.loads, lines)}


def same_draw(a, b):
    return a["camera"] == b["camera"] and a["body"]["pose_source"] == b["body"]["pose_source"]


def score(dataset, recs, detector):
    """Per sample: found (0/1), and for each scored joint 1 when within the threshold."""
    found, hits = [], []
    for r in recs:
        rgb = np.asarray(Image.open(dataset / r["files"]["rgb"]["path"]).convert("RGB"))
        height, width = rgb.shape[:2]
        result = detector.process(rgb)
        found.append(result.pose_landmarks is not None)
        size = max(r["bbox_xywh"][2], r["bbox_xywh"][3])
        for landmark, joint in BLAZEPOSE_TO_SMPL.items():
            if not r["joints_visible"][joint]:
                continue
            if result.pose_landmarks is None:
                hits.append(0)
                continue
            p = result.pose_landmarks.landmark[landmark]
            error = np.hypot(p.x * width - r["joints2d"][joint][0], p.y * height - r["joints2d"][joint][1])
            hits.append(int(error <= PCK_THRESHOLD * size))
    return np.mean(found), np.mean(hits), len(hits)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("datasets", nargs="+", type=Path)
    parser.add_argument("--split", default="train")
    args = parser.parse_args()
    all_records = [records(d, args.split) for d in args.datasets]
    ids = sorted(
        i
        for i in set.intersection(*(set(r) for r in all_records))
        if all(same_draw(all_records[0][i], r[i]) for r in all_records[1:])
    )
    if not ids:
        sys.exit("no sample is drawn alike in every dataset")
    print(f"{len(ids)} samples drawn alike in all {len(args.datasets)} datasets ({args.split})")
    print(f"{'dataset':40} {'person found':>14} {'PCK@0.1':>10} {'joints':>8}")
    with mp.solutions.pose.Pose(static_image_mode=True, model_complexity=1) as detector:
        for dataset, recs in zip(args.datasets, all_records):
            found, pck, joints = score(dataset, [recs[i] for i in ids], detector)
            print(f"{str(dataset):40} {100 * found:13.1f}% {100 * pck:9.1f}% {joints:8d}")


if __name__ == "__main__":
    main()
