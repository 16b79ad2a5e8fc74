"""A sample record (one line of samples/{split}.jsonl, or a WebDataset shard's .json member) as arrays."""

import numpy as np


def annotations(record):
    """The camera, SMPL parameters, keypoints and scalars of one record, as numpy arrays."""
    camera = record["camera"]
    return {
        "id": record["id"],
        "split": record["split"],
        "index": record["index"],
        "image_size": np.asarray(record["image_size"], dtype=np.int64),
        "K": np.asarray(camera["K"], dtype=np.float64),
        "R": np.asarray(camera["R"], dtype=np.float64),
        "t": np.asarray(camera["t"], dtype=np.float64),
        "smpl": _smpl(record["body"]),
        "keypoints2d": np.asarray(record["joints2d"], dtype=np.float64),
        "keypoints3d": np.asarray(record["joints3d_cam"], dtype=np.float64),
        "joints_visible": np.asarray(record["joints_visible"], dtype=bool),
        "bbox_xywh": np.asarray(record["bbox_xywh"], dtype=np.float64),
        "T_z": record["T_z"],
        "tau": record["tau"] if record["tau"] is not None else record["tau_vertices"],
        "fov_deg": camera["fov_deg"],
    }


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
