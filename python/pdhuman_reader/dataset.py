"""The dataset directory as a sequence of samples (layout: docs/FORMAT.md of pdhuman)."""

import json
import os

import numpy as np
import OpenEXR
import png
from PIL import Image

SPLITS = ("train", "test")


def read_rgb(path):
    """The 8-bit RGB image (PNG or JPEG) as an (H, W, 3) uint8 array."""
    with Image.open(path) as im:
        if im.mode != "RGB":
            raise ValueError(f"{path}: expected an 8-bit RGB image, found mode {im.mode}")
        return np.asarray(im, dtype=np.uint8).copy()


def read_iuv_png(path):
    """The 16-bit IUV PNG as an (H, W, 3) uint16 array: part index, round(U*65535), round(V*65535)."""
    width, height, rows, info = png.Reader(filename=path).asDirect()
    if info.get("bitdepth") != 16 or info.get("planes") != 3:
        raise ValueError(f"{path}: expected a 16-bit RGB PNG, found bit depth {info.get('bitdepth')} with {info.get('planes')} channels")
    return np.vstack([np.asarray(row, dtype=np.uint16) for row in rows]).reshape(height, width, 3)


def read_exr_channel(path, channel):
    """A single-channel float32 EXR (channel "Z" for depth, "Y" for distortion) as an (H, W) array."""
    with OpenEXR.File(str(path), separate_channels=True) as exr:
        channels = exr.channels()
        if list(channels) != [channel]:
            raise ValueError(f"{path}: expected the single channel {channel!r}, found {sorted(channels)}")
        pixels = channels[channel].pixels
    if pixels.dtype != np.float32:
        raise ValueError(f"{path}: expected float32 samples in {channel!r}, found {pixels.dtype}")
    return np.ascontiguousarray(pixels)


class PDHumanDataset:
    """Samples of one split, optionally restricted to a protocol (the ids in protocols/{split}_p{k}.txt).

    ``dataset[i]`` returns a dict of numpy arrays; ``dataset.records`` holds the raw JSON records.
    """

    def __init__(self, root, split="train", protocol=None):
        self.root = os.fspath(root)
        manifest_path = os.path.join(self.root, "dataset.json")
        if not os.path.isfile(manifest_path):
            raise FileNotFoundError(f"{self.root} holds no pdhuman dataset (no dataset.json)")
        with open(manifest_path) as f:
            self.manifest = json.load(f)
        available = [s for s in SPLITS if s in self.manifest.get("splits", {})]
        if split not in available:
            raise ValueError(f"{self.root}: split {split!r} is not in this dataset (it has {available})")
        self.split = split
        self.protocol = protocol
        with open(os.path.join(self.root, "samples", f"{split}.jsonl")) as f:
            records = [json.loads(line) for line in f if line.strip()]
        if protocol is not None:
            thresholds = self.manifest["recipe"]["splits"][split].get("protocols", [])
            if not isinstance(protocol, int) or not 1 <= protocol <= len(thresholds):
                raise ValueError(f"{self.root}: split {split!r} has protocols 1..{len(thresholds)} (thresholds {thresholds}), not {protocol!r}")
            with open(os.path.join(self.root, "protocols", f"{split}_p{protocol}.txt")) as f:
                members = {line.strip() for line in f if line.strip()}
            records = [r for r in records if r["id"] in members]
        self.records = records

    def __len__(self):
        return len(self.records)

    def __getitem__(self, i):
        record = self.records[i]
        sample = {
            "id": record["id"],
            "split": record["split"],
            "index": record["index"],
            "image_size": np.asarray(record["image_size"], dtype=np.int64),
            "K": np.asarray(record["camera"]["K"], dtype=np.float64),
            "R": np.asarray(record["camera"]["R"], dtype=np.float64),
            "t": np.asarray(record["camera"]["t"], dtype=np.float64),
            "smpl": self._smpl(record["body"]),
            "keypoints2d": np.asarray(record["joints2d"], dtype=np.float64),
            "keypoints3d": np.asarray(record["joints3d_cam"], dtype=np.float64),
            "joints_visible": np.asarray(record["joints_visible"], dtype=bool),
            "bbox_xywh": np.asarray(record["bbox_xywh"], dtype=np.float64),
            "T_z": record["T_z"],
            "tau": record["tau"] if record["tau"] is not None else record["tau_vertices"],
            "fov_deg": record["camera"]["fov_deg"],
        }
        files = record["files"]
        if files is None:  # a records-only dataset
            for key in ("rgb", "iuv", "part", "uv", "depth", "distortion"):
                sample[key] = None
            return sample
        path = lambda kind: os.path.join(self.root, files[kind]["path"])  # noqa: E731
        iuv = read_iuv_png(path("iuv"))
        sample["rgb"] = read_rgb(path("rgb"))
        sample["iuv"] = iuv
        sample["part"] = iuv[..., 0].astype(np.uint8)
        sample["uv"] = (iuv[..., 1:].astype(np.float32) / np.float32(65535.0))
        sample["depth"] = read_exr_channel(path("depth"), "Z")
        sample["distortion"] = read_exr_channel(path("distortion"), "Y")
        return sample

    @staticmethod
    def _smpl(body):
        array = lambda key: np.asarray(body[key], dtype=np.float64)  # noqa: E731
        return {
            "betas": array("betas"),
            "global_orient": array("global_orient"),
            "body_pose": array("body_pose"),
            "transl": array("transl"),
            "global_orient_world": array("global_orient_world"),
            "transl_world": array("transl_world"),
            "gender": body["gender"],
        }
