"""Reader for pdhuman datasets: per sample the RGB, IUV, depth and distortion images, the person mask,
the camera, the SMPL parameters and the keypoints, as numpy arrays (and torch tensors, where torch is
installed), from a dataset directory or from WebDataset shards."""

from .dataset import PDHumanDataset
from .decode import decode_exr_channel, decode_iuv_png, decode_mask_png, decode_rgb, read_exr_channel, read_iuv_png, read_mask_png, read_rgb
from .fields import IMAGE_FIELDS
from .shards import decode_member, shard_sample
from .torch_adapter import sample_to_torch, torch_dataset

__all__ = [
    "IMAGE_FIELDS",
    "PDHumanDataset",
    "decode_exr_channel",
    "decode_iuv_png",
    "decode_mask_png",
    "decode_member",
    "decode_rgb",
    "read_exr_channel",
    "read_iuv_png",
    "read_mask_png",
    "read_rgb",
    "sample_to_torch",
    "shard_sample",
    "torch_dataset",
]
